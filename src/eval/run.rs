//! Registering a dataset's pairs with one method, given a resolved [`EvalPlan`]: each pair's
//! estimate, its errors against the ground truth and what the network says about it (estimated
//! overlap, confidence, overlap masks), as a [`PairRecord`]. Several workers, each with its own
//! copy of the model, take the next pair as they finish one.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::data::labels::ratio;
use crate::eval::datasets::{cut_to_true_frustum, reduce_overlap, sample_overlap_labels, Dataset, ImageSource};
use crate::eval::metrics::{pair_errors, MaskCounts};
use crate::eval::records::{CandidateRecord, PairRecord, PhotoRecord, SensorRecord};
use crate::geometry::se3::{isotropic_errors, random_rigid, rigid_from_matrix, view_axis_angle_deg, RigidExt};
use crate::geometry::units::{scaled, Unit};
use crate::geometry::Rigid;
use crate::model::{Graphs, ModelError};
use crate::pipeline::estimate::Candidate;
use crate::pipeline::inputs::usable_cloud;
use crate::pipeline::picture::{picture_of, picture_path, save_picture};
use crate::pipeline::units::{resolve_units, UnitChoice};
use crate::pipeline::{register_pair, PipelineOptions};
use crate::rng::Rng;

/// What can stop an evaluation before its pairs run (a pair's own failure is recorded instead).
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Data(#[from] crate::Error),
}

/// The method every pair is estimated with.
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    /// The network of the model folder, with this many ONNX Runtime threads per worker.
    Imlove { model: PathBuf, threads: usize },
    /// T = identity: the floor every method must beat.
    Identity,
    /// Estimates made elsewhere: a JSONL file of `{"name", "T", "seconds"}` lines.
    Estimates(PathBuf),
}

/// Everything an evaluation run needs, resolved from the command line.
#[derive(Debug, Clone)]
pub struct EvalPlan {
    pub method: Method,
    pub options: PipelineOptions,
    /// The image each pair is registered with (the image ablation).
    pub image: ImageSource,
    /// Remove random overlap points until P and Q have this overlap ratio.
    pub overlap_target: Option<f64>,
    /// One picture per registered pair, into this folder.
    pub render_dir: Option<PathBuf>,
    /// Pairs registered at once (the methods without a model take one at a time).
    pub jobs: usize,
    /// The clouds' unit; registration and errors are in metres whatever it is.
    pub units: UnitChoice,
    /// Move each P by a random rigid motion (any rotation, up to 1 m on each axis) seeded by this
    /// and the pair's index, the ground truth following it: clouds not in their sensor's frame.
    pub move_seed: Option<u64>,
    /// Cut P and Q to the points the ground truth puts in the image's frustum before registering
    /// (the oracle of where the photo looks; the recorded overlap stays the uncut pair's).
    pub oracle_frustum: bool,
    /// Register the clouds without their colours, as from a scanner that writes none.
    pub drop_colours: bool,
}

/// The largest translation (metres, per axis) of `--move`.
const MOVE_TRANSLATION: f64 = 1.0;

/// One worker: the method with its model loaded, or the estimates read.
pub struct MethodRun {
    graphs: Option<Graphs>,
    estimates: Option<HashMap<String, (Rigid, f64)>>,
}

/// A pair's estimate and what the network says about it (estimated overlap, confidence).
struct PairOutcome {
    estimate: Rigid,
    gt: Rigid,
    network: Option<(f64, f64)>,
}

impl MethodRun {
    /// The plan's method, its model loaded.
    pub fn new(plan: &EvalPlan) -> Result<MethodRun, EvalError> {
        Ok(match &plan.method {
            Method::Imlove { model, threads } => MethodRun { graphs: Some(Graphs::load(model, *threads)?), estimates: None },
            Method::Identity => MethodRun { graphs: None, estimates: None },
            Method::Estimates(file) => MethodRun { graphs: None, estimates: Some(read_estimates(file)?) },
        })
    }

    /// The loaded model, for methods with one.
    pub fn graphs(&self) -> Option<&Graphs> {
        self.graphs.as_ref()
    }

    /// The record of pair `i`: its estimate and errors, or why it failed.
    fn pair(&mut self, plan: &EvalPlan, dataset: &Dataset, i: usize, label: &str) -> PairRecord {
        let name = dataset.name(i).to_string();
        let t0 = Instant::now();
        let mut rec = PairRecord {
            name,
            method: label.to_string(),
            transform: None,
            errors: None,
            error: None,
            seconds: 0.0,
            overlap: None,
            photo_sees: None,
            estimated_overlap: None,
            confidence: None,
            calibrated: false,
            overlap_masks: None,
            candidates: None,
            photo: None,
            sensors: None,
            redraw: None,
            first_pass_stopped: None,
        };
        let mut extra_seconds = None;
        let outcome = self.estimate(plan, dataset, i, &mut rec, &mut extra_seconds);
        rec.seconds = extra_seconds.unwrap_or_else(|| t0.elapsed().as_secs_f64());
        match outcome {
            Ok(PairOutcome { estimate, gt, network }) => {
                rec.transform = Some(estimate.to_rows());
                rec.errors = Some(pair_errors(&estimate, &gt));
                if let Some((o, c)) = network {
                    rec.estimated_overlap = Some(o);
                    rec.confidence = Some(c);
                }
            }
            Err(e) => rec.error = Some(crate::error::one_line(e)),
        }
        rec
    }

    fn estimate(
        &mut self,
        plan: &EvalPlan,
        dataset: &Dataset,
        i: usize,
        rec: &mut PairRecord,
        seconds: &mut Option<f64>,
    ) -> Result<PairOutcome, String> {
        let mut pair = dataset.load(i).map_err(|e| e.to_string())?;
        if let Some(target) = plan.overlap_target {
            reduce_overlap(&mut pair, target, i as u64)?;
        }
        rec.overlap = Some(pair.overlap);
        rec.photo_sees = pair.frustum.as_ref().map(|(p, q)| ratio(p).min(ratio(q)));
        if plan.drop_colours {
            (pair.p.colors, pair.q.colors) = (None, None);
        }
        if plan.oracle_frustum {
            cut_to_true_frustum(&mut pair)?;
            for (name, cloud) in [("P", &pair.p), ("Q", &pair.q)] {
                usable_cloud(Path::new(name), cloud.clone()).map_err(|e| format!("in the true frustum: {e}"))?;
            }
        }
        let mut moved_by = None;
        if let Some(seed) = plan.move_seed {
            let m = random_rigid(&mut Rng::new(seed.wrapping_mul(1_000_003).wrapping_add(i as u64)), MOVE_TRANSLATION);
            pair.p.points = m.apply_all(&pair.p.points);
            pair.gt *= m.inverse();
            moved_by = Some(m);
        }
        let (estimate, network) = match self.graphs.as_mut() {
            Some(g) => {
                if let Some(other) = dataset.image(i, plan.image).map_err(|e| e.to_string())? {
                    pair.image = other;
                }
                let units = resolve_units(&pair.p, &pair.q, plan.units)?;
                if units.unit != Unit::M {
                    let f = units.unit.metres();
                    (pair.p, pair.q) = (scaled(&pair.p, f), scaled(&pair.q, f));
                    pair.gt.translation.vector *= f;
                    if let Some(m) = moved_by.as_mut() {
                        m.translation.vector *= f;
                    }
                }
                let r = register_pair(g, &pair.p, &pair.q, Some(&pair.image), &plan.options).map_err(|e| e.to_string())?;
                rec.sensors = r.sensors.any_estimated().then(|| SensorRecord {
                    found: [r.sensors.p.estimated, r.sensors.q.estimated],
                    registered_in_found: r.sensors.registered_in_found(),
                    confidences: r.sensors.trial.map(|t| [t.found, t.given]),
                    half_turn: r.sensors.half_turn.map(|h| (h.confidence, h.kept)),
                    p_view_error: moved_by.filter(|_| r.sensors.p.estimated).map(|m| view_error(&r.sensors.p.pose, &m)),
                });
                let ov = r.estimated_overlap().0;
                let (lp, lq) = sample_overlap_labels(&pair, &r.p_points, &r.q_points);
                let (pp, pq) = r.overlap_probs();
                let threshold = g.manifest.inference.stage2.threshold;
                let mut counts = MaskCounts::of(pp, threshold, &lp);
                counts.add(&MaskCounts::of(pq, threshold, &lq));
                rec.overlap_masks = Some(counts);
                rec.calibrated = r.calibrated;
                rec.redraw = r.redraw.map(|d| (d.confidence, d.kept));
                rec.first_pass_stopped = r.first_pass.map(|f| f.stopped);
                let candidate = |c: &Candidate| CandidateRecord {
                    source: c.source,
                    transform: c.transform.to_rows(),
                    errors: pair_errors(&c.transform, &pair.gt),
                    kept: c.kept,
                    evidence: c.evidence,
                };
                rec.candidates = (!r.candidates.is_empty()).then(|| r.candidates.iter().map(candidate).collect());
                rec.photo = r.photo.as_ref().map(|p| match p {
                    Ok(c) => PhotoRecord { found: Some(c.summary), skipped: None },
                    Err(why) => PhotoRecord { found: None, skipped: Some(why.to_string()) },
                });
                if let Some(dir) = &plan.render_dir {
                    let img = picture_of(&r, &pair.p, &pair.q, Some((&rec.name, &pair.gt)));
                    save_picture(&picture_path(dir, &rec.name), &img).map_err(|e| e.to_string())?;
                }
                (r.transform, Some((ov, r.confidence)))
            }
            None => match &self.estimates {
                Some(est) => {
                    let (t, secs) = est.get(&rec.name).ok_or("no estimate for this pair")?;
                    *seconds = Some(*secs);
                    (*t, None)
                }
                None => (Rigid::identity(), None),
            },
        };
        Ok(PairOutcome { estimate, gt: pair.gt, network })
    }
}

/// Registers the pairs `todo` and hands each record to `record` as it is made, by the plan's
/// workers (one for the methods without a model; `first` is the first of them, already
/// loaded), each with its own copy of the model (ONNX sessions are not shared), taking the next
/// pair as they finish one; with more than one worker, records arrive in the order the pairs
/// finish. Stops at the first error `record` returns.
pub fn run_pairs<E: From<EvalError>>(
    plan: &EvalPlan,
    first: MethodRun,
    dataset: &Dataset,
    todo: &[usize],
    label: &str,
    record: &mut dyn FnMut(PairRecord) -> Result<(), E>,
) -> Result<(), E> {
    let with_model = matches!(plan.method, Method::Imlove { .. });
    let jobs = if with_model { plan.jobs.clamp(1, todo.len().max(1)) } else { 1 };
    // Pairs registered at once share the cores: each pair's photo pose on a thread of its own.
    let shared;
    let plan = if jobs > 1 {
        shared = EvalPlan { options: PipelineOptions { photo_on_one_thread: true, ..plan.options.clone() }, ..plan.clone() };
        &shared
    } else {
        plan
    };
    let mut methods = vec![first];
    for _ in 1..jobs {
        methods.push(MethodRun::new(plan)?);
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let (tx, rx) = std::sync::mpsc::channel::<PairRecord>();
    std::thread::scope(|s| {
        for mut method in methods {
            let (tx, next) = (tx.clone(), &next);
            s.spawn(move || loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(&i) = todo.get(k) else { break };
                if tx.send(method.pair(plan, dataset, i, label)).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        // On a failed write the receiver is dropped and the workers stop after their pair.
        rx.iter().try_for_each(&mut *record)
    })
}

/// Reads `{"name", "T", "seconds"}` lines.
fn read_estimates(path: &Path) -> crate::Result<HashMap<String, (Rigid, f64)>> {
    #[derive(serde::Deserialize)]
    struct Line {
        name: String,
        #[serde(rename = "T")]
        t: [[f64; 4]; 4],
        #[serde(default)]
        seconds: f64,
    }
    let text = std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, e))?;
    let mut out = HashMap::new();
    for (i, l) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let bad = |d: String| crate::Error::pose(path, format!("line {}: {d}", i + 1));
        let e: Line = serde_json::from_str(l).map_err(|e| bad(e.to_string()))?;
        let m = nalgebra::Matrix4::from_row_slice(&e.t.concat());
        let t = rigid_from_matrix(&m, 1e-3).map_err(|d| bad(d.to_string()))?;
        out.insert(e.name, (t, e.seconds));
    }
    Ok(out)
}

/// How far a found sensor pose is from the true one: the angle between their view axes (+z,
/// degrees), the distance between them (metres) and the angle of the rotation between them
/// (degrees; the view axis's and the turn about it).
fn view_error(found: &Rigid, truth: &Rigid) -> [f64; 3] {
    let (turn, place) = isotropic_errors(found, truth);
    [view_axis_angle_deg(&(truth.rotation.inverse() * found.rotation)), place, turn]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::se3::rigid;
    use nalgebra::{Rotation3, Vector3};

    #[test]
    fn a_found_sensor_is_measured_by_its_axis_place_and_turn() {
        let truth = rigid(Rotation3::from_axis_angle(&Vector3::y_axis(), 0.5), Vector3::new(1.0, 2.0, 3.0));
        // Tilted 30 degrees about its x and 0.4 m off: the axis turns 30 degrees, as does the whole.
        let tilted = truth * rigid(Rotation3::from_axis_angle(&Vector3::x_axis(), 30f64.to_radians()), Vector3::new(0.0, 0.4, 0.0));
        let [axis, place, turn] = view_error(&tilted, &truth);
        assert!((axis - 30.0).abs() < 1e-9 && (place - 0.4).abs() < 1e-9 && (turn - 30.0).abs() < 1e-9, "{axis} {place} {turn}");
        // Turned 180 degrees about its own axis: the axis agrees, the whole rotation does not.
        let rolled = truth * rigid(Rotation3::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI), Vector3::zeros());
        let [axis, place, turn] = view_error(&rolled, &truth);
        assert!(axis < 1e-6 && place < 1e-9 && (turn - 180.0).abs() < 1e-6, "{axis} {place} {turn}");
    }
}
