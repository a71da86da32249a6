//! Which model is used when none is named: `$IMLOVE_MODEL`, else the shipped default model in
//! the repo's `models/` folder.

use std::path::PathBuf;

/// The model used when `--model` is not given.
pub const DEFAULT_MODEL: &str = "imlove-kitchen-i6";

/// `$IMLOVE_MODEL`, else `models/<DEFAULT_MODEL>` beside the binary's repo (up to four folders
/// above the executable), else in the working directory.
pub fn default_model_dir() -> PathBuf {
    if let Some(p) = std::env::var_os("IMLOVE_MODEL") {
        return PathBuf::from(p);
    }
    if let Ok(exe) = std::env::current_exe() {
        for a in exe.ancestors().skip(1).take(4) {
            let m = a.join("models").join(DEFAULT_MODEL);
            if m.join("manifest.json").is_file() {
                return m;
            }
        }
    }
    PathBuf::from("models").join(DEFAULT_MODEL)
}
