//! Furniture and clutter, built from boxes, cylinders and spheres in an object's own frame
//! (footprint centred on the origin, front towards +y, standing on z = 0) and then placed in
//! the room: tables with chairs, desks with a monitor, shelves filled with books and objects,
//! sofas with cushions, cabinets with doors and handles, floor clutter, pictures and rugs.

use super::materials::Material;
use super::primitives::{Primitive, Shape};
use super::room::{Opening, Plan};
use crate::rng::Rng;

/// An object under construction: its primitives in its own frame and the materials they use.
pub struct Builder<'a> {
    pub mats: &'a mut Vec<Material>,
    pub parts: Vec<Primitive>,
}

impl Builder<'_> {
    pub fn mat(&mut self, m: Material) -> usize {
        self.mats.push(m);
        self.mats.len() - 1
    }
    /// The parts built so far (emptied).
    pub fn take(&mut self) -> Vec<Primitive> {
        std::mem::take(&mut self.parts)
    }
    pub fn cuboid(&mut self, min: [f64; 3], max: [f64; 3], m: usize) {
        self.parts.push(Primitive::aabox(min, max, m));
    }
    pub fn turned(&mut self, centre: [f64; 3], half: [f64; 3], yaw: f64, m: usize) {
        self.parts.push(Primitive::new(Shape::Cuboid { centre, half, yaw }, m));
    }
    pub fn cylinder(&mut self, base: [f64; 3], radius: f64, height: f64, m: usize) {
        self.parts.push(Primitive::new(Shape::Cylinder { base, radius, height }, m));
    }
    pub fn sphere(&mut self, centre: [f64; 3], radius: f64, m: usize) {
        self.parts.push(Primitive::new(Shape::Sphere { centre, radius }, m));
    }
}

/// Moves primitives built in an object's frame to `centre` (floor position) turned by `yaw`.
pub fn place(parts: Vec<Primitive>, centre: [f64; 2], z: f64, yaw: f64) -> Vec<Primitive> {
    let (c, s) = (yaw.cos(), yaw.sin());
    let tr = |p: [f64; 3]| [centre[0] + c * p[0] - s * p[1], centre[1] + s * p[0] + c * p[1], p[2] + z];
    parts
        .into_iter()
        .map(|p| {
            let shape = match p.shape {
                Shape::Cuboid { centre, half, yaw: y } => Shape::Cuboid { centre: tr(centre), half, yaw: y + yaw },
                Shape::Cylinder { base, radius, height } => Shape::Cylinder { base: tr(base), radius, height },
                Shape::Sphere { centre, radius } => Shape::Sphere { centre: tr(centre), radius },
            };
            Primitive::new(shape, p.material)
        })
        .collect()
}

/// Small objects standing on a surface at height `z` inside the rectangle `[x0, y0, x1, y1]`
/// (object frame): mugs, bottles, book stacks, bowls, boxes, plants, lamps, fruit.
pub fn clutter(b: &mut Builder, rng: &mut Rng, area: [f64; 4], z: f64, count: usize) {
    let mut taken: Vec<[f64; 3]> = Vec::new();
    for _ in 0..count * 4 {
        if taken.len() >= count {
            break;
        }
        let r = rng.range(0.04, 0.12);
        if area[2] - area[0] < 2.0 * r || area[3] - area[1] < 2.0 * r {
            continue;
        }
        let (x, y) = (rng.range(area[0] + r, area[2] - r), rng.range(area[1] + r, area[3] - r));
        if taken.iter().any(|t| (t[0] - x).hypot(t[1] - y) < t[2] + r + 0.01) {
            continue;
        }
        taken.push([x, y, r]);
        let m = b.mat(Material::object(rng));
        match rng.index(8) {
            0 => {
                // Mug with a handle.
                let rr = r.min(0.045);
                b.cylinder([x, y, z], rr, rng.range(0.08, 0.11), m);
                b.cuboid([x + rr, y - 0.005, z + 0.02], [x + rr + 0.025, y + 0.005, z + 0.07], m);
            }
            1 => {
                // Bottle with a neck.
                let rr = r.min(0.04);
                let hh = rng.range(0.15, 0.3);
                b.cylinder([x, y, z], rr, hh, m);
                b.cylinder([x, y, z + hh], rr * 0.35, 0.07, m);
            }
            2 => {
                // A stack of books, each a little turned.
                let mut zz = z;
                for _ in 0..(1 + rng.index(4)) {
                    let t = rng.range(0.02, 0.05);
                    let mb = b.mat(Material::book(rng));
                    b.turned([x, y, zz + t / 2.0], [r, r * 0.75, t / 2.0], rng.range(-0.3, 0.3), mb);
                    zz += t;
                }
            }
            3 => b.sphere([x, y, z + r * 0.4], r, m),
            4 => {
                let hh = rng.range(0.05, 0.25);
                b.turned([x, y, z + hh / 2.0], [r * 0.8, r * 0.6, hh / 2.0], rng.range(0.0, 3.1), m)
            }
            5 => {
                // Potted plant: a pot and a few leafy balls.
                let pot_h = rng.range(0.08, 0.16);
                b.cylinder([x, y, z], r * 0.7, pot_h, m);
                let leaf = b.mat(Material::new_leaf(rng));
                for _ in 0..(2 + rng.index(3)) {
                    let (dx, dy) = (rng.range(-0.5, 0.5) * r, rng.range(-0.5, 0.5) * r);
                    b.sphere([x + dx, y + dy, z + pot_h + rng.range(0.3, 0.9) * r], r * rng.range(0.5, 0.8), leaf);
                }
            }
            6 => {
                // Table lamp: base, stem and shade.
                let shade = b.mat(Material::fabric(rng));
                b.cylinder([x, y, z], r * 0.6, 0.02, m);
                b.cylinder([x, y, z + 0.02], 0.008, 0.25, m);
                b.cylinder([x, y, z + 0.22], r, 0.15, shade);
            }
            _ => {
                // Fruit or balls in a heap.
                for _ in 0..(2 + rng.index(3)) {
                    let rr = rng.range(0.025, 0.04);
                    let mf = b.mat(Material::object(rng));
                    b.sphere([x + rng.range(-0.5, 0.5) * r, y + rng.range(-0.5, 0.5) * r, z + rr], rr, mf);
                }
            }
        }
    }
}

/// A table: a top on four legs (round or square), sometimes with an apron, with clutter.
pub fn table(b: &mut Builder, rng: &mut Rng, w: f64, d: f64) -> f64 {
    let h = rng.range(0.72, 0.77);
    let t = rng.range(0.025, 0.05);
    let m = b.mat(Material::furniture(rng));
    b.cuboid([-w / 2.0, -d / 2.0, h - t], [w / 2.0, d / 2.0, h], m);
    let round = rng.index(2) == 0;
    let lm = if rng.index(3) == 0 { b.mat(Material::metal(rng)) } else { m };
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let (x, y) = (sx * (w / 2.0 - 0.06), sy * (d / 2.0 - 0.06));
        if round {
            b.cylinder([x, y, 0.0], 0.022, h - t, lm);
        } else {
            b.cuboid([x - 0.025, y - 0.025, 0.0], [x + 0.025, y + 0.025, h - t], lm);
        }
    }
    if rng.index(2) == 0 {
        b.cuboid([-w / 2.0 + 0.05, -d / 2.0 + 0.05, h - t - 0.08], [w / 2.0 - 0.05, d / 2.0 - 0.05, h - t], m);
    }
    let n = rng.index(7);
    clutter(b, rng, [-w / 2.0, -d / 2.0, w / 2.0, d / 2.0], h, n);
    h
}

/// A chair facing +y: seat on four legs and a back with two posts.
pub fn chair(b: &mut Builder, rng: &mut Rng) {
    let s = rng.range(0.4, 0.48);
    let h = rng.range(0.43, 0.47);
    let m = b.mat(Material::furniture(rng));
    let seat = if rng.index(2) == 0 { b.mat(Material::fabric(rng)) } else { m };
    b.cuboid([-s / 2.0, -s / 2.0, h - 0.04], [s / 2.0, s / 2.0, h], seat);
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let (x, y) = (sx * (s / 2.0 - 0.03), sy * (s / 2.0 - 0.03));
        b.cuboid([x - 0.017, y - 0.017, 0.0], [x + 0.017, y + 0.017, h - 0.04], m);
    }
    let top = h + rng.range(0.35, 0.5);
    for sx in [-1.0, 1.0] {
        let x = sx * (s / 2.0 - 0.03);
        b.cuboid([x - 0.017, -s / 2.0 + 0.013, h], [x + 0.017, -s / 2.0 + 0.047, top], m);
    }
    b.cuboid([-s / 2.0 + 0.01, -s / 2.0 + 0.01, top - rng.range(0.12, 0.3)], [s / 2.0 - 0.01, -s / 2.0 + 0.035, top], m);
}

/// A bookshelf against a wall: sides, a back, planks, and on each plank rows of books of
/// many colours with an object or two.
pub fn shelf(b: &mut Builder, rng: &mut Rng, w: f64, d: f64, h: f64) {
    let m = b.mat(Material::furniture(rng));
    let t = 0.02;
    b.cuboid([-w / 2.0, -d / 2.0, 0.0], [-w / 2.0 + t, d / 2.0, h], m);
    b.cuboid([w / 2.0 - t, -d / 2.0, 0.0], [w / 2.0, d / 2.0, h], m);
    b.cuboid([-w / 2.0, -d / 2.0, 0.0], [w / 2.0, -d / 2.0 + 0.01, h], m);
    let levels = ((h / 0.35) as usize).clamp(2, 6);
    let step = (h - t) / levels as f64;
    for k in 0..=levels {
        let z = k as f64 * step;
        b.cuboid([-w / 2.0 + t, -d / 2.0, z], [w / 2.0 - t, d / 2.0, z + t], m);
        if k == levels {
            break;
        }
        let (z0, room) = (z + t, step - t);
        let mut x = -w / 2.0 + t + rng.range(0.0, 0.1);
        while x < w / 2.0 - t - 0.03 {
            if rng.index(6) == 0 {
                // A gap with an object in it.
                let gap = rng.range(0.1, 0.25).min(w / 2.0 - t - x);
                let n = rng.index(2) + 1;
                clutter(b, rng, [x, -d / 2.0 + 0.02, x + gap, d / 2.0 - 0.02], z0, n);
                x += gap;
                continue;
            }
            let bw = rng.range(0.015, 0.05);
            if x + bw > w / 2.0 - t {
                break;
            }
            let bh = (room * rng.range(0.6, 0.92)).min(0.33);
            let bd = (d - 0.04) * rng.range(0.6, 0.95);
            let mb = b.mat(Material::book(rng));
            b.cuboid([x, -d / 2.0 + 0.02, z0], [x + bw, -d / 2.0 + 0.02 + bd, z0 + bh], mb);
            x += bw + if rng.index(4) == 0 { rng.range(0.002, 0.01) } else { 0.0 };
        }
    }
}

/// A sofa against a wall: a base on short legs, a back, two arms, seat and back cushions
/// with gaps between them, and a throw pillow or two.
pub fn sofa(b: &mut Builder, rng: &mut Rng, w: f64, d: f64) {
    let m = b.mat(if rng.index(5) == 0 { Material::dark(rng) } else { Material::fabric(rng) });
    let legs = b.mat(Material::wood(rng));
    let (arm, base_top, back_d) = (rng.range(0.14, 0.22), rng.range(0.36, 0.42), rng.range(0.16, 0.22));
    let back_top = rng.range(0.75, 0.9);
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        b.cylinder([sx * (w / 2.0 - 0.06), sy * (d / 2.0 - 0.06), 0.0], 0.02, 0.08, legs);
    }
    b.cuboid([-w / 2.0, -d / 2.0, 0.08], [w / 2.0, d / 2.0, base_top], m);
    b.cuboid([-w / 2.0, -d / 2.0, base_top], [w / 2.0, -d / 2.0 + back_d, back_top], m);
    let arm_top = base_top + rng.range(0.18, 0.26);
    b.cuboid([-w / 2.0, -d / 2.0, base_top], [-w / 2.0 + arm, d / 2.0, arm_top], m);
    b.cuboid([w / 2.0 - arm, -d / 2.0, base_top], [w / 2.0, d / 2.0, arm_top], m);
    let n = 2 + rng.index(2);
    let cw = (w - 2.0 * arm) / n as f64;
    for i in 0..n {
        let x = -w / 2.0 + arm + i as f64 * cw;
        b.cuboid([x + 0.005, -d / 2.0 + back_d, base_top], [x + cw - 0.005, d / 2.0 - 0.01, base_top + 0.11], m);
        b.cuboid([x + 0.01, -d / 2.0 + back_d, base_top + 0.11], [x + cw - 0.01, -d / 2.0 + back_d + 0.14, back_top - 0.03], m);
    }
    for _ in 0..rng.index(3) {
        let pm = b.mat(Material::fabric(rng));
        let x = rng.range(-w / 2.0 + arm + 0.2, w / 2.0 - arm - 0.2);
        b.turned([x, -d / 2.0 + back_d + 0.2, base_top + 0.31], [0.2, 0.06, 0.19], rng.range(-0.4, 0.4), pm);
    }
}

/// A cabinet or sideboard: a body on a plinth, door and drawer fronts with gaps, handles, and
/// objects on top.
pub fn cabinet(b: &mut Builder, rng: &mut Rng, w: f64, d: f64, h: f64) {
    let m = b.mat(Material::furniture(rng));
    let front = if rng.index(2) == 0 { b.mat(Material::furniture(rng)) } else { m };
    let handle = b.mat(Material::metal(rng));
    b.cuboid([-w / 2.0 + 0.02, -d / 2.0 + 0.02, 0.0], [w / 2.0 - 0.02, d / 2.0 - 0.03, 0.08], m);
    b.cuboid([-w / 2.0, -d / 2.0, 0.08], [w / 2.0, d / 2.0 - 0.02, h], m);
    let cols = ((w / 0.45) as usize).max(1);
    let rows = if rng.index(2) == 0 { 1 } else { 2 };
    let (cw, rh) = (w / cols as f64, (h - 0.1) / rows as f64);
    for c in 0..cols {
        for r in 0..rows {
            let (x, z) = (-w / 2.0 + c as f64 * cw, 0.09 + r as f64 * rh);
            b.cuboid([x + 0.003, d / 2.0 - 0.02, z + 0.003], [x + cw - 0.003, d / 2.0, z + rh - 0.003], front);
            let hx = if c % 2 == 0 { x + cw - 0.05 } else { x + 0.05 };
            b.cuboid([hx - 0.006, d / 2.0, z + rh / 2.0 - 0.06], [hx + 0.006, d / 2.0 + 0.025, z + rh / 2.0 + 0.06], handle);
        }
    }
    let n = rng.index(5);
    clutter(b, rng, [-w / 2.0, -d / 2.0, w / 2.0, d / 2.0 - 0.02], h, n);
}

/// A desk with a monitor (a dark screen: the depth sensor loses it), keyboard and mug.
pub fn desk(b: &mut Builder, rng: &mut Rng, w: f64, d: f64) {
    let h = table(b, rng, w, d);
    let screen = b.mat(Material::dark(rng));
    let body = b.mat(Material::plain(rng, [0.2, 0.2, 0.22]));
    let sw = rng.range(0.45, 0.65);
    let y = -d / 2.0 + 0.12;
    b.cylinder([0.0, y, h], 0.1, 0.012, body);
    b.cuboid([-0.02, y - 0.02, h], [0.02, y + 0.02, h + 0.15], body);
    b.cuboid([-sw / 2.0, y + 0.02, h + 0.12], [sw / 2.0, y + 0.045, h + 0.12 + sw * 0.6], screen);
    let key = b.mat(Material::plain(rng, [0.85, 0.85, 0.85]));
    b.cuboid([-0.22, y + 0.2, h], [0.22, y + 0.34, h + 0.02], key);
}

/// Something standing on the floor: boxes, a bin, a plant, a floor lamp, a stool, a ball.
pub fn floor_item(b: &mut Builder, rng: &mut Rng) -> f64 {
    let m = b.mat(Material::object(rng));
    match rng.index(6) {
        0 => {
            let card = b.mat(Material::new_cardboard(rng));
            let mut z = 0.0;
            let s = rng.range(0.25, 0.5);
            for _ in 0..(1 + rng.index(3)) {
                let hh = rng.range(0.2, 0.4);
                b.turned([0.0, 0.0, z + hh / 2.0], [s / 2.0, s / 2.0 * 0.8, hh / 2.0], rng.range(-0.3, 0.3), card);
                z += hh;
                if z > 1.0 {
                    break;
                }
            }
            s * 0.8
        }
        1 => {
            let r = rng.range(0.12, 0.2);
            b.cylinder([0.0, 0.0, 0.0], r, rng.range(0.3, 0.45), m);
            r
        }
        2 => {
            let r = rng.range(0.12, 0.2);
            let pot_h = rng.range(0.25, 0.4);
            b.cylinder([0.0, 0.0, 0.0], r, pot_h, m);
            let leaf = b.mat(Material::new_leaf(rng));
            b.cylinder([0.0, 0.0, pot_h], 0.015, 0.3, leaf);
            for _ in 0..(4 + rng.index(4)) {
                let c = [rng.range(-1.5, 1.5) * r, rng.range(-1.5, 1.5) * r, pot_h + rng.range(0.2, 0.7)];
                b.sphere(c, rng.range(0.1, 0.2), leaf);
            }
            2.0 * r
        }
        3 => {
            let shade = b.mat(Material::fabric(rng));
            b.cylinder([0.0, 0.0, 0.0], 0.15, 0.03, m);
            b.cylinder([0.0, 0.0, 0.03], 0.012, 1.45, m);
            b.cylinder([0.0, 0.0, 1.4], 0.2, 0.25, shade);
            0.2
        }
        4 => {
            b.cylinder([0.0, 0.0, 0.42], 0.18, 0.04, m);
            for k in 0..3 {
                let a = k as f64 * 2.1;
                b.cylinder([0.12 * a.cos(), 0.12 * a.sin(), 0.0], 0.015, 0.42, m);
            }
            0.18
        }
        _ => {
            let r = rng.range(0.1, 0.2);
            b.sphere([0.0, 0.0, r], r, m);
            r
        }
    }
}

/// Where furniture may go: inside the plan, clear of walls, doors, each other and the
/// camera's walk (a loop of floor points).
pub struct Placer<'a> {
    pub plan: &'a Plan,
    pub openings: &'a [Opening],
    pub walk: Vec<[f64; 2]>,
    /// Axis-aligned footprints taken so far: [x0, y0, x1, y1].
    pub taken: Vec<[f64; 4]>,
}

impl Placer<'_> {
    /// The corners of a footprint (half sizes `hw`, `hd`) centred at `c` turned by `yaw`.
    fn corners(c: [f64; 2], hw: f64, hd: f64, yaw: f64) -> [[f64; 2]; 4] {
        let (co, si) = (yaw.cos(), yaw.sin());
        [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .map(|(a, b)| [c[0] + co * a * hw - si * b * hd, c[1] + si * a * hw + co * b * hd])
    }

    /// Whether the footprint is free, keeping `clear` metres from the camera's walk; takes it
    /// if so.
    pub fn take(&mut self, c: [f64; 2], hw: f64, hd: f64, yaw: f64, clear: f64) -> bool {
        let k = Self::corners(c, hw, hd, yaw);
        let (x0, x1) = (k.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min), k.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max));
        let (y0, y1) = (k.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min), k.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max));
        // Inside the plan: the corners are, and no (reflex) plan vertex pokes into it.
        let inset = |p: [f64; 2]| [p[0] + (c[0] - p[0]) * 1e-3, p[1] + (c[1] - p[1]) * 1e-3];
        if !k.iter().all(|&p| self.plan.contains(inset(p))) {
            return false;
        }
        let (co, si) = (yaw.cos(), yaw.sin());
        let inside = |p: [f64; 2], m: f64| {
            let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
            let (lx, ly) = (co * dx + si * dy, -si * dx + co * dy);
            lx.abs() < hw + m && ly.abs() < hd + m
        };
        if self.plan.polygon.iter().any(|&v| inside(v, -0.01)) || self.walk.iter().any(|&p| inside(p, clear)) {
            return false;
        }
        if self.taken.iter().any(|t| x0 < t[2] + 0.04 && x1 > t[0] - 0.04 && y0 < t[3] + 0.04 && y1 > t[1] - 0.04) {
            return false;
        }
        self.taken.push([x0, y0, x1, y1]);
        true
    }

    /// Takes the spot against wall `e` centred `s` metres along it for an object `w` wide,
    /// `d` deep and `h` tall, unless it is not free or in front of a door (or of a window,
    /// unless it stays under the sill): the object's centre and yaw.
    pub fn at_wall(&mut self, e: usize, s: f64, w: f64, d: f64, h: f64, clear: f64) -> Option<([f64; 2], f64)> {
        let f = self.plan.wall(e);
        if s < w / 2.0 || s > f.length - w / 2.0 {
            return None;
        }
        let blocked = self
            .openings
            .iter()
            .any(|o| o.edge == e && s - w / 2.0 < o.s1 + 0.1 && s + w / 2.0 > o.s0 - 0.1 && (o.door || h > o.z0 - 0.03));
        let c = f.at(s, -(d / 2.0 + 0.015));
        (!blocked && self.take(c, w / 2.0, d / 2.0, f.yaw(), clear)).then_some((c, f.yaw()))
    }

    /// A free spot anywhere on the floor, turned by a random yaw.
    pub fn anywhere(&mut self, rng: &mut Rng, hw: f64, hd: f64, clear: f64, axis_aligned: bool) -> Option<([f64; 2], f64)> {
        let r = self.plan.rects[rng.index(self.plan.rects.len())];
        for _ in 0..30 {
            let c = [rng.range(r[0] + 0.05, r[2] - 0.05), rng.range(r[1] + 0.05, r[3] - 0.05)];
            let yaw = if axis_aligned {
                [0.0, std::f64::consts::FRAC_PI_2][rng.index(2)] + rng.range(-0.1, 0.1)
            } else {
                rng.range(0.0, std::f64::consts::PI)
            };
            if self.take(c, hw, hd, yaw, clear) {
                return Some((c, yaw));
            }
        }
        None
    }
}
