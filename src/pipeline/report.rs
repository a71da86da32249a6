//! The report of one pair's estimate, as `register --json` prints it (and the Python package
//! returns it): T, R, t and network_T in the clouds' own unit; the per-direction results and the
//! refinement's residuals in metres.

use serde_json::json;

use super::estimate::{PairResult, PipelineOptions, Selection};
use super::units::UnitsUsed;
use crate::geometry::se3::RigidExt;
use crate::geometry::viewpoint::SensorPose;

impl Selection {
    /// The rule's name, as the CLI's `--selection` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Selection::Pooled => "pooled",
            Selection::PerSet => "per-set",
            Selection::Balanced => "balanced",
            Selection::Overlap => "overlap",
            Selection::Verified => "verified",
        }
    }
}

/// The report of `r`, registered with `opts` in `units`.
pub fn report_json(r: &PairResult, units: &UnitsUsed, opts: &PipelineOptions) -> serde_json::Value {
    let reg = &r.registration;
    let m = units.to_own_unit(&r.transform).to_rows();
    json!({
        "T": m,
        "R": [[m[0][0], m[0][1], m[0][2]], [m[1][0], m[1][1], m[1][2]], [m[2][0], m[2][1], m[2][2]]],
        "t": [m[0][3], m[1][3], m[2][3]],
        "units": units,
        "sensors": {
            "p": sensor_json(&r.sensors.p, units),
            "q": sensor_json(&r.sensors.q, units),
            "registered_in": if r.sensors.registered_in_found() { "found" } else { "given" },
            "confidence_found": r.sensors.trial.map(|t| t.found),
            "confidence_given": r.sensors.trial.map(|t| t.given),
            "half_turn": r.sensors.half_turn.map(|h| json!({"confidence": h.confidence, "kept": h.kept})),
        },
        "max_rotation_deg": opts.max_rotation,
        "rotation_prior_deg": (opts.rotation_prior < opts.max_rotation).then_some(opts.rotation_prior),
        "frustum": r.frustum_points.map(|(p, q)| json!({"from": "stage 1", "at_least": opts.frustum_cut, "points_p": p, "points_q": q})),
        "photo_pose": r.photo.as_ref().map(|p| match p {
            Ok(c) => json!({"found": true, "candidate": c.summary}),
            Err(why) => json!({"found": false, "why": why.to_string()}),
        }),
        "candidates": r.candidates.iter().map(|c| json!({"source": c.source, "kept": c.kept, "evidence": c.evidence})).collect::<Vec<_>>(),
        "selection": opts.selection.name(),
        "draw": opts.draw,
        "redraw": r.redraw.map(|d| json!({"draw": opts.draw.wrapping_add(1), "confidence": d.confidence, "kept": d.kept})),
        "first_pass": r.first_pass.map(|f| json!({"gate": opts.first_pass_gate, "stopped": f.stopped})),
        "network_T": units.to_own_unit(&reg.transform).to_rows(),
        "direction": reg.chosen,
        "estimator_kept": if r.robust_kept { "robust" } else { "soft" },
        "estimated_overlap": {"p": r.estimated_overlap().0, "q": r.estimated_overlap().1,
            "from": if r.overlap.is_some() { "after registration" } else { "stage 2" }},
        "confidence": r.confidence,
        "confidence_calibrated": r.calibrated,
        "likely_wrong": r.likely_wrong(),
        "directions": reg.directions,
        "refine": r.refined.as_ref().map(|x| json!({"method": "icp", "fitness": x.fitness, "rmse": x.rmse})),
        "timings_s": {"total": r.seconds_total, "sensors": r.seconds_sensors, "prepare": r.seconds_prepare, "further_samples": r.seconds_samples, "network": &reg.timings, "fpfh_features": r.seconds_fpfh, "robust": r.seconds_robust, "icp": r.seconds_icp, "overlap_after": r.seconds_overlap},
    })
}

/// Where a cloud's sensor is: found (its pose in the cloud's unit and how much of the cloud it
/// sees) or taken at the origin.
fn sensor_json(s: &SensorPose, units: &UnitsUsed) -> serde_json::Value {
    json!({
        "found": s.estimated,
        "pose": s.estimated.then(|| units.to_own_unit(&s.pose).to_rows()),
        "seen": s.seen.is_finite().then_some(s.seen),
    })
}
