//! A point splatter: each point becomes a small shaded disc, and a depth buffer keeps the
//! nearest disc at every pixel.

use crate::geometry::neighbours::NeighbourIndex;

/// A colour buffer with a depth buffer; pixels no point reached keep depth `f32::INFINITY`.
pub struct Canvas {
    width: u32,
    height: u32,
    colour: Vec<[u8; 3]>,
    depth: Vec<f32>,
}

impl Canvas {
    /// An empty `width` x `height` canvas filled with `background`.
    pub fn new(width: u32, height: u32, background: [u8; 3]) -> Canvas {
        let n = width as usize * height as usize;
        Canvas { width, height, colour: vec![background; n], depth: vec![f32::INFINITY; n] }
    }

    /// Draws a disc of `radius` pixels centred at (`x`, `y`) at `depth` where it is nearer than
    /// what is there; the disc darkens slightly toward its rim so that neighbouring splats read
    /// as a surface.
    pub fn splat(&mut self, x: f64, y: f64, depth: f32, radius: f64, colour: [f32; 3]) {
        let r = radius.max(0.5);
        let (x0, x1) = ((x - r).floor().max(0.0) as i64, (x + r).ceil().min(self.width as f64 - 1.0) as i64);
        let (y0, y1) = ((y - r).floor().max(0.0) as i64, (y + r).ceil().min(self.height as f64 - 1.0) as i64);
        for py in y0..=y1 {
            for px in x0..=x1 {
                let d2 = ((px as f64 + 0.5 - x).powi(2) + (py as f64 + 0.5 - y).powi(2)) / (r * r);
                if d2 > 1.0 {
                    continue;
                }
                let i = py as usize * self.width as usize + px as usize;
                if depth < self.depth[i] {
                    self.depth[i] = depth;
                    let shade = 1.0 - 0.3 * d2 as f32;
                    self.colour[i] = colour.map(|c| (c * shade).clamp(0.0, 255.0) as u8);
                }
            }
        }
    }

    /// Per pixel (row-major), the depth of the nearest splat, `f32::INFINITY` where none.
    pub fn depths(&self) -> &[f32] {
        &self.depth
    }

    /// The colour at (`x`, `y`).
    pub fn colour(&self, x: u32, y: u32) -> [u8; 3] {
        self.colour[y as usize * self.width as usize + x as usize]
    }
}

/// A splat radius in pixels for a cloud drawn at `pixels_per_metre`: a little more than half the
/// median distance between neighbouring points (measured on up to 500 of them), so that a
/// sampled surface closes up without blurring, kept within 1 to 12 pixels.
pub fn splat_radius(points: &[[f32; 3]], pixels_per_metre: f64) -> f64 {
    if points.len() < 2 {
        return 2.0;
    }
    let index = NeighbourIndex::new(points);
    let step = points.len().div_ceil(500);
    let mut gaps: Vec<f32> = points
        .iter()
        .step_by(step)
        .filter_map(|p| index.knn(p, 2).get(1).map(|&j| crate::geometry::sampling::dist_sq(p, &points[j]).sqrt()))
        .collect();
    if gaps.is_empty() {
        return 2.0;
    }
    gaps.sort_by(f32::total_cmp);
    let median = gaps[gaps.len() / 2] as f64;
    (0.65 * median * pixels_per_metre).clamp(1.0, 12.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearer_splats_win_and_radius_follows_spacing() {
        let mut c = Canvas::new(20, 20, [0, 0, 0]);
        c.splat(10.0, 10.0, 2.0, 3.0, [200.0, 0.0, 0.0]);
        c.splat(10.0, 10.0, 1.0, 2.0, [0.0, 200.0, 0.0]);
        c.splat(10.0, 10.0, 3.0, 4.0, [0.0, 0.0, 200.0]);
        let centre = c.colour(10, 10);
        assert!(centre[0] == 0 && centre[1] > 180 && centre[2] == 0, "{centre:?}");
        // Around the nearest disc the middle one shows, and around that the farthest.
        assert!(c.colour(11, 10)[1] > 0 && c.colour(12, 10)[0] > 0 && c.colour(6, 10)[2] > 0);
        assert!(c.depths()[0].is_infinite());
        let grid: Vec<[f32; 3]> = (0..100).map(|k| [(k % 10) as f32 * 0.1, (k / 10) as f32 * 0.1, 0.0]).collect();
        let r = splat_radius(&grid, 100.0);
        assert!((6.0..7.0).contains(&r), "{r}");
    }
}
