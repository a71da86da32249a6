"""The packed copy of triplets (imlove.pack) that travels to a GPU machine: the loader reads it into the
arrays of the folder it came from (a subset of points with their own labels and colours), training runs
on it, and a run asked for an accelerator that is not there stops with a one-line error."""
import json
import os

import numpy as np
import pytest
import torch

from imlove.config import PRESETS


@pytest.fixture(scope="module")
def packed(triplets, tmp_path_factory):
    from imlove import pack

    out = tmp_path_factory.mktemp("pack")
    pack.main(["--data", triplets, "--out", str(out), "--points", "300", "--limit", "4", "--config", "tiny"])
    assert not os.path.exists(out / ".probe")
    return str(out / os.path.basename(os.path.normpath(triplets)))


def _match(sub, full):
    """For each row of `sub` the index of the nearest row of `full`, and that distance."""
    d = np.linalg.norm(sub[:, None, :].astype(np.float64) - full[None, :, :], axis=2)
    return d.argmin(1), d.min(1)


def test_packed_triplet_is_a_labelled_subset_of_its_folder(triplets, packed):
    from imlove.data import Triplet, list_triplets

    cfg = PRESETS["tiny"].replace(point_colors=True)
    man = json.load(open(os.path.join(packed, "manifest.json")))
    assert len(man["triplets"]) == 4 and man["points"] == 300
    by_name = {os.path.basename(f): f for f in list_triplets(triplets)}
    for f in list_triplets(packed):
        t = Triplet(f, cfg)
        src = Triplet(by_name[t.name], cfg)
        np.testing.assert_array_equal(t.T, src.T)
        assert t.full_size == src.full_size and t.meta == src.meta
        for key in ("P", "Q", "PI"):
            sub, full = getattr(t, key), getattr(src, key)
            assert len(sub) == min(300, len(full))
            idx, dist = _match(sub, full)
            box = full.max(0) - full.min(0)
            assert dist.max() <= np.linalg.norm(box) / 65535.0, key   # uint16 over the bounding box
            assert len(np.unique(idx)) == len(idx), key                 # a subset, no point twice
            if key == "PI":
                np.testing.assert_array_equal(t.PI_pixels, src.PI_pixels[idx])
                np.testing.assert_array_equal(t.PI_rgb, src.PI_rgb[idx])
            else:
                for lab in ("frustum", "overlap"):
                    np.testing.assert_array_equal(getattr(t, f"{key}_{lab}"), getattr(src, f"{key}_{lab}")[idx])
                np.testing.assert_array_equal(getattr(t, f"{key}_rgb"), getattr(src, f"{key}_rgb")[idx])
        assert t.image.shape == src.image.shape
        # JPEG of quality 95: the same picture within a few grey levels
        assert np.abs(t.image.astype(int) - src.image.astype(int)).mean() < 4.0


def test_a_size_budget_thins_the_training_sets(triplets, tmp_path):
    from imlove import pack

    whole = str(tmp_path / "whole")
    pack.main(["--data", triplets, "--out", whole, "--points", "300", "--config", "tiny"])
    name = os.path.basename(os.path.normpath(triplets))
    n = len(json.load(open(os.path.join(whole, name, "manifest.json")))["triplets"])
    one = os.path.getsize(os.path.join(whole, name, os.listdir(os.path.join(whole, name))[0]))
    out = tmp_path / "fit"
    # room for the set once whole (--whole) and about half of it again (--data, thinned)
    pack.main(["--whole", triplets, "--data", triplets, "--out", str(out / "a"), "--points", "300", "--config",
               "tiny", "--max-mb", str((n * 1.5 * one) / 2**20)])
    kept = len(json.load(open(out / "a" / name / "manifest.json"))["triplets"])
    assert n >= 4 and 1 <= kept < n


def test_training_runs_on_a_pack_and_writes_cpu_checkpoints(packed, tmp_path):
    from imlove import train

    run = str(tmp_path / "run")
    train.main(["--config", "tiny", "--data", packed, "--val", packed, "--out", run, "--max-steps", "2",
                "--device", "auto", "--quiet"])
    m = json.load(open(os.path.join(run, "metrics.json")))
    assert m["steps"] == 2 and m["train_triplets"] == 4 and m["machine"]["device"] == "auto"
    ck = torch.load(os.path.join(run, "last.pt"), weights_only=False)   # no map_location needed
    assert all(v.device.type == "cpu" for v in ck["model"].values())


@pytest.mark.skipif(torch.cuda.is_available(), reason="a CUDA device is there")
def test_asking_for_a_missing_accelerator_fails_clearly(packed, tmp_path):
    from imlove import train

    with pytest.raises(SystemExit, match="--device cuda: PyTorch sees no CUDA device"):
        train.main(["--config", "tiny", "--data", packed, "--val", packed, "--out", str(tmp_path / "r"),
                    "--max-steps", "1", "--device", "cuda", "--quiet"])


def test_draws_prepared_in_processes_are_the_sequential_ones(packed):
    from imlove.data import Triplet, _draws_of, list_triplets, prefill_draws

    cfg = PRESETS["tiny"].replace(train_cached_draws=2, train_sampling="fps")
    ts = [Triplet(f, cfg) for f in list_triplets(packed)]
    prefill_draws(ts, cfg, 2, seed=7)
    for i, t in enumerate(ts):
        assert len(t.draws) == 2
        want = _draws_of((Triplet(t.folder, cfg), cfg, (7, i)))
        for got, ref in zip(t.draws, want):
            np.testing.assert_array_equal(got["ip"], ref["ip"])
            np.testing.assert_array_equal(got["idx_Q"]["normals"], ref["idx_Q"]["normals"])
    assert not np.array_equal(ts[0].draws[0]["ip"], ts[0].draws[1]["ip"])   # two draws, not one twice


def test_the_loader_does_not_import_the_packer():
    """imlove.data reads packed triplets through imlove.packed, the format below both: importing the loader
    does not import imlove.pack (which imports the loader)."""
    import subprocess
    import sys

    code = "import sys, imlove.data; sys.exit(1 if 'imlove.pack' in sys.modules else 0)"
    subprocess.run([sys.executable, "-c", code], check=True)

