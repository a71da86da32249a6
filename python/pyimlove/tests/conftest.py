"""Shared by pyimlove's tests: the CLI's report on the demo example, one registrar for the whole
session, and the example read into arrays as the CLI reads it (float32 points, uint8 colours and
pixels)."""

import json

import numpy as np
import pytest
from PIL import Image
from pyimlove_example import I, P, Q, run_cli

import pyimlove
from imlove.ply import read_ply


@pytest.fixture(scope="session")
def cli_report():
    """`imlove register P Q I --json` on the demo example."""
    code, out, err = run_cli("register", P, Q, I, "--json", "-q")
    assert code == 0, err
    return json.loads(out)


@pytest.fixture(scope="session")
def registrar():
    return pyimlove.Registrar()


@pytest.fixture(scope="session")
def arrays():
    """The example as arrays: (P points, P colours), (Q points, Q colours), the image's pixels."""
    (pp, pc), (qp, qc) = read_ply(P), read_ply(Q)
    assert pp.dtype == np.float32 and pc.dtype == np.uint8
    return (pp, pc), (qp, qc), np.asarray(Image.open(I).convert("RGB"))
