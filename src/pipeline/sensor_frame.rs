//! The clouds in their sensors' frames. The network's point-pair features and the FPFH turn each
//! normal towards the sensor, and the photo pose sees each cloud from it; all three take the
//! sensor at the origin, looking along +z, as a depth camera writes its cloud. A cloud that is not
//! in that frame (moved, fused, exported) is first brought into the frame of its sensor as
//! [`sensor_pose`] finds it; the pair is registered there, and the estimate is given back in the
//! clouds' own frames: T = S_Q · T' · S_P⁻¹. A sensor found can be on the wrong side of a scene
//! that looks the same from both (a wall, a desk), while the origin of a moved cloud is often
//! still inside the room it shows; so with the verified selection the pair is registered both
//! ways and the more confident estimate is kept ([`FrameTrial`]). And a view's outline fixes its
//! sensor's turn about the view axis only to a half turn: where the estimate in the found frames
//! is not sure, the pair is also registered with a found sensor turned by a half turn
//! ([`HalfTurnTrial`]).

use crate::geometry::cloud::PointCloud;
use crate::geometry::se3::{Rigid, RigidExt};
use crate::geometry::viewpoint::{sensor_pose, SensorPose};
use nalgebra::Vector3;

/// P's and Q's sensors, each the identity where the cloud is already in its sensor's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorFrames {
    pub p: SensorPose,
    pub q: SensorPose,
    /// Where a sensor was found and the selection is verified: the confidences of the estimates
    /// made in the found frames and in the given ones.
    pub trial: Option<FrameTrial>,
    /// Where the found frames were also tried with a sensor turned by a half turn.
    pub half_turn: Option<HalfTurnTrial>,
}

/// The found frames tried with a sensor turned by a half turn about its view axis
/// ([`SensorFrames::half_turned`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfTurnTrial {
    /// The confidence of the estimate made in the turned frames.
    pub confidence: f64,
    /// Whether it was kept: then `p` and `q` are the turned sensors.
    pub kept: bool,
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
        SensorFrames { p: origin, q: origin, trial: None, half_turn: None }
    }

    /// Each cloud's sensor: the origin where it sees the cloud, else the one found.
    pub fn find(p: &PointCloud, q: &PointCloud) -> SensorFrames {
        let (p, q) = rayon::join(|| sensor_pose(&p.points), || sensor_pose(&q.points));
        SensorFrames { p, q, trial: None, half_turn: None }
    }

    /// The same sensors with P's (where it was found, else Q's) turned by a half turn about its
    /// view axis: the turn a view's outline does not tell.
    pub fn half_turned(&self) -> SensorFrames {
        let half = Rigid::rotation(Vector3::z() * std::f64::consts::PI);
        let turn = |s: SensorPose| SensorPose { pose: s.pose * half, ..s };
        if self.p.estimated {
            SensorFrames { p: turn(self.p), ..*self }
        } else {
            SensorFrames { q: turn(self.q), ..*self }
        }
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
        let frames = SensorFrames { p: pose(sp), q: pose(sq), trial: None, half_turn: None };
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

    #[test]
    fn a_half_turned_sensor_sees_from_the_same_place_along_the_same_axis_upside_down() {
        let mut rng = Rng::new(5);
        let found = SensorPose { pose: random_rigid(&mut rng, 2.0), seen: 0.8, estimated: true };
        let origin = SensorPose { pose: Rigid::identity(), seen: 1.0, estimated: false };
        let frames = SensorFrames { p: found, q: origin, trial: None, half_turn: None };
        let turned = frames.half_turned();
        assert_eq!(turned.q, origin, "Q's sensor was not found: it stays");
        let (a, b) = (found.pose, turned.p.pose);
        assert!((a.translation.vector - b.translation.vector).norm() < 1e-12);
        let axis = |m: &Rigid, k: usize| m.rotation * Vector3::ith(k, 1.0);
        assert!((axis(&a, 2) - axis(&b, 2)).norm() < 1e-12, "the same view axis");
        assert!((axis(&a, 0) + axis(&b, 0)).norm() < 1e-12 && (axis(&a, 1) + axis(&b, 1)).norm() < 1e-12, "x and y reversed");
        // A point seen up and right of the view's centre is seen down and left from the turned one.
        let x = a.apply([0.4, -0.3, 2.0]);
        let seen = b.inverse().apply(x);
        assert!((seen[0] + 0.4).abs() < 1e-5 && (seen[1] - 0.3).abs() < 1e-5 && (seen[2] - 2.0).abs() < 1e-5, "{seen:?}");
        // With only Q's found, Q's is turned.
        let q_found = SensorFrames { p: origin, q: found, trial: None, half_turn: None }.half_turned();
        assert_eq!(q_found.p, origin);
        assert!((q_found.q.pose.rotation * Vector3::x() + axis(&a, 0)).norm() < 1e-12);
    }
}
