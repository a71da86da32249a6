//! The final estimate for one pair of clouds: prepare the inputs, run the network's
//! registration, then (robust estimator) score the candidates — the network's soft-SVD
//! estimate, RANSAC over its final soft correspondences, RANSAC over the pooled descriptor
//! matches — on one yardstick and keep the best, optionally refine by ICP, and predict the
//! overlap after registration. `register` and `eval` both call [`register_pair`].

use std::time::Instant;

use image::RgbImage;

use crate::geometry::icp::{point_to_plane, IcpOptions, IcpResult};
use crate::geometry::sampling::{voxel_downsample_shifted, GridShift};
use crate::geometry::se3::{rotation_angle_deg, RigidExt};
use crate::geometry::viewpoint::SensorPose;
use crate::geometry::{PointCloud, Rigid};
use crate::model::{Graphs, ModelError};
use crate::network::aligned_overlap::{aligned_overlap, AlignedOverlap};
use crate::network::learned_matches::further_samples;
use crate::network::prepare::{draw_grid, image_tensor, resize_image, sample_cloud_drawn, Sampled};
use crate::network::register::{add_sample_matches, register, Direction, Registration, INLIER_DISTANCE};
use crate::registration::checkers::{EdgeLength, MaxRotation, RotationMeasure};
use crate::registration::correspondences::{Correspondences, RegistrationResult};
use crate::registration::dense::interpolate;
use crate::registration::fpfh::{fpfh_cloud, fpfh_matches, FpfhCloud, FpfhOptions};
use crate::registration::ransac::{ransac, ransac_with_prior, Ransac, RansacCriteria, RansacOutcome, Sampling};

use crate::photo::{PhotoCandidate, ViewUp};

use super::photo_path::{photo_candidate_on, NoPhotoPose, PhotoPath};
use super::sensor_frame::{FrameTrial, HalfTurnTrial, SensorFrames};
use std::cell::OnceCell;

use super::verification::{agree, confidence, features, Evidence, IndexedOverlap, MatchSets, OverlapCheck, LIKELY_WRONG_BELOW, VERIFIER};

/// How the final transform is estimated from the network's correspondences.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Estimator {
    /// The paper's: weighted SVD over the soft correspondences.
    Soft,
    /// Also RANSAC candidates; keeps the one that explains the most pooled matches.
    Robust,
}

/// Which correspondences the robust estimator's RANSAC candidates come from and are scored on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Features {
    /// The network's descriptors: the pooled mutual matches of its points and match samples.
    Learned,
    /// FPFH on the 5 cm voxel clouds (Open3D's definition), mutual matches, guided by the
    /// network's predicted overlap (see [`PipelineOptions::overlap_guide`]).
    Fpfh,
    /// Both match sets: each gives a RANSAC candidate, all are scored on their union.
    Both,
}

/// How the robust estimator's candidates are compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Selection {
    /// By the fraction of the pooled matches (learned and FPFH together) each brings within the
    /// inlier distance.
    Pooled,
    /// By the highest fraction each brings of one match set on its own, so that a large set of
    /// wrong matches cannot outvote a small right one.
    PerSet,
    /// By the mean of the fractions each brings of the match sets: every set weighs the same,
    /// whatever its size.
    Balanced,
    /// By the overlap each makes of the clouds themselves (5 cm voxels): the mean of P's and Q's
    /// fractions of points within 7.5 cm of the other cloud.
    Overlap,
    /// By the verifier's probability that it is right, from every piece of evidence
    /// ([`super::verification`]); the confidence is the calibrated one of the kept candidate
    /// ([`super::verification::confidence`]).
    Verified,
}

/// Refinement of the kept estimate on the clouds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refine {
    None,
    Icp,
}

/// How a pair is registered (the CLI's `PipelineArgs` convert into this).
#[derive(Clone, Debug)]
pub struct PipelineOptions {
    /// Voxel size (metres) the clouds are averaged on before sampling.
    pub voxel: f32,
    pub estimator: Estimator,
    pub refine: Refine,
    /// Voxel size (metres) of the clouds ICP runs on (0 = every point).
    pub icp_voxel: f32,
    /// RANSAC hypotheses over the pooled descriptor matches.
    pub ransac_iterations: usize,
    /// RANSAC over the matches stops once an all-inlier sample has been drawn with this
    /// probability, given the best inlier fraction so far (Open3D's rule; 1 = never early).
    pub ransac_confidence: f64,
    /// Robust candidates turn by at most this many degrees (180 = any rotation).
    pub max_rotation: f64,
    /// A rotation prior (degrees): beside each RANSAC's best candidate, its best one turning by
    /// at most this much is a candidate too (at or above `max_rotation`: no such candidates).
    pub rotation_prior: f64,
    /// Samples of each cloud the descriptors are matched on: the network's and this many minus
    /// one further ones.
    pub match_samples: usize,
    pub features: Features,
    pub selection: Selection,
    /// FPFH matching keeps this fraction of each cloud's voxel points, those with the highest
    /// predicted overlap (the network's stage-1 x stage-2 score carried to every point); 1 = all
    /// points, the network plays no part in the matches.
    pub overlap_guide: f64,
    /// Where the photo looks, as an extra source of candidates: FPFH matching is run a second
    /// time among each cloud's 5 cm voxel points whose stage-1 frustum probability (carried from
    /// the network's points) is at least this (at least [`MIN_GUIDED_POINTS`] of them), and its
    /// RANSAC gives candidates beside the uncut clouds'. 0 = no such candidates.
    pub frustum_cut: f64,
    /// Where the photo was taken, as a candidate: the photo's pose in each cloud from keypoint
    /// matches with the cloud's colours seen from its sensor, composed into T
    /// ([`crate::photo`]; clouds with colours, each a single view in its sensor's frame).
    pub photo_pose: bool,
    /// With the verified selection, the photo-pose candidate is computed only when the estimate
    /// without it has a confidence under this (1 = always, beside the network).
    pub photo_gate: f64,
    /// Where each cloud's sensor is taken to be ([`SensorChoice`]).
    pub sensor: SensorChoice,
    /// Where a sensor was found and the estimate in the found frames has a calibrated confidence
    /// under this, the pair is also registered with that sensor turned by a half turn (0 = never,
    /// 1 = always).
    pub half_turn_gate: f64,
    /// Which draw of the clouds' samples and of RANSAC's hypotheses the pair is registered with:
    /// the voxel grid every cloud is averaged on ([`crate::network::prepare::draw_grid`]), the
    /// farthest point samplings' start points ([`crate::network::prepare::draw_start`]) and every
    /// RANSAC's seed. 0 is the default; every draw is as good a registration, and the
    /// spread of results across draws says how repeatable they are (docs/results.md).
    pub draw: u64,
    /// Where the estimate has a calibrated confidence under this, the pair is registered again
    /// with the next draw ([`PipelineOptions::draw`] + 1) and the more confident estimate kept
    /// (0 = never, 1 = always).
    pub redraw_gate: f64,
    /// The photo pose runs on a one-thread pool of its own rather than on the pool every part of
    /// the pipeline shares: where several pairs are registered at once on the same cores (`eval
    /// --jobs` and pyimlove's `register_many(jobs=..)` above 1 set it), so that one pair's photo
    /// pose does not hold up the other pairs' work queued behind it (docs/speed.md). The same
    /// result either way.
    pub photo_on_one_thread: bool,
    /// With the verified selection and further match samples: the network's own sample is
    /// matched and its estimate verified first; where that confidence is at least this, it is
    /// kept and the further samples, the photo pose and the rest are skipped (1 = never; nor
    /// where the photo pose is always computed). A pair that goes on gets what it gets without
    /// the first pass.
    pub first_pass_gate: f64,
}

impl PipelineOptions {
    /// Whether a pair (with an image or not) is registered with a first pass: the robust
    /// estimator, the verified selection and learned matches with further samples to skip, a
    /// gate under 1, and a photo pose that is gated (or off, or without a photo).
    pub fn first_pass_applies(&self, image: bool) -> bool {
        let photo_always = self.photo_pose && image && self.photo_gate >= 1.0;
        self.estimator == Estimator::Robust
            && self.selection == Selection::Verified
            && self.first_pass_gate < 1.0
            && self.match_samples > 1
            && self.features != Features::Fpfh
            && !photo_always
    }
}

/// Where a cloud's sensor is taken to be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorChoice {
    /// At the origin where it sees the cloud; else found ([`SensorFrames`]), the pair registered
    /// in the found frames and as given, the more confident estimate kept (the verified
    /// selection; otherwise the found frames').
    Auto,
    /// At the origin where it sees the cloud; else found, the pair registered in the found frames
    /// alone.
    Found,
    /// At the origin: every cloud taken as in its sensor's frame.
    Origin,
}

/// The default [`PipelineOptions::photo_gate`]. With the confidence refitted on what the default
/// keeps (lower than the one before on the sure pairs), 0.9 computes the photo pose on about as
/// many validation pairs as 0.95 did before; on draw 0's records (`python -m imlove.draws refit`)
/// it registers as many as 0.95 as they are and 2 fewer of 561 moved (docs/results.md).
pub const PHOTO_GATE: f64 = 0.9;

/// The default [`PipelineOptions::first_pass_gate`]: on every validation split, as they are and
/// moved, the first pass verified at least 0.98 was right wherever it stopped (0.95 stopped 3
/// moved pairs wrongly; docs/results.md).
pub const FIRST_PASS_GATE: f64 = 0.98;

impl Default for PipelineOptions {
    /// The defaults of `register` and `eval` (the CLI's flags default to these; a test checks).
    fn default() -> PipelineOptions {
        PipelineOptions {
            voxel: 0.025,
            estimator: Estimator::Robust,
            refine: Refine::None,
            icp_voxel: 0.01,
            ransac_iterations: 50_000,
            ransac_confidence: 0.999,
            max_rotation: 180.0,
            rotation_prior: 90.0,
            match_samples: 4,
            features: Features::Both,
            selection: Selection::Verified,
            overlap_guide: 1.0,
            frustum_cut: 0.0,
            photo_pose: true,
            photo_gate: PHOTO_GATE,
            half_turn_gate: HALF_TURN_GATE,
            sensor: SensorChoice::Auto,
            draw: 0,
            redraw_gate: REDRAW_GATE,
            photo_on_one_thread: false,
            first_pass_gate: FIRST_PASS_GATE,
        }
    }
}

/// Everything `register` computes for one pair (shared with `eval`).
pub struct PairResult {
    pub registration: Registration,
    /// Whether a robust estimate replaced the network's soft-SVD one.
    pub robust_kept: bool,
    /// With the verified selection, the calibrated probability that the kept estimate is right
    /// ([`super::verification::confidence`]);
    /// with the other rules, the kept estimate's score under the rule (the pooled rule: the
    /// fraction of pooled descriptor matches within INLIER_DISTANCE); with the soft estimator, the
    /// soft correspondences' weighted inlier fraction.
    pub confidence: f64,
    /// Whether `confidence` is the calibrated probability (the verified selection's).
    pub calibrated: bool,
    pub transform: Rigid,
    /// The robust estimator's candidates, the network's estimate first, each with its evidence
    /// (empty with the soft estimator or too few matches).
    pub candidates: Vec<Candidate>,
    /// With [`PipelineOptions::frustum_cut`]: how many of P's and Q's 5 cm voxel points the
    /// estimated frustum kept for the frustum candidates' matches.
    pub frustum_points: Option<(usize, usize)>,
    /// With [`PipelineOptions::photo_pose`] and an image: the photo-pose candidate, or why there
    /// is none (not needed, with the gate).
    pub photo: Option<Result<PhotoCandidate, NoPhotoPose>>,
    pub refined: Option<IcpResult>,
    /// The after-registration overlap head's probabilities under `transform` (models with it).
    pub overlap: Option<AlignedOverlap>,
    pub p_points: Vec<[f32; 3]>,
    pub q_points: Vec<[f32; 3]>,
    pub seconds_total: f64,
    pub seconds_prepare: f64,
    /// The further samples' farthest-point sampling (while the network runs).
    pub seconds_samples: f64,
    /// The FPFH features of both clouds (computed while the network runs, so not part of the
    /// total's critical path unless the network finishes first).
    pub seconds_fpfh: f64,
    /// The robust estimator's matching, RANSAC runs and scoring.
    pub seconds_robust: f64,
    pub seconds_icp: f64,
    pub seconds_overlap: f64,
    /// P's and Q's sensors: where each cloud was seen from, found where it is not in its sensor's
    /// frame. The network's and the photo's internals stay in those frames; the transforms and
    /// points above are in the clouds' own.
    pub sensors: SensorFrames,
    /// Finding the sensors (part of the total; with a sensor found, the total holds both
    /// registrations).
    pub seconds_sensors: f64,
    /// Where the first draw was unsure: the next draw's confidence, and whether it was kept.
    pub redraw: Option<Redraw>,
    /// With [`PipelineOptions::first_pass_gate`] in play: whether the first pass stopped the pair.
    pub first_pass: Option<FirstPass>,
}

/// The first pass's outcome ([`PipelineOptions::first_pass_gate`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FirstPass {
    /// The network's own sample was verified at least the gate, and the rest skipped.
    pub stopped: bool,
}

/// The pair registered again with the next draw ([`PipelineOptions::redraw_gate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Redraw {
    /// The confidence of the estimate the next draw made.
    pub confidence: f64,
    /// Whether it was kept (it was the more confident).
    pub kept: bool,
}

impl PairResult {
    /// Fractions of P's and Q's network points predicted in the overlap: after registration
    /// where the model has that head, else the last stage-2 selection's.
    pub fn estimated_overlap(&self) -> (f64, f64) {
        self.overlap.as_ref().map_or(self.registration.estimated_overlap, |o| o.ratios())
    }

    /// Whether a gate of trying again (`--redraw-gate`, `--half-turn-gate`) opens: the confidence
    /// is calibrated and under `gate`, or the gate is 1 (always).
    pub fn unsure_under(&self, gate: f64) -> bool {
        self.calibrated && (self.confidence < gate || gate >= 1.0)
    }

    /// With a calibrated confidence: whether the estimate is likely wrong (below
    /// [`LIKELY_WRONG_BELOW`]).
    pub fn likely_wrong(&self) -> Option<bool> {
        self.calibrated.then_some(self.confidence < LIKELY_WRONG_BELOW)
    }

    /// Per network point of P and of Q: the overlap probabilities shown in outputs.
    pub fn overlap_probs(&self) -> (&[f64], &[f64]) {
        match &self.overlap {
            Some(o) => (&o.prob_p, &o.prob_q),
            None => (&self.registration.overlap_prob_p, &self.registration.overlap_prob_q),
        }
    }
}

/// Where a candidate transform comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CandidateSource {
    /// The network's soft-SVD estimate.
    Network,
    /// RANSAC over the chosen direction's final soft correspondences.
    SoftRansac,
    /// RANSAC over the learned descriptor matches.
    Learned,
    /// Its best hypothesis within the rotation prior.
    LearnedPrior,
    /// RANSAC over the FPFH matches.
    Fpfh,
    /// Its best hypothesis within the rotation prior.
    FpfhPrior,
    /// RANSAC over the FPFH matches among the points in the estimated frustum of the photo.
    FpfhFrustum,
    /// Its best hypothesis within the rotation prior.
    FpfhFrustumPrior,
    /// The photo's poses in P and in Q, composed.
    PhotoPose,
    /// The same at another field of view ([`PhotoCandidate::others`]; [`photo_candidates`]).
    PhotoPoseOther,
    /// The photo-pose candidate polished by point-to-plane ICP on the verifier's clouds
    /// ([`IndexedOverlap::polished`]).
    PhotoPosePolished,
}

/// One candidate of the robust estimator.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub source: CandidateSource,
    pub transform: Rigid,
    pub evidence: Evidence,
    /// Whether it is the kept estimate.
    pub kept: bool,
}

/// The default [`PipelineOptions::half_turn_gate`]: where the estimate in the found frames has a
/// confidence under this, the pair is also registered with a found sensor turned by a half turn
/// ([`SensorFrames::half_turned`]), and the more confident estimate kept. On the moved validation
/// pairs, trying it always gains 13 pairs and loses 2 (both found at 0.996 or more); under 0.99,
/// the 13 and none lost, with the turn tried on 66% of the pairs with a sensor found
/// (docs/results.md).
pub const HALF_TURN_GATE: f64 = 0.99;

/// The default [`PipelineOptions::redraw_gate`]: where the estimate's confidence is under this,
/// the pair is registered again with the next draw of the samples and RANSAC's seeds, and the
/// more confident estimate kept (docs/results.md, "A second draw where unsure").
pub const REDRAW_GATE: f64 = 0.9;

/// Registers one pair from already loaded inputs with draw [`PipelineOptions::draw`]
/// ([`register_drawn`]) and, where its calibrated confidence is under
/// [`PipelineOptions::redraw_gate`], again with the next draw, keeping the more confident
/// estimate (ties: the first) and saying so in [`PairResult::redraw`].
pub fn register_pair(
    graphs: &mut Graphs,
    p: &PointCloud,
    q: &PointCloud,
    image: Option<&RgbImage>,
    opts: &PipelineOptions,
) -> Result<PairResult, ModelError> {
    let t0 = Instant::now();
    let first = register_drawn(graphs, p, q, image, opts)?;
    if !first.unsure_under(opts.redraw_gate) {
        return Ok(first);
    }
    let again = register_drawn(graphs, p, q, image, &PipelineOptions { draw: opts.draw.wrapping_add(1), ..opts.clone() })?;
    let redraw = Redraw { confidence: again.confidence, kept: again.confidence > first.confidence };
    let kept = if redraw.kept { again } else { first };
    Ok(PairResult { redraw: Some(redraw), seconds_total: t0.elapsed().as_secs_f64(), ..kept })
}

/// Registers one pair with one draw, in their sensors' frames ([`SensorFrames`]): where a cloud
/// is not in its own, in the frames found for it (and, where unsure there, with a found sensor
/// turned by a half turn: [`HALF_TURN_GATE`]), with every transform and point of the result given
/// back in the clouds' own frames; with [`SensorChoice::Auto`] and the verified selection also as
/// given, keeping the more confident estimate.
fn register_drawn(
    graphs: &mut Graphs,
    p: &PointCloud,
    q: &PointCloud,
    image: Option<&RgbImage>,
    opts: &PipelineOptions,
) -> Result<PairResult, ModelError> {
    let t0 = Instant::now();
    let mut sensors = if opts.sensor == SensorChoice::Origin { SensorFrames::given() } else { SensorFrames::find(p, q) };
    let seconds_sensors = t0.elapsed().as_secs_f64();
    if !sensors.any_estimated() {
        let r = register_in_sensor_frames(graphs, p, q, image, opts, t0, [ViewUp::Known; 2])?;
        return Ok(PairResult { sensors, seconds_sensors, ..r });
    }
    let found = register_in_found_frames(graphs, p, q, image, opts, &sensors, t0)?;
    let found = also_half_turned(graphs, p, q, image, opts, &mut sensors, found)?;
    if !found.calibrated || opts.sensor == SensorChoice::Found {
        return Ok(PairResult { sensors, seconds_sensors, seconds_total: t0.elapsed().as_secs_f64(), ..found });
    }
    let given = register_in_sensor_frames(graphs, p, q, image, opts, Instant::now(), [ViewUp::Known; 2])?;
    sensors.trial = Some(FrameTrial { found: found.confidence, given: given.confidence });
    let kept = if sensors.registered_in_found() { found } else { given };
    Ok(PairResult { sensors, seconds_sensors, seconds_total: t0.elapsed().as_secs_f64(), ..kept })
}

/// `found`, the estimate in the found frames, against the one made with a found sensor turned by
/// a half turn ([`SensorFrames::half_turned`]) where `found` is calibrated and its confidence
/// under [`PipelineOptions::half_turn_gate`]: the more confident (ties: `found`), `sensors`
/// turned with it and the trial recorded in them.
fn also_half_turned(
    graphs: &mut Graphs,
    p: &PointCloud,
    q: &PointCloud,
    image: Option<&RgbImage>,
    opts: &PipelineOptions,
    sensors: &mut SensorFrames,
    found: PairResult,
) -> Result<PairResult, ModelError> {
    if !found.unsure_under(opts.half_turn_gate) {
        return Ok(found);
    }
    let turned_sensors = sensors.half_turned();
    let turned = register_in_found_frames(graphs, p, q, image, opts, &turned_sensors, Instant::now())?;
    let kept = turned.confidence > found.confidence;
    sensors.half_turn = Some(HalfTurnTrial { confidence: turned.confidence, kept });
    if !kept {
        return Ok(found);
    }
    (sensors.p, sensors.q) = (turned_sensors.p, turned_sensors.q);
    Ok(turned)
}

/// [`register_in_sensor_frames`] on the clouds moved into the `sensors` found, the result given
/// back in the clouds' own frames.
fn register_in_found_frames(
    graphs: &mut Graphs,
    p: &PointCloud,
    q: &PointCloud,
    image: Option<&RgbImage>,
    opts: &PipelineOptions,
    sensors: &SensorFrames,
    t0: Instant,
) -> Result<PairResult, ModelError> {
    let (ps, qs) = sensors.into_sensor_frames(p, q);
    let up = |s: &SensorPose| if s.estimated { ViewUp::EitherWay } else { ViewUp::Known };
    let mut r = register_in_sensor_frames(graphs, &ps, &qs, image, opts, t0, [up(&sensors.p), up(&sensors.q)])?;
    r.transform = sensors.back(&r.transform);
    r.registration.transform = sensors.back(&r.registration.transform);
    for d in &mut r.registration.directions {
        d.transform = match d.direction {
            Direction::PToQ => sensors.back(&d.transform),
            Direction::QToP => sensors.back(&d.transform.inverse()).inverse(),
        };
    }
    for c in &mut r.candidates {
        c.transform = sensors.back(&c.transform);
    }
    if let Some(Ok(c)) = &mut r.photo {
        c.transform = sensors.back(&c.transform);
    }
    if let Some(icp) = &mut r.refined {
        icp.transform = sensors.back(&icp.transform);
    }
    r.p_points = sensors.p.pose.apply_all(&r.p_points);
    r.q_points = sensors.q.pose.apply_all(&r.q_points);
    Ok(r)
}

/// `t` refined on the clouds as `opts.refine` says: (the transform, ICP's result where it ran).
fn refined(p: &PointCloud, q: &PointCloud, t: Rigid, opts: &PipelineOptions, grid: GridShift) -> (Rigid, Option<IcpResult>) {
    match opts.refine {
        Refine::None => (t, None),
        Refine::Icp => {
            let (ps, qs) = (voxel_downsample_shifted(p, opts.icp_voxel, grid), voxel_downsample_shifted(q, opts.icp_voxel, grid));
            let r = point_to_plane(&ps.points, &qs.points, &t, &IcpOptions::default());
            (r.transform, Some(r))
        }
    }
}

/// The further samples of `sampled` (P's and Q's) drawn and their matches added to
/// `registration` (the seconds the drawing took in `seconds`).
fn add_further_samples(
    graphs: &mut Graphs,
    registration: &mut Registration,
    (sp, sq): (&Sampled, &Sampled),
    n: usize,
    opts: &PipelineOptions,
    seconds: &mut f64,
) -> Result<(), ModelError> {
    let t = Instant::now();
    let samples = further_samples(sp, sq, n, opts.match_samples);
    *seconds = t.elapsed().as_secs_f64();
    add_sample_matches(graphs, registration, &samples)
}

/// The first pass ([`PipelineOptions::first_pass_gate`]): the estimate `choose` makes of the
/// network sample's `registration` without the photo pose, kept where it is verified at least
/// the gate (the photo path then says why it was skipped); otherwise `more` adds the further
/// samples' matches to the registration and `choose` makes the pipeline's estimate as without a
/// first pass.
fn first_pass_then_the_rest(
    graphs: &mut Graphs,
    registration: &mut Registration,
    photo: &mut PhotoPath,
    opts: &PipelineOptions,
    choose: impl Fn(&Registration, &mut PhotoPath) -> Option<Choice>,
    more: impl FnOnce(&mut Graphs, &mut Registration) -> Result<(), ModelError>,
) -> Result<(Option<Choice>, FirstPass), ModelError> {
    let sure = choose(registration, &mut PhotoPath::Off).filter(|c| c.confidence >= opts.first_pass_gate);
    let Some(choice) = sure else {
        more(graphs, registration)?;
        return Ok((choose(registration, photo), FirstPass { stopped: false }));
    };
    if !matches!(photo, PhotoPath::Off) {
        *photo = PhotoPath::Ready(Err(NoPhotoPose::FirstPass { confidence: choice.confidence, gate: opts.first_pass_gate }));
    }
    Ok((Some(choice), FirstPass { stopped: true }))
}

/// Registers one pair whose clouds are in their sensors' frames; `t0` is when the pair began.
/// `up` says which views are known to be the same way up as the photo (a found sensor's only up
/// to a half turn); where one is not, the rotation limit and prior are measured on the view axes,
/// else by the rotations' angles.
fn register_in_sensor_frames(
    graphs: &mut Graphs,
    p: &PointCloud,
    q: &PointCloud,
    image: Option<&RgbImage>,
    opts: &PipelineOptions,
    t0: Instant,
    up: [ViewUp; 2],
) -> Result<PairResult, ModelError> {
    let measure = if up.contains(&ViewUp::EitherWay) { RotationMeasure::ViewAxis } else { RotationMeasure::Angle };
    // 1. Inputs: both clouds voxelised and sampled to the model's N, the image resized and
    // normalised, further samples for the matches.
    let n = graphs.manifest.points.num_points;
    let grid = draw_grid(opts.draw);
    let (sp, sq) = rayon::join(|| sample_cloud_drawn(p, opts.voxel, n, opts.draw), || sample_cloud_drawn(q, opts.voxel, n, opts.draw));
    let tensor = match (&graphs.manifest.image, image) {
        (Some(spec), Some(img)) if graphs.manifest.uses_image => Some(image_tensor(&resize_image(img, spec), spec)),
        _ => None,
    };
    let robust = opts.estimator == Estimator::Robust;
    let seconds_prepare = t0.elapsed().as_secs_f64();
    // 2. The network's registration. Meanwhile, on other threads (they need nothing of the
    // network's): the further samples for the matches, the FPFH features of both 5 cm voxel
    // clouds with, unless the network's overlap guides them, their matches, and the clouds the
    // candidates are verified on.
    let fpfh_wanted = robust && matches!(opts.features, Features::Fpfh | Features::Both);
    let photo_wanted = robust && opts.photo_pose;
    let gated = opts.photo_gate < 1.0 && opts.selection == Selection::Verified;
    // With a first pass the further samples are drawn only for a pair that goes on.
    let first_pass = opts.first_pass_applies(image.is_some());
    let (registration, side, mut seconds_samples) = std::thread::scope(|s| {
        let samples = (robust && !first_pass).then(|| {
            s.spawn(|| {
                let t = Instant::now();
                (further_samples(&sp, &sq, n, opts.match_samples), t.elapsed().as_secs_f64())
            })
        });
        let fpfh = fpfh_wanted.then(|| s.spawn(move || fpfh_side(p, q, grid, opts)));
        let clouds = robust.then(|| s.spawn(|| OverlapCheck::new(p, q, grid)));
        let photo = match image {
            Some(img) if photo_wanted && !gated => Some(s.spawn(move || photo_candidate_on(p, q, img, grid, up, opts))),
            _ => None,
        };
        let mut seconds_samples = 0.0;
        let extra = || {
            let Some(samples) = samples else { return Vec::new() };
            let (extra, seconds) = samples.join().expect("the sampling thread does not panic");
            seconds_samples = seconds;
            extra
        };
        let colors = (sp.colors.as_deref(), sq.colors.as_deref());
        let registration = register(graphs, &sp.points, &sq.points, colors, tensor.as_deref(), None, extra);
        let fpfh = fpfh.map(|h| h.join().expect("the FPFH thread does not panic"));
        let photo = photo.map(|h| h.join().expect("the photo's thread does not panic"));
        (registration, (fpfh, clouds.map(|h| h.join().expect("the overlap check's thread does not panic")), photo), seconds_samples)
    });
    let (side, clouds, photo) = side;
    let mut registration = registration?;
    // 3. The kept estimate among the candidates.
    let t1 = Instant::now();
    let seconds_fpfh = side.as_ref().map_or(0.0, |s| s.seconds);
    let FpfhSets { all: fpfh, in_frustum: frustum_matches, frustum_points } =
        fpfh_sets(side.map(|s| s.work), &registration, &sp.points, &sq.points, opts);
    let mut photo = match (photo, image) {
        (Some(found), _) => PhotoPath::Ready(found.map_err(NoPhotoPose::from)),
        (None, Some(image)) if photo_wanted => PhotoPath::Gated { p, q, image, grid, up, opts },
        _ => PhotoPath::Off,
    };
    let (indexed, shared) = (clouds.as_ref().map(OverlapCheck::indexed), OnceCell::new());
    let choose = |registration: &Registration, photo: &mut PhotoPath| {
        choose_estimate(registration, (fpfh.as_ref(), frustum_matches.as_ref()), photo, indexed.as_ref(), opts, measure, &shared)
    };
    // (A first pass is made only with the robust estimator.)
    let (kept, first) = if first_pass {
        let t = &mut seconds_samples;
        let more = |graphs: &mut Graphs, registration: &mut Registration| add_further_samples(graphs, registration, (&sp, &sq), n, opts, t);
        let (kept, first) = first_pass_then_the_rest(graphs, &mut registration, &mut photo, opts, choose, more)?;
        (kept, Some(first))
    } else {
        (robust.then(|| choose(&registration, &mut photo)).flatten(), None)
    };
    let calibrated = kept.is_some() && opts.selection == Selection::Verified;
    let (network_t, confidence, robust_kept, candidates) = match kept {
        Some(Choice { kept, replaced, confidence, candidates }) => (kept.transform, confidence, replaced, candidates),
        None => (registration.transform, registration.confidence, false, Vec::new()),
    };
    let seconds_robust = t1.elapsed().as_secs_f64();
    // 4. ICP on the clouds.
    let t1 = Instant::now();
    let (transform, refined) = refined(p, q, network_t, opts, grid);
    let seconds_icp = t1.elapsed().as_secs_f64();
    // 5. The overlap after registration.
    let t1 = Instant::now();
    let overlap = aligned_overlap(graphs, &registration, &sp.points, &sq.points, &transform)?;
    let seconds_overlap = t1.elapsed().as_secs_f64();
    Ok(PairResult {
        overlap,
        seconds_overlap,
        transform,
        candidates,
        frustum_points,
        photo: photo.outcome(),
        robust_kept,
        calibrated,
        confidence,
        refined,
        p_points: sp.points,
        q_points: sq.points,
        seconds_total: t0.elapsed().as_secs_f64(),
        seconds_prepare,
        seconds_samples,
        seconds_fpfh,
        seconds_robust,
        seconds_icp,
        registration,
        sensors: SensorFrames::given(),
        seconds_sensors: 0.0,
        redraw: None,
        first_pass: first,
    })
}

/// The FPFH match sets: all of them (or those the overlap guide keeps), and those among the points
/// stage 1 puts in the photo's frustum (with [`PipelineOptions::frustum_cut`]; how many points of
/// P and Q it kept).
struct FpfhSets {
    all: Option<Correspondences>,
    in_frustum: Option<Correspondences>,
    frustum_points: Option<(usize, usize)>,
}

fn fpfh_sets(work: Option<FpfhWork>, reg: &Registration, p_points: &[[f32; 3]], q_points: &[[f32; 3]], opts: &PipelineOptions) -> FpfhSets {
    let (all, features) = match work {
        Some(FpfhWork::Matched { matches, features }) => (Some(matches), features),
        Some(FpfhWork::Features(fp, fq)) => {
            let keep = Keep::Fraction(opts.overlap_guide);
            let (gp, gq) =
                (most_overlapping(&fp, p_points, &reg.overlap_score_p, keep), most_overlapping(&fq, q_points, &reg.overlap_score_q, keep));
            (Some(fpfh_matches(&gp, &gq)), Some((fp, fq)))
        }
        Some(FpfhWork::Missing) | None => (None, None),
    };
    // Where the photo looks: the FPFH matches among the points stage 1 puts in its frustum.
    let cut = features.filter(|_| opts.frustum_cut > 0.0).map(|(fp, fq)| {
        let keep = Keep::AtLeast(opts.frustum_cut);
        let cp = most_overlapping(&fp, p_points, &reg.frustum_prob_p, keep);
        let cq = most_overlapping(&fq, q_points, &reg.frustum_prob_q, keep);
        ((cp.points.len(), cq.points.len()), fpfh_matches(&cp, &cq))
    });
    let frustum_points = cut.as_ref().map(|c| c.0);
    FpfhSets { all, in_frustum: cut.map(|c| c.1), frustum_points }
}

/// The robust estimator's choice: the kept result, whether a candidate replaced the network's
/// estimate, and every candidate with its evidence.
struct Choice {
    kept: RegistrationResult,
    replaced: bool,
    /// With the verified selection, [`confidence`] in the kept one; else its fitness.
    confidence: f64,
    candidates: Vec<Candidate>,
}

/// The robust estimator's choice: every candidate is measured on one yardstick (by default the
/// pooled matches, learned and FPFH; other rules: [`Selection`]), and one with a strictly higher
/// fitness than the network's soft-SVD estimate replaces it (a network estimate outside the
/// allowed rotations gives way to any candidate). The photo-pose candidate joins them when it is
/// ready, or (gated) when the verified choice without it is unsure. `None` when there are fewer
/// than 3 matches. The FPFH matches come as all of them and those in the frustum; `indexed` holds
/// the clouds the candidates are verified on, and `shared` the RANSAC runs a first pass and the
/// pass after it share.
fn choose_estimate(
    reg: &Registration,
    (fpfh, frustum): (Option<&Correspondences>, Option<&Correspondences>),
    photo: &mut PhotoPath,
    indexed: Option<&IndexedOverlap>,
    opts: &PipelineOptions,
    measure: RotationMeasure,
    shared: &OnceCell<SampleFree>,
) -> Option<Choice> {
    let learned = opts.features != Features::Fpfh;
    let joined;
    let yardstick = match (learned, fpfh) {
        (true, Some(f)) => {
            joined = reg.matches.joined(f);
            &joined
        }
        (false, Some(f)) => f,
        (_, None) => &reg.matches,
    };
    if yardstick.len() < 3 {
        return None;
    }
    let max_rotation = MaxRotation { degrees: opts.max_rotation, measure };
    let seeded = RansacCriteria { seed: opts.draw, ..RansacCriteria::default() };
    let on_soft = Ransac { max_rotation, ..Ransac::new(seeded, INLIER_DISTANCE) };
    let on_matches = Ransac {
        criteria: RansacCriteria { max_iterations: opts.ransac_iterations, confidence: opts.ransac_confidence, ..seeded },
        sampling: Sampling::EdgeLength(EdgeLength { tolerance: INLIER_DISTANCE }),
        ..on_soft
    };
    // RANSAC over the chosen direction's final soft correspondences (source to target), and
    // over the pooled matches (P to Q).
    let prior = (opts.rotation_prior < opts.max_rotation).then_some(MaxRotation { degrees: opts.rotation_prior, measure });
    let on_matches = Ransac { prior, ..on_matches };
    let hard = if learned { ransac_with_prior(&reg.matches, &on_matches) } else { RansacOutcome::default() };
    let on_fpfh = Ransac { criteria: RansacCriteria { max_iterations: FPFH_RANSAC_ITERATIONS, ..on_matches.criteria }, ..on_matches };
    // Those that do not depend on the further samples' matches, made once for both passes.
    let SampleFree { soft, classical, cut } = shared.get_or_init(|| {
        let last = reg.chosen_result().iterations.last().expect("an iteration");
        SampleFree {
            soft: ransac(&last.correspondences, &on_soft).map(|r| match reg.chosen {
                Direction::PToQ => r.transform,
                Direction::QToP => r.transform.inverse(),
            }),
            classical: fpfh.map_or_else(RansacOutcome::default, |f| ransac_with_prior(f, &on_fpfh)),
            cut: frustum.map_or_else(RansacOutcome::default, |f| ransac_with_prior(f, &on_fpfh)),
        }
    });
    let soft = *soft;
    // The match sets on their own, for the rules that weigh each set apart from its size.
    let mut sets: Vec<&Correspondences> = [learned.then_some(&reg.matches), fpfh].into_iter().flatten().filter(|m| m.len() >= 3).collect();
    if sets.is_empty() {
        sets.push(yardstick);
    }
    let measure = |t: Rigid| match opts.selection {
        Selection::Pooled => yardstick.evaluate(t, INLIER_DISTANCE),
        Selection::PerSet => sets
            .iter()
            .map(|m| m.evaluate(t, INLIER_DISTANCE))
            .reduce(|a, b| if b.fitness > a.fitness { b } else { a })
            .expect("at least the pooled matches"),
        Selection::Overlap => {
            let mut r = yardstick.evaluate(t, INLIER_DISTANCE);
            r.fitness = indexed.expect("the clouds for the overlap check").overlap(&t);
            r
        }
        Selection::Balanced => {
            let mut r = yardstick.evaluate(t, INLIER_DISTANCE);
            r.fitness = sets.iter().map(|m| m.inlier_fraction(&t, INLIER_DISTANCE)).sum::<f64>() / sets.len() as f64;
            r
        }
        Selection::Verified => unreachable!("the verifier measures all candidates together"),
    };
    let proposed = [
        (CandidateSource::SoftRansac, soft),
        (CandidateSource::Learned, hard.best.as_ref().map(|r| r.transform)),
        (CandidateSource::Fpfh, classical.best.as_ref().map(|r| r.transform)),
        (CandidateSource::LearnedPrior, prior_candidate(&hard)),
        (CandidateSource::FpfhPrior, prior_candidate(classical)),
        (CandidateSource::FpfhFrustum, cut.best.as_ref().map(|r| r.transform)),
        (CandidateSource::FpfhFrustumPrior, prior_candidate(cut)),
    ];
    let mut all = vec![(CandidateSource::Network, reg.transform)];
    all.extend(proposed.into_iter().filter_map(|(s, t)| t.map(|t| (s, t))));
    let sets = MatchSets { pooled: yardstick, learned: learned.then_some(&reg.matches), fpfh, inlier_distance: INLIER_DISTANCE };
    let judge = |all: &[(CandidateSource, Rigid)], photo: Option<&PhotoCandidate>| {
        verdict(all, photo, &sets, indexed, opts.selection, max_rotation, &measure)
    };
    if let Some(c) = photo.ready() {
        all.extend(photo_candidates(c.transform, &c.others, indexed));
    }
    let choice = judge(&all, photo.ready());
    // Gated paths exist only with the verified selection, whose confidence is calibrated.
    if let Some(c) = photo.when_unsure(choice.confidence) {
        all.extend(photo_candidates(c.transform, &c.others, indexed));
        return Some(judge(&all, Some(c)));
    }
    Some(choice)
}

/// The RANSAC runs of [`choose_estimate`] that need nothing of the further samples' matches (over
/// the network's soft correspondences, the FPFH matches and those in the frustum): a first pass
/// and the pass after it share them.
struct SampleFree {
    soft: Option<Rigid>,
    classical: RansacOutcome,
    cut: RansacOutcome,
}

/// At most this many of the photo-pose candidates at other fields of view join the candidates.
const PHOTO_OTHERS: usize = 4;

/// The photo pose polished on the clouds joins only where the polish turned it by less than this
/// (degrees): one that turns it further has left the pose (at 6% overlap it turned a right one
/// 29 degrees to a wrong alignment).
const POLISH_TURN_DEG: f64 = 10.0;

/// The photo-pose candidate `main`, its polish on the `clouds` ([`IndexedOverlap::polished`]) where
/// that stays the same pose ([`polish_stays`]), and up to [`PHOTO_OTHERS`] of its poses at other
/// fields of view (`others`, best first), each unlike it and the other poses kept (they do not
/// [`agree`]; the polish is not compared, so that the same others join with it as without).
fn photo_candidates(main: Rigid, others: &[Rigid], clouds: Option<&IndexedOverlap>) -> Vec<(CandidateSource, Rigid)> {
    let mut kept = vec![(CandidateSource::PhotoPose, main)];
    if let Some(polished) = clouds.and_then(|c| c.polished(&main)).filter(|t| polish_stays(&main, t)) {
        kept.push((CandidateSource::PhotoPosePolished, polished));
    }
    for &t in others {
        if kept.iter().filter(|c| c.0 == CandidateSource::PhotoPoseOther).count() >= PHOTO_OTHERS {
            break;
        }
        if !kept.iter().any(|&(s, k)| s != CandidateSource::PhotoPosePolished && agree(&k, &t)) {
            kept.push((CandidateSource::PhotoPoseOther, t));
        }
    }
    kept
}

/// Whether the photo pose `main` polished into `polished` stays the same pose: turned by less than
/// [`POLISH_TURN_DEG`].
fn polish_stays(main: &Rigid, polished: &Rigid) -> bool {
    rotation_angle_deg(&(main.rotation.inverse() * polished.rotation)) < POLISH_TURN_DEG
}

/// The choice among `all` candidates (the network's first): the evidence about each (with the
/// photo's support when there is a photo-pose candidate), measured by the selection rule.
fn verdict(
    all: &[(CandidateSource, Rigid)],
    photo: Option<&PhotoCandidate>,
    sets: &MatchSets,
    indexed: Option<&IndexedOverlap>,
    selection: Selection,
    max_rotation: MaxRotation,
    measure: &dyn Fn(Rigid) -> RegistrationResult,
) -> Choice {
    let yardstick = sets.pooled;
    let evidence: Vec<Evidence> = match indexed {
        Some(clouds) => {
            use rayon::prelude::*;
            // A polished photo pose is supported as far as the pose it was polished from.
            let support = |&(s, t): &(CandidateSource, Rigid)| {
                photo.map(|c| c.support(if s == CandidateSource::PhotoPosePolished { &c.transform } else { &t }))
            };
            all.par_iter().map(|c| Evidence { photo_support: support(c), ..sets.evidence(&c.1, clouds) }).collect()
        }
        None => Vec::new(),
    };
    let rows = (selection == Selection::Verified).then(|| {
        let with: Vec<(Rigid, Evidence)> = all.iter().map(|c| c.1).zip(evidence.iter().copied()).collect();
        features(&with)
    });
    let mut measured: Vec<RegistrationResult> = match &rows {
        Some(rows) => rows
            .iter()
            .zip(all)
            .map(|(x, &(_, t))| RegistrationResult { fitness: VERIFIER.probability(x), ..yardstick.evaluate(t, INLIER_DISTANCE) })
            .collect(),
        None => all.iter().map(|&(_, t)| measure(t)).collect(),
    };
    let network = measured.remove(0);
    let allowed = max_rotation.allows(&network.transform);
    let (kept, replaced, index) = choose(network, allowed, measured);
    let confidence = match &rows {
        Some(rows) => confidence(&rows[index.map_or(0, |k| k + 1)], kept.fitness),
        None => kept.fitness,
    };
    Choice { kept, replaced, confidence, candidates: candidates_of(all, evidence, index) }
}

/// The candidates (the network's first) with their evidence; `kept` is the index of the kept one
/// among the others (`None`: the network's).
fn candidates_of(all: &[(CandidateSource, Rigid)], evidence: Vec<Evidence>, kept: Option<usize>) -> Vec<Candidate> {
    all.iter()
        .zip(evidence)
        .enumerate()
        .map(|(k, (&(source, transform), evidence))| Candidate {
            source,
            transform,
            evidence,
            kept: if k == 0 { kept.is_none() } else { kept == Some(k - 1) },
        })
        .collect()
}

/// RANSAC's best hypothesis within the rotation prior, when it is not its best overall.
fn prior_candidate(o: &RansacOutcome) -> Option<Rigid> {
    let p = o.within_prior.as_ref()?;
    (o.best.as_ref().map(|b| b.transform) != Some(p.transform)).then_some(p.transform)
}

/// RANSAC hypotheses over the FPFH matches (a few hundred to a few thousand matches).
const FPFH_RANSAC_ITERATIONS: usize = 10_000;

/// At least this many voxel points of each cloud are kept for FPFH matching however small the
/// guide's fraction.
const MIN_GUIDED_POINTS: usize = 300;

/// What the FPFH thread hands back: the matches (with the features, when the frustum candidates
/// need them), or (when the network's overlap is to guide them) the features to match later;
/// `Missing` when either cloud has no features.
enum FpfhWork {
    Matched { matches: Correspondences, features: Option<(FpfhCloud, FpfhCloud)> },
    Features(FpfhCloud, FpfhCloud),
    Missing,
}

struct FpfhSide {
    work: FpfhWork,
    seconds: f64,
}

/// The FPFH features of both clouds with [`FpfhOptions::default`] on the voxel `grid` and, unless
/// the network's overlap guides them, their mutual matches (and the features too where the
/// frustum cut needs them).
fn fpfh_side(p: &PointCloud, q: &PointCloud, grid: GridShift, pipeline: &PipelineOptions) -> FpfhSide {
    let t0 = Instant::now();
    let (guided, keep_features) = (pipeline.overlap_guide < 1.0, pipeline.overlap_guide < 1.0 || pipeline.frustum_cut > 0.0);
    let opts = FpfhOptions { grid, ..FpfhOptions::default() };
    let (fp, fq) = rayon::join(|| fpfh_cloud(p, &opts), || fpfh_cloud(q, &opts));
    let work = match (fp, fq) {
        (Ok(fp), Ok(fq)) if guided => FpfhWork::Features(fp, fq),
        (Ok(fp), Ok(fq)) => {
            let matches = fpfh_matches(&fp, &fq);
            FpfhWork::Matched { matches, features: keep_features.then_some((fp, fq)) }
        }
        _ => FpfhWork::Missing,
    };
    FpfhSide { work, seconds: t0.elapsed().as_secs_f64() }
}

/// Which of a cloud's points [`most_overlapping`] keeps.
#[derive(Clone, Copy, Debug)]
enum Keep {
    /// This fraction of them, the highest scores.
    Fraction(f64),
    /// Those scoring at least this.
    AtLeast(f64),
}

/// The points of `cloud` (with their features) that `keep` selects by the score interpolated from
/// the network points' `scores` ([`interpolate`]), and at least [`MIN_GUIDED_POINTS`] of them,
/// the highest; ties keep the earlier point, and the kept points stay in their order.
fn most_overlapping(cloud: &FpfhCloud, net_points: &[[f32; 3]], scores: &[f64], keep: Keep) -> FpfhCloud {
    let dense = interpolate(net_points, scores, &cloud.points);
    let n = cloud.points.len();
    let wanted = match keep {
        Keep::Fraction(f) => (n as f64 * f).ceil() as usize,
        Keep::AtLeast(s) => dense.iter().filter(|&&d| d >= s).count(),
    };
    let k = wanted.max(MIN_GUIDED_POINTS).min(n);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| dense[b].total_cmp(&dense[a]).then(a.cmp(&b)));
    order.truncate(k);
    order.sort_unstable();
    FpfhCloud { points: order.iter().map(|&i| cloud.points[i]).collect(), features: order.iter().map(|&i| cloud.features[i]).collect() }
}

/// The comparison of results measured on the same correspondences: the network's estimate is
/// kept unless a candidate has a strictly higher fitness, or unless it is not `allowed` (then the
/// first candidate replaces it, and later ones must beat that). Returns the kept result, whether
/// it is a candidate, and which.
fn choose(network: RegistrationResult, allowed: bool, candidates: Vec<RegistrationResult>) -> (RegistrationResult, bool, Option<usize>) {
    let (mut best, mut best_allowed, mut index) = (network, allowed, None);
    for (k, candidate) in candidates.into_iter().enumerate() {
        if !best_allowed || candidate.is_better_than(&best) {
            (best, best_allowed, index) = (candidate, true, Some(k));
        }
    }
    (best, index.is_some(), index)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{axis_angle, rigid};
    use nalgebra::Vector3;

    fn result(fitness: f64, x: f64) -> RegistrationResult {
        let transform = Rigid::translation(x, 0.0, 0.0);
        RegistrationResult { transform, fitness, inlier_rmse: 0.0, correspondences: Vec::new() }
    }

    #[test]
    fn photo_poses_at_other_fields_of_view_join_where_they_differ() {
        let turned = |deg: f64, x: f64| rigid(axis_angle([0.0, 0.0, 1.0], deg.to_radians()), Vector3::new(x, 0.0, 0.0));
        let main = turned(0.0, 0.0);
        // Like the main one (5 cm off), a 30 degree turn, like that turn, then five more turns.
        let others = [turned(0.0, 0.05), turned(30.0, 0.0), turned(32.0, 0.1), turned(60.0, 0.0), turned(90.0, 0.0)]
            .into_iter()
            .chain([120.0, 150.0, 180.0].map(|d| turned(d, 0.0)))
            .collect::<Vec<_>>();
        let kept = photo_candidates(main, &others, None);
        let sources: Vec<CandidateSource> = kept.iter().map(|c| c.0).collect();
        assert_eq!(
            sources,
            [CandidateSource::PhotoPose].into_iter().chain([CandidateSource::PhotoPoseOther; PHOTO_OTHERS]).collect::<Vec<_>>()
        );
        assert_eq!(kept.iter().skip(1).map(|c| c.1).collect::<Vec<_>>(), vec![others[1], others[3], others[4], others[5]]);
    }

    #[test]
    fn the_photo_pose_polished_on_the_clouds_joins_beside_it() {
        // A corner of a room seen twice; the photo pose 7 cm off.
        let p = crate::geometry::cloud::room_corner(40, 0.03);
        let truth = rigid(axis_angle([0.0, 0.0, 1.0], 0.3), Vector3::new(0.2, -0.1, 0.05));
        let q = PointCloud::new(truth.apply_all(&p.points));
        let check = OverlapCheck::new(&p, &q, crate::geometry::sampling::GridShift::NONE);
        let main = Rigid::translation(0.07, 0.0, 0.0) * truth;
        // A pose at another field of view like the polished one, unlike the main one.
        let other = Rigid::translation(-0.15, 0.0, 0.0) * truth;
        let kept = photo_candidates(main, &[other], Some(&check.indexed()));
        let sources: Vec<CandidateSource> = kept.iter().map(|c| c.0).collect();
        assert_eq!(sources, [CandidateSource::PhotoPose, CandidateSource::PhotoPosePolished, CandidateSource::PhotoPoseOther]);
        let (rre, rte) = crate::geometry::se3::isotropic_errors(&kept[1].1, &truth);
        assert!(rre < 0.5 && rte < 0.01, "polished {rre} deg, {rte} m off");
        // The others join as before: only the unpolished poses count as like them.
        assert!(agree(&kept[1].1, &other) && !agree(&main, &other));
        assert_eq!(kept[2].1, other);
        // A polish that turns the pose by 10 degrees or more has left it.
        let turned = |deg: f64| rigid(axis_angle([0.3, 1.0, 0.0], deg.to_radians()), Vector3::zeros()) * main;
        assert!(polish_stays(&main, &turned(9.0)) && !polish_stays(&main, &turned(11.0)));
    }

    #[test]
    fn the_frustum_cut_keeps_the_points_above_it_and_at_least_the_minimum() {
        // 1000 voxel points on a line; the network's points score 1 on the first half, 0 beyond.
        let cloud = FpfhCloud { points: (0..1000).map(|i| [i as f64 * 0.01, 0.0, 0.0]).collect(), features: vec![[0.0; 33]; 1000] };
        let net: Vec<[f32; 3]> = (0..100).map(|i| [i as f32 * 0.1, 0.0, 0.0]).collect();
        let scores: Vec<f64> = (0..100).map(|i| if i < 50 { 1.0 } else { 0.0 }).collect();
        let kept = most_overlapping(&cloud, &net, &scores, Keep::AtLeast(0.5));
        assert!((480..=520).contains(&kept.points.len()), "{} points", kept.points.len());
        assert!(kept.points.iter().all(|p| p[0] < 5.2));
        // Nothing above the cut: the minimum, the highest scores first.
        let kept = most_overlapping(&cloud, &net, &scores, Keep::AtLeast(2.0));
        assert_eq!(kept.points.len(), MIN_GUIDED_POINTS);
        assert!(kept.points.iter().all(|p| p[0] < 5.2));
        // A quarter is 250 points, under the minimum of 300.
        assert_eq!(most_overlapping(&cloud, &net, &scores, Keep::Fraction(0.25)).points.len(), MIN_GUIDED_POINTS);
    }

    #[test]
    fn a_candidate_must_beat_the_network_unless_the_network_turns_too_far() {
        // Ties keep the network's estimate; a strictly better candidate replaces it.
        assert!(!choose(result(0.4, 0.0), true, vec![result(0.4, 1.0)]).1);
        let (kept, replaced, _) = choose(result(0.4, 0.0), true, vec![result(0.3, 1.0), result(0.5, 2.0)]);
        assert!(replaced && kept.transform.translation.x == 2.0);
        // An estimate outside the allowed rotations gives way to the first candidate, however
        // poor; a later one must beat that candidate.
        let (kept, replaced, _) = choose(result(0.9, 0.0), false, vec![result(0.1, 1.0), result(0.1, 2.0)]);
        assert!(replaced && kept.transform.translation.x == 1.0);
        assert!(!choose(result(0.9, 0.0), false, Vec::new()).1);
    }
}
