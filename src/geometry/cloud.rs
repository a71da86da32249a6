//! The point cloud type: positions (metres, f32) with optional 8-bit colours.

/// A point cloud. `colors`, when present, has one entry per point.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    pub points: Vec<[f32; 3]>,
    pub colors: Option<Vec<[u8; 3]>>,
}

impl PointCloud {
    pub fn new(points: Vec<[f32; 3]>) -> Self {
        PointCloud { points, colors: None }
    }

    pub fn with_colors(points: Vec<[f32; 3]>, colors: Vec<[u8; 3]>) -> Self {
        debug_assert_eq!(points.len(), colors.len());
        PointCloud { points, colors: Some(colors) }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Drops points with a NaN or infinite coordinate (and their colours); returns how many went.
    pub fn retain_finite(&mut self) -> usize {
        let keep: Vec<bool> = self.points.iter().map(|p| p.iter().all(|c| c.is_finite())).collect();
        let dropped = keep.iter().filter(|k| !**k).count();
        if dropped > 0 {
            let mut it = keep.iter();
            self.points.retain(|_| *it.next().unwrap());
            if let Some(colors) = &mut self.colors {
                let mut it = keep.iter();
                colors.retain(|_| *it.next().unwrap());
            }
        }
        dropped
    }

    /// The points at `indices`, in that order (colours follow).
    pub fn select(&self, indices: &[usize]) -> PointCloud {
        PointCloud {
            points: indices.iter().map(|&i| self.points[i]).collect(),
            colors: self.colors.as_ref().map(|c| indices.iter().map(|&i| c[i]).collect()),
        }
    }
}

/// A corner of a room for tests: floor and two walls meeting at the origin, each `n` x `n`
/// points `step` metres apart.
#[cfg(test)]
pub fn room_corner(n: usize, step: f32) -> PointCloud {
    let mut pts = Vec::with_capacity(3 * n * n);
    for i in 0..n {
        for j in 0..n {
            let (a, b) = (i as f32 * step, j as f32 * step);
            pts.extend([[a, b, 0.0], [a, 0.0, b], [0.0, a, b]]);
        }
    }
    PointCloud::new(pts)
}
