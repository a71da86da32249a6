//! The ray caster: one ray per pixel through the pinhole camera, shaded with the material's
//! albedo under ambient light (a little more from above), a few point lights with distance
//! falloff and Lambert shading by the surface normal, and specular highlights on glossy
//! surfaces; then what a colour camera adds (exposure drift, vignetting, a soft shoulder,
//! pixel noise). Depth is the hit's distance along the optical axis, passed through the
//! sensor model unless ideal depth is asked for.

use image::RgbImage;
use nalgebra::Vector3;
use rayon::prelude::*;

use super::scene::Scene;
use super::sensor::{gaussian, uniform, SensorModel};
use crate::geometry::{Intrinsics, Rigid};
use crate::io::image::DepthImage;

/// Colour seen through a window (nothing within the sensor's range): sky above the horizon,
/// a dull ground below.
fn outside(d: &Vector3<f64>) -> [f64; 3] {
    let z = d.z / d.norm();
    if z > 0.0 {
        [0.78 + 0.1 * z, 0.86 + 0.08 * z, 1.0]
    } else {
        [0.45, 0.5, 0.42]
    }
}

/// Renders colour and depth (millimetres, 0 where there is none) of frame `frame` seen from
/// `cam_to_world`; `sensor` None gives ideal depth (the true depth rounded to millimetres).
/// `seed` drives the sensor's and the colour camera's noise.
pub fn render_frame(
    scene: &Scene,
    k: &Intrinsics,
    cam_to_world: &Rigid,
    sensor: Option<&SensorModel>,
    seed: u64,
    frame: usize,
) -> (RgbImage, DepthImage) {
    let (w, h) = (k.width as usize, k.height as usize);
    let rot = cam_to_world.rotation.to_rotation_matrix();
    let o = cam_to_world.translation.vector;
    let f = frame as u64;
    let gain = 1.0 + 0.06 * (frame as f64 * 0.045 + (seed % 97) as f64).sin();
    let r2max = k.cx * k.cx + k.cy * k.cy;
    let lights: Vec<(Vector3<f64>, f64)> = scene.lights.iter().map(|l| (Vector3::from(l.position), l.power)).collect();
    let mut rgb = vec![0u8; w * h * 3];
    let mut truth = vec![0u16; w * h];
    let mut depth = vec![0u16; w * h];
    rgb.par_chunks_mut(w * 3).zip(truth.par_chunks_mut(w)).zip(depth.par_chunks_mut(w)).enumerate().for_each(
        |(row, ((crow, trow), drow))| {
            for col in 0..w {
                let pixel = (row * w + col) as u64;
                let dc = Vector3::new((col as f64 - k.cx) / k.fx, (row as f64 - k.cy) / k.fy, 1.0);
                let d = rot * dc;
                let dn = d / d.norm();
                let colour = match scene.cast(&o, &d) {
                    None => outside(&d),
                    Some(hit) => {
                        let m = &scene.materials[hit.material];
                        let albedo = m.albedo(&hit.local, &hit.local_normal);
                        let n = if hit.normal.dot(&d) > 0.0 { -hit.normal } else { hit.normal };
                        let p = o + d * hit.t;
                        let (mut diffuse, mut spec) = (0.3 + 0.08 * n.z, 0.0);
                        for (lp, power) in &lights {
                            let l = lp - p;
                            let dist2 = l.norm_squared();
                            let l = l / dist2.sqrt();
                            let fall = power / (1.0 + 0.3 * dist2);
                            diffuse += fall * n.dot(&l).max(0.0);
                            if m.gloss > 0.0 {
                                let half = (l - dn).normalize();
                                spec += m.gloss * fall * n.dot(&half).max(0.0).powi(40);
                            }
                        }
                        // Depth: the hit's distance along the optical axis (dc.z = 1).
                        let mm = (hit.t * 1000.0).round();
                        trow[col] = if mm < 65535.0 { mm as u16 } else { 0 };
                        drow[col] = match sensor {
                            None => trow[col],
                            Some(s) => {
                                let lum = 0.3 * albedo[0] + 0.59 * albedo[1] + 0.11 * albedo[2];
                                let u = [uniform(seed, f, pixel, 1), uniform(seed, f, pixel, 2)];
                                s.measure(hit.t, n.dot(&-dn), lum, gaussian(seed, f, pixel), u)
                                    .map_or(0, |z| ((z * 1000.0).round() as u16).min(65534))
                            }
                        };
                        [0, 1, 2].map(|c| albedo[c] * diffuse + 0.5 * spec)
                    }
                };
                let (dx, dy) = (col as f64 - k.cx, row as f64 - k.cy);
                let vignette = 1.0 - 0.3 * (dx * dx + dy * dy) / r2max;
                for (c, v) in colour.iter().enumerate() {
                    let x = v * gain * vignette;
                    // A soft shoulder instead of a hard clip, then pixel noise.
                    let y = (1.0 - (-1.8 * x).exp()) / (1.0 - (-1.8f64).exp());
                    let noise = 0.025 * (uniform(seed, f, pixel, 20 + c as i64) - 0.5);
                    crow[col * 3 + c] = ((y + noise) * 255.0).round().clamp(0.0, 255.0) as u8;
                }
            }
        },
    );
    if let Some(s) = sensor {
        s.edge_dropout(&truth, &mut depth, w, seed, f);
    }
    let img = RgbImage::from_raw(w as u32, h as u32, rgb).expect("buffer size");
    (img, DepthImage { width: w as u32, height: h as u32, raw: depth, scale: 1000.0 })
}

/// Ideal colour and depth for one camera (no sensor model, frame 0's camera noise).
pub fn render(scene: &Scene, k: &Intrinsics, cam_to_world: &Rigid) -> (RgbImage, DepthImage) {
    render_frame(scene, k, cam_to_world, None, 0, 0)
}
