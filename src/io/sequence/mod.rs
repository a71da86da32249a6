//! RGB-D sequence readers: the per-frame layout of 7-Scenes, 3DMatch RGB-D and BundleFusion
//! (`frame-%06d.{color,depth,pose}`), TUM RGB-D (`rgb.txt`, `depth.txt` or an association file,
//! `groundtruth.txt`) and Redwood/Open3D (`image/`, `depth/`, `trajectory.log`).
//! A [`Sequence`] lists frames; [`Sequence::load_frame`] reads one, checking every file.

mod frames;
pub mod redwood;
pub mod tum;

use std::path::{Path, PathBuf};

use image::RgbImage;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::geometry::{Intrinsics, Rigid};
use crate::io::image::{read_depth, read_rgb, DepthImage};
use crate::io::matrix::read_rigid;

/// How far a pose's rotation may be from orthonormal before it is rejected as non-rigid.
pub const POSE_TOLERANCE: f64 = 1e-2;

/// The on-disk layout of a sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// `frame-%06d.*` with `camera-intrinsics.txt` (7-Scenes, 3DMatch RGB-D).
    #[serde(rename = "7scenes")]
    SevenScenes,
    /// `frame-%06d.*` with BundleFusion's `info.txt`.
    Bundlefusion,
    /// TUM RGB-D: `rgb.txt`, `depth.txt` (or `associate.txt` / `rgbd_assoc.txt`), `groundtruth.txt`.
    Tum,
    /// Redwood / Open3D: `image/`, `depth/` (millimetres), `trajectory.log` (the `.log` format).
    Redwood,
    /// Made by `imlove synth` (the per-frame layout with exact poses).
    Synthetic,
}

/// Where a frame's camera-to-world pose comes from.
#[derive(Debug, Clone)]
pub enum PoseSource {
    File(PathBuf),
    Known(Rigid),
    /// No pose could be found; the reason is reported when the frame is loaded.
    Missing(String),
}

/// One frame's files.
#[derive(Debug, Clone)]
pub struct FrameRef {
    /// Frame number (7-Scenes/BundleFusion/Redwood file number; TUM: position in the association list).
    pub id: usize,
    pub color: PathBuf,
    pub depth: PathBuf,
    pub pose: PoseSource,
}

/// A loaded frame.
pub struct Frame {
    pub id: usize,
    pub color: RgbImage,
    pub depth: DepthImage,
    /// Camera-to-world.
    pub pose: Rigid,
}

/// An RGB-D sequence: cameras, depth scale and frames (sorted by id).
#[derive(Debug, Clone)]
pub struct Sequence {
    pub root: PathBuf,
    pub layout: Layout,
    pub color_intrinsics: Intrinsics,
    pub depth_intrinsics: Intrinsics,
    /// Raw depth units per metre.
    pub depth_scale: f32,
    pub frames: Vec<FrameRef>,
}

/// Options for opening a sequence; `None` means "from the files" (or auto-detect).
#[derive(Debug, Clone, Default)]
pub struct OpenOptions {
    pub layout: Option<Layout>,
    /// Overrides (or, for TUM, supplies; for Redwood, replaces the PrimeSense default) the
    /// intrinsics for colour and depth.
    pub intrinsics: Option<Intrinsics>,
    pub depth_scale: Option<f32>,
}

impl Sequence {
    /// Opens the sequence in `root`, detecting its layout unless `opts.layout` says it.
    pub fn open(root: &Path, opts: &OpenOptions) -> Result<Sequence> {
        if !root.is_dir() {
            return Err(Error::sequence(root, "no such folder"));
        }
        let layout = match opts.layout {
            Some(l) => l,
            None => detect_layout(root)?,
        };
        let mut seq = match layout {
            Layout::Tum => tum::open(root, opts)?,
            Layout::Redwood => redwood::open(root, opts)?,
            _ => frames::open(root, layout, opts)?,
        };
        seq.frames.sort_by_key(|f| f.id);
        if seq.frames.is_empty() {
            return Err(Error::sequence(root, "the sequence has no frames"));
        }
        Ok(seq)
    }

    /// The frame with number `id`, if listed.
    pub fn frame(&self, id: usize) -> Option<&FrameRef> {
        self.frames.binary_search_by_key(&id, |f| f.id).ok().map(|i| &self.frames[i])
    }

    /// Reads and checks frame `id`: colour and depth decode, depth has the depth camera's size,
    /// the pose is finite and rigid.
    pub fn load_frame(&self, id: usize) -> Result<Frame> {
        let f = self.frame(id).ok_or_else(|| Error::sequence(&self.root, format!("frame {id} is missing from the sequence")))?;
        let pose = match &f.pose {
            PoseSource::File(p) => read_rigid(p, POSE_TOLERANCE)?,
            PoseSource::Known(t) => *t,
            PoseSource::Missing(why) => return Err(Error::pose(&f.depth, why.clone())),
        };
        let di = &self.depth_intrinsics;
        let depth = read_depth(&f.depth, self.depth_scale, Some((di.width, di.height)))?;
        let color = read_rgb(&f.color)?;
        let ci = &self.color_intrinsics;
        if (color.width(), color.height()) != (ci.width, ci.height) {
            return Err(Error::image(
                &f.color,
                format!("colour image is {}x{}, expected {}x{}", color.width(), color.height(), ci.width, ci.height),
            ));
        }
        Ok(Frame { id, color, depth, pose })
    }
}

fn detect_layout(root: &Path) -> Result<Layout> {
    let has = |name: &str| root.join(name).is_file();
    if has("groundtruth.txt") && (has("rgb.txt") || tum::ASSOCIATION_FILES.iter().any(|n| has(n))) {
        return Ok(Layout::Tum);
    }
    if has(redwood::TRAJECTORY) && root.join("image").is_dir() && root.join("depth").is_dir() {
        return Ok(Layout::Redwood);
    }
    if root.join("camera-intrinsics.txt").is_file() {
        return Ok(if root.join("scene.json").is_file() { Layout::Synthetic } else { Layout::SevenScenes });
    }
    if root.join("info.txt").is_file() {
        return Ok(Layout::Bundlefusion);
    }
    Err(Error::sequence(
        root,
        "unknown layout: expected camera-intrinsics.txt (7-Scenes), info.txt (BundleFusion), groundtruth.txt + rgb.txt, \
         associate.txt or rgbd_assoc.txt (TUM), or trajectory.log + image/ + depth/ (Redwood)",
    ))
}

/// Parses `fx,fy,cx,cy,width,height` (a `--intrinsics` value).
pub fn parse_intrinsics(s: &str) -> std::result::Result<Intrinsics, String> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    if v.len() != 6 {
        return Err(format!("expected fx,fy,cx,cy,width,height; got '{s}'"));
    }
    let f = |i: usize| v[i].parse::<f64>().map_err(|_| format!("'{}' is not a number", v[i]));
    let u = |i: usize| v[i].parse::<u32>().map_err(|_| format!("'{}' is not a whole number", v[i]));
    let k = Intrinsics { fx: f(0)?, fy: f(1)?, cx: f(2)?, cy: f(3)?, width: u(4)?, height: u(5)? };
    k.validate()?;
    Ok(k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_intrinsics_flag() {
        let k = parse_intrinsics("517.3, 516.5, 318.6, 255.3, 640, 480").unwrap();
        assert_eq!((k.fx, k.cy, k.width), (517.3, 255.3, 640));
        assert!(parse_intrinsics("1,2,3").is_err());
        assert!(parse_intrinsics("-1,2,3,4,5,6").is_err());
    }
}
