//! A whole synthetic scene: the room's architecture, a camera walk through its middle, and
//! furniture and clutter placed around that walk; ray casting against all of it.

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::Vector3;
use serde::Serialize;

use super::furniture::{self, Builder, Placer};
use super::materials::Material;
use super::primitives::{Bvh, Hit, Primitive};
use super::room::{self, Light, Loop, Opening, Plan};
use crate::rng::Rng;

/// The room: floor plan, openings, materials, primitives, lights and the camera's loop.
#[derive(Debug, Clone, Serialize)]
pub struct Scene {
    pub plan: Plan,
    pub openings: Vec<Opening>,
    pub lights: Vec<Light>,
    pub walk: Loop,
    pub materials: Vec<Material>,
    pub primitives: Vec<Primitive>,
    #[serde(skip)]
    bvh: Bvh,
}

impl Scene {
    /// A random furnished room. The camera's loop keeps at least 0.4 m from all furniture.
    pub fn random(rng: &mut Rng) -> Scene {
        let plan = Plan::random(rng);
        let openings = room::openings(&plan, rng);
        let mut materials = Vec::new();
        let mut primitives = Vec::new();
        let lights = room::build(&plan, &openings, rng, &mut materials, &mut primitives);
        let walk = Loop::random(rng, plan.rects[0], 1.0);
        let mut placer = Placer { plan: &plan, openings: &openings, walk: walk.samples(120), taken: Vec::new() };
        // Keep the floor in front of each door free.
        for o in openings.iter().filter(|o| o.door) {
            let f = plan.wall(o.edge);
            let (a, b) = (f.at(o.s0 - 0.1, 0.0), f.at(o.s1 + 0.1, -0.9));
            placer.taken.push([a[0].min(b[0]), a[1].min(b[1]), a[0].max(b[0]), a[1].max(b[1])]);
        }
        let mut b = Builder { mats: &mut materials, parts: Vec::new() };
        // Along each wall, left to right: shelves, cabinets, wardrobes, sofas, desks, plants
        // and boxes, with gaps.
        for e in 0..plan.polygon.len() {
            let len = plan.wall(e).length;
            let mut s = rng.range(0.05, 0.5);
            while s < len - 0.3 {
                let kind = rng.index(12);
                let (w, d, h) = match kind {
                    0..=2 => (rng.range(0.6, 1.4), rng.range(0.28, 0.4), rng.range(1.0, 2.1)),
                    3..=5 => (rng.range(0.6, 1.8), rng.range(0.4, 0.55), rng.range(0.5, 1.1)),
                    6 => (rng.range(0.8, 1.4), rng.range(0.5, 0.6), rng.range(1.8, 2.2)),
                    7 => (rng.range(1.5, 2.3), rng.range(0.8, 0.95), 0.9),
                    8 => (rng.range(1.0, 1.6), rng.range(0.6, 0.8), 1.2),
                    9 => (0.5, 0.5, 1.0),
                    _ => {
                        s += rng.range(0.3, 1.2);
                        continue;
                    }
                };
                let Some((c, yaw)) = placer.at_wall(e, s + w / 2.0, w, d, h, 0.4) else {
                    s += 0.3;
                    continue;
                };
                match kind {
                    0..=2 => furniture::shelf(&mut b, rng, w, d, h),
                    3..=6 => furniture::cabinet(&mut b, rng, w, d, h),
                    7 => furniture::sofa(&mut b, rng, w, d),
                    8 => furniture::desk(&mut b, rng, w, d),
                    _ => {
                        furniture::floor_item(&mut b, rng);
                    }
                }
                primitives.extend(furniture::place(b.take(), c, 0.0, yaw));
                s += w + rng.range(0.03, 0.4);
            }
        }
        // Tables with chairs round them, anywhere off the walk.
        tables_with_chairs(rng, &mut placer, &mut b, &mut primitives);
        // A pillar now and then, and floor clutter.
        if rng.index(3) == 0 {
            let s = rng.range(0.25, 0.45);
            if let Some((c, yaw)) = placer.anywhere(rng, s, s, 0.5, true) {
                // Material 0 is the wall paint.
                b.cuboid([-s, -s, 0.0], [s, s, plan.height], 0);
                primitives.extend(furniture::place(b.take(), c, 0.0, yaw));
            }
        }
        for _ in 0..(5 + rng.index(8)) {
            let r = furniture::floor_item(&mut b, rng);
            match placer.anywhere(rng, r, r, 0.4, false) {
                Some((c, yaw)) => primitives.extend(furniture::place(b.take(), c, 0.0, yaw)),
                None => b.parts.clear(),
            }
        }
        // Pictures on the walls (a frame and a print), off the openings.
        for _ in 0..(4 + rng.index(6)) {
            let e = rng.index(plan.polygon.len());
            let f = plan.wall(e);
            let (w, h, z) = (rng.range(0.3, 1.1), rng.range(0.25, 0.8), rng.range(1.1, 1.7));
            if f.length < w + 0.4 {
                continue;
            }
            let s = rng.range(0.2, f.length - w - 0.2);
            if openings.iter().any(|o| o.edge == e && s < o.s1 + 0.1 && s + w > o.s0 - 0.1) || z + h > plan.height - 0.1 {
                continue;
            }
            let frame = b.mat(Material::furniture(rng));
            let print = b.mat(Material::photo(rng));
            let depth = rng.range(0.015, 0.04);
            primitives.push(f.block([s, s + w], [-depth, 0.0], [z, z + h], frame));
            primitives.push(f.block([s + 0.03, s + w - 0.03], [-depth - 0.002, -depth], [z + 0.03, z + h - 0.03], print));
        }
        // Rugs lie flat: they do not block anything.
        for _ in 0..rng.index(3) {
            let r = plan.rects[0];
            let (w, d) = (rng.range(1.0, 2.5).min(r[2] - r[0] - 0.4), rng.range(0.8, 2.0).min(r[3] - r[1] - 0.4));
            let (x, y) = (rng.range(r[0] + 0.2, r[2] - w - 0.2), rng.range(r[1] + 0.2, r[3] - d - 0.2));
            let m = b.mat(Material::rug(rng));
            primitives.push(Primitive::aabox([x, y, 0.0], [x + w, y + d, 0.006 + 0.004 * rng.range(0.0, 1.0)], m));
        }
        let bvh = Bvh::build(&primitives);
        Scene { plan, openings, lights, walk, materials, primitives, bvh }
    }

    /// The first surface along the ray `o + t d` (t > 0), or None where it leaves the room
    /// (through a window).
    pub fn cast(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<Hit> {
        self.bvh.cast(&self.primitives, o, d)
    }
}

/// One or two tables with chairs round them, anywhere off the camera's walk.
fn tables_with_chairs(rng: &mut Rng, placer: &mut Placer, b: &mut Builder, primitives: &mut Vec<Primitive>) {
    for _ in 0..(1 + rng.index(2)) {
        let (w, d) = (rng.range(0.8, 1.6), rng.range(0.6, 1.0));
        if let Some((c, yaw)) = placer.anywhere(rng, w / 2.0, d / 2.0, 0.45, true) {
            furniture::table(b, rng, w, d);
            primitives.extend(furniture::place(b.take(), c, 0.0, yaw));
            let (co, si) = (yaw.cos(), yaw.sin());
            for (lx, ly, face) in [(0.0, -1.0, 0.0), (0.0, 1.0, PI), (-1.0, 0.0, -FRAC_PI_2), (1.0, 0.0, FRAC_PI_2)] {
                if rng.index(3) == 0 {
                    continue;
                }
                let out = rng.range(0.1, 0.3);
                let (x, y) = (lx * (w / 2.0 + out), ly * (d / 2.0 + out));
                let p = [c[0] + co * x - si * y, c[1] + si * x + co * y];
                let cyaw = yaw + face + rng.range(-0.25, 0.25);
                if placer.take(p, 0.24, 0.24, cyaw, 0.4) {
                    furniture::chair(b, rng);
                    primitives.extend(furniture::place(b.take(), p, 0.0, cyaw));
                }
            }
        }
    }
}
