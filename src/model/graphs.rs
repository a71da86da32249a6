//! Sessions for a model's graphs and typed calls into them. Tensors cross as plain row-major
//! `Vec`s; shapes follow the manifest (`[1, N, C]` features, `[1, N, 2]` logits).

use std::collections::BTreeMap;
use std::path::Path;

use ort::session::builder::GraphOptimizationLevel;
use ort::session::Session;
use ort::value::{DynValue, Tensor};

use super::contract::{
    self, aligned_overlap as ao, descriptors as de, fusion as fu, image_encoder as ie, overlap as ov, point_encoder as pe,
};
use super::inputs::EncoderInputs;
use super::manifest::{Manifest, ALIGNED_OVERLAP};
use super::runtime::runtime;
use super::ModelError;

/// Per-point features, row-major `n x c`.
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    pub data: Vec<f32>,
    pub n: usize,
    pub c: usize,
}

impl Features {
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.c..(i + 1) * self.c]
    }

    /// The rows at `idx`, in that order.
    pub fn select(&self, idx: &[usize]) -> Features {
        let mut data = Vec::with_capacity(idx.len() * self.c);
        for &i in idx {
            data.extend_from_slice(self.row(i));
        }
        Features { data, n: idx.len(), c: self.c }
    }
}

/// The image encoder's two maps, `[1, C, h, w]` each.
#[derive(Debug, Clone)]
pub struct ImageFeatures {
    pub f2d: Vec<f32>,
    pub f3d_mimic: Vec<f32>,
    pub shape: [usize; 4],
}

/// Outputs of the overlap graph for the stage-1 points of both clouds.
#[derive(Debug, Clone)]
pub struct OverlapOutput {
    pub logits_p: Vec<[f32; 2]>,
    pub logits_q: Vec<[f32; 2]>,
    pub desc_p: Features,
    pub desc_q: Features,
    /// The overlap heads' inputs per point (what the after-registration head reads).
    pub head_p: Features,
    pub head_q: Features,
    /// Each point's most similar descriptor in the other cloud (P's rows into Q's and back).
    pub nearest: NearestDescriptors,
}

/// For each row of P the most similar descriptor row of Q (`p_to_q`) and the other way round
/// (`q_to_p`), as the graphs compute them (ties to the lower index).
#[derive(Debug, Clone, PartialEq)]
pub struct NearestDescriptors {
    pub p_to_q: Vec<usize>,
    pub q_to_p: Vec<usize>,
}

impl NearestDescriptors {
    /// The pairs (P row, Q row) that are each other's most similar, in P's order.
    pub fn mutual(&self) -> Vec<(usize, usize)> {
        self.p_to_q.iter().enumerate().filter(|&(i, &j)| self.q_to_p.get(j) == Some(&i)).map(|(i, &j)| (i, j)).collect()
    }

    fn swapped(self) -> NearestDescriptors {
        NearestDescriptors { p_to_q: self.q_to_p, q_to_p: self.p_to_q }
    }
}

impl OverlapOutput {
    /// The output for the clouds in the other order. The overlap graph treats its two inputs alike
    /// (the same cross fusion both ways, shared heads), so this is what it returns for them swapped.
    pub fn swapped(self) -> OverlapOutput {
        OverlapOutput {
            logits_p: self.logits_q,
            logits_q: self.logits_p,
            desc_p: self.desc_q,
            desc_q: self.desc_p,
            head_p: self.head_q,
            head_q: self.head_p,
            nearest: self.nearest.swapped(),
        }
    }
}

/// A model's loaded graphs.
pub struct Graphs {
    pub manifest: Manifest,
    image: Option<Session>,
    points: Session,
    fusion: Session,
    overlap: Session,
    descriptors: Session,
    aligned_overlap: Option<Session>,
}

/// Opens the graph at `path` and checks its tensor names against the contract `want`.
fn open(path: &Path, threads: usize, want: &contract::GraphTensors) -> Result<Session, ModelError> {
    let rt = runtime()?;
    let gerr = |d: String| ModelError::Graph { path: path.display().to_string(), detail: d };
    let session = Session::builder(&rt.environment)
        .map_err(|e| gerr(e.to_string()))?
        // All of ONNX Runtime's graph optimisations. They once moved three soft-correspondence
        // iterations past 1e-3 deg from PyTorch (tests/parity.rs); with the one iteration of the
        // shipped models every parity test holds, and the graphs run about 8% faster.
        .with_optimization_level(GraphOptimizationLevel::Level3)
        .map_err(|e| gerr(e.to_string()))?
        .with_intra_threads(threads.max(1))
        .map_err(|e| gerr(e.to_string()))?
        // Idle intra-op threads sleep instead of spinning: spinning took the cores from the
        // pipeline's own threads (FPFH, sampling, RANSAC) that run beside the graphs.
        .with_intra_op_spinning(false)
        .map_err(|e| gerr(e.to_string()))?
        // No memory pattern: the graphs' sizes change from call to call (the stage-1 sets), so a
        // planned pattern is rarely reused; without it a pair takes 2% less time and 60 MB less memory.
        .with_memory_pattern(false)
        .map_err(|e| gerr(e.to_string()))?
        // No arena: each session's arena kept its own peak (about 70 MB of the graphs' share of a
        // pair's memory); from malloc the sessions share freed memory (see `keep_freed_memory` in
        // main.rs).
        .with_execution_providers([ort::ep::CPU::default().with_arena_allocator(false).build()])
        .map_err(|e| gerr(e.to_string()))?
        .commit_from_file(path)
        .map_err(|e| gerr(format!("not a loadable ONNX graph ({e})")))?;
    let inputs: Vec<&str> = session.inputs().iter().map(|o| o.name()).collect();
    let outputs: Vec<&str> = session.outputs().iter().map(|o| o.name()).collect();
    want.check(&inputs, &outputs).map_err(gerr)?;
    Ok(session)
}

type Feed = Vec<(String, DynValue)>;

fn f32_tensor(name: &str, shape: Vec<usize>, data: Vec<f32>) -> Result<(String, DynValue), ModelError> {
    let t = Tensor::from_array((shape, data)).map_err(|e| ModelError::Run { graph: name.into(), detail: e.to_string() })?;
    Ok((name.to_string(), t.into_dyn()))
}

fn i64_tensor(name: &str, shape: Vec<usize>, data: Vec<i64>) -> Result<(String, DynValue), ModelError> {
    let t = Tensor::from_array((shape, data)).map_err(|e| ModelError::Run { graph: name.into(), detail: e.to_string() })?;
    Ok((name.to_string(), t.into_dyn()))
}

/// The `[1, n, K]` point-encoder input `name` from one row per point (`what` names a row in
/// the error when the rows are missing or their count is not `n`).
fn per_point_input<const K: usize>(name: &str, what: &str, rows: Option<&[[f32; K]]>, n: usize) -> Result<(String, DynValue), ModelError> {
    let rows = rows.filter(|v| v.len() == n).ok_or_else(|| ModelError::Run {
        graph: pe::GRAPH.into(),
        detail: format!(
            "this model needs one {what} per point ({n} points, {}); build the inputs with EncoderInputs::new",
            rows.map_or("none given".into(), |r| format!("{} given", r.len()))
        ),
    })?;
    f32_tensor(name, vec![1, n, K], rows.iter().flatten().copied().collect())
}

/// Runs `session` and returns the named f32 outputs as (shape, data).
/// One output tensor: shape and row-major data.
type Output = (Vec<usize>, Vec<f32>);

/// Per-point 2-class logits of P and of Q.
pub type LogitPair = (Vec<[f32; 2]>, Vec<[f32; 2]>);

fn run(session: &mut Session, graph: &str, feed: Feed, outputs: &[&str]) -> Result<Vec<Output>, ModelError> {
    Ok(run_with_indices(session, graph, feed, outputs, &[])?.0)
}

/// `run`, also reading the int64 outputs named in `indices` (as `usize`, which they must fit).
fn run_with_indices(
    session: &mut Session,
    graph: &str,
    feed: Feed,
    outputs: &[&str],
    indices: &[&str],
) -> Result<(Vec<Output>, Vec<Vec<usize>>), ModelError> {
    let rerr = |d: String| ModelError::Run { graph: graph.into(), detail: d };
    let out = session.run(feed).map_err(|e| rerr(e.to_string()))?;
    let get = |name: &str| out.get(name).ok_or_else(|| rerr(format!("no output '{name}'")));
    let floats = outputs
        .iter()
        .map(|name| {
            let (shape, data) = get(name)?.try_extract_tensor::<f32>().map_err(|e| rerr(e.to_string()))?;
            Ok((shape.iter().map(|&d| d as usize).collect(), data.to_vec()))
        })
        .collect::<Result<Vec<Output>, ModelError>>()?;
    let ints = indices
        .iter()
        .map(|name| {
            let (_, data) = get(name)?.try_extract_tensor::<i64>().map_err(|e| rerr(e.to_string()))?;
            data.iter().map(|&i| usize::try_from(i).map_err(|_| rerr(format!("output '{name}' holds the index {i}")))).collect()
        })
        .collect::<Result<Vec<Vec<usize>>, ModelError>>()?;
    Ok((floats, ints))
}

fn nearest_pair(mut two: Vec<Vec<usize>>) -> NearestDescriptors {
    let q_to_p = two.pop().expect("two index outputs");
    NearestDescriptors { p_to_q: two.pop().expect("two index outputs"), q_to_p }
}

/// The `[1, n, c]` output as per-point rows.
fn per_point((shape, data): Output) -> Features {
    Features { data, n: shape[1], c: shape[2] }
}

/// The feed of a graph over both clouds' fused features (the overlap and descriptors graphs).
fn pair_feed(fused_p: &Features, fused_q: &Features) -> Result<Feed, ModelError> {
    Ok(vec![
        f32_tensor(ov::FUSED_P, vec![1, fused_p.n, fused_p.c], fused_p.data.clone())?,
        f32_tensor(ov::FUSED_Q, vec![1, fused_q.n, fused_q.c], fused_q.data.clone())?,
    ])
}

fn logits(data: &[f32]) -> Vec<[f32; 2]> {
    data.chunks_exact(2).map(|c| [c[0], c[1]]).collect()
}

impl Graphs {
    /// Reads the manifest in `dir` and opens its graphs with `threads` intra-op threads each.
    pub fn load(dir: &Path, threads: usize) -> Result<Graphs, ModelError> {
        let manifest = Manifest::read(dir)?;
        // The sessions are built at once, one thread each (building is most of a model's load
        // time); the first error in the contract's order is reported.
        let wanted = contract::graphs(&manifest.shape());
        let opened: Vec<Result<Session, ModelError>> = std::thread::scope(|s| {
            let handles: Vec<_> = wanted
                .iter()
                .map(|want| {
                    let path = manifest.graph_path(want.graph).expect("checked by Manifest::read");
                    s.spawn(move || open(&path, threads, want))
                })
                .collect();
            handles.into_iter().map(|h| h.join().expect("opening a graph does not panic")).collect()
        });
        let mut sessions: BTreeMap<&str, Session> = BTreeMap::new();
        for (want, session) in wanted.iter().zip(opened) {
            sessions.insert(want.graph, session?);
        }
        let mut take = |g: &str| sessions.remove(g);
        Ok(Graphs {
            image: take(ie::GRAPH),
            points: take(pe::GRAPH).expect("every model has a point encoder"),
            fusion: take(fu::GRAPH).expect("every model has a fusion graph"),
            overlap: take(ov::GRAPH).expect("every model has an overlap graph"),
            descriptors: take(de::GRAPH).expect("every model has a descriptors graph"),
            aligned_overlap: take(ALIGNED_OVERLAP),
            manifest,
        })
    }

    /// `image`: the normalised `[1, 3, H, W]` tensor. `None` for an image-less model.
    pub fn image_features(&mut self, image: &[f32]) -> Result<Option<ImageFeatures>, ModelError> {
        let Some(session) = self.image.as_mut() else { return Ok(None) };
        let spec = self.manifest.image.as_ref().expect("checked");
        let (h, w) = (spec.height as usize, spec.width as usize);
        let feed = vec![f32_tensor(ie::IMAGE, vec![1, 3, h, w], image.to_vec())?];
        let mut out = run(session, ie::GRAPH, feed, &[ie::F2D, ie::F3D_MIMIC])?;
        let (shape, f3d) = out.pop().unwrap();
        let (_, f2d) = out.pop().unwrap();
        let shape = [shape[0], shape[1], shape[2], shape[3]];
        Ok(Some(ImageFeatures { f2d, f3d_mimic: f3d, shape }))
    }

    /// Per-point features of `points` with their index tensors (name, shape, data) and, for a
    /// model that takes them, normals and colour features.
    pub fn encode(&mut self, points: &[[f32; 3]], inputs: &EncoderInputs) -> Result<Features, ModelError> {
        let n = points.len();
        let mut feed = vec![f32_tensor(pe::POINTS, vec![1, n, 3], points.iter().flatten().copied().collect())?];
        if self.manifest.points.normal_k > 0 {
            feed.push(per_point_input(pe::NORMALS, "normal", inputs.normals.as_deref(), n)?);
        }
        if self.manifest.points.point_colors {
            // A cloud without colours has all-zero features, so only inputs built without this
            // model's rules get here without them.
            feed.push(per_point_input(pe::COLORS, "colour feature", inputs.colors.as_deref(), n)?);
        }
        for (name, shape, data) in &inputs.indices {
            let mut s = vec![1];
            s.extend_from_slice(shape);
            feed.push(i64_tensor(name, s, data.clone())?);
        }
        let (shape, data) = run(&mut self.points, pe::GRAPH, feed, &[pe::FEATURES])?.pop().unwrap();
        Ok(Features { data, n, c: shape[2] })
    }

    /// Image fusion and the stage-1 (frustum) head: (fused features, frustum logits).
    pub fn fuse(&mut self, features: &Features, image: Option<&ImageFeatures>) -> Result<(Features, Vec<[f32; 2]>), ModelError> {
        let mut feed = vec![f32_tensor(fu::POINT_FEATURES, vec![1, features.n, features.c], features.data.clone())?];
        if self.manifest.uses_image {
            let img = image.ok_or_else(|| ModelError::Run { graph: fu::GRAPH.into(), detail: "model needs an image".into() })?;
            feed.push(f32_tensor(fu::F2D, img.shape.to_vec(), img.f2d.clone())?);
            feed.push(f32_tensor(fu::F3D_MIMIC, img.shape.to_vec(), img.f3d_mimic.clone())?);
        }
        let mut out = run(&mut self.fusion, fu::GRAPH, feed, &[fu::FUSED, fu::FRUSTUM_LOGITS])?;
        let (_, l) = out.pop().unwrap();
        let (shape, f) = out.pop().unwrap();
        Ok((Features { data: f, n: features.n, c: shape[2] }, logits(&l)))
    }

    /// The second fusion (P with Q) and the stage-2 head on the stage-1 points of both clouds.
    pub fn overlap(&mut self, fused_p: &Features, fused_q: &Features) -> Result<OverlapOutput, ModelError> {
        let feed = pair_feed(fused_p, fused_q)?;
        let names = [ov::LOGITS_P, ov::LOGITS_Q, ov::DESC_P, ov::DESC_Q, ov::HEAD_P, ov::HEAD_Q];
        let (out, nearest) = run_with_indices(&mut self.overlap, ov::GRAPH, feed, &names, &[ov::NEAREST_P, ov::NEAREST_Q])?;
        let mut out = out.into_iter();
        let mut next = || out.next().expect("one output per name");
        let (lp, lq) = (logits(&next().1), logits(&next().1));
        let (desc_p, desc_q) = (per_point(next()), per_point(next()));
        let (head_p, head_q) = (per_point(next()), per_point(next()));
        Ok(OverlapOutput { logits_p: lp, logits_q: lq, desc_p, desc_q, head_p, head_q, nearest: nearest_pair(nearest) })
    }

    /// The overlap graph's nearest descriptors alone: its cross fusion and descriptors, without
    /// the heads (what the further match samples need).
    pub fn nearest_descriptors(&mut self, fused_p: &Features, fused_q: &Features) -> Result<NearestDescriptors, ModelError> {
        let feed = pair_feed(fused_p, fused_q)?;
        let (_, nearest) = run_with_indices(&mut self.descriptors, de::GRAPH, feed, &[], &[de::NEAREST_P, de::NEAREST_Q])?;
        Ok(nearest_pair(nearest))
    }

    /// Whether the model has the after-registration overlap head.
    pub fn has_aligned_overlap(&self) -> bool {
        self.aligned_overlap.is_some()
    }

    /// The after-registration overlap head on all network points of both clouds: `head_*` are the
    /// overlap graph's head inputs for them, `near_*` each point's distance to the other cloud
    /// under the estimate. `None` for models without it.
    pub fn aligned_overlap(
        &mut self,
        head_p: &Features,
        head_q: &Features,
        near_p: &[f32],
        near_q: &[f32],
    ) -> Result<Option<LogitPair>, ModelError> {
        let Some(session) = self.aligned_overlap.as_mut() else { return Ok(None) };
        let feed = vec![
            f32_tensor(ao::HEAD_P, vec![1, head_p.n, head_p.c], head_p.data.clone())?,
            f32_tensor(ao::HEAD_Q, vec![1, head_q.n, head_q.c], head_q.data.clone())?,
            f32_tensor(ao::NEAR_P, vec![1, near_p.len(), 1], near_p.to_vec())?,
            f32_tensor(ao::NEAR_Q, vec![1, near_q.len(), 1], near_q.to_vec())?,
        ];
        let mut out = run(session, ao::GRAPH, feed, &[ao::LOGITS_P, ao::LOGITS_Q])?;
        let (_, lq) = out.pop().unwrap();
        let (_, lp) = out.pop().unwrap();
        Ok(Some((logits(&lp), logits(&lq))))
    }
}
