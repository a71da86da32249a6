"""Training forward pass and loss: L = L_F + alpha L_C + beta L_T2 (+ gamma L_corr, ours); and
the after-registration overlap head's own loss L_A, trained in a second stage (ours)."""
from __future__ import annotations

from typing import Dict, List

import numpy as np
import torch
import torch.nn.functional as F

from .geometry import inv_T, kabsch_torch, nearest_distances, select, simulated_estimate
from .indices import encoder_input_names, moved_inputs


def _stack_idx(samples, key, names):
    return [torch.from_numpy(np.stack([s[key][n] for s in samples])) for n in names]


def _cat_idx(groups):
    return [torch.cat(parts, 0) for parts in zip(*groups)]


def _apply(T, x):
    return x @ T[:3, :3].T + T[:3, 3]


def _cap(idx, m, rng):
    if m and len(idx) > m:
        return np.sort(rng.choice(idx, m, replace=False))
    return idx


def _stage1_set(logits, labels, cfg, rng, use_labels: bool) -> np.ndarray:
    """The stage-1 (frustum) set stage 2 is trained on: the labelled frustum points with
    `use_labels` (padded with random points up to min_points_frustum), else the prediction's
    selection (imlove.geometry.select, the inference rule)."""
    if use_labels:
        idx = np.flatnonzero(labels)
        if len(idx) < cfg.min_points_frustum:
            rest = np.setdiff1d(np.arange(len(labels)), idx)
            extra = rng.choice(rest, min(len(rest), cfg.min_points_frustum - len(idx)), replace=False)
            idx = np.sort(np.concatenate([idx, extra]))
        return idx
    return select(torch.softmax(logits.detach(), -1)[:, 1].numpy(), cfg.frustum_threshold, cfg.min_points_frustum)


def aligned_loss(net, samples: List[Dict], fusedP, fusedQ, rng) -> torch.Tensor:
    """L_A: cross-entropy of the after-registration overlap head on every point of P and Q, with
    distances under an estimate simulated from the ground truth (`simulated_estimate`)."""
    near_p, near_q = [], []
    for s in samples:
        T_est = simulated_estimate(rng, s["T"], s["P"], s["P_overlap"], net.cfg)
        dp, dq = nearest_distances(s["P"], s["Q"], T_est)
        near_p.append(dp)
        near_q.append(dq)
    lp, lq = net.overlap.aligned_logits(fusedP, fusedQ, torch.from_numpy(np.stack(near_p))[..., None],
                                        torch.from_numpy(np.stack(near_q))[..., None])
    yp = torch.from_numpy(np.stack([s["P_overlap"] for s in samples]))
    yq = torch.from_numpy(np.stack([s["Q_overlap"] for s in samples]))
    return F.cross_entropy(lp.reshape(-1, 2), yp.reshape(-1)) + F.cross_entropy(lq.reshape(-1, 2), yq.reshape(-1))


def aligned_only_loss(net, samples: List[Dict], rng=None) -> Dict[str, torch.Tensor]:
    """The loss of `train --train-only aligned_overlap`: L_A alone, everything before the head
    frozen (run without gradients)."""
    rng = rng if rng is not None else np.random.default_rng()
    B = len(samples)
    with torch.no_grad():
        e = encode_and_fuse(net, samples, with_pi=False)
    L_A = aligned_loss(net, samples, e["fused"][:B], e["fused"][B:], rng)
    return {"loss": L_A, "L_A": float(L_A.detach())}


def encode_and_fuse(net, samples: List[Dict], with_pi: bool) -> Dict[str, torch.Tensor]:
    """The batch's P and Q (and P_I, with `with_pi`) through the point encoder in one call, the image
    through the image encoder, and P's and Q's features through the fusion: P, Q [B,N,3]; feats
    [2B or 3B,N,C] (P, Q, P_I); f2d, f3d (None without the image branch); fused, frustum_logits
    [2B,N,.] (P then Q)."""
    names = encoder_input_names(net.cfg)
    B = len(samples)
    P = torch.from_numpy(np.stack([s["P"] for s in samples]))
    Q = torch.from_numpy(np.stack([s["Q"] for s in samples]))
    clouds = [P, Q]
    idxs = [_stack_idx(samples, "idx_P", names), _stack_idx(samples, "idx_Q", names)]
    if with_pi:
        clouds.append(torch.from_numpy(np.stack([s["PI"] for s in samples])))
        idxs.append(_stack_idx(samples, "idx_PI", names))
    feats = net.point_encoder(torch.cat(clouds, 0), *_cat_idx(idxs))
    if net.cfg.use_image:
        f2d, f3d = net.image_encoder(torch.from_numpy(np.stack([s["image"] for s in samples])))
        fused, flog = net.fusion(feats[:2 * B], torch.cat([f2d, f2d]), torch.cat([f3d, f3d]))
    else:
        f2d = f3d = None
        fused, flog = net.fusion(feats[:2 * B])
    return {"P": P, "Q": Q, "feats": feats, "f2d": f2d, "f3d": f3d, "fused": fused, "frustum_logits": flog}


def forward_loss(net, samples: List[Dict], rng=None, beta_scale: float = 1.0) -> Dict[str, torch.Tensor]:
    cfg = net.cfg
    rng = rng if rng is not None else np.random.default_rng()
    B = len(samples)
    names = encoder_input_names(cfg)
    use_img = cfg.use_image
    has_pi = use_img and all("PI" in s for s in samples)
    e = encode_and_fuse(net, samples, with_pi=has_pi)
    P, Q, feats, f2d, f3d = e["P"], e["Q"], e["feats"], e["f2d"], e["f3d"]
    fused0, flog0 = e["fused"], e["frustum_logits"]
    stats = {}
    L_F = torch.zeros(())
    if has_pi:
        fPI = feats[2 * B:]
        C = fPI.shape[-1]
        target = net.mimic_bn(fPI.reshape(-1, C)).reshape(B, -1, C).detach()
        cells = torch.from_numpy(np.stack([s["PI_cells"] for s in samples]))
        m = f3d.flatten(2).transpose(1, 2)                       # [B,hw,C]
        pred = torch.gather(m, 1, cells.unsqueeze(-1).expand(-1, -1, C))
        L_F = ((pred - target) ** 2).mean()
    fusedP, fusedQ, logP, logQ = fused0[:B], fused0[B:], flog0[:B], flog0[B:]

    dirs = []
    for b, s in enumerate(samples):
        T = torch.from_numpy(s["T"])
        Ti = torch.from_numpy(inv_T(s["T"]))
        dirs.append({"src": P[b], "tgt": Q[b], "idx": "idx_P", "Tgt": T, "fs": fusedP[b], "ls": logP[b],
                     "ft": fusedQ[b], "lt": logQ[b], "fr_s": s["P_frustum"], "fr_t": s["Q_frustum"],
                     "ov_s": s["P_overlap"], "ov_t": s["Q_overlap"], "b": b})
        dirs.append({"src": Q[b], "tgt": P[b], "idx": "idx_Q", "Tgt": Ti, "fs": fusedQ[b], "ls": logQ[b],
                     "ft": fusedP[b], "lt": logP[b], "fr_s": s["Q_frustum"], "fr_t": s["P_frustum"],
                     "ov_s": s["Q_overlap"], "ov_t": s["P_overlap"], "b": b})
    # Stage 2 sees the ground-truth frustum sets in a share of the steps (the same for both clouds
    # of a step), the predicted ones otherwise: early in training the predicted sets are near
    # random, and stage 2 then learns only its base rate.
    gt = rng.random() < cfg.stage2_gt_frustum
    for d in dirs:
        d["cur"] = d["src"]
        d["T"] = torch.eye(4, dtype=torch.float64)
        d["loss"] = []
        d["pose"] = None
        fr_t = torch.from_numpy(d["fr_t"])
        d["ce_fr_t"] = F.cross_entropy(d["lt"], fr_t)
        d["S_t"] = _cap(_stage1_set(d["lt"], d["fr_t"], cfg, rng, gt), cfg.train_max_stage1, rng)
    n_it = max(1, cfg.train_iterations)
    for it in range(n_it):
        if it > 0:
            pts = torch.stack([d["cur"] for d in dirs])
            moved = [moved_inputs(samples[d["b"]][d["idx"]], d["T"][:3, :3].numpy()) for d in dirs]
            idx = [torch.from_numpy(np.stack([m[n] for m in moved])) for n in names]
            fe = net.point_encoder(pts, *idx)
            if use_img:
                sel = torch.tensor([d["b"] for d in dirs])
                fu, fl = net.fusion(fe, f2d[sel], f3d[sel])
            else:
                fu, fl = net.fusion(fe)
            for j, d in enumerate(dirs):
                d["fs"], d["ls"] = fu[j], fl[j]
        for d in dirs:
            fr_s = torch.from_numpy(d["fr_s"])
            ce_fr_s = F.cross_entropy(d["ls"], fr_s)
            S_s = _cap(_stage1_set(d["ls"], d["fr_s"], cfg, rng, gt), cfg.train_max_stage1, rng)
            S_t = d["S_t"]
            S_s_t, S_t_t = torch.from_numpy(S_s), torch.from_numpy(S_t)
            ols, olt, ds, dt = net.overlap(d["fs"][S_s_t][None], d["ft"][S_t_t][None])
            ols, olt, ds, dt = ols[0], olt[0], ds[0], dt[0]
            ov_s = torch.from_numpy(d["ov_s"][S_s])
            ov_t = torch.from_numpy(d["ov_t"][S_t])
            ce_ov = F.cross_entropy(ols, ov_s) + F.cross_entropy(olt, ov_t)
            ps = torch.softmax(ols, -1)[:, 1]
            pt = torch.softmax(olt, -1)[:, 1]
            ls = torch.from_numpy(select(ps.detach().numpy(), cfg.overlap_threshold, cfg.min_points_overlap))
            lt = torch.from_numpy(select(pt.detach().numpy(), cfg.overlap_threshold, cfg.min_points_overlap))
            tgt_pts = d["tgt"][S_t_t[lt]].double()
            logit = (ds[ls] @ dt[lt].T) / cfg.temperature
            loga = torch.log_softmax(logit, dim=1)
            target = torch.exp(loga).double() @ tgt_pts
            # auxiliary matching loss (ours): every stage-1 source point whose ground-truth position has
            # a stage-1 target point within corr_radius is a positive for that point, all other stage-1
            # target points are its negatives (more pairs per step than the stage-2 sets alone).
            with torch.no_grad():
                gt_pos = _apply(d["Tgt"], d["src"][S_s_t].double())
                dist = torch.cdist(gt_pos, d["tgt"][S_t_t].double())
                dmin, jmin = dist.min(dim=1)
                valid = dmin < cfg.corr_radius
            if valid.any():
                loga_all = torch.log_softmax((ds[valid] @ dt.T) / cfg.temperature, dim=1)
                L_corr = -loga_all.gather(1, jmin[valid][:, None]).mean()
            else:
                L_corr = torch.zeros(())
            src_pts = d["cur"][S_s_t[ls]].double()
            R, t = kabsch_torch(src_pts, target, ps[ls].detach() if cfg.detach_pose_weights else ps[ls])
            Tstep = torch.eye(4, dtype=torch.float64)
            Tstep = torch.cat([torch.cat([R, t[:, None]], 1), Tstep[3:]], 0)
            Tnew = Tstep @ d["T"].detach()
            m = torch.from_numpy(d["ov_s"]).bool()
            if m.sum() < 3:
                m = torch.ones_like(m)
            x = d["src"][m].double()
            pose = torch.linalg.norm(_apply(Tnew, x) - _apply(d["Tgt"], x), dim=1).mean()
            l_it = cfg.alpha * (ce_fr_s + ce_ov) + beta_scale * cfg.beta * pose + cfg.gamma * L_corr
            d["loss"].append(l_it)
            d["pose"] = pose.detach()
            d["T"] = Tnew.detach()
            d["cur"] = _apply(Tnew.detach(), d["src"].double()).float()
            d.setdefault("parts", []).append([float(ce_fr_s.detach()), float(ce_ov.detach()), float(pose.detach()),
                                              float(L_corr.detach())])
    per_sample = []
    for b in range(B):
        a, c = dirs[2 * b], dirs[2 * b + 1]
        best = a if float(a["pose"]) <= float(c["pose"]) else c
        per_sample.append(cfg.alpha * best["ce_fr_t"] + torch.stack(best["loss"]).mean())
        stats.setdefault("pose_last", []).append(float(best["pose"]))
        parts = np.array(best["parts"]).mean(0)
        for k, v in zip(("ce_frustum_src", "ce_overlap", "pose", "corr"), parts):
            stats.setdefault(k, []).append(float(v))
    loss = L_F + torch.stack(per_sample).mean()
    out = {"loss": loss, "L_F": float(L_F.detach())}
    out.update({k: float(np.mean(v)) for k, v in stats.items()})
    return out
