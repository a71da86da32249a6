"""A checkpoint recovered from exported graphs holds the network's own weights."""

import copy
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


def test_an_image_model_is_recovered_with_its_batch_norms_folded(tmp_path):
    torch.manual_seed(5)
    net = ImLoveNet(PRESETS["tiny"].replace(use_image=True), pretrained=False).eval()
    with torch.no_grad():  # batch-norm statistics and scales away from their defaults
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.normal_(0.0, 0.3)
                m.running_var.uniform_(0.5, 2.0)
                m.weight.uniform_(0.5, 1.5)
                m.bias.normal_(0.0, 0.3)
    _shipped(tmp_path, net)

    got, _ = recover(str(tmp_path))
    assert verify(got, str(tmp_path)) > 50
    # folded, the norms are not the trained ones, but the encoder computes the same maps
    assert not torch.equal(got.image_encoder.lat8[1].running_var, net.image_encoder.lat8[1].running_var)
    image = torch.randn(1, 3, net.cfg.model.image_height, net.cfg.model.image_width)
    net.eval(), got.eval()  # (exporting leaves the network in training mode)
    with torch.no_grad():
        want = net.image_encoder(image)
        for a, b in zip(want, got.image_encoder(image)):
            assert torch.allclose(a, b, atol=1e-5, rtol=1e-4)
        # in training mode (a batch of two images) the folded norms would normalise by batch
        # statistics; frozen, they compute the same maps there too
        two = torch.randn(2, 3, net.cfg.model.image_height, net.cfg.model.image_width)
        want = got.image_encoder(two)
        loose = copy.deepcopy(got).train()
        assert not torch.allclose(loose.image_encoder(two)[0], want[0], atol=1e-3)
        got.freeze_image_norms().train()
        assert got.training and got.image_encoder.training
        for a, b in zip(want, got.image_encoder(two)):
            assert torch.allclose(a, b, atol=1e-5, rtol=1e-4)


def test_the_shipped_image_less_model_is_recovered():
    model = os.path.join(os.path.dirname(__file__), "..", "..", "models", "imlove-kitchen-b")
    got, info = recover(model)
    assert info["recovered"] > 90 and verify(got, model) > 100


def test_the_shipped_default_image_model_is_recovered():
    model = os.path.join(os.path.dirname(__file__), "..", "..", "models", "imlove-kitchen-i6")
    got, info = recover(model)
    assert info["recovered"] > 150 and verify(got, model) > 200
