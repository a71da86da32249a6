import numpy as np
import torch

from imlove.geometry import kabsch_np, kabsch_torch, random_rotation, registration_metrics, select


def test_kabsch_recovers_transform_and_no_reflection():
    rng = np.random.default_rng(0)
    R = random_rotation(rng, 90)
    t = rng.normal(size=3)
    x = rng.normal(size=(40, 3))
    y = x @ R.T + t
    w = rng.uniform(0.1, 1.0, 40)
    R1, t1 = kabsch_np(x, y, w)
    assert np.allclose(R1, R, atol=1e-9) and np.allclose(t1, t, atol=1e-9)
    R2, t2 = kabsch_torch(torch.from_numpy(x), torch.from_numpy(y), torch.from_numpy(w))
    assert np.allclose(R2.numpy(), R, atol=1e-6)
    # mirrored target: result must still be a rotation
    R3, _ = kabsch_np(x, x * np.array([1, 1, -1]), w)
    assert np.isclose(np.linalg.det(R3), 1.0)


def test_select_rule():
    p = np.array([0.9, 0.2, 0.6, 0.2, 0.1, 0.7])
    assert list(select(p, 0.5, 2)) == [0, 2, 5]
    assert list(select(p, 0.5, 4)) == [0, 1, 2, 5]       # tie 0.2 at 1 and 3 -> lower index
    assert list(select(p, 0.95, 10)) == list(range(6))


def test_metrics_identity():
    m = registration_metrics([np.eye(4)], [np.eye(4)])
    assert m["registration_recall"] == 1.0 and m["mie_rot_deg"] == 0.0
