//! Loading the user's inputs with the checks every command shares.

use std::path::Path;

use anyhow::bail;

use super::Log;
use crate::geometry::PointCloud;
use crate::io::ply::read_ply;

/// Fewer points than this cannot be registered.
pub const MIN_POINTS: usize = 32;

/// Reads a PLY cloud, drops NaN/Inf points (saying how many), and requires [`MIN_POINTS`].
pub fn load_cloud(path: &Path, log: &Log) -> anyhow::Result<PointCloud> {
    let mut cloud = read_ply(path)?;
    let total = cloud.len();
    let dropped = cloud.retain_finite();
    if dropped > 0 {
        log.info(format!("{}: dropped {dropped} of {total} points with NaN or infinite coordinates", path.display()));
    }
    if cloud.len() < MIN_POINTS {
        bail!("{}: bad point cloud: {} usable points, at least {MIN_POINTS} are needed", path.display(), cloud.len());
    }
    let first = cloud.points[0];
    if cloud.points.iter().all(|p| *p == first) {
        bail!("{}: bad point cloud: all points are identical", path.display());
    }
    Ok(cloud)
}
