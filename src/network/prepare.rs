//! Inputs as the model expects them: clouds voxel-averaged then reduced to the model's N points
//! by farthest point sampling, and the image resized (bilinear) and normalised.

use image::imageops::{resize, FilterType};
use image::RgbImage;

use crate::geometry::sampling::{farthest_point_sampling, voxel_downsample};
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
}

/// Voxel averaging (`voxel` metres; 0 skips it), then FPS to `n` points when there are more
/// (the rule of `imlove.indices.sample_input`).
pub fn sample_cloud(cloud: &PointCloud, voxel: f32, n: usize) -> Sampled {
    let voxelised = voxel_downsample(cloud, voxel);
    let indices = if voxelised.len() > n { farthest_point_sampling(&voxelised.points, n) } else { (0..voxelised.len()).collect() };
    let PointCloud { points, colors } = voxelised.select(&indices);
    Sampled { voxelised, indices, points, colors }
}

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
