//! Synthetic RGB-D sequences: a procedural room (walls, floor, ceiling, tables, shelves, boxes,
//! posters) with solid textures, ray-cast along a camera path into colour + depth + exact
//! poses, written in the per-frame layout (`frame-%06d.{color.png,depth.png,pose.txt}`,
//! `camera-intrinsics.txt`, `scene.json`). The same seed always gives the same files.

use std::path::Path;

use image::RgbImage;
use nalgebra::{Matrix3, Rotation3, Vector3};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::geometry::se3::rigid;
use crate::geometry::{Intrinsics, Rigid};
use crate::io::image::{write_depth_png, write_rgb_png, DepthImage};
use crate::io::{matrix, write_atomic};
pub use crate::rng::Rng;

/// What to generate.
#[derive(Debug, Clone, Serialize)]
pub struct SynthConfig {
    pub seed: u64,
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    /// Camera yaw change per frame (degrees); with `gap` frames between P and Q the views differ
    /// by about `gap * deg_per_frame` degrees.
    pub deg_per_frame: f64,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig { seed: 0, frames: 300, width: 640, height: 480, deg_per_frame: 0.3 }
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
enum Pattern {
    Checker,
    Stripes,
    Blobs,
    Plain,
}

#[derive(Debug, Clone, Serialize)]
struct Material {
    a: [f64; 3],
    b: [f64; 3],
    pattern: Pattern,
    scale: f64,
    seed: u64,
}

/// An axis-aligned box of the scene.
#[derive(Debug, Clone, Serialize)]
struct Solid {
    min: [f64; 3],
    max: [f64; 3],
    material: Material,
}

/// The room: its inner box (walls seen from inside, one material per face) and the solids.
#[derive(Debug, Clone, Serialize)]
pub struct Scene {
    room_max: [f64; 3],
    faces: Vec<Material>,
    solids: Vec<Solid>,
}

fn random_material(rng: &mut Rng) -> Material {
    let colour = |rng: &mut Rng| [rng.range(0.1, 0.95), rng.range(0.1, 0.95), rng.range(0.1, 0.95)];
    let a = colour(rng);
    let b = colour(rng);
    let pattern = [Pattern::Checker, Pattern::Stripes, Pattern::Blobs, Pattern::Plain][rng.index(4)];
    Material { a, b, pattern, scale: rng.range(0.05, 0.4), seed: rng.next_u64() }
}

impl Scene {
    /// A random furnished room; the disc of radius 1.3 m around the room centre stays free for
    /// the camera.
    pub fn random(rng: &mut Rng) -> Scene {
        let room_max = [rng.range(4.5, 7.0), rng.range(4.5, 7.0), rng.range(2.5, 3.2)];
        let faces = (0..6).map(|_| random_material(rng)).collect();
        let centre = [room_max[0] / 2.0, room_max[1] / 2.0];
        let mut solids = Vec::new();
        // Footprint anywhere in the room but out of the camera's disc.
        let place = |rng: &mut Rng, w: f64, d: f64| -> [f64; 2] {
            loop {
                let x = rng.range(0.05, room_max[0] - w - 0.05);
                let y = rng.range(0.05, room_max[1] - d - 0.05);
                let (cx, cy) = ((x + w / 2.0 - centre[0]).abs(), (y + d / 2.0 - centre[1]).abs());
                let (ex, ey) = ((cx - w / 2.0).max(0.0), (cy - d / 2.0).max(0.0));
                if (ex * ex + ey * ey).sqrt() > 1.3 {
                    return [x, y];
                }
            }
        };
        let mut push = |min: [f64; 3], max: [f64; 3], m: &Material| solids.push(Solid { min, max, material: m.clone() });
        for _ in 0..(2 + rng.index(2)) {
            // Tables: a top and four legs.
            let (w, d, h) = (rng.range(0.8, 1.6), rng.range(0.6, 1.0), rng.range(0.7, 0.8));
            let [x, y] = place(rng, w, d);
            let m = random_material(rng);
            push([x, y, h - 0.04], [x + w, y + d, h], &m);
            for (lx, ly) in [(x, y), (x + w - 0.05, y), (x, y + d - 0.05), (x + w - 0.05, y + d - 0.05)] {
                push([lx, ly, 0.0], [lx + 0.05, ly + 0.05, h - 0.04], &m);
            }
            // Something on the table.
            let m2 = random_material(rng);
            let (bw, bd, bh) = (rng.range(0.1, 0.4), rng.range(0.1, 0.4), rng.range(0.05, 0.4));
            let (bx, by) = (rng.range(x, x + w - bw), rng.range(y, y + d - bd));
            push([bx, by, h], [bx + bw, by + bd, h + bh], &m2);
        }
        for _ in 0..(1 + rng.index(3)) {
            // Shelves against a wall: two sides, a back and planks.
            let (w, d, h) = (rng.range(0.8, 1.6), rng.range(0.3, 0.45), rng.range(1.2, 2.2));
            let along_x = rng.index(2) == 0;
            let m = random_material(rng);
            let (x0, y0, sx, sy) = if along_x {
                let x = rng.range(0.05, room_max[0] - w - 0.05);
                let y = if rng.index(2) == 0 { 0.0 } else { room_max[1] - d };
                (x, y, w, d)
            } else {
                let y = rng.range(0.05, room_max[1] - w - 0.05);
                let x = if rng.index(2) == 0 { 0.0 } else { room_max[0] - d };
                (x, y, d, w)
            };
            let t = 0.03;
            if along_x {
                push([x0, y0, 0.0], [x0 + t, y0 + sy, h], &m);
                push([x0 + sx - t, y0, 0.0], [x0 + sx, y0 + sy, h], &m);
            } else {
                push([x0, y0, 0.0], [x0 + sx, y0 + t, h], &m);
                push([x0, y0 + sy - t, 0.0], [x0 + sx, y0 + sy, h], &m);
            }
            let planks = 3 + rng.index(3);
            for k in 0..planks {
                let z = h * k as f64 / (planks - 1) as f64;
                push([x0, y0, (z - t).max(0.0)], [x0 + sx, y0 + sy, z.max(t)], &m);
                if k + 1 < planks {
                    let mb = random_material(rng);
                    let bw = rng.range(0.1, 0.3);
                    let bh = rng.range(0.1, h / (planks - 1) as f64 - 0.05).max(0.06);
                    if along_x {
                        let bx = rng.range(x0 + t, x0 + sx - t - bw);
                        push([bx, y0 + 0.02, z], [bx + bw, y0 + sy - 0.02, z + bh], &mb);
                    } else {
                        let by = rng.range(y0 + t, y0 + sy - t - bw);
                        push([x0 + 0.02, by, z], [x0 + sx - 0.02, by + bw, z + bh], &mb);
                    }
                }
            }
        }
        for _ in 0..(4 + rng.index(5)) {
            // Boxes and cabinets on the floor.
            let (w, d, h) = (rng.range(0.2, 1.0), rng.range(0.2, 1.0), rng.range(0.2, 1.2));
            let [x, y] = place(rng, w, d);
            let m = random_material(rng);
            push([x, y, 0.0], [x + w, y + d, h], &m);
        }
        for _ in 0..(3 + rng.index(4)) {
            // Posters: thin slabs on the walls with busy textures.
            let m = Material { scale: rng.range(0.03, 0.1), ..random_material(rng) };
            let (w, h, z) = (rng.range(0.4, 1.2), rng.range(0.3, 0.9), rng.range(0.9, 1.6));
            match rng.index(4) {
                0 => {
                    let x = rng.range(0.1, room_max[0] - w - 0.1);
                    push([x, 0.0, z], [x + w, 0.01, z + h], &m)
                }
                1 => {
                    let x = rng.range(0.1, room_max[0] - w - 0.1);
                    push([x, room_max[1] - 0.01, z], [x + w, room_max[1], z + h], &m)
                }
                2 => {
                    let y = rng.range(0.1, room_max[1] - w - 0.1);
                    push([0.0, y, z], [0.01, y + w, z + h], &m)
                }
                _ => {
                    let y = rng.range(0.1, room_max[1] - w - 0.1);
                    push([room_max[0] - 0.01, y, z], [room_max[0], y + w, z + h], &m)
                }
            }
        }
        Scene { room_max, faces, solids }
    }

    /// Distance along `dir` to the first surface, the hit point's material and the normal axis.
    fn cast(&self, o: &Vector3<f64>, dir: &Vector3<f64>) -> Option<(f64, &Material, usize)> {
        let mut best: Option<(f64, &Material, usize)> = None;
        for s in &self.solids {
            if let Some((t, axis)) = slab_enter(o, dir, &s.min, &s.max) {
                if t > 1e-6 && best.is_none_or(|b| t < b.0) {
                    best = Some((t, &s.material, axis));
                }
            }
        }
        // The room seen from inside: where the ray leaves the room box.
        let mut t_exit = f64::INFINITY;
        let mut face = 0;
        for a in 0..3 {
            if dir[a].abs() > 1e-12 {
                let (t, f) = if dir[a] > 0.0 { ((self.room_max[a] - o[a]) / dir[a], 2 * a + 1) } else { (-o[a] / dir[a], 2 * a) };
                if t < t_exit {
                    t_exit = t;
                    face = f;
                }
            }
        }
        match best {
            Some(b) if b.0 < t_exit => Some(b),
            _ if t_exit.is_finite() && t_exit > 0.0 => Some((t_exit, &self.faces[face], face / 2)),
            _ => None,
        }
    }
}

/// Slab test: where a ray enters an axis-aligned box, and the axis of the face it enters.
fn slab_enter(o: &Vector3<f64>, d: &Vector3<f64>, min: &[f64; 3], max: &[f64; 3]) -> Option<(f64, usize)> {
    let (mut t0, mut t1, mut axis) = (f64::NEG_INFINITY, f64::INFINITY, 0);
    for a in 0..3 {
        if d[a].abs() < 1e-12 {
            if o[a] < min[a] || o[a] > max[a] {
                return None;
            }
            continue;
        }
        let (mut ta, mut tb) = ((min[a] - o[a]) / d[a], (max[a] - o[a]) / d[a]);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        if ta > t0 {
            t0 = ta;
            axis = a;
        }
        t1 = t1.min(tb);
    }
    (t0 <= t1 && t1 > 0.0 && t0 > 0.0).then_some((t0, axis))
}

fn hash3(x: i64, y: i64, z: i64, seed: u64) -> f64 {
    let mut h = seed ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    h ^= (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= (z as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    h = (h ^ (h >> 29)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    ((h ^ (h >> 32)) & 0xFFFF) as f64 / 65535.0
}

/// Solid texture: the colour of a material at world point `p`.
fn texture(m: &Material, p: &Vector3<f64>) -> [f64; 3] {
    let s = p / m.scale;
    let w = match m.pattern {
        Pattern::Checker => ((s.x.floor() + s.y.floor() + s.z.floor()) as i64).rem_euclid(2) as f64,
        Pattern::Stripes => (((s.x + s.y * 0.7 + s.z * 0.3) * 2.0).floor() as i64).rem_euclid(2) as f64,
        Pattern::Blobs => hash3(s.x.floor() as i64, s.y.floor() as i64, s.z.floor() as i64, m.seed),
        Pattern::Plain => 0.5 + 0.15 * (hash3((s.x * 8.0) as i64, (s.y * 8.0) as i64, (s.z * 8.0) as i64, m.seed) - 0.5),
    };
    [0, 1, 2].map(|k| m.a[k] * (1.0 - w) + m.b[k] * w)
}

/// Camera-to-world pose of frame `k`: the camera circles the room centre slowly, turning
/// `deg_per_frame` per frame and looking a little down.
pub fn camera_pose(scene: &Scene, cfg: &SynthConfig, yaw0: f64, k: usize) -> Rigid {
    let t = k as f64;
    let yaw = yaw0 + (cfg.deg_per_frame * t).to_radians();
    let pitch = (-12.0 + 6.0 * (0.02 * t).sin()).to_radians();
    let (cx, cy) = (scene.room_max[0] / 2.0, scene.room_max[1] / 2.0);
    let phi = 0.8 * yaw;
    let pos = Vector3::new(cx + 0.8 * phi.cos(), cy + 0.8 * phi.sin(), 1.4 + 0.1 * (0.013 * t).sin());
    let fwd = Vector3::new(pitch.cos() * yaw.cos(), pitch.cos() * yaw.sin(), pitch.sin());
    let right = fwd.cross(&Vector3::z()).normalize();
    let down = fwd.cross(&right);
    let r = Matrix3::from_columns(&[right, down, fwd]);
    rigid(Rotation3::from_matrix_unchecked(r), pos)
}

/// Renders colour and depth (millimetres, 0 where nothing is hit) for one camera.
pub fn render(scene: &Scene, k: &Intrinsics, cam_to_world: &Rigid) -> (RgbImage, DepthImage) {
    let (w, h) = (k.width as usize, k.height as usize);
    let rot = cam_to_world.rotation.to_rotation_matrix();
    let o = cam_to_world.translation.vector;
    let light: Vector3<f64> = Vector3::new(0.4, 0.25, 0.88).normalize();
    let mut rgb = vec![0u8; w * h * 3];
    let mut depth = vec![0u16; w * h];
    rgb.par_chunks_mut(w * 3).zip(depth.par_chunks_mut(w)).enumerate().for_each(|(row, (crow, drow))| {
        for col in 0..w {
            let dc = Vector3::new((col as f64 - k.cx) / k.fx, (row as f64 - k.cy) / k.fy, 1.0);
            let dw = rot * dc;
            if let Some((t, m, axis)) = scene.cast(&o, &dw) {
                let p = o + dw * t;
                let shade = 0.55 + 0.45 * light[axis].abs();
                let c = texture(m, &p);
                for ch in 0..3 {
                    crow[col * 3 + ch] = (c[ch] * shade * 255.0).round().clamp(0.0, 255.0) as u8;
                }
                // t is the depth along the optical axis because dc.z = 1.
                let mm = (t * 1000.0).round();
                drow[col] = if mm < 65535.0 { mm as u16 } else { 0 };
            }
        }
    });
    let img = RgbImage::from_raw(w as u32, h as u32, rgb).expect("buffer size");
    (img, DepthImage { width: w as u32, height: h as u32, raw: depth, scale: 1000.0 })
}

/// The intrinsics used for a `width` x `height` synthetic camera (the 7-Scenes field of view).
pub fn intrinsics(width: u32, height: u32) -> Intrinsics {
    let f = 585.0 * width as f64 / 640.0;
    Intrinsics { fx: f, fy: f, cx: (width as f64 - 1.0) / 2.0, cy: (height as f64 - 1.0) / 2.0, width, height }
}

/// Generates a sequence into `out` (created if needed); `on_frame` is called after each frame.
pub fn generate(cfg: &SynthConfig, out: &Path, on_frame: &(dyn Fn() + Sync)) -> Result<()> {
    if cfg.frames == 0 || cfg.width < 8 || cfg.height < 8 {
        return Err(Error::Invalid("synth needs at least 1 frame and an image of at least 8x8".into()));
    }
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let mut rng = Rng::new(cfg.seed);
    let scene = Scene::random(&mut rng);
    let yaw0 = rng.range(0.0, std::f64::consts::TAU);
    let k = intrinsics(cfg.width, cfg.height);
    let ktxt = format!("{} 0 {}\n0 {} {}\n0 0 1\n", k.fx, k.cx, k.fy, k.cy);
    write_atomic(&out.join("camera-intrinsics.txt"), ktxt.as_bytes())?;
    (0..cfg.frames).into_par_iter().try_for_each(|i| -> Result<()> {
        let pose = camera_pose(&scene, cfg, yaw0, i);
        let (img, depth) = render(&scene, &k, &pose);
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
        scene: &'a Scene,
    }
    let file = SceneFile { generator: format!("imlove {}", env!("CARGO_PKG_VERSION")), config: cfg, intrinsics: k, scene: &scene };
    write_atomic(&out.join("scene.json"), serde_json::to_string_pretty(&file).expect("serialises").as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::RigidExt;

    #[test]
    fn rendered_depth_backprojects_onto_the_ray_hit() {
        let mut rng = Rng::new(3);
        let scene = Scene::random(&mut rng);
        let cfg = SynthConfig { width: 64, height: 48, ..Default::default() };
        let k = intrinsics(64, 48);
        let pose = camera_pose(&scene, &cfg, 0.3, 10);
        let (_, depth) = render(&scene, &k, &pose);
        assert!(depth.raw.iter().all(|&d| d > 0), "a closed room: every pixel hits something");
        // A pixel's back-projected point, moved to the world, lies on the cast ray at that depth.
        let (col, row) = (20u32, 30u32);
        let z = depth.metres(col, row).unwrap() as f64;
        let pw = pose.apply(k.backproject(col as f64, row as f64, z));
        let o = pose.translation.vector;
        let dw = pose.rotation * Vector3::new((col as f64 - k.cx) / k.fx, (row as f64 - k.cy) / k.fy, 1.0);
        let (t, _, _) = scene.cast(&o, &dw).unwrap();
        let hit = o + dw * t;
        let err = ((pw[0] as f64 - hit.x).powi(2) + (pw[1] as f64 - hit.y).powi(2) + (pw[2] as f64 - hit.z).powi(2)).sqrt();
        assert!(err < 2e-3, "{err}");
    }

    #[test]
    fn same_seed_same_scene() {
        let a = serde_json::to_string(&Scene::random(&mut Rng::new(5))).unwrap();
        let b = serde_json::to_string(&Scene::random(&mut Rng::new(5))).unwrap();
        let c = serde_json::to_string(&Scene::random(&mut Rng::new(6))).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
