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


def _t(x, dtype=torch.float32):
    return torch.from_numpy(np.ascontiguousarray(x)).to(dtype)


class TorchRunner:
    """Runs the four sub-networks of an ImLoveNet (PyTorch) on single clouds."""

    def __init__(self, net):
        self.net = net
        self.cfg: Config = net.cfg

    @torch.no_grad()
    def image(self, image):
        if not self.cfg.use_image or image is None:
            return None, None
        f2d, f3d = self.net.image_encoder(_t(image))
        return f2d, f3d

    @torch.no_grad()
    def encode(self, pts, idx):
        names = encoder_input_names(self.cfg)
        return self.net.point_encoder(_t(pts)[None], *[torch.from_numpy(np.ascontiguousarray(idx[n]))[None] for n in names])

    @torch.no_grad()
    def fuse(self, feats, f2d, f3d):
        fused, logits = self.net.fusion(feats, f2d, f3d) if self.cfg.use_image else self.net.fusion(feats)
        return fused.numpy(), logits[0].numpy()

    @torch.no_grad()
    def overlap(self, fp, fq):
        lp, lq, dp, dq = self.net.overlap(_t(fp), _t(fq))
        return lp[0].numpy(), lq[0].numpy(), dp[0].numpy(), dq[0].numpy()

    @torch.no_grad()
    def aligned(self, fp, fq, near_p, near_q):
        lp, lq = self.net.overlap.aligned_logits(_t(fp), _t(fq), _t(near_p)[None, :, None], _t(near_q)[None, :, None])
        return lp[0].numpy(), lq[0].numpy()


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


def register(net, P: np.ndarray, Q: np.ndarray, idx_P: Dict[str, np.ndarray], idx_Q: Dict[str, np.ndarray],
             image: Optional[np.ndarray] = None, runner=None, details: bool = False):
    """Register P to Q. P, Q: float32 [n,3] (already sampled), idx_*: index tensors of
    imlove.indices.build_indices, image: normalised float32 [1,3,H,W] (None for model B).
    Returns dict with T (4x4 float64, T.P ~ Q), direction, per-direction iteration transforms."""
    run = runner or TorchRunner(net)
    cfg = run.cfg
    f2d, f3d = run.image(image)
    enc = {}
    for key, X, idx in (("p", P, idx_P), ("q", Q, idx_Q)):
        fused, logits = run.fuse(run.encode(X, idx), f2d, f3d)
        enc[key] = (fused, logits)
    out = {"directions": {}}
    clouds = {"p": (P, idx_P), "q": (Q, idx_Q)}
    for name, s, t in (("p_to_q", "p", "q"), ("q_to_p", "q", "p")):
        src0, idx_s = clouds[s]
        tgt = np.asarray(clouds[t][0], np.float64)
        fused_t, log_t = enc[t]
        S_t = select(prob1_np(log_t), cfg.frustum_threshold, cfg.min_points_frustum)
        cur = np.asarray(src0, np.float64)
        T = np.eye(4)
        iters = []
        for it in range(cfg.iterations):
            if it == 0:
                fused_s, log_s = enc[s]
            else:
                fused_s, log_s = run.fuse(run.encode(cur.astype(np.float32), moved_inputs(idx_s, T[:3, :3])), f2d, f3d)
            pf_s = prob1_np(log_s)
            S_s = select(pf_s, cfg.frustum_threshold, cfg.min_points_frustum)
            ol_s, ol_t, d_s, d_t = run.overlap(fused_s[:, S_s], fused_t[:, S_t])
            po_s, po_t = prob1_np(ol_s), prob1_np(ol_t)
            ls = select(po_s, cfg.overlap_threshold, cfg.min_points_overlap)
            lt = select(po_t, cfg.overlap_threshold, cfg.min_points_overlap)
            target = soft_targets(d_s[ls], d_t[lt], tgt[S_t[lt]], cfg.temperature)
            w = po_s[ls]
            src_pts = cur[S_s[ls]]
            R, tv = kabsch_np(src_pts, target, w)
            res = float((w * np.linalg.norm(src_pts @ R.T + tv - target, axis=1)).sum() / max(w.sum(), 1e-12))
            cur = transform_np(make_T(R, tv), cur)
            T = make_T(R, tv) @ T
            rec = {"T_step": make_T(R, tv), "T": T.copy(), "residual": res}
            if details:
                rec.update({"frustum_prob_src": pf_s, "stage1_src": S_s, "stage1_tgt": S_t,
                            "overlap_prob_src": po_s, "overlap_prob_tgt": po_t,
                            "stage2_src": S_s[ls], "stage2_tgt": S_t[lt], "weights": w,
                            "frustum_prob_tgt": prob1_np(log_t)})
            iters.append(rec)
        out["directions"][name] = {"iterations": iters, "T": T, "residual": iters[-1]["residual"]}
    pq, qp = out["directions"]["p_to_q"], out["directions"]["q_to_p"]
    if pq["residual"] <= qp["residual"]:
        out["direction"], out["T"] = "p_to_q", pq["T"]
    else:
        out["direction"], out["T"] = "q_to_p", inv_T(qp["T"])
    out["frustum_prob_p"] = prob1_np(enc["p"][1])
    out["frustum_prob_q"] = prob1_np(enc["q"][1])
    if details:
        out["fused_p"], out["fused_q"] = enc["p"][0], enc["q"][0]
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
        if not self.cfg.use_image or image is None:
            return None, None
        return tuple(self.s["image_encoder"].run(["f2d", "f3d_mimic"], {"image": np.ascontiguousarray(image, np.float32)}))

    def encode(self, pts, idx):
        feeds = {"points": np.ascontiguousarray(pts, np.float32)[None]}
        for n in encoder_input_names(self.cfg):
            feeds[n] = np.ascontiguousarray(idx[n])[None]
        return self.s["point_encoder"].run(["features"], feeds)[0]

    def fuse(self, feats, f2d, f3d):
        feeds = {"point_features": np.asarray(feats, np.float32)}
        if self.cfg.use_image:
            feeds.update({"f2d": f2d, "f3d_mimic": f3d})
        fused, logits = self.s["fusion"].run(["fused", "frustum_logits"], feeds)
        return fused, logits[0]

    def overlap(self, fp, fq):
        out = self.s["overlap"].run(["overlap_logits_p", "overlap_logits_q", "desc_p", "desc_q"],
                                    {"fused_p": np.ascontiguousarray(fp), "fused_q": np.ascontiguousarray(fq)})
        return tuple(o[0] for o in out)

    def aligned(self, fp, fq, near_p, near_q):
        out = self.s["aligned_overlap"].run(["aligned_logits_p", "aligned_logits_q"], {
            "fused_p": np.ascontiguousarray(fp), "fused_q": np.ascontiguousarray(fq),
            "near_p": np.asarray(near_p, np.float32)[None, :, None], "near_q": np.asarray(near_q, np.float32)[None, :, None]})
        return tuple(o[0] for o in out)
