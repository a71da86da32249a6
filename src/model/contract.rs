//! The model contract: every graph's name and its input and output tensor names, as
//! `python -m imlove.export` writes them. The graphs are fed and read only through these names,
//! and a model is checked against them when it loads (its manifest's listing and each opened
//! graph), so a renamed tensor is a load error that names it, not a failure halfway through a run.

/// The image encoder: the normalised image to two feature maps.
pub mod image_encoder {
    pub const GRAPH: &str = "image_encoder";
    pub const IMAGE: &str = "image";
    pub const F2D: &str = "f2d";
    pub const F3D_MIMIC: &str = "f3d_mimic";
}

/// The point encoder: points (normals for point-pair-feature models, colours for models that
/// take them) and the PointNet++ index tensors to per-point features.
pub mod point_encoder {
    pub const GRAPH: &str = "point_encoder";
    pub const POINTS: &str = "points";
    pub const NORMALS: &str = "normals";
    /// `[1, N, 4]`: (r, g, b) / 255 − 0.5 and a has-colour flag per point (models with point colours).
    pub const COLORS: &str = "colors";
    pub const FEATURES: &str = "features";

    /// Farthest point sampling of level `l` (1-based).
    pub fn fps(l: usize) -> String {
        format!("fps{l}")
    }

    /// Grouping (k nearest of level l-1 around each level-l point).
    pub fn group(l: usize) -> String {
        format!("group{l}")
    }

    /// Interpolation (3 nearest level-l points of each level l-1 point).
    pub fn interp(l: usize) -> String {
        format!("interp{l}")
    }

    /// The index tensors' names in input order for `levels` levels: fps1, group1, ...,
    /// interp1, ...
    pub fn index_names(levels: usize) -> Vec<String> {
        let mut names = Vec::new();
        for l in 1..=levels {
            names.push(fps(l));
            names.push(group(l));
        }
        names.extend((1..=levels).map(interp));
        names
    }
}

/// The fusion with the image and the stage-1 (frustum) head.
pub mod fusion {
    pub const GRAPH: &str = "fusion";
    pub const POINT_FEATURES: &str = "point_features";
    /// The image encoder's maps (models that use the image).
    pub const F2D: &str = super::image_encoder::F2D;
    pub const F3D_MIMIC: &str = super::image_encoder::F3D_MIMIC;
    pub const FUSED: &str = "fused";
    pub const FRUSTUM_LOGITS: &str = "frustum_logits";
}

/// The second fusion (P with Q), the stage-2 (overlap) head and the descriptors.
pub mod overlap {
    pub const GRAPH: &str = "overlap";
    pub const FUSED_P: &str = "fused_p";
    pub const FUSED_Q: &str = "fused_q";
    pub const LOGITS_P: &str = "overlap_logits_p";
    pub const LOGITS_Q: &str = "overlap_logits_q";
    pub const DESC_P: &str = "desc_p";
    pub const DESC_Q: &str = "desc_q";
    /// The overlap heads' inputs per point (the cross-fused features and the match evidence),
    /// which the after-registration head reuses.
    pub const HEAD_P: &str = "head_p";
    pub const HEAD_Q: &str = "head_q";
    /// `[1, N]` int64: each point's most similar descriptor in the other cloud (ties to the lower
    /// index), the candidates of the mutual matches.
    pub const NEAREST_P: &str = "nearest_p";
    pub const NEAREST_Q: &str = "nearest_q";
}

/// The overlap graph's descriptors alone (the further match samples need nothing else).
pub mod descriptors {
    pub const GRAPH: &str = "descriptors";
    pub const FUSED_P: &str = super::overlap::FUSED_P;
    pub const FUSED_Q: &str = super::overlap::FUSED_Q;
    pub const DESC_P: &str = super::overlap::DESC_P;
    pub const DESC_Q: &str = super::overlap::DESC_Q;
    pub const NEAREST_P: &str = super::overlap::NEAREST_P;
    pub const NEAREST_Q: &str = super::overlap::NEAREST_Q;
}

/// The after-registration overlap head (optional: a model has it when its manifest lists it).
pub mod aligned_overlap {
    pub const GRAPH: &str = "aligned_overlap";
    pub const HEAD_P: &str = super::overlap::HEAD_P;
    pub const HEAD_Q: &str = super::overlap::HEAD_Q;
    pub const NEAR_P: &str = "near_p";
    pub const NEAR_Q: &str = "near_q";
    pub const LOGITS_P: &str = "aligned_logits_p";
    pub const LOGITS_Q: &str = "aligned_logits_q";
}

/// What the model's settings ask of its graphs.
#[derive(Debug, Clone, Copy)]
pub struct ModelShape {
    pub uses_image: bool,
    pub normals: bool,
    /// The point encoder takes per-point colours.
    pub colors: bool,
    pub levels: usize,
    pub aligned_overlap: bool,
}

/// One graph's tensors: every input it is fed and every output read from it.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphTensors {
    pub graph: &'static str,
    pub inputs: Vec<String>,
    pub outputs: Vec<&'static str>,
}

/// The graphs a model of this shape has, with their tensors.
pub fn graphs(shape: &ModelShape) -> Vec<GraphTensors> {
    let owned = |names: &[&str]| names.iter().map(|s| s.to_string()).collect::<Vec<String>>();
    let mut out = Vec::new();
    if shape.uses_image {
        out.push(GraphTensors {
            graph: image_encoder::GRAPH,
            inputs: owned(&[image_encoder::IMAGE]),
            outputs: vec![image_encoder::F2D, image_encoder::F3D_MIMIC],
        });
    }
    let mut points = owned(&[point_encoder::POINTS]);
    if shape.normals {
        points.push(point_encoder::NORMALS.into());
    }
    if shape.colors {
        points.push(point_encoder::COLORS.into());
    }
    points.extend(point_encoder::index_names(shape.levels));
    out.push(GraphTensors { graph: point_encoder::GRAPH, inputs: points, outputs: vec![point_encoder::FEATURES] });
    let mut fusion_in = owned(&[fusion::POINT_FEATURES]);
    if shape.uses_image {
        fusion_in.extend(owned(&[fusion::F2D, fusion::F3D_MIMIC]));
    }
    out.push(GraphTensors { graph: fusion::GRAPH, inputs: fusion_in, outputs: vec![fusion::FUSED, fusion::FRUSTUM_LOGITS] });
    out.push(GraphTensors {
        graph: overlap::GRAPH,
        inputs: owned(&[overlap::FUSED_P, overlap::FUSED_Q]),
        outputs: vec![
            overlap::LOGITS_P,
            overlap::LOGITS_Q,
            overlap::DESC_P,
            overlap::DESC_Q,
            overlap::HEAD_P,
            overlap::HEAD_Q,
            overlap::NEAREST_P,
            overlap::NEAREST_Q,
        ],
    });
    out.push(GraphTensors {
        graph: descriptors::GRAPH,
        inputs: owned(&[descriptors::FUSED_P, descriptors::FUSED_Q]),
        outputs: vec![descriptors::NEAREST_P, descriptors::NEAREST_Q],
    });
    if shape.aligned_overlap {
        out.push(GraphTensors {
            graph: aligned_overlap::GRAPH,
            inputs: owned(&[aligned_overlap::HEAD_P, aligned_overlap::HEAD_Q, aligned_overlap::NEAR_P, aligned_overlap::NEAR_Q]),
            outputs: vec![aligned_overlap::LOGITS_P, aligned_overlap::LOGITS_Q],
        });
    }
    out
}

impl GraphTensors {
    /// Checks a graph's tensor names (from the manifest or the opened graph): the inputs exactly
    /// those fed, every output read among the outputs. The error names what differs.
    pub fn check(&self, inputs: &[&str], outputs: &[&str]) -> Result<(), String> {
        let missing: Vec<&str> = self.inputs.iter().map(String::as_str).filter(|n| !inputs.contains(n)).collect();
        let extra: Vec<&str> = inputs.iter().copied().filter(|n| !self.inputs.iter().any(|m| m == n)).collect();
        let missing_out: Vec<&str> = self.outputs.iter().copied().filter(|n| !outputs.contains(n)).collect();
        let mut problems = Vec::new();
        if !missing.is_empty() {
            problems.push(format!("no input {}", quoted(&missing)));
        }
        if !extra.is_empty() {
            problems.push(format!("unexpected input {}", quoted(&extra)));
        }
        if !missing_out.is_empty() {
            problems.push(format!("no output {}", quoted(&missing_out)));
        }
        if problems.is_empty() {
            Ok(())
        } else {
            Err(format!(
                "graph '{}' does not match this imlove's model contract: {} (re-export the model with this version's python \
                 package)",
                self.graph,
                problems.join(", ")
            ))
        }
    }
}

fn quoted(names: &[&str]) -> String {
    names.iter().map(|n| format!("'{n}'")).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_renamed_tensor_is_named_in_the_error() {
        let shape = ModelShape { uses_image: true, normals: true, colors: false, levels: 3, aligned_overlap: false };
        let all = graphs(&shape);
        assert_eq!(all.iter().map(|g| g.graph).collect::<Vec<_>>(), ["image_encoder", "point_encoder", "fusion", "overlap", "descriptors"]);
        let ov = all.iter().find(|g| g.graph == overlap::GRAPH).unwrap();
        let outs = ["overlap_logits_p", "overlap_logits_q", "desc_p", "desc_q", "head_p", "head_q", "nearest_p", "nearest_q"];
        assert_eq!(ov.check(&["fused_p", "fused_q"], &outs), Ok(()));
        let err = ov
            .check(
                &["fused_p", "fused_b"],
                &["overlap_logits_p", "overlap_logits_q", "desc_p", "descriptors_q", "head_p", "head_q", "nearest_p", "nearest_q"],
            )
            .unwrap_err();
        assert!(
            err.contains("no input 'fused_q'") && err.contains("unexpected input 'fused_b'") && err.contains("no output 'desc_q'"),
            "{err}"
        );
        let pe = all.iter().find(|g| g.graph == point_encoder::GRAPH).unwrap();
        assert_eq!(pe.inputs[..4], ["points", "normals", "fps1", "group1"]);
        assert_eq!(pe.inputs.last().unwrap(), "interp3");
    }

    #[test]
    fn a_colour_model_takes_colors_after_the_normals() {
        // The order of `imlove.indices.encoder_input_names`: points, normals, colors, indices.
        let shape = ModelShape { uses_image: false, normals: true, colors: true, levels: 2, aligned_overlap: true };
        let all = graphs(&shape);
        let pe = all.iter().find(|g| g.graph == point_encoder::GRAPH).unwrap();
        assert_eq!(pe.inputs, ["points", "normals", "colors", "fps1", "group1", "fps2", "group2", "interp1", "interp2"]);
        let without: Vec<&str> = pe.inputs.iter().map(String::as_str).filter(|n| *n != "colors").collect();
        assert!(pe.check(&without, &["features"]).unwrap_err().contains("no input 'colors'"));
    }
}
