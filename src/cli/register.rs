//! `imlove register P.ply Q.ply image`: T with T·P ≈ Q on stdout (4 lines of 4 numbers).

use std::path::PathBuf;

use super::flags::{ModelArgs, PipelineArgs};
use super::inputs::load_cloud;
use super::log::Log;
use anyhow::Context;
use imlove::geometry::se3::RigidExt;
use imlove::geometry::units::{scaled, Unit};
use imlove::geometry::PointCloud;
use imlove::io::image::read_rgb;
use imlove::io::matrix::format_rigid_short;
use imlove::io::ply::write_ply_with_scalars;
use imlove::pipeline::estimate::CandidateSource;
use imlove::pipeline::inputs::check_voxelised;
use imlove::pipeline::photo_path::NoPhotoPose;
use imlove::pipeline::picture::{picture_of, save_picture};
use imlove::pipeline::report::report_json;
use imlove::pipeline::units::{in_metres, resolve_units, UnitsUsed};
use imlove::pipeline::verification::LIKELY_WRONG_BELOW;
use imlove::pipeline::{register_pair, PairResult, PipelineOptions};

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

/// `--output` and `--masks`, with the points in the clouds' own unit.
fn write_outputs(a: &Args, r: &PairResult, units: &UnitsUsed) -> anyhow::Result<()> {
    let reg = &r.registration;
    let own = |points: Vec<[f32; 3]>| scaled(&PointCloud::new(points), 1.0 / units.unit.metres()).points;
    if let Some(out) = &a.output {
        let mut pts = own(r.transform.apply_all(&r.p_points));
        pts.extend_from_slice(&own(r.q_points.clone()));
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
            write_ply_with_scalars(&dir.join(name), &PointCloud::new(own(pts.clone())), &[("frustum", &f), ("overlap", &o)])?;
        }
    }
    Ok(())
}

pub fn run(a: Args, log: &Log) -> anyhow::Result<()> {
    // The model loads while the inputs are read; a bad input is reported before a model error.
    let (inputs, graphs) = std::thread::scope(|s| {
        let graphs = s.spawn(|| a.model.load());
        let inputs = (|| anyhow::Ok((load_cloud(&a.p, log)?, load_cloud(&a.q, log)?, read_rgb(&a.image)?)))();
        (inputs, graphs.join().expect("loading the model does not panic"))
    });
    let (p, q, img) = inputs?;
    let units =
        resolve_units(&p, &q, a.pipeline.units.into()).map_err(|e| anyhow::anyhow!("{} and {}: {e}", a.p.display(), a.q.display()))?;
    let (p, q) = in_metres(&p, &q, &units);
    check_voxelised(&a.p, &p, a.pipeline.voxel)?;
    check_voxelised(&a.q, &q, a.pipeline.voxel)?;
    if units.unit != Unit::M || !units.detected {
        log.info(units.describe());
    }
    let mut graphs = graphs?;
    log.info(format!("model {} ({}), P {} points, Q {} points", graphs.manifest.model, graphs.manifest.dir.display(), p.len(), q.len()));
    let opts = PipelineOptions::from(&a.pipeline);
    if opts.max_rotation < 180.0 {
        log.info(format!("considering rotations up to {} degrees between P and Q (--max-rotation)", opts.max_rotation));
    }
    let r = register_pair(&mut graphs, &p, &q, Some(&img), &opts)?;
    write_outputs(&a, &r, &units)?;
    if let Some(path) = &a.render {
        save_picture(path, &picture_of(&r, &p, &q, None))?;
    }
    for (name, s) in [("P", &r.sensors.p), ("Q", &r.sensors.q)] {
        if s.estimated {
            let c = units.to_own_unit(&s.pose).translation.vector;
            log.info(format!(
                "{name} is not in its sensor's frame (it is not seen from the origin): its sensor was found at ({:.2}, {:.2}, {:.2}), seeing {:.0}% of it",
                c.x,
                c.y,
                c.z,
                100.0 * s.seen
            ));
        }
    }
    if let Some(t) = r.sensors.trial {
        let (kept, other) = if t.keeps_found() { ("found", "given") } else { ("given", "found") };
        log.info(format!(
            "registered in the sensor frames found (confidence {:.2}) and as given (confidence {:.2}): kept the {kept} frames' estimate over the {other}",
            t.found, t.given
        ));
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
    match &r.photo {
        Some(Ok(c)) => {
            let kept =
                r.candidates.iter().find(|c| c.kept).map(|c| c.source).filter(|s| {
                    matches!(s, CandidateSource::PhotoPose | CandidateSource::PhotoPosePolished | CandidateSource::PhotoPoseOther)
                });
            let s = &c.summary;
            log.info(format!(
                "photo pose: field of view {:.0} degrees, {} of {} matches in P and {} of {} in Q{}",
                s.fov_deg,
                s.inliers_p,
                s.matches_p,
                s.inliers_q,
                s.matches_q,
                match kept {
                    Some(CandidateSource::PhotoPose) => "; its T was kept",
                    Some(CandidateSource::PhotoPosePolished) => "; its T polished on the clouds was kept",
                    Some(_) => "; its T at another field of view was kept",
                    None => "",
                }
            ));
        }
        Some(Err(why @ (NoPhotoPose::Sure { .. } | NoPhotoPose::FirstPass { .. }))) => log.info(format!("photo pose: {why}")),
        Some(Err(why)) => log.info(format!("photo pose: none ({why}); the other candidates only")),
        None => {}
    }
    if r.likely_wrong() == Some(true) {
        log.warn(format!(
            "{} to {}: the estimate is likely wrong (confidence {:.2} < {LIKELY_WRONG_BELOW}): check it, or give a better image or a rotation prior",
            a.p.display(),
            a.q.display(),
            r.confidence
        ));
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report_json(&r, &units, &opts))?);
    } else {
        print!("{}", format_rigid_short(&units.to_own_unit(&r.transform)));
    }
    Ok(())
}
