//! The pooled descriptor matches: mutual nearest neighbours in descriptor space between the
//! network points of P and Q (the whole clouds), between their stage-1 points, and between
//! further farthest-point samples of the same clouds. The robust estimates are found and scored
//! on them.

use crate::geometry::sampling::farthest_point_sampling_from;
use crate::geometry::PointCloud;
use crate::model::graphs::{Features, Graphs, ImageFeatures, OverlapOutput};
use crate::model::inputs::EncoderInputs;
use crate::model::ModelError;
use crate::pipeline::encode::encode_and_fuse;
use crate::pipeline::prepare::Sampled;
use crate::pipeline::timings::{timed, Timings};

/// A further sample of each cloud `(P', Q')`, with the colours of its points when the cloud has them.
pub type SamplePair = (PointCloud, PointCloud);

/// A descriptor match as points `(P point, Q point)`, each in its own cloud's frame.
pub type PointMatch = ([f64; 3], [f64; 3]);

/// `a · b` in f32 with eight partial sums in a fixed order (vectorises, and gives the same bits
/// on every machine: no run-time kernel choice, no fused multiply-add).
fn dot8(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut tail = 0f32;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7])) + tail
}

/// [`dot8`] of `a` with four rows at once (the same operations in the same order, so the same
/// bits, with `a` loaded once).
fn dot8x4(a: &[f32], b: [&[f32]; 4]) -> [f32; 4] {
    if !a.len().is_multiple_of(8) {
        return b.map(|r| dot8(a, r));
    }
    let mut acc = [[0f32; 8]; 4];
    for (c, x) in a.chunks_exact(8).enumerate() {
        for (r, accr) in b.iter().zip(acc.iter_mut()) {
            let y = &r[c * 8..c * 8 + 8];
            for k in 0..8 {
                accr[k] += x[k] * y[k];
            }
        }
    }
    acc.map(|s| ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7])) + 0.0)
}

/// Pairs `(i, j, similarity)` where row `j` of `desc_tgt` is the most similar to row `i` of
/// `desc_src` and row `i` the most similar to row `j` (ties: the lowest index). Similarities are
/// [`dot8`]s, rows computed in parallel.
pub fn mutual_nearest(desc_src: &Features, desc_tgt: &Features) -> Vec<(usize, usize, f64)> {
    use rayon::prelude::*;
    if desc_src.n == 0 || desc_tgt.n == 0 {
        return Vec::new();
    }
    // Per source row: its best target and the row of similarities (for the columns' best).
    let rows: Vec<Vec<f32>> = (0..desc_src.n)
        .into_par_iter()
        .map(|i| {
            let a = desc_src.row(i);
            let mut out = Vec::with_capacity(desc_tgt.n);
            let mut j = 0;
            while j + 4 <= desc_tgt.n {
                out.extend(dot8x4(a, [desc_tgt.row(j), desc_tgt.row(j + 1), desc_tgt.row(j + 2), desc_tgt.row(j + 3)]));
                j += 4;
            }
            out.extend((j..desc_tgt.n).map(|j| dot8(a, desc_tgt.row(j))));
            out
        })
        .collect();
    let mut row_best = vec![(0usize, f32::NEG_INFINITY); desc_src.n];
    let mut col_best = vec![(0usize, f32::NEG_INFINITY); desc_tgt.n];
    for (i, (row, rb)) in rows.iter().zip(row_best.iter_mut()).enumerate() {
        for (j, (&s, cb)) in row.iter().zip(col_best.iter_mut()).enumerate() {
            if s > rb.1 {
                *rb = (j, s);
            }
            if s > cb.1 {
                *cb = (i, s);
            }
        }
    }
    row_best
        .iter()
        .enumerate()
        .filter(|&(i, &(j, s))| s > f32::NEG_INFINITY && col_best[j].0 == i)
        .map(|(i, &(j, s))| (i, j, s as f64))
        .collect()
}

/// The mutual nearest neighbours of an overlap call's descriptors as point pairs `(P point, Q
/// point)`: `p_at(i)` and `q_at(j)` give the points of its rows.
pub fn point_matches(ov: &OverlapOutput, p_at: impl Fn(usize) -> [f32; 3], q_at: impl Fn(usize) -> [f32; 3]) -> Vec<PointMatch> {
    let as64 = |x: [f32; 3]| x.map(|c| c as f64);
    mutual_nearest(&ov.desc_p, &ov.desc_q).into_iter().map(|(i, j, _)| (as64(p_at(i)), as64(q_at(j)))).collect()
}

/// The mutual matches of each further sample pair `(P', Q')`: both encoded and fused with the
/// image, the overlap graph on the whole samples, their descriptors matched.
pub fn sample_matches(
    graphs: &mut Graphs,
    samples: &[SamplePair],
    image: Option<&ImageFeatures>,
    tm: &mut Timings,
) -> Result<Vec<PointMatch>, ModelError> {
    let spec = graphs.manifest.points.clone();
    let mut out = Vec::new();
    for (ps, qs) in samples {
        let inputs = |s: &PointCloud| EncoderInputs::new(&s.points, s.colors.as_deref(), &spec);
        let (ips, iqs) = timed(&mut tm.indices, || (inputs(ps), inputs(qs)));
        let (fps, _) = encode_and_fuse(graphs, &ps.points, &ips, image, tm)?;
        let (fqs, _) = encode_and_fuse(graphs, &qs.points, &iqs, image, tm)?;
        let ov = timed(&mut tm.overlap, || graphs.overlap(&fps, &fqs))?;
        out.extend(timed(&mut tm.correspondence_kabsch, || point_matches(&ov, |i| ps.points[i], |j| qs.points[j])));
    }
    Ok(out)
}

/// `count - 1` further samples of both voxelised clouds (their colours follow): farthest point
/// sampling from start points spread evenly through each cloud; a cloud of at most `n` points
/// gives all its points each time (none when both are that small: every pair would repeat the
/// network's own).
pub fn further_samples(p: &Sampled, q: &Sampled, n: usize, count: usize) -> Vec<SamplePair> {
    use rayon::prelude::*;
    let resample = |s: &Sampled, k: usize| -> PointCloud {
        let pts = &s.voxelised.points;
        if pts.len() <= n {
            return PointCloud { points: s.points.clone(), colors: s.colors.clone() };
        }
        s.voxelised.select(&farthest_point_sampling_from(pts, n, k * pts.len() / count))
    };
    if p.voxelised.len() <= n && q.voxelised.len() <= n {
        return Vec::new();
    }
    (1..count).into_par_iter().map(|k| (resample(p, k), resample(q, k))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutual_nearest_keeps_only_pairs_that_choose_each_other() {
        let d = |rows: &[[f32; 2]]| Features { data: rows.iter().flatten().copied().collect(), n: rows.len(), c: 2 };
        // src 0 and 1 both prefer tgt 0, which prefers src 0; src 2 and tgt 1 choose each other.
        let src = d(&[[1.0, 0.0], [0.9, 0.1], [0.0, 1.0]]);
        let tgt = d(&[[0.8, 0.2], [-0.1, 1.0]]);
        let m = mutual_nearest(&src, &tgt);
        let pairs: Vec<(usize, usize)> = m.iter().map(|x| (x.0, x.1)).collect();
        assert_eq!(pairs, vec![(0, 0), (2, 1)]);
        // Swapping the two rows moves the mutual pair with them.
        let src2 = d(&[[0.9, 0.1], [1.0, 0.0]]);
        assert_eq!(mutual_nearest(&src2, &tgt).iter().map(|x| (x.0, x.1)).collect::<Vec<_>>(), vec![(1, 0)]);
    }

    #[test]
    fn four_at_once_gives_the_same_bits_as_one_at_a_time() {
        let mut rng = crate::rng::Rng::new(5);
        let row = |rng: &mut crate::rng::Rng| (0..128).map(|_| rng.range(-1.0, 1.0) as f32).collect::<Vec<f32>>();
        let a = row(&mut rng);
        let b: Vec<Vec<f32>> = (0..4).map(|_| row(&mut rng)).collect();
        let four = dot8x4(&a, [&b[0], &b[1], &b[2], &b[3]]);
        for k in 0..4 {
            assert_eq!(four[k].to_bits(), dot8(&a, &b[k]).to_bits());
            let exact: f64 = a.iter().zip(&b[k]).map(|(x, y)| *x as f64 * *y as f64).sum();
            assert!((four[k] as f64 - exact).abs() < 1e-4);
        }
    }
}
