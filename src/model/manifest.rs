//! `models/<name>/manifest.json`: the graphs, their tensors, the image and point sizes, the
//! index rules' parameters and the inference constants, written by `python -m imlove.export`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use sha2::{Digest, Sha256};

use super::contract::{self, ModelShape};
use super::ModelError;

/// The manifest format this binary reads.
pub const FORMAT: &str = "imlove-model";
pub const SUPPORTED_VERSION: u32 = 2;

#[derive(Debug, Clone, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    pub model: String,
    pub uses_image: bool,
    pub graphs: BTreeMap<String, GraphSpec>,
    pub image: Option<ImageSpec>,
    pub points: PointSpec,
    pub inference: InferenceSpec,
    #[serde(default)]
    pub training: Option<serde_json::Value>,
    /// The folder the manifest was read from.
    #[serde(skip)]
    pub dir: PathBuf,
}

#[derive(Debug, Clone, Deserialize)]
pub struct GraphSpec {
    pub file: String,
    pub sha256: Option<String>,
    pub inputs: Vec<TensorSpec>,
    pub outputs: Vec<TensorSpec>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct TensorSpec {
    pub name: String,
    pub dtype: String,
    pub shape: Vec<serde_json::Value>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct ImageSpec {
    pub width: u32,
    pub height: u32,
    pub mean: [f32; 3],
    pub std: [f32; 3],
}

#[derive(Debug, Clone, Deserialize)]
pub struct PointSpec {
    pub num_points: usize,
    pub channels: usize,
    pub level_ratios: Vec<usize>,
    pub knn: Vec<usize>,
    pub interp_k: usize,
    /// What the PointNet++ groups see: "xyz" (offsets) or "ppf" (point-pair features, with normals).
    #[serde(default = "xyz")]
    pub point_input: String,
    /// Neighbours per normal; 0 = the encoder takes no normals.
    #[serde(default)]
    pub normal_k: usize,
    /// Whether the encoder takes the points' colours (`colors`, see `network::point_colors`);
    /// manifests written before the key existed are of models without them.
    #[serde(default)]
    pub point_colors: bool,
}

fn xyz() -> String {
    "xyz".into()
}

#[derive(Debug, Clone, Deserialize)]
pub struct StageSpec {
    pub threshold: f64,
    pub min_points: usize,
}

#[derive(Debug, Clone, Deserialize)]
pub struct InferenceSpec {
    pub stage1: StageSpec,
    pub stage2: StageSpec,
    pub temperature: f64,
    pub iterations: usize,
}

/// The after-registration overlap head's graph (its rule: `inference.aligned_overlap`); a model
/// has the head when `graphs` lists it.
pub const ALIGNED_OVERLAP: &str = contract::aligned_overlap::GRAPH;

impl Manifest {
    /// Reads and checks `dir/manifest.json`: format and version, the graphs listed and present,
    /// their checksums, and sizes that fit together.
    pub fn read(dir: &Path) -> Result<Manifest, ModelError> {
        if !dir.is_dir() {
            return Err(ModelError::ModelMissing(dir.display().to_string()));
        }
        let path = dir.join("manifest.json");
        let err = |detail: String| ModelError::Manifest { path: path.display().to_string(), detail };
        let text = std::fs::read_to_string(&path).map_err(|e| err(format!("cannot read ({e})")))?;
        let head: serde_json::Value = serde_json::from_str(&text).map_err(|e| err(format!("not JSON ({e})")))?;
        let version = head.get("version").and_then(|v| v.as_u64());
        if head.get("format").and_then(|v| v.as_str()) != Some(FORMAT) {
            return Err(err(format!("not an {FORMAT} manifest")));
        }
        if version != Some(SUPPORTED_VERSION as u64) {
            return Err(err(format!(
                "manifest version {} is not the {SUPPORTED_VERSION} this imlove {} reads: re-export the model with this \
                 version's python package, or use the matching imlove release",
                version.map_or("?".into(), |v| v.to_string()),
                env!("CARGO_PKG_VERSION")
            )));
        }
        let mut m: Manifest = serde_json::from_value(head).map_err(|e| err(format!("missing or malformed field ({e})")))?;
        m.dir = dir.to_path_buf();
        if m.uses_image && m.image.is_none() {
            return Err(err("uses_image is true but there is no 'image' section".into()));
        }
        let needed: Vec<&str> = contract::graphs(&m.shape()).iter().map(|g| g.graph).collect();
        for g in needed {
            let spec = m.graphs.get(g).ok_or_else(|| err(format!("graph '{g}' is not listed")))?;
            let file = dir.join(&spec.file);
            let bytes = std::fs::read(&file)
                .map_err(|e| ModelError::Graph { path: file.display().to_string(), detail: format!("cannot read ({e})") })?;
            if let Some(want) = &spec.sha256 {
                let got = format!("{:x}", Sha256::digest(&bytes));
                if &got != want {
                    return Err(ModelError::Graph {
                        path: file.display().to_string(),
                        detail: "checksum differs from the manifest (corrupt or replaced file)".into(),
                    });
                }
            }
        }
        let p = &m.points;
        if p.level_ratios.is_empty() || p.level_ratios.len() != p.knn.len() || p.num_points < 16 || p.interp_k == 0 {
            return Err(err("points: level_ratios and knn must be non-empty and of equal length, num_points >= 16".into()));
        }
        let has_normals = m
            .graphs
            .get(contract::point_encoder::GRAPH)
            .is_some_and(|g| g.inputs.iter().any(|i| i.name == contract::point_encoder::NORMALS));
        if !matches!(p.point_input.as_str(), "xyz" | "ppf")
            || (p.point_input == "ppf") != (p.normal_k > 0)
            || has_normals != (p.normal_k > 0)
        {
            return Err(err(format!(
                "points: point_input '{}' with normal_k {} and a point encoder {} normals do not fit together",
                p.point_input,
                p.normal_k,
                if has_normals { "taking" } else { "without" }
            )));
        }
        let has_colors = m
            .graphs
            .get(contract::point_encoder::GRAPH)
            .is_some_and(|g| g.inputs.iter().any(|i| i.name == contract::point_encoder::COLORS));
        if has_colors != p.point_colors {
            return Err(err(format!(
                "points: point_colors is {} but the point encoder {} colours (re-export the model with this version's python \
                 package)",
                p.point_colors,
                if has_colors { "takes" } else { "does not take" }
            )));
        }
        if m.inference.iterations == 0 || m.inference.temperature.is_nan() || m.inference.temperature <= 0.0 {
            return Err(err("inference: iterations must be >= 1 and temperature > 0".into()));
        }
        // The listed tensors against the contract the graphs are fed and read by.
        for want in contract::graphs(&m.shape()) {
            let spec = &m.graphs[want.graph];
            let inputs: Vec<&str> = spec.inputs.iter().map(|x| x.name.as_str()).collect();
            let outputs: Vec<&str> = spec.outputs.iter().map(|x| x.name.as_str()).collect();
            want.check(&inputs, &outputs).map_err(err)?;
        }
        Ok(m)
    }

    pub fn graph_path(&self, name: &str) -> Option<PathBuf> {
        self.graphs.get(name).map(|g| self.dir.join(&g.file))
    }

    /// Index tensor names in the point encoder's input order (after `points`).
    pub fn index_names(&self) -> Vec<String> {
        contract::point_encoder::index_names(self.points.level_ratios.len())
    }

    /// What this model's settings ask of its graphs (see [`contract::graphs`]).
    pub fn shape(&self) -> ModelShape {
        ModelShape {
            uses_image: self.uses_image,
            normals: self.points.normal_k > 0,
            colors: self.points.point_colors,
            levels: self.points.level_ratios.len(),
            aligned_overlap: self.graphs.contains_key(ALIGNED_OVERLAP),
        }
    }
}
