"""Training losses: L = L_F + alpha L_C + beta L_T2 (+ gamma L_match, ours), one module per term, and
the after-registration overlap head's own loss L_A, trained in a second stage (ours).

`forward_loss` is the training step's forward: the batch through encoding and fusion
(`encode_and_fuse`), then both directions of every sample through ImLoveNet.forward for
`train_iterations` unrolled iterations, each term computed on the stage outputs (imlove.stages).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from .geometry import inv_T, nearest_distances, select, simulated_estimate
from .indices import encoder_input_names, moved_inputs
from .model import device_of, tensor_on
from .stages import CloudFeatures, DirectionStep, FrustumSelection


def _stack_idx(samples, key, names, like):
    return [tensor_on(np.stack([s[key][n] for s in samples]), like) for n in names]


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
        if len(idx) < cfg.inference.min_points_frustum:
            rest = np.setdiff1d(np.arange(len(labels)), idx)
            extra = rng.choice(rest, min(len(rest), cfg.inference.min_points_frustum - len(idx)), replace=False)
            idx = np.sort(np.concatenate([idx, extra]))
        return idx
    prob = torch.softmax(logits.detach(), -1)[:, 1].cpu().numpy()
    return select(prob, cfg.inference.frustum_threshold, cfg.inference.min_points_frustum)


# ---------------------------------------------------------------------------
# one module per loss term
# ---------------------------------------------------------------------------
class MimicLoss(nn.Module):
    """L_F: the image encoder's mimic map at the cells P_I's points project to, against P_I's point
    features normalised by `normaliser` (ImLoveNet.mimic_bn, no parameters) and detached; mean square."""

    def forward(self, f3d_mimic: torch.Tensor, cells: torch.Tensor, pi_features: torch.Tensor,
                normaliser: nn.Module) -> torch.Tensor:
        B, _, C = pi_features.shape
        target = normaliser(pi_features.reshape(-1, C)).reshape(B, -1, C).detach()
        m = f3d_mimic.flatten(2).transpose(1, 2)                       # [B,hw,C]
        pred = torch.gather(m, 1, cells.unsqueeze(-1).expand(-1, -1, C))
        return ((pred - target) ** 2).mean()


class ClassificationLoss(nn.Module):
    """L_C of one direction: the source's frustum cross-entropy on all its points, and the overlap
    cross-entropy of the source's and the target's stage-1 points. Returns (frustum, overlap)."""

    def forward(self, frustum_logits_src: torch.Tensor, frustum_labels_src: np.ndarray, d: DirectionStep,
                overlap_labels_src: np.ndarray, overlap_labels_tgt: np.ndarray):
        ce_frustum = F.cross_entropy(frustum_logits_src, tensor_on(frustum_labels_src, frustum_logits_src))
        ov_s = tensor_on(overlap_labels_src[d.stage1.src], frustum_logits_src)
        ov_t = tensor_on(overlap_labels_tgt[d.stage1.tgt], frustum_logits_src)
        ce_overlap = F.cross_entropy(d.overlap.logits_src, ov_s) + F.cross_entropy(d.overlap.logits_tgt, ov_t)
        return ce_frustum, ce_overlap


class PoseLoss(nn.Module):
    """L_T2: mean distance between the source's overlap points (all points if fewer than 3) moved by
    the estimate and by the ground truth (float64)."""

    def forward(self, T_est: torch.Tensor, T_gt: torch.Tensor, src: torch.Tensor, overlap_labels_src: np.ndarray):
        m = tensor_on(overlap_labels_src, src).bool()
        if m.sum() < 3:
            m = torch.ones_like(m)
        x = src[m].double()
        return torch.linalg.norm(_apply(T_est, x) - _apply(T_gt, x), dim=1).mean()


class MatchingLoss(nn.Module):
    """L_match (ours, auxiliary): every stage-1 source point whose ground-truth position has a stage-1
    target point within `radius` has that point as its positive, all other stage-1 target points as
    negatives: cross-entropy of softmax_j(desc_src_i . desc_tgt_j / temperature). More pairs per step
    than the stage-2 sets alone. 0 without any positive."""

    def __init__(self, radius: float, temperature: float):
        super().__init__()
        self.radius = radius
        self.temperature = temperature

    def forward(self, d: DirectionStep, src: torch.Tensor, tgt: torch.Tensor, T_gt: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            gt_pos = _apply(T_gt, src[tensor_on(d.stage1.src, src)].double())
            dist = torch.cdist(gt_pos, tgt[tensor_on(d.stage1.tgt, tgt)].double())
            dmin, jmin = dist.min(dim=1)
            valid = dmin < self.radius
        if not valid.any():
            return torch.zeros((), device=src.device)
        loga = torch.log_softmax((d.overlap.desc_src[valid] @ d.overlap.desc_tgt.T) / self.temperature, dim=1)
        return -loga.gather(1, jmin[valid][:, None]).mean()


class AlignedOverlapLoss(nn.Module):
    """L_A: cross-entropy of the after-registration overlap head on every point of P and Q, with the
    distances under an estimate simulated from the ground truth (`simulated_estimate`)."""

    def forward(self, net, samples: List[Dict], fused_p: torch.Tensor, fused_q: torch.Tensor, rng) -> torch.Tensor:
        near_p, near_q = [], []
        for s in samples:
            T_est = simulated_estimate(rng, s["T"], s["P"], s["P_overlap"], net.cfg)
            dp, dq = nearest_distances(s["P"], s["Q"], T_est)
            near_p.append(dp)
            near_q.append(dq)
        lp, lq = net.overlap.aligned_logits(fused_p, fused_q, tensor_on(np.stack(near_p), fused_p)[..., None],
                                            tensor_on(np.stack(near_q), fused_p)[..., None])
        yp = tensor_on(np.stack([s["P_overlap"] for s in samples]), fused_p)
        yq = tensor_on(np.stack([s["Q_overlap"] for s in samples]), fused_p)
        return F.cross_entropy(lp.reshape(-1, 2), yp.reshape(-1)) + F.cross_entropy(lq.reshape(-1, 2), yq.reshape(-1))


class ImLoveLoss(nn.Module):
    """The total of one iteration of one direction, alpha (L_C frustum + overlap) + beta_scale beta L_T2
    + gamma L_match, and of a sample, alpha L_C(target frustum) + the mean over its iterations; the
    batch's loss adds L_F to the mean over samples."""

    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        self.mimic = MimicLoss()
        self.classification = ClassificationLoss()
        self.pose = PoseLoss()
        self.matching = MatchingLoss(cfg.loss.corr_radius, cfg.inference.temperature)

    def iteration(self, ce_frustum, ce_overlap, pose, match, beta_scale: float) -> torch.Tensor:
        cfg = self.cfg
        return cfg.loss.alpha * (ce_frustum + ce_overlap) + beta_scale * cfg.loss.beta * pose + cfg.loss.gamma * match

    def sample(self, ce_frustum_tgt, iterations: List[torch.Tensor]) -> torch.Tensor:
        return self.cfg.loss.alpha * ce_frustum_tgt + torch.stack(iterations).mean()

    def forward(self, L_F: torch.Tensor, per_sample: List[torch.Tensor]) -> torch.Tensor:
        return L_F + torch.stack(per_sample).mean()


# ---------------------------------------------------------------------------
# the training forward
# ---------------------------------------------------------------------------
@dataclass
class EncodedBatch:
    """A batch through encoding and fusion: P, Q [B,N,3]; point_features [2B or 3B,N,C] (P, Q, then
    P_I); f2d, f3d_mimic [B,C,h,w] (None without the image branch); fused [2B,N,C] and frustum_logits
    [2B,N,2] (P then Q)."""
    P: torch.Tensor
    Q: torch.Tensor
    point_features: torch.Tensor
    f2d: Optional[torch.Tensor]
    f3d_mimic: Optional[torch.Tensor]
    fused: torch.Tensor
    frustum_logits: torch.Tensor


def encode_and_fuse(net, samples: List[Dict], with_pi: bool) -> EncodedBatch:
    """The batch's P and Q (and P_I, with `with_pi`) through the point encoder in one call, the image
    through the image encoder, and P's and Q's features through the fusion."""
    names = encoder_input_names(net.cfg)
    B = len(samples)
    dev = device_of(net)
    P = tensor_on(np.stack([s["P"] for s in samples]), dev)
    Q = tensor_on(np.stack([s["Q"] for s in samples]), dev)
    clouds = [P, Q]
    idxs = [_stack_idx(samples, "idx_P", names, dev), _stack_idx(samples, "idx_Q", names, dev)]
    if with_pi:
        clouds.append(tensor_on(np.stack([s["PI"] for s in samples]), dev))
        idxs.append(_stack_idx(samples, "idx_PI", names, dev))
    feats = net.point_encoder(torch.cat(clouds, 0), *_cat_idx(idxs))
    if net.cfg.model.use_image:
        f2d, f3d = net.image_encoder(tensor_on(np.stack([s["image"] for s in samples]), dev))
        fused, flog = net.fusion(feats[:2 * B], torch.cat([f2d, f2d]), torch.cat([f3d, f3d]))
    else:
        f2d = f3d = None
        fused, flog = net.fusion(feats[:2 * B])
    return EncodedBatch(P, Q, feats, f2d, f3d, fused, flog)


@dataclass
class _Direction:
    """One direction src -> tgt of one sample during the unrolled iterations (labels as numpy)."""
    sample: int
    idx_key: str                 # the sample's index tensors of the source ("idx_P" or "idx_Q")
    src: torch.Tensor            # [N,3] source points, own frame
    tgt: torch.Tensor            # [N,3] target points
    T_gt: torch.Tensor           # 4x4 float64, src -> tgt
    src_features: CloudFeatures  # of the source in its current frame
    tgt_features: CloudFeatures
    frustum_src: np.ndarray
    frustum_tgt: np.ndarray
    overlap_src: np.ndarray
    overlap_tgt: np.ndarray
    stage1_tgt: Optional[np.ndarray] = None
    ce_frustum_tgt: Optional[torch.Tensor] = None
    current: Optional[torch.Tensor] = None   # source points moved by T
    T: Optional[torch.Tensor] = None         # accumulated estimate (detached)
    pose: Optional[torch.Tensor] = None      # L_T2 of the last iteration (detached)
    losses: List[torch.Tensor] = field(default_factory=list)   # each iteration's total
    parts: List[List[float]] = field(default_factory=list)     # each iteration's terms, for the log


def _directions(samples, enc: EncodedBatch) -> List[_Direction]:
    """P -> Q and Q -> P of every sample, in that order."""
    B = len(samples)
    feats = [CloudFeatures(enc.fused[i], enc.frustum_logits[i]) for i in range(2 * B)]
    dirs = []
    for b, s in enumerate(samples):
        fp, fq = feats[b], feats[B + b]
        dirs.append(_Direction(b, "idx_P", enc.P[b], enc.Q[b], tensor_on(s["T"], enc.P), fp, fq,
                               s["P_frustum"], s["Q_frustum"], s["P_overlap"], s["Q_overlap"]))
        dirs.append(_Direction(b, "idx_Q", enc.Q[b], enc.P[b], tensor_on(inv_T(s["T"]), enc.P), fq, fp,
                               s["Q_frustum"], s["P_frustum"], s["Q_overlap"], s["P_overlap"]))
    return dirs


def _reencode(net, samples, dirs: List[_Direction], enc: EncodedBatch) -> None:
    """Iterations after the first: every source, moved by its estimate, through the point encoder (with
    its index tensors moved alike, imlove.indices.moved_inputs) and the fusion again."""
    names = encoder_input_names(net.cfg)
    pts = torch.stack([d.current for d in dirs])
    moved = [moved_inputs(samples[d.sample][d.idx_key], d.T[:3, :3].cpu().numpy()) for d in dirs]
    idx = [tensor_on(np.stack([m[n] for m in moved]), pts) for n in names]
    fe = net.point_encoder(pts, *idx)
    if net.cfg.model.use_image:
        sel = torch.tensor([d.sample for d in dirs], device=pts.device)
        fu, fl = net.fusion(fe, enc.f2d[sel], enc.f3d_mimic[sel])
    else:
        fu, fl = net.fusion(fe)
    for j, d in enumerate(dirs):
        d.src_features = CloudFeatures(fu[j], fl[j])


def forward_loss(net, samples: List[Dict], rng=None, beta_scale: float = 1.0) -> Dict[str, torch.Tensor]:
    """The training loss of a batch of samples (imlove.data.make_sample): {"loss": tensor, "L_F",
    and the means over samples of the chosen direction's terms: "ce_frustum_src", "ce_overlap",
    "pose", "corr" (over iterations) and "pose_last"}. Per sample the direction with the lower last
    L_T2 is the one trained (as inference keeps the direction with the lower residual)."""
    cfg = net.cfg
    rng = rng if rng is not None else np.random.default_rng()
    total = ImLoveLoss(cfg)
    B = len(samples)
    has_pi = cfg.model.use_image and all("PI" in s for s in samples)
    enc = encode_and_fuse(net, samples, with_pi=has_pi)
    L_F = torch.zeros((), device=enc.P.device)
    if has_pi:
        cells = tensor_on(np.stack([s["PI_cells"] for s in samples]), enc.P)
        L_F = total.mimic(enc.f3d_mimic, cells, enc.point_features[2 * B:], net.mimic_bn)

    dirs = _directions(samples, enc)
    # Stage 2 sees the ground-truth frustum sets in a share of the steps (the same for both clouds
    # of a step), the predicted ones otherwise: early in training the predicted sets are near
    # random, and stage 2 then learns only its base rate.
    gt = rng.random() < cfg.loss.stage2_gt_frustum
    for d in dirs:
        d.current = d.src
        d.T = torch.eye(4, dtype=torch.float64, device=enc.P.device)
        logits_t = d.tgt_features.frustum_logits
        d.ce_frustum_tgt = F.cross_entropy(logits_t, tensor_on(d.frustum_tgt, logits_t))
        d.stage1_tgt = _cap(_stage1_set(logits_t, d.frustum_tgt, cfg, rng, gt), cfg.loss.train_max_stage1, rng)
    for it in range(max(1, cfg.loss.train_iterations)):
        if it > 0:
            _reencode(net, samples, dirs, enc)
        for d in dirs:
            logits_s = d.src_features.frustum_logits
            S_s = _cap(_stage1_set(logits_s, d.frustum_src, cfg, rng, gt), cfg.loss.train_max_stage1, rng)
            out = net(d.src_features, d.tgt_features, FrustumSelection(S_s, d.stage1_tgt), d.current, d.tgt,
                      detach_weights=cfg.loss.detach_pose_weights)
            ce_fr_s, ce_ov = total.classification(logits_s, d.frustum_src, out, d.overlap_src, d.overlap_tgt)
            L_match = total.matching(out, d.src, d.tgt, d.T_gt)
            R, t = out.step.R, out.step.t
            bottom = torch.eye(4, dtype=torch.float64, device=R.device)[3:]
            T_step = torch.cat([torch.cat([R, t[:, None]], 1), bottom], 0)
            T_new = T_step @ d.T.detach()
            pose = total.pose(T_new, d.T_gt, d.src, d.overlap_src)
            d.losses.append(total.iteration(ce_fr_s, ce_ov, pose, L_match, beta_scale))
            d.pose = pose.detach()
            d.T = T_new.detach()
            d.current = _apply(T_new.detach(), d.src.double()).float()
            d.parts.append([float(ce_fr_s.detach()), float(ce_ov.detach()), float(pose.detach()),
                            float(L_match.detach())])
    per_sample = []
    stats: Dict[str, List[float]] = {}
    for b in range(B):
        a, c = dirs[2 * b], dirs[2 * b + 1]
        best = a if float(a.pose) <= float(c.pose) else c
        per_sample.append(total.sample(best.ce_frustum_tgt, best.losses))
        stats.setdefault("pose_last", []).append(float(best.pose))
        parts = np.array(best.parts).mean(0)
        for k, v in zip(("ce_frustum_src", "ce_overlap", "pose", "corr"), parts):
            stats.setdefault(k, []).append(float(v))
    out = {"loss": total(L_F, per_sample), "L_F": float(L_F.detach())}
    out.update({k: float(np.mean(v)) for k, v in stats.items()})
    return out


def aligned_only_loss(net, samples: List[Dict], rng=None) -> Dict[str, torch.Tensor]:
    """The loss of `train --train-only aligned_overlap`: L_A alone, everything before the head
    frozen (run without gradients)."""
    rng = rng if rng is not None else np.random.default_rng()
    B = len(samples)
    with torch.no_grad():
        enc = encode_and_fuse(net, samples, with_pi=False)
    L_A = AlignedOverlapLoss()(net, samples, enc.fused[:B], enc.fused[B:], rng)
    return {"loss": L_A, "L_A": float(L_A.detach())}
