//! Pictures of a registration: two panels side by side, "before" (P and Q as given) and
//! "after" (P moved by the estimate T, with Q), seen from one viewpoint chosen from the clouds'
//! extent, P in blue and Q in yellow, points predicted in the overlap shifted toward red, with
//! titles, a colour key and legend lines under the panels.
//!
//! Plain inputs in, an [`image::RgbImage`] out: [`render_pair`] draws, [`coverage`] gives the
//! same panels as per-cloud depth masks (for checking that "after" brings P onto Q).

pub mod font;
pub mod splat;
pub mod view;

use image::{Rgb, RgbImage};

use crate::geometry::neighbours::NeighbourIndex;
use crate::geometry::se3::RigidExt;
use crate::geometry::Rigid;
use font::{draw_text, fill_rect, text_width, GLYPH_H};
use splat::{splat_radius, Canvas};
use view::View;

/// What one picture shows.
pub struct PairScene<'a> {
    /// Source cloud P, in its own frame.
    pub p: &'a [[f32; 3]],
    /// Target cloud Q.
    pub q: &'a [[f32; 3]],
    /// The estimate T with T·P ≈ Q: the "after" panel shows T·P with Q.
    pub transform: Rigid,
    /// Per point of `p`, the predicted overlap probability (0 to 1); empty: none highlighted.
    pub overlap_p: &'a [f64],
    /// Per point of `q`, the same.
    pub overlap_q: &'a [f64],
    /// Lines of text under the panels (e.g. the estimated overlap and confidence).
    pub legend: Vec<String>,
}

/// The picture's size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RenderOptions {
    /// Width and height of each panel in pixels.
    pub panel_width: u32,
    pub panel_height: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions { panel_width: 640, panel_height: 480 }
    }
}

/// P's colour (blue), Q's (yellow) and the predicted overlap's (red), as in `register --output`.
pub const P_COLOUR: [u8; 3] = [40, 90, 230];
pub const Q_COLOUR: [u8; 3] = [230, 200, 40];
pub const OVERLAP_COLOUR: [u8; 3] = [255, 30, 30];
/// How far a point of overlap probability 1 moves from its cloud's colour toward red (short of
/// all the way, so that P and Q stay apart inside the overlap).
const OVERLAP_MIX: f32 = 0.7;

const BACKGROUND: [u8; 3] = [22, 24, 29];
const PANEL: [u8; 3] = [40, 43, 51];
const TEXT: [u8; 3] = [228, 230, 236];
const DIM_TEXT: [u8; 3] = [160, 165, 176];
const MARGIN: u32 = 16;
const FONT_SCALE: u32 = 2;
/// Height of one line of text including the gap below it.
const LINE: u32 = GLYPH_H * FONT_SCALE + 10;

/// Width and height of the picture [`render_pair`] draws with `legend_lines` legend lines.
pub fn image_size(opts: &RenderOptions, legend_lines: usize) -> (u32, u32) {
    let width = 3 * MARGIN + 2 * opts.panel_width;
    let height = MARGIN + LINE + opts.panel_height + MARGIN + LINE * (1 + legend_lines as u32) + MARGIN - 10;
    (width, height)
}

/// The colour of a point of `base` colour with overlap probability `prob` (NaN counts as 0).
fn point_colour(base: [u8; 3], prob: f64) -> [f32; 3] {
    let v = if prob.is_nan() { 0.0 } else { prob.clamp(0.0, 1.0) as f32 } * OVERLAP_MIX;
    [0, 1, 2].map(|c| base[c] as f32 * (1.0 - v) + OVERLAP_COLOUR[c] as f32 * v)
}

/// The two panels' clouds, with the shared view and splat sizes.
struct Panels {
    view: View,
    moved_p: Vec<[f32; 3]>,
    radius_p: f64,
    radius_q: f64,
    /// Depth range of all points, for shading near points brighter.
    depth_range: (f64, f64),
}

fn panels(scene: &PairScene, opts: &RenderOptions) -> Panels {
    let moved_p = scene.transform.apply_all(scene.p);
    // The view is chosen on the registered scene (what "after" shows) and framed to hold both
    // panels, so that the two compare pixel for pixel.
    let after: Vec<[f32; 3]> = moved_p.iter().chain(scene.q).copied().collect();
    let all: Vec<[f32; 3]> = after.iter().chain(scene.p).copied().collect();
    let view = View::fit(&after, &all, opts.panel_width, opts.panel_height);
    let (radius_p, radius_q) = (splat_radius(scene.p, view.scale()), splat_radius(scene.q, view.scale()));
    let depths: Vec<f64> = all.iter().map(|p| view.project(p).depth).collect();
    let depth_range = depths.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &d| (lo.min(d), hi.max(d)));
    Panels { view, moved_p, radius_p, radius_q, depth_range }
}

/// Splats `points` into `canvas`, shaded by depth (near bright, far dimmer).
fn draw_cloud(canvas: &mut Canvas, panels: &Panels, points: &[[f32; 3]], base: [u8; 3], probs: &[f64], radius: f64) {
    let (lo, hi) = panels.depth_range;
    let span = (hi - lo).max(1e-9);
    for (k, p) in points.iter().enumerate() {
        let s = panels.view.project(p);
        if !(s.x.is_finite() && s.y.is_finite() && s.depth.is_finite()) {
            continue;
        }
        let colour = point_colour(base, probs.get(k).copied().unwrap_or(0.0));
        let shade = 1.0 - 0.45 * ((s.depth - lo) / span) as f32;
        canvas.splat(s.x, s.y, s.depth as f32, radius, colour.map(|c| c * shade));
    }
}

/// Draws the two-panel picture of `scene`, of the size [`image_size`] gives.
pub fn render_pair(scene: &PairScene, opts: &RenderOptions) -> RgbImage {
    let (width, height) = image_size(opts, scene.legend.len());
    let mut img = RgbImage::from_pixel(width, height, Rgb(BACKGROUND));
    let panels = panels(scene, opts);
    let (pw, ph) = (opts.panel_width, opts.panel_height);
    let top = MARGIN + LINE;
    let titles = ["before: P and Q as given", "after: P moved by T, with Q"];
    for (k, (title, p_points)) in titles.iter().zip([scene.p, panels.moved_p.as_slice()]).enumerate() {
        let left = MARGIN + k as u32 * (pw + MARGIN);
        draw_text(&mut img, left as i64, MARGIN as i64, title, FONT_SCALE, Rgb(TEXT));
        let mut canvas = Canvas::new(pw, ph, PANEL);
        draw_cloud(&mut canvas, &panels, scene.q, Q_COLOUR, scene.overlap_q, panels.radius_q);
        draw_cloud(&mut canvas, &panels, p_points, P_COLOUR, scene.overlap_p, panels.radius_p);
        for y in 0..ph {
            for x in 0..pw {
                img.put_pixel(left + x, top + y, Rgb(canvas.colour(x, y)));
            }
        }
    }
    let mut y = (top + ph + MARGIN) as i64;
    draw_key(&mut img, MARGIN as i64, y);
    let max_chars = ((width - 2 * MARGIN) / ((font::GLYPH_W + 1) * FONT_SCALE)) as usize;
    for line in &scene.legend {
        y += LINE as i64;
        let text: String = line.chars().take(max_chars).collect();
        draw_text(&mut img, MARGIN as i64, y, &text, FONT_SCALE, Rgb(TEXT));
    }
    img
}

/// The colour key: a swatch and a name for P, Q and the predicted overlap, and the view.
fn draw_key(img: &mut RgbImage, mut x: i64, y: i64) {
    // The height of capitals (the font's last row is for descenders).
    let h = (GLYPH_H - 1) * FONT_SCALE;
    let red_p = point_colour(P_COLOUR, 1.0).map(|c| c as u8);
    let red_q = point_colour(Q_COLOUR, 1.0).map(|c| c as u8);
    for (swatches, name) in [(vec![P_COLOUR], "P (source)"), (vec![Q_COLOUR], "Q (target)"), (vec![red_p, red_q], "predicted overlap")] {
        for s in swatches {
            fill_rect(img, x, y, h, h, Rgb(s));
            x += h as i64 + 2;
        }
        draw_text(img, x + 6, y, name, FONT_SCALE, Rgb(TEXT));
        x += 6 + text_width(name, FONT_SCALE) as i64 + 28;
    }
    draw_text(img, x, y, "view: along the clouds' least spread", FONT_SCALE, Rgb(DIM_TEXT));
}

/// Per point of `dense`, the value of the nearest point of `sparse` (e.g. the network's overlap
/// probabilities carried to every point drawn); empty when `values` does not match `sparse`.
pub fn nearest_values(dense: &[[f32; 3]], sparse: &[[f32; 3]], values: &[f64]) -> Vec<f64> {
    if values.len() != sparse.len() || sparse.is_empty() {
        return Vec::new();
    }
    let index = NeighbourIndex::new(sparse);
    dense.iter().map(|p| index.nearest(p).map_or(0.0, |(i, _)| values[i])).collect()
}

/// One panel as depth masks: per pixel (row-major, panel size), the depth of the nearest point
/// of P and of Q, each drawn alone; `f32::INFINITY` where the cloud does not reach.
pub struct PanelCoverage {
    pub p: Vec<f32>,
    pub q: Vec<f32>,
}

impl PanelCoverage {
    /// Pixels both clouds cover with depths within `tolerance` metres of each other
    /// (`f32::INFINITY`: any depths).
    pub fn coinciding(&self, tolerance: f32) -> usize {
        self.p.iter().zip(&self.q).filter(|(a, b)| a.is_finite() && b.is_finite() && (*a - *b).abs() <= tolerance).count()
    }
}

/// The "before" and "after" panels of [`render_pair`] (same view, same splats) as coverage masks.
pub fn coverage(scene: &PairScene, opts: &RenderOptions) -> [PanelCoverage; 2] {
    let panels = panels(scene, opts);
    let mask = |points: &[[f32; 3]], radius: f64| {
        let mut c = Canvas::new(opts.panel_width, opts.panel_height, [0, 0, 0]);
        draw_cloud(&mut c, &panels, points, [255, 255, 255], &[], radius);
        c.depths().to_vec()
    };
    let q = mask(scene.q, panels.radius_q);
    [PanelCoverage { p: mask(scene.p, panels.radius_p), q: q.clone() }, PanelCoverage { p: mask(&panels.moved_p, panels.radius_p), q }]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::{axis_angle, rigid};
    use nalgebra::Vector3;

    /// A room corner: floor and two walls, 2 m, every 5 cm.
    fn corner() -> Vec<[f32; 3]> {
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                let (a, b) = (i as f32 * 0.05, j as f32 * 0.05);
                pts.extend([[a, 0.0, b], [0.0, -a, b], [a, -b, 2.0]]);
            }
        }
        pts
    }

    #[test]
    fn after_brings_p_onto_q_and_identity_does_not() {
        let q = corner();
        let t = rigid(axis_angle([0.2, 1.0, 0.1], 0.5), Vector3::new(0.6, -0.2, 0.4));
        let p = t.inverse().apply_all(&q);
        let opts = RenderOptions { panel_width: 320, panel_height: 240 };
        let scene = |transform| PairScene { p: &p, q: &q, transform, overlap_p: &[], overlap_q: &[], legend: vec![] };
        let [before, after] = coverage(&scene(t), &opts);
        assert!(after.coinciding(0.1) > 2 * before.coinciding(0.1), "{} vs {}", after.coinciding(0.1), before.coinciding(0.1));
        let [before, after] = coverage(&scene(Rigid::identity()), &opts);
        assert_eq!(after.coinciding(0.1), before.coinciding(0.1));
        let img = render_pair(&PairScene { legend: vec!["a".into(), "b".into()], ..scene(t) }, &opts);
        assert_eq!(img.dimensions(), image_size(&opts, 2));
    }
}
