//! Surface appearance: procedural textures with fine structure (wood grain, weave, tiles,
//! planks, bricks, stone veins, brushed metal, printed "photos") and photographic variation
//! (low-frequency tone gradients, grain noise), each drawn with random colours per object.
//! Textures are solid or planar functions of the hit point in the object's own axes.

use nalgebra::Vector3;
use serde::Serialize;

use crate::rng::Rng;

/// The kind of texture.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Pattern {
    /// Matt paint: one colour, a faint roller grain and a slow tone gradient.
    Paint,
    /// Wood: grain stripes along the object's x axis, bent by noise.
    Wood,
    /// Floor planks: rows of wood boards with staggered joints and a tone per board.
    Planks,
    /// Tiles with dark grout lines and a tone per tile.
    Tiles,
    /// Bricks in running bond with mortar.
    Bricks,
    /// Woven fabric: a fine weave and a mottled tone.
    Fabric,
    /// Carpet: dense speckle.
    Carpet,
    /// Stone or marble: veins from turbulent noise.
    Stone,
    /// Brushed metal (grey streaks, glossy).
    Metal,
    /// Smooth plastic (glossy, nearly uniform).
    Plastic,
    /// A printed picture: a sky, a horizon and blobs of colour; a random "photo" per poster.
    Photo,
    /// Wallpaper stripes with soft edges.
    Stripes,
    /// Cardboard: brown with fibres.
    Cardboard,
}

/// A material: two colours mixed by the pattern, its scale (metres) and noise seed, and a
/// glossiness (0: matt) for the specular highlight.
#[derive(Debug, Clone, Serialize)]
pub struct Material {
    pub pattern: Pattern,
    pub a: [f64; 3],
    pub b: [f64; 3],
    pub scale: f64,
    pub gloss: f64,
    pub seed: u64,
}

/// Colour palettes by use: what each kind of surface is usually painted or made of.
fn pick(rng: &mut Rng, options: &[[f64; 3]]) -> [f64; 3] {
    let c = options[rng.index(options.len())];
    // Vary the listed colour a little per object.
    let k = rng.range(0.85, 1.12);
    c.map(|v| (v * k + rng.range(-0.04, 0.04)).clamp(0.02, 0.98))
}

const WALL_PAINTS: &[[f64; 3]] = &[
    [0.92, 0.90, 0.85],
    [0.85, 0.87, 0.88],
    [0.88, 0.82, 0.72],
    [0.72, 0.80, 0.78],
    [0.80, 0.74, 0.80],
    [0.90, 0.86, 0.70],
    [0.62, 0.70, 0.80],
];
const WOODS: &[[f64; 3]] = &[[0.72, 0.52, 0.32], [0.55, 0.36, 0.20], [0.82, 0.68, 0.48], [0.40, 0.25, 0.14], [0.66, 0.45, 0.30]];
const FABRICS: &[[f64; 3]] = &[
    [0.30, 0.35, 0.50],
    [0.55, 0.20, 0.20],
    [0.45, 0.45, 0.42],
    [0.25, 0.40, 0.30],
    [0.70, 0.60, 0.45],
    [0.20, 0.20, 0.22],
    [0.60, 0.50, 0.65],
];
const BRIGHT: &[[f64; 3]] = &[
    [0.85, 0.20, 0.15],
    [0.15, 0.45, 0.80],
    [0.95, 0.80, 0.20],
    [0.20, 0.65, 0.35],
    [0.90, 0.90, 0.90],
    [0.10, 0.10, 0.12],
    [0.95, 0.55, 0.15],
    [0.55, 0.25, 0.60],
];

impl Material {
    fn new(pattern: Pattern, a: [f64; 3], b: [f64; 3], scale: f64, gloss: f64, rng: &mut Rng) -> Material {
        Material { pattern, a, b, scale, gloss, seed: rng.next_u64() }
    }

    pub fn wall(rng: &mut Rng) -> Material {
        let a = pick(rng, WALL_PAINTS);
        match rng.index(6) {
            0 => Material::new(Pattern::Stripes, a, a.map(|v| v * 0.85), rng.range(0.08, 0.3), 0.0, rng),
            _ => Material::new(Pattern::Paint, a, a, rng.range(0.5, 1.5), 0.0, rng),
        }
    }

    /// An accent wall: bricks or a stronger colour.
    pub fn accent_wall(rng: &mut Rng) -> Material {
        if rng.index(2) == 0 {
            Material::new(Pattern::Bricks, [0.62, 0.32, 0.22], [0.80, 0.78, 0.74], 0.065, 0.0, rng)
        } else {
            let a = pick(rng, FABRICS);
            Material::new(Pattern::Paint, a, a, 0.8, 0.0, rng)
        }
    }

    pub fn ceiling(rng: &mut Rng) -> Material {
        let a = pick(rng, &[[0.95, 0.95, 0.93], [0.90, 0.90, 0.88]]);
        Material::new(Pattern::Paint, a, a, 1.0, 0.0, rng)
    }

    pub fn floor(rng: &mut Rng) -> Material {
        match rng.index(4) {
            0 | 1 => {
                let a = pick(rng, WOODS);
                Material::new(Pattern::Planks, a, a.map(|v| v * 0.7), rng.range(0.12, 0.2), 0.15, rng)
            }
            2 => {
                let a = pick(rng, &[[0.85, 0.84, 0.80], [0.60, 0.58, 0.55], [0.75, 0.70, 0.62]]);
                Material::new(Pattern::Tiles, a, a.map(|v| v * 0.55), rng.range(0.3, 0.6), 0.3, rng)
            }
            _ => {
                let a = pick(rng, FABRICS);
                Material::new(Pattern::Carpet, a, a.map(|v| v * 0.75), 0.01, 0.0, rng)
            }
        }
    }

    pub fn wood(rng: &mut Rng) -> Material {
        let a = pick(rng, WOODS);
        Material::new(Pattern::Wood, a, a.map(|v| v * 0.72), rng.range(0.01, 0.03), 0.2, rng)
    }

    /// Painted or laminated furniture: a plain colour, sometimes wood.
    pub fn furniture(rng: &mut Rng) -> Material {
        match rng.index(3) {
            0 => Material::wood(rng),
            1 => {
                let a = pick(rng, &[[0.92, 0.92, 0.90], [0.15, 0.15, 0.16], [0.55, 0.60, 0.62], [0.75, 0.70, 0.60]]);
                Material::new(Pattern::Paint, a, a, 0.5, 0.25, rng)
            }
            _ => Material::new(Pattern::Wood, pick(rng, WOODS), pick(rng, WOODS), rng.range(0.01, 0.03), 0.1, rng),
        }
    }

    pub fn fabric(rng: &mut Rng) -> Material {
        let a = pick(rng, FABRICS);
        Material::new(Pattern::Fabric, a, a.map(|v| v * 0.8), rng.range(0.003, 0.008), 0.0, rng)
    }

    pub fn rug(rng: &mut Rng) -> Material {
        let (a, b) = (pick(rng, FABRICS), pick(rng, BRIGHT));
        let p = [Pattern::Stripes, Pattern::Carpet, Pattern::Photo][rng.index(3)];
        Material::new(p, a, b, rng.range(0.05, 0.2), 0.0, rng)
    }

    pub fn metal(rng: &mut Rng) -> Material {
        let a = pick(rng, &[[0.75, 0.76, 0.78], [0.35, 0.35, 0.37], [0.80, 0.70, 0.45]]);
        Material::new(Pattern::Metal, a, a.map(|v| v * 0.8), 0.01, 0.7, rng)
    }

    /// A small object: plastic, ceramic, cardboard or metal in a random colour.
    pub fn object(rng: &mut Rng) -> Material {
        match rng.index(5) {
            0 => Material::new(Pattern::Cardboard, [0.66, 0.50, 0.33], [0.55, 0.40, 0.25], 0.004, 0.0, rng),
            1 => Material::metal(rng),
            2 => Material::new(Pattern::Stone, pick(rng, BRIGHT), pick(rng, BRIGHT), rng.range(0.03, 0.1), 0.5, rng),
            _ => Material::new(Pattern::Plastic, pick(rng, BRIGHT), pick(rng, BRIGHT), 0.05, 0.45, rng),
        }
    }

    /// A book's cover or spine.
    pub fn book(rng: &mut Rng) -> Material {
        let a = pick(rng, BRIGHT);
        Material::new(Pattern::Paint, a, a, 0.05, 0.1, rng)
    }

    /// A poster or framed photo.
    pub fn photo(rng: &mut Rng) -> Material {
        Material::new(Pattern::Photo, pick(rng, BRIGHT), pick(rng, FABRICS), rng.range(0.08, 0.25), 0.05, rng)
    }

    /// A dark surface (screens, black plastic): the depth sensor often returns nothing on it.
    pub fn dark(rng: &mut Rng) -> Material {
        let v = rng.range(0.02, 0.05);
        Material::new(Pattern::Plastic, [v, v, v * 1.1], [v, v, v], 0.05, 0.8, rng)
    }

    /// Leaves of a plant: mottled greens.
    pub fn new_leaf(rng: &mut Rng) -> Material {
        let a = pick(rng, &[[0.20, 0.45, 0.18], [0.30, 0.55, 0.22], [0.15, 0.35, 0.20]]);
        Material::new(Pattern::Fabric, a, a.map(|v| v * 0.6), 0.01, 0.2, rng)
    }

    pub fn new_cardboard(rng: &mut Rng) -> Material {
        let a = pick(rng, &[[0.66, 0.50, 0.33], [0.72, 0.58, 0.40]]);
        Material::new(Pattern::Cardboard, a, a.map(|v| v * 0.8), 0.004, 0.0, rng)
    }

    pub fn plain(rng: &mut Rng, a: [f64; 3]) -> Material {
        Material::new(Pattern::Paint, a, a, 0.5, 0.0, rng)
    }

    /// Bricks in a running bond, `scale` high and 3.2 scales long, with mortar joints.
    fn bricks(&self, u: f64, v: f64) -> [f64; 3] {
        let (s, seed) = (self.scale, self.seed);
        let row = (v / s).floor();
        let off = if (row as i64).rem_euclid(2) == 0 { 0.0 } else { 0.5 };
        let bu = u / (s * 3.2) + off;
        let (fu, fv) = (bu.rem_euclid(1.0), (v / s).rem_euclid(1.0));
        if fu < 0.04 || fv < 0.12 {
            self.b
        } else {
            let t = hash3(bu.floor() as i64, row as i64, 0, seed);
            let speck = value_noise(u * 120.0, v * 120.0, 0.0, seed ^ 9);
            self.a.map(|x| x * (0.75 + 0.35 * t + 0.12 * speck))
        }
    }

    /// A printed "photo": wavy horizon bands between a sky and a landscape, with patches of colour.
    fn photo_print(&self, u: f64, v: f64) -> [f64; 3] {
        let (s, seed) = (self.scale, self.seed);
        let land = fbm(u / s, v / s, 0.0, seed, 4);
        let band = (v / s * 0.9 + 2.0 * (fbm(u / s * 0.5, 0.0, 0.0, seed ^ 1, 2) - 0.5)).sin();
        let sky = [0.55, 0.70, 0.92].map(|x| x * (0.75 + 0.35 * land));
        let base = if band > 0.3 { sky } else { [0, 1, 2].map(|k| self.a[k] * (1.0 - land) + self.b[k] * land) };
        let blob = hash3((u / (s * 0.7)).floor() as i64, (v / (s * 0.7)).floor() as i64, 2, seed);
        if blob > 0.85 {
            base.map(|x| x * 0.5 + 0.4 * blob)
        } else {
            base
        }
    }

    /// The albedo (0..1 per channel) at point `p` (object axes) on a face with normal `n`.
    pub fn albedo(&self, p: &Vector3<f64>, n: &Vector3<f64>) -> [f64; 3] {
        let s = self.scale;
        let seed = self.seed;
        // Planar coordinates on the face: drop the axis the normal points along.
        let (u, v) = if n.z.abs() > 0.7 {
            (p.x, p.y)
        } else if n.x.abs() > n.y.abs() {
            (p.y, p.z)
        } else {
            (p.x, p.z)
        };
        let mix = |w: f64| [0, 1, 2].map(|k| self.a[k] * (1.0 - w) + self.b[k] * w);
        let tone = |c: [f64; 3], amount: f64| {
            // A slow tone gradient over metres (light falloff on paint, sun-faded patches).
            let g = 1.0 + amount * (value_noise(p.x * 0.8, p.y * 0.8, p.z * 0.8, seed ^ 7) - 0.5);
            c.map(|x| x * g)
        };
        let c = match self.pattern {
            Pattern::Paint => {
                // Roller grain of about 7 mm cells (one hash: finer than most pixels anyway).
                let grain = 0.035 * (hash3((p.x * 150.0) as i64, (p.y * 150.0) as i64, (p.z * 150.0) as i64, seed) - 0.5);
                tone(self.a, 0.18).map(|x| x * (1.0 + grain))
            }
            Pattern::Wood => {
                let bend = 3.0 * fbm(p.x * 2.0, p.y * 12.0, p.z * 12.0, seed, 3);
                let rings = (((p.y + 0.5 * p.z) / s + bend) * std::f64::consts::TAU).sin() * 0.5 + 0.5;
                let fine = value_noise(p.x * 40.0, p.y * 600.0, p.z * 600.0, seed ^ 3);
                tone(mix(0.6 * rings.powf(3.0) + 0.25 * fine), 0.2)
            }
            Pattern::Planks => {
                let row = (v / s).floor();
                let len = 0.9;
                let shift = hash3(row as i64, 0, 0, seed) * len;
                let col = ((u + shift) / len).floor();
                let (fu, fv) = ((u + shift) / len - col, v / s - row);
                let board = hash3(row as i64, col as i64, 1, seed);
                let grain = value_noise(u * 30.0, v * 400.0, board * 50.0, seed ^ 5);
                let joint = fu < 0.006 || fv < 0.03;
                if joint {
                    self.b.map(|x| x * 0.5)
                } else {
                    tone(mix(0.35 * board + 0.3 * grain), 0.15)
                }
            }
            Pattern::Tiles => {
                let (fu, fv) = ((u / s).rem_euclid(1.0), (v / s).rem_euclid(1.0));
                let grout = 0.008 / s;
                if fu < grout || fv < grout {
                    self.b
                } else {
                    let t = hash3((u / s).floor() as i64, (v / s).floor() as i64, 0, seed);
                    let speck = value_noise(u * 200.0, v * 200.0, 0.0, seed ^ 9);
                    tone(self.a.map(|x| x * (0.92 + 0.1 * t + 0.06 * speck)), 0.1)
                }
            }
            Pattern::Bricks => self.bricks(u, v),
            Pattern::Fabric => {
                let weave = ((u / s).sin() * (v / s).sin()).abs();
                let mottle = fbm(p.x * 5.0, p.y * 5.0, p.z * 5.0, seed, 3);
                tone(mix(0.3 * weave + 0.5 * mottle), 0.2)
            }
            Pattern::Carpet => {
                let speck = hash3((p.x / 0.004) as i64, (p.y / 0.004) as i64, (p.z / 0.004) as i64, seed);
                let mottle = fbm(p.x * 4.0, p.y * 4.0, p.z * 4.0, seed, 2);
                tone(mix(0.5 * speck + 0.5 * mottle), 0.1)
            }
            Pattern::Stone => {
                let turb = fbm(p.x / s, p.y / s, p.z / s, seed, 4);
                let vein = ((p.x + p.y * 0.6 + p.z * 0.3) / s * 2.0 + 6.0 * turb).sin().abs().powf(0.25);
                mix(1.0 - vein)
            }
            Pattern::Metal => {
                let streak = value_noise(u * 3.0, v * 800.0, 0.0, seed);
                mix(0.4 * streak)
            }
            Pattern::Plastic => {
                let w = 0.03 * (value_noise(p.x * 80.0, p.y * 80.0, p.z * 80.0, seed) - 0.5);
                self.a.map(|x| x * (1.0 + w))
            }
            Pattern::Photo => self.photo_print(u, v),
            Pattern::Stripes => {
                let w = ((u / s * std::f64::consts::PI).sin() * 3.0).clamp(-1.0, 1.0) * 0.5 + 0.5;
                tone(mix(w), 0.12)
            }
            Pattern::Cardboard => {
                let fibre = value_noise(p.x * 300.0, p.y * 300.0, p.z * 30.0, seed);
                tone(mix(0.5 * fibre), 0.25)
            }
        };
        c.map(|x| x.clamp(0.0, 1.0))
    }
}

/// A hash of an integer lattice point to [0, 1].
pub fn hash3(x: i64, y: i64, z: i64, seed: u64) -> f64 {
    let mut h = seed ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    h ^= (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= (z as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    h = (h ^ (h >> 29)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    ((h ^ (h >> 32)) & 0xFFFF) as f64 / 65535.0
}

/// Smooth 3-D value noise in [0, 1] with unit lattice spacing.
pub fn value_noise(x: f64, y: f64, z: f64, seed: u64) -> f64 {
    let (xi, yi, zi) = (x.floor(), y.floor(), z.floor());
    let (fx, fy, fz) = (x - xi, y - yi, z - zi);
    let s = |t: f64| t * t * (3.0 - 2.0 * t);
    let (sx, sy, sz) = (s(fx), s(fy), s(fz));
    let (xi, yi, zi) = (xi as i64, yi as i64, zi as i64);
    let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
    let h = |dx, dy, dz| hash3(xi + dx, yi + dy, zi + dz, seed);
    let x00 = lerp(h(0, 0, 0), h(1, 0, 0), sx);
    let x10 = lerp(h(0, 1, 0), h(1, 1, 0), sx);
    let x01 = lerp(h(0, 0, 1), h(1, 0, 1), sx);
    let x11 = lerp(h(0, 1, 1), h(1, 1, 1), sx);
    lerp(lerp(x00, x10, sy), lerp(x01, x11, sy), sz)
}

/// Fractal noise: `octaves` layers of value noise, each twice as fine and half as strong.
pub fn fbm(x: f64, y: f64, z: f64, seed: u64, octaves: u32) -> f64 {
    let (mut sum, mut amp, mut f, mut norm) = (0.0, 1.0, 1.0, 0.0);
    for o in 0..octaves {
        sum += amp * value_noise(x * f, y * f, z * f, seed.wrapping_add(o as u64));
        norm += amp;
        amp *= 0.5;
        f *= 2.03;
    }
    sum / norm
}
