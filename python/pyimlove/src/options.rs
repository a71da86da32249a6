//! `register`'s keyword options: the CLI's register options in snake_case, their values spelled
//! as the CLI spells them, defaulting to the library's (`PipelineOptions::default()`, which the
//! CLI's flags default to), and `photo_on_one_thread`, which `register_many` sets where several
//! pairs run at once in one process (as `eval --jobs` does). A bad name is a `TypeError`, a bad
//! value an `ImloveError`.

use imlove::geometry::units::Unit;
use imlove::pipeline::estimate::{Estimator, Features, Refine, Selection, SensorChoice};
use imlove::pipeline::units::UnitChoice;
use imlove::pipeline::PipelineOptions;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::ImloveError;

const ESTIMATORS: &[(&str, Estimator)] = &[("robust", Estimator::Robust), ("soft", Estimator::Soft)];
const REFINES: &[(&str, Refine)] = &[("none", Refine::None), ("icp", Refine::Icp)];
const FEATURES: &[(&str, Features)] = &[("both", Features::Both), ("learned", Features::Learned), ("fpfh", Features::Fpfh)];
const SELECTIONS: &[(&str, Selection)] = &[
    ("pooled", Selection::Pooled),
    ("per-set", Selection::PerSet),
    ("balanced", Selection::Balanced),
    ("overlap", Selection::Overlap),
    ("verified", Selection::Verified),
];
const SENSORS: &[(&str, SensorChoice)] = &[("auto", SensorChoice::Auto), ("found", SensorChoice::Found), ("origin", SensorChoice::Origin)];
const UNITS: &[(&str, UnitChoice)] = &[
    ("auto", UnitChoice::Auto),
    ("m", UnitChoice::Given(Unit::M)),
    ("cm", UnitChoice::Given(Unit::Cm)),
    ("mm", UnitChoice::Given(Unit::Mm)),
];

/// The option names, in the CLI's `--help` order.
pub const NAMES: &[&str] = &[
    "voxel",
    "estimator",
    "refine",
    "icp_voxel",
    "ransac_iterations",
    "ransac_confidence",
    "max_rotation",
    "rotation_prior",
    "match_samples",
    "features",
    "selection",
    "overlap_guide",
    "frustum_cut",
    "photo_pose",
    "photo_gate",
    "sensor",
    "half_turn_gate",
    "draw",
    "redraw_gate",
    "first_pass_gate",
    "photo_on_one_thread",
    "units",
];

/// How one pair is registered.
#[derive(Debug, Clone)]
pub struct Options {
    pub pipeline: PipelineOptions,
    pub units: UnitChoice,
}

impl Default for Options {
    fn default() -> Options {
        Options { pipeline: PipelineOptions::default(), units: UnitChoice::Auto }
    }
}

fn name_of<T: PartialEq + Copy>(table: &[(&'static str, T)], v: T) -> &'static str {
    table.iter().find(|(_, x)| *x == v).map_or("?", |(n, _)| n)
}

fn choice<T: Copy>(key: &str, value: &Bound<'_, PyAny>, table: &[(&str, T)]) -> PyResult<T> {
    let names: Vec<&str> = table.iter().map(|(n, _)| *n).collect();
    let bad = || ImloveError::new_err(format!("{key}: {} is not one of {}", short_repr(value), names.join(", ")));
    let s: String = value.extract().map_err(|_| bad())?;
    table.iter().find(|(n, _)| *n == s).map(|(_, v)| *v).ok_or_else(bad)
}

fn short_repr(value: &Bound<'_, PyAny>) -> String {
    let r = value.repr().map_or_else(|_| "the value".to_string(), |r| r.to_string());
    if r.chars().count() > 40 {
        format!("{}...", r.chars().take(40).collect::<String>())
    } else {
        r
    }
}

fn number(key: &str, value: &Bound<'_, PyAny>, ok: impl Fn(f64) -> bool, what: &str) -> PyResult<f64> {
    let x: Option<f64> = if value.is_instance_of::<pyo3::types::PyBool>() { None } else { value.extract().ok() };
    x.filter(|x| x.is_finite() && ok(*x)).ok_or_else(|| ImloveError::new_err(format!("{key}: {} is not {what}", short_repr(value))))
}

fn integer(key: &str, value: &Bound<'_, PyAny>, range: std::ops::RangeInclusive<usize>, what: &str) -> PyResult<usize> {
    let x: Option<usize> = if value.is_instance_of::<pyo3::types::PyBool>() { None } else { value.extract().ok() };
    x.filter(|x| range.contains(x)).ok_or_else(|| ImloveError::new_err(format!("{key}: {} is not {what}", short_repr(value))))
}

fn boolean(key: &str, value: &Bound<'_, PyAny>) -> PyResult<bool> {
    let x: Option<bool> = if value.is_instance_of::<pyo3::types::PyBool>() { value.extract().ok() } else { None };
    x.ok_or_else(|| ImloveError::new_err(format!("{key}: {} is not True or False", short_repr(value))))
}

/// `options` (name -> value) over the defaults.
pub fn parse(options: Option<&Bound<'_, PyDict>>) -> PyResult<Options> {
    let mut o = Options::default();
    let Some(options) = options else { return Ok(o) };
    let p = &mut o.pipeline;
    let fraction = |x: f64| x > 0.0 && x <= 1.0;
    for (k, v) in options.iter() {
        let key: String = k.extract().map_err(|_| PyTypeError::new_err("option names must be strings"))?;
        let v = &v;
        match key.as_str() {
            "voxel" => p.voxel = number(&key, v, |x| x >= 0.0, "a voxel size >= 0 (metres)")? as f32,
            "estimator" => p.estimator = choice(&key, v, ESTIMATORS)?,
            "refine" => p.refine = choice(&key, v, REFINES)?,
            "icp_voxel" => p.icp_voxel = number(&key, v, |x| x >= 0.0, "a voxel size >= 0 (metres)")? as f32,
            "ransac_iterations" => p.ransac_iterations = integer(&key, v, 0..=usize::MAX, "a number of iterations >= 0")?,
            "ransac_confidence" => p.ransac_confidence = number(&key, v, fraction, "a fraction in (0, 1]")?,
            "max_rotation" => p.max_rotation = number(&key, v, |_| true, "an angle in degrees")?,
            "rotation_prior" => p.rotation_prior = number(&key, v, |_| true, "an angle in degrees")?,
            "match_samples" => p.match_samples = integer(&key, v, 1..=8, "in 1..=8")?,
            "features" => p.features = choice(&key, v, FEATURES)?,
            "selection" => p.selection = choice(&key, v, SELECTIONS)?,
            "overlap_guide" => p.overlap_guide = number(&key, v, fraction, "a fraction in (0, 1]")?,
            "frustum_cut" => p.frustum_cut = number(&key, v, |x| (0.0..=1.0).contains(&x), "a probability in [0, 1]")?,
            "photo_pose" => p.photo_pose = boolean(&key, v)?,
            "photo_gate" => p.photo_gate = number(&key, v, |x| (0.0..=1.0).contains(&x), "a probability in [0, 1]")?,
            "sensor" => p.sensor = choice(&key, v, SENSORS)?,
            "half_turn_gate" => p.half_turn_gate = number(&key, v, |x| (0.0..=1.0).contains(&x), "a probability in [0, 1]")?,
            "redraw_gate" => p.redraw_gate = number(&key, v, |x| (0.0..=1.0).contains(&x), "a probability in [0, 1]")?,
            "draw" => p.draw = integer(&key, v, 0..=usize::MAX, "a whole number, 0 or more")? as u64,
            "first_pass_gate" => p.first_pass_gate = number(&key, v, |x| (0.0..=1.0).contains(&x), "a probability in [0, 1]")?,
            "photo_on_one_thread" => p.photo_on_one_thread = boolean(&key, v)?,
            "units" => o.units = choice(&key, v, UNITS)?,
            _ => return Err(PyTypeError::new_err(format!("unknown option '{key}' (the options: {})", NAMES.join(", ")))),
        }
    }
    Ok(o)
}

/// `x` as the f64 of its shortest decimal (0.025, not 0.02500000037252903), which converts back
/// to the same f32.
fn decimal(x: f32) -> f64 {
    x.to_string().parse().unwrap_or(f64::from(x))
}

/// The defaults, as `register`'s keyword arguments take them.
pub fn defaults<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    let o = Options::default();
    let p = &o.pipeline;
    let d = PyDict::new(py);
    d.set_item("voxel", decimal(p.voxel))?;
    d.set_item("estimator", name_of(ESTIMATORS, p.estimator))?;
    d.set_item("refine", name_of(REFINES, p.refine))?;
    d.set_item("icp_voxel", decimal(p.icp_voxel))?;
    d.set_item("ransac_iterations", p.ransac_iterations)?;
    d.set_item("ransac_confidence", p.ransac_confidence)?;
    d.set_item("max_rotation", p.max_rotation)?;
    d.set_item("rotation_prior", p.rotation_prior)?;
    d.set_item("match_samples", p.match_samples)?;
    d.set_item("features", name_of(FEATURES, p.features))?;
    d.set_item("selection", name_of(SELECTIONS, p.selection))?;
    d.set_item("overlap_guide", p.overlap_guide)?;
    d.set_item("frustum_cut", p.frustum_cut)?;
    d.set_item("photo_pose", p.photo_pose)?;
    d.set_item("photo_gate", p.photo_gate)?;
    d.set_item("sensor", name_of(SENSORS, p.sensor))?;
    d.set_item("half_turn_gate", p.half_turn_gate)?;
    d.set_item("draw", p.draw)?;
    d.set_item("redraw_gate", p.redraw_gate)?;
    d.set_item("first_pass_gate", p.first_pass_gate)?;
    d.set_item("photo_on_one_thread", p.photo_on_one_thread)?;
    d.set_item("units", name_of(UNITS, o.units))?;
    Ok(d)
}

/// The fields of the library's `PipelineOptions` (read off its `Debug` form), so that a test can
/// tell when the library gains an option that this module does not take yet.
pub fn library_fields() -> Vec<String> {
    let debug = format!("{:?}", PipelineOptions::default());
    let inner = debug.split_once('{').map_or("", |(_, rest)| rest.trim_end().trim_end_matches('}'));
    inner.split(", ").filter_map(|f| f.split_once(':').map(|(name, _)| name.trim().to_string())).collect()
}
