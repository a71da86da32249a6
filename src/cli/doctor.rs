//! `imlove doctor`: which ONNX Runtime and model would be used, and whether they load.

use super::register::{describe_model, ModelArgs};
use crate::model::runtime::{build_info, find_library, runtime};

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
