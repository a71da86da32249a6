//! The depth sensor: what a structured-light camera (Kinect v1 class) does to the true depth.
//! Depth noise grows with the square of the distance, surfaces seen at grazing angles and
//! very dark surfaces return nothing, there is a minimum and a maximum range, pixels on depth
//! edges drop out, and the value is quantised to the PNG's millimetres. Every random draw is
//! a hash of (seed, frame, pixel), so a frame renders the same whatever else is rendered.

use serde::Serialize;

use super::materials::hash3;

/// Parameters of the depth sensor model.
#[derive(Debug, Clone, Serialize)]
pub struct SensorModel {
    /// No depth nearer than this (metres).
    pub min_range: f64,
    /// No depth beyond this (metres).
    pub max_range: f64,
    /// Noise sigma(z) = `noise_base` + `noise_quad` * (z - 0.4)^2 metres (Nguyen et al. 2012).
    pub noise_base: f64,
    pub noise_quad: f64,
    /// Cosine of the incidence angle below which a pixel always drops out, and above which
    /// it never does (linear in between).
    pub grazing_cos: [f64; 2],
    /// Albedo luminance below which a pixel may drop out (the more likely the darker).
    pub dark_albedo: f64,
    /// A pixel whose neighbour is this much (relative) nearer or farther drops out with
    /// probability `edge_dropout`.
    pub edge_jump: f64,
    pub edge_dropout: f64,
}

impl Default for SensorModel {
    fn default() -> Self {
        SensorModel {
            min_range: 0.35,
            max_range: 4.5,
            noise_base: 0.0012,
            noise_quad: 0.0019,
            grazing_cos: [0.08, 0.2],
            dark_albedo: 0.06,
            edge_jump: 0.06,
            edge_dropout: 0.6,
        }
    }
}

/// A uniform draw in [0, 1) for (seed, frame, pixel, stream).
pub fn uniform(seed: u64, frame: u64, pixel: u64, stream: i64) -> f64 {
    hash3(pixel as i64, frame as i64, stream, seed).min(0.99999)
}

/// A standard normal draw (Box-Muller on two uniforms).
pub fn gaussian(seed: u64, frame: u64, pixel: u64) -> f64 {
    let u1 = uniform(seed, frame, pixel, 11).max(1e-5);
    let u2 = uniform(seed, frame, pixel, 12);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl SensorModel {
    /// The noise's standard deviation at depth `z` (metres).
    pub fn sigma(&self, z: f64) -> f64 {
        self.noise_base + self.noise_quad * (z - 0.4).powi(2)
    }

    /// The measured depth (metres) for a true depth `z` on a surface seen at incidence cosine
    /// `cos_incidence` with albedo luminance `luminance`, or None where the sensor returns
    /// nothing. `gauss` is a standard normal draw and `u` two uniform draws.
    pub fn measure(&self, z: f64, cos_incidence: f64, luminance: f64, gauss: f64, u: [f64; 2]) -> Option<f64> {
        if z < self.min_range || z > self.max_range {
            return None;
        }
        let [lo, hi] = self.grazing_cos;
        if cos_incidence < lo || (cos_incidence < hi && u[0] > (cos_incidence - lo) / (hi - lo)) {
            return None;
        }
        if luminance < self.dark_albedo && u[1] > luminance / self.dark_albedo * 0.5 {
            return None;
        }
        let m = z + self.sigma(z) * gauss.clamp(-4.0, 4.0);
        (m > self.min_range && m < self.max_range).then_some(m)
    }

    /// Drops pixels next to a depth jump (the projector's shadow and mixed pixels at object
    /// edges), given the true depths in millimetres (0 = none) of a `width`-wide image.
    pub fn edge_dropout(&self, truth: &[u16], measured: &mut [u16], width: usize, seed: u64, frame: u64) {
        let height = truth.len() / width;
        for r in 0..height {
            for c in 0..width {
                let i = r * width + c;
                let z = truth[i] as f64;
                if measured[i] == 0 || z == 0.0 {
                    continue;
                }
                let jump = [(0i64, 1i64), (1, 0), (0, -1), (-1, 0)].iter().any(|&(dr, dc)| {
                    let (rr, cc) = (r as i64 + dr, c as i64 + dc);
                    if rr < 0 || cc < 0 || rr >= height as i64 || cc >= width as i64 {
                        return false;
                    }
                    let n = truth[rr as usize * width + cc as usize] as f64;
                    n == 0.0 || (n - z).abs() > self.edge_jump * z
                });
                if jump && uniform(seed, frame, i as u64, 13) < self.edge_dropout {
                    measured[i] = 0;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spread(s: &SensorModel, z: f64) -> f64 {
        let d: Vec<f64> = (0..4000).filter_map(|i| s.measure(z, 1.0, 0.5, gaussian(1, 0, i), [0.5, 0.5])).map(|m| m - z).collect();
        assert_eq!(d.len(), 4000, "a frontal bright surface in range always returns depth");
        (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt()
    }

    #[test]
    fn noise_grows_with_depth_as_modelled() {
        let s = SensorModel::default();
        let (near, mid, far) = (spread(&s, 0.8), spread(&s, 2.0), spread(&s, 4.0));
        assert!(near < mid && mid < far, "{near} {mid} {far}");
        for (z, got) in [(0.8, near), (2.0, mid), (4.0, far)] {
            assert!((got / s.sigma(z) - 1.0).abs() < 0.1, "at {z} m: {got} vs {}", s.sigma(z));
        }
        assert!(far > 0.02 && near < 0.002);
    }

    #[test]
    fn grazing_dark_and_out_of_range_surfaces_return_nothing() {
        let s = SensorModel::default();
        let ok = |z, c, l, u| s.measure(z, c, l, 0.0, [u, u]).is_some();
        assert!(ok(2.0, 0.9, 0.5, 0.99));
        assert!(!ok(2.0, 0.05, 0.5, 0.0), "grazing");
        assert!(!ok(2.0, 0.9, 0.01, 0.3), "dark");
        assert!(!ok(0.2, 0.9, 0.5, 0.0) && !ok(5.0, 0.9, 0.5, 0.0), "range");
        // Half-grazing: some drop out.
        let kept = (0..1000).filter(|&i| s.measure(2.0, 0.14, 0.5, 0.0, [uniform(2, 0, i, 1), 0.0]).is_some()).count();
        assert!((300..700).contains(&kept), "{kept}");
    }
}
