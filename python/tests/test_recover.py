"""A checkpoint recovered from exported graphs holds the network's own weights."""

import json
import os

import pytest
import torch

from imlove.config import PRESETS
from imlove.export import build_manifest, export_graphs
from imlove.model import ImLoveNet
from imlove.recover import RecoveryError, recover, verify


def _shipped(tmp_path, net):
    specs = export_graphs(net, str(tmp_path))
    (tmp_path / "manifest.json").write_text(json.dumps(build_manifest(net.cfg, specs, str(tmp_path), "t")))


def test_recovered_weights_equal_the_exported_ones(tmp_path):
    torch.manual_seed(3)
    net = ImLoveNet(PRESETS["tiny"].replace(use_image=False), pretrained=False).eval()
    with torch.no_grad():  # weights away from their initialisation, biases and norms included
        for p in net.parameters():
            p.add_(0.1 * torch.randn_like(p))
    _shipped(tmp_path, net)

    got, info = recover(str(tmp_path))
    assert verify(got, str(tmp_path)) > 20
    want, have = net.state_dict(), got.state_dict()
    compared = 0
    for k, v in want.items():
        if k in info["missing"] or not v.is_floating_point():
            continue
        assert torch.equal(v, have[k]), k
        compared += 1
    # every trained parameter is in some graph; only statistics no graph uses may be missing
    params = {k for k, _ in net.named_parameters()}
    assert not params & set(info["missing"]), sorted(params & set(info["missing"]))
    assert compared >= len(params)


def test_verify_catches_a_changed_weight(tmp_path):
    # a fresh network: equal norm weights, which the exporter merges into one initializer
    torch.manual_seed(4)
    _shipped(tmp_path, ImLoveNet(PRESETS["tiny"].replace(use_image=False), pretrained=False).eval())
    got, _ = recover(str(tmp_path))
    with torch.no_grad():
        next(got.fusion.parameters()).add_(1e-3)
    with pytest.raises(RecoveryError):
        verify(got, str(tmp_path))


def test_a_model_with_an_image_encoder_is_refused(tmp_path):
    _shipped(tmp_path, ImLoveNet(PRESETS["tiny"].replace(use_image=True), pretrained=False).eval())
    with pytest.raises(RecoveryError, match="image encoder"):
        recover(str(tmp_path))


def test_the_shipped_image_less_model_is_recovered():
    model = os.path.join(os.path.dirname(__file__), "..", "..", "models", "imlove-kitchen-b")
    got, info = recover(model)
    assert info["recovered"] > 90 and verify(got, model) > 100
