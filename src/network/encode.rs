//! Encoding and fusion: the image encoder on the image, the point encoder on each cloud (with
//! its PointNet++ index tensors), and the fusion of each cloud's point features with the image
//! (whose stage-1 head gives the frustum probabilities).

use crate::model::graphs::{Features, Graphs, ImageFeatures};
use crate::model::inputs::EncoderInputs;
use crate::model::{contract, ModelError};
use crate::network::frustum::frustum_probabilities;
use crate::network::timings::{timed, Timings};

/// One cloud after encoding and fusion, with its stage-1 selection.
pub struct EncodedCloud<'a> {
    pub points: &'a [[f32; 3]],
    pub inputs: EncoderInputs,
    pub fused: Features,
    /// Per point: the probability of being in the image's frustum.
    pub frustum: Vec<f64>,
    /// Indices of the stage-1 points (see `frustum.rs`).
    pub stage1: Vec<usize>,
}

/// The image encoder's maps of the normalised image tensor; `None` for an image-less model, an
/// error when the model needs an image and there is none.
pub fn image_features(graphs: &mut Graphs, image: Option<&[f32]>, tm: &mut Timings) -> Result<Option<ImageFeatures>, ModelError> {
    match image {
        Some(x) => timed(&mut tm.image_encoder, || graphs.image_features(x)),
        None if graphs.manifest.uses_image => {
            Err(ModelError::Run { graph: contract::image_encoder::GRAPH.into(), detail: "this model needs an image".into() })
        }
        None => Ok(None),
    }
}

/// The point encoder, then the fusion with the image: (fused features, frustum probabilities).
pub fn encode_and_fuse(
    graphs: &mut Graphs,
    points: &[[f32; 3]],
    inputs: &EncoderInputs,
    image: Option<&ImageFeatures>,
    tm: &mut Timings,
) -> Result<(Features, Vec<f64>), ModelError> {
    let features = timed(&mut tm.point_encoder, || graphs.encode(points, inputs))?;
    let (fused, logits) = timed(&mut tm.fusion, || graphs.fuse(&features, image))?;
    Ok((fused, frustum_probabilities(&logits)))
}
