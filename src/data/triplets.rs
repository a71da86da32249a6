//! The paper's triplet protocol and the on-disk triplet format.
//!
//! Frame `i` gives P (in camera i's frame), frame `i + offset` (default gap/2) gives the image I
//! and its depth cloud P_I, frame `i + gap` gives Q. The ground truth T maps P's frame into Q's
//! (T·P ≈ Q). Each triplet is written to its own folder, in full or not at all; see the README
//! ("Triplet format") for the files.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::data::labels::{frustum_labels, overlap_labels, ratio};
use crate::data::rgbd::{frame_cloud, CloudOptions};
use crate::error::{Error, Result};
use crate::geometry::neighbours::NeighbourIndex;
use crate::geometry::se3::RigidExt;
use crate::geometry::{Intrinsics, PointCloud, Rigid};
use crate::io::sequence::{Frame, Layout, Sequence};
use crate::io::{image, matrix, npy, ply, write_atomic};

/// Format name and version written to every manifest.
pub const FORMAT: &str = "imlove-triplets";
pub const FORMAT_VERSION: u32 = 1;

/// Parameters of the protocol and of the labels.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Protocol {
    /// Frames between P and Q.
    pub gap: usize,
    /// Frames between the P of one triplet and the next.
    pub stride: usize,
    /// Frames from P to I (default gap / 2).
    pub image_offset: usize,
    /// Inclusive frame range all three frames must lie in (`None`: the whole sequence).
    pub first: Option<usize>,
    pub last: Option<usize>,
    pub min_depth: f32,
    pub max_depth: f32,
    pub voxel_size: f32,
    /// Overlap: a neighbour in the other cloud within this radius (metres) after T.
    pub overlap_radius: f32,
    /// Frustum: how far (metres) behind the image's depth a point may lie and still be seen.
    pub frustum_depth_tolerance: f32,
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol {
            gap: 100,
            stride: 1,
            image_offset: 50,
            first: None,
            last: None,
            min_depth: 0.1,
            max_depth: 4.0,
            voxel_size: 0.025,
            overlap_radius: 0.05,
            frustum_depth_tolerance: 0.1,
        }
    }
}

impl Protocol {
    pub fn cloud_options(&self) -> CloudOptions {
        CloudOptions { min_depth: self.min_depth, max_depth: self.max_depth, voxel_size: self.voxel_size }
    }

    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.gap < 2 || self.stride == 0 {
            return Err("gap must be at least 2 and stride at least 1".into());
        }
        if self.image_offset == 0 || self.image_offset >= self.gap {
            return Err(format!("image offset {} must lie strictly between 0 and the gap {}", self.image_offset, self.gap));
        }
        if !(self.voxel_size >= 0.0 && self.overlap_radius > 0.0 && self.max_depth > self.min_depth) {
            return Err("voxel size must be >= 0, overlap radius > 0 and max depth > min depth".into());
        }
        Ok(())
    }
}

/// The frame numbers of one triplet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct TripletFrames {
    pub p: usize,
    pub i: usize,
    pub q: usize,
}

impl TripletFrames {
    /// Folder name: `PPPPPP_IIIIII_QQQQQQ`.
    pub fn name(&self) -> String {
        format!("{:06}_{:06}_{:06}", self.p, self.i, self.q)
    }
}

/// The triplets of `seq` under `protocol`: every `stride`-th listed frame p in range with
/// p + offset and p + gap in range too. Frames missing from the sequence stay in the plan and
/// fail when built (so that a gap in a sequence is reported, not silently skipped).
pub fn plan(seq: &Sequence, protocol: &Protocol) -> Vec<TripletFrames> {
    let first = protocol.first.unwrap_or(seq.frames[0].id);
    let last = protocol.last.unwrap_or(seq.frames[seq.frames.len() - 1].id);
    let mut out = Vec::new();
    let mut p = first.max(seq.frames[0].id);
    while p + protocol.gap <= last {
        out.push(TripletFrames { p, i: p + protocol.image_offset, q: p + protocol.gap });
        p += protocol.stride;
    }
    out
}

/// The paper's random-image protocol (its I6): each triplet's image taken instead from a frame drawn
/// at random (seeded) from `candidates`, other than its own P and Q. The frustum labels and P_I then
/// follow that frame, which need not see P or Q at all, so a frustum head trained on such triplets
/// must read the image. `candidates` must hold at least three frames.
pub fn with_random_images(plan: Vec<TripletFrames>, candidates: &[usize], seed: u64) -> Vec<TripletFrames> {
    let mut rng = crate::rng::Rng::new(seed);
    plan.into_iter()
        .map(|f| loop {
            let i = candidates[rng.index(candidates.len())];
            if i != f.p && i != f.q {
                break TripletFrames { i, ..f };
            }
        })
        .collect()
}

/// A built triplet with its labels.
pub struct Triplet {
    pub frames: TripletFrames,
    pub p: PointCloud,
    pub q: PointCloud,
    pub image: ::image::RgbImage,
    /// T with T·P ≈ Q.
    pub gt: Rigid,
    /// P's and Q's frames into I's camera frame.
    pub i_from_p: Rigid,
    pub i_from_q: Rigid,
    pub p_frustum: Vec<u8>,
    pub q_frustum: Vec<u8>,
    pub p_overlap: Vec<u8>,
    pub q_overlap: Vec<u8>,
    /// P_I in I's camera frame, and each point's (column, row) pixel in I.
    pub pi: Vec<[f32; 3]>,
    pub pi_pixels: Vec<[f32; 2]>,
    pub color_intrinsics: Intrinsics,
}

/// Loads the three frames and computes clouds, ground truth and labels.
pub fn build(seq: &Sequence, protocol: &Protocol, frames: TripletFrames) -> Result<Triplet> {
    let (fp, fi, fq): (Frame, Frame, Frame) = (seq.load_frame(frames.p)?, seq.load_frame(frames.i)?, seq.load_frame(frames.q)?);
    let opts = protocol.cloud_options();
    let p = frame_cloud(&fp, seq, &opts);
    let q = frame_cloud(&fq, seq, &opts);
    let pi_cloud = frame_cloud(&fi, seq, &opts);
    for (cloud, f) in [(&p, &fp), (&q, &fq), (&pi_cloud, &fi)] {
        if cloud.len() < 10 {
            return Err(Error::image(
                &seq.frame(f.id).map(|r| r.depth.clone()).unwrap_or_default(),
                format!("frame {} has only {} valid depth points", f.id, cloud.len()),
            ));
        }
    }
    let gt = fq.pose.inverse() * fp.pose;
    let i_from_p = fi.pose.inverse() * fp.pose;
    let i_from_q = fi.pose.inverse() * fq.pose;
    let (ck, dk) = (&seq.color_intrinsics, &seq.depth_intrinsics);
    let tol = protocol.frustum_depth_tolerance;
    let p_frustum = frustum_labels(&p.points, &i_from_p, ck, &fi.depth, dk, tol);
    let q_frustum = frustum_labels(&q.points, &i_from_q, ck, &fi.depth, dk, tol);
    let q_index = NeighbourIndex::new(&q.points);
    let p_index = NeighbourIndex::new(&p.points);
    let p_overlap = overlap_labels(&p.points, &gt, &q_index, protocol.overlap_radius);
    let q_overlap = overlap_labels(&q.points, &gt.inverse(), &p_index, protocol.overlap_radius);
    let mut pi = Vec::with_capacity(pi_cloud.len());
    let mut pi_pixels = Vec::with_capacity(pi_cloud.len());
    for &x in &pi_cloud.points {
        if let Some((u, v, _)) = ck.project(x) {
            if ck.pixel_inside(u, v).is_some() {
                pi.push(x);
                pi_pixels.push([u as f32, v as f32]);
            }
        }
    }
    Ok(Triplet {
        frames,
        p,
        q,
        image: fi.color,
        gt,
        i_from_p,
        i_from_q,
        p_frustum,
        q_frustum,
        p_overlap,
        q_overlap,
        pi,
        pi_pixels,
        color_intrinsics: *ck,
    })
}

/// `meta.json` of a triplet folder.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TripletMeta {
    pub frames: TripletFrames,
    /// Overlap ratios: fraction of P's points with a Q neighbour within the radius after T
    /// (`p`), and of Q's with a P neighbour after inv(T) (`q`).
    pub overlap: Ratios,
    /// Fraction of points in I's frustum.
    pub frustum: Ratios,
    pub counts: Counts,
    /// Intrinsics of I (its own pixel grid).
    pub intrinsics: Intrinsics,
    pub gt: [[f64; 4]; 4],
    #[serde(rename = "T_i_p")]
    pub i_from_p: [[f64; 4]; 4],
    #[serde(rename = "T_i_q")]
    pub i_from_q: [[f64; 4]; 4],
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Ratios {
    pub p: f64,
    pub q: f64,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Counts {
    pub p: usize,
    pub q: usize,
    pub pi: usize,
}

impl Triplet {
    pub fn meta(&self) -> TripletMeta {
        TripletMeta {
            frames: self.frames,
            overlap: Ratios { p: ratio(&self.p_overlap), q: ratio(&self.q_overlap) },
            frustum: Ratios { p: ratio(&self.p_frustum), q: ratio(&self.q_frustum) },
            counts: Counts { p: self.p.len(), q: self.q.len(), pi: self.pi.len() },
            intrinsics: self.color_intrinsics,
            gt: self.gt.to_rows(),
            i_from_p: self.i_from_p.to_rows(),
            i_from_q: self.i_from_q.to_rows(),
        }
    }

    /// Writes the triplet to `out/<name>`: into a hidden temporary folder first, renamed into
    /// place once every file is written, so a folder under its final name is always complete.
    pub fn write(&self, out: &Path) -> Result<PathBuf> {
        let name = self.frames.name();
        let dest = out.join(&name);
        let tmp = out.join(format!(".tmp-{name}-{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        }
        std::fs::create_dir_all(&tmp).map_err(|e| Error::io(&tmp, e))?;
        let result = (|| -> Result<()> {
            ply::write_ply(&tmp.join("P.ply"), &self.p)?;
            ply::write_ply(&tmp.join("Q.ply"), &self.q)?;
            image::write_rgb_png(&tmp.join("I.png"), &self.image)?;
            write_atomic(&tmp.join("gt.txt"), matrix::format_rigid(&self.gt).as_bytes())?;
            npy::write(&tmp.join("P_frustum.npy"), &self.p_frustum, &[self.p_frustum.len()])?;
            npy::write(&tmp.join("Q_frustum.npy"), &self.q_frustum, &[self.q_frustum.len()])?;
            npy::write(&tmp.join("P_overlap.npy"), &self.p_overlap, &[self.p_overlap.len()])?;
            npy::write(&tmp.join("Q_overlap.npy"), &self.q_overlap, &[self.q_overlap.len()])?;
            let pi: Vec<f32> = self.pi.iter().flatten().copied().collect();
            npy::write(&tmp.join("PI.npy"), &pi, &[self.pi.len(), 3])?;
            let px: Vec<f32> = self.pi_pixels.iter().flatten().copied().collect();
            npy::write(&tmp.join("PI_pixels.npy"), &px, &[self.pi_pixels.len(), 2])?;
            let meta = serde_json::to_string_pretty(&self.meta()).expect("meta serialises");
            write_atomic(&tmp.join("meta.json"), meta.as_bytes())
        })();
        if let Err(e) = result {
            let _ = std::fs::remove_dir_all(&tmp);
            return Err(e);
        }
        if dest.exists() {
            std::fs::remove_dir_all(&dest).map_err(|e| Error::io(&dest, e))?;
        }
        std::fs::rename(&tmp, &dest).map_err(|e| Error::io(&dest, e))?;
        Ok(dest)
    }
}

/// `manifest.json` of a triplet dataset.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DatasetManifest {
    pub format: String,
    pub version: u32,
    pub created_by: String,
    pub source: String,
    pub layout: Layout,
    /// The protocol (of the first gap, when there are several).
    pub protocol: Protocol,
    /// Every gap triplets were made at (`make-triplets --gap 80,100,...`).
    #[serde(default)]
    pub gaps: Vec<usize>,
    /// The overlap ratio range triplets were kept in (`make-triplets --overlap`), if any.
    #[serde(default)]
    pub overlap_range: Option<(f64, f64)>,
    /// Where each image came from: "between" (P + offset) or "random" (`make-triplets --image-frame random`).
    #[serde(default = "between")]
    pub image_frame: String,
    pub color_intrinsics: Intrinsics,
    pub depth_intrinsics: Intrinsics,
    /// Folder names of the triplets written.
    pub triplets: Vec<String>,
    /// Triplets that failed under `--skip-bad`, with the reason.
    pub skipped: Vec<Skipped>,
}

fn between() -> String {
    "between".into()
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Skipped {
    pub name: String,
    pub reason: String,
}

impl DatasetManifest {
    pub fn read(root: &Path) -> Result<DatasetManifest> {
        let path = root.join("manifest.json");
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let m: DatasetManifest =
            serde_json::from_str(&text).map_err(|e| Error::Invalid(format!("{}: not a triplet manifest ({e})", path.display())))?;
        if m.format != FORMAT || m.version != FORMAT_VERSION {
            return Err(Error::Invalid(format!(
                "{}: format {} v{} is not {FORMAT} v{FORMAT_VERSION}",
                path.display(),
                m.format,
                m.version
            )));
        }
        Ok(m)
    }

    pub fn write(&self, root: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).expect("manifest serialises");
        write_atomic(&root.join("manifest.json"), text.as_bytes())
    }
}

/// A triplet folder read back (what evaluation and tests need).
pub struct TripletFolder {
    pub dir: PathBuf,
    pub meta: TripletMeta,
    pub p: PointCloud,
    pub q: PointCloud,
    pub gt: Rigid,
    pub p_frustum: Vec<u8>,
    pub q_frustum: Vec<u8>,
    pub p_overlap: Vec<u8>,
    pub q_overlap: Vec<u8>,
}

impl TripletFolder {
    pub fn read(dir: &Path) -> Result<TripletFolder> {
        let meta_path = dir.join("meta.json");
        let text = std::fs::read_to_string(&meta_path).map_err(|e| Error::io(&meta_path, e))?;
        let meta: TripletMeta =
            serde_json::from_str(&text).map_err(|e| Error::Invalid(format!("{}: bad triplet meta ({e})", meta_path.display())))?;
        let labels = |n: &str| npy::read::<u8>(&dir.join(n)).map(|(d, _)| d);
        Ok(TripletFolder {
            p: ply::read_ply(&dir.join("P.ply"))?,
            q: ply::read_ply(&dir.join("Q.ply"))?,
            gt: matrix::read_rigid(&dir.join("gt.txt"), 1e-6)?,
            p_frustum: labels("P_frustum.npy")?,
            q_frustum: labels("Q_frustum.npy")?,
            p_overlap: labels("P_overlap.npy")?,
            q_overlap: labels("Q_overlap.npy")?,
            dir: dir.to_path_buf(),
            meta,
        })
    }
}
