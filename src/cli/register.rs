//! `imlove register P.ply Q.ply image`: T with T·P ≈ Q on stdout (4 lines of 4 numbers).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use serde_json::json;

use super::inputs::load_cloud;
use super::Log;
use crate::geometry::icp::{point_to_plane, IcpOptions};
use crate::geometry::sampling::{farthest_point_sampling_from, voxel_downsample};
use crate::geometry::se3::RigidExt;
use crate::geometry::PointCloud;
use crate::io::image::read_rgb;
use crate::io::matrix::format_rigid_short;
use crate::io::ply::write_ply_with_scalars;
use crate::model::Graphs;
use crate::pipeline::aligned::{aligned_overlap, AlignedOverlap};
use crate::pipeline::prepare::{image_tensor, resize_image, sample_cloud, Sampled};
use crate::pipeline::register::{register, Direction, Registration, INLIER_DISTANCE};
use crate::pipeline::robust::{compatible_ransac_kabsch, inlier_weight, ransac_kabsch, RobustOptions};

/// The model used when `--model` is not given.
pub const DEFAULT_MODEL: &str = "imlove-kitchen";

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refine {
    None,
    Icp,
}

/// How the final transform is estimated from the network's correspondences.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Estimator {
    /// The paper's: weighted SVD over the soft correspondences (3 iterations).
    Soft,
    /// Also RANSAC + reweighted Kabsch over the final correspondences; keeps the candidate that
    /// explains more correspondence weight.
    Robust,
}

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Source cloud P (PLY).
    pub p: PathBuf,
    /// Target cloud Q (PLY).
    pub q: PathBuf,
    /// An image taken between P and Q (any format the image crate reads).
    pub image: PathBuf,
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// Print a JSON report on stdout instead of the 4x4.
    #[arg(long)]
    pub json: bool,
    /// Write P transformed and Q together, coloured by predicted overlap (PLY).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Write per-point frustum and overlap probabilities of P and Q (PLY) into this folder.
    #[arg(long)]
    pub masks: Option<PathBuf>,
    /// Write a picture of the result (PNG): P and Q before and after registration, side by side.
    #[arg(long)]
    pub render: Option<PathBuf>,
}

/// How a pair is registered (shared by `register` and `eval`).
#[derive(clap::Args, Debug, Clone)]
pub struct PipelineArgs {
    /// Voxel size (metres) the clouds are averaged on before sampling (the training's 0.025).
    #[arg(long, default_value_t = 0.025)]
    pub voxel: f32,
    #[arg(long, value_enum, default_value_t = Estimator::Robust)]
    pub estimator: Estimator,
    /// Refine the network's estimate on the clouds.
    #[arg(long, value_enum, default_value_t = Refine::None)]
    pub refine: Refine,
    /// Voxel size (metres) of the clouds ICP runs on (0 = every point).
    #[arg(long, default_value_t = 0.01)]
    pub icp_voxel: f32,
    /// RANSAC hypotheses over the descriptor matches (robust estimator).
    #[arg(long, default_value_t = 50_000)]
    pub ransac_iterations: usize,
    /// The robust estimator considers only rotations up to this many degrees between P and Q
    /// (scans along one walk-through rarely turn further; 180 = any rotation).
    #[arg(long, default_value_t = 90.0)]
    pub max_rotation: f64,
    /// Samples of each cloud the descriptors are matched on (robust estimator): the network's
    /// sample plus this many minus one further farthest-point samples from other start points
    /// (a cloud with no more points than the model's N is used whole each time).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub match_samples: u32,
}

#[derive(clap::Args, Debug, Clone)]
pub struct ModelArgs {
    /// Model folder (default: $IMLOVE_MODEL, else models/imlove-kitchen of the repo).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// ONNX Runtime intra-op threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

impl ModelArgs {
    pub fn dir(&self) -> PathBuf {
        self.model.clone().unwrap_or_else(default_model_dir)
    }

    pub fn load(&self) -> anyhow::Result<Graphs> {
        Ok(Graphs::load(&self.dir(), self.threads)?)
    }
}

/// `$IMLOVE_MODEL`, else `models/imlove-kitchen` beside the binary's repo, else in the working
/// directory.
pub fn default_model_dir() -> PathBuf {
    if let Some(p) = std::env::var_os("IMLOVE_MODEL") {
        return PathBuf::from(p);
    }
    if let Ok(exe) = std::env::current_exe() {
        for a in exe.ancestors().skip(1).take(4) {
            let m = a.join("models").join(DEFAULT_MODEL);
            if m.join("manifest.json").is_file() {
                return m;
            }
        }
    }
    PathBuf::from("models").join(DEFAULT_MODEL)
}

/// Everything `register` computes for one pair (shared with `eval`).
pub struct PairResult {
    pub registration: Registration,
    /// Whether the robust estimate replaced the network's soft-SVD one.
    pub robust_kept: bool,
    /// With the robust estimator, the fraction of mutual descriptor matches within
    /// INLIER_DISTANCE under the kept estimate; else the soft correspondences' weighted inlier fraction.
    pub confidence: f64,
    pub transform: crate::geometry::Rigid,
    pub refined: Option<crate::geometry::icp::IcpResult>,
    /// The after-registration overlap head's probabilities under `transform` (models with it).
    pub overlap: Option<AlignedOverlap>,
    pub p_points: Vec<[f32; 3]>,
    pub q_points: Vec<[f32; 3]>,
    pub seconds_total: f64,
    pub seconds_prepare: f64,
    /// The robust estimator's RANSAC runs and scoring.
    pub seconds_robust: f64,
    pub seconds_icp: f64,
    pub seconds_overlap: f64,
}

impl PairResult {
    /// Fractions of P's and Q's network points predicted in the overlap: after registration
    /// where the model has that head, else the last stage-2 selection's.
    pub fn estimated_overlap(&self) -> (f64, f64) {
        self.overlap.as_ref().map_or(self.registration.estimated_overlap, |o| o.ratios())
    }

    /// Per network point of P and of Q: the overlap probabilities shown in outputs.
    pub fn overlap_probs(&self) -> (&[f64], &[f64]) {
        match &self.overlap {
            Some(o) => (&o.prob_p, &o.prob_q),
            None => (&self.registration.overlap_prob_p, &self.registration.overlap_prob_q),
        }
    }
}

/// Registers one pair from already loaded inputs.
pub fn register_pair(
    graphs: &mut Graphs,
    p: &PointCloud,
    q: &PointCloud,
    image: Option<&image::RgbImage>,
    opts: &PipelineArgs,
) -> anyhow::Result<PairResult> {
    let PipelineArgs { voxel, estimator, refine, icp_voxel, ransac_iterations, max_rotation, match_samples } = opts.clone();
    let t0 = Instant::now();
    let n = graphs.manifest.points.num_points;
    let (sp, sq) = rayon::join(|| sample_cloud(p, voxel, n), || sample_cloud(q, voxel, n));
    let tensor = match (&graphs.manifest.image, image) {
        (Some(spec), Some(img)) if graphs.manifest.uses_image => Some(image_tensor(&resize_image(img, spec), spec)),
        _ => None,
    };
    let extra = if estimator == Estimator::Robust { further_samples(&sp, &sq, n, match_samples as usize) } else { Vec::new() };
    let seconds_prepare = t0.elapsed().as_secs_f64();
    let registration = register(graphs, &sp.points, &sq.points, tensor.as_deref(), None, &extra)?;
    let (mut network_t, mut confidence, mut robust_kept) = (registration.transform, registration.confidence, false);
    let t_robust = Instant::now();
    if estimator == Estimator::Robust {
        // Every candidate is scored on one yardstick: the fraction of the pooled mutual
        // descriptor matches (all network points, stage-1 points, further samples) that it brings
        // within INLIER_DISTANCE.
        let (ms, mq): (Vec<[f64; 3]>, Vec<[f64; 3]>) = registration.matches.iter().copied().unzip();
        if ms.len() >= 3 {
            let ones = vec![1.0; ms.len()];
            let score = |t: &crate::geometry::Rigid| inlier_weight(t, &ms, &mq, &ones, INLIER_DISTANCE);
            confidence = score(&network_t);
            let last = registration.chosen_result().iterations.last().expect("an iteration");
            let opts = RobustOptions { threshold: INLIER_DISTANCE, max_rotation_deg: max_rotation, ..RobustOptions::default() };
            // A network estimate outside the allowed rotations gives way to any robust one.
            let mut best_score = if opts.allows(&network_t) { confidence } else { f64::NEG_INFINITY };
            let soft = ransac_kabsch(&last.corr_src, &last.corr_tgt, &last.weights, &opts).map(|(t, _)| {
                if registration.chosen == Direction::PToQ {
                    t
                } else {
                    t.inverse()
                }
            });
            let hard = compatible_ransac_kabsch(&ms, &mq, &ones, &RobustOptions { iterations: ransac_iterations, ..opts }).map(|(t, _)| t);
            for t in [soft, hard].into_iter().flatten() {
                let s = score(&t);
                if s > best_score {
                    (network_t, confidence, best_score, robust_kept) = (t, s, s, true);
                }
            }
        }
    }
    let seconds_robust = t_robust.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let (transform, refined) = match refine {
        Refine::None => (network_t, None),
        Refine::Icp => {
            let (ps, qs) = (voxel_downsample(p, icp_voxel), voxel_downsample(q, icp_voxel));
            let r = point_to_plane(&ps.points, &qs.points, &network_t, &IcpOptions::default());
            (r.transform, Some(r))
        }
    };
    let seconds_icp = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let overlap = aligned_overlap(graphs, &registration, &sp.points, &sq.points, &transform)?;
    let seconds_overlap = t2.elapsed().as_secs_f64();
    Ok(PairResult {
        overlap,
        seconds_overlap,
        transform,
        robust_kept,
        confidence,
        refined,
        p_points: sp.points,
        q_points: sq.points,
        seconds_total: t0.elapsed().as_secs_f64(),
        seconds_prepare,
        seconds_robust,
        seconds_icp,
        registration,
    })
}

/// `count - 1` further samples of both voxelised clouds: farthest point sampling from start
/// points spread evenly through each cloud; a cloud of at most `n` points gives all its points
/// each time (none when both are that small: every pair would repeat the network's own).
fn further_samples(p: &Sampled, q: &Sampled, n: usize, count: usize) -> Vec<(Vec<[f32; 3]>, Vec<[f32; 3]>)> {
    use rayon::prelude::*;
    let resample = |s: &Sampled, k: usize| -> Vec<[f32; 3]> {
        let pts = &s.voxelised.points;
        if pts.len() <= n {
            return s.points.clone();
        }
        farthest_point_sampling_from(pts, n, k * pts.len() / count).into_iter().map(|i| pts[i]).collect()
    };
    if p.voxelised.len() <= n && q.voxelised.len() <= n {
        return Vec::new();
    }
    (1..count).into_par_iter().map(|k| (resample(p, k), resample(q, k))).collect()
}

/// The `--json` report.
pub fn report_json(r: &PairResult) -> serde_json::Value {
    let reg = &r.registration;
    let m = r.transform.to_rows();
    json!({
        "T": m,
        "R": [[m[0][0], m[0][1], m[0][2]], [m[1][0], m[1][1], m[1][2]], [m[2][0], m[2][1], m[2][2]]],
        "t": [m[0][3], m[1][3], m[2][3]],
        "network_T": reg.transform.to_rows(),
        "direction": reg.chosen,
        "estimator_kept": if r.robust_kept { "robust" } else { "soft" },
        "estimated_overlap": {"p": r.estimated_overlap().0, "q": r.estimated_overlap().1,
            "from": if r.overlap.is_some() { "after registration" } else { "stage 2" }},
        "confidence": r.confidence,
        "directions": reg.directions,
        "refine": r.refined.as_ref().map(|x| json!({"method": "icp", "fitness": x.fitness, "rmse": x.rmse})),
        "timings_s": {"total": r.seconds_total, "prepare": r.seconds_prepare, "network": &reg.timings, "robust": r.seconds_robust, "icp": r.seconds_icp, "overlap_after": r.seconds_overlap},
    })
}

fn write_outputs(a: &Args, r: &PairResult) -> anyhow::Result<()> {
    let reg = &r.registration;
    if let Some(out) = &a.output {
        let moved = r.transform.apply_all(&r.p_points);
        let mut pts = moved;
        pts.extend_from_slice(&r.q_points);
        let mut colors = Vec::with_capacity(pts.len());
        let mut overlap = Vec::with_capacity(pts.len());
        let (op, oq) = r.overlap_probs();
        for (k, pr) in op.iter().chain(oq).enumerate() {
            let from_p = k < r.p_points.len();
            let v = (*pr as f32).clamp(0.0, 1.0);
            // P in blue, Q in yellow; predicted overlap points brighten to red.
            let base = if from_p { [40.0, 90.0, 230.0] } else { [230.0, 200.0, 40.0] };
            colors.push([0, 1, 2].map(|c| (base[c] * (1.0 - v) + [255.0, 30.0, 30.0][c] * v) as u8));
            overlap.push(v);
        }
        let source: Vec<f32> = (0..pts.len()).map(|k| if k < r.p_points.len() { 0.0 } else { 1.0 }).collect();
        let cloud = PointCloud::with_colors(pts, colors);
        write_ply_with_scalars(out, &cloud, &[("overlap", &overlap), ("from_q", &source)])?;
    }
    if let Some(dir) = &a.masks {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (name, pts, fr, ov) in [
            ("P_masks.ply", &r.p_points, &reg.frustum_prob_p, r.overlap_probs().0),
            ("Q_masks.ply", &r.q_points, &reg.frustum_prob_q, r.overlap_probs().1),
        ] {
            let f: Vec<f32> = fr.iter().map(|&x| x as f32).collect();
            let o: Vec<f32> = ov.iter().map(|&x| x as f32).collect();
            write_ply_with_scalars(&dir.join(name), &PointCloud::new(pts.clone()), &[("frustum", &f), ("overlap", &o)])?;
        }
    }
    Ok(())
}

pub fn run(a: Args, log: &Log) -> anyhow::Result<()> {
    let p = load_cloud(&a.p, a.pipeline.voxel, log)?;
    let q = load_cloud(&a.q, a.pipeline.voxel, log)?;
    let img = read_rgb(&a.image)?;
    let mut graphs = a.model.load()?;
    log.info(format!("model {} ({}), P {} points, Q {} points", graphs.manifest.model, graphs.manifest.dir.display(), p.len(), q.len()));
    let r = register_pair(&mut graphs, &p, &q, Some(&img), &a.pipeline)?;
    write_outputs(&a, &r)?;
    if let Some(path) = &a.render {
        super::picture::save_picture(path, &super::picture::picture_of(&r, &p, &q, None))?;
    }
    let reg = &r.registration;
    log.info(format!(
        "direction {:?}, estimated overlap P {:.2} Q {:.2}, confidence {:.2}, {:.0} ms",
        reg.chosen,
        r.estimated_overlap().0,
        r.estimated_overlap().1,
        r.confidence,
        r.seconds_total * 1e3
    ));
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report_json(&r))?);
    } else {
        print!("{}", format_rigid_short(&r.transform));
    }
    Ok(())
}

/// Used by `doctor`: is `dir` a loadable model?
pub fn describe_model(dir: &Path) -> String {
    match crate::model::Manifest::read(dir) {
        Ok(m) => format!(
            "{} v{} ({}): N {}, C {}, point input {}, image {}, {} iterations",
            m.model,
            m.version,
            dir.display(),
            m.points.num_points,
            m.points.channels,
            if m.points.normal_k > 0 {
                format!("{} (normals over {} neighbours)", m.points.point_input, m.points.normal_k)
            } else {
                m.points.point_input.clone()
            },
            m.image.as_ref().map_or("none".into(), |i| format!("{}x{}", i.width, i.height)),
            m.inference.iterations
        ),
        Err(e) => format!("not usable: {e}"),
    }
}
