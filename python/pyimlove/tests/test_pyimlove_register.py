"""pyimlove gives `imlove register`'s result: the same T (and report) as the CLI on the demo
example from paths, numpy arrays, Open3D-like clouds and a PIL image; the per-point masks; the
options."""

import ast
import os
import subprocess
import sys

import numpy as np
from PIL import Image
from pyimlove_example import REPO, I, P, Q

import pyimlove


def assert_same_T(result, cli_report):
    T_cli = np.array(cli_report["T"])
    assert result.T.shape == (4, 4) and result.T.dtype == np.float64
    assert np.max(np.abs(result.T - T_cli)) <= 1e-9, (result.T, T_cli)


def test_paths_give_the_clis_T_and_report(registrar, cli_report):
    r = registrar.register(P, Q, I)
    assert_same_T(r, cli_report)
    assert np.array_equal(r.T, np.array(cli_report["T"]))  # bit for bit
    assert np.array_equal(r.R, np.array(cli_report["R"])) and np.array_equal(r.t, np.array(cli_report["t"]))
    same = {k: v for k, v in r.report.items() if k != "timings_s"}
    assert same == {k: v for k, v in cli_report.items() if k != "timings_s"}
    assert set(r.timings) == set(cli_report["timings_s"]) and r.timings["total"] > 0
    assert r.confidence == cli_report["confidence"] and r.units == "m"
    assert r.estimated_overlap == (cli_report["estimated_overlap"]["p"], cli_report["estimated_overlap"]["q"])
    assert r.seconds >= r.timings["total"]


def test_numpy_arrays_give_the_clis_T(registrar, cli_report, arrays):
    p, q, img = arrays
    r = registrar.register(p, q, img)
    assert np.array_equal(r.T, np.array(cli_report["T"]))
    # the masks: each cloud's network points (in the clouds' unit) with their probabilities
    for m in (r.p_masks, r.q_masks):
        assert m.points.ndim == 2 and m.points.shape[1] == 3 and m.points.dtype == np.float32
        assert m.frustum.shape == m.overlap.shape == (len(m.points),)
        assert ((m.frustum >= 0) & (m.frustum <= 1)).all() and ((m.overlap >= 0) & (m.overlap <= 1)).all()
    assert abs(float(np.mean(r.p_masks.overlap > 0.5)) - r.estimated_overlap[0]) < 0.05


class FakeOpen3DCloud:
    """What pyimlove reads of an `open3d.geometry.PointCloud`: `.points` and `.colors` (floats in 0..1)."""

    def __init__(self, points, colors=None):
        self.points = [tuple(map(float, row)) for row in points]  # Vector3dVector-like: rows of doubles
        self.colors = [] if colors is None else (np.asarray(colors, dtype=np.float64) / 255.0)


def test_open3d_like_clouds_and_a_pil_image_give_the_clis_T(registrar, cli_report, arrays):
    (pp, pc), (qp, qc), _ = arrays
    r = registrar.register(FakeOpen3DCloud(pp, pc), FakeOpen3DCloud(qp, qc), Image.open(I))
    assert_same_T(r, cli_report)
    # without colours, an Open3D cloud's `colors` is empty: the cloud goes in uncoloured
    arg = pyimlove._inputs.cloud_arg("P", FakeOpen3DCloud(pp[:40]))
    assert arg[0].shape == (40, 3) and arg[1] is None


def test_nan_points_are_dropped_with_a_warning(registrar, cli_report, arrays, caplog):
    (pp, pc), q, img = arrays
    bad = np.vstack([pp, np.full((5, 3), np.nan, np.float32)])
    r = registrar.register((bad, np.vstack([pc, np.zeros((5, 3), np.uint8)])), q, img)
    assert r.dropped == (5, 0)
    assert np.array_equal(r.T, np.array(cli_report["T"]))
    assert f"P: dropped 5 of {len(bad)} points with NaN or infinite coordinates" in caplog.text


def test_options_reach_the_pipeline(registrar):
    r = registrar.register(P, Q, I, estimator="soft", max_rotation=45, selection="per-set", units="m")
    assert r.report["estimator_kept"] == "soft"
    assert r.report["max_rotation_deg"] == 45 and r.report["selection"] == "per-set"
    assert r.report["units"]["detected"] is False


def test_the_options_are_the_librarys_and_the_stubs_name_them_all():
    defaults = pyimlove.default_options()
    assert list(defaults) == pyimlove.OPTION_NAMES
    # every option of the library's PipelineOptions is taken (`units` is the pair's, not the pipeline's)
    assert set(pyimlove._core.LIBRARY_OPTION_FIELDS) == set(pyimlove.OPTION_NAMES) - {"units"}
    stub = ast.parse(open(os.path.join(os.path.dirname(pyimlove.__file__), "__init__.pyi")).read())
    # the stub's Options names every option, and the three register functions take them
    options = next(n for n in stub.body if isinstance(n, ast.ClassDef) and n.name == "Options")
    assert [n.target.id for n in options.body if isinstance(n, ast.AnnAssign)] == pyimlove.OPTION_NAMES
    funcs = [n for n in ast.walk(stub) if isinstance(n, ast.FunctionDef) and n.name in ("register", "register_many")]
    assert len(funcs) == 3
    for f in funcs:
        assert f.args.kwarg is not None and ast.unparse(f.args.kwarg.annotation) == "Unpack[Options]", f.name
    named = set()
    for s in stub.body:
        if isinstance(s, ast.ImportFrom):
            named |= {n.asname or n.name for n in s.names}
        elif isinstance(s, (ast.FunctionDef, ast.ClassDef)):
            named.add(s.name)
        elif isinstance(s, ast.AnnAssign):
            named.add(s.target.id)
    assert set(pyimlove.__all__) <= named


def test_the_readers_read_as_the_cli(arrays):
    (pp, pc), _, img = arrays
    points, colours = pyimlove.read_ply(P)
    assert points.dtype == np.float32 and np.array_equal(points, pp) and np.array_equal(colours, pc)
    assert np.array_equal(pyimlove.read_image(I), img)


def test_a_one_line_python_c_registers_the_demo_from_arrays(cli_report):
    code = ("import pyimlove, numpy as np; d = 'examples/synthetic-room/'; "
            "r = pyimlove.register(pyimlove.read_ply(d + 'P.ply'), pyimlove.read_ply(d + 'Q.ply'), "
            "np.asarray(pyimlove.read_image(d + 'I.png'))); print(repr(r.T.tolist()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True).stdout
    assert ast.literal_eval(out.strip()) == cli_report["T"]

