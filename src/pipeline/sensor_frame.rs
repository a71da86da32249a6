//! The clouds in their sensors' frames. The network's point-pair features and the FPFH turn each
//! normal towards the sensor, and the photo pose sees each cloud from it; all three take the
//! sensor at the origin, looking along +z, as a depth camera writes its cloud. A cloud that is not
//! in that frame (moved, fused, exported) is first brought into the frame of its sensor as
//! [`sensor_pose`] finds it; the pair is registered there, and the estimate is given back in the
//! clouds' own frames: T = S_Q · T' · S_P⁻¹. A sensor found can be on the wrong side of a scene
//! that looks the same from both (a wall, a desk), while the origin of a moved cloud is often
//! still inside the room it shows; so with the verified selection the pair is registered both
//! ways and the more confident estimate is kept ([`FrameTrial`]).

use crate::geometry::cloud::PointCloud;
use crate::geometry::se3::{Rigid, RigidExt};
use crate::geometry::viewpoint::{sensor_pose, SensorPose};

/// P's and Q's sensors, each the identity where the cloud is already in its sensor's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorFrames {
    pub p: SensorPose,
    pub q: SensorPose,
    /// Where a sensor was found and the selection is verified: the confidences of the estimates
    /// made in the found frames and in the given ones.
    pub trial: Option<FrameTrial>,
}

/// The confidences of a pair's estimates in the sensor frames found and in the clouds' own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameTrial {
    pub found: f64,
    pub given: f64,
}

impl FrameTrial {
    /// Whether the estimate made in the found frames is kept (ties go to it).
    pub fn keeps_found(&self) -> bool {
        self.found >= self.given
    }
}

impl SensorFrames {
    /// Both clouds taken in their sensors' frames as they are (`--sensor origin`).
    pub fn given() -> SensorFrames {
        let origin = SensorPose { pose: Rigid::identity(), seen: f64::NAN, estimated: false };
        SensorFrames { p: origin, q: origin, trial: None }
    }

    /// Each cloud's sensor: the origin where it sees the cloud, else the one found.
    pub fn find(p: &PointCloud, q: &PointCloud) -> SensorFrames {
        let (p, q) = rayon::join(|| sensor_pose(&p.points), || sensor_pose(&q.points));
        SensorFrames { p, q, trial: None }
    }

    /// Whether the kept estimate was made in the found frames.
    pub fn registered_in_found(&self) -> bool {
        self.any_estimated() && self.trial.is_none_or(|t| t.keeps_found())
    }

    /// Whether either cloud is moved into a sensor frame found for it.
    pub fn any_estimated(&self) -> bool {
        self.p.estimated || self.q.estimated
    }

    /// The clouds in their sensors' frames (S⁻¹ applied; colours kept).
    pub fn into_sensor_frames(&self, p: &PointCloud, q: &PointCloud) -> (PointCloud, PointCloud) {
        let to_sensor = |cloud: &PointCloud, s: &SensorPose| PointCloud {
            points: s.pose.inverse().apply_all(&cloud.points),
            colors: cloud.colors.clone(),
        };
        (to_sensor(p, &self.p), to_sensor(q, &self.q))
    }

    /// A transform between the sensor frames (P's to Q's) as one between the clouds' frames.
    pub fn back(&self, t: &Rigid) -> Rigid {
        self.q.pose * t * self.p.pose.inverse()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{isotropic_errors, random_rigid};
    use crate::rng::Rng;

    #[test]
    fn a_transform_between_sensor_frames_maps_the_clouds_own_points() {
        let mut rng = Rng::new(3);
        let (sp, sq, t) = (random_rigid(&mut rng, 2.0), random_rigid(&mut rng, 2.0), random_rigid(&mut rng, 1.0));
        let pose = |pose| SensorPose { pose, seen: 1.0, estimated: true };
        let frames = SensorFrames { p: pose(sp), q: pose(sq), trial: None };
        // A point x of P in its own frame is sp⁻¹ x in P's sensor frame, t sp⁻¹ x in Q's sensor
        // frame and sq t sp⁻¹ x in Q's own frame.
        let x = [0.3f32, -1.2, 2.5];
        let (own, through) = (frames.back(&t).apply(x), sq.apply(t.apply(sp.inverse().apply(x))));
        for k in 0..3 {
            assert!((own[k] - through[k]).abs() < 1e-5, "{own:?} vs {through:?}");
        }
        let (re, te) = isotropic_errors(&SensorFrames::given().back(&t), &t);
        assert!(re < 1e-9 && te < 1e-9);
    }
}
