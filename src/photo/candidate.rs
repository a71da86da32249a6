//! The photo-pose candidate: the photo's pose in P and in Q at the field of view that suits both,
//! composed into T (T·P ≈ Q).

use image::RgbImage;
use rayon::prelude::*;

use super::keypoints::{ratio_matches, Descriptors, Keypoints};
use super::pose::{camera_pose, focal_for, inliers, CameraPose, PixelMatch};
use super::render::{luminance, render_from_sensor};
use crate::geometry::sampling::voxel_downsample;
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

/// The photo-pose candidate of `p` and `q` (single views in their sensors' frames, with colours,
/// which are rendered after averaging on voxels of `voxel` metres) with `image`.
pub fn photo_candidate(p: &PointCloud, q: &PointCloud, image: &RgbImage, voxel: f32) -> Result<PhotoCandidate, PhotoSkip> {
    let photo = reduced(image);
    let (width, height) = (photo.width() as usize, photo.height() as usize);
    let gray: Vec<u8> = photo.pixels().map(|px| luminance(px.0)).collect();
    let views = [("P", p), ("Q", q)];
    let mut found: Vec<Result<ViewKeypoints, PhotoSkip>> = Vec::new();
    let mut photo_keys = Keypoints::default();
    rayon::join(
        || photo_keys = Keypoints::detect(&gray, width, height, |_, _| true),
        || found = views.par_iter().map(|&(name, cloud)| view_keypoints(name, cloud, voxel, width, height)).collect(),
    );
    let mut sides = Vec::new();
    for side in found {
        let (keys, points) = side?;
        let m = ratio_matches(&photo_keys, &keys, Descriptors::Both);
        sides.push(m.iter().map(|&(i, j)| PixelMatch { pixel: photo_keys.points[i], point: points[j] }).collect::<Vec<_>>());
    }
    let (cx, cy) = (width as f64 / 2.0, height as f64 / 2.0);
    let solved: Vec<Option<(f64, CameraPose, CameraPose)>> = FIELDS_OF_VIEW
        .par_iter()
        .enumerate()
        .map(|(k, &fov)| {
            let f = focal_for(fov, width);
            let pp = camera_pose(&sides[0], f, cx, cy, 2 * k as u64)?;
            let pq = camera_pose(&sides[1], f, cx, cy, 2 * k as u64 + 1)?;
            (pp.inliers >= MIN_INLIERS && pq.inliers >= MIN_INLIERS).then_some((fov, pp, pq))
        })
        .collect();
    let (fov, pp, pq) = solved.into_iter().flatten().max_by_key(|(_, a, b)| a.inliers + b.inliers).ok_or(PhotoSkip::NoPose)?;
    let summary =
        PhotoSummary { fov_deg: fov, matches_p: sides[0].len(), matches_q: sides[1].len(), inliers_p: pp.inliers, inliers_q: pq.inliers };
    let [mp, mq]: [Vec<PixelMatch>; 2] = sides.try_into().expect("two sides");
    Ok(PhotoCandidate {
        transform: pq.camera_from_cloud.inverse() * pp.camera_from_cloud,
        summary,
        sides: [(mp, pp), (mq, pq)],
        camera: (focal_for(fov, width), cx, cy),
    })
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

/// A cloud's keypoints in its view from its sensor, with the point seen at each.
type ViewKeypoints = (Keypoints, Vec<[f64; 3]>);

/// A cloud's view from its sensor: its keypoints where a point is seen, with those points.
fn view_keypoints(name: &'static str, cloud: &PointCloud, voxel: f32, width: usize, height: usize) -> Result<ViewKeypoints, PhotoSkip> {
    let down = voxel_downsample(cloud, voxel);
    let colors = down.colors.as_ref().ok_or(PhotoSkip::NoColours(name))?;
    let view = render_from_sensor(&down.points, colors, voxel, width, height).ok_or(PhotoSkip::NotSensorView(name))?;
    let keys = Keypoints::detect(&view.gray, width, height, |x, y| view.point_at(x, y).is_some());
    let points = keys.points.iter().map(|k| view.point_at(k[0], k[1]).map_or([0.0; 3], |i| down.points[i].map(f64::from))).collect();
    Ok((keys, points))
}

/// `image`, reduced to [`MAX_WIDTH`] when wider.
fn reduced(image: &RgbImage) -> RgbImage {
    if image.width() <= MAX_WIDTH {
        return image.clone();
    }
    let h = (u64::from(image.height()) * u64::from(MAX_WIDTH) / u64::from(image.width())).max(1) as u32;
    image::imageops::resize(image, MAX_WIDTH, h, image::imageops::FilterType::Triangle)
}
