"""Shared by the tests: one torch thread, and `triplets`: synthetic triplets made by the Rust CLI
(`imlove synth` + `imlove make-triplets`). The binary is taken from $IMLOVE_BIN or
<repo>/target/release/imlove; without it the tests that need triplets are skipped."""
import json
import os
import subprocess

import pytest
import torch

torch.set_num_threads(1)

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def _bin():
    b = os.environ.get("IMLOVE_BIN") or os.path.join(REPO, "target", "release", "imlove")
    return b if os.path.isfile(b) and os.access(b, os.X_OK) else None


@pytest.fixture(scope="module")
def triplets(tmp_path_factory):
    b = _bin()
    if b is None:
        pytest.skip("Rust binary not found (set IMLOVE_BIN or build target/release/imlove); "
                    "no synthetic triplets to train on")
    root = tmp_path_factory.mktemp("synth")
    seq, out = root / "seq", root / "triplets"
    subprocess.run([b, "-q", "synth", "--out", str(seq), "--seed", "3", "--frames", "30", "--width", "160",
                    "--height", "120", "--deg-per-frame", "1.0"], check=True, capture_output=True)
    subprocess.run([b, "-q", "make-triplets", "--root", str(seq), "--out", str(out), "--gap", "10", "--stride", "5",
                    "--jobs", "1"], check=True, capture_output=True)
    assert json.load(open(out / "manifest.json"))["format"] == "imlove-triplets"
    return str(out)


