import numpy as np

from imlove.indices import build_indices, fps, knn


def ref_fps(p, m):
    p = p.astype(np.float32)
    sel = [0]
    d = [np.float32(np.inf)] * len(p)
    for _ in range(1, m):
        last = p[sel[-1]]
        for j in range(len(p)):
            dx, dy, dz = p[j, 0] - last[0], p[j, 1] - last[1], p[j, 2] - last[2]
            dd = np.float32(np.float32(dx * dx + dy * dy) + dz * dz)
            d[j] = min(d[j], dd)
        best = 0
        for j in range(len(p)):
            if d[j] > d[best]:
                best = j
        sel.append(best)
    return np.array(sel)


def ref_knn(q, s, k):
    out = []
    for a in q.astype(np.float32):
        ds = []
        for j, b in enumerate(s.astype(np.float32)):
            dx, dy, dz = a[0] - b[0], a[1] - b[1], a[2] - b[2]
            ds.append((np.float32(np.float32(dx * dx + dy * dy) + dz * dz), j))
        ds.sort()  # by distance, then index
        out.append([j for _, j in ds[:k]])
    return np.array(out)


def fixture():
    # integer grid -> many exact ties, plus duplicates and random points
    g = np.stack(np.meshgrid(np.arange(4), np.arange(3), np.arange(2), indexing="ij"), -1).reshape(-1, 3)
    rng = np.random.default_rng(0)
    r = rng.normal(size=(40, 3)).round(1)
    return np.concatenate([g, g[:5], r]).astype(np.float32)


def test_fps_matches_reference_with_ties():
    p = fixture()
    for m in (1, 2, 7, 30, len(p)):
        assert np.array_equal(fps(p, m), ref_fps(p, m)), m
    # duplicates exhausted: more samples than distinct points
    d = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [0, 0, 0]], np.float32)
    assert np.array_equal(fps(d, 4), ref_fps(d, 4))
    assert list(fps(d, 4)) == [0, 1, 0, 0]


def test_knn_matches_reference_with_ties():
    p = fixture()
    q = p[::3]
    for k in (1, 3, 8, len(p)):
        assert np.array_equal(knn(q, p, k), ref_knn(q, p, k)), k
    # large source exercises the argpartition branch
    rng = np.random.default_rng(1)
    s = rng.integers(0, 4, size=(300, 3)).astype(np.float32)
    qq = s[:20]
    assert np.array_equal(knn(qq, s, 5), ref_knn(qq, s, 5))
    # a query in the source is its own first neighbour (ties -> lower index)
    assert knn(p[:1], p, 1)[0, 0] == 0


def test_knn_of_fewer_sources_than_k_repeats_the_farthest():
    s = np.array([[0, 0, 0], [1, 0, 0]], np.float32)
    q = np.array([[0.9, 0, 0], [0.1, 0, 0]], np.float32)
    assert knn(q, s, 3).tolist() == [[1, 0, 0], [0, 1, 1]]


def test_build_indices_shapes():
    rng = np.random.default_rng(2)
    p = rng.normal(size=(2048, 3)).astype(np.float32)
    idx = build_indices(p, [4, 4, 4], [32, 16, 16])
    assert idx["fps1"].shape == (512,) and idx["group1"].shape == (512, 32)
    assert idx["fps2"].shape == (128,) and idx["group2"].shape == (128, 16)
    assert idx["fps3"].shape == (32,) and idx["group3"].shape == (32, 16)
    assert idx["interp1"].shape == (2048, 3) and idx["interp2"].shape == (512, 3)
    assert idx["interp3"].shape == (128, 3)
    assert all(v.dtype == np.int64 for v in idx.values())


def test_normals_of_a_plane_face_the_sensor():
    from imlove.indices import point_normals
    rng = np.random.default_rng(1)
    # a tilted plane 2 m in front of the sensor, seen from the origin
    uv = rng.uniform(-1, 1, size=(300, 2))
    n_true = np.array([0.0, 0.6, -0.8])              # unit; points towards the origin side
    a, b = np.array([1.0, 0, 0]), np.cross(n_true, [1.0, 0, 0])
    pts = (np.array([0, 0, 2.0]) + uv[:, :1] * a + uv[:, 1:] * b).astype(np.float32)
    n = point_normals(pts, 10)
    assert n.shape == (300, 3) and n.dtype == np.float32
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
    assert np.min(n @ n_true) > 0.999                  # right direction, and every sign towards the sensor


def test_ppf_encoder_is_rotation_invariant():
    import copy

    import torch

    from imlove.config import PRESETS
    from imlove.geometry import random_rotation
    from imlove.indices import cloud_inputs, encoder_input_names, moved_inputs
    from imlove.model import PointEncoder
    torch.manual_seed(0)
    cfg = copy.deepcopy(PRESETS["tiny"])
    assert cfg.model.point_input == "ppf"
    enc = PointEncoder(cfg).eval()
    rng = np.random.default_rng(2)
    P = (rng.normal(size=(256, 3)) * [1.0, 0.5, 0.3] + [0, 0, 2]).astype(np.float32)
    R = random_rotation(rng, 60.0)
    inp = cloud_inputs(P, cfg)
    moved = moved_inputs(inp, R)
    names = encoder_input_names(cfg)

    def run(pts, d):
        t = [torch.from_numpy(np.ascontiguousarray(d[n]))[None] for n in names]
        with torch.no_grad():
            return enc(torch.from_numpy(pts)[None], *t)[0].numpy()

    f0 = run(P, inp)
    f1 = run((P.astype(np.float64) @ R.T + [0.3, -0.2, 0.5]).astype(np.float32), moved)
    assert np.abs(f0).max() > 1e-2
    assert np.abs(f0 - f1).max() < 1e-3
    # the paper's "xyz" grouping is not invariant: the same check fails for it
    cx = cfg.replace(point_input="xyz", normal_k=0)
    ex = PointEncoder(cx).eval()
    ix = cloud_inputs(P, cx)
    with torch.no_grad():
        def g(pts):
            idx = [torch.from_numpy(ix[n])[None] for n in encoder_input_names(cx)]
            return ex(torch.from_numpy(pts)[None], *idx)[0].numpy()
        assert np.abs(g(P) - g((P.astype(np.float64) @ R.T).astype(np.float32))).max() > 1e-2
