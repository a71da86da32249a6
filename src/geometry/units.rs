//! A cloud's length unit, told from its extent and point spacing: scanners and CAD exports write
//! millimetres (a room spans thousands of units) or centimetres as often as metres, and every
//! length the pipeline uses (voxels, radii, inlier distances) is in metres.
//!
//! The rule: the first of metres, millimetres and centimetres in which the cloud's extent (the
//! diagonal of the box between the 1st and 99th percentiles of each axis) is a plausible scan's,
//! 1 to 1000 m, and its median nearest-neighbour spacing a plausible sensor's, 0.1 mm to 20 cm;
//! when none is, the one that misses those ranges least.

use serde::Serialize;

use crate::geometry::neighbours::median_spacing;
use crate::geometry::PointCloud;

/// A length unit of point coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    M,
    Cm,
    Mm,
}

impl Unit {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            Unit::M => 1.0,
            Unit::Cm => 0.01,
            Unit::Mm => 0.001,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Unit::M => "m",
            Unit::Cm => "cm",
            Unit::Mm => "mm",
        }
    }
}

/// What a cloud's coordinates say about their unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UnitEvidence {
    /// The diagonal of the 1st-99th percentile box, in the cloud's own unit.
    pub extent: f64,
    /// The median distance from a point to its nearest neighbour (over a subsample), in the
    /// cloud's own unit.
    pub spacing: f64,
}

/// Plausible scans, in metres: extent and point spacing.
const EXTENT_M: (f64, f64) = (1.0, 1000.0);
const SPACING_M: (f64, f64) = (1e-4, 0.2);
/// The order in which units are tried (the commonest first).
const UNITS: [Unit; 3] = [Unit::M, Unit::Mm, Unit::Cm];
/// Points the spacing is measured on.
const SPACING_SAMPLE: usize = 2000;

impl UnitEvidence {
    /// The extent and spacing of `cloud` (at least two points).
    pub fn of(cloud: &PointCloud) -> UnitEvidence {
        let n = cloud.len();
        if n == 0 {
            return UnitEvidence { extent: 0.0, spacing: 0.0 };
        }
        let mut diag2 = 0.0;
        for k in 0..3 {
            let mut c: Vec<f32> = cloud.points.iter().map(|p| p[k]).collect();
            let lo = *c.select_nth_unstable_by(n / 100, f32::total_cmp).1;
            let hi = *c.select_nth_unstable_by((n - 1) - n / 100, f32::total_cmp).1;
            diag2 += ((hi - lo) as f64).powi(2);
        }
        let spacing = median_spacing(&cloud.points, SPACING_SAMPLE).unwrap_or(0.0);
        UnitEvidence { extent: diag2.sqrt(), spacing }
    }

    /// How far (in log units) these measures in `unit` fall outside the plausible ranges (0:
    /// inside both).
    fn miss(&self, unit: Unit) -> f64 {
        let outside = |x: f64, (lo, hi): (f64, f64)| {
            if x <= 0.0 {
                f64::INFINITY
            } else if x < lo {
                (lo / x).ln()
            } else if x > hi {
                (x / hi).ln()
            } else {
                0.0
            }
        };
        let f = unit.metres();
        outside(self.extent * f, EXTENT_M) + outside(self.spacing * f, SPACING_M)
    }

    /// The unit these measures say (see the module's rule).
    pub fn unit(&self) -> Unit {
        let mut best = (Unit::M, f64::INFINITY);
        for u in UNITS {
            let m = self.miss(u);
            if m == 0.0 {
                return u;
            }
            if m < best.1 {
                best = (u, m);
            }
        }
        best.0
    }
}

/// `cloud` with every coordinate multiplied by `factor` (in f64, so that scaling to another unit
/// and back returns almost every coordinate exactly).
pub fn scaled(cloud: &PointCloud, factor: f64) -> PointCloud {
    PointCloud { points: cloud.points.iter().map(|p| p.map(|c| (c as f64 * factor) as f32)).collect(), colors: cloud.colors.clone() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// A 4 x 3 m floor and a 2.5 m wall sampled every `step` metres, in `unit`.
    fn room(step: f64, unit: Unit) -> PointCloud {
        let mut rng = Rng::new(3);
        let mut pts = Vec::new();
        let s = 1.0 / unit.metres();
        let (nx, ny) = ((4.0 / step) as usize, (3.0 / step) as usize);
        for i in 0..nx {
            for j in 0..ny {
                let jitter = rng.range(-0.1, 0.1) * step;
                pts.push([((i as f64 * step + jitter) * s) as f32, ((j as f64 * step) * s) as f32, 0.0]);
            }
            for j in 0..((2.5 / step) as usize) {
                pts.push([((i as f64 * step) * s) as f32, 0.0, ((j as f64 * step) * s) as f32]);
            }
        }
        PointCloud::new(pts)
    }

    #[test]
    fn a_room_is_told_in_each_unit() {
        for step in [0.005, 0.025] {
            for unit in [Unit::M, Unit::Cm, Unit::Mm] {
                let e = UnitEvidence::of(&room(step, unit));
                assert_eq!(e.unit(), unit, "step {step}: {e:?}");
                let expected = (4f64.powi(2) + 3f64.powi(2) + 2.5f64.powi(2)).sqrt() / unit.metres();
                assert!((e.extent / expected - 1.0).abs() < 0.1, "{e:?} vs {expected}");
                assert!((e.spacing * unit.metres() / step - 1.0).abs() < 0.25, "{e:?}");
            }
        }
    }

    #[test]
    fn a_small_object_in_metres_stays_in_metres_and_scaling_scales() {
        // 40 cm across at 2 mm: no unit fits the ranges; metres misses least.
        let e = UnitEvidence::of(&scaled(&room(0.02, Unit::M), 0.1));
        assert_eq!(e.unit(), Unit::M, "{e:?}");
        let c = scaled(&room(0.05, Unit::M), 1000.0);
        assert_eq!(UnitEvidence::of(&c).unit(), Unit::Mm);
    }

    #[test]
    fn an_empty_cloud_has_no_extent_and_no_spacing() {
        assert_eq!(UnitEvidence::of(&PointCloud::new(Vec::new())), UnitEvidence { extent: 0.0, spacing: 0.0 });
    }
}
