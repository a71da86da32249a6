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
