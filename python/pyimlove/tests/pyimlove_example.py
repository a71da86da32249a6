"""The demo example's paths and the CLI (the binary from $IMLOVE_BIN or
<repo>/target/release/imlove), for pyimlove's tests (a module of its own name, so that it never
meets the training package's tests' conftest)."""

import os
import subprocess

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
EXAMPLE = os.path.join(REPO, "examples", "synthetic-room")
P, Q, I = (os.path.join(EXAMPLE, n) for n in ("P.ply", "Q.ply", "I.png"))


def imlove_bin():
    b = os.environ.get("IMLOVE_BIN") or os.path.join(REPO, "target", "release", "imlove")
    if not (os.path.isfile(b) and os.access(b, os.X_OK)):
        pytest.skip("Rust binary not found (set IMLOVE_BIN or build target/release/imlove)")
    return b


def run_cli(*args):
    """`imlove ARGS`: (exit status, stdout, stderr)."""
    r = subprocess.run([imlove_bin(), *args], capture_output=True, text=True)
    return r.returncode, r.stdout, r.stderr
