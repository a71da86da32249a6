//! The network's registration (the manifest's `inference` section, mirrored by the Python
//! package's `imlove.infer.register`), stage by stage; each stage lives in its own file.

use crate::geometry::se3::Rigid;
use crate::model::graphs::{Features, Graphs, ImageFeatures};
use crate::model::inputs::EncoderInputs;
use crate::model::ModelError;
use crate::network::direction::{choose_direction, Chosen};
use crate::network::encode::{encode_and_fuse, image_features, EncodedCloud};
use crate::network::frustum::in_frustum;
use crate::network::learned_matches::{point_matches, sample_matches, SamplePair};
use crate::network::point_colors::PointColors;
use crate::network::selection::probability;
use crate::network::soft_correspondences::register_direction;
pub use crate::network::soft_correspondences::Direction;
pub use crate::network::soft_correspondences::{DirectionResult, Iteration, INLIER_DISTANCE};
use crate::network::timings::timed;
pub use crate::network::timings::Timings;
use crate::registration::correspondences::Correspondences;

/// The result: T with T·P ≈ Q, and what led to it.
#[derive(Debug, Clone)]
pub struct Registration {
    pub transform: Rigid,
    pub chosen: Direction,
    pub directions: Vec<DirectionResult>,
    /// Per network point of P and Q: stage-1 probabilities.
    pub frustum_prob_p: Vec<f64>,
    pub frustum_prob_q: Vec<f64>,
    /// Per network point: stage-2 probabilities from the chosen direction's last iteration
    /// (0 for points outside the stage-1 set).
    pub overlap_prob_p: Vec<f64>,
    pub overlap_prob_q: Vec<f64>,
    /// Fraction of P's and Q's network points predicted in the overlap.
    pub estimated_overlap: (f64, f64),
    /// Weighted fraction of the final correspondences within [`INLIER_DISTANCE`].
    pub confidence: f64,
    /// Mutual nearest neighbours in descriptor space, P points to Q points, each in its own
    /// frame, weight 1: between all network points of P and of Q (the overlap graph run on the
    /// whole clouds: where stage 1 keeps few points, few true matches would remain), between the
    /// stage-1 points, and between the further match samples. A pair found twice counts twice.
    pub matches: Correspondences,
    /// Per network point of P and of Q: the overlap score that guides the dense back-end, the
    /// stage-1 (frustum) probability times the stage-2 head's overlap probability from the
    /// overlap graph on the whole clouds.
    pub overlap_score_p: Vec<f64>,
    pub overlap_score_q: Vec<f64>,
    /// The overlap heads' inputs for all network points of P and of Q (the overlap graph on the
    /// whole clouds), which the after-registration head reads.
    pub head_p: Features,
    pub head_q: Features,
    /// The image encoder's maps (`None` for an image-less model), which further samples are
    /// fused with ([`add_sample_matches`]).
    pub image_features: Option<ImageFeatures>,
    pub timings: Timings,
}

impl Registration {
    pub fn chosen_result(&self) -> &DirectionResult {
        self.directions.iter().find(|d| d.direction == self.chosen).expect("chosen exists")
    }
}

/// Registers `p` to `q` (both already sampled to at most the model's N points) with the
/// normalised image tensor (`None` for an image-less model). `colors` are the 8-bit colours of
/// `p`'s and `q`'s points (`None` for a cloud without; only models with point colours use them).
/// `inputs` may pass precomputed encoder inputs (e.g. from a parity fixture); otherwise they are
/// computed here.
/// `match_samples` gives further samples `(P', Q')` of the same two clouds, sampled like `p` and
/// `q` (asked for only when they are needed, so they may be drawn on another thread meanwhile):
/// each pair is encoded, fused and matched as the whole clouds are, and its mutual matches
/// join [`Registration::matches`] (more candidate matches at the density the network was trained
/// on). They do not change the network's own estimate.
pub fn register(
    graphs: &mut Graphs,
    p: &[[f32; 3]],
    q: &[[f32; 3]],
    colors: (PointColors, PointColors),
    image: Option<&[f32]>,
    inputs: Option<(EncoderInputs, EncoderInputs)>,
    match_samples: impl FnOnce() -> Vec<SamplePair>,
) -> Result<Registration, ModelError> {
    let mut registration = register_network_sample(graphs, p, q, colors, image, inputs)?;
    add_sample_matches(graphs, &mut registration, &match_samples())?;
    Ok(registration)
}

/// Appends the mutual matches of each further sample pair to [`Registration::matches`], after
/// those of the network's own sample ([`register`] with these samples gives the same
/// registration).
pub fn add_sample_matches(graphs: &mut Graphs, registration: &mut Registration, samples: &[SamplePair]) -> Result<(), ModelError> {
    let extra = sample_matches(graphs, samples, registration.image_features.as_ref(), &mut registration.timings)?;
    if !extra.is_empty() {
        registration.matches = registration.matches.joined(&Correspondences::from_pairs(&extra));
    }
    Ok(())
}

/// [`register`] without further samples: the network's own sample's registration and matches.
pub fn register_network_sample(
    graphs: &mut Graphs,
    p: &[[f32; 3]],
    q: &[[f32; 3]],
    colors: (PointColors, PointColors),
    image: Option<&[f32]>,
    inputs: Option<(EncoderInputs, EncoderInputs)>,
) -> Result<Registration, ModelError> {
    let mut tm = Timings::default();
    let inf = graphs.manifest.inference.clone();
    // 1. The point encoder's inputs (PointNet++ index tensors, normals, colours) and the image features.
    let spec = graphs.manifest.points.clone();
    let (ip, iq) = timed(&mut tm.indices, || {
        inputs.unwrap_or_else(|| (EncoderInputs::new(p, colors.0, &spec), EncoderInputs::new(q, colors.1, &spec)))
    });
    let img = image_features(graphs, image, &mut tm)?;
    // 2. Encoding and fusion with the image, per cloud; 3. stage 1: the points in the frustum.
    let mut encoded = Vec::with_capacity(2);
    for (points, inputs) in [(p, ip), (q, iq)] {
        let (fused, frustum) = encode_and_fuse(graphs, points, &inputs, img.as_ref(), &mut tm)?;
        let stage1 = in_frustum(&frustum, &inf.stage1);
        encoded.push(EncodedCloud { points, inputs, fused, frustum, stage1 });
    }
    let (cp, cq) = (&encoded[0], &encoded[1]);
    // 4. Stage 2's overlap graph on both stage-1 sets: the first iteration of both directions
    // sees the same two sets, so one call serves both (its outputs swapped for Q→P).
    let first = timed(&mut tm.overlap, || graphs.overlap(&cp.fused.select(&cp.stage1), &cq.fused.select(&cq.stage1)))?;
    // 5. The network sample's descriptor matches: all network points (the overlap graph on the
    // whole clouds) and the stage-1 points (the first overlap call).
    let whole = timed(&mut tm.overlap, || graphs.overlap(&cp.fused, &cq.fused))?;
    let matches = timed(&mut tm.correspondence_kabsch, || {
        let mut m = point_matches(&whole.nearest, |i| p[i], |j| q[j]);
        m.extend(point_matches(&first.nearest, |i| p[cp.stage1[i]], |j| q[cq.stage1[j]]));
        m
    });
    // 6. Soft correspondences and weighted Kabsch, iterated, in each direction.
    let p_to_q = register_direction(graphs, Direction::PToQ, (cp, cq), img.as_ref(), &inf, first.clone(), &mut tm)?;
    let q_to_p = register_direction(graphs, Direction::QToP, (cq, cp), img.as_ref(), &inf, first.swapped(), &mut tm)?;
    let directions = vec![p_to_q, q_to_p];
    // 7. The direction of lower residual gives T.
    let Chosen { direction, transform, overlap_prob_p, overlap_prob_q, estimated_overlap, confidence } =
        choose_direction(&directions, p.len(), q.len());
    let score = |frustum: &[f64], logits: &[[f32; 2]]| frustum.iter().zip(logits).map(|(f, l)| f * probability(l)).collect::<Vec<f64>>();
    let (overlap_score_p, overlap_score_q) = (score(&encoded[0].frustum, &whole.logits_p), score(&encoded[1].frustum, &whole.logits_q));
    let mut encoded = encoded.into_iter();
    let (cp, cq) = (encoded.next().expect("P"), encoded.next().expect("Q"));
    Ok(Registration {
        transform,
        chosen: direction,
        frustum_prob_p: cp.frustum,
        frustum_prob_q: cq.frustum,
        overlap_prob_p,
        overlap_prob_q,
        estimated_overlap,
        confidence,
        directions,
        matches: Correspondences::from_pairs(&matches),
        overlap_score_p,
        overlap_score_q,
        head_p: whole.head_p,
        head_q: whole.head_q,
        image_features: img,
        timings: tm,
    })
}
