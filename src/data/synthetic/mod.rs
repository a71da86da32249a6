//! Synthetic RGB-D sequences of procedural rooms, written in the per-frame layout
//! (`frame-%06d.{color.png,depth.png,pose.txt}`, `camera-intrinsics.txt`, `scene.json`) with
//! exact poses. The same seed always gives the same files.
//!
//! The pieces, each in its own file:
//! - [`room`]: floor plan (rectangle, L-shape, alcove), walls, doors, windows, lights;
//! - [`furniture`]: tables, chairs, desks, shelves with books, sofas, cabinets, clutter;
//! - [`scene`]: the room assembled around the camera's walk, and ray casting;
//! - [`primitives`]: boxes, cylinders, spheres and the bounding-volume hierarchy;
//! - [`materials`]: procedural textures;
//! - [`camera`]: the hand-held walk (or a steady orbit) and the intrinsics;
//! - [`sensor`]: the depth sensor's noise, holes, range and quantisation;
//! - [`render`]: shading and the colour camera.

pub mod camera;
pub mod furniture;
pub mod materials;
pub mod primitives;
pub mod render;
pub mod room;
pub mod scene;
pub mod sensor;

use std::path::Path;

use rayon::prelude::*;
use serde::Serialize;

pub use self::camera::{intrinsics, CameraPath, PathKind};
pub use self::render::{render, render_frame};
pub use self::scene::Scene;
pub use self::sensor::SensorModel;
use crate::error::{Error, Result};
use crate::geometry::Intrinsics;
use crate::io::image::{write_depth_png, write_rgb_png};
use crate::io::{matrix, write_atomic};
pub use crate::rng::Rng;

/// What to generate.
#[derive(Debug, Clone, Serialize)]
pub struct SynthConfig {
    pub seed: u64,
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    /// The camera's pace: on the orbit, the exact yaw change per frame (degrees); on the walk,
    /// the typical turning rate while it moves (pauses and look-arounds vary it).
    pub deg_per_frame: f64,
    /// The camera path.
    pub path: PathKind,
    /// Write the true depth (rounded to millimetres) instead of the sensor model's.
    pub ideal_depth: bool,
    /// Walk only: scale the pace per room so that frames 100 apart overlap by about this
    /// ratio (the paper's triplets: 15-40%); 0 keeps the pace `deg_per_frame` gives.
    pub walk_overlap: f64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            seed: 0,
            frames: 300,
            width: 640,
            height: 480,
            deg_per_frame: 0.3,
            path: PathKind::Walk,
            ideal_depth: false,
            walk_overlap: 0.25,
        }
    }
}

/// The scene and camera path of a configuration (what `generate` renders).
pub fn setup(cfg: &SynthConfig) -> (Scene, CameraPath) {
    let mut rng = Rng::new(cfg.seed);
    let scene = Scene::random(&mut rng);
    let mut path = CameraPath::new(scene.walk.clone(), cfg, &mut rng);
    if cfg.walk_overlap > 0.0 {
        path.calibrate(&scene, 100, cfg.walk_overlap);
    }
    (scene, path)
}

/// Generates a sequence into `out` (created if needed); `on_frame` is called after each frame.
pub fn generate(cfg: &SynthConfig, out: &Path, on_frame: &(dyn Fn() + Sync)) -> Result<()> {
    if cfg.frames == 0 || cfg.width < 8 || cfg.height < 8 {
        return Err(Error::Invalid("synth needs at least 1 frame and an image of at least 8x8".into()));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let (scene, path) = setup(cfg);
    let sensor = SensorModel::default();
    let sensor = (!cfg.ideal_depth).then_some(&sensor);
    let k = intrinsics(cfg.width, cfg.height);
    let ktxt = format!("{} 0 {}\n0 {} {}\n0 0 1\n", k.fx, k.cx, k.fy, k.cy);
    write_atomic(&out.join("camera-intrinsics.txt"), ktxt.as_bytes())?;
    (0..cfg.frames).into_par_iter().try_for_each(|i| -> Result<()> {
        let pose = path.pose(i);
        let (img, depth) = render_frame(&scene, &k, &pose, sensor, cfg.seed, i);
        write_rgb_png(&out.join(format!("frame-{i:06}.color.png")), &img)?;
        write_depth_png(&out.join(format!("frame-{i:06}.depth.png")), &depth)?;
        write_atomic(&out.join(format!("frame-{i:06}.pose.txt")), matrix::format_rigid(&pose).as_bytes())?;
        on_frame();
        Ok(())
    })?;
    #[derive(Serialize)]
    struct SceneFile<'a> {
        generator: String,
        config: &'a SynthConfig,
        intrinsics: Intrinsics,
        sensor: Option<&'a SensorModel>,
        camera: &'a CameraPath,
        scene: &'a Scene,
    }
    let file = SceneFile {
        generator: format!("imlove {}", env!("CARGO_PKG_VERSION")),
        config: cfg,
        intrinsics: k,
        sensor,
        camera: &path,
        scene: &scene,
    };
    write_atomic(&out.join("scene.json"), serde_json::to_string(&file).expect("serialises").as_bytes())
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::geometry::se3::RigidExt;

    #[test]
    fn rendered_depth_backprojects_onto_the_ray_hit() {
        let cfg = SynthConfig { seed: 3, width: 64, height: 48, frames: 20, ..Default::default() };
        let (scene, path) = setup(&cfg);
        let k = intrinsics(64, 48);
        let pose = path.pose(10);
        let (_, depth) = render(&scene, &k, &pose);
        let valid = depth.raw.iter().filter(|&&d| d > 0).count();
        assert!(valid > depth.raw.len() / 2, "most pixels see a surface: {valid}");
        // Every pixel's back-projected point, moved to the world, lies on the cast ray at that
        // depth (to the millimetre's rounding).
        let o = pose.translation.vector;
        for (col, row) in (0..64u32).step_by(3).flat_map(|c| (0..48u32).step_by(3).map(move |r| (c, r))) {
            let Some(z) = depth.metres(col, row) else { continue };
            let pw = pose.apply(k.backproject(col as f64, row as f64, z as f64));
            let dw = pose.rotation * Vector3::new((col as f64 - k.cx) / k.fx, (row as f64 - k.cy) / k.fy, 1.0);
            let hit = o + dw * scene.cast(&o, &dw).unwrap().t;
            let err = (Vector3::new(pw[0] as f64, pw[1] as f64, pw[2] as f64) - hit).norm();
            assert!(err < 2e-3, "pixel ({col}, {row}): {err}");
        }
    }

    #[test]
    fn same_seed_same_scene_and_same_sensor_noise() {
        let a = serde_json::to_string(&Scene::random(&mut Rng::new(5))).unwrap();
        let b = serde_json::to_string(&Scene::random(&mut Rng::new(5))).unwrap();
        let c = serde_json::to_string(&Scene::random(&mut Rng::new(6))).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        let cfg = SynthConfig { seed: 5, frames: 10, ..Default::default() };
        let (scene, path) = setup(&cfg);
        let k = intrinsics(80, 60);
        let s = SensorModel::default();
        let (ca, da) = render_frame(&scene, &k, &path.pose(7), Some(&s), 5, 7);
        let (cb, db) = render_frame(&scene, &k, &path.pose(7), Some(&s), 5, 7);
        assert!(ca == cb && da.raw == db.raw);
        // The sensor model changes the depth (noise, holes) but stays near the truth.
        let (_, ideal) = render(&scene, &k, &path.pose(7));
        let both: Vec<(f64, f64)> =
            da.raw.iter().zip(&ideal.raw).filter(|(&m, &t)| m > 0 && t > 0).map(|(&m, &t)| (m as f64, t as f64)).collect();
        assert!(both.iter().filter(|(m, t)| m != t).count() > both.len() / 2, "noise on most pixels");
        assert!(both.iter().all(|(m, t)| (m - t).abs() < 200.0), "within 4 sigma at 4.5 m");
        assert!(da.raw.iter().filter(|&&d| d == 0).count() > ideal.raw.iter().filter(|&&d| d == 0).count(), "holes");
    }

    #[test]
    fn the_walk_stays_in_free_space_and_its_frames_are_independent_of_the_length() {
        for seed in 0..3 {
            let cfg = SynthConfig { seed, frames: 400, ..Default::default() };
            let (scene, path) = setup(&cfg);
            let (_, short) = setup(&SynthConfig { frames: 41, ..cfg.clone() });
            for f in (0..400).step_by(7) {
                let pose = path.pose(f);
                if f < 41 {
                    assert_eq!(pose.to_rows(), short.pose(f).to_rows(), "seed {seed} frame {f}");
                }
                let o = pose.translation.vector;
                assert!(scene.plan.contains([o.x, o.y]), "seed {seed} frame {f}: outside the plan");
                for a in 0..12 {
                    let a = a as f64 * std::f64::consts::TAU / 12.0;
                    let d = Vector3::new(a.cos(), a.sin(), -0.3);
                    let t = scene.cast(&o, &d).map_or(f64::INFINITY, |h| h.t * d.norm());
                    assert!(t > 0.3, "seed {seed} frame {f}: something {t:.2} m from the camera");
                }
            }
        }
    }

    #[test]
    fn the_orbit_turns_exactly_the_given_rate() {
        let cfg = SynthConfig { seed: 2, frames: 60, deg_per_frame: 1.0, path: PathKind::Orbit, ..Default::default() };
        let (_, path) = setup(&cfg);
        for f in [0, 17, 33] {
            let rel = path.pose(f + 20).inverse() * path.pose(f);
            let deg = crate::geometry::se3::rotation_angle_deg(&rel.rotation);
            assert!((deg - 20.0).abs() < 1.5, "{deg}");
        }
    }
}
