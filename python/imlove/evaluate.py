"""Evaluate a checkpoint (PyTorch) or an exported model folder (onnxruntime) on a triplet set.

  python -m imlove.evaluate --model models/imlove-kitchen --data data/redkitchen-test --out metrics_test.json
  python -m imlove.evaluate --checkpoint runs/x/best.pt --data DIR --out JSON [--image other-pair]

`--image other-pair` gives each triplet the image of the triplet half the list away (the rule of
`imlove eval --image other-pair`) while its labels stay its own: the image ablation of the heads
(a frustum head that reads the image falls toward its label rate).
"""
from __future__ import annotations

import argparse
import json
import time

import torch

from .data import Triplet, list_triplets, make_sample


def with_other_images(samples):
    """Each sample with the image of the sample len/2 further on (cyclically)."""
    n = len(samples)
    return [dict(s, image=samples[(i + n // 2) % n]["image"]) for i, s in enumerate(samples)]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m imlove.evaluate")
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--model", help="exported model folder (runs the ONNX graphs)")
    g.add_argument("--checkpoint")
    ap.add_argument("--data", action="append", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--image", choices=["own", "other-pair"], default="own")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    from .infer import OnnxRunner, TorchRunner
    from .validation import evaluate, fmt, identity_metrics
    if args.model:
        runner = OnnxRunner(args.model, args.threads)
    else:
        from .export import load_net
        runner = TorchRunner(load_net(args.checkpoint)[0])
    cfg = runner.cfg
    t0 = time.time()
    samples = [make_sample(Triplet(f, cfg), cfg, None, train=False) for d in args.data for f in list_triplets(d)]
    if args.image == "other-pair":
        samples = with_other_images(samples)

    m = evaluate(None, samples, runner=runner)
    out = {"source": args.model or args.checkpoint, "backend": "onnxruntime" if args.model else "torch",
           "data": args.data, "image": args.image, "n": len(samples), "metrics": m,
           "identity": identity_metrics(samples), "seconds": time.time() - t0}
    with open(args.out, "w") as f:
        json.dump(out, f, indent=2)
    print(fmt(m))
    print("identity:", fmt(out["identity"]))


if __name__ == "__main__":
    main()
