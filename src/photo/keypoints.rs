//! AKAZE keypoints, each with two binary descriptors (the `akaze` crate): one upright and one
//! turned to the keypoint's orientation. Matches between two sets are by nearest Hamming
//! distance with Lowe's ratio test, in either descriptor: the upright ones tell apart more where
//! the two pictures are the same way up (a photo and a view from the cloud's own sensor), the
//! turned ones still match where they are not (a view from a sensor found for a moved cloud,
//! whose turn about its axis is unknown; a photo taken with the camera rolled).

use akaze::Akaze;
use image_akaze::{DynamicImage, GrayImage};

/// A picture's keypoints (pixel x, y) and their 486-bit descriptors (in 64 bytes), upright and
/// turned to each keypoint's orientation.
#[derive(Default)]
pub struct Keypoints {
    pub points: Vec<[f32; 2]>,
    pub upright: Vec<[u8; 64]>,
    pub oriented: Vec<[u8; 64]>,
    /// Each keypoint's orientation (radians; x right, y down), as its turned descriptor is taken.
    pub angles: Vec<f32>,
}

/// AKAZE's detector threshold (its default, 0.001, finds too few in a rendered view; chosen on
/// the very-low-overlap validation splits).
const THRESHOLD: f64 = 0.0005;

/// AKAZE's scale space needs pictures at least this many pixels on their shorter side (smaller ones
/// give no keypoints; the crate would index an empty scale space).
const MIN_SIDE: usize = 40;

/// A match is kept when its nearest descriptor is nearer than this fraction of the second.
const RATIO: f64 = 0.8;

impl Keypoints {
    /// The keypoints of the grey `width` x `height` picture `gray`, those for which `keep`
    /// holds (for a rendered view: a point is seen there).
    pub fn detect(gray: &[u8], width: usize, height: usize, keep: impl Fn(f32, f32) -> bool) -> Keypoints {
        detected(gray, width, height, keep, Described::OrientedAndUpright)
    }

    /// As [`Keypoints::detect`], with the upright descriptors alone (`oriented` stays empty): for
    /// a picture matched only by [`guided_matches`], which compares upright descriptors.
    pub fn detect_upright(gray: &[u8], width: usize, height: usize, keep: impl Fn(f32, f32) -> bool) -> Keypoints {
        detected(gray, width, height, keep, Described::Upright)
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// Which descriptors [`detected`] takes.
#[derive(Clone, Copy)]
enum Described {
    OrientedAndUpright,
    Upright,
}

fn detected(gray: &[u8], width: usize, height: usize, keep: impl Fn(f32, f32) -> bool, described: Described) -> Keypoints {
    if width.min(height) < MIN_SIDE {
        return Keypoints::default();
    }
    let Some(img) = GrayImage::from_raw(width as u32, height as u32, gray.to_vec()) else {
        return Keypoints::default();
    };
    let (akaze, img) = (Akaze::new(THRESHOLD), DynamicImage::ImageLuma8(img));
    let (kps, oriented, upright) = match described {
        Described::OrientedAndUpright => akaze.extract_oriented_and_upright(&img),
        Described::Upright => {
            let (kps, upright) = akaze.extract_upright(&img);
            (kps, Vec::new(), upright)
        }
    };
    let mut out = Keypoints::default();
    for (i, (k, u)) in kps.iter().zip(&upright).enumerate() {
        let (x, y) = k.point;
        if keep(x, y) {
            out.points.push([x, y]);
            out.upright.push(*u.bytes());
            out.angles.push(k.angle);
            if let Some(d) = oriented.get(i) {
                out.oriented.push(*d.bytes());
            }
        }
    }
    out
}

/// The Hamming distance of two descriptors, eight bytes at a time (one population count each
/// where the CPU has the instruction: [`nearest_two`]).
#[inline(always)]
fn hamming(a: &[u8; 64], b: &[u8; 64]) -> u32 {
    let word = |d: &[u8], k: usize| u64::from_le_bytes(d[8 * k..8 * k + 8].try_into().expect("eight bytes"));
    (0..8).map(|k| (word(a, k) ^ word(b, k)).count_ones()).sum()
}

/// Which descriptors [`ratio_matches`] compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Descriptors {
    Upright,
    Oriented,
    /// A match in either (each pair of keypoints once).
    Both,
}

/// For each keypoint of `from`, its nearest in `to` by the `which` descriptors when that passes
/// the ratio test: (index in `from`, index in `to`).
pub fn ratio_matches(from: &Keypoints, to: &Keypoints, which: Descriptors) -> Vec<(usize, usize)> {
    match which {
        Descriptors::Upright => nearest_passing(&from.upright, &to.upright),
        Descriptors::Oriented => nearest_passing(&from.oriented, &to.oriented),
        Descriptors::Both => either(nearest_passing(&from.upright, &to.upright), &nearest_passing(&from.oriented, &to.oriented)),
    }
}

/// The matches in `a` or in `b`, each pair of keypoints once (in order).
pub fn either(mut a: Vec<(usize, usize)>, b: &[(usize, usize)]) -> Vec<(usize, usize)> {
    a.extend_from_slice(b);
    a.sort_unstable();
    a.dedup();
    a
}

/// For each keypoint of `from`, its nearest by upright descriptor among the keypoints of `to`
/// within `radius` pixels of its place, when that passes the ratio test among them (two
/// pictures seen from about the same pose, the same way up: a photo and a view rendered from the
/// photo's pose as first estimated).
pub fn guided_matches(from: &Keypoints, to: &Keypoints, radius: f32) -> Vec<(usize, usize)> {
    use rayon::prelude::*;
    let r2 = radius * radius;
    (0..from.len())
        .into_par_iter()
        .filter_map(|i| {
            let [x, y] = from.points[i];
            let near = (0..to.len()).filter(|&j| (to.points[j][0] - x).powi(2) + (to.points[j][1] - y).powi(2) <= r2);
            let (best, second, at) = nearest_two(&from.upright[i], near.map(|j| (j, &to.upright[j])))?;
            (f64::from(best) < RATIO * f64::from(second).min(f64::from(GUIDED_MAX_HAMMING))).then_some((i, at))
        })
        .collect()
}

/// A guided match with no second keypoint near must still be this near in Hamming distance
/// (of 486 bits) for the ratio test.
const GUIDED_MAX_HAMMING: u32 = 160;

/// For each descriptor of `from`, its nearest in `to` when nearer than [`RATIO`] of the second.
fn nearest_passing(from: &[[u8; 64]], to: &[[u8; 64]]) -> Vec<(usize, usize)> {
    use rayon::prelude::*;
    if to.len() < 2 {
        return Vec::new();
    }
    from.par_iter()
        .enumerate()
        .filter_map(|(i, d)| {
            let (best, second, at) = nearest_two(d, to.iter().enumerate())?;
            (f64::from(best) < RATIO * f64::from(second)).then_some((i, at))
        })
        .collect()
}

/// The smallest Hamming distance from `d` to the `candidates` (index, descriptor), the second
/// smallest (`u32::MAX` with one candidate) and the index of the nearest; `None` with none.
fn nearest_two<'a>(d: &[u8; 64], candidates: impl Iterator<Item = (usize, &'a [u8; 64])>) -> Option<(u32, u32, usize)> {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("popcnt") {
        // SAFETY: the CPU has POPCNT (checked above); the distances are the same integers.
        return unsafe { nearest_two_popcnt(d, candidates) };
    }
    nearest_two_impl(d, candidates)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "popcnt")]
unsafe fn nearest_two_popcnt<'a>(d: &[u8; 64], candidates: impl Iterator<Item = (usize, &'a [u8; 64])>) -> Option<(u32, u32, usize)> {
    nearest_two_impl(d, candidates)
}

#[inline(always)]
fn nearest_two_impl<'a>(d: &[u8; 64], candidates: impl Iterator<Item = (usize, &'a [u8; 64])>) -> Option<(u32, u32, usize)> {
    let (mut best, mut second, mut at) = (u32::MAX, u32::MAX, None);
    for (j, e) in candidates {
        let h = hamming(d, e);
        if h < best {
            (second, best, at) = (best, h, Some(j));
        } else if h < second {
            second = h;
        }
    }
    at.map(|at| (best, second, at))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hamming_distances_and_the_two_nearest_are_those_counted_bit_by_bit() {
        let mut rng = crate::rng::Rng::new(5);
        let mut descriptor = || {
            let mut d = [0u8; 64];
            d.iter_mut().for_each(|b| *b = rng.next_u64() as u8);
            d
        };
        let by_bits =
            |a: &[u8; 64], b: &[u8; 64]| (0..512).filter(|&i| (a[i / 8] >> (i % 8)) & 1 != (b[i / 8] >> (i % 8)) & 1).count() as u32;
        let from = descriptor();
        let mut to: Vec<[u8; 64]> = (0..40).map(|_| descriptor()).collect();
        // One near copy of `from`: three bits flipped, in different words.
        to[17] = from;
        for bit in [3, 200, 511] {
            to[17][bit / 8] ^= 1 << (bit % 8);
        }
        let mut counted: Vec<(u32, usize)> = to.iter().enumerate().map(|(j, d)| (by_bits(&from, d), j)).collect();
        assert!(to.iter().all(|d| hamming(&from, d) == by_bits(&from, d)));
        counted.sort_unstable();
        let (best, second, at) = nearest_two(&from, to.iter().enumerate()).expect("candidates");
        assert_eq!((best, at), (3, 17));
        assert_eq!((best, second, at), (counted[0].0, counted[1].0, counted[0].1));
    }

    #[test]
    fn a_picture_too_small_for_the_scale_space_has_no_keypoints() {
        assert!(Keypoints::detect(&[90; 32 * 32], 32, 32, |_, _| true).is_empty());
        assert!(Keypoints::detect(&[90; 39 * 200], 200, 39, |_, _| true).is_empty());
    }

    /// A textured `w` x `h` picture (blobs of several sizes), shifted by (`dx`, `dy`) pixels.
    fn textured(w: usize, h: usize, dx: f32, dy: f32) -> Vec<u8> {
        let mut g = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (x as f32 - dx, y as f32 - dy);
                let s = (u * 0.21).sin() * (v * 0.17).cos() + (u * 0.05 + v * 0.08).sin() + ((u - 60.0).hypot(v - 50.0) * 0.3).cos();
                g[y * w + x] = (128.0 + 60.0 * s).clamp(0.0, 255.0) as u8;
            }
        }
        g
    }

    /// How many of the matches from `a` to `b` land within 1.5 pixels of where `expected` puts
    /// the keypoint of `a`.
    fn right(a: &Keypoints, b: &Keypoints, m: &[(usize, usize)], expected: impl Fn([f32; 2]) -> [f32; 2]) -> usize {
        m.iter()
            .filter(|&&(i, j)| {
                let e = expected(a.points[i]);
                (b.points[j][0] - e[0]).abs() < 1.5 && (b.points[j][1] - e[1]).abs() < 1.5
            })
            .count()
    }

    #[test]
    fn upright_keypoints_alone_are_those_of_both_descriptors() {
        let (w, h) = (160usize, 120usize);
        let g = textured(w, h, 3.0, 2.0);
        let keep = |x: f32, _: f32| x > 20.0;
        let (both, upright) = (Keypoints::detect(&g, w, h, keep), Keypoints::detect_upright(&g, w, h, keep));
        assert!(both.len() >= 10, "{} keypoints", both.len());
        assert_eq!((&both.points, &both.upright, &both.angles), (&upright.points, &upright.upright, &upright.angles));
        assert_eq!((both.oriented.len(), upright.oriented.len()), (both.upright.len(), 0));
    }

    #[test]
    fn a_shifted_picture_matches_itself_at_the_shift() {
        let (w, h) = (160usize, 120usize);
        let a = Keypoints::detect(&textured(w, h, 0.0, 0.0), w, h, |_, _| true);
        let b = Keypoints::detect(&textured(w, h, 7.0, 4.0), w, h, |_, _| true);
        assert!(a.len() >= 10 && b.len() >= 10, "{} and {} keypoints", a.len(), b.len());
        let m = ratio_matches(&a, &b, Descriptors::Both);
        let right = right(&a, &b, &m, |p| [p[0] + 7.0, p[1] + 4.0]);
        assert!(right >= 5 && right * 2 >= m.len(), "{right} of {} matches at the shift", m.len());
    }

    #[test]
    fn a_turned_picture_matches_itself_at_the_turned_places() {
        // The picture turned a quarter clockwise: pixel (x, y) goes to (h - 1 - y, x). With the
        // released akaze crate's orientation none of the matches is right (third_party/akaze).
        let (w, h) = (160usize, 120usize);
        let g = textured(w, h, 0.0, 0.0);
        let mut turned = vec![0u8; w * h];
        for y in 0..h {
            for x in 0..w {
                turned[x * h + (h - 1 - y)] = g[y * w + x];
            }
        }
        let a = Keypoints::detect(&g, w, h, |_, _| true);
        let b = Keypoints::detect(&turned, h, w, |_, _| true);
        let m = ratio_matches(&a, &b, Descriptors::Oriented);
        let right = right(&a, &b, &m, |p| [h as f32 - 1.0 - p[1], p[0]]);
        assert!(right >= 10 && right * 2 >= m.len(), "{right} of {} matches at the turned places", m.len());
    }
}
