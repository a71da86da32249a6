"""Rigid-transform helpers, weighted Kabsch (torch + numpy), selection rule, metrics."""
from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation


def transform_np(T, x):
    return x @ T[:3, :3].T + T[:3, 3]


def make_T(R, t):
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def inv_T(T):
    R, t = T[:3, :3], T[:3, 3]
    return make_T(R.T, -R.T @ t)


def kabsch_np(src, tgt, w):
    """Weighted Kabsch in float64: R, t minimising sum_i w_i |R src_i + t - tgt_i|^2 (reflection-safe).

    w is normalised to sum 1; H = sum_i w_i (src_i - cs)(tgt_i - ct)^T; U S V^T = svd(H);
    d = -1 if det(V U^T) < 0 else 1; R = V diag(1,1,d) U^T; t = ct - R cs.
    """
    src = np.asarray(src, np.float64)
    tgt = np.asarray(tgt, np.float64)
    w = np.asarray(w, np.float64)
    w = w / max(w.sum(), 1e-12)
    cs = (w[:, None] * src).sum(0)
    ct = (w[:, None] * tgt).sum(0)
    H = ((src - cs) * w[:, None]).T @ (tgt - ct)
    U, S, Vt = np.linalg.svd(H)
    d = -1.0 if np.linalg.det(Vt.T @ U.T) < 0 else 1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return R, ct - R @ cs


def kabsch_torch(src, tgt, w):
    src, tgt, w = src.double(), tgt.double(), w.double()
    w = w / (w.sum() + 1e-12)
    cs = (w[:, None] * src).sum(0)
    ct = (w[:, None] * tgt).sum(0)
    H = ((src - cs) * w[:, None]).T @ (tgt - ct)
    H = H + 1e-9 * torch.randn_like(H)  # break exact singular-value ties (SVD backward)
    U, S, Vt = torch.linalg.svd(H)
    d = torch.det(Vt.T @ U.T).detach()
    one = torch.ones_like(d)
    D = torch.diag(torch.stack([one, one, torch.where(d < 0, -one, one)]))
    R = Vt.T @ D @ U.T
    return R, ct - R @ cs


def prob1_np(logits):
    """Positive-class probability from [.., 2] logits: 1 / (1 + exp(l0 - l1)) in float64."""
    l = np.asarray(logits, np.float64)
    return 1.0 / (1.0 + np.exp(l[..., 0] - l[..., 1]))


def select(prob, threshold, min_points):
    """Indices (ascending) with prob > threshold; if fewer than min(min_points, n), the
    min(min_points, n) highest probabilities (ties -> lower index) instead."""
    prob = np.asarray(prob)
    n = len(prob)
    keep = np.nonzero(prob > threshold)[0]
    m = min(min_points, n)
    if len(keep) < m:
        order = np.argsort(-prob, kind="stable")
        keep = np.sort(order[:m])
    return keep.astype(np.int64)


def rot_angle_deg(R):
    c = (np.trace(R) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def registration_metrics(T_preds, T_gts, rre_thr=15.0, rte_thr=0.3):
    """OMNet-style metrics + registration recall over a list of 4x4 predictions."""
    eu_err, t_err, mie_r, mie_t = [], [], [], []
    for T, G in zip(T_preds, T_gts):
        e_p = Rotation.from_matrix(T[:3, :3]).as_euler("xyz", degrees=True)
        e_g = Rotation.from_matrix(G[:3, :3]).as_euler("xyz", degrees=True)
        d = (e_p - e_g + 180.0) % 360.0 - 180.0
        eu_err.append(d)
        t_err.append(T[:3, 3] - G[:3, 3])
        mie_r.append(rot_angle_deg(G[:3, :3].T @ T[:3, :3]))
        mie_t.append(float(np.linalg.norm(T[:3, 3] - G[:3, 3])))
    eu_err, t_err = np.array(eu_err), np.array(t_err)
    mie_r, mie_t = np.array(mie_r), np.array(mie_t)
    return {
        "n": int(len(mie_r)),
        "rmse_rot_deg": float(np.sqrt((eu_err ** 2).mean())),
        "mae_rot_deg": float(np.abs(eu_err).mean()),
        "rmse_trans_m": float(np.sqrt((t_err ** 2).mean())),
        "mae_trans_m": float(np.abs(t_err).mean()),
        "mie_rot_deg": float(mie_r.mean()),
        "mie_trans_m": float(mie_t.mean()),
        "median_rre_deg": float(np.median(mie_r)),
        "median_rte_m": float(np.median(mie_t)),
        "registration_recall": float(((mie_r < rre_thr) & (mie_t < rte_thr)).mean()),
    }


def random_rotation(rng, max_deg):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis) + 1e-12
    ang = np.radians(rng.uniform(0, max_deg))
    return Rotation.from_rotvec(axis * ang).as_matrix()


def nearest_distances(src, tgt, T):
    """Distances under the estimate T (T·src ≈ tgt): for each source point, from T·src_i to its
    nearest target point, and for each target point, to its nearest moved source point (the
    after-registration overlap head's geometric input). The nearest point is found in float32 by
    the index rule (`indices.knn`), the distance taken in float64, as Rust's `pipeline::aligned`
    does."""
    from .indices import knn
    moved = transform_np(T, np.asarray(src, np.float64))
    tgt64 = np.asarray(tgt, np.float64)
    j = knn(moved.astype(np.float32), tgt64.astype(np.float32), 1)[:, 0]
    i = knn(tgt64.astype(np.float32), moved.astype(np.float32), 1)[:, 0]
    return (np.linalg.norm(moved - tgt64[j], axis=1).astype(np.float32),
            np.linalg.norm(tgt64 - moved[i], axis=1).astype(np.float32))


def simulated_estimate(rng, T_gt, src, overlap_mask, cfg):
    """An estimate as the pipeline might make it, for training the after-registration overlap head:
    with probability 1 - cfg.loss.aligned_bad_fraction a small error (angle |N(0, aligned_rot_deg)| about
    the centre of the source's overlap points, translation N(0, aligned_trans_m) per axis), else a
    wrong one (angle U(5, 40) deg, translation U(-0.5, 0.5) m)."""
    moved = transform_np(T_gt, np.asarray(src, np.float64))
    m = np.asarray(overlap_mask, bool)
    centre = moved[m].mean(0) if m.sum() >= 3 else moved.mean(0)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis) + 1e-12
    if rng.uniform() < cfg.loss.aligned_bad_fraction:
        ang, t = rng.uniform(5.0, 40.0), rng.uniform(-0.5, 0.5, size=3)
    else:
        ang, t = abs(rng.normal(0.0, cfg.loss.aligned_rot_deg)), rng.normal(0.0, cfg.loss.aligned_trans_m, size=3)
    R = Rotation.from_rotvec(axis * np.radians(ang)).as_matrix()
    noise = make_T(R, centre - R @ centre + t)
    return noise @ np.asarray(T_gt, np.float64)
