"""Every bad input or option is a Python exception with a one-line message (the CLI's where the
CLI has one), never a crash: bad shapes, NaN, too few points, identical points, too few after
voxel averaging, two units, small or bad images, missing files, bad options, a missing model."""

import numpy as np
import pytest
from pyimlove_example import I, P, Q, run_cli

import pyimlove
from imlove.ply import write_ply

GOOD = np.random.default_rng(0).uniform(0, 3, size=(500, 3)).astype(np.float32)
IMG = np.zeros((48, 64, 3), np.uint8)


def raises(registrar, match, p=GOOD, q=GOOD, image=IMG, error=pyimlove.ImloveError, **options):
    with pytest.raises(error) as e:
        registrar.register(p, q, image, **options)
    message = str(e.value)
    assert "\n" not in message and match in message, message
    return message


@pytest.mark.parametrize("points, shape", [
    (np.zeros((40, 2), np.float32), "(40, 2)"),
    (np.zeros(120, np.float32), "(120)"),
    (np.array([["a", "b", "c"]] * 40), "(40, 3)"),
])
def test_bad_shapes(registrar, points, shape):
    m = raises(registrar, "P: bad point cloud: expected an N x 3 array of points, got shape " + shape, p=points)
    assert isinstance(pyimlove.ImloveError(m), ValueError)


def test_bad_colours(registrar):
    raises(registrar, "Q: bad point cloud: colours of shape (10, 3)", q=(GOOD, np.zeros((10, 3), np.uint8)))


def test_nan_and_too_few_points(registrar):
    raises(registrar, "P: bad point cloud: 0 usable points, at least 32 are needed", p=np.full((100, 3), np.nan))
    raises(registrar, "Q: bad point cloud: 31 usable points, at least 32 are needed", q=GOOD[:31])
    with_inf = GOOD[:40].copy()
    with_inf[:9, 0] = np.inf
    raises(registrar, "P: bad point cloud: 31 usable points", p=with_inf)


def test_identical_points_and_voxel_averaging(registrar):
    raises(registrar, "P: bad point cloud: all points are identical", p=np.ones((50, 3)))
    tiny = (GOOD * 0.001).astype(np.float32)  # 3 mm across: one voxel at 2.5 cm
    raises(registrar, "Q: bad point cloud: 1 points after voxel averaging at 0.025 m (of 500 read)", q=tiny, units="m")


def test_two_units(registrar):
    raises(registrar, "P and Q: P looks like m", q=GOOD * 1000)


def test_bad_images(registrar):
    raises(registrar, "image: bad image: 20x40 pixels, at least 32 on each side are needed",
           image=np.zeros((40, 20, 3), np.uint8))
    raises(registrar, "image: bad image: expected an H x W x 3 uint8 array, got shape (48, 64, 3) and dtype float64",
           image=np.zeros((48, 64, 3)))
    raises(registrar, "image: bad image: expected an H x W x 3 uint8 array, got shape (48, 64, 2)",
           image=np.zeros((48, 64, 2), np.uint8))
    raises(registrar, f"{P}: bad image: not an image in a known format", image=P)


def test_missing_files(registrar, tmp_path):
    missing = str(tmp_path / "none.ply")
    raises(registrar, f"{missing}: No such file", p=missing)
    raises(registrar, f"{missing}: No such file", image=missing)


def test_file_messages_are_the_clis(registrar, tmp_path):
    small = str(tmp_path / "small.ply")
    write_ply(small, GOOD[:20])
    tiny_image = str(tmp_path / "tiny.png")
    from PIL import Image
    Image.fromarray(np.zeros((16, 16, 3), np.uint8)).save(tiny_image)
    for args in ((small, Q, I), (P, Q, tiny_image)):
        code, _, err = run_cli("register", *args, "-q")
        assert code == 1
        with pytest.raises(pyimlove.ImloveError) as e:
            registrar.register(*args)
        assert err.strip() == f"error: {e.value}"


@pytest.mark.parametrize("options, match", [
    ({"refine": "fast"}, "refine: 'fast' is not one of none, icp"),
    ({"features": 3}, "features: 3 is not one of both, learned, fpfh"),
    ({"selection": "per_set"}, "selection: 'per_set' is not one of pooled, per-set, balanced, overlap, verified"),
    ({"units": "km"}, "units: 'km' is not one of auto, m, cm, mm"),
    ({"ransac_confidence": 1.5}, "ransac_confidence: 1.5 is not a fraction in (0, 1]"),
    ({"overlap_guide": 0}, "overlap_guide: 0 is not a fraction in (0, 1]"),
    ({"match_samples": 9}, "match_samples: 9 is not in 1..=8"),
    ({"ransac_iterations": -1}, "ransac_iterations: -1 is not a number of iterations >= 0"),
    ({"voxel": float("nan")}, "voxel: nan is not a voxel size >= 0 (metres)"),
    ({"icp_voxel": "1cm"}, "icp_voxel: '1cm' is not a voxel size >= 0 (metres)"),
])
def test_bad_options(registrar, options, match):
    raises(registrar, match, **options)


def test_unknown_option_is_a_type_error(registrar):
    raises(registrar, "unknown option 'voxels' (the options: voxel, estimator,", error=TypeError, voxels=0.05)


def test_a_missing_model(tmp_path):
    with pytest.raises(pyimlove.ModelError, match="does not exist"):
        pyimlove.Registrar(model=tmp_path / "no-model")
