//! Loading the user's inputs with the checks every command shares.

use std::path::Path;

use anyhow::bail;

use super::log::Log;
use imlove::geometry::sampling::voxel_downsample;
use imlove::geometry::PointCloud;
use imlove::io::ply::read_ply;

/// Fewer points than this cannot be registered (as read, and after voxel averaging).
pub const MIN_POINTS: usize = 32;

/// Reads a PLY cloud, drops NaN/Inf points (saying how many), and requires [`MIN_POINTS`] points
/// that are not all the same. Clouds with fewer points than the model's N but at least the
/// minimum are used whole.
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

/// Requires [`MIN_POINTS`] points of `cloud` (read from `path`, in metres) after voxel averaging
/// at `voxel` metres (what the network samples from; 0 skips it).
pub fn check_voxelised(path: &Path, cloud: &PointCloud, voxel: f32) -> anyhow::Result<()> {
    let voxelised = voxel_downsample(cloud, voxel).len();
    if voxelised < MIN_POINTS {
        bail!(
            "{}: bad point cloud: {voxelised} points after voxel averaging at {voxel} m (of {} read), at least {MIN_POINTS} are needed (a smaller --voxel keeps more)",
            path.display(),
            cloud.len()
        );
    }
    Ok(())
}
