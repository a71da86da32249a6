//! The photo-pose candidate of a pair, computed at most once: beside the network (on a side
//! thread) when it is always wanted, or only once the estimate without it is verified below
//! [`PipelineOptions::photo_gate`](super::PipelineOptions::photo_gate).

use image::RgbImage;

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
}

/// The photo-pose candidate: already computed, or computed when first asked for.
// One per pair, never moved in a loop: the candidate is not boxed.
#[allow(clippy::large_enum_variant)]
pub(super) enum PhotoPath<'a> {
    /// No photo, or the photo pose is off.
    Off,
    /// Computed beside the network.
    Ready(Result<PhotoCandidate, NoPhotoPose>),
    /// To compute when the estimate without it is unsure; then `Ready`.
    Gated { p: &'a PointCloud, q: &'a PointCloud, image: &'a RgbImage, voxel: f32, grid: GridShift, up: [ViewUp; 2], gate: f64 },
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
        let PhotoPath::Gated { p, q, image, voxel, grid, up, gate } = *self else { return None };
        *self = PhotoPath::Ready(if confidence < gate {
            photo_candidate(p, q, image, voxel, grid, up).map_err(NoPhotoPose::from)
        } else {
            Err(NoPhotoPose::Sure { confidence, gate })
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
    fn a_gated_photo_pose_is_computed_only_under_the_gate() {
        // Colourless clouds: computing the photo pose says so, so the outcome tells whether it ran.
        let cloud = PointCloud { points: vec![[0.0, 0.0, 1.0]; 10], colors: None };
        let image = RgbImage::new(64, 48);
        let gated = || PhotoPath::Gated {
            p: &cloud,
            q: &cloud,
            image: &image,
            voxel: 0.025,
            grid: GridShift::NONE,
            up: [ViewUp::Known; 2],
            gate: 0.9,
        };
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
