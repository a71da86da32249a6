"""What `register` takes, made into what the native module takes: a cloud is a PLY path or a
`(float32 N x 3 points, colours or None)` pair, an image a path or H x W x 3 uint8 pixels. Shapes
and types are checked here; the contents (NaN, too few points, image size) by the native module,
with the CLI's messages."""

from __future__ import annotations

import os
from typing import Any, Optional, Tuple, Union

import numpy as np

from ._core import ImloveError

CloudArg = Union[str, Tuple[np.ndarray, Optional[np.ndarray]]]
ImageArg = Union[str, np.ndarray]


def _shape(a: np.ndarray) -> str:
    return "(" + ", ".join(str(n) for n in a.shape) + ")"


def _colours(name: str, colours: Any, n: int) -> Optional[np.ndarray]:
    """Colours as uint8 (0..255, kept), floats (0..1, as PLY float colours) or other integers (clamped)."""
    if colours is None:
        return None
    c = np.asarray(colours)
    if c.size == 0 and n > 0:
        return None  # Open3D's clouds without colours have an empty `colors`
    if c.shape != (n, 3) or c.dtype.kind not in "uif":
        raise ImloveError(f"{name}: bad point cloud: colours of shape {_shape(c)} and dtype {c.dtype} for {n} points, "
                          f"expected ({n}, 3) numbers")
    if c.dtype == np.uint8:
        return np.ascontiguousarray(c)
    if c.dtype.kind == "f":
        return np.ascontiguousarray(c, dtype=np.float64)
    return np.clip(c, 0, 255).astype(np.uint8)


def cloud_arg(name: str, cloud: Any) -> CloudArg:
    """`cloud` (a path, an N x 3 array, a `(points, colours)` pair, or an object with `.points` and
    optionally `.colors`, such as `open3d.geometry.PointCloud`) for the native module."""
    if isinstance(cloud, (str, os.PathLike)):
        return os.fspath(cloud)
    colours = None
    if isinstance(cloud, tuple) and len(cloud) == 2:
        points, colours = cloud
    elif hasattr(cloud, "points") and not isinstance(cloud, np.ndarray):
        points, colours = cloud.points, getattr(cloud, "colors", None)
    else:
        points = cloud
    try:
        p = np.asarray(points)
    except Exception as e:  # any object numpy cannot read is a bad cloud
        raise ImloveError(f"{name}: bad point cloud: not an array of points ({type(points).__name__}: {e})") from None
    if p.ndim != 2 or p.shape[1] != 3 or p.dtype.kind not in "uif":
        raise ImloveError(f"{name}: bad point cloud: expected an N x 3 array of points, "
                          f"got shape {_shape(p)} and dtype {p.dtype}")
    return np.ascontiguousarray(p, dtype=np.float32), _colours(name, colours, len(p))


def image_arg(image: Any) -> ImageArg:
    """`image` (a path, a PIL image, or an H x W x 3 uint8 array; H x W grey and H x W x 4 RGBA are
    converted as the CLI converts such files) for the native module."""
    if isinstance(image, (str, os.PathLike)):
        return os.fspath(image)
    if hasattr(image, "convert") and hasattr(image, "mode"):  # a PIL image
        image = image.convert("RGB")
    a = np.asarray(image)
    if a.dtype != np.uint8 or a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (1, 3, 4)):
        raise ImloveError(f"image: bad image: expected an H x W x 3 uint8 array, "
                          f"got shape {_shape(a)} and dtype {a.dtype}")
    if a.ndim == 2:
        a = a[:, :, None]
    if a.shape[2] == 1:
        a = np.repeat(a, 3, axis=2)
    return np.ascontiguousarray(a[:, :, :3])
