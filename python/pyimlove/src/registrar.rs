//! `_core.Registrar`: a model loaded once and reused for every pair. The graphs need `&mut`, so
//! each call takes a loaded copy out of an idle list and puts it back after; calls that overlap
//! (threads of `register_many(jobs=K)`) load one more copy each, at most one per concurrent call.
//! The GIL is released while a model loads and while a pair is registered.

use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use imlove::model::Graphs;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::options;
use crate::pair::{self, CloudArg, CloudIn, Failure, ImageArg, ImageIn};
use crate::{result, ModelError};

#[pyclass(frozen, module = "pyimlove._core")]
pub struct Registrar {
    dir: PathBuf,
    threads: usize,
    name: String,
    idle: Mutex<Vec<Graphs>>,
    loads: AtomicUsize,
}

fn panic_message(panic: &(dyn std::any::Any + Send)) -> String {
    let text = panic.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| panic.downcast_ref::<String>().cloned());
    imlove::error::one_line(text.unwrap_or_else(|| "a panic".into()))
}

fn model_err(e: imlove::model::ModelError) -> PyErr {
    ModelError::new_err(e.to_string())
}

impl Registrar {
    /// An idle copy of the model, loading one when none is idle (no GIL held).
    fn take(&self) -> Result<Graphs, imlove::model::ModelError> {
        let idle = self.idle.lock().unwrap_or_else(|e| e.into_inner()).pop();
        match idle {
            Some(g) => Ok(g),
            None => {
                let g = Graphs::load(&self.dir, self.threads)?;
                self.loads.fetch_add(1, Ordering::Relaxed);
                Ok(g)
            }
        }
    }

    fn give_back(&self, g: Graphs) {
        self.idle.lock().unwrap_or_else(|e| e.into_inner()).push(g);
    }
}

#[pymethods]
impl Registrar {
    /// Loads the model in `model` (a folder) with `threads` ONNX Runtime intra-op threads.
    #[new]
    #[pyo3(signature = (model, threads = 2))]
    fn new(py: Python<'_>, model: PathBuf, threads: usize) -> PyResult<Registrar> {
        let graphs = py.detach(|| Graphs::load(&model, threads)).map_err(model_err)?;
        let name = graphs.manifest.model.clone();
        Ok(Registrar { dir: model, threads, name, idle: Mutex::new(vec![graphs]), loads: AtomicUsize::new(1) })
    }

    /// The model folder.
    #[getter]
    fn model_dir(&self) -> PathBuf {
        self.dir.clone()
    }

    /// The model's name (its manifest's).
    #[getter]
    fn model_name(&self) -> String {
        self.name.clone()
    }

    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    /// How many copies of the model this object has loaded (1 unless calls overlapped).
    #[getter]
    fn loads(&self) -> usize {
        self.loads.load(Ordering::Relaxed)
    }

    /// Registers one pair; `p`, `q`: a PLY path or `(points float32 N x 3, colours or None)`;
    /// `image`: a path or H x W x 3 uint8 pixels; `options`: register's options by name.
    #[pyo3(signature = (p, q, image, options = None))]
    fn register<'py>(
        &self,
        py: Python<'py>,
        p: CloudArg<'py>,
        q: CloudArg<'py>,
        image: ImageArg<'py>,
        options: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let o = options::parse(options)?;
        let (p, q, image) = (CloudIn::from_arg("P", p)?, CloudIn::from_arg("Q", q)?, ImageIn::from_arg(image)?);
        let out = py.detach(|| {
            let mut graphs = self.take().map_err(|e| Failure::Model(e.to_string()))?;
            // A panic (a bug) becomes an exception, and the model copy it left is dropped.
            match std::panic::catch_unwind(AssertUnwindSafe(|| pair::register(&mut graphs, p, q, image, &o))) {
                Ok(r) => {
                    self.give_back(graphs);
                    r
                }
                Err(panic) => Err(Failure::Model(format!("internal error, please report it: {}", panic_message(&*panic)))),
            }
        });
        match out {
            Ok(r) => result::to_dict(py, &r),
            Err(Failure::Input(m)) => Err(crate::ImloveError::new_err(m)),
            Err(Failure::Model(m)) => Err(ModelError::new_err(m)),
        }
    }
}
