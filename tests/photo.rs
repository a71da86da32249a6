//! Where the photo was taken: the photo-pose candidate on the shipped example's P, with the photo
//! rendered from P's own sensor and Q = P moved by a known motion, recovers that motion; a cloud
//! that is not a single view in its sensor's frame gives no candidate, with the reason.

use std::path::Path;

use image::RgbImage;
use imlove::geometry::sampling::GridShift;
use imlove::geometry::se3::RigidExt;
use imlove::geometry::{PointCloud, Rigid};
use imlove::io::ply::read_ply;
use imlove::photo::render::render_from_sensor;
use imlove::photo::{photo_candidate, PhotoSkip, ViewUp};
use nalgebra::{Translation3, UnitQuaternion};

fn example_p() -> PointCloud {
    read_ply(Path::new("examples/synthetic-room/P.ply")).expect("the shipped example")
}

/// P's colours seen from its sensor, as a 640 x 480 photo.
fn photo_of(p: &PointCloud) -> RgbImage {
    let view = render_from_sensor(&p.points, p.colors.as_ref().expect("colours"), 0.025, 640, 480).expect("a single view");
    RgbImage::from_fn(640, 480, |x, y| {
        let g = view.gray[view.index(x as usize, y as usize)];
        image::Rgb([g, g, g])
    })
}

fn moved(p: &PointCloud, m: &Rigid) -> PointCloud {
    PointCloud { points: m.apply_all(&p.points), colors: p.colors.clone() }
}

#[test]
fn the_photo_pose_candidate_recovers_a_known_motion() {
    let p = example_p();
    let photo = photo_of(&p);
    // Q: P turned 6 degrees about the vertical and moved 10 cm, still in front of its sensor.
    let m = Rigid::from_parts(Translation3::new(0.1, 0.0, 0.05), UnitQuaternion::from_euler_angles(0.0, 6f64.to_radians(), 0.0));
    let q = moved(&p, &m);
    let c = photo_candidate(&p, &q, &photo, 0.025, GridShift::NONE, [ViewUp::Known; 2]).expect("a photo-pose candidate");
    let d = m.inverse() * c.transform;
    assert!(
        d.rotation.angle().to_degrees() < 2.0 && d.translation.vector.norm() < 0.05,
        "T off the motion by {:.2} deg, {:.3} m ({:?})",
        d.rotation.angle().to_degrees(),
        d.translation.vector.norm(),
        c.summary
    );
    assert!(c.summary.inliers_p >= 20 && c.summary.inliers_q >= 10, "{:?}", c.summary);
    // Q's pose was solved again, with more inliers, from Q seen from its first estimate (P's
    // view is the photo itself: its first pose explains nearly every match already).
    assert!(c.summary.seen_again[1], "{:?}", c.summary);
    // The candidate's support is its smaller inlier count (the poses carried through its own T
    // give back each other), and the photo does not support the identity.
    let own = c.support(&c.transform);
    assert_eq!(own, c.summary.inliers_p.min(c.summary.inliers_q));
    assert!(c.support(&Rigid::identity()) < own / 2, "identity {} vs own {own}", c.support(&Rigid::identity()));
}

#[test]
fn a_view_found_upside_down_is_matched_with_the_photo_turned() {
    // Q: P turned half a turn about its sensor's axis, as a sensor found for a moved cloud may
    // be; its view is upside down against the photo.
    let p = example_p();
    let photo = photo_of(&p);
    let m = Rigid::from_parts(Translation3::new(0.0, 0.0, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::PI));
    let q = moved(&p, &m);
    let c = photo_candidate(&p, &q, &photo, 0.025, GridShift::NONE, [ViewUp::Known, ViewUp::EitherWay]).expect("a photo-pose candidate");
    let d = m.inverse() * c.transform;
    assert!(d.rotation.angle().to_degrees() < 2.0 && d.translation.vector.norm() < 0.05, "off by {d} ({:?})", c.summary);
    assert_eq!(c.summary.half_turned, [false, true], "{:?}", c.summary);
}

#[test]
fn a_view_found_turned_aslant_is_turned_the_photos_way_up() {
    // Q: P turned 40 degrees about its sensor's axis, as a sensor found for a moved cloud may be
    // (its frustum edges fix the lines of its axes only to some degrees); neither the view as it
    // is nor the photo turned by a half turn is the same way up as the photo.
    let p = example_p();
    let photo = photo_of(&p);
    let m = Rigid::from_parts(Translation3::new(0.0, 0.0, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0, 40f64.to_radians()));
    let q = moved(&p, &m);
    let c = photo_candidate(&p, &q, &photo, 0.025, GridShift::NONE, [ViewUp::Known, ViewUp::EitherWay]).expect("a photo-pose candidate");
    let d = m.inverse() * c.transform;
    assert!(d.rotation.angle().to_degrees() < 2.0 && d.translation.vector.norm() < 0.05, "off by {d} ({:?})", c.summary);
    // Q's view was turned back by about the 40 degrees; P's, known to be the photo's way up, not.
    let turn = c.summary.view_turned_deg[1].unwrap_or_else(|| panic!("Q's view not turned ({:?})", c.summary));
    assert!((turn + 40.0).abs() < 5.0, "turned by {turn:.1} deg");
    assert_eq!(c.summary.view_turned_deg[0], None);
    assert!(c.summary.inliers_q >= 20, "{:?}", c.summary);
}

#[test]
fn a_cloud_not_in_its_sensors_frame_gives_no_candidate_and_says_why() {
    let p = example_p();
    let photo = photo_of(&p);
    let turned =
        moved(&p, &Rigid::from_parts(Translation3::new(0.0, 0.0, -3.0), UnitQuaternion::from_euler_angles(0.0, std::f64::consts::PI, 0.0)));
    let err = photo_candidate(&turned, &p, &photo, 0.025, GridShift::NONE, [ViewUp::Known; 2]).unwrap_err();
    assert_eq!(err, PhotoSkip::NotSensorView("P"));
    assert_eq!(err.to_string(), "P is not a single view in its sensor's frame");
    let grey = PointCloud { points: p.points.clone(), colors: None };
    assert_eq!(photo_candidate(&p, &grey, &photo, 0.025, GridShift::NONE, [ViewUp::Known; 2]).unwrap_err(), PhotoSkip::NoColours("Q"));
}
