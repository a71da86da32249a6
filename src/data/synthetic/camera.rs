//! Camera paths. `Walk` models a person scanning a room with a hand-held camera: walking
//! round a loop through the free middle of the room at a varying pace, pausing, turning to
//! look at walls and furniture and back, at a slowly changing height, pitch and roll, with
//! hand shake. `Orbit` keeps the old steady circle that turns exactly `deg_per_frame` per
//! frame (tests use it where they need a known rotation between frames).

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::Serialize;

use rayon::prelude::*;

use super::room::Loop;
use super::scene::Scene;
use super::SynthConfig;
use crate::geometry::se3::rigid;
use crate::geometry::{Intrinsics, Rigid};
use crate::rng::Rng;

/// Which path the camera follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub enum PathKind {
    /// A hand-held walk-through (pauses, turns, varying height, pitch and roll).
    #[default]
    Walk,
    /// A steady circle turning exactly `deg_per_frame` per frame.
    Orbit,
}

/// A sum of sines: slow drifts and fast hand shake, each term (amplitude, period in frames,
/// phase).
#[derive(Debug, Clone, Serialize)]
struct Wave(Vec<[f64; 3]>);

impl Wave {
    fn random(rng: &mut Rng, terms: &[(f64, f64, f64, f64)]) -> Wave {
        Wave(terms.iter().map(|&(a0, a1, p0, p1)| [rng.range(a0, a1), rng.range(p0, p1), rng.range(0.0, 6.3)]).collect())
    }
    fn at(&self, k: f64) -> f64 {
        self.0.iter().map(|t| t[0] * (std::f64::consts::TAU * k / t[1] + t[2]).sin()).sum()
    }
}

/// A camera path: the pose of every frame, the same for a frame whatever the sequence length.
#[derive(Debug, Clone, Serialize)]
pub struct CameraPath {
    pub kind: PathKind,
    pub walk: Loop,
    yaw0: f64,
    deg_per_frame: f64,
    /// Per frame: position on the loop (angle) and where the camera looks relative to
    /// straight outwards from the loop's centre (radians). Walk only.
    #[serde(skip)]
    track: Vec<[f64; 2]>,
    /// The walk's pace per block of [`BLOCK`] frames, a multiple of `deg_per_frame` (all 1
    /// unless [`CameraPath::calibrate`] set them).
    pub paces: Vec<f64>,
    /// Per frame: the loop angle at those paces.
    #[serde(skip)]
    theta: Vec<f64>,
    height: Wave,
    pitch: Wave,
    roll: Wave,
    shake: [Wave; 3],
    pitch0: f64,
    height0: f64,
}

/// Frames the walk's schedule always covers (whatever the sequence length), so that a
/// frame's pose and the calibrated pace do not depend on how many frames are written.
const HORIZON: usize = 400;

/// Frames per block of constant pace (the pace eases from one block's to the next over the
/// first 10 frames of a block).
const BLOCK: usize = 25;

/// Frames a moving average over which the walk's speeds are smoothed (twice).
const SMOOTH: usize = 15;

impl CameraPath {
    pub fn new(walk: Loop, cfg: &SynthConfig, rng: &mut Rng) -> CameraPath {
        let yaw0 = rng.range(0.0, std::f64::consts::TAU);
        let deg = std::f64::consts::PI / 180.0;
        let height = Wave::random(rng, &[(0.05, 0.12, 150.0, 320.0), (0.02, 0.05, 40.0, 90.0)]);
        let pitch = Wave::random(rng, &[(4.0 * deg, 9.0 * deg, 150.0, 320.0), (2.0 * deg, 5.0 * deg, 40.0, 90.0)]);
        let roll = Wave::random(rng, &[(2.0 * deg, 5.0 * deg, 100.0, 260.0), (0.5 * deg, 1.5 * deg, 30.0, 60.0)]);
        let shake_terms = [(0.1 * deg, 0.25 * deg, 6.0, 9.0), (0.08 * deg, 0.2 * deg, 11.0, 17.0), (0.05 * deg, 0.1 * deg, 3.0, 5.0)];
        let shake = [Wave::random(rng, &shake_terms), Wave::random(rng, &shake_terms), Wave::random(rng, &shake_terms)];
        let (pitch0, height0) = (rng.range(-22.0, -10.0) * deg, rng.range(1.3, 1.6));
        let sway = Wave::random(rng, &[(4.0 * deg, 10.0 * deg, 200.0, 360.0), (2.0 * deg, 5.0 * deg, 50.0, 90.0)]);
        let track = if cfg.path == PathKind::Walk {
            walk_track(rng, (cfg.frames + 4 * SMOOTH).max(HORIZON), cfg.deg_per_frame * deg, &sway)
        } else {
            Vec::new()
        };
        let paces = vec![1.0; track.len().div_ceil(BLOCK)];
        let mut path = CameraPath {
            kind: cfg.path,
            walk,
            yaw0,
            deg_per_frame: cfg.deg_per_frame,
            track,
            paces,
            theta: Vec::new(),
            height,
            pitch,
            roll,
            shake,
            pitch0,
            height0,
        };
        path.retime();
        path
    }

    /// The loop angle of every frame from the schedule and the paces.
    fn retime(&mut self) {
        let m = |j: usize| {
            let b = (j / BLOCK).min(self.paces.len() - 1);
            let prev = self.paces[b.saturating_sub(1)];
            prev + (self.paces[b] - prev) * ((j % BLOCK) as f64 / 10.0).min(1.0)
        };
        self.theta = Vec::with_capacity(self.track.len());
        let mut theta = self.track.first().map_or(0.0, |t| t[0]);
        for j in 0..self.track.len() {
            self.theta.push(theta);
            if j + 1 < self.track.len() {
                theta += m(j) * (self.track[j + 1][0] - self.track[j][0]);
            }
        }
    }

    /// Camera-to-world pose of frame `k` (camera axes: x right, y down, z forward).
    pub fn pose(&self, k: usize) -> Rigid {
        let t = k as f64;
        match self.kind {
            PathKind::Orbit => {
                let yaw = self.yaw0 + (self.deg_per_frame * t).to_radians();
                let pitch = (-12.0 + 6.0 * (0.02 * t).sin()).to_radians();
                let p = self.walk.point(0.8 * yaw);
                look(Vector3::new(p[0], p[1], 1.4 + 0.1 * (0.013 * t).sin()), yaw, pitch, 0.0)
            }
            PathKind::Walk => {
                let k = k.min(self.track.len() - 1);
                let (theta, offset) = (self.theta[k], self.track[k][1]);
                let p = self.walk.point(theta);
                let s = &self.shake;
                let pos = Vector3::new(p[0] + 0.01 * s[1].at(t + 50.0), p[1] + 0.01 * s[2].at(t + 90.0), self.height0 + self.height.at(t));
                let yaw = self.yaw0 + theta + offset + s[0].at(t);
                look(pos, yaw, self.pitch0 + self.pitch.at(t) + s[1].at(t), self.roll.at(t) + s[2].at(t))
            }
        }
    }
}

impl CameraPath {
    /// Sets the walk's pace block by block so that frames `gap` apart overlap by about
    /// `target`, as a person slows down near things and hurries past a bare wall: first one
    /// pace for the first `gap` frames, then, greedily, each block's pace so that its last
    /// frame and the frame `gap` before it overlap by the target, estimated from small ideal
    /// depth renders (see [`view_overlap`]). Paces change by at most a factor of 2 between
    /// blocks. Covers [`HORIZON`] frames whatever the sequence length.
    pub fn calibrate(&mut self, scene: &Scene, gap: usize, target: f64) {
        if self.kind != PathKind::Walk || gap == 0 {
            return;
        }
        let k = intrinsics(64, 48);
        let first = gap.div_ceil(BLOCK).min(self.paces.len());
        let pick = |path: &CameraPath, blocks: std::ops::Range<usize>, candidates: Vec<f64>, pair: (usize, usize), prev: f64| -> f64 {
            let score: Vec<f64> = candidates
                .par_iter()
                .map(|&p| {
                    let mut trial = path.clone();
                    for b in blocks.clone() {
                        trial.paces[b] = p;
                    }
                    trial.retime();
                    // More than a quarter turn round the loop is never what was meant (going
                    // round further brings the view back: a false match).
                    if (trial.theta[pair.1] - trial.theta[pair.0]).abs() > std::f64::consts::FRAC_PI_2 {
                        return f64::INFINITY;
                    }
                    let ov = view_overlap(scene, &k, &trial.pose(pair.0), &trial.pose(pair.1));
                    (ov - target).abs() + 0.02 * (p / prev).ln().abs()
                })
                .collect();
            // Ties (all too fast) go to the slowest.
            let best =
                (0..candidates.len()).min_by(|&a, &b| score[a].total_cmp(&score[b]).then(candidates[a].total_cmp(&candidates[b]))).unwrap();
            candidates[best]
        };
        let all = 0..self.paces.len();
        let p = pick(self, all.clone(), (0..27).map(|i| 0.1 * 2f64.powf(i as f64 / 5.0)).collect(), (0, gap), 1.0);
        for b in all {
            self.paces[b] = p;
        }
        for b in first..self.paces.len() {
            let end = ((b + 1) * BLOCK).min(self.track.len() - 1);
            let prev = self.paces[b - 1];
            let candidates = (-6..=6).map(|i| prev * 2f64.powf(i as f64 / 6.0)).collect();
            let p = pick(self, b..self.paces.len(), candidates, (end.saturating_sub(gap), end), prev);
            for q in b..self.paces.len() {
                self.paces[q] = p;
            }
        }
        self.retime();
    }
}

/// An estimate of the overlap ratio of two views (the mean of both directions): the share of
/// one view's surface (pixels weighted by the area they cover, within 4 m) that the other
/// view sees, from ideal depth renders through `k`.
pub fn view_overlap(scene: &Scene, k: &Intrinsics, a: &Rigid, b: &Rigid) -> f64 {
    let view = |pose: &Rigid| -> Vec<Option<(Vector3<f64>, f64, f64)>> {
        let rot = pose.rotation.to_rotation_matrix();
        let o = pose.translation.vector;
        (0..k.height as usize * k.width as usize)
            .map(|i| {
                let (col, row) = ((i % k.width as usize) as f64, (i / k.width as usize) as f64);
                let d = rot * Vector3::new((col - k.cx) / k.fx, (row - k.cy) / k.fy, 1.0);
                scene.cast(&o, &d).filter(|h| h.t > 0.3 && h.t < 4.0).map(|h| {
                    let cos = h.normal.dot(&d).abs() / d.norm();
                    (o + d * h.t, h.t, h.t * h.t / cos.max(0.2))
                })
            })
            .collect()
    };
    let (va, vb) = (view(a), view(b));
    let seen = |from: &[Option<(Vector3<f64>, f64, f64)>], other: &Rigid, depth: &[Option<(Vector3<f64>, f64, f64)>]| -> f64 {
        let (mut hit, mut all) = (0.0, 0.0);
        let inv = other.inverse();
        for (p, _, w) in from.iter().flatten() {
            all += w;
            let c = inv.transform_point(&nalgebra::Point3::from(*p));
            if c.z <= 0.0 {
                continue;
            }
            let (u, v) = ((k.fx * c.x / c.z + k.cx).round(), (k.fy * c.y / c.z + k.cy).round());
            if u < 0.0 || v < 0.0 || u >= k.width as f64 || v >= k.height as f64 {
                continue;
            }
            if let Some((_, z, _)) = depth[v as usize * k.width as usize + u as usize] {
                hit += w * (((c.z - z).abs() < 0.05 + 0.03 * z) as u8 as f64);
            }
        }
        if all > 0.0 {
            hit / all
        } else {
            0.0
        }
    };
    (seen(&va, b, &vb) + seen(&vb, a, &va)) / 2.0
}

/// The walk's schedule: a run of segments of steady walking (turning `rate` radians per
/// frame, give or take a quarter), short pauses and quick turns, smoothed so the camera eases
/// into and out of each; per frame the loop angle and a look offset that sways slowly from
/// side to side. The turning sum over any 100 frames stays within about a third of
/// `100 * rate`, which is what keeps the overlap of frames 100 apart in a narrow band.
fn walk_track(rng: &mut Rng, frames: usize, rate: f64, sway: &Wave) -> Vec<[f64; 2]> {
    let mut speeds: Vec<f64> = Vec::with_capacity(frames + 100);
    let dir = if rng.index(2) == 0 { 1.0 } else { -1.0 };
    while speeds.len() < frames {
        let (len, v) = match rng.index(20) {
            0..=10 => (30 + rng.index(60), rng.range(0.75, 1.25)),
            11..=14 => (8 + rng.index(12), 0.0),
            _ => (10 + rng.index(10), rng.range(1.6, 2.2)),
        };
        speeds.extend(std::iter::repeat_n(dir * v * rate, len));
    }
    let smooth = |x: &[f64]| -> Vec<f64> {
        (0..x.len())
            .map(|i| {
                let (lo, hi) = (i.saturating_sub(SMOOTH / 2), (i + SMOOTH / 2 + 1).min(x.len()));
                x[lo..hi].iter().sum::<f64>() / (hi - lo) as f64
            })
            .collect()
    };
    let mut theta = 0.0;
    smooth(&smooth(&speeds))
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let here = [theta, sway.at(k as f64)];
            theta += v;
            here
        })
        .collect()
}

/// The camera at `pos` looking along heading `yaw` (about z), `pitch` up from the horizon
/// (negative: down) and turned by `roll` about its optical axis.
fn look(pos: Vector3<f64>, yaw: f64, pitch: f64, roll: f64) -> Rigid {
    let fwd = Vector3::new(pitch.cos() * yaw.cos(), pitch.cos() * yaw.sin(), pitch.sin());
    let right0 = fwd.cross(&Vector3::z()).normalize();
    let down0 = fwd.cross(&right0);
    let (c, s) = (roll.cos(), roll.sin());
    let right = right0 * c + down0 * s;
    let down = down0 * c - right0 * s;
    rigid(Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, fwd])), pos)
}

/// The intrinsics used for a `width` x `height` synthetic camera (the 7-Scenes field of view).
pub fn intrinsics(width: u32, height: u32) -> Intrinsics {
    let f = 585.0 * width as f64 / 640.0;
    Intrinsics { fx: f, fy: f, cx: (width as f64 - 1.0) / 2.0, cy: (height as f64 - 1.0) / 2.0, width, height }
}
