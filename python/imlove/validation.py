"""Validation metrics of the inference path: `evaluate` (registration, frustum and overlap precision,
recall, average precision and precision at 50% recall, the after-registration head),
`identity_metrics` (the identity estimate and "everything in the frustum / overlap"), `fmt` (one
log line)."""
from __future__ import annotations

import numpy as np

from .geometry import registration_metrics, simulated_estimate
from .infer import TorchRunner, aligned_overlap, register


def _pr(pred, gt):
    pred, gt = np.asarray(pred, bool), np.asarray(gt, bool)
    tp = float((pred & gt).sum())
    return tp, float(pred.sum()), float(gt.sum())


def _ranked(scores, labels):
    """The labels ranked by descending score (ties broken by order), the true positives and the
    precision at each rank; None without positives."""
    scores, labels = np.asarray(scores, np.float64), np.asarray(labels, bool)
    if labels.sum() == 0:
        return None
    hits = labels[np.argsort(-scores, kind="stable")]
    tp = np.cumsum(hits)
    return hits, tp, tp / np.arange(1, len(hits) + 1)


def average_precision(scores, labels) -> float:
    """Area under the precision-recall curve (the mean of the precisions at each positive, ranked
    by score, ties broken by order); nan without positives."""
    r = _ranked(scores, labels)
    if r is None:
        return float("nan")
    hits, _, precision = r
    return float(precision[hits].mean())


def precision_at_recall(scores, labels, recall=0.5) -> float:
    """The highest precision of any score threshold whose recall is at least `recall` (the ranking of
    `average_precision`); nan without positives."""
    r = _ranked(scores, labels)
    if r is None:
        return float("nan")
    _, tp, precision = r
    return float(precision[tp >= recall * tp[-1]].max())


def evaluate(net, val_samples, runner=None):
    """Validation metrics of the inference path (imlove.infer.register); with an after-registration
    overlap head, also its precision and recall at estimates simulated from the ground truth (a fixed
    seed, so every epoch sees the same ones)."""
    if net is not None:
        net.eval()
    run = runner or TorchRunner(net)
    cfg = run.cfg
    al = np.zeros(3)
    sim_rng = np.random.default_rng(12345)
    Ts, Gs = [], []
    fr = np.zeros(3)
    ov = np.zeros(3)
    dirs = {"p_to_q": 0, "q_to_p": 0}
    # per point: (stage-1 probability, frustum label), (stage-2 probability, overlap label) with
    # points outside the stage-1 set at 0 (the heads as the pipeline runs them, before registration)
    fr_scores, ov_scores = [[], []], [[], []]
    for s in val_samples:
        r = register(net, s["P"], s["Q"], s["idx_P"], s["idx_Q"], s["image"][None] if cfg.model.use_image else None,
                     runner=run, details=True)
        if cfg.model.aligned_overlap:
            T_est = simulated_estimate(sim_rng, s["T"], s["P"], s["P_overlap"], cfg)
            pp, pq = aligned_overlap(run, r.fused_p, r.fused_q, s["P"], s["Q"], T_est)
            al += _pr(pp > cfg.inference.overlap_threshold, s["P_overlap"])
            al += _pr(pq > cfg.inference.overlap_threshold, s["Q_overlap"])
        Ts.append(r.T)
        Gs.append(s["T"])
        dirs[r.direction] += 1
        fr += _pr(r.frustum_prob_p > cfg.inference.frustum_threshold, s["P_frustum"])
        fr += _pr(r.frustum_prob_q > cfg.inference.frustum_threshold, s["Q_frustum"])
        for prob, lab in ((r.frustum_prob_p, s["P_frustum"]), (r.frustum_prob_q, s["Q_frustum"])):
            fr_scores[0].append(prob)
            fr_scores[1].append(lab)
        it0 = r.directions["p_to_q"].iterations[0].stages
        for p_ov, lab, stage1 in ((it0.overlap.prob_src, s["P_overlap"], it0.stage1.src),
                                  (it0.overlap.prob_tgt, s["Q_overlap"], it0.stage1.tgt)):
            pred = np.zeros(len(lab), bool)
            pred[stage1[p_ov > cfg.inference.overlap_threshold]] = True
            ov += _pr(pred, lab)
            prob = np.zeros(len(lab))
            prob[stage1] = p_ov
            ov_scores[0].append(prob)
            ov_scores[1].append(lab)
    m = registration_metrics(Ts, Gs)
    m["frustum_precision"] = fr[0] / max(fr[1], 1)
    m["frustum_recall"] = fr[0] / max(fr[2], 1)
    m["overlap_precision"] = ov[0] / max(ov[1], 1)
    m["overlap_recall"] = ov[0] / max(ov[2], 1)
    for head, (scores, labels) in (("frustum", fr_scores), ("overlap", ov_scores)):
        scores, labels = np.concatenate(scores), np.concatenate(labels)
        m[f"{head}_ap"] = average_precision(scores, labels)
        m[f"{head}_precision_at_recall_50"] = precision_at_recall(scores, labels, 0.5)
        m[f"{head}_label_rate"] = float(labels.mean())
    if cfg.model.aligned_overlap:
        m["aligned_overlap_precision"] = al[0] / max(al[1], 1)
        m["aligned_overlap_recall"] = al[0] / max(al[2], 1)
    m["chosen_directions"] = dirs
    return m


def identity_metrics(val_samples):
    m = registration_metrics([np.eye(4)] * len(val_samples), [s["T"] for s in val_samples])
    # "predict everything in the frustum / overlap" baseline
    fr = np.zeros(3)
    ov = np.zeros(3)
    for s in val_samples:
        for k in ("P_frustum", "Q_frustum"):
            fr += _pr(np.ones(len(s[k]), bool), s[k])
        for k in ("P_overlap", "Q_overlap"):
            ov += _pr(np.ones(len(s[k]), bool), s[k])
    m["frustum_precision"] = fr[0] / max(fr[1], 1)
    m["frustum_recall"] = 1.0
    m["overlap_precision"] = ov[0] / max(ov[1], 1)
    m["overlap_recall"] = 1.0
    return m


def fmt(m):
    return (f"RRE {m['mie_rot_deg']:.2f}deg RTE {m['mie_trans_m']:.3f}m recall {m['registration_recall']:.3f} "
            f"frP {m['frustum_precision']:.3f} frR {m['frustum_recall']:.3f} "
            f"ovP {m['overlap_precision']:.3f} ovR {m['overlap_recall']:.3f}"
            + (f" frAP {m['frustum_ap']:.3f} ovAP {m['overlap_ap']:.3f}" if "frustum_ap" in m else "")
            + (f" aligned ovP {m['aligned_overlap_precision']:.3f} ovR {m['aligned_overlap_recall']:.3f}"
               if "aligned_overlap_precision" in m else ""))
