//! Loading the user's inputs with the checks every command shares (the library's
//! `pipeline::inputs`, which the Python package runs too).

use std::path::Path;

use super::log::Log;
use imlove::geometry::PointCloud;
use imlove::io::ply::read_ply;
use imlove::pipeline::inputs::usable_cloud;

/// Reads a PLY cloud, drops NaN/Inf points (saying how many), and requires enough points that
/// are not all the same ([`usable_cloud`]).
pub fn load_cloud(path: &Path, log: &Log) -> anyhow::Result<PointCloud> {
    let usable = usable_cloud(path, read_ply(path)?)?;
    if let Some(note) = usable.note(path) {
        log.info(note);
    }
    Ok(usable.cloud)
}
