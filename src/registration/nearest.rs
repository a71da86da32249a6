//! Nearest neighbours between two sets of feature rows, both ways at once, by an exhaustive
//! search: the FPFH matches (squared distance in the 33-D histogram space) use it, and the
//! learned descriptors' (dot product) are checked against it (the graphs find those
//! themselves). The targets are stored eight at a time, value-major, so that four source rows'
//! scores against eight targets are four sums of eight lanes of plain vertical arithmetic; each
//! score is summed over the values in order, so the results are the same on every machine,
//! thread count and instruction set (no fused multiply-add).

use rayon::prelude::*;

use crate::cpu::avx2_where_present;

/// How two rows compare; the lower the score, the nearer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// Σ (a − b)².
    SquaredDistance,
    /// −Σ a·b (the nearest has the highest similarity).
    NegativeDot,
}

/// Both directions of the search.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Nearest {
    /// For each source row: its nearest target and their score (infinity when no score is a
    /// number).
    pub forward: Vec<(usize, f32)>,
    /// For each target row: its nearest source row.
    pub backward: Vec<usize>,
}

impl Nearest {
    /// The pairs (source, target, score) that are each other's nearest, in source order.
    pub fn mutual(&self) -> impl Iterator<Item = (usize, usize, f32)> + '_ {
        self.forward.iter().enumerate().filter(|&(i, &(j, s))| s < f32::INFINITY && self.backward[j] == i).map(|(i, &(j, s))| (i, j, s))
    }
}

/// The nearest rows of `dst` for the rows of `src` and the other way round (`dim` values per
/// row, row-major; ties go to the lower index; both empty when either side is).
pub fn nearest_both_ways(src: &[f32], dst: &[f32], dim: usize, metric: Metric) -> Nearest {
    if dim == 0 || src.is_empty() || dst.is_empty() {
        return Nearest::default();
    }
    let n = dst.len() / dim;
    let groups = lanes_of_eight(dst, dim);
    const ROWS: usize = 64;
    let blocks: Vec<Block> =
        src.par_chunks(ROWS * dim).enumerate().map(|(bi, rows)| block(bi * ROWS, rows, &groups, dim, n, metric)).collect();
    let mut forward = Vec::with_capacity(src.len() / dim);
    let mut backward = vec![(f32::INFINITY, 0usize); n];
    for b in blocks {
        forward.extend(b.forward);
        // Blocks come in row order, so strict < keeps the lower row on ties.
        for ((best, d), i) in backward.iter_mut().zip(b.column_score).zip(b.column_row) {
            if d < best.0 {
                *best = (d, i as usize);
            }
        }
    }
    Nearest { forward, backward: backward.into_iter().map(|(_, i)| i).collect() }
}

/// The rows of `m` in groups of eight, value-major (`group[value * 8 + lane]`); lanes past the
/// last row hold NaN (never nearest).
fn lanes_of_eight(m: &[f32], dim: usize) -> Vec<Vec<f32>> {
    m.chunks(8 * dim)
        .map(|rows| {
            let mut g = vec![f32::NAN; 8 * dim];
            for (lane, row) in rows.chunks_exact(dim).enumerate() {
                for (v, &x) in row.iter().enumerate() {
                    g[v * 8 + lane] = x;
                }
            }
            g
        })
        .collect()
}

/// One block of source rows: each row's nearest target with its score, and each target's
/// nearest row of the block with its score.
struct Block {
    forward: Vec<(usize, f32)>,
    column_score: Vec<f32>,
    column_row: Vec<u32>,
}

/// The lowest score that is a number and the first index holding it; `(0, infinity)` when none
/// is below infinity (what a scan keeping the first strictly lower score gives).
#[inline(always)]
fn first_minimum(scores: &[f32]) -> (usize, f32) {
    // The minimum in eight lanes (exact in any order; a NaN is never lower), then its first index.
    let mut lanes = [f32::INFINITY; 8];
    let chunks = scores.chunks_exact(8);
    let tail = chunks.remainder();
    for c in chunks {
        for (m, &d) in lanes.iter_mut().zip(c) {
            *m = if d < *m { d } else { *m };
        }
    }
    let least = lanes.iter().chain(tail).fold(f32::INFINITY, |m, &d| if d < m { d } else { m });
    if least == f32::INFINITY {
        return (0, f32::INFINITY);
    }
    let j = scores.iter().position(|&d| d == least).expect("the minimum is one of the scores");
    (j, scores[j])
}

avx2_where_present! {
    /// [`block_impl`], wide where the CPU allows: without fused multiply-add the scores are the
    /// same operations in the same order, so the results are the same bits.
    fn block(first: usize, rows: &[f32], groups: &[Vec<f32>], dim: usize, n: usize, metric: Metric) -> Block {
        block_impl(first, rows, groups, dim, n, metric)
    }
}

/// Source rows scored at once against each group of eight targets: four independent sums per
/// target load, which keeps the vector units busy (one row at a time waits on each addition).
const ROWS_AT_ONCE: usize = 4;

#[inline(always)]
fn block_impl(first: usize, rows: &[f32], groups: &[Vec<f32>], dim: usize, n: usize, metric: Metric) -> Block {
    let mut forward = Vec::with_capacity(rows.len() / dim);
    let (mut column_score, mut column_row) = (vec![f32::INFINITY; n], vec![u32::MAX; n]);
    let width = groups.len() * 8;
    let mut scores = vec![0f32; ROWS_AT_ONCE * width];
    let mut r0 = 0;
    for chunk in rows.chunks(ROWS_AT_ONCE * dim) {
        let count = chunk.len() / dim;
        if count == ROWS_AT_ONCE {
            let x: [&[f32]; ROWS_AT_ONCE] = std::array::from_fn(|k| &chunk[k * dim..(k + 1) * dim]);
            score_rows(x, groups, metric, &mut scores);
        } else {
            for (x, out) in chunk.chunks_exact(dim).zip(scores.chunks_exact_mut(width)) {
                score_rows([x], groups, metric, out);
            }
        }
        for (k, row_scores) in scores.chunks_exact(width).take(count).enumerate() {
            let row = (first + r0 + k) as u32;
            forward.push(first_minimum(&row_scores[..n]));
            // Branch-free, so that it vectorises; rows come in order and strict < keeps the lower
            // row on ties.
            for ((c, i), &d) in column_score.iter_mut().zip(column_row.iter_mut()).zip(&row_scores[..n]) {
                let nearer = d < *c;
                *c = if nearer { d } else { *c };
                *i = if nearer { row } else { *i };
            }
        }
        r0 += count;
    }
    Block { forward, column_score, column_row }
}

/// The scores of rows `x` against every target, into `out` (row after row, `groups.len() * 8`
/// each; the lanes past the last target hold NaN).
#[inline(always)]
fn score_rows<const R: usize>(x: [&[f32]; R], groups: &[Vec<f32>], metric: Metric, out: &mut [f32]) {
    let width = groups.len() * 8;
    for (gi, g) in groups.iter().enumerate() {
        let acc = match metric {
            Metric::SquaredDistance => sums(x, g, |v, t| (v - t) * (v - t)),
            Metric::NegativeDot => sums(x, g, |v, t| v * t).map(|a| a.map(|s| -s)),
        };
        for (k, a) in acc.iter().enumerate() {
            out[k * width + gi * 8..k * width + gi * 8 + 8].copy_from_slice(a);
        }
    }
}

/// Σ_v term(x_v, t_v) of each row `x` against the eight targets of group `g`, summed in value
/// order (one sum per row and lane, each added to once per value: the rows' sums run side by side).
#[inline(always)]
fn sums<const R: usize>(x: [&[f32]; R], g: &[f32], term: impl Fn(f32, f32) -> f32) -> [[f32; 8]; R] {
    let mut acc = [[0f32; 8]; R];
    for (v, gv) in g.chunks_exact(8).enumerate() {
        for (a, row) in acc.iter_mut().zip(&x) {
            let xv = row[v];
            for (s, &t) in a.iter_mut().zip(gv) {
                *s += term(xv, t);
            }
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_rows(n: usize, dim: usize, seed: u64) -> Vec<f32> {
        let mut rng = Rng::new(seed);
        (0..n * dim).map(|_| rng.range(-1.0, 1.0) as f32).collect()
    }

    /// The nearest by a plain scan (ties: the lower index), each score summed in value order.
    fn nearest_by_scan(from: &[f32], to: &[f32], dim: usize, metric: Metric) -> Vec<(usize, f32)> {
        let score = |a: &[f32], b: &[f32]| match metric {
            Metric::SquaredDistance => a.iter().zip(b).fold(0f32, |s, (x, y)| s + (x - y) * (x - y)),
            Metric::NegativeDot => -a.iter().zip(b).fold(0f32, |s, (x, y)| s + x * y),
        };
        from.chunks(dim)
            .map(|a| {
                to.chunks(dim)
                    .enumerate()
                    .fold((0, f32::INFINITY), |best, (j, b)| if score(a, b) < best.1 { (j, score(a, b)) } else { best })
            })
            .collect()
    }

    #[test]
    fn both_ways_agree_with_a_plain_scan_bit_for_bit() {
        // 131 x 203 rows: two blocks of source rows, a last group of targets with empty lanes.
        for (dim, metric) in [(33, Metric::SquaredDistance), (16, Metric::NegativeDot), (5, Metric::NegativeDot)] {
            let (a, b) = (random_rows(131, dim, 1), random_rows(203, dim, 2));
            let found = nearest_both_ways(&a, &b, dim, metric);
            assert_eq!(found.forward, nearest_by_scan(&a, &b, dim, metric), "{metric:?} dim {dim}");
            let back: Vec<usize> = nearest_by_scan(&b, &a, dim, metric).iter().map(|x| x.0).collect();
            assert_eq!(found.backward, back, "{metric:?} dim {dim}");
        }
    }

    #[test]
    fn ties_go_to_the_lower_index_and_nan_rows_match_nothing() {
        let a = random_rows(3, 4, 4);
        let row = |i: usize| a[i * 4..(i + 1) * 4].to_vec();
        let b: Vec<f32> = [1, 0, 0, 1, 2, 2].iter().flat_map(|&i| row(i)).collect();
        let found = nearest_both_ways(&a, &b, 4, Metric::SquaredDistance);
        assert_eq!(found.forward.iter().map(|x| x.0).collect::<Vec<_>>(), vec![1, 0, 4]);
        assert_eq!(found.backward, vec![1, 0, 0, 1, 2, 2]);
        assert_eq!(found.mutual().map(|m| (m.0, m.1)).collect::<Vec<_>>(), vec![(0, 1), (1, 0), (2, 4)]);
        let mut with_nan = a.clone();
        with_nan[4..8].fill(f32::NAN);
        let found = nearest_both_ways(&with_nan, &b, 4, Metric::NegativeDot);
        assert_eq!(found.forward[1].1, f32::INFINITY);
        assert!(found.mutual().all(|m| m.0 != 1));
        assert_eq!(nearest_both_ways(&[], &b, 4, Metric::NegativeDot), Nearest::default());
        // Repeated source rows, scored four at a time: each target goes to the first copy.
        let repeated: Vec<f32> = [2, 0, 1, 2, 0, 1, 2, 0, 1].iter().flat_map(|&i| row(i)).collect();
        let found = nearest_both_ways(&repeated, &b, 4, Metric::SquaredDistance);
        assert_eq!(found.backward, vec![2, 1, 1, 2, 0, 0]);
        let back: Vec<usize> = nearest_by_scan(&b, &repeated, 4, Metric::SquaredDistance).iter().map(|x| x.0).collect();
        assert_eq!(found.backward, back);
    }
}
