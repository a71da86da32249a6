"""Sampling / grouping indices for the PointNet++ encoder.

These are computed OUTSIDE the ONNX graphs; the Rust CLI implements exactly the
same rules (this module is the reference):

* squared distance: float32, ``dx*dx + dy*dy + dz*dz`` evaluated left to right
  (no FMA), with ``dx = a.x - b.x``.
* FPS(points, m): start at index 0. Keep, for every point, the minimum squared
  distance to the selected set (initialised to +inf, updated after each
  selection). The next index is the argmax of that array over ALL points; ties
  go to the lowest index. (Already-selected points have distance 0, so they are
  only chosen again when every distance is 0, i.e. m exceeds the number of
  distinct points.) m = min(m, n).
* kNN(queries, sources, k): for each query, the k source indices with the
  smallest squared distance, ascending; ties -> lower source index. A query that
  is itself in the source set counts as its own neighbour. With fewer than k
  sources (a tiny cloud's coarse levels), all n_src of them, then the last
  (farthest) repeated up to k columns: the graphs take k columns.
* Levels: level 0 = the input cloud (N points). For l = 1..L:
  M_l = ceil(M_{l-1} / ratio_l); fps_l = FPS(level_{l-1}, M_l) (indices into
  level l-1); level_l = level_{l-1}[fps_l]; group_l = kNN(level_l, level_{l-1},
  k_l) (indices into level l-1).
* Feature propagation: interp_l = kNN(level_{l-1}, level_l, 3) (indices into
  level l) for l = 1..L; the interpolation weights 1/(d_sq+1e-8), normalised,
  are computed inside the graph.
* Normals (models with ``normal_k > 0``, the PPF point input): for each point of the
  network's cloud, kNN(cloud, cloud, normal_k) (itself included); covariance in float64
  of those points about their mean (sum of outer products, not divided); the unit
  eigenvector of the smallest eigenvalue; flipped when it points away from the sensor
  at the origin (n . (-p) < 0). Normals follow the points through rigid moves (rotated,
  never re-estimated), so a moved cloud keeps its features.
* Input sampling (inference): a cloud with more than N points is reduced to
  FPS(cloud, N) (in FPS order); otherwise it is used whole in file order.
"""
from __future__ import annotations

from typing import Dict, Optional, Sequence

import numpy as np


def sq_dists(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """[len(a), len(b)] float32 squared distances, evaluated as the rules say."""
    a = np.asarray(a, np.float32)
    b = np.asarray(b, np.float32)
    dx = a[:, None, 0] - b[None, :, 0]
    dy = a[:, None, 1] - b[None, :, 1]
    dz = a[:, None, 2] - b[None, :, 2]
    return (dx * dx + dy * dy) + dz * dz


def fps(points: np.ndarray, m: int) -> np.ndarray:
    pts = np.asarray(points, np.float32)
    n = len(pts)
    m = min(int(m), n)
    out = np.zeros(m, np.int64)
    if m == 0:
        return out
    x, y, z = pts[:, 0].copy(), pts[:, 1].copy(), pts[:, 2].copy()
    dmin = np.full(n, np.inf, np.float32)
    last = 0
    for i in range(1, m):
        dx = x - x[last]
        dy = y - y[last]
        dz = z - z[last]
        d = (dx * dx + dy * dy) + dz * dz
        np.minimum(dmin, d, out=dmin)
        last = int(np.argmax(dmin))  # first occurrence of the max -> lowest index
        out[i] = last
    return out


def knn(queries: np.ndarray, sources: np.ndarray, k: int, chunk: int = 1024) -> np.ndarray:
    q = np.asarray(queries, np.float32)
    s = np.asarray(sources, np.float32)
    want = int(k)
    k = min(want, len(s))
    out = np.empty((len(q), k), np.int64)
    for i in range(0, len(q), chunk):
        d = sq_dists(q[i:i + chunk], s)
        if k < len(s) // 4:
            # argpartition then a stable sort on (distance, index)
            part = np.argpartition(d, k - 1, axis=1)[:, :k]
            kth = np.take_along_axis(d, part, 1).max(axis=1, keepdims=True)
            for r in range(d.shape[0]):
                cand = np.nonzero(d[r] <= kth[r])[0]  # includes every tie at the k-th distance
                order = np.lexsort((cand, d[r, cand]))
                out[i + r] = cand[order[:k]]
        else:
            out[i:i + chunk] = np.argsort(d, axis=1, kind="stable")[:, :k]
    if 0 < k < want:
        out = np.concatenate([out, np.repeat(out[:, -1:], want - k, axis=1)], axis=1)
    return out


def point_normals(points: np.ndarray, k: int) -> np.ndarray:
    """float32 [n,3] unit normals by the rule above."""
    pts = np.asarray(points, np.float32)
    if len(pts) == 0:
        return np.zeros((0, 3), np.float32)
    nb = knn(pts, pts, k)
    X = pts[nb].astype(np.float64)                          # [n,k,3]
    Xc = X - X.sum(1, keepdims=True) / X.shape[1]
    cov = np.einsum("nki,nkj->nij", Xc, Xc)
    _, vec = np.linalg.eigh(cov)                            # ascending eigenvalues
    n = vec[:, :, 0]
    flip = (n * -pts.astype(np.float64)).sum(1) < 0
    n[flip] = -n[flip]
    return n.astype(np.float32)


def build_indices(points: np.ndarray, level_ratios: Sequence[int], ks: Sequence[int],
                  interp_k: int = 3, normal_k: int = 0) -> Dict[str, np.ndarray]:
    """All index tensors for one cloud: fps{l} [M_l], group{l} [M_l,k_l], interp{l} [M_{l-1},3];
    with normal_k > 0 also "normals" [N,3] float32 (the point encoder's other computed input)."""
    levels = [np.asarray(points, np.float32)]
    out: Dict[str, np.ndarray] = {}
    m = len(points)
    for l, (r, k) in enumerate(zip(level_ratios, ks), start=1):
        m = max(1, -(-m // r))
        prev = levels[-1]
        f = fps(prev, m)
        cur = prev[f]
        out[f"fps{l}"] = f
        out[f"group{l}"] = knn(cur, prev, k)
        levels.append(cur)
    for l in range(1, len(levels)):
        out[f"interp{l}"] = knn(levels[l - 1], levels[l], interp_k)
    if normal_k > 0:
        out["normals"] = point_normals(levels[0], normal_k)
    return out


def color_features(colors: Optional[np.ndarray], n: int) -> np.ndarray:
    """The point encoder's "colors" input [n,4] float32: (r, g, b) / 255 - 0.5 and 1 per point, or
    all zeros for a cloud without colours (`colors` None)."""
    out = np.zeros((n, 4), np.float32)
    if colors is not None:
        out[:, :3] = np.asarray(colors, np.float32)[:, :3] / 255.0 - 0.5
        out[:, 3] = 1.0
    return out


def cloud_inputs(points: np.ndarray, cfg, colors: Optional[np.ndarray] = None) -> Dict[str, np.ndarray]:
    """Everything the point encoder takes besides the points, for a Config `cfg`; `colors` (uint8
    [n,3], or None) only matters for a model with point colours."""
    out = build_indices(points, cfg.model.level_ratios, cfg.model.knn, cfg.model.interp_k, cfg.model.normal_k)
    if cfg.model.point_colors:
        out["colors"] = color_features(colors, len(points))
    return out


def encoder_input_names(cfg):
    """The point encoder's inputs after "points", in graph order."""
    return ((["normals"] if cfg.model.normal_k > 0 else []) + (["colors"] if cfg.model.point_colors else [])
            + index_names(len(cfg.model.level_ratios)))


def moved_inputs(inputs: Dict[str, np.ndarray], R: np.ndarray) -> Dict[str, np.ndarray]:
    """`inputs` of a cloud after the rotation R: indices unchanged, normals rotated."""
    if "normals" not in inputs:
        return inputs
    out = dict(inputs)
    out["normals"] = (inputs["normals"].astype(np.float64) @ np.asarray(R, np.float64).T).astype(np.float32)
    return out


def index_names(num_levels: int):
    names = []
    for l in range(1, num_levels + 1):
        names += [f"fps{l}", f"group{l}"]
    names += [f"interp{l}" for l in range(1, num_levels + 1)]
    return names


def sample_input(points: np.ndarray, n: int) -> np.ndarray:
    """Inference-time reduction of a cloud to at most n points (indices)."""
    if len(points) > n:
        return fps(points, n)
    return np.arange(len(points), dtype=np.int64)
