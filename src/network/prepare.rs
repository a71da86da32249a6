//! Inputs as the model expects them: clouds voxel-averaged then reduced to the model's N points
//! by farthest point sampling, and the image resized (bilinear) and normalised.

use image::imageops::{resize, FilterType};
use image::RgbImage;

use crate::geometry::sampling::{farthest_point_sampling_from, voxel_downsample_shifted, GridShift};
use crate::geometry::PointCloud;
use crate::model::manifest::ImageSpec;

/// A cloud prepared for the network: the voxelised cloud and the indices of its `points`.
pub struct Sampled {
    /// The voxel-averaged cloud.
    pub voxelised: PointCloud,
    /// Indices into `voxelised` of the network's points, in FPS order.
    pub indices: Vec<usize>,
    /// The network's points.
    pub points: Vec<[f32; 3]>,
    /// Their colours (the voxel averages at `indices`), when the cloud has colours.
    pub colors: Option<Vec<[u8; 3]>>,
    /// The index in `voxelised` the sampling started from ([`draw_start`]).
    pub start: usize,
}

/// Voxel averaging (`voxel` metres; 0 skips it), then FPS to `n` points when there are more
/// (the rule of `imlove.indices.sample_input`), from the first point.
pub fn sample_cloud(cloud: &PointCloud, voxel: f32, n: usize) -> Sampled {
    sample_cloud_drawn(cloud, voxel, n, 0)
}

/// [`sample_cloud`] on the voxel grid of `draw` ([`draw_grid`]) with FPS from the point
/// [`draw_start`] gives for it (draw 0: the grid at the origin and the first point, as the model
/// was trained and exported).
pub fn sample_cloud_drawn(cloud: &PointCloud, voxel: f32, n: usize, draw: u64) -> Sampled {
    let voxelised = voxel_downsample_shifted(cloud, voxel, draw_grid(draw));
    let start = draw_start(voxelised.len(), draw);
    let indices =
        if voxelised.len() > n { farthest_point_sampling_from(&voxelised.points, n, start) } else { (0..voxelised.len()).collect() };
    let PointCloud { points, colors } = voxelised.select(&indices);
    Sampled { voxelised, indices, points, colors, start }
}

/// The index among `len` points that draw `draw`'s farthest point sampling starts from: 0 for
/// draw 0, then the fractional parts of multiples of the golden ratio (0.618, 0.236, 0.854, ...
/// of the way through the points), so that any number of draws start far apart.
pub fn draw_start(len: usize, draw: u64) -> usize {
    const GOLDEN: f64 = 0.618_033_988_749_894_9;
    ((draw as f64 * GOLDEN).fract() * len as f64) as usize % len.max(1)
}

/// The voxel grid every cloud of draw `draw` is averaged on (the network's samples, the FPFH
/// features, the verifier's, the photo's and ICP's clouds): the grid at the origin for draw 0, then
/// shifted by `draw` times ([`GRID_STEP`]) sides, modulo one. A scene's results depend on which
/// points share a voxel about as much as on where the cloud lies (a cloud turned by 0.01 degrees
/// registers other pairs), so another draw is another grid.
pub fn draw_grid(draw: u64) -> GridShift {
    GridShift(GRID_STEP.map(|s| (draw as f64 * s).fract()))
}

/// How far ([`draw_grid`]) each draw moves the voxel grid along x, y and z (fractions of a side):
/// draws 1 and 2 are half a side and nothing along x, and apart from each other along y and z.
pub const GRID_STEP: [f64; 3] = [0.5, 0.309, 0.809];

/// The image resized to the model's size (the 8-bit RGB image, bilinear/triangle filter).
pub fn resize_image(img: &RgbImage, spec: &ImageSpec) -> RgbImage {
    if img.dimensions() == (spec.width, spec.height) {
        return img.clone();
    }
    resize(img, spec.width, spec.height, FilterType::Triangle)
}

/// The `[1, 3, H, W]` tensor of an already resized image: (pixel / 255 − mean) / std per channel.
pub fn image_tensor(resized: &RgbImage, spec: &ImageSpec) -> Vec<f32> {
    let (w, h) = (resized.width() as usize, resized.height() as usize);
    let mut out = vec![0f32; 3 * w * h];
    for (x, y, p) in resized.enumerate_pixels() {
        for c in 0..3 {
            out[c * w * h + y as usize * w + x as usize] = (p.0[c] as f32 / 255.0 - spec.mean[c]) / spec.std[c];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_start_their_sampling_far_apart_and_draw_0_at_the_first_point() {
        assert_eq!(draw_start(1000, 0), 0);
        let starts: Vec<usize> = (1..=5).map(|d| draw_start(1000, d)).collect();
        assert_eq!(starts, vec![618, 236, 854, 472, 90]);
        assert_eq!(draw_start(0, 3), 0, "an empty cloud");
        assert!((0..50).all(|d| draw_start(7, d) < 7));
    }

    #[test]
    fn each_draw_averages_on_its_own_voxel_grid_and_draw_0_on_the_grid_at_the_origin() {
        assert_eq!(draw_grid(0), GridShift::NONE);
        assert_eq!(draw_grid(1), GridShift(GRID_STEP));
        let two = draw_grid(2).0;
        assert!(two[0].abs() < 1e-12 && (two[1] - 0.618).abs() < 1e-12 && (two[2] - 0.618).abs() < 1e-12, "{two:?}");
        assert!((0..100).all(|d| draw_grid(d).0.iter().all(|s| (0.0..1.0).contains(s))));
        // Points at 0, 4, 8, 12 and 16 cm on 10 cm voxels: the grid at the origin averages the
        // first three and the last two; half a side along x, 0 and 4, 8 and 12, and 16 alone.
        let cloud = PointCloud::new((0..5).map(|i| [i as f32 * 0.04 + 0.001, 0.02, 0.02]).collect());
        let (zero, one) = (sample_cloud_drawn(&cloud, 0.1, 64, 0), sample_cloud_drawn(&cloud, 0.1, 64, 1));
        assert_eq!(zero.voxelised.len(), 2);
        assert_eq!(one.voxelised.len(), 3);
        assert_eq!(zero.voxelised.points, sample_cloud(&cloud, 0.1, 64).voxelised.points);
    }

    #[test]
    fn a_draw_samples_from_its_start_and_draw_0_as_before() {
        let points: Vec<[f32; 3]> = (0..400).map(|i| [(i % 20) as f32 * 0.1, (i / 20) as f32 * 0.1, 2.0]).collect();
        let cloud = PointCloud::new(points);
        let (plain, zero, one) =
            (sample_cloud(&cloud, 0.0, 64), sample_cloud_drawn(&cloud, 0.0, 64, 0), sample_cloud_drawn(&cloud, 0.0, 64, 1));
        assert_eq!(plain.indices, zero.indices);
        assert_eq!((zero.start, one.start), (0, draw_start(400, 1)));
        assert_eq!(one.indices[0], one.start);
        assert_ne!(zero.indices, one.indices);
        assert_eq!(one.points.len(), 64);
    }
}
