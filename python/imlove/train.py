"""python -m imlove.train --config CONFIG --data DIR [--data DIR2 ...] --val DIR --out RUN_DIR
                          [--minutes M] [--resume] [--no-image] [--threads T]

CONFIG: a base preset (cpu, paper, tiny), a shipped model's recipe (experiments/imlove-kitchen-i6, or
its name imlove-kitchen-i6, or the name its config sets, cpu-rgb-i6) or a JSON config file.

A thin loop over the config: `load` (config, data, network, optimiser; resumed or initialised),
then per epoch `train_epoch` (the steps of imlove.losses), validation (imlove.validation.evaluate),
`select` (best.pt by registration, best_heads.pt by the heads' average precision) and `save`
(last.pt, metrics.json)."""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import random
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Dict, List, Optional

import numpy as np
import torch

from .config import Config, describe_specs, load_config
from .data import Triplet, list_triplets, make_sample, prefill_draws
from .losses import aligned_only_loss, forward_loss
from .model import ImLoveNet, device_of
from .validation import average_precision, evaluate, fmt, identity_metrics  # noqa: F401 (average_precision: old import path)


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


def parse_args(argv=None):
    ap = argparse.ArgumentParser(prog="python -m imlove.train")
    ap.add_argument("--config", default="cpu", help="the training config: " + describe_specs())
    ap.add_argument("--data", action="append", required=True)
    ap.add_argument("--val", action="append", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--minutes", type=float, default=None, help="wall-clock training budget")
    ap.add_argument("--max-steps", type=int, default=None)
    ap.add_argument("--epochs", type=int, default=None,
                    help="stop after this many epochs in all (default: the config's; the learning rate still "
                         "follows --minutes)")
    ap.add_argument("--resume", action="store_true")
    ap.add_argument("--init", default=None,
                    help="start from this checkpoint's weights (tensors whose name and shape match; the rest "
                         "keep their fresh initialisation), with a fresh optimiser and schedule")
    ap.add_argument("--no-image", action="store_true", help="ablation B: no image branch")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--device", default="cpu",
                    help="torch device of the network and the loss (cpu, cuda, cuda:1, or auto: cuda when there "
                         "is one); data preparation and the inference-rule selections stay on the CPU")
    ap.add_argument("--workers", type=int, default=0,
                    help="prepare every triplet's cached point draws up front in this many processes (0: as "
                         "training goes, in the main process)")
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
    return ap, ap.parse_args(argv)


@dataclass
class Run:
    """A training run: its arguments, config, data, network, optimiser and `state` (epoch, step,
    elapsed_s, history, best, best_heads; saved in last.pt)."""
    args: argparse.Namespace
    argv: Optional[List[str]]
    cfg: Config
    train_set: list
    val_set: list
    val_samples: List[Dict]
    net: ImLoveNet
    opt: torch.optim.Optimizer
    base_lrs: List[float]
    state: Dict
    rng: np.random.Generator
    identity: Dict
    budget: Optional[float]        # seconds (--minutes), None without
    session_start: float           # time.time() at elapsed_s 0

    def path(self, name: str) -> str:
        return os.path.join(self.args.out, name)

    def train_mode(self):
        # with --train-only the frozen parts keep their batch-norm statistics (the head has none)
        self.net.train(not self.args.train_only)

    def weights(self) -> Dict:
        return {"model": _cpu(self.net.state_dict()), "config": self.cfg.to_dict(), "state": self.state}


def _cpu(tensors):
    """A state dict (nested dicts and lists too) with every tensor on the CPU: checkpoints written on an
    accelerator load anywhere without a map_location."""
    if torch.is_tensor(tensors):
        return tensors.cpu()
    if isinstance(tensors, dict):
        return {k: _cpu(v) for k, v in tensors.items()}
    if isinstance(tensors, (list, tuple)):
        return type(tensors)(_cpu(v) for v in tensors)
    return tensors


def _gpu_name(net) -> Optional[str]:
    """The accelerator the network trains on, None on the CPU."""
    dev = device_of(net)
    return torch.cuda.get_device_name(dev) if dev.type == "cuda" else None


def resolve_device(name: str) -> torch.device:
    """--device: "auto" is cuda when PyTorch sees one, else cpu; a named accelerator that is not there
    is an error (a run meant for a GPU does not quietly train on the CPU)."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    dev = torch.device(name)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise SystemExit(f"--device {name}: PyTorch sees no CUDA device (torch {torch.__version__})")
    return dev


def load(ap, args, argv=None) -> Run:
    """The config (with --no-image), the seeded generators, the training and validation triplets, the
    network (--train-only freezes all but the after-registration head) and its optimiser, resumed from
    last.pt (--resume) or initialised from a checkpoint (--init)."""
    torch.set_num_threads(args.threads)
    device = resolve_device(args.device)
    try:
        cfg = load_config(args.config)
    except ValueError as e:
        ap.error(f"--config: {e}")
    if args.epochs is not None:
        cfg.optim.epochs = args.epochs
    if args.no_image:
        cfg.model.use_image = False
        if not cfg.name.endswith("-b"):
            cfg.name += "-b"
    os.makedirs(args.out, exist_ok=True)
    random.seed(cfg.optim.seed)
    np.random.seed(cfg.optim.seed)
    torch.manual_seed(cfg.optim.seed)
    rng = np.random.default_rng(cfg.optim.seed)

    t0 = time.time()
    train_set = load_sets(args.data, cfg, args.limit)
    val_set = load_sets(args.val, cfg, args.limit)
    val_samples = [make_sample(t, cfg, None, train=False) for t in val_set]
    print(f"loaded {len(train_set)} training / {len(val_set)} validation triplets in {time.time() - t0:.1f}s",
          flush=True)
    if args.workers > 0 and cfg.augment.train_cached_draws > 0:
        t0 = time.time()
        prefill_draws(train_set, cfg, args.workers, cfg.optim.seed)
        print(f"prepared {cfg.augment.train_cached_draws} draws of each training triplet in {time.time() - t0:.1f}s "
              f"({args.workers} processes)", flush=True)

    last_path = os.path.join(args.out, "last.pt")
    resuming = args.resume and os.path.exists(last_path)
    init = torch.load(args.init, weights_only=False, map_location="cpu") if args.init and not resuming else None
    # the ImageNet backbone's file is read only when no checkpoint brings the backbone's weights (so
    # a machine without that package's 18 MB of weights can train from --init or --resume)
    brings_backbone = init is not None and any(k.startswith("image_encoder.blocks.") for k in init["model"])
    net = ImLoveNet(cfg, pretrained=not (resuming or brings_backbone)).to(device)
    if args.train_only:
        if not (cfg.model.aligned_overlap and args.init):
            ap.error("--train-only aligned_overlap needs a config with aligned_overlap and --init")
        for n, p in net.named_parameters():
            p.requires_grad = n.startswith("overlap.aligned_head.")

    opt = torch.optim.AdamW(net.param_groups(cfg), weight_decay=cfg.optim.weight_decay)
    base_lrs = [g["lr"] for g in opt.param_groups]
    state = {"epoch": 0, "step": 0, "elapsed_s": 0.0, "history": [], "best": None}
    if resuming:
        ck = torch.load(last_path, weights_only=False, map_location=device)
        net.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optim"])
        state = ck["state"]
        if state.get("folded_norms"):
            net.freeze_image_norms()
        rng = np.random.default_rng(cfg.optim.seed + 1000 * state["epoch"])
        torch.manual_seed(cfg.optim.seed + state["epoch"])
        print(f"resumed from epoch {state['epoch']} step {state['step']}", flush=True)
    elif init is not None:
        ck = init
        own = net.state_dict()
        take = {k: v for k, v in ck["model"].items() if k in own and own[k].shape == v.shape}
        net.load_state_dict(take, strict=False)
        rng = np.random.default_rng(cfg.optim.seed + 1)   # not the first stage's sample order again
        state["init"] = {"path": args.init, "epoch": ck.get("state", {}).get("epoch")}
        if ck.get("state", {}).get("folded_norms"):  # read back from graphs by imlove.recover
            net.freeze_image_norms()
            state["folded_norms"] = True
        fresh = sorted(set(own) - set(take))
        print(f"initialised {len(take)} of {len(own)} tensors from {args.init}"
              + (f"; fresh: {', '.join(fresh)}" if fresh else ""), flush=True)
    ident = identity_metrics(val_samples)
    print("identity:", fmt(ident), f"(device {device})", flush=True)
    cfg.save(os.path.join(args.out, "config.json"))
    budget = None if args.minutes is None else args.minutes * 60.0
    session_start = time.time() - state["elapsed_s"]
    return Run(args, argv, cfg, train_set, val_set, val_samples, net, opt, base_lrs, state, rng, ident, budget,
               session_start)


def _progress(run: Run) -> float:
    """The share of training done: of the time budget, else of --max-steps, else of cfg.optim.epochs."""
    if run.budget is not None:
        return min(1.0, (time.time() - run.session_start) / run.budget)
    if run.args.max_steps:
        return run.state["step"] / run.args.max_steps
    return run.state["epoch"] / max(run.cfg.optim.epochs, 1)


def train_epoch(run: Run):
    """One epoch of steps (a pass over the training triplets, or --steps-per-epoch); the learning rate
    follows a cosine over the time budget, L_T2's weight ramps up after cfg.loss.pose_warmup. Stops early at
    --max-steps or a spent budget. Returns (the mean of each logged value, whether training is done)."""
    args, cfg, state, opt, rng = run.args, run.cfg, run.state, run.opt, run.rng
    order = rng.permutation(len(run.train_set))
    nb = len(order) // cfg.optim.batch_size if len(order) >= cfg.optim.batch_size else 1
    if args.steps_per_epoch:
        nb = args.steps_per_epoch
        order = np.concatenate([order] * (-(-nb * cfg.optim.batch_size // len(order))))[:nb * cfg.optim.batch_size]
    ep_t = time.time()
    log: Dict[str, List[float]] = {}
    done = False
    for bi in range(nb):
        batch = [make_sample(run.train_set[i], cfg, rng, train=True)
                 for i in order[bi * cfg.optim.batch_size:(bi + 1) * cfg.optim.batch_size]]
        if run.budget is not None:
            frac = min(1.0, (time.time() - run.session_start) / run.budget)
            for g, lr in zip(opt.param_groups, run.base_lrs):
                g["lr"] = lr * max(0.05, 0.5 * (1 + math.cos(math.pi * frac)))
        prog = _progress(run)
        beta_scale = float(np.clip((prog - cfg.loss.pose_warmup) / 0.1, 0.0, 1.0)) if cfg.loss.pose_warmup > 0 else 1.0
        if args.train_only:
            out = aligned_only_loss(run.net, batch, rng)
        else:
            out = forward_loss(run.net, batch, rng, beta_scale)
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
            log.setdefault(k, []).append(float(v.detach()) if torch.is_tensor(v) else float(v))
        if not args.quiet and (bi % 5 == 0 or bi == nb - 1):
            el = time.time() - ep_t
            print(f"\repoch {state['epoch'] + 1} [{bi + 1}/{nb}] {el / (bi + 1):.1f}s/step "
                  + " ".join(f"{k} {np.mean(v[-20:]):.3f}" for k, v in log.items()), end="", flush=True)
        state["elapsed_s"] = time.time() - run.session_start
        if args.max_steps is not None and state["step"] >= args.max_steps:
            done = True
        if run.budget is not None and state["elapsed_s"] > run.budget:
            done = True
        if done:
            break
    state["epoch"] += 1
    print(flush=True)
    return {k: float(np.mean(v)) for k, v in log.items()}, done


def select(run: Run, val: Optional[Dict]) -> bool:
    """Keep the bests of a validated epoch: state["best"] by (registration recall, -rotation error),
    returned as whether this epoch is it (save writes best.pt); and, unless --train-only, the heads'
    own best by frustum AP + overlap AP before any registration, written to best_heads.pt here."""
    if val is None:
        return False
    state = run.state
    is_best = False
    key = (val["registration_recall"], -val["mie_rot_deg"])
    b = state["best"]
    if b is None or key > (b["registration_recall"], -b["mie_rot_deg"]):
        state["best"] = dict(val, epoch=state["epoch"])
        is_best = True
    if not run.args.train_only:
        heads = val["frustum_ap"] + val["overlap_ap"]
        hb = state.get("best_heads")
        if np.isfinite(heads) and (hb is None or heads > hb["frustum_ap"] + hb["overlap_ap"]):
            state["best_heads"] = dict(val, epoch=state["epoch"])
            torch.save(run.weights(), run.path("best_heads.pt"))
    return is_best


def save(run: Run, tag_best: bool = False, final: bool = False, val: Optional[Dict] = None) -> None:
    """last.pt (weights, optimiser, state; written atomically), best.pt with `tag_best`, metrics.json
    (command, config, data, machine, identity baseline, bests, the last validation, history)."""
    args, state, cfg = run.args, run.state, run.cfg
    last_path = run.path("last.pt")
    ck = {"model": _cpu(run.net.state_dict()), "optim": _cpu(run.opt.state_dict()), "state": state,
          "config": cfg.to_dict()}
    torch.save(ck, last_path + ".tmp")
    os.replace(last_path + ".tmp", last_path)
    if tag_best:
        torch.save(run.weights(), run.path("best.pt"))
    metrics = {
        "command": "python -m imlove.train " + " ".join(run.argv if run.argv is not None else sys.argv[1:]),
        "config": cfg.to_dict(), "train_data": args.data, "val_data": args.val,
        "train_triplets": len(run.train_set), "val_triplets": len(run.val_set),
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "torch_threads": args.threads, "cpu_count": os.cpu_count(),
                    "cuda": torch.cuda.is_available(), "device": args.device, "gpu": _gpu_name(run.net)},
        "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "elapsed_s": state["elapsed_s"], "epochs": state["epoch"], "steps": state["step"],
        "identity": run.identity, "best": state["best"], "best_heads": state.get("best_heads"), "last": val,
        "history": state["history"], "final": final,
    }
    with open(run.path("metrics.json"), "w") as f:
        json.dump(metrics, f, indent=2)


def main(argv=None):
    ap, args = parse_args(argv)
    run = load(ap, args, argv)
    cfg, state = run.cfg, run.state
    run.train_mode()
    # a resumed run whose budget is spent trains no further
    done = run.budget is not None and state["elapsed_s"] >= run.budget
    if done:
        print(f"budget of {args.minutes} min already spent ({state['elapsed_s'] / 60:.1f} min)", flush=True)
    while state["epoch"] < cfg.optim.epochs and not done:
        train_summary, done = train_epoch(run)
        val = None
        if state["epoch"] % args.val_every == 0 or done:
            val = evaluate(run.net, run.val_samples)
            run.train_mode()
            print(f"epoch {state['epoch']} val: {fmt(val)}  ({state['elapsed_s'] / 60:.1f} min)", flush=True)
        state["history"].append({"epoch": state["epoch"], "step": state["step"], "elapsed_s": state["elapsed_s"],
                                 "train": train_summary, "val": val})
        is_best = select(run, val)
        save(run, tag_best=is_best, final=done or state["epoch"] >= cfg.optim.epochs, val=val)
        if args.keep_every and state["epoch"] % args.keep_every == 0:
            torch.save(run.weights(), run.path(f"ep{state['epoch']}.pt"))
    print("done", flush=True)


if __name__ == "__main__":
    main()
