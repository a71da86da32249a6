//! RGB-D frames to point clouds: back-projection of valid depth, colour looked up by
//! projecting into the colour camera, voxel downsampling.

use crate::geometry::sampling::voxel_downsample;
use crate::geometry::{Intrinsics, PointCloud};
use crate::io::image::DepthImage;
use crate::io::sequence::{Frame, Sequence};

/// Which depths count and how clouds are thinned.
#[derive(Debug, Clone, Copy)]
pub struct CloudOptions {
    /// Depths below this (metres) are dropped.
    pub min_depth: f32,
    /// Depths beyond this (metres) are dropped.
    pub max_depth: f32,
    /// Voxel size for averaging (metres); 0 keeps every pixel.
    pub voxel_size: f32,
}

impl Default for CloudOptions {
    fn default() -> Self {
        CloudOptions { min_depth: 0.1, max_depth: 4.0, voxel_size: 0.025 }
    }
}

/// Back-projects every valid pixel of `depth` (through `depth_k`) into the camera frame.
pub fn backproject_depth(depth: &DepthImage, depth_k: &Intrinsics, opts: &CloudOptions) -> Vec<[f32; 3]> {
    let mut pts = Vec::with_capacity((depth.width * depth.height / 2) as usize);
    for row in 0..depth.height {
        for col in 0..depth.width {
            if let Some(z) = depth.metres(col, row) {
                if z >= opts.min_depth && z <= opts.max_depth {
                    pts.push(depth_k.backproject(col as f64, row as f64, z as f64));
                }
            }
        }
    }
    pts
}

/// Colours of camera-frame points, from the nearest pixel of `color` seen through `color_k`
/// (black where a point falls outside the colour image).
pub fn colorize(points: &[[f32; 3]], color: &image::RgbImage, color_k: &Intrinsics) -> Vec<[u8; 3]> {
    points
        .iter()
        .map(|p| color_k.project(*p).and_then(|(u, v, _)| color_k.pixel_inside(u, v)).map_or([0, 0, 0], |(c, r)| color.get_pixel(c, r).0))
        .collect()
}

/// The frame's coloured, voxel-downsampled cloud in its own camera frame.
pub fn frame_cloud(frame: &Frame, seq: &Sequence, opts: &CloudOptions) -> PointCloud {
    let pts = backproject_depth(&frame.depth, &seq.depth_intrinsics, opts);
    let colors = colorize(&pts, &frame.color, &seq.color_intrinsics);
    voxel_downsample(&PointCloud::with_colors(pts, colors), opts.voxel_size)
}
