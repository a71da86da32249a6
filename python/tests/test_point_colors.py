"""A model with point colours (the imlove-kitchen-rgb recipe at test sizes, random weights) run by the Rust CLI
against PyTorch: the CLI's per-point frustum probabilities (`register --masks`) and the network's
transform (`--json`'s network_T) match PyTorch's on coloured clouds, and on a cloud without colours
(the all-zero colour features); and colours change the outcome, so a CLI that dropped them fails.

The binary is taken from $IMLOVE_BIN or <repo>/target/release/imlove; without it the test is skipped.
"""

import json
import os
import subprocess

import numpy as np
import pytest
import torch
from PIL import Image

from imlove.config import load_config
from imlove.data import load_image, normalise_image
from imlove.export import build_manifest, export_graphs
from imlove.indices import cloud_inputs
from imlove.infer import register
from imlove.model import ImLoveNet
from imlove.ply import write_ply

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
N = 256
# What Rust and PyTorch may differ by: per-point probabilities and the transform's entries
# (the ONNX graphs agree with PyTorch to ~1e-6 here; the Rust parity test allows 1e-3 on T).
PROB_TOL = 1e-4
T_TOL = 1e-3


def _binary():
    b = os.environ.get("IMLOVE_BIN") or os.path.join(REPO, "target", "release", "imlove")
    if not os.path.isfile(b):
        pytest.skip("Rust binary not found (set IMLOVE_BIN or build target/release/imlove)")
    return b


def _cfg():
    # cpu-rgb (ppf with normals, point colours, the after-registration head) at the tiny preset's sizes
    return load_config("imlove-kitchen-rgb").replace(num_points=N, channels=32, image_width=64, image_height=48,
                                                     sa_mlps=[[16, 32], [32, 32], [32, 64]], knn=[8, 8, 8],
                                                     attn_heads=2, min_points_frustum=32, min_points_overlap=16)


def _scene(rng):
    """A room corner in front of the camera (P), the same corner moved a little with other points (Q),
    each with smoothly varying colours; an image of the model's size."""
    def corner(n):
        u, v = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
        side = rng.integers(0, 3, n)
        pts = np.stack([np.where(side == 0, -1.0, u), np.where(side == 1, -0.8, v),
                        np.where(side == 2, 3.0, 2.0 + 0.5 * (u + v))], 1)
        return pts + rng.normal(scale=0.01, size=pts.shape)

    P = corner(220).astype(np.float32)
    a = np.deg2rad(8.0)
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    Q = (corner(240) @ R.T + [0.1, 0.0, 0.05]).astype(np.float32)

    def colours(X):
        c = np.stack([(X[:, 0] + 1) * 120, (X[:, 1] + 1) * 120, (X[:, 2] - 1.5) * 100], 1)
        return np.clip(c + rng.normal(scale=20, size=c.shape), 0, 255).astype(np.uint8)

    image = rng.integers(0, 256, size=(48, 64, 3), dtype=np.uint8)
    return P, colours(P), Q, colours(Q), image


def _read_masks(path):
    """The float properties of the CLI's binary little-endian masks PLY."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    n = next(int(line.split()[2]) for line in header if line.startswith("element vertex"))
    types = {"float": "<f4", "uchar": "u1"}
    dt = np.dtype([(line.split()[2], types[line.split()[1]]) for line in header if line.startswith("property")])
    return np.frombuffer(data, dtype=dt, count=n, offset=end)


def _rust(b, model, tmp, name, P, cP, Q, cQ, image_path):
    d = tmp / name
    d.mkdir()
    write_ply(d / "P.ply", P, cP)
    write_ply(d / "Q.ply", Q, cQ)
    args = [b, "-q", "register", str(d / "P.ply"), str(d / "Q.ply"), str(image_path), "--model", str(model),
            "--voxel", "0", "--estimator", "soft", "--threads", "1", "--json", "--masks", str(d / "masks")]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    report = json.loads(out)
    return (_read_masks(d / "masks" / "P_masks.ply")["frustum"].astype(np.float64),
            _read_masks(d / "masks" / "Q_masks.ply")["frustum"].astype(np.float64),
            np.array(report["network_T"], np.float64))


def _torch(net, P, cP, Q, cQ, image):
    r = register(net, P, Q, cloud_inputs(P, net.cfg, cP), cloud_inputs(Q, net.cfg, cQ), image)
    return r.frustum_prob_p, r.frustum_prob_q, r.T


def test_rust_feeds_point_colours_like_pytorch(tmp_path):
    b = _binary()
    torch.manual_seed(0)
    net = ImLoveNet(_cfg(), pretrained=False).eval()
    model = tmp_path / "model"
    specs = export_graphs(net, str(model))
    net.eval()  # torch.onnx.export leaves each exported wrapper's submodule in training mode
    man = build_manifest(net.cfg, specs, str(model), "colours-test")
    assert man["points"]["point_colors"] is True
    assert "colors" in [i["name"] for i in man["graphs"]["point_encoder"]["inputs"]]
    with open(model / "manifest.json", "w") as f:
        json.dump(man, f)

    rng = np.random.default_rng(0)
    P, cP, Q, cQ, img_u8 = _scene(rng)
    Image.fromarray(img_u8).save(tmp_path / "I.png")
    u8, _ = load_image(tmp_path / "I.png", 64, 48)
    image = normalise_image(u8)

    def close(rust, ref):
        (rp, rq, rT), (tp, tq, tT) = rust, ref
        return max(np.abs(rp - tp).max(), np.abs(rq - tq).max()), np.abs(rT - tT).max()

    # Coloured clouds: Rust and PyTorch agree.
    coloured = _rust(b, model, tmp_path, "coloured", P, cP, Q, cQ, tmp_path / "I.png")
    dp, dT = close(coloured, _torch(net, P, cP, Q, cQ, image))
    assert dp <= PROB_TOL and dT <= T_TOL, (dp, dT)
    # Clouds without colours: the all-zero colour features on both sides.
    plain = _rust(b, model, tmp_path, "plain", P, None, Q, None, tmp_path / "I.png")
    dp, dT = close(plain, _torch(net, P, None, Q, None, image))
    assert dp <= PROB_TOL and dT <= T_TOL, (dp, dT)
    # Colours matter: the coloured run is far from PyTorch without colours and from PyTorch with
    # other colours (so a CLI that dropped or garbled them would fail above).
    other = (255 - cP, 255 - cQ)
    for ref in (_torch(net, P, None, Q, None, image), _torch(net, P, other[0], Q, other[1], image)):
        dp, dT = close(coloured, ref)
        assert dp > 100 * PROB_TOL and dT > 100 * T_TOL, (dp, dT)
    # and the same clouds with other colours give other probabilities through Rust too.
    recoloured = _rust(b, model, tmp_path, "recoloured", P, other[0], Q, other[1], tmp_path / "I.png")
    assert np.abs(recoloured[0] - coloured[0]).max() > 100 * PROB_TOL

    # A manifest without the point_colors key (written before it existed) is of a model without
    # colours: for this model the CLI refuses it at load, naming the mismatch.
    del man["points"]["point_colors"]
    with open(model / "manifest.json", "w") as f:
        json.dump(man, f)
    with pytest.raises(subprocess.CalledProcessError) as e:
        _rust(b, model, tmp_path, "old-manifest", P, cP, Q, cQ, tmp_path / "I.png")
    assert "point_colors is false but the point encoder takes colours" in e.value.stderr
