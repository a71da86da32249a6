//! The architecture of a room: a rectilinear floor plan (a rectangle, an L, a rectangle with
//! an alcove, or an L with an alcove), walls of real thickness built around it, floor and
//! ceiling slabs, doors (recessed leaves with casings and knobs), windows (openings through
//! the wall with frames and sills; the sensor sees no depth through them), skirting boards,
//! pendant lamps and the point lights that light the room; and the loop on the floor that the
//! camera walks along.

use serde::Serialize;

use super::materials::Material;
use super::primitives::{Primitive, Shape};
use crate::rng::Rng;

/// Wall thickness (metres).
pub const WALL: f64 = 0.15;

/// The floor plan: a counter-clockwise rectilinear polygon, the rectangles
/// `[x0, y0, x1, y1]` whose union it is (the first is the largest, where the camera walks),
/// and the ceiling height.
#[derive(Debug, Clone, Serialize)]
pub struct Plan {
    pub kind: String,
    pub polygon: Vec<[f64; 2]>,
    pub rects: Vec<[f64; 4]>,
    pub height: f64,
}

/// An opening in wall `edge` (polygon edge from vertex `edge` to the next), from `s0` to `s1`
/// metres along it and from `z0` to `z1` in height.
#[derive(Debug, Clone, Serialize)]
pub struct Opening {
    pub edge: usize,
    pub s0: f64,
    pub s1: f64,
    pub z0: f64,
    pub z1: f64,
    pub door: bool,
}

/// A point light.
#[derive(Debug, Clone, Serialize)]
pub struct Light {
    pub position: [f64; 3],
    pub power: f64,
}

/// A wall's frame: start vertex, unit direction along it, inward unit normal, length.
#[derive(Debug, Clone, Copy)]
pub struct WallFrame {
    pub a: [f64; 2],
    pub dir: [f64; 2],
    pub inward: [f64; 2],
    pub length: f64,
}

impl WallFrame {
    /// World (x, y) of the point `s` along the wall and `depth` behind its inner face
    /// (negative depth: into the room).
    pub fn at(&self, s: f64, depth: f64) -> [f64; 2] {
        [self.a[0] + s * self.dir[0] - depth * self.inward[0], self.a[1] + s * self.dir[1] - depth * self.inward[1]]
    }

    /// The axis-aligned box spanning `s0..s1` along the wall, `d0..d1` in depth, `z0..z1`.
    pub fn block(&self, s: [f64; 2], d: [f64; 2], z: [f64; 2], material: usize) -> Primitive {
        let (p, q) = (self.at(s[0], d[0]), self.at(s[1], d[1]));
        Primitive::aabox([p[0].min(q[0]), p[1].min(q[1]), z[0]], [p[0].max(q[0]), p[1].max(q[1]), z[1]], material)
    }

    /// The yaw that turns an object's +y (its front) to face into the room from this wall.
    pub fn yaw(&self) -> f64 {
        (-self.inward[0]).atan2(self.inward[1])
    }
}

impl Plan {
    pub fn random(rng: &mut Rng) -> Plan {
        let (x, y, height) = (rng.range(4.5, 7.5), rng.range(4.2, 6.5), rng.range(2.5, 3.1));
        let variant = rng.index(4);
        let (cut, alcove) = (variant == 1 || variant == 3, variant >= 2);
        let mut polygon = vec![[0.0, 0.0]];
        let mut rects = Vec::new();
        let (cx, cy) = (rng.range(0.3, 0.45) * x, (rng.range(0.3, 0.45) * y).min(y - 3.0));
        if alcove {
            let a0 = rng.range(0.5, x - 2.2);
            let a1 = (a0 + rng.range(1.0, 2.0)).min(x - 0.6);
            let e = rng.range(0.6, 1.2);
            polygon.extend([[a0, 0.0], [a0, -e], [a1, -e], [a1, 0.0]]);
            rects.push([a0, -e, a1, 0.0]);
        }
        polygon.push([x, 0.0]);
        if cut {
            polygon.extend([[x, y - cy], [x - cx, y - cy], [x - cx, y]]);
            rects.insert(0, [0.0, 0.0, x, y - cy]);
            rects.insert(1, [0.0, y - cy, x - cx, y]);
        } else {
            polygon.push([x, y]);
            rects.insert(0, [0.0, 0.0, x, y]);
        }
        polygon.push([0.0, y]);
        // A random one of the eight symmetries of the square, so the L and the alcove can
        // be anywhere.
        let (swap, fx, fy) = (rng.index(2) == 1, rng.index(2) == 1, rng.index(2) == 1);
        let map = |p: [f64; 2]| {
            let p = if swap { [p[1], p[0]] } else { p };
            [if fx { -p[0] } else { p[0] }, if fy { -p[1] } else { p[1] }]
        };
        polygon = polygon.into_iter().map(map).collect();
        if swap ^ fx ^ fy {
            polygon.reverse();
        }
        for r in &mut rects {
            let (p, q) = (map([r[0], r[1]]), map([r[2], r[3]]));
            *r = [p[0].min(q[0]), p[1].min(q[1]), p[0].max(q[0]), p[1].max(q[1])];
        }
        let kind = ["rectangle", "L-shape", "rectangle with an alcove", "L-shape with an alcove"][variant].to_string();
        Plan { kind, polygon, rects, height }
    }

    pub fn wall(&self, edge: usize) -> WallFrame {
        let n = self.polygon.len();
        let (a, b) = (self.polygon[edge], self.polygon[(edge + 1) % n]);
        let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let dir = [(b[0] - a[0]) / length, (b[1] - a[1]) / length];
        WallFrame { a, dir, inward: [-dir[1], dir[0]], length }
    }

    /// Whether a floor point lies inside the plan.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.rects.iter().any(|r| p[0] > r[0] && p[0] < r[2] && p[1] > r[1] && p[1] < r[3])
    }

    /// Whether the vertex `i` is convex (a left turn in the counter-clockwise polygon).
    fn convex(&self, i: usize) -> bool {
        let n = self.polygon.len();
        let (p, c, q) = (self.polygon[(i + n - 1) % n], self.polygon[i], self.polygon[(i + 1) % n]);
        (c[0] - p[0]) * (q[1] - c[1]) - (c[1] - p[1]) * (q[0] - c[0]) > 0.0
    }
}

/// Picks doors and windows: one or two doors on walls at least 1.4 m long, one to three
/// windows, none overlapping or closer than 0.3 m to a corner.
pub fn openings(plan: &Plan, rng: &mut Rng) -> Vec<Opening> {
    let mut out: Vec<Opening> = Vec::new();
    let n = plan.polygon.len();
    let (doors, windows) = (1 + rng.index(2), 1 + rng.index(3));
    for k in 0..(doors + windows) * 20 {
        let door = out.iter().filter(|o| o.door).count() < doors;
        if !door && out.len() >= doors + windows {
            break;
        }
        let edge = rng.index(n);
        let w = if door { rng.range(0.8, 0.95) } else { rng.range(0.7, 1.8) };
        let len = plan.wall(edge).length;
        if len < w + 0.6 {
            continue;
        }
        let s0 = rng.range(0.3, len - w - 0.3);
        let (z0, z1) = if door {
            (0.0, rng.range(2.0, 2.1))
        } else {
            let z0 = rng.range(0.75, 1.0);
            (z0, (z0 + rng.range(1.0, 1.5)).min(plan.height - 0.25))
        };
        if out.iter().any(|o| o.edge == edge && s0 < o.s1 + 0.3 && s0 + w > o.s0 - 0.3) {
            continue;
        }
        let _ = k;
        out.push(Opening { edge, s0, s1: s0 + w, z0, z1, door });
    }
    out
}

/// The primitives of the architecture, with materials pushed onto `mats`.
pub fn build(plan: &Plan, openings: &[Opening], rng: &mut Rng, mats: &mut Vec<Material>, prims: &mut Vec<Primitive>) -> Vec<Light> {
    let mut mat = |m: Material| {
        mats.push(m);
        mats.len() - 1
    };
    let wall = mat(Material::wall(rng));
    let accent = if rng.index(3) == 0 { Some((rng.index(plan.polygon.len()), mat(Material::accent_wall(rng)))) } else { None };
    let floor = mat(Material::floor(rng));
    let ceiling = mat(Material::ceiling(rng));
    let trim = mat(Material::plain(rng, [0.93, 0.93, 0.91]));
    let door_mat = mat(if rng.index(2) == 0 { Material::wood(rng) } else { Material::plain(rng, [0.9, 0.9, 0.88]) });
    let knob = mat(Material::metal(rng));
    let frame = mat(Material::plain(rng, [0.95, 0.95, 0.95]));
    let h = plan.height;
    for r in &plan.rects {
        prims.push(Primitive::aabox([r[0] - WALL, r[1] - WALL, -0.1], [r[2] + WALL, r[3] + WALL, 0.0], floor));
        prims.push(Primitive::aabox([r[0] - WALL, r[1] - WALL, h], [r[2] + WALL, r[3] + WALL, h + 0.1], ceiling));
    }
    let n = plan.polygon.len();
    for e in 0..n {
        let f = plan.wall(e);
        let m = accent.filter(|a| a.0 == e).map_or(wall, |a| a.1);
        let s_lo = if plan.convex(e) { -WALL } else { 0.0 };
        let s_hi = f.length + if plan.convex((e + 1) % n) { WALL } else { 0.0 };
        let mut holes: Vec<&Opening> = openings.iter().filter(|o| o.edge == e).collect();
        holes.sort_by(|a, b| a.s0.total_cmp(&b.s0));
        // Full-height pieces between openings, and the pieces below and above each.
        let mut s = s_lo;
        for o in &holes {
            prims.push(f.block([s, o.s0], [0.0, WALL], [-0.1, h + 0.1], m));
            if o.z0 > 0.0 {
                prims.push(f.block([o.s0, o.s1], [0.0, WALL], [-0.1, o.z0], m));
            }
            prims.push(f.block([o.s0, o.s1], [0.0, WALL], [o.z1, h + 0.1], m));
            s = o.s1;
        }
        prims.push(f.block([s, s_hi], [0.0, WALL], [-0.1, h + 0.1], m));
        // Skirting board, broken by doors.
        let mut s = 0.0;
        for o in holes.iter().filter(|o| o.door) {
            prims.push(f.block([s, o.s0 - 0.07], [-0.012, 0.0], [0.0, 0.08], trim));
            s = o.s1 + 0.07;
        }
        prims.push(f.block([s, f.length], [-0.012, 0.0], [0.0, 0.08], trim));
        for o in &holes {
            if o.door {
                // A recessed leaf with raised panels, a knob and a casing around the opening.
                prims.push(f.block([o.s0, o.s1], [WALL - 0.04, WALL], [0.0, o.z1], door_mat));
                let rows = 2 + rng.index(2);
                let ph = (o.z1 - 0.3) / rows as f64;
                for r in 0..rows {
                    let z = 0.15 + r as f64 * ph;
                    prims.push(f.block([o.s0 + 0.1, o.s1 - 0.1], [WALL - 0.05, WALL - 0.04], [z + 0.04, z + ph - 0.04], door_mat));
                }
                let side = if rng.index(2) == 0 { o.s0 + 0.08 } else { o.s1 - 0.08 };
                let c = f.at(side, WALL - 0.08);
                prims.push(Primitive::new(Shape::Sphere { centre: [c[0], c[1], 1.0], radius: 0.03 }, knob));
                prims.push(f.block([o.s0 - 0.07, o.s0], [-0.018, 0.0], [0.0, o.z1 + 0.07], trim));
                prims.push(f.block([o.s1, o.s1 + 0.07], [-0.018, 0.0], [0.0, o.z1 + 0.07], trim));
                prims.push(f.block([o.s0 - 0.07, o.s1 + 0.07], [-0.018, 0.0], [o.z1, o.z1 + 0.07], trim));
            } else {
                // Window frame in the middle of the wall, a mullion, a transom and a sill.
                let (d0, d1) = (0.05, 0.1);
                let b = 0.05;
                prims.push(f.block([o.s0, o.s0 + b], [d0, d1], [o.z0, o.z1], frame));
                prims.push(f.block([o.s1 - b, o.s1], [d0, d1], [o.z0, o.z1], frame));
                prims.push(f.block([o.s0, o.s1], [d0, d1], [o.z0, o.z0 + b], frame));
                prims.push(f.block([o.s0, o.s1], [d0, d1], [o.z1 - b, o.z1], frame));
                if o.s1 - o.s0 > 1.0 {
                    let m = (o.s0 + o.s1) / 2.0;
                    prims.push(f.block([m - b / 2.0, m + b / 2.0], [d0, d1], [o.z0, o.z1], frame));
                }
                let t = o.z1 - 0.3 * (o.z1 - o.z0);
                prims.push(f.block([o.s0, o.s1], [d0, d1], [t - b / 2.0, t + b / 2.0], frame));
                prims.push(f.block([o.s0 - 0.05, o.s1 + 0.05], [-0.05, d0], [o.z0 - 0.03, o.z0], trim));
            }
        }
    }
    // Two or three lights under the ceiling, each with a pendant shade on a cord.
    let shade = mat(Material::plain(rng, [0.9, 0.85, 0.7]));
    let cord = mat(Material::dark(rng));
    let mut lights = Vec::new();
    for i in 0..(2 + rng.index(2)) {
        let r = plan.rects[if i == 0 { 0 } else { rng.index(plan.rects.len()) }];
        let (x, y) = (rng.range(r[0] + 0.5, r[2] - 0.5), rng.range(r[1] + 0.5, r[3] - 0.5));
        let drop = rng.range(0.4, 0.7);
        let (sr, sh) = (rng.range(0.12, 0.25), rng.range(0.1, 0.2));
        prims.push(Primitive::new(Shape::Cylinder { base: [x, y, h - drop], radius: sr, height: sh }, shade));
        prims.push(Primitive::new(Shape::Cylinder { base: [x, y, h - drop + sh], radius: 0.006, height: drop - sh }, cord));
        lights.push(Light { position: [x, y, h - drop - 0.1], power: rng.range(1.2, 2.0) });
    }
    lights
}

/// The closed loop on the floor that the camera walks along: a wobbly ellipse.
#[derive(Debug, Clone, Serialize)]
pub struct Loop {
    pub centre: [f64; 2],
    pub radii: [f64; 2],
    /// Amplitudes and phases of the second and third harmonic of the radius.
    pub wobble: [f64; 4],
}

impl Loop {
    /// The loop inside the rectangle `[x0, y0, x1, y1]`, at least `margin` from its sides.
    pub fn random(rng: &mut Rng, r: [f64; 4], margin: f64) -> Loop {
        let max = [((r[2] - r[0]) / 2.0 - margin).max(0.2), ((r[3] - r[1]) / 2.0 - margin).max(0.2)];
        let radii = [max[0].min(1.1) * rng.range(0.45, 0.7), max[1].min(1.1) * rng.range(0.45, 0.7)];
        let slack = [max[0] / 1.35 - radii[0], max[1] / 1.35 - radii[1]].map(|s: f64| s.max(0.0));
        let centre = [(r[0] + r[2]) / 2.0 + rng.range(-1.0, 1.0) * slack[0], (r[1] + r[3]) / 2.0 + rng.range(-1.0, 1.0) * slack[1]];
        Loop { centre, radii, wobble: [rng.range(0.0, 0.2), rng.range(0.0, 6.3), rng.range(0.0, 0.1), rng.range(0.0, 6.3)] }
    }

    pub fn point(&self, theta: f64) -> [f64; 2] {
        let w = &self.wobble;
        let r = 1.0 + w[0] * (2.0 * theta + w[1]).sin() + w[2] * (3.0 * theta + w[3]).sin();
        [self.centre[0] + self.radii[0] * r * theta.cos(), self.centre[1] + self.radii[1] * r * theta.sin()]
    }

    /// Points along the whole loop (for keeping furniture off it).
    pub fn samples(&self, n: usize) -> Vec<[f64; 2]> {
        (0..n).map(|i| self.point(i as f64 / n as f64 * std::f64::consts::TAU)).collect()
    }
}
