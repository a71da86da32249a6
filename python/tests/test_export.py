"""Exported ONNX graphs vs the PyTorch modules (max abs diff <= 1e-4), and the inference path."""

import numpy as np
import pytest
import torch

from imlove.config import PRESETS
from imlove.export import build_manifest, check_onnx, export_graphs, graph_specs
from imlove.indices import cloud_inputs
from imlove.infer import register
from imlove.model import ImLoveNet


def _net(use_image, seed=0):
    torch.manual_seed(seed)
    cfg = PRESETS["tiny"].replace(use_image=use_image)
    net = ImLoveNet(cfg).eval()
    # make batch norms non-trivial so the check is meaningful
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d) and m.weight.requires_grad:
                m.running_mean.uniform_(-0.2, 0.2)
                m.running_var.uniform_(0.5, 2.0)
    return net


@pytest.mark.parametrize("use_image", [True, False])
def test_onnx_matches_torch(tmp_path, use_image):
    net = _net(use_image)
    specs = export_graphs(net, str(tmp_path))
    names = set(specs)
    graphs = {"point_encoder", "fusion", "overlap", "descriptors", "aligned_overlap"}
    assert names == (graphs | {"image_encoder"} if use_image else graphs)
    diffs = check_onnx(net, str(tmp_path), n_values=(None, 300))  # two different point counts (dynamic dims)
    assert len(diffs) == sum(len(s[2]) for s in specs.values())
    for k, d in diffs.items():
        assert d <= 1e-4, (k, d)
    man = build_manifest(net.cfg, specs, str(tmp_path), "t")
    assert man["uses_image"] == use_image and man["inference"]["iterations"] == 3


def test_paper_config_shapes():
    cfg = PRESETS["paper"]
    s = graph_specs(cfg)
    assert s["image_encoder"][1][0][2] == [1, 3, 480, 640]
    assert s["image_encoder"][2][0][2] == [1, 256, 60, 80]
    assert cfg.model.level_sizes() == [1500, 375, 94]


def test_register_identity_and_determinism():
    net = _net(True)
    rng = np.random.default_rng(0)
    P = rng.normal(size=(256, 3)).astype(np.float32)
    idx = cloud_inputs(P, net.cfg)
    img = rng.normal(size=(1, 3, net.cfg.model.image_height, net.cfg.model.image_width)).astype(np.float32)
    r1 = register(net, P, P, idx, idx, img)
    r2 = register(net, P, P, idx, idx, img)
    assert np.array_equal(r1.T, r2.T)
    T = r1.T
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    assert np.isclose(np.linalg.det(T[:3, :3]), 1.0)
    assert r1.direction in ("p_to_q", "q_to_p")
    assert len(r1.directions["p_to_q"].iterations) == 3


def test_overlap_evidence_is_the_log_sum_exp_of_the_similarities():
    net = _net(False)
    om = net.overlap
    torch.manual_seed(1)
    d = torch.nn.functional.normalize(torch.randn(1, 50, 16), dim=-1)
    e = torch.nn.functional.normalize(torch.randn(1, 70, 16), dim=-1)
    sim = d @ e.transpose(1, 2)
    got = om._evidence(sim)
    best = sim.max(dim=2, keepdim=True)[0]
    want = om.temperature * torch.logsumexp(sim / om.temperature, dim=2, keepdim=True) - best
    assert torch.allclose(got[..., :1], best) and torch.allclose(got[..., 1:], want, atol=1e-6)
    # and the after-registration head on the overlap graph's head inputs is the head on the fused features
    fp, fq, near_p, near_q = torch.randn(1, 40, 32), torch.randn(1, 30, 32), torch.rand(1, 40, 1), torch.rand(1, 30, 1)
    hp, hq, _, _ = om.head_inputs(fp, fq)
    for a, b in zip(om.aligned_from_heads(hp, hq, near_p, near_q), om.aligned_logits(fp, fq, near_p, near_q)):
        assert torch.equal(a, b)
