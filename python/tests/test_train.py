"""Tiny training run on synthetic triplets made by the Rust CLI (the `triplets` fixture of conftest.py)."""
import json
import os
import shutil

import numpy as np
import torch

from imlove.config import PRESETS


def test_loss_falls_on_synthetic_triplets(triplets):
    from imlove.data import Triplet, list_triplets, make_sample
    from imlove.losses import forward_loss
    from imlove.model import ImLoveNet

    torch.manual_seed(0)
    cfg = PRESETS["tiny"].replace(aug_rotation_deg=0.0)
    ts = [Triplet(f, cfg) for f in list_triplets(triplets)[:2]]
    rng = np.random.default_rng(0)
    batch = [make_sample(t, cfg, rng, train=True) for t in ts]
    net = ImLoveNet(cfg).train()
    opt = torch.optim.Adam(net.param_groups(cfg))
    losses, sup = [], []
    for i in range(30):
        out = forward_loss(net, batch, np.random.default_rng(i))
        opt.zero_grad()
        out["loss"].backward()
        opt.step()
        losses.append(float(out["loss"].detach()))
        # the supervised terms with a fixed number of classes; the total also holds the matching CE, whose
        # candidate set (predicted overlap points) grows while the overlap head learns, so it is not monotone
        sup.append(out["L_F"] + out["ce_frustum_src"] + out["ce_overlap"])
    assert np.isfinite(losses).all()
    assert np.mean(sup[-4:]) < 0.8 * np.mean(sup[:4]), sup


def test_train_cli_resume_and_export(triplets, tmp_path):
    from imlove import export, train

    run = str(tmp_path / "run")
    train.main(["--config", "tiny", "--data", triplets, "--val", triplets, "--out", run, "--max-steps", "2",
                "--limit", "4", "--quiet"])
    m = json.load(open(os.path.join(run, "metrics.json")))
    assert m["steps"] == 2 and "registration_recall" in m["last"] and "identity" in m
    train.main(["--config", "tiny", "--data", triplets, "--val", triplets, "--out", run, "--max-steps", "3",
                "--limit", "4", "--resume", "--quiet"])
    assert json.load(open(os.path.join(run, "metrics.json")))["steps"] == 3
    out = str(tmp_path / "model")
    first = list_first(triplets)
    export.main(["--checkpoint", os.path.join(run, "last.pt"), "--out", out, "--metrics",
                 os.path.join(run, "metrics.json"), "--parity-fixture", first, "--fixture-out", str(tmp_path / "fx")])
    man = json.load(open(os.path.join(out, "manifest.json")))
    assert set(man["graphs"]) == {"image_encoder", "point_encoder", "fusion", "overlap", "descriptors",
                                 "aligned_overlap"}
    assert os.path.exists(tmp_path / "fx" / "fixture.json")
    shutil.rmtree(run)


def test_train_cli_epochs_bound_the_run_across_resumes(triplets, tmp_path):
    """--epochs stops a run after that many epochs in all; a resumed run goes on to its new bound."""
    from imlove import train

    run = str(tmp_path / "run")
    common = ["--config", "tiny", "--data", triplets, "--val", triplets, "--out", run, "--steps-per-epoch", "1",
              "--limit", "4", "--quiet"]
    train.main(common + ["--epochs", "2"])
    m = json.load(open(os.path.join(run, "metrics.json")))
    assert (m["epochs"], m["steps"]) == (2, 2)
    train.main(common + ["--epochs", "3", "--resume"])
    m = json.load(open(os.path.join(run, "metrics.json")))
    assert (m["epochs"], m["steps"]) == (3, 3)
    assert [h["epoch"] for h in m["history"]] == [1, 2, 3]


def test_after_registration_head_learns_alone(triplets, tmp_path):
    """train --train-only aligned_overlap changes the head's weights and nothing else, and its loss
    L_A falls on a fixed batch with fixed simulated estimates."""
    from imlove import train
    from imlove.data import Triplet, list_triplets, make_sample
    from imlove.losses import aligned_only_loss
    from imlove.model import ImLoveNet

    base, head = str(tmp_path / "base"), str(tmp_path / "head")
    common = ["--config", "tiny", "--data", triplets, "--val", triplets, "--limit", "4", "--quiet"]
    train.main(common + ["--out", base, "--max-steps", "1"])
    train.main(common + ["--out", head, "--max-steps", "3", "--init", os.path.join(base, "last.pt"),
                         "--train-only", "aligned_overlap"])
    a = torch.load(os.path.join(base, "last.pt"), weights_only=False)["model"]
    b = torch.load(os.path.join(head, "last.pt"), weights_only=False)["model"]
    changed = {k for k in a if not torch.equal(a[k], b[k])}
    assert changed and all(k.startswith("overlap.aligned_head.") for k in changed), changed

    torch.manual_seed(0)
    cfg = PRESETS["tiny"]
    batch = [make_sample(Triplet(f, cfg), cfg, np.random.default_rng(0), train=True)
             for f in list_triplets(triplets)[:2]]
    net = ImLoveNet(cfg).eval()
    opt = torch.optim.Adam(net.overlap.aligned_head.parameters(), lr=1e-2)
    losses = []
    for _ in range(60):
        out = aligned_only_loss(net, batch, np.random.default_rng(1))
        opt.zero_grad()
        out["loss"].backward()
        opt.step()
        losses.append(float(out["loss"].detach()))
    assert np.mean(losses[-4:]) < 0.8 * np.mean(losses[:4]), losses


def list_first(root):
    from imlove.data import list_triplets
    return list_triplets(root)[0]
