"""python -m imlove.train --config CONFIG --data DIR [--data DIR2 ...] --val DIR --out RUN_DIR
                          [--minutes M] [--resume] [--no-image] [--threads T]"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import random
import sys
import time
from datetime import datetime, timezone

import numpy as np
import torch

from .config import load_config
from .data import Triplet, list_triplets, make_sample
from .geometry import registration_metrics, simulated_estimate
from .infer import TorchRunner, aligned_overlap, register
from .losses import aligned_only_loss, forward_loss
from .model import ImLoveNet


def _pr(pred, gt):
    pred, gt = np.asarray(pred, bool), np.asarray(gt, bool)
    tp = float((pred & gt).sum())
    return tp, float(pred.sum()), float(gt.sum())


def average_precision(scores, labels) -> float:
    """Area under the precision-recall curve (the mean of the precisions at each positive, ranked
    by score, ties broken by order); nan without positives."""
    scores, labels = np.asarray(scores, np.float64), np.asarray(labels, bool)
    if labels.sum() == 0:
        return float("nan")
    order = np.argsort(-scores, kind="stable")
    hits = labels[order]
    precision = np.cumsum(hits) / np.arange(1, len(hits) + 1)
    return float(precision[hits].mean())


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
        r = register(net, s["P"], s["Q"], s["idx_P"], s["idx_Q"], s["image"][None] if cfg.use_image else None,
                     runner=run, details=True)
        if cfg.aligned_overlap:
            T_est = simulated_estimate(sim_rng, s["T"], s["P"], s["P_overlap"], cfg)
            pp, pq = aligned_overlap(run, r["fused_p"], r["fused_q"], s["P"], s["Q"], T_est)
            al += _pr(pp > cfg.overlap_threshold, s["P_overlap"])
            al += _pr(pq > cfg.overlap_threshold, s["Q_overlap"])
        Ts.append(r["T"])
        Gs.append(s["T"])
        dirs[r["direction"]] += 1
        fr += _pr(r["frustum_prob_p"] > cfg.frustum_threshold, s["P_frustum"])
        fr += _pr(r["frustum_prob_q"] > cfg.frustum_threshold, s["Q_frustum"])
        for prob, lab in ((r["frustum_prob_p"], s["P_frustum"]), (r["frustum_prob_q"], s["Q_frustum"])):
            fr_scores[0].append(prob)
            fr_scores[1].append(lab)
        it0 = r["directions"]["p_to_q"]["iterations"][0]
        for key, lab, stage1 in (("overlap_prob_src", s["P_overlap"], it0["stage1_src"]),
                                 ("overlap_prob_tgt", s["Q_overlap"], it0["stage1_tgt"])):
            pred = np.zeros(len(lab), bool)
            pred[stage1[it0[key] > cfg.overlap_threshold]] = True
            ov += _pr(pred, lab)
            prob = np.zeros(len(lab))
            prob[stage1] = it0[key]
            ov_scores[0].append(prob)
            ov_scores[1].append(lab)
    m = registration_metrics(Ts, Gs)
    m["frustum_precision"] = fr[0] / max(fr[1], 1)
    m["frustum_recall"] = fr[0] / max(fr[2], 1)
    m["overlap_precision"] = ov[0] / max(ov[1], 1)
    m["overlap_recall"] = ov[0] / max(ov[2], 1)
    m["frustum_ap"] = average_precision(np.concatenate(fr_scores[0]), np.concatenate(fr_scores[1]))
    m["overlap_ap"] = average_precision(np.concatenate(ov_scores[0]), np.concatenate(ov_scores[1]))
    m["frustum_label_rate"] = float(np.concatenate(fr_scores[1]).mean())
    m["overlap_label_rate"] = float(np.concatenate(ov_scores[1]).mean())
    if cfg.aligned_overlap:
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


def load_sets(dirs, cfg, limit=None):
    out = []
    for d in dirs:
        folders = list_triplets(d)
        if limit:
            folders = folders[:limit]
        for f in folders:
            t = Triplet(f, cfg)
            if len(t.PI) > 20000:  # keep memory small: P_I is only sampled to N points
                sel = np.random.default_rng(0).choice(len(t.PI), 20000, replace=False)
                t.PI, t.PI_pixels = t.PI[sel], t.PI_pixels[sel]
            out.append(t)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m imlove.train")
    ap.add_argument("--config", default="cpu", help="preset (cpu, paper, tiny) or JSON file")
    ap.add_argument("--data", action="append", required=True)
    ap.add_argument("--val", action="append", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--minutes", type=float, default=None, help="wall-clock training budget")
    ap.add_argument("--max-steps", type=int, default=None)
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--init", default=None,
                    help="start from this checkpoint's weights (tensors whose name and shape match; the rest "
                         "keep their fresh initialisation), with a fresh optimiser and schedule")
    ap.add_argument("--no-image", action="store_true", help="ablation B: no image branch")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--val-every", type=int, default=1, help="validate every K epochs")
    ap.add_argument("--steps-per-epoch", type=int, default=None,
                    help="steps per epoch (default: one pass over the training triplets)")
    ap.add_argument("--limit", type=int, default=None, help="use only the first K triplets per set")
    ap.add_argument("--keep-every", type=int, default=0,
                    help="also keep the weights of every K-th epoch as epN.pt (for scripts/select_checkpoint.sh)")
    ap.add_argument("--train-only", choices=["aligned_overlap"], default=None,
                    help="train only this part (with --init): aligned_overlap = the after-registration overlap "
                         "head on its loss L_A, everything else frozen")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)

    torch.set_num_threads(args.threads)
    cfg = load_config(args.config)
    if args.no_image:
        cfg.use_image = False
        if not cfg.name.endswith("-b"):
            cfg.name += "-b"
    os.makedirs(args.out, exist_ok=True)
    random.seed(cfg.seed)
    np.random.seed(cfg.seed)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)

    t0 = time.time()
    train_set = load_sets(args.data, cfg, args.limit)
    val_set = load_sets(args.val, cfg, args.limit)
    val_samples = [make_sample(t, cfg, None, train=False) for t in val_set]
    print(f"loaded {len(train_set)} training / {len(val_set)} validation triplets in {time.time() - t0:.1f}s",
          flush=True)

    net = ImLoveNet(cfg)
    if args.train_only:
        if not (cfg.aligned_overlap and args.init):
            ap.error("--train-only aligned_overlap needs a config with aligned_overlap and --init")
        for n, p in net.named_parameters():
            p.requires_grad = n.startswith("overlap.aligned_head.")

    def train_mode():
        # with --train-only the frozen parts keep their batch-norm statistics (the head has none)
        net.train(not args.train_only)

    opt = torch.optim.AdamW(net.param_groups(cfg), weight_decay=cfg.weight_decay)
    base_lrs = [g["lr"] for g in opt.param_groups]
    state = {"epoch": 0, "step": 0, "elapsed_s": 0.0, "history": [], "best": None}
    last_path = os.path.join(args.out, "last.pt")
    if args.resume and os.path.exists(last_path):
        ck = torch.load(last_path, weights_only=False)
        net.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optim"])
        state = ck["state"]
        rng = np.random.default_rng(cfg.seed + 1000 * state["epoch"])
        torch.manual_seed(cfg.seed + state["epoch"])
        print(f"resumed from epoch {state['epoch']} step {state['step']}", flush=True)
    elif args.init:
        ck = torch.load(args.init, weights_only=False)
        own = net.state_dict()
        take = {k: v for k, v in ck["model"].items() if k in own and own[k].shape == v.shape}
        net.load_state_dict(take, strict=False)
        rng = np.random.default_rng(cfg.seed + 1)   # not the first stage's sample order again
        state["init"] = {"path": args.init, "epoch": ck.get("state", {}).get("epoch")}
        fresh = sorted(set(own) - set(take))
        print(f"initialised {len(take)} of {len(own)} tensors from {args.init}"
              + (f"; fresh: {', '.join(fresh)}" if fresh else ""), flush=True)
    ident = identity_metrics(val_samples)
    print("identity:", fmt(ident), flush=True)
    cfg.save(os.path.join(args.out, "config.json"))
    budget = None if args.minutes is None else args.minutes * 60.0
    session_start = time.time() - state["elapsed_s"]

    def save(tag_best=False, final=False, val=None):
        ck = {"model": net.state_dict(), "optim": opt.state_dict(), "state": state, "config": cfg.to_dict()}
        torch.save(ck, last_path + ".tmp")
        os.replace(last_path + ".tmp", last_path)
        if tag_best:
            torch.save({"model": net.state_dict(), "config": cfg.to_dict(), "state": state},
                       os.path.join(args.out, "best.pt"))
        metrics = {
            "command": "python -m imlove.train " + " ".join(argv if argv is not None else sys.argv[1:]),
            "config": cfg.to_dict(), "train_data": args.data, "val_data": args.val,
            "train_triplets": len(train_set), "val_triplets": len(val_set),
            "machine": {"platform": platform.platform(), "processor": platform.processor(),
                        "torch_threads": args.threads, "cpu_count": os.cpu_count(),
                        "cuda": torch.cuda.is_available()},
            "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "elapsed_s": state["elapsed_s"], "epochs": state["epoch"], "steps": state["step"],
            "identity": ident, "best": state["best"], "best_heads": state.get("best_heads"), "last": val, "history": state["history"],
            "final": final,
        }
        with open(os.path.join(args.out, "metrics.json"), "w") as f:
            json.dump(metrics, f, indent=2)

    train_mode()
    # a resumed run whose budget is spent trains no further
    done = budget is not None and state["elapsed_s"] >= budget
    if done:
        print(f"budget of {args.minutes} min already spent ({state['elapsed_s'] / 60:.1f} min)", flush=True)
    while state["epoch"] < cfg.epochs and not done:
        order = rng.permutation(len(train_set))
        nb = len(order) // cfg.batch_size if len(order) >= cfg.batch_size else 1
        if args.steps_per_epoch:
            nb = args.steps_per_epoch
            order = np.concatenate([order] * (-(-nb * cfg.batch_size // len(order))))[:nb * cfg.batch_size]
        ep_t = time.time()
        run = {}
        for bi in range(nb):
            batch = [make_sample(train_set[i], cfg, rng, train=True)
                     for i in order[bi * cfg.batch_size:(bi + 1) * cfg.batch_size]]
            if budget is not None:
                frac = min(1.0, (time.time() - session_start) / budget)
                for g, lr in zip(opt.param_groups, base_lrs):
                    g["lr"] = lr * max(0.05, 0.5 * (1 + math.cos(math.pi * frac)))
            if budget is not None:
                prog = min(1.0, (time.time() - session_start) / budget)
            elif args.max_steps:
                prog = state["step"] / args.max_steps
            else:
                prog = state["epoch"] / max(cfg.epochs, 1)
            beta_scale = float(np.clip((prog - cfg.pose_warmup) / 0.1, 0.0, 1.0)) if cfg.pose_warmup > 0 else 1.0
            out = aligned_only_loss(net, batch, rng) if args.train_only else forward_loss(net, batch, rng, beta_scale)
            out["beta_scale"] = beta_scale
            loss = out["loss"]
            opt.zero_grad()
            if torch.isfinite(loss):
                loss.backward()
                gn = torch.nn.utils.clip_grad_norm_([p for g in opt.param_groups for p in g["params"]], 5.0)
                if torch.isfinite(gn):
                    opt.step()
            state["step"] += 1
            for k, v in out.items():
                run.setdefault(k, []).append(float(v.detach()) if torch.is_tensor(v) else float(v))
            if not args.quiet and (bi % 5 == 0 or bi == nb - 1):
                el = time.time() - ep_t
                print(f"\repoch {state['epoch'] + 1} [{bi + 1}/{nb}] {el / (bi + 1):.1f}s/step "
                      + " ".join(f"{k} {np.mean(v[-20:]):.3f}" for k, v in run.items()), end="", flush=True)
            state["elapsed_s"] = time.time() - session_start
            if args.max_steps is not None and state["step"] >= args.max_steps:
                done = True
            if budget is not None and state["elapsed_s"] > budget:
                done = True
            if done:
                break
        state["epoch"] += 1
        print(flush=True)
        train_summary = {k: float(np.mean(v)) for k, v in run.items()}
        val = None
        if state["epoch"] % args.val_every == 0 or done:
            val = evaluate(net, val_samples)
            train_mode()
            print(f"epoch {state['epoch']} val: {fmt(val)}  ({state['elapsed_s'] / 60:.1f} min)", flush=True)
        state["history"].append({"epoch": state["epoch"], "step": state["step"], "elapsed_s": state["elapsed_s"],
                                 "train": train_summary, "val": val})
        is_best = False
        if val is not None:
            key = (val["registration_recall"], -val["mie_rot_deg"])
            b = state["best"]
            if b is None or key > (b["registration_recall"], -b["mie_rot_deg"]):
                state["best"] = dict(val, epoch=state["epoch"])
                is_best = True
        if val is not None and not args.train_only:
            # the heads' own best: frustum AP + overlap AP on validation, before any registration
            heads = val["frustum_ap"] + val["overlap_ap"]
            hb = state.get("best_heads")
            if np.isfinite(heads) and (hb is None or heads > hb["frustum_ap"] + hb["overlap_ap"]):
                state["best_heads"] = dict(val, epoch=state["epoch"])
                torch.save({"model": net.state_dict(), "config": cfg.to_dict(), "state": state},
                           os.path.join(args.out, "best_heads.pt"))
        save(tag_best=is_best, final=done or state["epoch"] >= cfg.epochs, val=val)
        if args.keep_every and state["epoch"] % args.keep_every == 0:
            torch.save({"model": net.state_dict(), "config": cfg.to_dict(), "state": state},
                       os.path.join(args.out, f"ep{state['epoch']}.pt"))
    print("done", flush=True)


if __name__ == "__main__":
    main()
