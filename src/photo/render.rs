//! A cloud seen by a pinhole camera: a single-view cloud from its sensor at the origin (+z
//! forward, +y down, as a depth camera's cloud is written), or any cloud moved into a camera's
//! frame (the photo's pose in it). Each point is splatted as a square about its voxel's size,
//! nearer points over farther ones, in grey, with the index of the point under each pixel.

/// The rendered view.
pub struct Rendering {
    pub width: usize,
    pub height: usize,
    /// Grey levels, row by row.
    pub gray: Vec<u8>,
    /// Per pixel: the index of the point seen there, or `u32::MAX` for none.
    pub point: Vec<u32>,
    /// The focal length (pixels) the view was rendered with, principal point at the centre.
    pub focal: f64,
}

/// The nearest a point may be to the sensor to be drawn (metres).
const MIN_DEPTH: f32 = 0.05;

/// At least this fraction of a cloud's points must lie in front of the origin for it to be taken
/// as a single view in its sensor's frame.
pub const MIN_IN_FRONT: f64 = 0.95;

/// How much larger than half the voxel a splat is drawn, so that neighbouring splats close up.
const SPLAT_GROWTH: f32 = 1.2;

impl Rendering {
    /// The position of pixel (x, y) in `gray` and `point`.
    pub fn index(&self, x: usize, y: usize) -> usize {
        y * self.width + x
    }

    /// The point seen at (x, y), if any.
    pub fn point_at(&self, x: f32, y: f32) -> Option<usize> {
        let (x, y) = (x.round() as isize, y.round() as isize);
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return None;
        }
        let i = self.point[self.index(x as usize, y as usize)];
        (i != u32::MAX).then_some(i as usize)
    }
}

/// The grey level of an 8-bit colour (ITU-R BT.601 weights), for the views and the photo alike.
pub fn luminance([r, g, b]: [u8; 3]) -> u8 {
    (0.299 * f32::from(r) + 0.587 * f32::from(g) + 0.114 * f32::from(b)).round() as u8
}

/// Renders `points` (with their `colors`, averaged on voxels of `voxel` metres) from the origin
/// at `width` x `height`, with the focal length that fits 98% of the points across the width.
/// `None` when fewer than [`MIN_IN_FRONT`] of the points lie in front of the origin: the cloud
/// is not a single view in its sensor's frame.
pub fn render_from_sensor(points: &[[f32; 3]], colors: &[[u8; 3]], voxel: f32, width: usize, height: usize) -> Option<Rendering> {
    let front: Vec<usize> = (0..points.len()).filter(|&i| points[i][2] > MIN_DEPTH).collect();
    if points.is_empty() || (front.len() as f64) < MIN_IN_FRONT * points.len() as f64 {
        return None;
    }
    let mut spread: Vec<f32> = front.iter().map(|&i| (points[i][0] / points[i][2]).abs()).collect();
    let k = ((spread.len() as f64 * 0.98) as usize).min(spread.len() - 1);
    let (_, &mut q98, _) = spread.select_nth_unstable_by(k, f32::total_cmp);
    let focal = (width as f64 / 2.0) / f64::from(q98).max(0.3);
    Some(render(points, colors, voxel, width, height, focal))
}

/// Renders `points` (in the camera's frame: +z forward, +y down) with `colors` at `width` x
/// `height` and focal length `focal`, principal point at the centre; points nearer than
/// [`MIN_DEPTH`] or behind are left out.
pub fn render(points: &[[f32; 3]], colors: &[[u8; 3]], voxel: f32, width: usize, height: usize, focal: f64) -> Rendering {
    let mut order: Vec<usize> = (0..points.len()).filter(|&i| points[i][2] > MIN_DEPTH).collect();
    order.sort_by(|&a, &b| points[b][2].total_cmp(&points[a][2]));
    let mut gray = vec![0u8; width * height];
    let mut point = vec![u32::MAX; width * height];
    let (cx, cy) = (width as f32 / 2.0, height as f32 / 2.0);
    let f = focal as f32;
    for i in order {
        let [x, y, z] = points[i];
        let (u, v) = (f * x / z + cx, f * y / z + cy);
        let r = (f * voxel / 2.0 / z * SPLAT_GROWTH).round().max(1.0) as isize;
        let (u0, v0) = (u as isize, v as isize);
        let g = luminance(colors[i]);
        for py in (v0 - r).max(0)..(v0 + r + 1).min(height as isize) {
            for px in (u0 - r).max(0)..(u0 + r + 1).min(width as isize) {
                let at = py as usize * width + px as usize;
                gray[at] = g;
                point[at] = i as u32;
            }
        }
    }
    Rendering { width, height, gray, point, focal }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_is_drawn_where_the_pinhole_puts_it_and_near_points_cover_far_ones() {
        // A far bright wall point and a near dark point on the same ray, and a spread of points
        // that sets the focal length.
        let mut points = vec![[0.0, 0.0, 4.0], [0.0, 0.0, 1.0]];
        let mut colors = vec![[255, 255, 255], [0, 0, 0]];
        for k in 0..100 {
            let x = -1.0 + 0.02 * k as f32;
            points.push([x, 0.5, 2.0]);
            colors.push([100, 100, 100]);
        }
        let r = render_from_sensor(&points, &colors, 0.025, 64, 48).expect("a single view");
        // The points reach |x/z| = 0.5: 98% of them fit across the width.
        assert!((r.focal - 32.0 / 0.49).abs() < 2.0, "focal {}", r.focal);
        assert_eq!(r.point_at(32.0, 24.0), Some(1));
        assert_eq!(r.gray[r.index(32, 24)], 0);
        // Behind the sensor: not a single view.
        let behind: Vec<[f32; 3]> = points.iter().map(|p| [p[0], p[1], -p[2]]).collect();
        assert!(render_from_sensor(&behind, &colors, 0.025, 64, 48).is_none());
    }
}
