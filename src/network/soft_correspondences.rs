//! Soft correspondences and weighted Kabsch for one direction (source → target), the paper's
//! estimate: each iteration re-encodes the moved source (after the first), selects its stage-1
//! points, runs stage 2 against the target's stage-1 points, gives each stage-2 source point a
//! soft target (the softmax(similarity / temperature)-weighted mean of the stage-2 target
//! points), solves weighted Kabsch with the source's overlap probabilities as weights, and moves
//! the source.

use serde::Serialize;

use crate::cpu::avx2_where_present;
use crate::geometry::se3::{transform_point, Rigid, RigidExt};
use crate::model::graphs::{Features, Graphs, ImageFeatures, OverlapOutput};
use crate::model::manifest::InferenceSpec;
use crate::model::ModelError;
use crate::network::encode::{encode_and_fuse, EncodedCloud};
use crate::network::frustum::in_frustum;
use crate::network::overlap::{in_overlap, Stage2};
use crate::network::timings::{timed, Timings};
use crate::registration::correspondences::Correspondences;

/// Correspondences closer than this after the estimate count as inliers (confidence, RANSAC,
/// the choice among estimates).
pub const INLIER_DISTANCE: f64 = 0.1;

/// Which cloud is moved onto which: P onto Q, or Q onto P.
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
    /// Weighted fraction of the correspondences within [`INLIER_DISTANCE`] after the step.
    #[serde(skip)]
    pub inlier_weight: f64,
    /// The soft correspondences: source points in the source's own frame, their soft targets,
    /// the source points' overlap probabilities as weights.
    #[serde(skip)]
    pub correspondences: Correspondences,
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

/// Descriptor similarity: Σ a_k b_k in f64, in four interleaved partial sums (which the
/// compiler vectorises). [`soft_targets`] computes the same sums four source rows at a time.
#[cfg(test)]
fn dot(a: &[f32], b: &[f32]) -> f64 {
    let mut acc = [0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| *x as f64 * *y as f64).sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            acc[k] += x[k] as f64 * y[k] as f64;
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Source rows whose similarities are summed side by side.
const ROWS_AT_ONCE: usize = 4;

/// `a_r · b` for the `ROWS_AT_ONCE` rows `a` and one row `b` (f64 rows of one length), each
/// summed exactly as [`dot`] sums it: four interleaved partial sums over the whole groups of four
/// values, added pairwise, then the remainder's products in order. (Products of f32 values are
/// exact in f64, so the rows can be widened beforehand.) The rows' sums are independent, so they
/// overlap in the pipeline instead of each waiting on its own additions, and each value of `b`
/// is loaded once for all of them.
#[inline(always)]
fn dots(a: [&[f64]; ROWS_AT_ONCE], b: &[f64]) -> [f64; ROWS_AT_ONCE] {
    let whole = b.len() / 4 * 4;
    let mut acc = [[0f64; 4]; ROWS_AT_ONCE];
    for v in (0..whole).step_by(4) {
        let y = &b[v..v + 4];
        for (acc, row) in acc.iter_mut().zip(&a) {
            let x = &row[v..v + 4];
            for k in 0..4 {
                acc[k] += x[k] * y[k];
            }
        }
    }
    std::array::from_fn(|r| {
        let tail: f64 = a[r][whole..].iter().zip(&b[whole..]).map(|(x, y)| x * y).sum();
        let s = &acc[r];
        (s[0] + s[1]) + (s[2] + s[3]) + tail
    })
}

avx2_where_present! {
    /// The similarities `a_r · b_j / temperature` of up to `ROWS_AT_ONCE` widened source rows `a`
    /// (`c` values each, row after row) to every widened target row of `tgt`, into `sim` (row
    /// after row, `tgt.len() / c` each).
    fn similarities(a: &[f64], tgt: &[f64], c: usize, temperature: f64, sim: &mut [f64]) {
        let rows = a.len() / c;
        let n = tgt.len() / c;
        // Fewer rows than ROWS_AT_ONCE repeat the last; only the real ones are kept.
        let x: [&[f64]; ROWS_AT_ONCE] = std::array::from_fn(|r| &a[r.min(rows - 1) * c..(r.min(rows - 1) + 1) * c]);
        for (j, b) in tgt.chunks_exact(c).enumerate() {
            for (r, d) in dots(x, b).into_iter().take(rows).enumerate() {
                sim[r * n + j] = d / temperature;
            }
        }
    }
}

/// Σ_j softmax_j(s_j) tgt_j of one row of similarities (max-subtracted for stability).
fn soft_target(sim: &[f64], tgt: &[[f64; 3]]) -> [f64; 3] {
    let max = sim.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let mut total = 0.0;
    let mut acc = [0f64; 3];
    for (j, s) in sim.iter().enumerate() {
        let e = (s - max).exp();
        total += e;
        for k in 0..3 {
            acc[k] += e * tgt[j][k];
        }
    }
    [acc[0] / total, acc[1] / total, acc[2] / total]
}

/// For each row of `desc_src`: Σ_j softmax_j(d_i · d_j / τ) tgt_j over the rows of `desc_tgt`
/// (f64, max-subtracted for stability; the rows in parallel).
pub fn soft_targets(desc_src: &Features, desc_tgt: &Features, tgt: &[[f64; 3]], temperature: f64) -> Vec<[f64; 3]> {
    use rayon::prelude::*;
    assert_eq!(desc_tgt.n, tgt.len());
    assert_eq!(desc_src.c, desc_tgt.c, "descriptors of one length");
    let (c, n) = (desc_tgt.c, desc_tgt.n);
    if c == 0 || n == 0 {
        // Nothing to compare (every similarity 0: the targets' mean) or no targets (NaN), as the
        // plain sums give.
        return vec![soft_target(&vec![0.0; n], tgt); desc_src.n];
    }
    let widen = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
    let wide = widen(&desc_tgt.data);
    let per_chunk: Vec<Vec<[f64; 3]>> = desc_src.data[..desc_src.n * c]
        .par_chunks(ROWS_AT_ONCE * c)
        .map_init(
            || vec![0f64; ROWS_AT_ONCE * n],
            |sim, rows| {
                let count = rows.len() / c;
                similarities(&widen(rows), &wide, c, temperature, sim);
                sim.chunks_exact(n).take(count).map(|s| soft_target(s, tgt)).collect()
            },
        )
        .collect();
    per_chunk.concat()
}

/// One iteration's soft correspondences (in the current frame of the source) from an overlap
/// call on the source's stage-1 points `s_s` and the target's `s_t`.
fn soft_correspondences(
    ov: &OverlapOutput,
    st2: &Stage2,
    src_now: &[[f64; 3]],
    s_s: &[usize],
    tgt_pts: &[[f64; 3]],
    s_t: &[usize],
    temperature: f64,
) -> Correspondences {
    let tgt_sel: Vec<[f64; 3]> = st2.tgt.iter().map(|&j| tgt_pts[s_t[j]]).collect();
    let targets = soft_targets(&ov.desc_p.select(&st2.src), &ov.desc_q.select(&st2.tgt), &tgt_sel, temperature);
    let weight: Vec<f64> = st2.src.iter().map(|&i| st2.prob_src[i]).collect();
    let src_sel: Vec<[f64; 3]> = st2.src.iter().map(|&i| src_now[s_s[i]]).collect();
    Correspondences::new(src_sel, targets, weight)
}

/// The iterations of one direction from `src` to `tgt`; `first` is the overlap call of the
/// first iteration (shared by both directions, its sides in this direction's order).
pub fn register_direction(
    graphs: &mut Graphs,
    direction: Direction,
    (src, tgt): (&EncodedCloud, &EncodedCloud),
    image: Option<&ImageFeatures>,
    inf: &InferenceSpec,
    first: OverlapOutput,
    tm: &mut Timings,
) -> Result<DirectionResult, ModelError> {
    let as64 = |x: &[f32; 3]| x.map(|c| c as f64);
    let tgt_pts: Vec<[f64; 3]> = tgt.points.iter().map(as64).collect();
    let s_t = &tgt.stage1;
    let fused_t = tgt.fused.select(s_t);
    let mut cur: Vec<[f64; 3]> = src.points.iter().map(as64).collect();
    let mut total = Rigid::identity();
    let mut first = Some(first);
    let mut iters = Vec::new();
    for it in 0..inf.iterations {
        // Stage 1 on the moved source (the first iteration: as encoded), then stage 2.
        let (fused_s, prob_s) = if it == 0 {
            (src.fused.clone(), src.frustum.clone())
        } else {
            let pts32: Vec<[f32; 3]> = cur.iter().map(|x| x.map(|c| c as f32)).collect();
            encode_and_fuse(graphs, &pts32, &src.inputs.rotated(&total.rotation.to_rotation_matrix()), image, tm)?
        };
        let s_s = in_frustum(&prob_s, &inf.stage1);
        let ov = match first.take() {
            Some(ov) => ov,
            None => timed(&mut tm.overlap, || graphs.overlap(&fused_s.select(&s_s), &fused_t))?,
        };
        let t0 = std::time::Instant::now();
        let st2 = in_overlap(&ov, &inf.stage2);
        // Soft correspondences and weighted Kabsch. A degenerate set (e.g. every weight
        // underflowing to 0) keeps the current estimate for this step; its zero inlier weight
        // then reports zero confidence.
        let corr = soft_correspondences(&ov, &st2, &cur, &s_s, &tgt_pts, s_t, inf.temperature);
        let step = corr.estimate().unwrap_or_else(|_| Rigid::identity());
        let residual = corr.weighted_mean_residual(&step);
        let inlier_weight = corr.inlier_fraction(&step, INLIER_DISTANCE);
        let in_source_frame = corr.moved_src(&total.inverse());
        for x in cur.iter_mut() {
            *x = transform_point(&step, x);
        }
        total = step * total;
        tm.correspondence_kabsch += t0.elapsed().as_secs_f64();
        iters.push(Iteration {
            step: step.to_rows(),
            total: total.to_rows(),
            residual,
            stage1_src: s_s.len(),
            stage2_src: st2.src.len(),
            stage2_tgt: st2.tgt.len(),
            stage2_src_idx: st2.src.iter().map(|&i| s_s[i]).collect(),
            stage2_tgt_idx: st2.tgt.iter().map(|&j| s_t[j]).collect(),
            inlier_weight,
            correspondences: in_source_frame,
            overlap_prob_src: s_s.iter().zip(&st2.prob_src).map(|(&i, &p)| (i, p)).collect(),
            overlap_prob_tgt: s_t.iter().zip(&st2.prob_tgt).map(|(&j, &p)| (j, p)).collect(),
        });
    }
    let residual = iters.last().expect("at least one iteration").residual;
    Ok(DirectionResult { direction, transform: total, residual, iterations: iters })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dot_product_in_partial_sums_is_the_plain_one() {
        let a: Vec<f32> = (0..130).map(|i| ((i * 37 % 11) as f32 - 5.0) / 7.0).collect();
        let b: Vec<f32> = (0..130).map(|i| ((i * 13 % 17) as f32 - 8.0) / 3.0).collect();
        let plain: f64 = a.iter().zip(&b).map(|(x, y)| *x as f64 * *y as f64).sum();
        assert!((dot(&a, &b) - plain).abs() <= 1e-12 * plain.abs().max(1.0), "{} against {plain}", dot(&a, &b));
        assert_eq!(dot(&a[..3], &b[..3]), a[..3].iter().zip(&b[..3]).map(|(x, y)| *x as f64 * *y as f64).sum::<f64>());
    }

    #[test]
    fn similarities_four_rows_at_a_time_are_the_dot_products_bit_for_bit() {
        // Lengths with and without a remainder, whole and partial groups of rows.
        for (c, rows, n) in [(128, 4, 11), (130, 3, 9), (3, 1, 5), (4, 4, 4), (128, 2, 1)] {
            let mut rng = crate::rng::Rng::new(c as u64 + rows as u64);
            let values: Vec<f32> = (0..(rows + n) * c).map(|_| rng.range(-1.0, 1.0) as f32).collect();
            let (a, tgt) = values.split_at(rows * c);
            let wide = |v: &[f32]| v.iter().map(|&x| x as f64).collect::<Vec<f64>>();
            let mut sim = vec![0.0; ROWS_AT_ONCE * n];
            similarities(&wide(a), &wide(tgt), c, 0.07, &mut sim);
            for r in 0..rows {
                for j in 0..n {
                    let want = dot(&a[r * c..(r + 1) * c], &tgt[j * c..(j + 1) * c]) / 0.07;
                    assert_eq!(sim[r * n + j].to_bits(), want.to_bits(), "c {c}, row {r}, target {j}");
                }
            }
        }
    }

    #[test]
    fn sharp_similarities_pick_the_matching_point() {
        let d = |rows: &[[f32; 2]]| Features { data: rows.iter().flatten().copied().collect(), n: rows.len(), c: 2 };
        let src = d(&[[1.0, 0.0], [0.0, 1.0]]);
        let tgt = d(&[[0.0, 1.0], [1.0, 0.0]]);
        let pts = [[0.0, 0.0, 5.0], [1.0, 2.0, 3.0]];
        let t = soft_targets(&src, &tgt, &pts, 0.01);
        assert!((t[0][0] - 1.0).abs() < 1e-9 && (t[1][2] - 5.0).abs() < 1e-9);
        // A flat softmax averages.
        let t = soft_targets(&src, &tgt, &pts, 1e9);
        assert!((t[0][1] - 1.0).abs() < 1e-6);
        // Descriptors of no values average too; no targets give NaN, one row per source row.
        let empty = |n: usize| Features { data: Vec::new(), n, c: 0 };
        assert_eq!(soft_targets(&empty(2), &empty(2), &pts, 0.07), vec![[0.5, 1.0, 4.0]; 2]);
        let none = soft_targets(&src, &d(&[]), &[], 0.07);
        assert!(none.len() == 2 && none.iter().flatten().all(|x| x.is_nan()));
    }
}
