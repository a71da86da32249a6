//! The photo-pose candidate of a pair, computed at most once: beside the network (on a side
//! thread) when it is always wanted, or only once the estimate without it is verified below
//! [`PipelineOptions::photo_gate`](super::PipelineOptions::photo_gate).

use image::RgbImage;

use super::PipelineOptions;
use crate::geometry::sampling::GridShift;
use crate::geometry::PointCloud;
use crate::photo::{photo_candidate, PhotoCandidate, PhotoSkip, ViewUp};

/// Why a pair has no photo-pose candidate.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum NoPhotoPose {
    #[error(transparent)]
    Skipped(#[from] PhotoSkip),
    /// The estimate without it was verified at `confidence`, at least the gate.
    #[error("not needed: the estimate without it was verified at {confidence:.2}, at least --photo-gate {gate}")]
    Sure { confidence: f64, gate: f64 },
    /// The first pass (the network's own sample) was verified at `confidence`, at least its gate.
    #[error("not needed: the first pass was verified at {confidence:.2}, at least --first-pass-gate {gate}")]
    FirstPass { confidence: f64, gate: f64 },
}

/// [`photo_candidate`] with the voxel size of `opts`, on the pool every part of the pipeline
/// shares or, with [`PipelineOptions::photo_on_one_thread`], on a one-thread pool of its own (the
/// shared pool where a pool cannot be made). The same candidate either way.
pub(super) fn photo_candidate_on(
    p: &PointCloud,
    q: &PointCloud,
    image: &RgbImage,
    grid: GridShift,
    up: [ViewUp; 2],
    opts: &PipelineOptions,
) -> Result<PhotoCandidate, PhotoSkip> {
    let own = opts.photo_on_one_thread.then(|| rayon::ThreadPoolBuilder::new().num_threads(1).build().ok()).flatten();
    match own {
        Some(pool) => pool.install(|| photo_candidate(p, q, image, opts.voxel, grid, up)),
        None => photo_candidate(p, q, image, opts.voxel, grid, up),
    }
}

/// The photo-pose candidate: already computed, or computed when first asked for.
// One per pair, never moved in a loop: the candidate is not boxed.
#[allow(clippy::large_enum_variant)]
pub(super) enum PhotoPath<'a> {
    /// No photo, or the photo pose is off.
    Off,
    /// Computed beside the network.
    Ready(Result<PhotoCandidate, NoPhotoPose>),
    /// To compute when the estimate without it is verified under `opts.photo_gate`; then `Ready`.
    Gated { p: &'a PointCloud, q: &'a PointCloud, image: &'a RgbImage, grid: GridShift, up: [ViewUp; 2], opts: &'a PipelineOptions },
}

impl PhotoPath<'_> {
    /// The candidate, if it was computed beside the network and found.
    pub fn ready(&self) -> Option<&PhotoCandidate> {
        match self {
            PhotoPath::Ready(Ok(c)) => Some(c),
            _ => None,
        }
    }

    /// A gated path's candidate, computed now if the estimate without it has the verified
    /// `confidence` under the gate (`None` when it has not, or there is no pose).
    pub fn when_unsure(&mut self, confidence: f64) -> Option<&PhotoCandidate> {
        let PhotoPath::Gated { p, q, image, grid, up, opts } = *self else { return None };
        *self = PhotoPath::Ready(if confidence < opts.photo_gate {
            photo_candidate_on(p, q, image, grid, up, opts).map_err(NoPhotoPose::from)
        } else {
            Err(NoPhotoPose::Sure { confidence, gate: opts.photo_gate })
        });
        self.ready()
    }

    /// What the pair's result reports: the candidate or why there is none (`None`: no photo, the
    /// photo pose off, or no robust choice was made).
    pub fn outcome(self) -> Option<Result<PhotoCandidate, NoPhotoPose>> {
        match self {
            PhotoPath::Ready(r) => Some(r),
            PhotoPath::Off | PhotoPath::Gated { .. } => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_photo_pose_on_a_thread_of_its_own_is_the_same() {
        use crate::geometry::se3::RigidExt;
        let p = crate::io::ply::read_ply(std::path::Path::new("examples/synthetic-room/P.ply")).expect("the shipped example");
        let colours = p.colors.as_ref().expect("colours");
        let view = crate::photo::render::render_from_sensor(&p.points, colours, 0.025, 640, 480).expect("a single view");
        let photo = RgbImage::from_fn(640, 480, |x, y| {
            let g = view.gray[view.index(x as usize, y as usize)];
            image::Rgb([g, g, g])
        });
        let turn = nalgebra::UnitQuaternion::from_euler_angles(0.0, 6f64.to_radians(), 0.0);
        let m = crate::geometry::Rigid::from_parts(nalgebra::Translation3::new(0.1, 0.0, 0.05), turn);
        let q = PointCloud { points: m.apply_all(&p.points), colors: p.colors.clone() };
        let up = [ViewUp::Known, ViewUp::EitherWay];
        let on = |one_thread: bool| {
            let opts = PipelineOptions { photo_on_one_thread: one_thread, ..PipelineOptions::default() };
            photo_candidate_on(&p, &q, &photo, GridShift::NONE, up, &opts).expect("a candidate")
        };
        let (shared, alone) = (on(false), on(true));
        assert_eq!((alone.transform, alone.summary, &alone.others), (shared.transform, shared.summary, &shared.others));
    }

    #[test]
    fn a_gated_photo_pose_is_computed_only_under_the_gate() {
        // Colourless clouds: computing the photo pose says so, so the outcome tells whether it ran.
        let cloud = PointCloud { points: vec![[0.0, 0.0, 1.0]; 10], colors: None };
        let image = RgbImage::new(64, 48);
        let opts = PipelineOptions { photo_gate: 0.9, ..PipelineOptions::default() };
        let gated = || PhotoPath::Gated { p: &cloud, q: &cloud, image: &image, grid: GridShift::NONE, up: [ViewUp::Known; 2], opts: &opts };
        let mut sure = gated();
        assert!(sure.when_unsure(0.95).is_none());
        let why = sure.outcome().expect("an outcome").unwrap_err();
        assert_eq!(why, NoPhotoPose::Sure { confidence: 0.95, gate: 0.9 });
        assert_eq!(why.to_string(), "not needed: the estimate without it was verified at 0.95, at least --photo-gate 0.9");
        let mut unsure = gated();
        assert!(unsure.when_unsure(0.5).is_none());
        assert_eq!(unsure.outcome().expect("an outcome").unwrap_err(), NoPhotoPose::Skipped(PhotoSkip::NoColours("P")));
        // A path computed beside the network is left as it is; one never asked reports nothing.
        let mut ready = PhotoPath::Ready(Err(NoPhotoPose::Skipped(PhotoSkip::NoPose)));
        assert!(ready.when_unsure(0.0).is_none());
        assert_eq!(ready.outcome().expect("an outcome").unwrap_err(), NoPhotoPose::Skipped(PhotoSkip::NoPose));
        assert!(gated().outcome().is_none());
    }
}
