//! The Redwood / Open3D reconstruction layout: `image/NNNNN.{jpg,png}` (colour),
//! `depth/NNNNN.png` (16-bit depth, 1000 raw units per metre unless `--depth-scale` says
//! otherwise) and `trajectory.log`, the Redwood `.log` trajectory: items of five lines, a
//! metadata line of three integers and four lines of the 4x4 camera-to-world pose. In a
//! camera trajectory the metadata's third number is the frame number of the depth image
//! (starting from 1): the n-th depth file in name order takes the pose of the item numbered n.
//! Frames are numbered by their file number (`00030.png` is frame 30).
//!
//! The layout keeps no camera file; the intrinsics are `--intrinsics` when given, else
//! Open3D's PrimeSense default [`PRIMESENSE_DEFAULT`] (fx = fy = 525, cx = 319.5, cy = 239.5,
//! 640x480), which the Redwood scenes and Open3D's reconstruction pipeline use.

use std::collections::HashMap;
use std::path::Path;

use super::{FrameRef, Layout, OpenOptions, PoseSource, Sequence, POSE_TOLERANCE};
use crate::error::{Error, Result};
use crate::geometry::se3::rigid_from_matrix;
use crate::geometry::{Intrinsics, Rigid};

/// Open3D's `PrimeSenseDefault` camera (`PinholeCameraIntrinsicParameters::PrimeSenseDefault`).
pub const PRIMESENSE_DEFAULT: Intrinsics = Intrinsics { fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5, width: 640, height: 480 };

/// The trajectory's file name in a sequence folder.
pub const TRAJECTORY: &str = "trajectory.log";

pub(super) fn open(root: &Path, opts: &OpenOptions) -> Result<Sequence> {
    let depth_dir = root.join("depth");
    let entries = std::fs::read_dir(&depth_dir).map_err(|e| Error::io(&depth_dir, e))?;
    let mut depths: Vec<(usize, String)> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(&depth_dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(num) = name.strip_suffix(".png") else { continue };
        let Ok(id) = num.parse::<usize>() else { continue };
        depths.push((id, num.to_string()));
    }
    if depths.is_empty() {
        return Err(Error::sequence(&depth_dir, "no NNNNN.png depth images"));
    }
    depths.sort();
    let log_path = root.join(TRAJECTORY);
    let poses: HashMap<usize, Rigid> = read_log(&log_path)?.into_iter().collect();
    let frames = depths
        .into_iter()
        .enumerate()
        .map(|(k, (id, stem))| {
            let jpg = root.join("image").join(format!("{stem}.jpg"));
            let color = if jpg.is_file() { jpg } else { root.join("image").join(format!("{stem}.png")) };
            let pose = match poses.get(&(k + 1)) {
                Some(t) => PoseSource::Known(*t),
                None => PoseSource::Missing(format!("{} has no pose for depth image {} (item {})", log_path.display(), stem, k + 1)),
            };
            FrameRef { id, color, depth: root.join("depth").join(format!("{stem}.png")), pose }
        })
        .collect();
    let k = opts.intrinsics.unwrap_or(PRIMESENSE_DEFAULT);
    Ok(Sequence {
        root: root.to_path_buf(),
        layout: Layout::Redwood,
        color_intrinsics: k,
        depth_intrinsics: k,
        depth_scale: opts.depth_scale.unwrap_or(1000.0),
        frames,
    })
}

/// Reads a Redwood `.log` trajectory: `(frame number, camera-to-world)` per item, in file order.
pub fn read_log(path: &Path) -> Result<Vec<(usize, Rigid)>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_log(&text, path)
}

/// Parses `.log` text (`path` names it in errors, each with its line): every item a line of
/// three integers and four lines of four numbers, a rigid matrix; blank lines are skipped. The
/// frame number is the metadata's third integer; numbers may not repeat.
pub fn parse_log(text: &str, path: &Path) -> Result<Vec<(usize, Rigid)>> {
    let lines: Vec<(usize, &str)> = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim())).filter(|(_, l)| !l.is_empty()).collect();
    let mut out = Vec::with_capacity(lines.len() / 5);
    let mut seen = HashMap::new();
    for item in lines.chunks(5) {
        let (n, head) = item[0];
        let meta: Vec<&str> = head.split_whitespace().collect();
        let ints: Option<Vec<usize>> = meta.iter().map(|s| s.parse::<usize>().ok()).collect();
        let frame = match ints.as_deref() {
            Some([_, _, f]) => *f,
            _ => return Err(Error::pose(path, format!("line {n}: expected a metadata line of three integers, found '{head}'"))),
        };
        if item.len() < 5 {
            let last = item[item.len() - 1].0;
            return Err(Error::pose(
                path,
                format!("line {last}: the item of line {n} ends before its 4x4 matrix (4 lines after the metadata)"),
            ));
        }
        let mut m = nalgebra::Matrix4::<f64>::zeros();
        for (r, &(ln, row)) in item[1..].iter().enumerate() {
            let v: Vec<&str> = row.split_whitespace().collect();
            if v.len() != 4 {
                return Err(Error::pose(path, format!("line {ln}: expected a matrix row of 4 numbers, found {} fields", v.len())));
            }
            for (c, s) in v.iter().enumerate() {
                m[(r, c)] = s
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| Error::pose(path, format!("line {ln}: '{s}' is not a finite number")))?;
            }
        }
        let pose =
            rigid_from_matrix(&m, POSE_TOLERANCE).map_err(|d| Error::pose(path, format!("line {n}: the matrix of frame {frame}: {d}")))?;
        if let Some(first) = seen.insert(frame, n) {
            return Err(Error::pose(path, format!("line {n}: frame {frame} already has a pose (line {first})")));
        }
        out.push((frame, pose));
    }
    if out.is_empty() {
        return Err(Error::pose(path, "no poses (expected items of a metadata line and four matrix rows)"));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::RigidExt;

    const GOOD: &str = "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n\n\
                        1   1   2\n0 -1 0 0.5\n1 0 0 -0.25\n0 0 1 2\n0 0 0 1\n";

    fn err(text: &str) -> String {
        parse_log(text, Path::new("traj.log")).unwrap_err().to_string()
    }

    #[test]
    fn parses_a_log() {
        let poses = parse_log(GOOD, Path::new("traj.log")).unwrap();
        assert_eq!(poses.len(), 2);
        assert_eq!((poses[0].0, poses[1].0), (1, 2));
        let m = poses[1].1.to_rows();
        assert_eq!((m[0][3], m[1][3], m[2][3]), (0.5, -0.25, 2.0));
        assert!((poses[1].1.rotation.angle() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn malformed_logs_name_the_file_and_line() {
        // A metadata line that is not three integers.
        let e = err("0 0\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
        assert!(e.contains("traj.log") && e.contains("line 1:") && e.contains("three integers"), "{e}");
        // A short matrix row.
        let e = err("0 0 1\n1 0 0 0\n0 1 0\n0 0 1 0\n0 0 0 1\n");
        assert!(e.contains("line 3:") && e.contains("4 numbers"), "{e}");
        // A number that is not one.
        let e = err("0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 x\n0 0 0 1\n");
        assert!(e.contains("line 4:") && e.contains("'x'"), "{e}");
        // A truncated last item (blank lines do not count).
        let e = err(&format!("{GOOD}2 2 3\n1 0 0 0\n\n0 1 0 0\n"));
        assert!(e.contains("line 15:") && e.contains("ends before"), "{e}");
        // A matrix that is not rigid.
        let e = err("0 0 1\n2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
        assert!(e.contains("line 1:") && e.contains("orthonormal"), "{e}");
        // A frame listed twice.
        let e = err(&GOOD.replace("1   1   2", "0 0 1"));
        assert!(e.contains("line 7:") && e.contains("frame 1 already"), "{e}");
        // Nothing at all.
        assert!(err("\n\n").contains("no poses"));
        // One line each.
        assert!(!err("0 0\n").contains('\n'));
    }
}
