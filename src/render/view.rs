//! The viewpoint of a picture: an orthographic camera looking along the least-spread principal
//! axis of a scene, framed so that the points of every panel fit.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

/// An orthographic camera: the image's right and up directions and the direction toward the
/// viewer (a right-handed frame), plus the mapping from metres to the pixels of one panel.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    right: Vector3<f64>,
    up: Vector3<f64>,
    toward: Vector3<f64>,
    /// Scene coordinates (along `right`, `up`) at the panel's centre.
    centre: (f64, f64),
    /// Pixels per metre.
    scale: f64,
    width: u32,
    height: u32,
}

/// A point as seen by a [`View`]: pixel column and row (fractional) and depth (metres, larger =
/// farther from the viewer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projected {
    pub x: f64,
    pub y: f64,
    pub depth: f64,
}

fn v3(p: &[f32; 3]) -> Vector3<f64> {
    Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

impl View {
    /// A view of a `width` x `height` panel whose direction comes from `scene` (principal component
    /// analysis: image right along the largest spread, the viewer on the least-spread axis) and
    /// whose framing holds the central 98% of `framed` along each image axis, with a small border.
    ///
    /// The viewer sits on the side the scene's long tail points to (the third moment along the
    /// axis), where objects standing out of floors and walls face, which is where a scanner was.
    /// Of the two remaining choices, image up is the one closer to −y, the up of camera frames.
    pub fn fit(scene: &[[f32; 3]], framed: &[[f32; 3]], width: u32, height: u32) -> View {
        let (right, up, toward) = principal_axes(scene);
        let mut view = View { right, up, toward, centre: (0.0, 0.0), scale: 1.0, width, height };
        let (mut a, mut b): (Vec<f64>, Vec<f64>) = framed.iter().map(|p| (v3(p).dot(&right), v3(p).dot(&up))).unzip();
        let ((a0, a1), (b0, b1)) = (central_range(&mut a), central_range(&mut b));
        view.centre = ((a0 + a1) / 2.0, (b0 + b1) / 2.0);
        let border = 0.92;
        let (ext_a, ext_b) = ((a1 - a0).max(1e-6), (b1 - b0).max(1e-6));
        view.scale = border * (width as f64 / ext_a).min(height as f64 / ext_b);
        view
    }

    /// Where `p` lands in the panel.
    pub fn project(&self, p: &[f32; 3]) -> Projected {
        let v = v3(p);
        Projected {
            x: self.width as f64 / 2.0 + (v.dot(&self.right) - self.centre.0) * self.scale,
            y: self.height as f64 / 2.0 - (v.dot(&self.up) - self.centre.1) * self.scale,
            depth: -v.dot(&self.toward),
        }
    }

    /// Pixels per metre.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// The unit direction from the scene toward the viewer.
    pub fn toward_viewer(&self) -> [f64; 3] {
        [self.toward.x, self.toward.y, self.toward.z]
    }
}

/// (right, up, toward the viewer) from the covariance of `points`; the axes of the input frame
/// when there are too few points to tell.
fn principal_axes(points: &[[f32; 3]]) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    if points.len() < 3 {
        return (Vector3::x(), -Vector3::y(), -Vector3::z());
    }
    let n = points.len() as f64;
    let mean = points.iter().map(v3).sum::<Vector3<f64>>() / n;
    let cov = points.iter().map(|p| (v3(p) - mean) * (v3(p) - mean).transpose()).sum::<Matrix3<f64>>() / n;
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let largest: Vector3<f64> = eig.eigenvectors.column(order[0]).into();
    let mut toward: Vector3<f64> = eig.eigenvectors.column(order[2]).into();
    let skew: f64 = points.iter().map(|p| (v3(p) - mean).dot(&toward).powi(3)).sum();
    if skew < 0.0 {
        toward = -toward;
    }
    toward = toward.normalize();
    let mut up = toward.cross(&largest).normalize();
    if up.y > 0.0 {
        up = -up;
    }
    (up.cross(&toward), up, toward)
}

/// The 1st and 99th percentiles of `values` (the whole range for fewer than 100 values).
fn central_range(values: &mut [f64]) -> (f64, f64) {
    if values.is_empty() {
        return (-1.0, 1.0);
    }
    values.sort_by(f64::total_cmp);
    let k = values.len() / 100;
    (values[k], values[values.len() - 1 - k])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looks_along_the_thin_axis_from_the_tail_side_and_frames_the_points() {
        // A 4 x 2 m floor in x-y (z = 0) with a box standing on it toward +z.
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..20 {
                pts.push([i as f32 * 0.1, j as f32 * 0.1, 0.0]);
            }
        }
        for k in 0..50 {
            pts.push([2.0, 1.0, 0.02 * k as f32]);
        }
        let v = View::fit(&pts, &pts, 400, 300);
        let t = v.toward_viewer();
        assert!(t[2] > 0.99, "{t:?}");
        // Every point inside the panel; the floor's long side across it.
        for p in &pts {
            let q = v.project(p);
            assert!((0.0..400.0).contains(&q.x) && (0.0..300.0).contains(&q.y), "{q:?}");
        }
        let (a, b) = (v.project(&[0.0, 0.0, 0.0]), v.project(&[3.9, 0.0, 0.0]));
        assert!((a.x - b.x).abs() > 300.0, "{a:?} {b:?}");
        // The box top is nearer to the viewer than the floor.
        assert!(v.project(&[2.0, 1.0, 0.98]).depth < v.project(&[2.0, 1.0, 0.0]).depth);
    }
}
