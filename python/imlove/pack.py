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
import io
import json
import os
import sys
from typing import Dict

import numpy as np
from PIL import Image

from .config import load_config

SUFFIX = ".npz"


def _quantise(x: np.ndarray):
    lo = x.min(axis=0) if len(x) else np.zeros(3, np.float32)
    hi = x.max(axis=0) if len(x) else np.ones(3, np.float32)
    scale = np.maximum(hi - lo, 1e-6).astype(np.float64) / 65535.0
    q = np.round((x - lo) / scale).clip(0, 65535).astype(np.uint16)
    return q, np.stack([lo.astype(np.float64), scale])


def _dequantise(q: np.ndarray, lo_scale: np.ndarray) -> np.ndarray:
    return (q.astype(np.float64) * lo_scale[1] + lo_scale[0]).astype(np.float32)


def pack_arrays(t, points: int, rng: np.random.Generator) -> Dict[str, np.ndarray]:
    """The arrays of one packed triplet from a loaded imlove.data.Triplet (see the module's docstring)."""
    out: Dict[str, np.ndarray] = {}

    def keep(n):
        return np.sort(rng.choice(n, points, replace=False)) if n > points else np.arange(n)

    for key in ("P", "Q"):
        X = getattr(t, key)
        k = keep(len(X))
        out[key], out[f"{key}_box"] = _quantise(X[k])
        rgb = getattr(t, f"{key}_rgb")
        if rgb is not None:
            out[f"{key}_rgb"] = rgb[k]
        out[f"{key}_frustum"] = getattr(t, f"{key}_frustum")[k].astype(np.uint8)
        out[f"{key}_overlap"] = getattr(t, f"{key}_overlap")[k].astype(np.uint8)
    k = keep(len(t.PI))
    out["PI"], out["PI_box"] = _quantise(t.PI[k])
    out["PI_pixels"] = t.PI_pixels[k].astype(np.float32)
    if t.PI_rgb is not None:
        out["PI_rgb"] = t.PI_rgb[k]
    buf = io.BytesIO()
    Image.fromarray(t.image).save(buf, "JPEG", quality=95)
    out["image_jpeg"] = np.frombuffer(buf.getvalue(), np.uint8)
    out["full_size"] = np.array(t.full_size, np.int64)
    out["T"] = t.T
    out["meta"] = np.frombuffer(json.dumps(t.meta).encode(), np.uint8)
    return out


def packed_bytes(arrays: Dict[str, np.ndarray]) -> bytes:
    """The `.npz` file of a packed triplet's arrays."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def read_pack(path: str) -> Dict:
    """A packed triplet's arrays as the loader keeps them: points float32, labels int64, the image as a
    JPEG file object (`image_file`), full_size (w, h) of the original image, colours None where the
    pack has none."""
    z = np.load(path)
    d = {"T": z["T"], "full_size": tuple(int(v) for v in z["full_size"]),
         "image_file": io.BytesIO(z["image_jpeg"].tobytes()),
         "meta": json.loads(z["meta"].tobytes().decode()),
         "PI": _dequantise(z["PI"], z["PI_box"]), "PI_pixels": z["PI_pixels"],
         "PI_rgb": z["PI_rgb"] if "PI_rgb" in z else None}
    for key in ("P", "Q"):
        d[key] = _dequantise(z[key], z[f"{key}_box"])
        d[f"{key}_rgb"] = z[f"{key}_rgb"] if f"{key}_rgb" in z else None
        d[f"{key}_frustum"] = z[f"{key}_frustum"].astype(np.int64)
        d[f"{key}_overlap"] = z[f"{key}_overlap"].astype(np.int64)
    return d


def _pack_set(d: str, out_root: str, cfg, points: int, limit, rng) -> int:
    """Packs one set (at most `limit` triplets, evenly spaced over it) and returns its bytes."""
    from .data import Triplet, list_triplets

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
    ap.add_argument("--config", default="cpu-rgb", help="the config whose image size the pack stores")
    ap.add_argument("--points", type=int, default=1024, help="at most this many points per cloud (M)")
    ap.add_argument("--limit", type=int, default=None, help="at most this many triplets of each --data set")
    ap.add_argument("--max-mb", type=float, default=None, help="the whole pack in at most this many MiB")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    from .data import Triplet, list_triplets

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
