//! What the point encoder takes besides the points: the PointNet++ index tensors and, for
//! point-pair-feature models, the normals; for models with point colours, the colour features.
//! Computed by `network::indices` (`EncoderInputs::new`); defined here so that the graphs need
//! nothing from the network.

use nalgebra::Rotation3;

/// One index tensor: name, shape without the batch axis, row-major data.
pub type IndexTensor = (String, Vec<usize>, Vec<i64>);

/// The point encoder's inputs after `points`: index tensors, and normals and colour features
/// when the model takes them.
#[derive(Debug, Clone)]
pub struct EncoderInputs {
    pub indices: Vec<IndexTensor>,
    pub normals: Option<Vec<[f32; 3]>>,
    /// Per point (r, g, b) / 255 − 0.5 and a has-colour flag; all zeros for a cloud without
    /// colours (see `network::point_colors`).
    pub colors: Option<Vec<[f32; 4]>>,
}

impl EncoderInputs {
    /// The inputs of the same cloud after the rotation `r`: indices and colours kept, normals rotated.
    pub fn rotated(&self, r: &Rotation3<f64>) -> EncoderInputs {
        let normals = self.normals.as_ref().map(|ns| {
            ns.iter()
                .map(|n| {
                    let m = r * nalgebra::Vector3::new(n[0] as f64, n[1] as f64, n[2] as f64);
                    [m.x as f32, m.y as f32, m.z as f32]
                })
                .collect()
        });
        EncoderInputs { indices: self.indices.clone(), normals, colors: self.colors.clone() }
    }
}
