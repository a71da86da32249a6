//! The registration loop (the manifest's `inference` section, mirrored by the Python package's
//! `imlove.infer.register`): encode and fuse both clouds with the image; for each direction
//! (P→Q and Q→P) run the iterations — stage 1 (frustum) selection, the second fusion and
//! stage 2 (overlap) selection, soft correspondences, weighted Kabsch, move the source — and
//! keep the direction with the lower weighted residual.

use std::time::Instant;

use serde::Serialize;

use crate::geometry::kabsch::weighted_kabsch;
use crate::geometry::se3::{Rigid, RigidExt};
use crate::model::graphs::{Features, Graphs, ImageFeatures, OverlapOutput};
use crate::model::ModelError;
use crate::pipeline::correspondence::{mutual_nearest, soft_targets};
use crate::pipeline::indices::EncoderInputs;
use crate::pipeline::stages::{probability, select};

/// Correspondences closer than this after the estimate count as inliers for the confidence.
pub const INLIER_DISTANCE: f64 = 0.1;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    PToQ,
    QToP,
}

/// One iteration of one direction.
#[derive(Debug, Clone, Serialize)]
pub struct Iteration {
    /// This iteration's step and the composed transform so far (source to target).
    pub step: [[f64; 4]; 4],
    pub total: [[f64; 4]; 4],
    pub residual: f64,
    pub stage1_src: usize,
    pub stage2_src: usize,
    pub stage2_tgt: usize,
    #[serde(skip)]
    pub stage2_src_idx: Vec<usize>,
    #[serde(skip)]
    pub stage2_tgt_idx: Vec<usize>,
    #[serde(skip)]
    pub weights: Vec<f64>,
    #[serde(skip)]
    pub inlier_weight: f64,
    /// The final correspondences: source points in the source's own frame, their soft targets.
    #[serde(skip)]
    pub corr_src: Vec<[f64; 3]>,
    #[serde(skip)]
    pub corr_tgt: Vec<[f64; 3]>,
    #[serde(skip)]
    pub overlap_prob_src: Vec<(usize, f64)>,
    #[serde(skip)]
    pub overlap_prob_tgt: Vec<(usize, f64)>,
}

#[derive(Debug, Clone, Serialize)]
pub struct DirectionResult {
    pub direction: Direction,
    /// Source to target.
    #[serde(skip)]
    pub transform: Rigid,
    pub residual: f64,
    pub iterations: Vec<Iteration>,
}

/// Seconds spent in each stage.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Timings {
    pub indices: f64,
    pub image_encoder: f64,
    pub point_encoder: f64,
    pub fusion: f64,
    pub overlap: f64,
    pub correspondence_kabsch: f64,
}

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
    /// Mutual nearest neighbours in descriptor space `(P point, Q point)`, each in its own frame:
    /// between all network points of P and of Q (the overlap graph run on the whole clouds: where
    /// stage 1 keeps few points, few true matches would remain), between the stage-1 points, and
    /// between the further match samples.
    pub matches: Vec<([f64; 3], [f64; 3])>,
    /// The fusion outputs of all network points of P and of Q (for the after-registration head).
    pub fused_p: Features,
    pub fused_q: Features,
    pub timings: Timings,
}

impl Registration {
    pub fn chosen_result(&self) -> &DirectionResult {
        self.directions.iter().find(|d| d.direction == self.chosen).expect("chosen exists")
    }
}

struct Cloud<'a> {
    points: &'a [[f32; 3]],
    inputs: EncoderInputs,
    fused: Features,
    frustum: Vec<f64>,
}

fn secs(t: Instant) -> f64 {
    t.elapsed().as_secs_f64()
}

/// The mutual nearest neighbours of an overlap call's descriptors as point pairs `(P point, Q
/// point)`: `p_at(i)` and `q_at(j)` give the points of its rows.
fn point_matches(ov: &OverlapOutput, p_at: impl Fn(usize) -> [f32; 3], q_at: impl Fn(usize) -> [f32; 3]) -> Vec<([f64; 3], [f64; 3])> {
    let as64 = |x: [f32; 3]| x.map(|c| c as f64);
    mutual_nearest(&ov.desc_p, &ov.desc_q).into_iter().map(|(i, j, _)| (as64(p_at(i)), as64(q_at(j)))).collect()
}

/// Registers `p` to `q` (both already sampled to at most the model's N points) with the
/// normalised image tensor (`None` for an image-less model). `inputs` may pass precomputed
/// encoder inputs (e.g. from a parity fixture); otherwise they are computed here.
/// `match_samples` are further samples `(P', Q')` of the same two clouds, sampled like `p` and
/// `q`: each pair is encoded, fused and matched as the whole clouds are, and its mutual matches
/// join [`Registration::matches`] (more candidate matches at the density the network was trained
/// on). They do not change the network's own estimate.
pub fn register(
    graphs: &mut Graphs,
    p: &[[f32; 3]],
    q: &[[f32; 3]],
    image: Option<&[f32]>,
    inputs: Option<(EncoderInputs, EncoderInputs)>,
    match_samples: &[(Vec<[f32; 3]>, Vec<[f32; 3]>)],
) -> Result<Registration, ModelError> {
    let mut tm = Timings::default();
    let inf = graphs.manifest.inference.clone();
    let t0 = Instant::now();
    let (ip, iq) = match inputs {
        Some(x) => x,
        None => (EncoderInputs::new(p, &graphs.manifest.points), EncoderInputs::new(q, &graphs.manifest.points)),
    };
    tm.indices = secs(t0);
    let t0 = Instant::now();
    let img: Option<ImageFeatures> = match image {
        Some(x) => graphs.image_features(x)?,
        None if graphs.manifest.uses_image => {
            return Err(ModelError::Run { graph: "image_encoder".into(), detail: "this model needs an image".into() })
        }
        None => None,
    };
    tm.image_encoder = secs(t0);
    let encode_fuse =
        |g: &mut Graphs, pts: &[[f32; 3]], idx: &EncoderInputs, tm: &mut Timings| -> Result<(Features, Vec<f64>), ModelError> {
            let t0 = Instant::now();
            let f = g.encode(pts, idx)?;
            tm.point_encoder += secs(t0);
            let t0 = Instant::now();
            let (fused, logits) = g.fuse(&f, img.as_ref())?;
            tm.fusion += secs(t0);
            Ok((fused, logits.iter().map(probability).collect()))
        };
    let (fp, prp) = encode_fuse(graphs, p, &ip, &mut tm)?;
    let (fq, prq) = encode_fuse(graphs, q, &iq, &mut tm)?;
    let clouds = [Cloud { points: p, inputs: ip, fused: fp, frustum: prp }, Cloud { points: q, inputs: iq, fused: fq, frustum: prq }];
    // The first iteration of both directions sees the same two stage-1 sets, so one overlap call
    // serves both (its outputs swapped for Q→P).
    let stage1: Vec<Vec<usize>> = clouds.iter().map(|c| select(&c.frustum, inf.stage1.threshold, inf.stage1.min_points)).collect();
    let t0 = Instant::now();
    let first_overlap = graphs.overlap(&clouds[0].fused.select(&stage1[0]), &clouds[1].fused.select(&stage1[1]))?;
    tm.overlap += secs(t0);
    let t0 = Instant::now();
    let whole = graphs.overlap(&clouds[0].fused, &clouds[1].fused)?;
    tm.overlap += secs(t0);
    // Mutual descriptor matches between all network points, between the stage-1 points (the
    // first iteration's overlap call) and between each further sample pair; a pair found twice
    // counts double when hypotheses are scored.
    let t0 = Instant::now();
    let mut matches = point_matches(&whole, |i| p[i], |j| q[j]);
    matches.extend(point_matches(&first_overlap, |i| p[stage1[0][i]], |j| q[stage1[1][j]]));
    tm.correspondence_kabsch += secs(t0);
    for (ps, qs) in match_samples {
        let t0 = Instant::now();
        let (ips, iqs) = (EncoderInputs::new(ps, &graphs.manifest.points), EncoderInputs::new(qs, &graphs.manifest.points));
        tm.indices += secs(t0);
        let (fps_, _) = encode_fuse(graphs, ps, &ips, &mut tm)?;
        let (fqs, _) = encode_fuse(graphs, qs, &iqs, &mut tm)?;
        let t0 = Instant::now();
        let ov = graphs.overlap(&fps_, &fqs)?;
        tm.overlap += secs(t0);
        let t0 = Instant::now();
        matches.extend(point_matches(&ov, |i| ps[i], |j| qs[j]));
        tm.correspondence_kabsch += secs(t0);
    }
    // The first iteration's overlap output for each source cloud, taken by its direction.
    let mut first_by_src = [Some(first_overlap.clone()), Some(first_overlap.swapped())];
    let mut directions = Vec::new();
    for (dir, s, t) in [(Direction::PToQ, 0usize, 1usize), (Direction::QToP, 1, 0)] {
        let (src, tgt) = (&clouds[s], &clouds[t]);
        let tgt_pts: Vec<[f64; 3]> = tgt.points.iter().map(|x| x.map(|c| c as f64)).collect();
        let s_t = &stage1[t];
        let fused_t = tgt.fused.select(s_t);
        let mut cur: Vec<[f64; 3]> = src.points.iter().map(|x| x.map(|c| c as f64)).collect();
        let mut total = Rigid::identity();
        let mut iters = Vec::new();
        for it in 0..inf.iterations {
            let (fused_s, prob_s) = if it == 0 {
                (src.fused.clone(), src.frustum.clone())
            } else {
                let pts32: Vec<[f32; 3]> = cur.iter().map(|x| x.map(|c| c as f32)).collect();
                encode_fuse(graphs, &pts32, &src.inputs.rotated(&total.rotation.to_rotation_matrix()), &mut tm)?
            };
            let s_s = select(&prob_s, inf.stage1.threshold, inf.stage1.min_points);
            let ov = if it == 0 {
                first_by_src[s].take().expect("one first iteration per direction")
            } else {
                let t0 = Instant::now();
                let ov = graphs.overlap(&fused_s.select(&s_s), &fused_t)?;
                tm.overlap += secs(t0);
                ov
            };
            let t0 = Instant::now();
            let po_s: Vec<f64> = ov.logits_p.iter().map(probability).collect();
            let po_t: Vec<f64> = ov.logits_q.iter().map(probability).collect();
            let ls = select(&po_s, inf.stage2.threshold, inf.stage2.min_points);
            let lt = select(&po_t, inf.stage2.threshold, inf.stage2.min_points);
            let tgt_sel: Vec<[f64; 3]> = lt.iter().map(|&j| tgt_pts[s_t[j]]).collect();
            let targets = soft_targets(&ov.desc_p.select(&ls), &ov.desc_q.select(&lt), &tgt_sel, inf.temperature);
            let w: Vec<f64> = ls.iter().map(|&i| po_s[i]).collect();
            let src_sel: Vec<[f64; 3]> = ls.iter().map(|&i| cur[s_s[i]]).collect();
            // A degenerate set (e.g. every weight underflowing to 0) keeps the current estimate
            // for this step; its zero inlier weight then reports zero confidence.
            let step = weighted_kabsch(&src_sel, &targets, &w).unwrap_or_else(|_| Rigid::identity());
            let (mut res_sum, mut w_sum, mut inl) = (0.0, 0.0, 0.0);
            for i in 0..src_sel.len() {
                let m = step * nalgebra::Point3::from(src_sel[i]);
                let d = ((m.x - targets[i][0]).powi(2) + (m.y - targets[i][1]).powi(2) + (m.z - targets[i][2]).powi(2)).sqrt();
                res_sum += w[i] * d;
                w_sum += w[i];
                if d < INLIER_DISTANCE {
                    inl += w[i];
                }
            }
            let back = total.inverse();
            let corr_src: Vec<[f64; 3]> = src_sel.iter().map(|x| (back * nalgebra::Point3::from(*x)).coords.into()).collect();
            for x in cur.iter_mut() {
                let m = step * nalgebra::Point3::from(*x);
                *x = [m.x, m.y, m.z];
            }
            total = step * total;
            tm.correspondence_kabsch += secs(t0);
            iters.push(Iteration {
                step: step.to_rows(),
                total: total.to_rows(),
                residual: if w_sum > 1e-12 { res_sum / w_sum } else { f64::INFINITY },
                stage1_src: s_s.len(),
                stage2_src: ls.len(),
                stage2_tgt: lt.len(),
                stage2_src_idx: ls.iter().map(|&i| s_s[i]).collect(),
                stage2_tgt_idx: lt.iter().map(|&j| s_t[j]).collect(),
                weights: w,
                corr_src,
                corr_tgt: targets,
                inlier_weight: inl / w_sum.max(1e-12),
                overlap_prob_src: s_s.iter().zip(&po_s).map(|(&i, &p)| (i, p)).collect(),
                overlap_prob_tgt: s_t.iter().zip(&po_t).map(|(&j, &p)| (j, p)).collect(),
            });
        }
        let residual = iters.last().expect("at least one iteration").residual;
        directions.push(DirectionResult { direction: dir, transform: total, residual, iterations: iters });
    }
    let chosen = if directions[0].residual <= directions[1].residual { Direction::PToQ } else { Direction::QToP };
    let best = directions.iter().find(|d| d.direction == chosen).unwrap();
    let transform = if chosen == Direction::PToQ { best.transform } else { best.transform.inverse() };
    let last = best.iterations.last().unwrap();
    let (np, nq) = (p.len(), q.len());
    let mut overlap_prob_p = vec![0.0; np];
    let mut overlap_prob_q = vec![0.0; nq];
    let (src_probs, tgt_probs) = match chosen {
        Direction::PToQ => (&mut overlap_prob_p, &mut overlap_prob_q),
        Direction::QToP => (&mut overlap_prob_q, &mut overlap_prob_p),
    };
    for &(i, pr) in &last.overlap_prob_src {
        src_probs[i] = pr;
    }
    for &(j, pr) in &last.overlap_prob_tgt {
        tgt_probs[j] = pr;
    }
    let (ns, nt) = (last.stage2_src as f64, last.stage2_tgt as f64);
    let estimated_overlap = match chosen {
        Direction::PToQ => (ns / np as f64, nt / nq as f64),
        Direction::QToP => (nt / np as f64, ns / nq as f64),
    };
    let confidence = last.inlier_weight;
    let [cp, cq] = clouds;
    Ok(Registration {
        transform,
        chosen,
        frustum_prob_p: cp.frustum,
        frustum_prob_q: cq.frustum,
        overlap_prob_p,
        overlap_prob_q,
        estimated_overlap,
        confidence,
        directions,
        matches,
        fused_p: cp.fused,
        fused_q: cq.fused,
        timings: tm,
    })
}
