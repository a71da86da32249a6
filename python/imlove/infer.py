"""Inference path, mirroring exactly what the Rust CLI does with the ONNX graphs.

Per cloud X in {P, Q} (already reduced to <= N points, see imlove.indices):
  features = point_encoder(X, idx_X); fused, frustum_logits = fusion(features, f2d, f3d_mimic)
Direction src -> tgt (both P->Q and Q->P are run):
  tgt: stage-1 set S_t = select(p_frustum(tgt), frustum_threshold, min_points_frustum), computed once.
  src_0 = src, T = I.  For it in 1..iterations:
    if it > 1: re-encode src_{it-1} (float64 -> float32) with the SAME index tensors, re-fuse.
    S_s = select(p_frustum(src_{it-1}), ...)
    overlap_logits_s, overlap_logits_t, desc_s, desc_t = overlap(fused_s[S_s], fused_t[S_t])
    O_s = S_s[select(p_overlap_s, overlap_threshold, min_points_overlap)], O_t likewise
    a_ij = softmax_j(desc_s_i . desc_t_j / temperature) over j in O_t  (float64)
    target_i = sum_j a_ij tgt_j (tgt in its own frame);  weight_i = p_overlap of src point i
    R, t = weighted Kabsch(src_{it-1}[O_s], target, weight)           (float64)
    residual = sum_i w_i |R s_i + t - target_i| / sum_i w_i
    src_it = R src_{it-1} + t;  T = [R|t] T
  The direction with the lower residual of its last iteration wins; Q->P returns inv(T).
Probabilities p = 1 / (1 + exp(l0 - l1)) of the 2-class logits, float64.
"""
from __future__ import annotations

from typing import Dict, Optional

import numpy as np
import torch

from .config import Config
from .geometry import inv_T, kabsch_np, make_T, nearest_distances, prob1_np, select, transform_np
from .indices import encoder_input_names, moved_inputs
from .model import device_of, tensor_on
from .stages import (
    CloudFeatures,
    DirectionResult,
    DirectionStep,
    FrustumSelection,
    IterationResult,
    KabschStep,
    OverlapStage,
    Registration,
    SoftCorrespondences,
)


def _t(x, device, dtype=torch.float32):
    return tensor_on(x, device).to(dtype)


class TorchRunner:
    """Runs the four sub-networks of an ImLoveNet (PyTorch) on single clouds, on the network's device;
    what it returns is numpy (the CPU)."""

    def __init__(self, net):
        self.net = net
        self.cfg: Config = net.cfg
        self.device = device_of(net)

    @torch.no_grad()
    def image(self, image):
        if not self.cfg.model.use_image or image is None:
            return None, None
        f2d, f3d = self.net.image_encoder(_t(image, self.device))
        return f2d, f3d

    @torch.no_grad()
    def encode(self, pts, idx):
        names = encoder_input_names(self.cfg)
        idx = [tensor_on(idx[n], self.device)[None] for n in names]
        return self.net.point_encoder(_t(pts, self.device)[None], *idx)

    @torch.no_grad()
    def fuse(self, feats, f2d, f3d):
        fused, logits = self.net.fusion(feats, f2d, f3d) if self.cfg.model.use_image else self.net.fusion(feats)
        return fused.cpu().numpy(), logits[0].cpu().numpy()

    @torch.no_grad()
    def overlap(self, fp, fq):
        lp, lq, dp, dq = self.net.overlap(_t(fp, self.device), _t(fq, self.device))
        return lp[0].cpu().numpy(), lq[0].cpu().numpy(), dp[0].cpu().numpy(), dq[0].cpu().numpy()

    @torch.no_grad()
    def aligned(self, fp, fq, near_p, near_q):
        d = self.device
        near_p, near_q = _t(near_p, d)[None, :, None], _t(near_q, d)[None, :, None]
        lp, lq = self.net.overlap.aligned_logits(_t(fp, d), _t(fq, d), near_p, near_q)
        return lp[0].cpu().numpy(), lq[0].cpu().numpy()


def soft_targets(desc_s, desc_t, tgt_pts, temperature):
    sim = desc_s.astype(np.float64) @ desc_t.astype(np.float64).T / temperature
    sim -= sim.max(axis=1, keepdims=True)
    a = np.exp(sim)
    a /= a.sum(axis=1, keepdims=True)
    return a @ np.asarray(tgt_pts, np.float64)


def aligned_overlap(run, fused_p, fused_q, P, Q, T):
    """After registration (T·P ≈ Q, e.g. the pipeline's final estimate): per-point overlap
    probabilities of all points of P and Q from the after-registration head, given each point's
    distance to the other cloud under T (`nearest_distances`)."""
    near_p, near_q = nearest_distances(P, Q, T)
    lp, lq = run.aligned(fused_p, fused_q, near_p, near_q)
    return prob1_np(lp), prob1_np(lq)


def register_direction(run, src: np.ndarray, idx_src: Dict[str, np.ndarray], tgt: np.ndarray,
                       src_features: CloudFeatures, tgt_features: CloudFeatures, f2d, f3d) -> DirectionResult:
    """One direction src -> tgt for cfg.inference.iterations iterations (see the module's docstring): stage 1,
    stage 2, the soft correspondences and the weighted Kabsch step in float64, as the Rust CLI."""
    cfg = run.cfg
    tgt = np.asarray(tgt, np.float64)
    pf_t = prob1_np(tgt_features.frustum_logits)
    S_t = select(pf_t, cfg.inference.frustum_threshold, cfg.inference.min_points_frustum)
    cur = np.asarray(src, np.float64)
    T = np.eye(4)
    iters = []
    for it in range(cfg.inference.iterations):
        if it > 0:
            fused, logits = run.fuse(run.encode(cur.astype(np.float32), moved_inputs(idx_src, T[:3, :3])), f2d, f3d)
            src_features = CloudFeatures(fused, logits)
        # stage 1: frustum selection
        pf_s = prob1_np(src_features.frustum_logits)
        stage1 = FrustumSelection(select(pf_s, cfg.inference.frustum_threshold, cfg.inference.min_points_frustum), S_t)
        # stage 2: overlap on the stage-1 points
        ol_s, ol_t, d_s, d_t = run.overlap(src_features.fused[:, stage1.src], tgt_features.fused[:, S_t])
        po_s, po_t = prob1_np(ol_s), prob1_np(ol_t)
        ls = select(po_s, cfg.inference.overlap_threshold, cfg.inference.min_points_overlap)
        lt = select(po_t, cfg.inference.overlap_threshold, cfg.inference.min_points_overlap)
        stage2 = OverlapStage(ol_s, ol_t, d_s, d_t, po_s, po_t, ls, lt)
        # soft correspondences and the weighted Kabsch step
        target = soft_targets(d_s[ls], d_t[lt], tgt[S_t[lt]], cfg.inference.temperature)
        corr = SoftCorrespondences(cur[stage1.src[ls]], target, po_s[ls])
        R, tv = kabsch_np(corr.src, corr.target, corr.weight)
        w = corr.weight
        res = float((w * np.linalg.norm(corr.src @ R.T + tv - corr.target, axis=1)).sum() / max(w.sum(), 1e-12))
        T_step = make_T(R, tv)
        cur = transform_np(T_step, cur)
        T = T_step @ T
        iters.append(IterationResult(DirectionStep(stage1, stage2, corr, KabschStep(R, tv)), T_step, T.copy(), res,
                                     pf_s, pf_t))
    return DirectionResult(iters)


def register(net, P: np.ndarray, Q: np.ndarray, idx_P: Dict[str, np.ndarray], idx_Q: Dict[str, np.ndarray],
             image: Optional[np.ndarray] = None, runner=None, details: bool = False) -> Registration:
    """Register P to Q. P, Q: float32 [n,3] (already sampled), idx_*: index tensors of
    imlove.indices.build_indices, image: normalised float32 [1,3,H,W] (None for model B).
    `runner` (default TorchRunner(net)) runs the graphs; with `details` the result keeps the fused
    features of P and Q (for the after-registration head)."""
    run = runner or TorchRunner(net)
    f2d, f3d = run.image(image)
    # encoding and fusion of both clouds
    enc = {key: CloudFeatures(*run.fuse(run.encode(X, idx), f2d, f3d))
           for key, X, idx in (("p", P, idx_P), ("q", Q, idx_Q))}
    # both directions
    directions = {"p_to_q": register_direction(run, P, idx_P, Q, enc["p"], enc["q"], f2d, f3d),
                  "q_to_p": register_direction(run, Q, idx_Q, P, enc["q"], enc["p"], f2d, f3d)}
    # the direction with the lower residual
    pq, qp = directions["p_to_q"], directions["q_to_p"]
    direction, T = ("p_to_q", pq.T) if pq.residual <= qp.residual else ("q_to_p", inv_T(qp.T))
    out = Registration(T, direction, directions, prob1_np(enc["p"].frustum_logits), prob1_np(enc["q"].frustum_logits))
    if details:
        out.fused_p, out.fused_q = enc["p"].fused, enc["q"].fused
    return out


class OnnxRunner:
    """Same interface as TorchRunner, backed by the exported graphs (onnxruntime)."""

    def __init__(self, model_dir: str, threads: int = 1):
        import json
        import os

        import onnxruntime as ort
        man = json.load(open(os.path.join(model_dir, "manifest.json")))
        self.cfg = Config.from_dict(man["config"])
        so = ort.SessionOptions()
        so.intra_op_num_threads = threads
        so.inter_op_num_threads = 1
        self.s = {k: ort.InferenceSession(os.path.join(model_dir, g["file"]), so, providers=["CPUExecutionProvider"])
                  for k, g in man["graphs"].items()}

    def image(self, image):
        if not self.cfg.model.use_image or image is None:
            return None, None
        feeds = {"image": np.ascontiguousarray(image, np.float32)}
        return tuple(self.s["image_encoder"].run(["f2d", "f3d_mimic"], feeds))

    def encode(self, pts, idx):
        feeds = {"points": np.ascontiguousarray(pts, np.float32)[None]}
        for n in encoder_input_names(self.cfg):
            feeds[n] = np.ascontiguousarray(idx[n])[None]
        return self.s["point_encoder"].run(["features"], feeds)[0]

    def fuse(self, feats, f2d, f3d):
        feeds = {"point_features": np.asarray(feats, np.float32)}
        if self.cfg.model.use_image:
            feeds.update({"f2d": f2d, "f3d_mimic": f3d})
        fused, logits = self.s["fusion"].run(["fused", "frustum_logits"], feeds)
        return fused, logits[0]

    def overlap(self, fp, fq):
        out = self.s["overlap"].run(["overlap_logits_p", "overlap_logits_q", "desc_p", "desc_q"],
                                    {"fused_p": np.ascontiguousarray(fp), "fused_q": np.ascontiguousarray(fq)})
        return tuple(o[0] for o in out)

    def aligned(self, fp, fq, near_p, near_q):
        hp, hq = self.s["overlap"].run(["head_p", "head_q"], {"fused_p": np.ascontiguousarray(fp),
                                                              "fused_q": np.ascontiguousarray(fq)})
        out = self.s["aligned_overlap"].run(["aligned_logits_p", "aligned_logits_q"], {
            "head_p": hp, "head_q": hq,
            "near_p": np.asarray(near_p, np.float32)[None, :, None],
            "near_q": np.asarray(near_q, np.float32)[None, :, None]})
        return tuple(o[0] for o in out)
