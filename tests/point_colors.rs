//! The points' colours follow the network's sampling: the sampled points of `sample_cloud` and
//! the further match samples of `further_samples` carry the colours of the voxelised cloud's
//! points they are (what a model with point colours is fed, see `network::point_colors`).

use imlove::geometry::PointCloud;
use imlove::network::learned_matches::further_samples;
use imlove::network::prepare::sample_cloud;

fn cloud(n: usize, seed: u64) -> PointCloud {
    let mut rng = imlove::rng::Rng::new(seed);
    let points: Vec<[f32; 3]> = (0..n).map(|_| [0, 1, 2].map(|_| rng.range(-1.0, 1.0) as f32)).collect();
    let colors = points.iter().map(|p| p.map(|c| ((c + 1.0) * 127.0) as u8)).collect();
    PointCloud::with_colors(points, colors)
}

/// Each point of `c` has the colour of the voxelised cloud's point at the same position.
fn colours_follow_points(c: &PointCloud, voxelised: &PointCloud) {
    let colors = c.colors.as_ref().expect("colours kept");
    assert_eq!(colors.len(), c.points.len());
    for (p, col) in c.points.iter().zip(colors) {
        let i = voxelised.points.iter().position(|v| v == p).expect("a voxelised point");
        assert_eq!(col, &voxelised.colors.as_ref().unwrap()[i]);
    }
}

#[test]
fn sampled_and_further_sampled_points_keep_their_colours() {
    let (p, q) = (cloud(600, 1), cloud(90, 2));
    let (sp, sq) = (sample_cloud(&p, 0.0, 256), sample_cloud(&q, 0.0, 256));
    assert_eq!(sp.points.len(), 256);
    colours_follow_points(&PointCloud { points: sp.points.clone(), colors: sp.colors.clone() }, &sp.voxelised);
    assert_eq!(sq.colors.as_deref(), q.colors.as_deref(), "a small cloud is used whole, colours in file order");
    let samples = further_samples(&sp, &sq, 256, 3);
    assert_eq!(samples.len(), 2);
    for (ps, qs) in &samples {
        assert_eq!(ps.points.len(), 256);
        colours_follow_points(ps, &sp.voxelised);
        assert_eq!(qs, &q, "the small cloud whole each time, with its colours");
    }
    // A cloud without colours gives samples without colours.
    let plain = sample_cloud(&PointCloud::new(p.points.clone()), 0.0, 256);
    assert!(plain.colors.is_none() && further_samples(&plain, &sq, 256, 2)[0].0.colors.is_none());
}
