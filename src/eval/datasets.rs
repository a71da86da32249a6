//! Where `imlove eval` gets its pairs: folders of (P, Q, I, gt) — the plain `pairs` layout or
//! `make-triplets` output — or triplets built on the fly from RGB-D sequences (7-Scenes, TUM,
//! Redwood, BundleFusion with its sequence split) by the paper's protocol.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use image::RgbImage;

use crate::data::labels::{overlap_labels, ratio};
use crate::data::synthetic::Rng;
use crate::data::triplets::{build, plan, DatasetManifest, Protocol, TripletFrames, TripletMeta};
use crate::error::{Error, Result};
use crate::geometry::neighbours::NeighbourIndex;
use crate::geometry::sampling::voxel_downsample;
use crate::geometry::{Intrinsics, PointCloud, Rigid};
use crate::io::image::read_rgb;
use crate::io::matrix::read_rigid;
use crate::io::ply::read_ply;
use crate::io::sequence::{Layout, OpenOptions, Sequence};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DatasetKind {
    /// DIR/<pair>/{P.ply, Q.ply, I.png, gt.txt}
    Pairs,
    /// make-triplets output (manifest.json + folders)
    Triplets,
    /// a 7-Scenes / 3DMatch RGB-D sequence folder
    SevenScenes,
    /// a TUM RGB-D sequence folder (needs --intrinsics)
    Tum,
    /// BundleFusion: a folder of sequences (sorted: 0-3 train, 4 val, 5-6 test) or one sequence
    Bundlefusion,
    /// a Redwood / Open3D sequence folder (image/, depth/, trajectory.log)
    Redwood,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    Train,
    Val,
    Test,
}

/// Which image a pair is registered with (the image ablation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageSource {
    /// The pair's own image (taken between P and Q).
    Own,
    /// The image of the pair half the dataset away (another pair's image, same weights).
    OtherPair,
    /// The colour image of a random frame of the whole source sequence (the paper's I6), fixed
    /// per pair.
    RandomFrame,
}

/// One pair ready to register.
pub struct PairData {
    pub p: PointCloud,
    pub q: PointCloud,
    pub image: RgbImage,
    pub gt: Rigid,
    /// Ground-truth overlap ratio: the smaller of P's and Q's (PREDATOR's, 0.05 m; plain pairs
    /// without a meta.json: P's).
    pub overlap: f64,
    /// Per point of P and of Q: 1 where the ground truth puts it in the image's frustum (triplets
    /// with their labels, and sequences).
    pub frustum: Option<(Vec<u8>, Vec<u8>)>,
}

enum Job {
    Folder(PathBuf),
    Sequence(usize, TripletFrames),
}

/// A list of named pairs and how to load each.
pub struct Dataset {
    jobs: Vec<(String, Job)>,
    sequences: Vec<Sequence>,
    protocol: Protocol,
    /// The sequence the pairs come from (triplets: the manifest's `source`), when known.
    source: Option<PathBuf>,
    /// `source`, opened the first time a random frame's image is asked for.
    source_sequence: OnceLock<Sequence>,
}

/// Overlap radius and voxel of the overlap ratio computed for plain pairs.
const OVERLAP_RADIUS: f32 = 0.05;
const OVERLAP_VOXEL: f32 = 0.025;

impl Dataset {
    pub fn open(
        kind: DatasetKind,
        root: &Path,
        protocol: &Protocol,
        split: Option<Split>,
        intrinsics: Option<Intrinsics>,
    ) -> Result<Dataset> {
        let mut jobs = Vec::new();
        let mut sequences = Vec::new();
        let mut source = None;
        match kind {
            DatasetKind::Pairs => {
                let mut dirs: Vec<PathBuf> = std::fs::read_dir(root)
                    .map_err(|e| Error::io(root, e))?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.join("gt.txt").is_file())
                    .collect();
                dirs.sort();
                if dirs.is_empty() {
                    return Err(Error::sequence(root, "no <pair>/gt.txt folders (pairs layout: <pair>/{P.ply,Q.ply,I.png,gt.txt})"));
                }
                for d in dirs {
                    jobs.push((d.file_name().unwrap().to_string_lossy().into_owned(), Job::Folder(d)));
                }
            }
            DatasetKind::Triplets => {
                let m = DatasetManifest::read(root)?;
                source = Some(PathBuf::from(&m.source));
                for name in m.triplets {
                    jobs.push((name.clone(), Job::Folder(root.join(name))));
                }
            }
            DatasetKind::SevenScenes | DatasetKind::Tum | DatasetKind::Bundlefusion | DatasetKind::Redwood => {
                let layout = match kind {
                    DatasetKind::SevenScenes => Layout::SevenScenes,
                    DatasetKind::Tum => Layout::Tum,
                    DatasetKind::Redwood => Layout::Redwood,
                    _ => Layout::Bundlefusion,
                };
                let roots = if kind == DatasetKind::Bundlefusion && !root.join("info.txt").is_file() {
                    bundlefusion_split(root, split.unwrap_or(Split::Test))?
                } else {
                    vec![root.to_path_buf()]
                };
                for r in roots {
                    let seq = Sequence::open(&r, &OpenOptions { layout: Some(layout), intrinsics, depth_scale: None })?;
                    let label = r.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                    for f in plan(&seq, protocol) {
                        jobs.push((format!("{label}/{}", f.name()), Job::Sequence(sequences.len(), f)));
                    }
                    sequences.push(seq);
                }
                if jobs.is_empty() {
                    return Err(Error::sequence(root, format!("no triplet fits the frame range with gap {}", protocol.gap)));
                }
            }
        }
        Ok(Dataset { jobs, sequences, protocol: protocol.clone(), source, source_sequence: OnceLock::new() })
    }

    /// The image pair `i` is registered with under `source` in place of its own; `None` for
    /// [`ImageSource::Own`] (the pair's image as loaded).
    pub fn image(&self, i: usize, source: ImageSource) -> Result<Option<RgbImage>> {
        match source {
            ImageSource::Own => Ok(None),
            ImageSource::OtherPair => {
                let j = (i + self.jobs.len() / 2) % self.jobs.len();
                match &self.jobs[j].1 {
                    Job::Folder(d) => read_rgb(&d.join("I.png")).map(Some),
                    Job::Sequence(s, f) => Ok(Some(self.sequences[*s].load_frame(f.i)?.color)),
                }
            }
            ImageSource::RandomFrame => {
                let seq = match &self.jobs[i].1 {
                    Job::Sequence(s, _) => &self.sequences[*s],
                    Job::Folder(_) => self.source_sequence()?,
                };
                let mut rng = Rng::new(i as u64 * 7919 + 13);
                read_rgb(&seq.frames[rng.index(seq.frames.len())].color).map(Some)
            }
        }
    }

    /// The source sequence of a triplet dataset, opened once.
    fn source_sequence(&self) -> Result<&Sequence> {
        if let Some(seq) = self.source_sequence.get() {
            return Ok(seq);
        }
        let src = self
            .source
            .as_ref()
            .ok_or_else(|| Error::Invalid("a random frame's image needs the source sequence (triplets with a manifest)".into()))?;
        let seq = Sequence::open(src, &OpenOptions::default())?;
        Ok(self.source_sequence.get_or_init(|| seq))
    }

    pub fn len(&self) -> usize {
        self.jobs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.jobs.is_empty()
    }

    pub fn name(&self, i: usize) -> &str {
        &self.jobs[i].0
    }

    /// Loads pair `i` (files read, or the triplet built from its frames).
    pub fn load(&self, i: usize) -> Result<PairData> {
        match &self.jobs[i].1 {
            Job::Folder(d) => {
                let p = read_ply(&d.join("P.ply"))?;
                let q = read_ply(&d.join("Q.ply"))?;
                let image = read_rgb(&d.join("I.png"))?;
                let gt = read_rigid(&d.join("gt.txt"), 1e-4)?;
                let meta = std::fs::read_to_string(d.join("meta.json")).ok().and_then(|t| serde_json::from_str::<TripletMeta>(&t).ok());
                let overlap = match meta {
                    Some(m) => m.overlap.p.min(m.overlap.q),
                    None => overlap_ratio(&p, &q, &gt),
                };
                let labels = |name: &str| crate::io::npy::read::<u8>(&d.join(name)).ok().map(|(v, _)| v);
                let frustum = labels("P_frustum.npy").zip(labels("Q_frustum.npy"));
                Ok(PairData { p, q, image, gt, overlap, frustum })
            }
            Job::Sequence(s, f) => {
                let t = build(&self.sequences[*s], &self.protocol, *f)?;
                let overlap = ratio(&t.p_overlap).min(ratio(&t.q_overlap));
                Ok(PairData { p: t.p, q: t.q, image: t.image, gt: t.gt, overlap, frustum: Some((t.p_frustum, t.q_frustum)) })
            }
        }
    }
}

/// PREDATOR's overlap ratio of P (on 2.5 cm voxels, 5 cm radius).
pub fn overlap_ratio(p: &PointCloud, q: &PointCloud, gt: &Rigid) -> f64 {
    let (pv, qv) = (voxel_downsample(p, OVERLAP_VOXEL), voxel_downsample(q, OVERLAP_VOXEL));
    let index = NeighbourIndex::new(&qv.points);
    ratio(&overlap_labels(&pv.points, gt, &index, OVERLAP_RADIUS))
}

/// Overlap labels of points sampled from P and from Q (e.g. the network's points): 1 where the
/// ground truth brings the point within the overlap radius of the other cloud (on 2.5 cm voxels,
/// as [`overlap_ratio`]).
pub fn sample_overlap_labels(pair: &PairData, p_points: &[[f32; 3]], q_points: &[[f32; 3]]) -> (Vec<u8>, Vec<u8>) {
    let (pv, qv) = (voxel_downsample(&pair.p, OVERLAP_VOXEL), voxel_downsample(&pair.q, OVERLAP_VOXEL));
    let (pi, qi) = (NeighbourIndex::new(&pv.points), NeighbourIndex::new(&qv.points));
    (overlap_labels(p_points, &pair.gt, &qi, OVERLAP_RADIUS), overlap_labels(q_points, &pair.gt.inverse(), &pi, OVERLAP_RADIUS))
}

/// BundleFusion's split over the sequence folders of `root`, sorted by name: 0-3 train,
/// 4 validation, 5-6 test.
fn bundlefusion_split(root: &Path, split: Split) -> Result<Vec<PathBuf>> {
    let mut seqs: Vec<PathBuf> = std::fs::read_dir(root)
        .map_err(|e| Error::io(root, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("info.txt").is_file())
        .collect();
    seqs.sort();
    let range = match split {
        Split::Train => 0..4,
        Split::Val => 4..5,
        Split::Test => 5..7,
    };
    let chosen: Vec<PathBuf> = seqs.into_iter().enumerate().filter(|(i, _)| range.contains(i)).map(|(_, p)| p).collect();
    if chosen.is_empty() {
        return Err(Error::sequence(root, format!("no BundleFusion sequences (folders with info.txt) for the {split:?} split")));
    }
    Ok(chosen)
}

/// The overlap sweep's input: removes random points of P's and of Q's overlap regions until
/// each cloud's overlap ratio is `target` (the paper's protocol for its 20%..80% groups).
/// Fails when a cloud's overlap is already below the target. `pair.overlap` becomes P's
/// overlap ratio after both removals (a little under the target).
pub fn reduce_overlap(pair: &mut PairData, target: f64, seed: u64) -> std::result::Result<(), String> {
    let mut rng = Rng::new(seed);
    let inv = pair.gt.inverse();
    for (which, t) in [(0, pair.gt), (1, inv)] {
        let (src, dst) = if which == 0 { (&pair.p, &pair.q) } else { (&pair.q, &pair.p) };
        let index = NeighbourIndex::new(&dst.points);
        let labels = overlap_labels(&src.points, &t, &index, OVERLAP_RADIUS);
        let n = labels.len() as f64;
        let n_ov = labels.iter().filter(|&&l| l == 1).count() as f64;
        if n_ov / n < target {
            return Err(format!("overlap {:.2} is already below the target {target:.2}", n_ov / n));
        }
        // (n_ov − k) / (n − k) = target.
        let k = ((n_ov - target * n) / (1.0 - target)).round().max(0.0) as usize;
        let mut ov: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == 1).collect();
        for i in (1..ov.len()).rev() {
            ov.swap(i, rng.index(i + 1));
        }
        let mut drop = vec![false; labels.len()];
        for &i in ov.iter().take(k) {
            drop[i] = true;
        }
        let keep: Vec<usize> = (0..labels.len()).filter(|&i| !drop[i]).collect();
        let reduced = src.select(&keep);
        if which == 0 {
            pair.p = reduced;
        } else {
            pair.q = reduced;
        }
    }
    // Removing Q's overlap points also takes neighbours from P's: record what is left.
    let index = NeighbourIndex::new(&pair.q.points);
    pair.overlap = ratio(&overlap_labels(&pair.p.points, &pair.gt, &index, OVERLAP_RADIUS));
    Ok(())
}

/// `pair`'s clouds cut to the points the ground truth puts in the image's frustum (the oracle of
/// where the photo looks); an error without labels or when they do not fit the clouds.
pub fn cut_to_true_frustum(pair: &mut PairData) -> std::result::Result<(), String> {
    let (lp, lq) = pair.frustum.as_ref().ok_or("no frustum labels for this pair (P_frustum.npy, Q_frustum.npy)")?;
    let cut = |c: &PointCloud, l: &[u8]| -> std::result::Result<PointCloud, String> {
        if l.len() != c.len() {
            return Err(format!("{} frustum labels for {} points", l.len(), c.len()));
        }
        let keep: Vec<usize> = (0..c.len()).filter(|&i| l[i] == 1).collect();
        let points = keep.iter().map(|&i| c.points[i]).collect();
        Ok(match &c.colors {
            Some(col) => PointCloud::with_colors(points, keep.iter().map(|&i| col[i]).collect()),
            None => PointCloud::new(points),
        })
    };
    let (p, q) = (cut(&pair.p, lp)?, cut(&pair.q, lq)?);
    (pair.p, pair.q) = (p, q);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_oracle_keeps_the_labelled_points_with_their_colours() {
        let cloud =
            |n: usize| PointCloud::with_colors((0..n).map(|i| [i as f32, 0.0, 1.0]).collect(), (0..n).map(|i| [i as u8; 3]).collect());
        let mut pair = PairData {
            p: cloud(4),
            q: cloud(3),
            image: RgbImage::new(1, 1),
            gt: Rigid::identity(),
            overlap: 0.1,
            frustum: Some((vec![0, 1, 1, 0], vec![1, 0, 1])),
        };
        cut_to_true_frustum(&mut pair).unwrap();
        assert_eq!(pair.p.points, vec![[1.0, 0.0, 1.0], [2.0, 0.0, 1.0]]);
        assert_eq!(pair.p.colors, Some(vec![[1; 3], [2; 3]]));
        assert_eq!(pair.q.points, vec![[0.0, 0.0, 1.0], [2.0, 0.0, 1.0]]);
        // Labels that do not fit the clouds, or none, are an error.
        pair.frustum = Some((vec![1; 5], vec![1; 2]));
        assert!(cut_to_true_frustum(&mut pair).unwrap_err().contains("5 frustum labels for 2 points"));
        pair.frustum = None;
        assert!(cut_to_true_frustum(&mut pair).unwrap_err().contains("no frustum labels"));
    }
}
