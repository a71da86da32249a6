//! The photo-pose candidate: the photo's pose in P and in Q at the field of view that suits both,
//! composed into T (T·P ≈ Q).

use image::RgbImage;
use rayon::prelude::*;

use super::keypoints::{either, guided_matches, ratio_matches, Descriptors, Keypoints};
use super::pose::{camera_pose, focal_for, inliers, polished, CameraPose, PixelMatch};
use super::render::{luminance, render, render_from_sensor, Rendering};
use crate::geometry::sampling::{voxel_downsample_shifted, GridShift};
use crate::geometry::se3::RigidExt;
use crate::geometry::{PointCloud, Rigid};

/// The candidate and what it rests on.
#[derive(Clone, Debug)]
pub struct PhotoCandidate {
    /// T = (the photo's pose in Q)⁻¹ · (its pose in P).
    pub transform: Rigid,
    pub summary: PhotoSummary,
    /// Each cloud's matches (P's, Q's) and the photo's pose in it.
    sides: [(Vec<PixelMatch>, CameraPose); 2],
    /// The photo's focal length and centre (pixels) at the chosen field of view.
    camera: (f64, f64, f64),
    /// The poses composed at the other fields of view solved, best first (those seen again
    /// first): where one side's pose at the chosen field of view is wrong, another's may be right.
    pub others: Vec<Rigid>,
}

/// What the candidate rests on, as the outputs report it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhotoSummary {
    /// The photo's horizontal field of view (degrees) both poses were solved at.
    pub fov_deg: f64,
    /// Keypoint matches between the photo and each cloud's view, and how many each pose explains.
    pub matches_p: usize,
    pub matches_q: usize,
    pub inliers_p: usize,
    pub inliers_q: usize,
    /// Whether P's and Q's matches are those with the photo turned by a half turn (a found
    /// sensor's view that was upside down).
    #[serde(default)]
    pub half_turned: [bool; 2],
    /// Where P's or Q's matches are those of its view turned the way up of the photo (a found
    /// sensor's view), the turn (degrees) about the view's axis.
    #[serde(default)]
    pub view_turned_deg: [Option<f64>; 2],
    /// Whether P's and Q's poses were solved again from the clouds rendered from their first
    /// estimates (with more inliers).
    #[serde(default)]
    pub seen_again: [bool; 2],
}

/// Why there is no photo-pose candidate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PhotoSkip {
    #[error("{0} has no colours")]
    NoColours(&'static str),
    #[error("{0} is not a single view in its sensor's frame")]
    NotSensorView(&'static str),
    #[error("no field of view gives both clouds a pose with {MIN_INLIERS} inliers")]
    NoPose,
}

/// The fields of view (degrees) searched: 40 to 100 in steps of 5.
pub const FIELDS_OF_VIEW: [f64; 13] = [40.0, 45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0, 80.0, 85.0, 90.0, 95.0, 100.0];

/// Each pose must explain at least this many matches.
pub const MIN_INLIERS: usize = 5;

/// Photos are matched at most this wide (pixels); wider ones are reduced first.
const MAX_WIDTH: u32 = 640;

/// Whether a cloud's view is known to be the same way up as the photo (a cloud in its own
/// sensor's frame) or not (a sensor found for a moved cloud: its frustum edges fix the axes'
/// lines, not their signs, and those lines only to some degrees).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewUp {
    Known,
    EitherWay,
}

/// The photo-pose candidate of `p` and `q` (single views in their sensors' frames, with colours,
/// which are rendered after averaging on voxels of `voxel` metres on the `grid`) with `image`. A
/// view whose `up` is [`ViewUp::EitherWay`] is also matched with the photo turned by a half turn,
/// and rendered again turned the way up of the photo ([`view_turn`]) and matched; at each field of
/// view the match set that gives its pose the most inliers is kept. The poses of the
/// [`SEEN_AGAIN`] best fields of view are then solved again from each cloud rendered from them
/// ([`seen_again`]), and the field of view whose two poses explain the most matches is kept; the
/// poses at the other fields of view are composed too ([`PhotoCandidate::others`]).
pub fn photo_candidate(
    p: &PointCloud,
    q: &PointCloud,
    image: &RgbImage,
    voxel: f32,
    grid: GridShift,
    up: [ViewUp; 2],
) -> Result<PhotoCandidate, PhotoSkip> {
    let photo = reduced(image);
    let (width, height) = (photo.width() as usize, photo.height() as usize);
    let gray: Vec<u8> = photo.pixels().map(|px| luminance(px.0)).collect();
    let views = [("P", p), ("Q", q)];
    let mut found: Vec<Result<ViewKeypoints, PhotoSkip>> = Vec::new();
    let (mut photo_keys, mut turned_keys) = (Keypoints::default(), Keypoints::default());
    let either = up.contains(&ViewUp::EitherWay);
    rayon::join(
        || {
            rayon::join(
                || photo_keys = Keypoints::detect(&gray, width, height, |_, _| true),
                || turned_keys = if either { half_turned_keypoints(&gray, width, height) } else { Keypoints::default() },
            )
        },
        || found = views.par_iter().map(|&(name, cloud)| view_keypoints(name, cloud, voxel, grid, width, height)).collect(),
    );
    // Each side's match sets: with the photo as it is and, where the view's way up is unknown,
    // with the photo turned by a half turn and with the view turned the photo's way up.
    let found: Vec<ViewKeypoints> = found.into_iter().collect::<Result<_, _>>()?;
    let photos = [&photo_keys, &turned_keys];
    let matched_sets: Vec<(Vec<Vec<PixelMatch>>, Option<f64>)> =
        found.par_iter().zip(up).map(|(view, way)| match_sets(photos, view, way, voxel, (width, height))).collect();
    let (sides, turns): (Vec<Vec<Vec<PixelMatch>>>, Vec<Option<f64>>) = matched_sets.into_iter().unzip();
    let downs: Vec<PointCloud> = found.into_iter().map(|(_, _, down)| down).collect();
    let (cx, cy) = (width as f64 / 2.0, height as f64 / 2.0);
    // The pose of one side at focal length f: the best of its match sets (index, pose).
    let best_pose = |sets: &[Vec<PixelMatch>], f: f64, seed: u64| -> Option<(usize, CameraPose)> {
        sets.iter()
            .enumerate()
            .filter_map(|(w, m)| camera_pose(m, f, cx, cy, seed + 2 * FIELDS_OF_VIEW.len() as u64 * w as u64).map(|pose| (w, pose)))
            .max_by_key(|(w, pose)| (pose.inliers, std::cmp::Reverse(*w)))
    };
    let solved: Vec<Option<FieldOfViewPoses>> = FIELDS_OF_VIEW
        .par_iter()
        .enumerate()
        .map(|(k, &fov)| {
            let f = focal_for(fov, width);
            let pp = best_pose(&sides[0], f, 2 * k as u64)?;
            let pq = best_pose(&sides[1], f, 2 * k as u64 + 1)?;
            (pp.1.inliers >= MIN_INLIERS && pq.1.inliers >= MIN_INLIERS).then_some((fov, pp, pq))
        })
        .collect();
    let mut solved: Vec<FieldOfViewPoses> = solved.into_iter().flatten().collect();
    // The best fields of view first (of equals, the widest, as before the poses were seen again).
    solved.reverse();
    solved.sort_by_key(|(_, a, b)| std::cmp::Reverse(a.1.inliers + b.1.inliers));
    // Each of the best poses seen again: each cloud rendered from the photo's pose in it, its
    // keypoints matched with the photo's near their places, the pose solved again from them and
    // kept where it explains more. The field of view whose two poses explain the most wins.
    let seen = |rank: usize, fov: f64, side: usize, (way, pose): (usize, CameraPose)| -> Side {
        let first = Side { matches: sides[side][way].clone(), pose, way, seen_again: false };
        let again =
            seen_again(&downs[side], voxel, width, height, &photo_keys, &pose, focal_for(fov, width), 100 + 2 * rank as u64 + side as u64);
        match again {
            Some((pose, matches)) if pose.inliers > first.pose.inliers => Side { matches, pose, seen_again: true, ..first },
            _ => first,
        }
    };
    let mut seen_best: Vec<(f64, Side, Side)> = solved
        .iter()
        .take(SEEN_AGAIN)
        .enumerate()
        .map(|(rank, &(fov, pp, pq))| {
            let (sp, sq) = rayon::join(|| seen(rank, fov, 0, pp), || seen(rank, fov, 1, pq));
            (fov, sp, sq)
        })
        .collect();
    if seen_best.is_empty() {
        return Err(PhotoSkip::NoPose);
    }
    let explained = |(_, sp, sq): &(f64, Side, Side)| sp.pose.inliers + sq.pose.inliers;
    let best = (0..seen_best.len()).fold(0, |b, i| if explained(&seen_best[i]) > explained(&seen_best[b]) { i } else { b });
    // The poses at the other fields of view, for the candidates beside this one.
    let others = (seen_best.iter().enumerate().filter(|&(i, _)| i != best).map(|(_, (_, sp, sq))| composed(&sp.pose, &sq.pose)))
        .chain(solved.iter().skip(SEEN_AGAIN).map(|(_, (_, pp), (_, pq))| composed(pp, pq)))
        .collect();
    let (fov, sp, sq) = seen_best.swap_remove(best);
    let summary = PhotoSummary {
        fov_deg: fov,
        matches_p: sp.matches.len(),
        matches_q: sq.matches.len(),
        inliers_p: sp.pose.inliers,
        inliers_q: sq.pose.inliers,
        half_turned: [sp.way == HALF_TURNED_PHOTO, sq.way == HALF_TURNED_PHOTO],
        view_turned_deg: [turns[0].filter(|_| sp.way == TURNED_VIEW), turns[1].filter(|_| sq.way == TURNED_VIEW)]
            .map(|t| t.map(f64::to_degrees)),
        seen_again: [sp.seen_again, sq.seen_again],
    };
    Ok(PhotoCandidate {
        transform: composed(&sp.pose, &sq.pose),
        summary,
        sides: [(sp.matches, sp.pose), (sq.matches, sq.pose)],
        camera: (focal_for(fov, width), cx, cy),
        others,
    })
}

/// T (T·P ≈ Q) from the photo's pose in P and its pose in Q.
fn composed(in_p: &CameraPose, in_q: &CameraPose) -> Rigid {
    in_q.camera_from_cloud.inverse() * in_p.camera_from_cloud
}

/// A field of view (degrees) and the photo's pose at it in P and in Q, each with the index of the
/// match set it was solved from (1: with the photo turned by a half turn).
type FieldOfViewPoses = (f64, (usize, CameraPose), (usize, CameraPose));

/// How many of the best fields of view have their poses seen again.
const SEEN_AGAIN: usize = 3;

/// One cloud's side of the candidate: its matches with the photo and the photo's pose in it.
struct Side {
    matches: Vec<PixelMatch>,
    pose: CameraPose,
    /// The match set it was solved from: 0 (the photo and the view as they are),
    /// [`HALF_TURNED_PHOTO`] or [`TURNED_VIEW`].
    way: usize,
    /// The pose was solved again from the view rendered from the first.
    seen_again: bool,
}

/// The pixels within which a keypoint of the view rendered from the photo's first pose is
/// matched with the photo's.
const GUIDE_RADIUS_PX: f32 = 40.0;

/// The photo's pose in `down` (a cloud averaged on voxels of `voxel` metres) solved again from
/// the view rendered from `pose` at focal length `f`: its keypoints matched with `photo`'s
/// within [`GUIDE_RADIUS_PX`], by upright descriptors.
#[allow(clippy::too_many_arguments)]
fn seen_again(
    down: &PointCloud,
    voxel: f32,
    width: usize,
    height: usize,
    photo: &Keypoints,
    pose: &CameraPose,
    f: f64,
    seed: u64,
) -> Option<(CameraPose, Vec<PixelMatch>)> {
    let colors = down.colors.as_ref()?;
    let view = render(&pose.camera_from_cloud.apply_all(&down.points), colors, voxel, width, height, f);
    let keys = Keypoints::detect_upright(&view.gray, width, height, |x, y| view.point_at(x, y).is_some());
    let matches: Vec<PixelMatch> = guided_matches(photo, &keys, GUIDE_RADIUS_PX)
        .into_iter()
        .filter_map(|(i, j)| {
            let k = view.point_at(keys.points[j][0], keys.points[j][1])?;
            Some(PixelMatch { pixel: photo.points[i], point: down.points[k].map(f64::from) })
        })
        .collect();
    let (cx, cy) = (width as f64 / 2.0, height as f64 / 2.0);
    let solved = camera_pose(&matches, f, cx, cy, seed)?;
    Some((polished(&solved, &matches, f, cx, cy), matches))
}

/// A side's match sets after the first (the photo and the view as they are): the photo turned by
/// a half turn, then the view turned the photo's way up.
const HALF_TURNED_PHOTO: usize = 1;
const TURNED_VIEW: usize = 2;

/// A side's match sets and, where its view was turned the photo's way up, the turn (radians):
/// `photos` holds the photo's keypoints as it is and turned by a half turn.
fn match_sets(
    photos: [&Keypoints; 2],
    (keys, points, down): &ViewKeypoints,
    way: ViewUp,
    voxel: f32,
    (width, height): (usize, usize),
) -> (Vec<Vec<PixelMatch>>, Option<f64>) {
    if way != ViewUp::EitherWay {
        return (vec![matched(photos[0], keys, points)], None);
    }
    // The turned descriptors' matches serve the first set and find the view's turn.
    let oriented = ratio_matches(photos[0], keys, Descriptors::Oriented);
    let as_is = either(ratio_matches(photos[0], keys, Descriptors::Upright), &oriented);
    let mut sets = vec![pixel_matches(photos[0], points, &as_is), matched(photos[1], keys, points)];
    let turn = view_turn(photos[0], keys, &oriented);
    let turned = turn.and_then(|t| turned_view_keypoints(down, voxel, width, height, t));
    if let Some((keys, points)) = &turned {
        sets.push(matched(photos[0], keys, points));
    }
    (sets, turned.and(turn))
}

/// The matches of the photo's keypoints with a view's (`points`: the point seen at each).
fn matched(photo: &Keypoints, keys: &Keypoints, points: &[[f64; 3]]) -> Vec<PixelMatch> {
    pixel_matches(photo, points, &ratio_matches(photo, keys, Descriptors::Both))
}

/// Keypoint matches (photo's index, view's index) as the photo's pixels and the points seen there.
fn pixel_matches(photo: &Keypoints, points: &[[f64; 3]], pairs: &[(usize, usize)]) -> Vec<PixelMatch> {
    pairs.iter().map(|&(i, j)| PixelMatch { pixel: photo.points[i], point: points[j] }).collect()
}

/// The turn (radians, about the view's axis) that brings a view the photo's way up: the most
/// common difference of orientation between the keypoints matched by their turned descriptors
/// (`oriented`, photo's index and view's) (the circular mean of those within [`TURN_WINDOW_DEG`] of the fullest bins). `None` where
/// fewer than [`MIN_TURN_VOTES`] agree, or the turn is within [`MIN_TURN_DEG`] of none (the
/// view is the photo's way up already). The upright descriptors, which tell apart more
/// keypoints, match only within some degrees of the same way up; the turned ones find the turn.
fn view_turn(photo: &Keypoints, view: &Keypoints, oriented: &[(usize, usize)]) -> Option<f64> {
    use std::f64::consts::{PI, TAU};
    const BINS: usize = 36;
    let diffs: Vec<f64> = oriented.iter().map(|&(i, j)| (f64::from(photo.angles[i]) - f64::from(view.angles[j])).rem_euclid(TAU)).collect();
    let mut bins = [0usize; BINS];
    for d in &diffs {
        bins[((d / TAU * BINS as f64) as usize).min(BINS - 1)] += 1;
    }
    let window = |b: usize| bins[(b + BINS - 1) % BINS] + bins[b] + bins[(b + 1) % BINS];
    let peak = (0..BINS).max_by_key(|&b| window(b))?;
    let centre = (peak as f64 + 0.5) / BINS as f64 * TAU;
    let off: Vec<f64> =
        diffs.iter().map(|d| (d - centre + PI).rem_euclid(TAU) - PI).filter(|e| e.abs() <= TURN_WINDOW_DEG.to_radians()).collect();
    if off.len() < MIN_TURN_VOTES {
        return None;
    }
    let turn = (centre + off.iter().sum::<f64>() / off.len() as f64 + PI).rem_euclid(TAU) - PI;
    (turn.abs() > MIN_TURN_DEG.to_radians()).then_some(turn)
}

/// [`view_turn`]'s window about the fullest bins (degrees), the votes it needs, and the least
/// turn worth a view of its own (degrees).
const TURN_WINDOW_DEG: f64 = 15.0;
const MIN_TURN_VOTES: usize = 6;
const MIN_TURN_DEG: f64 = 8.0;

/// The keypoints of the view of `down` (a cloud averaged on voxels of `voxel` metres) from its
/// sensor turned by `turn` radians about its axis, with the point (in `down`'s frame) seen at
/// each; `None` without colours or a view.
fn turned_view_keypoints(down: &PointCloud, voxel: f32, width: usize, height: usize, turn: f64) -> Option<(Keypoints, Vec<[f64; 3]>)> {
    let colors = down.colors.as_ref()?;
    let (c, s) = (turn.cos() as f32, turn.sin() as f32);
    let turned: Vec<[f32; 3]> = down.points.iter().map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]]).collect();
    let view = render_from_sensor(&turned, colors, voxel, width, height)?;
    Some(seen_keypoints(&view, down))
}

/// The keypoints of a rendered view of `down` where a point is seen, with those points.
fn seen_keypoints(view: &Rendering, down: &PointCloud) -> (Keypoints, Vec<[f64; 3]>) {
    let keys = Keypoints::detect(&view.gray, view.width, view.height, |x, y| view.point_at(x, y).is_some());
    let points = keys.points.iter().map(|k| view.point_at(k[0], k[1]).map_or([0.0; 3], |i| down.points[i].map(f64::from))).collect();
    (keys, points)
}

/// The keypoints of the grey picture turned by a half turn, at their places in the picture as
/// it is (upright descriptors of the turned picture: a view that is upside down matches them).
fn half_turned_keypoints(gray: &[u8], width: usize, height: usize) -> Keypoints {
    let turned: Vec<u8> = gray.iter().rev().copied().collect();
    let mut keys = Keypoints::detect(&turned, width, height, |_, _| true);
    for k in &mut keys.points {
        *k = [(width - 1) as f32 - k[0], (height - 1) as f32 - k[1]];
    }
    keys
}

impl PhotoCandidate {
    /// How far the photo supports `t` (T·P ≈ Q): the photo's pose in P carried to Q by `t`
    /// explains this many of Q's matches, and its pose in Q carried back explains as many of P's
    /// or more (the smaller of the two). The photo-pose candidate's own support is the smaller of
    /// its inlier counts.
    pub fn support(&self, t: &Rigid) -> usize {
        let (f, cx, cy) = self.camera;
        let [(mp, pp), (mq, pq)] = &self.sides;
        let in_q = inliers(&(pp.camera_from_cloud * t.inverse()), mq, f, cx, cy);
        let in_p = inliers(&(pq.camera_from_cloud * t), mp, f, cx, cy);
        in_p.min(in_q)
    }
}

/// A cloud's keypoints in its view from its sensor, with the point seen at each, and the cloud
/// averaged on voxels that was rendered.
type ViewKeypoints = (Keypoints, Vec<[f64; 3]>, PointCloud);

/// A cloud's view from its sensor: its keypoints where a point is seen, with those points.
fn view_keypoints(
    name: &'static str,
    cloud: &PointCloud,
    voxel: f32,
    grid: GridShift,
    width: usize,
    height: usize,
) -> Result<ViewKeypoints, PhotoSkip> {
    let down = voxel_downsample_shifted(cloud, voxel, grid);
    let colors = down.colors.as_ref().ok_or(PhotoSkip::NoColours(name))?;
    let view = render_from_sensor(&down.points, colors, voxel, width, height).ok_or(PhotoSkip::NotSensorView(name))?;
    let (keys, points) = seen_keypoints(&view, &down);
    Ok((keys, points, down))
}

/// `image`, reduced to [`MAX_WIDTH`] when wider.
fn reduced(image: &RgbImage) -> RgbImage {
    if image.width() <= MAX_WIDTH {
        return image.clone();
    }
    let h = (u64::from(image.height()) * u64::from(MAX_WIDTH) / u64::from(image.width())).max(1) as u32;
    image::imageops::resize(image, MAX_WIDTH, h, image::imageops::FilterType::Triangle)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{isotropic_errors, rigid};
    use nalgebra::{Rotation3, Vector3};

    /// A corner of a room 2 cm apart (a back wall, a side wall, a floor), coloured by a texture of
    /// blobs and stripes over the surfaces.
    fn textured_corner() -> PointCloud {
        let texture = |a: f32, b: f32| {
            let s = (a * 9.0).sin() * (b * 7.0).cos() + (a * 2.1 + b * 3.3).sin() + ((a - 0.4).hypot(b + 0.3) * 13.0).cos();
            let g = (128.0 + 60.0 * s).clamp(0.0, 255.0) as u8;
            [g, g, g]
        };
        let (mut points, mut colors) = (Vec::new(), Vec::new());
        let steps = |from: f32, to: f32| (0..=((to - from) / 0.02) as usize).map(move |k| from + 0.02 * k as f32);
        for x in steps(-2.0, 2.0) {
            for y in steps(-1.2, 1.2) {
                points.push([x, y, 3.0]);
                colors.push(texture(x, y));
            }
            for z in steps(1.0, 3.0) {
                points.push([x, 1.2, z]);
                colors.push(texture(x + 5.0, z));
            }
        }
        for z in steps(1.0, 3.0) {
            for y in steps(-1.2, 1.2) {
                points.push([-2.0, y, z]);
                colors.push(texture(z + 9.0, y));
            }
        }
        PointCloud { points, colors: Some(colors) }
    }

    #[test]
    fn a_rough_photo_pose_is_sharpened_by_the_view_rendered_from_it() {
        let cloud = textured_corner();
        let (width, height, voxel) = (320, 240, 0.02);
        let f = focal_for(65.0, width);
        // The photo: the corner seen from a camera turned 10 degrees and moved.
        let truth = rigid(Rotation3::from_axis_angle(&Vector3::y_axis(), 10f64.to_radians()), Vector3::new(0.2, -0.1, 0.1));
        let photo = render(&truth.apply_all(&cloud.points), cloud.colors.as_deref().expect("colours"), voxel, width, height, f);
        let photo_keys = Keypoints::detect(&photo.gray, width, height, |_, _| true);
        assert!(photo_keys.len() > 50, "{} keypoints", photo_keys.len());
        // A first pose 4 degrees and 10 cm off.
        let off = rigid(Rotation3::from_axis_angle(&Vector3::x_axis(), 4f64.to_radians()), Vector3::new(0.1, 0.0, -0.05));
        let rough = CameraPose { camera_from_cloud: off * truth, inliers: 0 };
        let (seen, matches) = seen_again(&cloud, voxel, width, height, &photo_keys, &rough, f, 7).expect("a pose");
        let (re, te) = isotropic_errors(&seen.camera_from_cloud, &truth);
        assert!(seen.inliers >= 30 && re < 1.0 && te < 0.05, "{} of {} inliers, {re:.2} deg, {te:.3} m", seen.inliers, matches.len());
        // The view from a pose far off finds no such pose.
        let far = CameraPose {
            camera_from_cloud: rigid(Rotation3::from_axis_angle(&Vector3::x_axis(), 0.6), Vector3::zeros()) * truth,
            inliers: 0,
        };
        let wrong = seen_again(&cloud, voxel, width, height, &photo_keys, &far, f, 7).map_or(0, |(p, _)| p.inliers);
        assert!(wrong < seen.inliers / 3, "{wrong} inliers from far off");
    }
}
