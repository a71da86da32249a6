//! The pooled descriptor matches: mutual nearest neighbours in descriptor space between the
//! network points of P and Q (the whole clouds), between their stage-1 points, and between
//! further farthest-point samples of the same clouds. The robust estimates are found and scored
//! on them.

use crate::geometry::sampling::farthest_point_sampling_from;
use crate::geometry::PointCloud;
use crate::model::graphs::{Features, Graphs, ImageFeatures, NearestDescriptors};
use crate::model::inputs::EncoderInputs;
use crate::model::ModelError;
use crate::network::encode::encode_and_fuse;
use crate::network::prepare::Sampled;
use crate::network::timings::{timed, Timings};
use crate::registration::nearest::{nearest_both_ways, Metric};

/// A further sample of each cloud `(P', Q')`, with the colours of its points when the cloud has them.
pub type SamplePair = (PointCloud, PointCloud);

/// A descriptor match as points `(P point, Q point)`, each in its own cloud's frame.
pub type PointMatch = ([f64; 3], [f64; 3]);

/// Pairs `(i, j, similarity)` where row `j` of `desc_tgt` is the most similar to row `i` of
/// `desc_src` and row `i` the most similar to row `j` (dot products; ties: the lowest index), by
/// the exhaustive search of `nearest.rs`: the reference the graphs' own nearest descriptors
/// (`NearestDescriptors`, what the pipeline matches on) are tested against.
pub fn mutual_nearest(desc_src: &Features, desc_tgt: &Features) -> Vec<(usize, usize, f64)> {
    assert_eq!(desc_src.c, desc_tgt.c, "descriptors of one width");
    let found = nearest_both_ways(&desc_src.data, &desc_tgt.data, desc_src.c, Metric::NegativeDot);
    found.mutual().map(|(i, j, s)| (i, j, -s as f64)).collect()
}

/// The mutual nearest neighbours of two clouds' descriptors (as the graphs find them) as point
/// pairs `(P point, Q point)`: `p_at(i)` and `q_at(j)` give the points of their rows.
pub fn point_matches(nearest: &NearestDescriptors, p_at: impl Fn(usize) -> [f32; 3], q_at: impl Fn(usize) -> [f32; 3]) -> Vec<PointMatch> {
    let as64 = |x: [f32; 3]| x.map(|c| c as f64);
    nearest.mutual().into_iter().map(|(i, j)| (as64(p_at(i)), as64(q_at(j)))).collect()
}

/// The mutual matches of each further sample pair `(P', Q')`: both encoded and fused with the
/// image, the overlap graph's descriptors of the whole samples (the descriptors graph), matched.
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
        let nearest = timed(&mut tm.overlap, || graphs.nearest_descriptors(&fps, &fqs))?;
        out.extend(timed(&mut tm.correspondence_kabsch, || point_matches(&nearest, |i| ps.points[i], |j| qs.points[j])));
    }
    Ok(out)
}

/// `count - 1` further samples of both voxelised clouds (their colours follow): farthest point
/// sampling from start points spread evenly through each cloud after the network's sample's
/// start ([`Sampled::start`]); a cloud of at most `n` points gives all its points each time
/// (none when both are that small: every pair would repeat the network's own).
pub fn further_samples(p: &Sampled, q: &Sampled, n: usize, count: usize) -> Vec<SamplePair> {
    use rayon::prelude::*;
    let resample = |s: &Sampled, k: usize| -> PointCloud {
        let pts = &s.voxelised.points;
        if pts.len() <= n {
            return PointCloud { points: s.points.clone(), colors: s.colors.clone() };
        }
        s.voxelised.select(&farthest_point_sampling_from(pts, n, s.start + k * pts.len() / count))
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
    fn the_graphs_nearest_descriptors_give_the_mutual_pairs_as_points() {
        // P 0 and 1 both choose Q 0, which chooses P 0; P 2 and Q 1 choose each other; Q 2 chooses P 1.
        let nearest = NearestDescriptors { p_to_q: vec![0, 0, 1], q_to_p: vec![0, 2, 1] };
        assert_eq!(nearest.mutual(), vec![(0, 0), (2, 1)]);
        let at = |i: usize| [i as f32, 0.0, 0.0];
        let m = point_matches(&nearest, at, |j| [0.0, j as f32 + 10.0, 0.0]);
        assert_eq!(m, vec![([0.0, 0.0, 0.0], [0.0, 10.0, 0.0]), ([2.0, 0.0, 0.0], [0.0, 11.0, 0.0])]);
    }
}
