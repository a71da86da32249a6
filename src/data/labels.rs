//! Per-point supervision of the two stages: in the image frustum (stage 1) and in the P-Q
//! overlap (stage 2), and the overlap ratio (PREDATOR's Eq. 1).

use crate::geometry::neighbours::NeighbourIndex;
use crate::geometry::se3::RigidExt;
use crate::geometry::{Intrinsics, Rigid};
use crate::io::image::DepthImage;

/// 1 where a point, moved into the image's camera by `cam_from_cloud`, projects inside the
/// image (`color_k`) and is not hidden: where the image's depth map (`depth_k`) has a value at
/// its pixel, the point may lie at most `tolerance` metres behind it. Pixels without depth do
/// not hide points.
pub fn frustum_labels(
    points: &[[f32; 3]],
    cam_from_cloud: &Rigid,
    color_k: &Intrinsics,
    depth: &DepthImage,
    depth_k: &Intrinsics,
    tolerance: f32,
) -> Vec<u8> {
    points
        .iter()
        .map(|&p| {
            let pc = cam_from_cloud.apply(p);
            let Some((u, v, z)) = color_k.project(pc) else { return 0 };
            if color_k.pixel_inside(u, v).is_none() {
                return 0;
            }
            let (du, dv, _) = depth_k.project(pc).expect("in front of the camera");
            let visible = match depth_k.pixel_inside(du, dv).and_then(|(c, r)| depth.metres(c, r)) {
                Some(d) => z as f32 <= d + tolerance,
                None => true,
            };
            visible as u8
        })
        .collect()
}

/// 1 where `target_from_source · p` has a point of `target` within `radius`.
pub fn overlap_labels(source: &[[f32; 3]], target_from_source: &Rigid, target: &NeighbourIndex, radius: f32) -> Vec<u8> {
    source.iter().map(|&p| target.has_within(&target_from_source.apply(p), radius) as u8).collect()
}

/// Fraction of ones in a label vector (0 for an empty one).
pub fn ratio(labels: &[u8]) -> f64 {
    if labels.is_empty() {
        0.0
    } else {
        labels.iter().map(|&l| l as f64).sum::<f64>() / labels.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn frustum_checks_bounds_and_occlusion() {
        let k = Intrinsics { fx: 10.0, fy: 10.0, cx: 4.5, cy: 4.5, width: 10, height: 10 };
        // Depth map: a wall at 2 m everywhere.
        let depth = DepthImage { width: 10, height: 10, raw: vec![2000; 100], scale: 1000.0 };
        let pts = [[0.0, 0.0, 1.0], [0.0, 0.0, 3.0], [5.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 2.05]];
        let l = frustum_labels(&pts, &Rigid::identity(), &k, &depth, &k, 0.1);
        assert_eq!(l, vec![1, 0, 0, 0, 1]);
    }

    #[test]
    fn overlap_uses_the_transform() {
        let target = vec![[1.0f32, 0.0, 0.0], [5.0, 0.0, 0.0]];
        let idx = NeighbourIndex::new(&target);
        let t = Rigid::from_parts(Translation3::new(1.0, 0.0, 0.0), UnitQuaternion::identity());
        let l = overlap_labels(&[[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [4.1, 0.0, 0.0], [3.98, 0.0, 0.0]], &t, &idx, 0.05);
        assert_eq!(l, vec![1, 0, 0, 1]);
        assert!((ratio(&l) - 0.5).abs() < 1e-12);
    }
}
