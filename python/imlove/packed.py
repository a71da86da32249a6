"""The file format of a packed triplet (one `.npz`; see imlove.pack for what it keeps): what
imlove.pack writes (pack_arrays, packed_bytes) and what the training loader, imlove.data, reads
(read_pack). Below both, so that neither imports the other's module for it."""
from __future__ import annotations

import io
import json
from typing import Dict

import numpy as np
from PIL import Image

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
    """The arrays of one packed triplet from a loaded imlove.data.Triplet (what they keep: imlove.pack's docstring)."""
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
