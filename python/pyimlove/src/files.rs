//! The CLI's readers for Python: a PLY cloud as arrays, an image as H x W x 3 bytes (exactly
//! what `register` gets from the same files).

use std::path::PathBuf;

use numpy::ndarray::{Array2, Array3};
use numpy::IntoPyArray;
use pyo3::prelude::*;

use crate::ImloveError;

fn shape_err(e: impl std::fmt::Display) -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err(e.to_string())
}

/// `(points, colours)`: float32 N x 3 and uint8 N x 3 (None without colours), as read, NaN
/// points included (`register` drops them).
#[pyfunction]
pub fn read_ply(py: Python<'_>, path: PathBuf) -> PyResult<(Bound<'_, PyAny>, Option<Bound<'_, PyAny>>)> {
    let cloud = py.detach(|| imlove::io::ply::read_ply(&path)).map_err(|e| ImloveError::new_err(e.to_string()))?;
    let n = cloud.len();
    let points = Array2::from_shape_vec((n, 3), cloud.points.into_iter().flatten().collect()).map_err(shape_err)?;
    let colours = match cloud.colors {
        Some(c) => Some(Array2::from_shape_vec((n, 3), c.into_iter().flatten().collect()).map_err(shape_err)?.into_pyarray(py).into_any()),
        None => None,
    };
    Ok((points.into_pyarray(py).into_any(), colours))
}

/// The image at `path` as H x W x 3 uint8 (grey, RGBA and 16-bit converted; at least 32 pixels a side).
#[pyfunction]
pub fn read_image(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyAny>> {
    let img = py.detach(|| imlove::io::image::read_rgb(&path)).map_err(|e| ImloveError::new_err(e.to_string()))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    let a = Array3::from_shape_vec((h, w, 3), img.into_raw()).map_err(shape_err)?;
    Ok(a.into_pyarray(py).into_any())
}
