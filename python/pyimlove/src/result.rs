//! A registered pair as a Python dict: the `register --json` report (as JSON text, parsed on the
//! Python side) and numpy arrays for T and the per-point masks (the network's points of each
//! cloud in the clouds' own unit, with their frustum and overlap probabilities, as `--masks`
//! writes them). `pyimlove.Result` is made from it.

use imlove::geometry::se3::RigidExt;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::pair::Registered;

fn points_array<'py>(py: Python<'py>, points: &[[f32; 3]]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f32> = points.iter().flatten().copied().collect();
    let a = Array2::from_shape_vec((points.len(), 3), flat).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py).into_any())
}

/// The dict of `r`.
pub fn to_dict<'py>(py: Python<'py>, r: &Registered) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let report = serde_json::to_string(&r.report).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    d.set_item("report", report)?;
    let t = r.units.to_own_unit(&r.result.transform).to_rows();
    let flat: Vec<f64> = t.iter().flatten().copied().collect();
    let t = Array2::from_shape_vec((4, 4), flat).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    d.set_item("T", t.into_pyarray(py))?;
    let reg = &r.result.registration;
    let (op, oq) = r.result.overlap_probs();
    for (side, points, frustum, overlap) in
        [("p", &r.result.p_points, &reg.frustum_prob_p, op), ("q", &r.result.q_points, &reg.frustum_prob_q, oq)]
    {
        d.set_item(format!("{side}_points"), points_array(py, &r.own_unit(points))?)?;
        d.set_item(format!("{side}_frustum"), PyArray1::from_slice(py, frustum))?;
        d.set_item(format!("{side}_overlap"), PyArray1::from_slice(py, overlap))?;
    }
    d.set_item("notes", r.notes.clone())?;
    d.set_item("dropped", r.dropped)?;
    d.set_item("seconds", r.seconds)?;
    Ok(d)
}
