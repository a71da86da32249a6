//! The checks a pair's clouds pass before registration, with the messages `register` gives
//! (shared by the CLI's `cli/inputs.rs` rules and the Python package): enough usable points, not
//! all the same, and enough left after voxel averaging. Each error names the cloud (its file, or
//! `P` / `Q` for arrays) on one line.

use std::path::Path;

use crate::error::{Error, Result};
use crate::geometry::sampling::voxel_downsample;
use crate::geometry::PointCloud;

/// Fewer points than this cannot be registered (as read, and after voxel averaging).
pub const MIN_POINTS: usize = 32;

/// A cloud that passed [`usable_cloud`], and how many points it lost.
#[derive(Debug, Clone)]
pub struct Usable {
    pub cloud: PointCloud,
    /// Points dropped for a NaN or infinite coordinate.
    pub dropped: usize,
}

impl Usable {
    /// The log line about the dropped points of the cloud read as `name` (`None` when none were).
    pub fn note(&self, name: &Path) -> Option<String> {
        (self.dropped > 0).then(|| {
            format!(
                "{}: dropped {} of {} points with NaN or infinite coordinates",
                name.display(),
                self.dropped,
                self.cloud.len() + self.dropped
            )
        })
    }
}

/// Drops NaN/Inf points of `cloud` (read as `name`) and requires [`MIN_POINTS`] points that are
/// not all the same. Clouds with fewer points than the model's N but at least the minimum are
/// used whole.
pub fn usable_cloud(name: &Path, mut cloud: PointCloud) -> Result<Usable> {
    let dropped = cloud.retain_finite();
    if cloud.len() < MIN_POINTS {
        return Err(Error::cloud(name, format!("{} usable points, at least {MIN_POINTS} are needed", cloud.len())));
    }
    let first = cloud.points[0];
    if cloud.points.iter().all(|p| *p == first) {
        return Err(Error::cloud(name, "all points are identical"));
    }
    Ok(Usable { cloud, dropped })
}

/// Requires [`MIN_POINTS`] points of `cloud` (read as `name`, in metres) after voxel averaging at
/// `voxel` metres (what the network samples from; 0 skips it).
pub fn check_voxelised(name: &Path, cloud: &PointCloud, voxel: f32) -> Result<()> {
    let voxelised = voxel_downsample(cloud, voxel).len();
    if voxelised < MIN_POINTS {
        return Err(Error::cloud(
            name,
            format!(
                "{voxelised} points after voxel averaging at {voxel} m (of {} read), at least {MIN_POINTS} are needed (a smaller --voxel keeps more)",
                cloud.len()
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, step: f32) -> PointCloud {
        PointCloud::new((0..n).map(|i| [(i % 10) as f32 * step, (i / 10) as f32 * step, 0.0]).collect())
    }

    #[test]
    fn the_messages_are_the_clis() {
        let few = usable_cloud(Path::new("P"), grid(31, 0.1)).unwrap_err().to_string();
        assert_eq!(few, "P: bad point cloud: 31 usable points, at least 32 are needed");
        let same = usable_cloud(Path::new("a.ply"), PointCloud::new(vec![[1.0, 2.0, 3.0]; 40])).unwrap_err().to_string();
        assert_eq!(same, "a.ply: bad point cloud: all points are identical");
        let e = check_voxelised(Path::new("Q"), &grid(100, 0.001), 0.025).unwrap_err().to_string();
        assert!(e.starts_with("Q: bad point cloud: 1 points after voxel averaging at 0.025 m (of 100 read)"), "{e}");
    }

    #[test]
    fn nan_points_are_dropped_and_counted() {
        let mut c = grid(40, 0.1);
        c.points[3] = [f32::NAN, 0.0, 0.0];
        c.points[7] = [0.0, f32::INFINITY, 0.0];
        let u = usable_cloud(Path::new("P"), c).unwrap();
        assert_eq!((u.cloud.len(), u.dropped), (38, 2));
        assert_eq!(u.note(Path::new("P")).unwrap(), "P: dropped 2 of 40 points with NaN or infinite coordinates");
        assert!(check_voxelised(Path::new("P"), &u.cloud, 0.025).is_ok());
    }
}
