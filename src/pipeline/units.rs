//! The unit a pair is registered in: every length of the pipeline is in metres, so clouds in
//! another unit are scaled to metres before registration and T is given back in their own unit.
//! The unit is detected per cloud (`--units auto`, [`UnitEvidence::unit`]) or given; P and Q
//! detected in different units is an error.

use serde::Serialize;

use crate::geometry::se3::Rigid;
use crate::geometry::units::{scaled, Unit, UnitEvidence};
use crate::geometry::PointCloud;

/// How the clouds' unit is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UnitChoice {
    Auto,
    Given(Unit),
}

/// The unit used for a pair and why.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct UnitsUsed {
    pub unit: Unit,
    /// Whether it was detected (else given).
    pub detected: bool,
    pub p: UnitEvidence,
    pub q: UnitEvidence,
}

impl UnitsUsed {
    /// `t` (metres) in the clouds' own unit.
    pub fn to_own_unit(&self, t: &Rigid) -> Rigid {
        let mut out = *t;
        out.translation.vector /= self.unit.metres();
        out
    }

    /// A line for the log: the unit and, when detected, the evidence.
    pub fn describe(&self) -> String {
        let how = if self.detected { "detected" } else { "given" };
        format!(
            "units: {} ({how}; extent P {:.3} Q {:.3}, spacing P {:.4} Q {:.4} in that unit)",
            self.unit.name(),
            self.p.extent,
            self.q.extent,
            self.p.spacing,
            self.q.spacing
        )
    }
}

/// The unit of `p` and `q` by `choice`; an error (one line) when detection finds two units.
pub fn resolve_units(p: &PointCloud, q: &PointCloud, choice: UnitChoice) -> Result<UnitsUsed, String> {
    let (ep, eq) = rayon::join(|| UnitEvidence::of(p), || UnitEvidence::of(q));
    let unit = match choice {
        UnitChoice::Given(u) => u,
        UnitChoice::Auto => {
            let (up, uq) = (ep.unit(), eq.unit());
            if up != uq {
                return Err(format!(
                    "P looks like {} (extent {:.3}, spacing {:.4}) and Q like {} (extent {:.3}, spacing {:.4}): write both in one unit, or give it with --units",
                    up.name(),
                    ep.extent,
                    ep.spacing,
                    uq.name(),
                    eq.extent,
                    eq.spacing
                ));
            }
            up
        }
    };
    Ok(UnitsUsed { unit, detected: choice == UnitChoice::Auto, p: ep, q: eq })
}

/// `p` and `q` in metres (copies only when the unit is not metres).
pub fn in_metres<'a>(
    p: &'a PointCloud,
    q: &'a PointCloud,
    units: &UnitsUsed,
) -> (std::borrow::Cow<'a, PointCloud>, std::borrow::Cow<'a, PointCloud>) {
    use std::borrow::Cow;
    match units.unit {
        Unit::M => (Cow::Borrowed(p), Cow::Borrowed(q)),
        u => (Cow::Owned(scaled(p, u.metres())), Cow::Owned(scaled(q, u.metres()))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{axis_angle, rigid};
    use nalgebra::Vector3;

    #[test]
    fn translation_goes_back_to_the_clouds_unit() {
        let t = rigid(axis_angle([0.0, 1.0, 0.0], 0.3), Vector3::new(0.5, -0.25, 1.0));
        let e = UnitEvidence { extent: 5000.0, spacing: 5.0 };
        let units = UnitsUsed { unit: Unit::Mm, detected: true, p: e, q: e };
        let back = units.to_own_unit(&t);
        assert_eq!(back.rotation, t.rotation);
        assert!((back.translation.vector - Vector3::new(500.0, -250.0, 1000.0)).norm() < 1e-9);
    }
}
