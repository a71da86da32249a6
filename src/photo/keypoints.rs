//! AKAZE keypoints and binary descriptors (the `akaze` crate), and matches between two sets by
//! nearest Hamming distance with Lowe's ratio test.

use akaze::Akaze;
use image_akaze::{DynamicImage, GrayImage};

/// A picture's keypoints (pixel x, y) and their 486-bit descriptors (in 64 bytes).
#[derive(Default)]
pub struct Keypoints {
    pub points: Vec<[f32; 2]>,
    pub descriptors: Vec<[u8; 64]>,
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
        if width.min(height) < MIN_SIDE {
            return Keypoints::default();
        }
        let Some(img) = GrayImage::from_raw(width as u32, height as u32, gray.to_vec()) else {
            return Keypoints::default();
        };
        let (kps, descriptors) = Akaze::new(THRESHOLD).extract(&DynamicImage::ImageLuma8(img));
        let mut out = Keypoints::default();
        for (k, d) in kps.iter().zip(descriptors) {
            let (x, y) = k.point;
            if keep(x, y) {
                out.points.push([x, y]);
                out.descriptors.push(*d.bytes());
            }
        }
        out
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

fn hamming(a: &[u8; 64], b: &[u8; 64]) -> u32 {
    a.iter().zip(b).map(|(x, y)| (x ^ y).count_ones()).sum()
}

/// For each keypoint of `from`, its nearest in `to` when that passes the ratio test: (index in
/// `from`, index in `to`).
pub fn ratio_matches(from: &Keypoints, to: &Keypoints) -> Vec<(usize, usize)> {
    use rayon::prelude::*;
    if to.len() < 2 {
        return Vec::new();
    }
    from.descriptors
        .par_iter()
        .enumerate()
        .filter_map(|(i, d)| {
            let (mut best, mut second, mut at) = (u32::MAX, u32::MAX, 0);
            for (j, e) in to.descriptors.iter().enumerate() {
                let h = hamming(d, e);
                if h < best {
                    (second, best, at) = (best, h, j);
                } else if h < second {
                    second = h;
                }
            }
            (f64::from(best) < RATIO * f64::from(second)).then_some((i, at))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_picture_too_small_for_the_scale_space_has_no_keypoints() {
        assert!(Keypoints::detect(&[90; 32 * 32], 32, 32, |_, _| true).is_empty());
        assert!(Keypoints::detect(&[90; 39 * 200], 200, 39, |_, _| true).is_empty());
    }

    #[test]
    fn a_shifted_picture_matches_itself_at_the_shift() {
        // A textured picture (blobs of several sizes) and the same shifted by (7, 4) pixels.
        let (w, h) = (160usize, 120usize);
        let draw = |dx: f32, dy: f32| -> Vec<u8> {
            let mut g = vec![0u8; w * h];
            for y in 0..h {
                for x in 0..w {
                    let (u, v) = (x as f32 - dx, y as f32 - dy);
                    let s = (u * 0.21).sin() * (v * 0.17).cos() + (u * 0.05 + v * 0.08).sin() + ((u - 60.0).hypot(v - 50.0) * 0.3).cos();
                    g[y * w + x] = (128.0 + 60.0 * s).clamp(0.0, 255.0) as u8;
                }
            }
            g
        };
        let a = Keypoints::detect(&draw(0.0, 0.0), w, h, |_, _| true);
        let b = Keypoints::detect(&draw(7.0, 4.0), w, h, |_, _| true);
        assert!(a.len() >= 10 && b.len() >= 10, "{} and {} keypoints", a.len(), b.len());
        let m = ratio_matches(&a, &b);
        let right = m
            .iter()
            .filter(|&&(i, j)| (b.points[j][0] - a.points[i][0] - 7.0).abs() < 1.5 && (b.points[j][1] - a.points[i][1] - 4.0).abs() < 1.5)
            .count();
        assert!(right >= 5 && right * 2 >= m.len(), "{right} of {} matches at the shift", m.len());
    }
}
