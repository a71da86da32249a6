//! Geometry of the synthetic scenes: three primitive shapes (boxes turned about the vertical,
//! vertical cylinders, spheres), their ray intersections, and a bounding-volume hierarchy so
//! that a ray only tests the few primitives near it (rooms hold a thousand or more).

use nalgebra::Vector3;
use serde::Serialize;

/// A primitive shape, in world coordinates (metres, z up).
#[derive(Debug, Clone, Serialize)]
pub enum Shape {
    /// A box: centre, half extents along its own axes, turned by `yaw` (radians) about z.
    Cuboid {
        centre: [f64; 3],
        half: [f64; 3],
        yaw: f64,
    },
    /// A vertical cylinder standing on `base` (centre of its bottom disc).
    Cylinder {
        base: [f64; 3],
        radius: f64,
        height: f64,
    },
    Sphere {
        centre: [f64; 3],
        radius: f64,
    },
}

/// A shape with the index of its material in the scene's list.
#[derive(Debug, Clone, Serialize)]
pub struct Primitive {
    pub shape: Shape,
    pub material: usize,
    /// cos and sin of a cuboid's yaw (cached; not written).
    #[serde(skip)]
    cs: [f64; 2],
}

/// Where a ray meets a primitive: the ray parameter, the outward unit normal (world), the hit
/// point in the primitive's own axes (textures follow a turned object) and the normal in them.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    pub t: f64,
    pub normal: Vector3<f64>,
    pub local: Vector3<f64>,
    pub local_normal: Vector3<f64>,
    pub material: usize,
}

impl Primitive {
    pub fn new(shape: Shape, material: usize) -> Primitive {
        let yaw = if let Shape::Cuboid { yaw, .. } = shape { yaw } else { 0.0 };
        Primitive { shape, material, cs: [yaw.cos(), yaw.sin()] }
    }

    /// An axis-aligned box from its corners.
    pub fn aabox(min: [f64; 3], max: [f64; 3], material: usize) -> Primitive {
        let centre = [0, 1, 2].map(|a| (min[a] + max[a]) / 2.0);
        let half = [0, 1, 2].map(|a| (max[a] - min[a]).abs() / 2.0);
        Primitive::new(Shape::Cuboid { centre, half, yaw: 0.0 }, material)
    }

    /// The axis-aligned bounds.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        match self.shape {
            Shape::Cuboid { centre: c, half: h, .. } => {
                let [co, si] = [self.cs[0].abs(), self.cs[1].abs()];
                let e = [co * h[0] + si * h[1], si * h[0] + co * h[1], h[2]];
                ([c[0] - e[0], c[1] - e[1], c[2] - e[2]], [c[0] + e[0], c[1] + e[1], c[2] + e[2]])
            }
            Shape::Cylinder { base: b, radius: r, height } => ([b[0] - r, b[1] - r, b[2]], [b[0] + r, b[1] + r, b[2] + height]),
            Shape::Sphere { centre: c, radius: r } => ([c[0] - r, c[1] - r, c[2] - r], [c[0] + r, c[1] + r, c[2] + r]),
        }
    }

    /// The first hit of the ray `o + t d` with t > 1e-9 on the shape's surface, entering it
    /// from outside (a ray starting inside a shape does not see it).
    pub fn intersect(&self, o: &Vector3<f64>, d: &Vector3<f64>) -> Option<Hit> {
        match self.shape {
            Shape::Cuboid { centre, half, .. } => {
                let [co, si] = self.cs;
                let rel = o - Vector3::from(centre);
                // Into the box's axes (rotate by -yaw).
                let lo = Vector3::new(co * rel.x + si * rel.y, -si * rel.x + co * rel.y, rel.z);
                let ld = Vector3::new(co * d.x + si * d.y, -si * d.x + co * d.y, d.z);
                let (mut t0, mut t1, mut axis) = (f64::NEG_INFINITY, f64::INFINITY, 0);
                for a in 0..3 {
                    if ld[a].abs() < 1e-15 {
                        if lo[a].abs() > half[a] {
                            return None;
                        }
                        continue;
                    }
                    let inv = 1.0 / ld[a];
                    if clip_to_slab(&mut t0, &mut t1, (-half[a] - lo[a]) * inv, (half[a] - lo[a]) * inv) {
                        axis = a;
                    }
                }
                if !(t0 <= t1 && t0 > 1e-9) {
                    return None;
                }
                let mut ln = Vector3::zeros();
                ln[axis] = -ld[axis].signum();
                let normal = Vector3::new(co * ln.x - si * ln.y, si * ln.x + co * ln.y, ln.z);
                // Texture coordinates: the box's axes, anchored at the world origin for
                // unturned boxes so that a wall split into pieces keeps one continuous texture.
                let lp = lo + ld * t0;
                let local = if si == 0.0 { o + d * t0 } else { lp };
                Some(Hit { t: t0, normal, local, local_normal: ln, material: self.material })
            }
            Shape::Cylinder { base, radius, height } => {
                let (px, py) = (o.x - base[0], o.y - base[1]);
                let a = d.x * d.x + d.y * d.y;
                let (mut t0, mut t1, mut side) = (f64::NEG_INFINITY, f64::INFINITY, true);
                if a < 1e-18 {
                    if px * px + py * py > radius * radius {
                        return None;
                    }
                } else {
                    let b = px * d.x + py * d.y;
                    let c = px * px + py * py - radius * radius;
                    let disc = b * b - a * c;
                    if disc < 0.0 {
                        return None;
                    }
                    let s = disc.sqrt();
                    t0 = (-b - s) / a;
                    t1 = (-b + s) / a;
                }
                if d.z.abs() < 1e-15 {
                    if o.z < base[2] || o.z > base[2] + height {
                        return None;
                    }
                } else {
                    if clip_to_slab(&mut t0, &mut t1, (base[2] - o.z) / d.z, (base[2] + height - o.z) / d.z) {
                        side = false;
                    }
                }
                if !(t0 <= t1 && t0 > 1e-9) {
                    return None;
                }
                let p = o + d * t0;
                let normal =
                    if side { Vector3::new(p.x - base[0], p.y - base[1], 0.0) / radius } else { Vector3::new(0.0, 0.0, -d.z.signum()) };
                Some(Hit { t: t0, normal, local: p, local_normal: normal, material: self.material })
            }
            Shape::Sphere { centre, radius } => {
                let rel = o - Vector3::from(centre);
                let a = d.norm_squared();
                let b = rel.dot(d);
                let c = rel.norm_squared() - radius * radius;
                let disc = b * b - a * c;
                if disc < 0.0 || c < 0.0 {
                    return None;
                }
                let t = (-b - disc.sqrt()) / a;
                if t <= 1e-9 {
                    return None;
                }
                let p = o + d * t;
                let normal = (p - Vector3::from(centre)) / radius;
                Some(Hit { t, normal, local: p, local_normal: normal, material: self.material })
            }
        }
    }
}

/// One node of the hierarchy: bounds, and either two children (`first` is the left one, the
/// right one follows it) or, for a leaf (`count` > 0), a run of primitive indices.
#[derive(Debug, Clone)]
struct Node {
    min: [f64; 3],
    max: [f64; 3],
    first: usize,
    count: usize,
}

/// A bounding-volume hierarchy over a list of primitives, split at the median of the
/// primitives' centres along the longest axis until at most 4 remain in a leaf.
#[derive(Debug, Clone, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    order: Vec<usize>,
}

impl Bvh {
    pub fn build(prims: &[Primitive]) -> Bvh {
        let bounds: Vec<([f64; 3], [f64; 3])> = prims.iter().map(Primitive::bounds).collect();
        let mut bvh = Bvh { nodes: Vec::new(), order: (0..prims.len()).collect() };
        if prims.is_empty() {
            return bvh;
        }
        bvh.nodes.push(Node { min: [0.0; 3], max: [0.0; 3], first: 0, count: 0 });
        bvh.split(0, 0, prims.len(), &bounds);
        bvh
    }

    fn split(&mut self, node: usize, lo: usize, hi: usize, bounds: &[([f64; 3], [f64; 3])]) {
        let (mut min, mut max) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for &i in &self.order[lo..hi] {
            for a in 0..3 {
                min[a] = min[a].min(bounds[i].0[a]);
                max[a] = max[a].max(bounds[i].1[a]);
            }
        }
        self.nodes[node].min = min;
        self.nodes[node].max = max;
        if hi - lo <= 4 {
            self.nodes[node].first = lo;
            self.nodes[node].count = hi - lo;
            return;
        }
        let centre = |i: usize, a: usize| bounds[i].0[a] + bounds[i].1[a];
        let axis = (0..3).max_by(|&a, &b| (max[a] - min[a]).total_cmp(&(max[b] - min[b]))).unwrap();
        let mid = (lo + hi) / 2;
        self.order[lo..hi].select_nth_unstable_by(mid - lo, |&i, &j| centre(i, axis).total_cmp(&centre(j, axis)));
        let left = self.nodes.len();
        self.nodes.push(Node { min, max, first: 0, count: 0 });
        self.nodes.push(Node { min, max, first: 0, count: 0 });
        self.nodes[node].first = left;
        self.split(left, lo, mid, bounds);
        self.split(left + 1, mid, hi, bounds);
    }

    /// The nearest hit of the ray among `prims` (the list the hierarchy was built on).
    pub fn cast(&self, prims: &[Primitive], o: &Vector3<f64>, d: &Vector3<f64>) -> Option<Hit> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv = Vector3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
        let enter = |n: &Node| -> f64 {
            let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
            for a in 0..3 {
                // NaN (a zero direction on the slab's boundary) keeps the slab open.
                clip_to_slab(&mut t0, &mut t1, (n.min[a] - o[a]) * inv[a], (n.max[a] - o[a]) * inv[a]);
            }
            if t0 <= t1 {
                t0
            } else {
                f64::INFINITY
            }
        };
        let mut best: Option<Hit> = None;
        let mut stack = [0usize; 64];
        let mut top = 0;
        if enter(&self.nodes[0]).is_finite() {
            stack[0] = 0;
            top = 1;
        }
        while top > 0 {
            top -= 1;
            let n = &self.nodes[stack[top]];
            if n.count > 0 {
                for &i in &self.order[n.first..n.first + n.count] {
                    if let Some(h) = prims[i].intersect(o, d) {
                        if best.is_none_or(|b| h.t < b.t) {
                            best = Some(h);
                        }
                    }
                }
                continue;
            }
            let limit = best.map_or(f64::INFINITY, |b| b.t);
            let (a, b) = (n.first, n.first + 1);
            let (ta, tb) = (enter(&self.nodes[a]), enter(&self.nodes[b]));
            // Push the farther child first so that the nearer one is searched first.
            let (near, tn, far, tf) = if ta <= tb { (a, ta, b, tb) } else { (b, tb, a, ta) };
            if tf < limit && top < stack.len() {
                stack[top] = far;
                top += 1;
            }
            if tn < limit && top < stack.len() {
                stack[top] = near;
                top += 1;
            }
        }
        best
    }
}

/// Narrows a ray's parameter interval `[t0, t1]` to the slab it crosses between `ta` and `tb`
/// (either order; a NaN bound leaves that side open). True when the slab moved the entry `t0`.
fn clip_to_slab(t0: &mut f64, t1: &mut f64, ta: f64, tb: f64) -> bool {
    let (ta, tb) = if ta > tb { (tb, ta) } else { (ta, tb) };
    if tb < *t1 {
        *t1 = tb;
    }
    let entered = ta > *t0;
    if entered {
        *t0 = ta;
    }
    entered
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_are_hit_where_expected_and_the_hierarchy_agrees_with_brute_force() {
        let o = Vector3::new(0.0, 0.0, 0.0);
        let b = Primitive::new(Shape::Cuboid { centre: [2.0, 0.0, 0.0], half: [0.5, 0.5, 0.5], yaw: 0.0 }, 0);
        let h = b.intersect(&o, &Vector3::x()).unwrap();
        assert!((h.t - 1.5).abs() < 1e-12 && (h.normal - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        // Turned by 45 degrees, the corner points at the origin: sqrt(0.5) closer.
        let b = Primitive::new(Shape::Cuboid { centre: [2.0, 0.0, 0.0], half: [0.5, 0.5, 0.5], yaw: std::f64::consts::FRAC_PI_4 }, 0);
        assert!((b.intersect(&o, &Vector3::x()).unwrap().t - (2.0 - 0.5f64.sqrt())).abs() < 1e-9);
        let c = Primitive::new(Shape::Cylinder { base: [0.0, 3.0, -1.0], radius: 0.5, height: 2.0 }, 0);
        assert!((c.intersect(&o, &Vector3::y()).unwrap().t - 2.5).abs() < 1e-12);
        let s = Primitive::new(Shape::Sphere { centre: [0.0, 0.0, -4.0], radius: 1.0 }, 0);
        assert!((s.intersect(&o, &-Vector3::z()).unwrap().t - 3.0).abs() < 1e-12);
        // Many random primitives: the hierarchy finds exactly the brute-force nearest hit.
        let mut rng = crate::rng::Rng::new(1);
        let prims: Vec<Primitive> = (0..300)
            .map(|i| {
                let c = [rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), rng.range(-2.0, 2.0)];
                let shape = match i % 3 {
                    0 => Shape::Cuboid {
                        centre: c,
                        half: [rng.range(0.05, 0.5), rng.range(0.05, 0.5), rng.range(0.05, 0.5)],
                        yaw: rng.range(0.0, 3.0),
                    },
                    1 => Shape::Cylinder { base: c, radius: rng.range(0.05, 0.4), height: rng.range(0.1, 1.0) },
                    _ => Shape::Sphere { centre: c, radius: rng.range(0.05, 0.4) },
                };
                Primitive::new(shape, i)
            })
            .collect();
        let bvh = Bvh::build(&prims);
        for _ in 0..500 {
            let o = Vector3::new(rng.range(-6.0, 6.0), rng.range(-6.0, 6.0), rng.range(-3.0, 3.0));
            let d = Vector3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let brute = prims.iter().filter_map(|p| p.intersect(&o, &d)).min_by(|a, b| a.t.total_cmp(&b.t));
            let fast = bvh.cast(&prims, &o, &d);
            assert_eq!(brute.map(|h| (h.material, h.t.to_bits())), fast.map(|h| (h.material, h.t.to_bits())));
        }
    }
}
