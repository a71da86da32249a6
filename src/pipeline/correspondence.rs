//! Correspondences from the network's descriptors: soft ones between the predicted overlap
//! points (each source point's target is the softmax(similarity / temperature)-weighted mean of
//! the target points, the paper's), and hard mutual nearest neighbours in descriptor space (for
//! the robust estimator).

use crate::model::graphs::Features;

/// Descriptor similarity (dot product, accumulated in f64).
fn dot(a: &[f32], b: &[f32]) -> f64 {
    a.iter().zip(b).map(|(x, y)| *x as f64 * *y as f64).sum()
}

/// For each row of `desc_src`: Σ_j softmax_j(d_i · d_j / τ) tgt_j over the rows of `desc_tgt`
/// (f64, max-subtracted for stability).
pub fn soft_targets(desc_src: &Features, desc_tgt: &Features, tgt: &[[f64; 3]], temperature: f64) -> Vec<[f64; 3]> {
    assert_eq!(desc_tgt.n, tgt.len());
    let mut out = Vec::with_capacity(desc_src.n);
    let mut sim = vec![0f64; desc_tgt.n];
    for i in 0..desc_src.n {
        let a = desc_src.row(i);
        for (j, s) in sim.iter_mut().enumerate() {
            *s = dot(a, desc_tgt.row(j)) / temperature;
        }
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
        out.push([acc[0] / total, acc[1] / total, acc[2] / total]);
    }
    out
}

/// Pairs `(i, j, similarity)` where row `j` of `desc_tgt` is the most similar to row `i` of
/// `desc_src` and row `i` the most similar to row `j` (ties: the lowest index). The similarity
/// matrix is one f32 matrix product.
pub fn mutual_nearest(desc_src: &Features, desc_tgt: &Features) -> Vec<(usize, usize, f64)> {
    use ndarray::ArrayView2;
    if desc_src.n == 0 || desc_tgt.n == 0 {
        return Vec::new();
    }
    let a = ArrayView2::from_shape((desc_src.n, desc_src.c), &desc_src.data).expect("n x c rows");
    let b = ArrayView2::from_shape((desc_tgt.n, desc_tgt.c), &desc_tgt.data).expect("n x c rows");
    let sim = a.dot(&b.t());
    // One pass over the similarity matrix gives each row's and each column's best.
    let mut row_best = vec![(0usize, f32::NEG_INFINITY); desc_src.n];
    let mut col_best = vec![(0usize, f32::NEG_INFINITY); desc_tgt.n];
    for (i, (row, rb)) in sim.rows().into_iter().zip(row_best.iter_mut()).enumerate() {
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
    }
}
