//! `register --render` and `eval --render-dir`: the two-panel picture of a registered pair
//! (drawn by [`crate::render`]), saved as a PNG.

use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::error::{Error, Result};
use crate::geometry::sampling::voxel_downsample;
use crate::geometry::se3::isotropic_errors;
use crate::geometry::{PointCloud, Rigid};
use crate::io::image::write_rgb_png;
use crate::pipeline::PairResult;
use crate::render::{nearest_values, render_pair, PairScene, RenderOptions};

/// Clouds are drawn voxel-averaged on this grid (metres), at most [`MAX_DRAWN`] points each.
const DRAWN_VOXEL: f32 = 0.02;
const MAX_DRAWN: usize = 40_000;

fn drawn(cloud: &PointCloud) -> Vec<[f32; 3]> {
    let points = voxel_downsample(cloud, DRAWN_VOXEL).points;
    let step = points.len().div_ceil(MAX_DRAWN).max(1);
    points.into_iter().step_by(step).collect()
}

/// The picture of `r` for the clouds `p` and `q` it registered: the clouds, the estimate, the
/// predicted overlap (each point drawn takes the probability of its nearest network point) and
/// a legend with the estimated overlap and confidence; with `truth` (the pair's name and
/// ground-truth transform), a second line with the estimate's errors.
pub fn picture_of(r: &PairResult, p: &PointCloud, q: &PointCloud, truth: Option<(&str, &Rigid)>) -> RgbImage {
    let (prob_p, prob_q) = r.overlap_probs();
    let (p, q) = (drawn(p), drawn(q));
    let (overlap_p, overlap_q) = (nearest_values(&p, &r.p_points, prob_p), nearest_values(&q, &r.q_points, prob_q));
    let (ep, eq) = r.estimated_overlap();
    let mut legend = vec![format!("estimated overlap: P {:.0}%, Q {:.0}%   confidence {:.2}", ep * 100.0, eq * 100.0, r.confidence)];
    if let Some((name, gt)) = truth {
        let (rre, rte) = isotropic_errors(&r.transform, gt);
        legend.push(format!("{name}: rotation error {rre:.1} deg, translation error {rte:.2} m"));
    }
    let scene = PairScene { p: &p, q: &q, transform: r.transform, overlap_p: &overlap_p, overlap_q: &overlap_q, legend };
    render_pair(&scene, &RenderOptions::default())
}

/// Writes `img` to `path` as a PNG, atomically; a missing folder or a failed write is one error
/// naming `path`.
pub fn save_picture(path: &Path, img: &RgbImage) -> Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(Error::image(path, format!("cannot write the picture: folder {} does not exist", dir.display())));
    }
    write_rgb_png(path, img).map_err(|e| Error::image(path, format!("cannot write the picture: {e}")))
}

/// The file in `dir` for the picture of pair `name` (characters other than letters, digits,
/// `-`, `_` and `.` become `_`, so that `seq/frame` names stay one file).
pub fn picture_path(dir: &Path, name: &str) -> PathBuf {
    let safe: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    dir.join(format!("{safe}.png"))
}
