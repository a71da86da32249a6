//! TUM RGB-D: `rgb.txt` and `depth.txt` (`timestamp path`), or an association file in their
//! place, `associate.txt` or else `rgbd_assoc.txt` (both `t_rgb rgb_path t_depth depth_path`, one
//! associated pair a line), and `groundtruth.txt` (`t tx ty tz qx qy qz qw`, camera-to-world).
//! Depth scale 5000. Without an association file, frames are associated by nearest timestamp
//! within 20 ms; a frame's pose is the ground truth interpolated at its depth timestamp. TUM
//! publishes its intrinsics on its website only, so they come from `--intrinsics`.

use std::path::Path;

use nalgebra::{Translation3, UnitQuaternion};

use super::{FrameRef, Layout, OpenOptions, PoseSource, Sequence};
use crate::error::{Error, Result};
use crate::geometry::se3::from_translation_quaternion;
use crate::geometry::Rigid;

/// The association files read in place of `rgb.txt` + `depth.txt`, the first present one.
pub const ASSOCIATION_FILES: [&str; 2] = ["associate.txt", "rgbd_assoc.txt"];

/// Largest colour/depth timestamp difference for an association (seconds).
pub const MAX_ASSOCIATION_GAP: f64 = 0.02;
/// Largest gap between the two ground-truth samples a pose is interpolated from (seconds).
pub const MAX_POSE_GAP: f64 = 0.1;

pub(super) fn open(root: &Path, opts: &OpenOptions) -> Result<Sequence> {
    let Some(k) = opts.intrinsics else {
        return Err(Error::sequence(root, "TUM sequences need --intrinsics (fx,fy,cx,cy,width,height or tum-fr1|tum-fr2|tum-fr3)"));
    };
    let assoc_path = ASSOCIATION_FILES.iter().map(|n| root.join(n)).find(|p| p.is_file());
    let pairs: Vec<(f64, String, f64, String)> = if let Some(assoc_path) = assoc_path {
        read_associations(&assoc_path)?
    } else {
        let rgb = read_list(&root.join("rgb.txt"))?;
        let depth = read_list(&root.join("depth.txt"))?;
        associate(&rgb, &depth, MAX_ASSOCIATION_GAP)
    };
    let gt_path = root.join("groundtruth.txt");
    let gt = read_groundtruth(&gt_path)?;
    let frames = pairs
        .into_iter()
        .enumerate()
        .map(|(id, (_, rgb, t_depth, depth))| FrameRef {
            id,
            color: root.join(rgb),
            depth: root.join(depth),
            pose: match interpolate_pose(&gt, t_depth, MAX_POSE_GAP) {
                Some(t) => PoseSource::Known(t),
                None => PoseSource::Missing(format!("no ground-truth pose near timestamp {t_depth:.6} in {}", gt_path.display())),
            },
        })
        .collect();
    Ok(Sequence {
        root: root.to_path_buf(),
        layout: Layout::Tum,
        color_intrinsics: k,
        depth_intrinsics: k,
        depth_scale: opts.depth_scale.unwrap_or(5000.0),
        frames,
    })
}

fn data_lines(path: &Path) -> Result<Vec<(usize, Vec<String>)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    Ok(split_lines(&text))
}

/// Non-comment, non-empty lines as (1-based line number, fields).
fn split_lines(text: &str) -> Vec<(usize, Vec<String>)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
        .map(|(i, l)| (i, l.split_whitespace().map(String::from).collect()))
        .collect()
}

fn timestamp(path: &Path, line: usize, s: &str) -> Result<f64> {
    s.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| Error::sequence(path, format!("line {line}: '{s}' is not a timestamp")))
}

/// `timestamp path` lines.
fn read_list(path: &Path) -> Result<Vec<(f64, String)>> {
    data_lines(path)?
        .into_iter()
        .map(|(n, f)| {
            if f.len() < 2 {
                return Err(Error::sequence(path, format!("line {n}: expected 'timestamp filename'")));
            }
            Ok((timestamp(path, n, &f[0])?, f[1].clone()))
        })
        .collect()
}

/// `t1 path1 t2 path2` lines; whichever path is under `depth` is the depth frame.
fn read_associations(path: &Path) -> Result<Vec<(f64, String, f64, String)>> {
    data_lines(path)?
        .into_iter()
        .map(|(n, f)| {
            if f.len() < 4 {
                return Err(Error::sequence(path, format!("line {n}: expected 't_rgb rgb_file t_depth depth_file'")));
            }
            let (a, b) = ((timestamp(path, n, &f[0])?, f[1].clone()), (timestamp(path, n, &f[2])?, f[3].clone()));
            Ok(if a.1.contains("depth") { (b.0, b.1, a.0, a.1) } else { (a.0, a.1, b.0, b.1) })
        })
        .collect()
}

/// Greedy one-to-one association by nearest timestamp (as TUM's `associate.py`): candidate
/// pairs within `max_gap`, smallest difference first; result sorted by the colour timestamp.
pub fn associate(rgb: &[(f64, String)], depth: &[(f64, String)], max_gap: f64) -> Vec<(f64, String, f64, String)> {
    let mut cand = Vec::new();
    let mut sorted_depth: Vec<usize> = (0..depth.len()).collect();
    sorted_depth.sort_by(|&a, &b| depth[a].0.total_cmp(&depth[b].0));
    for (i, (t, _)) in rgb.iter().enumerate() {
        let lo = sorted_depth.partition_point(|&j| depth[j].0 < t - max_gap);
        for &j in sorted_depth[lo..].iter().take_while(|&&j| depth[j].0 <= t + max_gap) {
            cand.push(((t - depth[j].0).abs(), i, j));
        }
    }
    cand.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let (mut used_r, mut used_d) = (vec![false; rgb.len()], vec![false; depth.len()]);
    let mut out = Vec::new();
    for (_, i, j) in cand {
        if !used_r[i] && !used_d[j] {
            used_r[i] = true;
            used_d[j] = true;
            out.push((rgb[i].0, rgb[i].1.clone(), depth[j].0, depth[j].1.clone()));
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

/// Ground truth samples `(t, pose)`, sorted by time.
fn read_groundtruth(path: &Path) -> Result<Vec<(f64, Rigid)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_groundtruth(&text, path)
}

/// Parses `groundtruth.txt` text; `path` names it in errors.
pub fn parse_groundtruth(text: &str, path: &Path) -> Result<Vec<(f64, Rigid)>> {
    let mut out = split_lines(text)
        .into_iter()
        .map(|(n, f)| {
            if f.len() < 8 {
                return Err(Error::pose(path, format!("line {n}: expected 'timestamp tx ty tz qx qy qz qw'")));
            }
            let v: Vec<f64> = f[..8]
                .iter()
                .map(|s| s.parse::<f64>().map_err(|_| Error::pose(path, format!("line {n}: '{s}' is not a number"))))
                .collect::<Result<_>>()?;
            let pose = from_translation_quaternion([v[1], v[2], v[3]], [v[4], v[5], v[6], v[7]])
                .map_err(|d| Error::pose(path, format!("line {n}: {d}")))?;
            Ok((v[0], pose))
        })
        .collect::<Result<Vec<_>>>()?;
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(out)
}

/// The pose at time `t`: linear in translation, spherical in rotation, between the samples
/// that bracket `t` (which must be at most `max_gap` apart).
pub fn interpolate_pose(gt: &[(f64, Rigid)], t: f64, max_gap: f64) -> Option<Rigid> {
    let i = gt.partition_point(|(s, _)| *s < t);
    if i < gt.len() && (gt[i].0 - t).abs() < 1e-9 {
        return Some(gt[i].1);
    }
    if i == 0 || i == gt.len() {
        return None;
    }
    let (t0, a) = &gt[i - 1];
    let (t1, b) = &gt[i];
    if t1 - t0 > max_gap {
        return None;
    }
    let s = (t - t0) / (t1 - t0);
    let tr = a.translation.vector.lerp(&b.translation.vector, s);
    let rot: UnitQuaternion<f64> = a.rotation.slerp(&b.rotation, s);
    Some(Rigid::from_parts(Translation3::from(tr), rot))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn associates_by_nearest_timestamp() {
        let rgb = vec![(1.00, "r1".to_string()), (1.03, "r2".to_string()), (2.0, "r3".to_string())];
        let depth = vec![(1.011, "d1".to_string()), (1.035, "d2".to_string()), (2.5, "d3".to_string())];
        let a = associate(&rgb, &depth, 0.02);
        let names: Vec<(&str, &str)> = a.iter().map(|x| (x.1.as_str(), x.3.as_str())).collect();
        assert_eq!(names, vec![("r1", "d1"), ("r2", "d2")]);
    }

    #[test]
    fn interpolates_translation_and_rotation() {
        let a = Rigid::identity();
        let b = Rigid::from_parts(Translation3::new(1.0, 0.0, 0.0), UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2));
        let gt = vec![(10.0, a), (10.01, b)];
        let m = interpolate_pose(&gt, 10.005, 0.1).unwrap();
        assert!((m.translation.vector.x - 0.5).abs() < 1e-9);
        assert!((m.rotation.angle() - 0.1).abs() < 1e-9);
        assert!(interpolate_pose(&gt, 9.0, 0.1).is_none());
        assert!(interpolate_pose(&gt, 10.005, 0.001).is_none());
    }
}
