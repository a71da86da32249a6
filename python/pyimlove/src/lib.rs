//! `pyimlove._core`, the native half of the `pyimlove` Python package: the imlove library's
//! `register` (`pipeline::register_pair` and its report) over numpy arrays or files, with the
//! CLI's checks and one-line messages. The Python half (`pyimlove/`) turns Open3D clouds, PIL
//! images and float arrays into what this module takes, and the dicts it returns into `Result`s.
//!
//! - `files`: the CLI's PLY and image readers, to arrays
//! - `options`: register's keyword options and their defaults
//! - `pair`: one pair's inputs, checks and registration (without the GIL)
//! - `registrar`: the `Registrar` class, a model loaded once and reused
//! - `result`: a registered pair as a dict of the report and numpy arrays

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyDict;

mod files;
mod options;
mod pair;
mod registrar;
mod result;

pyo3::create_exception!(
    pyimlove,
    ImloveError,
    pyo3::exceptions::PyValueError,
    "A pair's inputs or an option cannot be used: the CLI's one-line message."
);
pyo3::create_exception!(
    pyimlove,
    ModelError,
    pyo3::exceptions::PyRuntimeError,
    "The model or ONNX Runtime could not be found, loaded or run."
);

/// The model used when none is named, found as the CLI finds it: `$IMLOVE_MODEL`, else
/// `models/<DEFAULT_MODEL>` up to four folders above `anchor` (the package's file), else above
/// the repo this module was built in, else in the working directory.
#[pyfunction]
#[pyo3(signature = (anchor = None))]
fn default_model_dir(anchor: Option<PathBuf>) -> PathBuf {
    let built_in = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.toml"));
    imlove::model::default::default_model_dir_from(anchor.as_deref().into_iter().chain([built_in]))
}

/// The options' defaults, by name (the CLI's).
#[pyfunction]
fn default_options(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    options::defaults(py)
}

/// Checks `options` (name -> value) as `register` does, raising what it would.
#[pyfunction]
#[pyo3(signature = (options = None))]
fn check_options(options: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    options::parse(options).map(|_| ())
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<registrar::Registrar>()?;
    m.add_function(wrap_pyfunction!(default_model_dir, m)?)?;
    m.add_function(wrap_pyfunction!(default_options, m)?)?;
    m.add_function(wrap_pyfunction!(check_options, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_ply, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_image, m)?)?;
    m.add("ImloveError", py.get_type::<ImloveError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("OPTION_NAMES", options::NAMES.to_vec())?;
    m.add("LIBRARY_OPTION_FIELDS", options::library_fields())?;
    m.add("DEFAULT_MODEL", imlove::model::DEFAULT_MODEL)?;
    m.add("MIN_POINTS", imlove::pipeline::inputs::MIN_POINTS)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
