//! The pinhole camera (OpenCV convention: x right, y down, z forward; pixel centres at
//! integer coordinates, u = column, v = row): back-projection and projection.

use serde::{Deserialize, Serialize};

/// Pinhole intrinsics of an image of `width` x `height` pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

impl Intrinsics {
    /// Checks the values are finite, positive focal lengths and a non-empty image.
    pub fn validate(&self) -> std::result::Result<(), String> {
        let vals = [self.fx, self.fy, self.cx, self.cy];
        if vals.iter().any(|v| !v.is_finite()) || self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(format!("invalid intrinsics fx={} fy={} cx={} cy={}", self.fx, self.fy, self.cx, self.cy));
        }
        if self.width == 0 || self.height == 0 {
            return Err("intrinsics have an empty image size".into());
        }
        Ok(())
    }

    /// The camera-frame point seen at pixel (u, v) with depth `z` (metres along the optical axis).
    #[inline]
    pub fn backproject(&self, u: f64, v: f64, z: f64) -> [f32; 3] {
        [((u - self.cx) * z / self.fx) as f32, ((v - self.cy) * z / self.fy) as f32, z as f32]
    }

    /// The pixel (u, v) of a camera-frame point and its depth, or `None` behind the camera.
    #[inline]
    pub fn project(&self, p: [f32; 3]) -> Option<(f64, f64, f64)> {
        let z = p[2] as f64;
        if z <= 1e-9 {
            return None;
        }
        Some((self.fx * p[0] as f64 / z + self.cx, self.fy * p[1] as f64 / z + self.cy, z))
    }

    /// The nearest pixel (column, row) of a projection, when it lies inside the image.
    #[inline]
    pub fn pixel_inside(&self, u: f64, v: f64) -> Option<(u32, u32)> {
        let (c, r) = (u.round(), v.round());
        if c >= 0.0 && r >= 0.0 && c < self.width as f64 && r < self.height as f64 {
            Some((c as u32, r as u32))
        } else {
            None
        }
    }

    /// The same camera for an image resized to `width` x `height`.
    pub fn scaled_to(&self, width: u32, height: u32) -> Intrinsics {
        let sx = width as f64 / self.width as f64;
        let sy = height as f64 / self.height as f64;
        Intrinsics { fx: self.fx * sx, fy: self.fy * sy, cx: (self.cx + 0.5) * sx - 0.5, cy: (self.cy + 0.5) * sy - 0.5, width, height }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn project_inverts_backproject() {
        let k = Intrinsics { fx: 585.0, fy: 580.0, cx: 320.0, cy: 240.0, width: 640, height: 480 };
        let p = k.backproject(100.0, 400.0, 2.5);
        let (u, v, z) = k.project(p).unwrap();
        assert!((u - 100.0).abs() < 1e-4 && (v - 400.0).abs() < 1e-4 && (z - 2.5).abs() < 1e-6);
        assert_eq!(k.pixel_inside(u, v), Some((100, 400)));
        assert_eq!(k.pixel_inside(-0.6, 10.0), None);
        assert!(k.project([0.0, 0.0, -1.0]).is_none());
    }

    #[test]
    fn scaling_keeps_the_optical_centre() {
        let k = Intrinsics { fx: 585.0, fy: 585.0, cx: 319.5, cy: 239.5, width: 640, height: 480 };
        let s = k.scaled_to(192, 144);
        assert!((s.cx - 95.5).abs() < 1e-9 && (s.cy - 71.5).abs() < 1e-9);
        assert!((s.fx - 175.5).abs() < 1e-9);
    }
}
