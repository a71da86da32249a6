//! Finding and loading the ONNX Runtime shared library (ort's `load-dynamic`): from
//! `ORT_DYLIB_PATH`, else the `onnxruntime` wheel in the repo's `.venv`, else the wheel of the
//! `python3` on PATH.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use super::ModelError;

/// The loaded runtime: where it came from and the environment sessions are built in.
pub struct Runtime {
    pub library: PathBuf,
    pub environment: ort::environment::Environment,
}

static RUNTIME: OnceLock<Result<Runtime, String>> = OnceLock::new();

/// Library file names of the onnxruntime wheel's `capi` folder.
fn lib_in_capi(capi: &Path) -> Option<PathBuf> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(capi)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            n.starts_with("libonnxruntime.so") || n == "libonnxruntime.dylib" || n == "onnxruntime.dll"
        })
        .collect();
    found.sort();
    found.pop()
}

/// `site-packages/onnxruntime/capi` folders of a virtual environment.
fn venv_capi(venv: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(libs) = std::fs::read_dir(venv.join("lib")) {
        for py in libs.flatten() {
            out.push(py.path().join("site-packages/onnxruntime/capi"));
        }
    }
    out.push(venv.join("Lib/site-packages/onnxruntime/capi"));
    out
}

/// Where the library is, by the order above; the error says how to get it.
pub fn find_library() -> Result<PathBuf, ModelError> {
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH") {
        let p = PathBuf::from(p);
        return if p.is_file() { Ok(p) } else { Err(ModelError::RuntimeMissing(format!("ORT_DYLIB_PATH={} is not a file", p.display()))) };
    }
    // A .venv beside the binary's repo (target/release/imlove -> repo) or the working directory.
    let mut roots: Vec<PathBuf> = Vec::new();
    if let Ok(exe) = std::env::current_exe() {
        roots.extend(exe.ancestors().skip(1).take(4).map(Path::to_path_buf));
    }
    if let Ok(cwd) = std::env::current_dir() {
        roots.push(cwd);
    }
    for root in roots {
        for capi in venv_capi(&root.join(".venv")) {
            if let Some(lib) = lib_in_capi(&capi) {
                return Ok(lib);
            }
        }
    }
    let out = Command::new("python3")
        .args(["-c", "import onnxruntime, os; print(os.path.join(os.path.dirname(onnxruntime.__file__), 'capi'))"])
        .output();
    if let Ok(o) = out {
        if o.status.success() {
            let capi = PathBuf::from(String::from_utf8_lossy(&o.stdout).trim());
            if let Some(lib) = lib_in_capi(&capi) {
                return Ok(lib);
            }
        }
    }
    Err(ModelError::RuntimeMissing(
        "set ORT_DYLIB_PATH to libonnxruntime.so, or `pip install onnxruntime==1.31.*` (scripts/setup.sh does)".into(),
    ))
}

/// Loads the runtime once per process; later calls return the same one.
pub fn runtime() -> Result<&'static Runtime, ModelError> {
    let r = RUNTIME.get_or_init(|| {
        let library = find_library().map_err(|e| e.to_string())?;
        let builder = ort::init_from(&library)
            .map_err(|e| ModelError::RuntimeLoad { path: library.display().to_string(), detail: e.to_string() }.to_string())?;
        let environment = builder
            .with_name("imlove")
            .build()
            .map_err(|e| ModelError::RuntimeLoad { path: library.display().to_string(), detail: e.to_string() }.to_string())?;
        Ok(Runtime { library, environment })
    });
    r.as_ref().map_err(|e| ModelError::Runtime(e.clone()))
}

/// The runtime's build string (includes its version), for `imlove doctor`.
pub fn build_info() -> String {
    ort::info().to_string()
}
