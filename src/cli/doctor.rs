//! `imlove doctor`: which ONNX Runtime and model would be used, and whether they load.

use std::path::Path;

use super::flags::ModelArgs;
use imlove::model::runtime::{build_info, find_library, runtime};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut ok = true;
    match find_library() {
        Ok(lib) => println!("runtime library: {}", lib.display()),
        Err(e) => {
            println!("runtime library: {e}");
            ok = false;
        }
    }
    match runtime() {
        Ok(_) => println!("runtime: loaded; {}", build_info().lines().next().unwrap_or("")),
        Err(e) => {
            println!("runtime: {e}");
            ok = false;
        }
    }
    let dir = a.model.dir();
    let desc = describe_model(&dir);
    ok &= !desc.starts_with("not usable");
    println!("model: {desc}");
    if ok {
        match a.model.load() {
            Ok(_) => println!("graphs: all load"),
            Err(e) => {
                println!("graphs: {e}");
                ok = false;
            }
        }
    }
    println!("threads: {} (onnxruntime intra-op), {} cores", a.model.threads, std::thread::available_parallelism().map_or(1, |n| n.get()));
    if !ok {
        anyhow::bail!("doctor found a problem (see above)");
    }
    Ok(())
}

/// Is `dir` a loadable model? Its name, version and sizes, or why not.
pub fn describe_model(dir: &Path) -> String {
    match imlove::model::Manifest::read(dir) {
        Ok(m) => format!(
            "{} v{} ({}): N {}, C {}, point input {}, image {}, {} iterations",
            m.model,
            m.version,
            dir.display(),
            m.points.num_points,
            m.points.channels,
            if m.points.normal_k > 0 {
                format!("{} (normals over {} neighbours)", m.points.point_input, m.points.normal_k)
            } else {
                m.points.point_input.clone()
            },
            m.image.as_ref().map_or("none".into(), |i| format!("{}x{}", i.width, i.height)),
            m.inference.iterations
        ),
        Err(e) => format!("not usable: {e}"),
    }
}
