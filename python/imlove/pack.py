"""python -m imlove.pack [--whole DIR ...] [--data DIR ...] --out PACK [--points M] [--max-mb MB]

Triplet folders (`imlove make-triplets`) as a compact copy that the training loader reads like the
folders: one `.npz` a triplet and a `manifest.json` a set, under PACK/<set name>/. It is what
travels to a machine that has no copy of the data (scripts/gpu_train.sh): a folder of triplets is
about 1 MB, a packed triplet about 50 KB.

What a packed triplet keeps, and what it changes:
- P, Q and P_I reduced to at most M points each (a seeded random subset; their labels, colours and
  P_I's pixels follow), the coordinates as uint16 over the cloud's bounding box (steps under 0.1 mm
  for a 5 m room);
- the image at the model's input size (the same PIL resize as the loader's) as a JPEG of quality 95;
  P_I's colours taken from the full image first, so they are what the folder would give;
- gt.txt and meta.json as they are.
Training then draws its N points from the M kept ones: with M = N every draw is the same points,
in another order (rotations, jitter and colour augmentation stay fresh)."""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from .config import load_config
from .data import Triplet, list_triplets
from .packed import SUFFIX, pack_arrays, packed_bytes, read_pack  # noqa: F401 (read_pack: the old import path)


def _pack_set(d: str, out_root: str, cfg, points: int, limit, rng) -> int:
    """Packs one set (at most `limit` triplets, evenly spaced over it) and returns its bytes."""
    folders = list_triplets(d)
    if limit is not None and len(folders) > limit:
        folders = [folders[i] for i in np.linspace(0, len(folders) - 1, max(limit, 1)).round().astype(int)]
    name = os.path.basename(os.path.normpath(d))
    out = os.path.join(out_root, name)
    os.makedirs(out, exist_ok=True)
    names = []
    for f in folders:
        t = Triplet(f, cfg)
        fn = t.name + SUFFIX
        with open(os.path.join(out, fn), "wb") as fh:
            fh.write(packed_bytes(pack_arrays(t, points, rng)))
        names.append(fn)
    with open(os.path.join(out, "manifest.json"), "w") as fh:
        json.dump({"triplets": names, "packed_from": d, "points": points,
                   "image_size": [cfg.model.image_width, cfg.model.image_height]}, fh, indent=1)
    size = sum(os.path.getsize(os.path.join(out, n)) for n in names)
    print(f"{name}: {len(names)} triplets, {size / 2**20:.1f} MiB", file=sys.stderr)
    return size


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m imlove.pack", description=__doc__.split("\n\n")[0])
    ap.add_argument("--whole", action="append", default=[], help="a set packed whole (repeatable), e.g. validation")
    ap.add_argument("--data", action="append", default=[],
                    help="a set thinned evenly, all alike, to fit --max-mb (repeatable)")
    ap.add_argument("--out", required=True, help="pack folder: one subfolder per set")
    ap.add_argument("--config", default="imlove-kitchen-rgb", help="the config whose image size the pack stores")
    ap.add_argument("--points", type=int, default=1024, help="at most this many points per cloud (M)")
    ap.add_argument("--limit", type=int, default=None, help="at most this many triplets of each --data set")
    ap.add_argument("--max-mb", type=float, default=None, help="the whole pack in at most this many MiB")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    cfg = load_config(args.config)
    cfg.model.point_colors = True  # read P_I's colours from the full image whatever the config
    rng = np.random.default_rng(args.seed)
    total = sum(_pack_set(d, args.out, cfg, args.points, None, rng) for d in args.whole)
    counts = [len(list_triplets(d)) for d in args.data]
    frac = 1.0
    if args.max_mb is not None and args.data:
        # the size of a packed triplet from the first one of each set, then the share of every set that fits
        probe = np.mean([len(packed_bytes(pack_arrays(Triplet(list_triplets(d)[0], cfg), args.points,
                                                      np.random.default_rng(0)))) for d in args.data])
        frac = min(1.0, max(0.0, args.max_mb * 2**20 - total) / (1.03 * probe * sum(counts)))
    for d, n in zip(args.data, counts):
        limit = max(1, int(frac * n))
        total += _pack_set(d, args.out, cfg, args.points, min(limit, args.limit or limit), rng)
    print(f"{args.out}: {total / 2**20:.1f} MiB in all", file=sys.stderr)


if __name__ == "__main__":
    main()
