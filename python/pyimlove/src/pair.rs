//! One pair's way through the library, as `imlove register` takes it (`src/cli/register.rs`):
//! the clouds (read from PLY or given as arrays) with the checks of `pipeline::inputs`, the image,
//! the unit, the voxel check, `register_pair`, and the report `register --json` prints. The
//! arrays are copied into owned inputs while the GIL is held; everything after that runs without it.

use std::path::{Path, PathBuf};
use std::time::Instant;

use imlove::geometry::units::{scaled, Unit};
use imlove::geometry::PointCloud;
use imlove::io::image::{read_rgb, rgb_from_pixels};
use imlove::io::ply::{colour_from_unit, read_ply};
use imlove::model::Graphs;
use imlove::pipeline::inputs::{check_voxelised, usable_cloud};
use imlove::pipeline::report::report_json;
use imlove::pipeline::units::{in_metres, resolve_units, UnitsUsed};
use imlove::pipeline::{register_pair, PairResult};
use numpy::{PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::options::Options;
use crate::ImloveError;

/// A cloud as Python hands it over: a PLY path, or `(points, colours or None)` arrays.
#[derive(FromPyObject)]
pub enum CloudArg<'py> {
    Path(PathBuf),
    Arrays(PyReadonlyArray2<'py, f32>, Option<ColoursArg<'py>>),
}

/// Colours as bytes (0..255) or as floats in 0..1 (Open3D's), converted as PLY float colours are.
#[derive(FromPyObject)]
pub enum ColoursArg<'py> {
    Bytes(PyReadonlyArray2<'py, u8>),
    Unit(PyReadonlyArray2<'py, f64>),
}

/// The image: a path, or H x W x 3 bytes.
#[derive(FromPyObject)]
pub enum ImageArg<'py> {
    Path(PathBuf),
    Pixels(PyReadonlyArray3<'py, u8>),
}

/// A cloud, owned: still to be read, or given (named `P` or `Q` in messages).
pub enum CloudIn {
    File(PathBuf),
    Given(PathBuf, PointCloud),
}

pub enum ImageIn {
    File(PathBuf),
    Pixels { width: u32, height: u32, bytes: Vec<u8> },
}

fn bad_cloud(name: &str, detail: String) -> PyErr {
    ImloveError::new_err(imlove::Error::cloud(Path::new(name), detail).to_string())
}

impl CloudIn {
    /// `arg` copied out of Python's memory (`name`: `P` or `Q`).
    pub fn from_arg(name: &str, arg: CloudArg<'_>) -> PyResult<CloudIn> {
        let (points, colours) = match arg {
            CloudArg::Path(p) => return Ok(CloudIn::File(p)),
            CloudArg::Arrays(points, colours) => (points, colours),
        };
        let shape = points.shape();
        if shape[1] != 3 {
            return Err(bad_cloud(name, format!("expected an N x 3 array of points, got shape ({}, {})", shape[0], shape[1])));
        }
        let flat: Vec<f32> = points.as_array().iter().copied().collect();
        let pts: Vec<[f32; 3]> = flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let colours: Option<Vec<u8>> = match &colours {
            None => None,
            Some(c) => {
                let cs = match c {
                    ColoursArg::Bytes(a) => a.shape(),
                    ColoursArg::Unit(a) => a.shape(),
                };
                if cs != [pts.len(), 3] {
                    return Err(bad_cloud(
                        name,
                        format!("colours of shape ({}, {}) for {} points, expected ({}, 3)", cs[0], cs[1], pts.len(), pts.len()),
                    ));
                }
                Some(match c {
                    ColoursArg::Bytes(a) => a.as_array().iter().copied().collect(),
                    ColoursArg::Unit(a) => a.as_array().iter().map(|&v| colour_from_unit(v)).collect(),
                })
            }
        };
        let cloud = match colours {
            None => PointCloud::new(pts),
            Some(c) => PointCloud::with_colors(pts, c.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()),
        };
        Ok(CloudIn::Given(PathBuf::from(name), cloud))
    }

    /// The name in messages: the file, or `P` / `Q`.
    fn name(&self) -> &Path {
        match self {
            CloudIn::File(p) | CloudIn::Given(p, _) => p,
        }
    }
}

impl ImageIn {
    pub fn from_arg(arg: ImageArg<'_>) -> PyResult<ImageIn> {
        match arg {
            ImageArg::Path(p) => Ok(ImageIn::File(p)),
            ImageArg::Pixels(a) => {
                let s = a.shape();
                let bad = || ImloveError::new_err(format!("image: bad image: {}x{}x{} is too large", s[1], s[0], s[2]));
                if s[2] != 3 {
                    return Err(ImloveError::new_err(format!(
                        "image: bad image: expected an H x W x 3 array, got shape ({}, {}, {})",
                        s[0], s[1], s[2]
                    )));
                }
                let width = u32::try_from(s[1]).map_err(|_| bad())?;
                let height = u32::try_from(s[0]).map_err(|_| bad())?;
                Ok(ImageIn::Pixels { width, height, bytes: a.as_array().iter().copied().collect() })
            }
        }
    }
}

/// Why a pair failed: its inputs (`ImloveError`) or the model (`ModelError`).
pub enum Failure {
    Input(String),
    Model(String),
}

impl From<imlove::Error> for Failure {
    fn from(e: imlove::Error) -> Failure {
        Failure::Input(e.to_string())
    }
}

/// Everything a registered pair hands back to Python.
pub struct Registered {
    pub result: PairResult,
    pub units: UnitsUsed,
    pub report: serde_json::Value,
    /// What the CLI logs, with a level: dropped points (`warning`), the unit when not metres or
    /// given (`info`).
    pub notes: Vec<(&'static str, String)>,
    pub dropped: (usize, usize),
    /// Reading the inputs and registering, seconds.
    pub seconds: f64,
}

impl Registered {
    /// `points` (the network's, metres) in the clouds' own unit, as `--masks` writes them.
    pub fn own_unit(&self, points: &[[f32; 3]]) -> Vec<[f32; 3]> {
        match self.units.unit {
            Unit::M => points.to_vec(),
            u => scaled(&PointCloud::new(points.to_vec()), 1.0 / u.metres()).points,
        }
    }
}

fn read(c: CloudIn) -> Result<(PathBuf, PointCloud), Failure> {
    Ok(match c {
        CloudIn::File(path) => {
            let cloud = read_ply(&path)?;
            (path, cloud)
        }
        CloudIn::Given(name, cloud) => (name, cloud),
    })
}

/// Registers one pair with `graphs` (no Python inside: runs without the GIL).
pub fn register(graphs: &mut Graphs, p: CloudIn, q: CloudIn, image: ImageIn, o: &Options) -> Result<Registered, Failure> {
    let t0 = Instant::now();
    let (pname, qname) = (p.name().to_path_buf(), q.name().to_path_buf());
    let (pn, p) = read(p)?;
    let p = usable_cloud(&pn, p)?;
    let (qn, q) = read(q)?;
    let q = usable_cloud(&qn, q)?;
    let img = match image {
        ImageIn::File(path) => read_rgb(&path)?,
        ImageIn::Pixels { width, height, bytes } => rgb_from_pixels(Path::new("image"), width, height, bytes)?,
    };
    let mut notes: Vec<(&str, String)> = [p.note(&pname), q.note(&qname)].into_iter().flatten().map(|n| ("warning", n)).collect();
    let units = resolve_units(&p.cloud, &q.cloud, o.units)
        .map_err(|e| Failure::Input(format!("{} and {}: {e}", pname.display(), qname.display())))?;
    let (pm, qm) = in_metres(&p.cloud, &q.cloud, &units);
    check_voxelised(&pname, &pm, o.pipeline.voxel)?;
    check_voxelised(&qname, &qm, o.pipeline.voxel)?;
    if units.unit != Unit::M || !units.detected {
        notes.push(("info", units.describe()));
    }
    let result = register_pair(graphs, &pm, &qm, Some(&img), &o.pipeline).map_err(|e| Failure::Model(e.to_string()))?;
    let report = report_json(&result, &units, &o.pipeline);
    Ok(Registered { result, units, report, notes, dropped: (p.dropped, q.dropped), seconds: t0.elapsed().as_secs_f64() })
}
