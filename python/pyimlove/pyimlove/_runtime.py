"""Which ONNX Runtime library the native module loads: `ORT_DYLIB_PATH` when set, else the one in
this interpreter's `onnxruntime` wheel (the CLI looks for the repo's `.venv`, which an interpreter
elsewhere may not have), else the CLI's own search."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path
from typing import Optional


def wheel_library() -> Optional[str]:
    """The ONNX Runtime library inside the installed `onnxruntime` package, without importing it."""
    spec = importlib.util.find_spec("onnxruntime")
    if spec is None or not spec.submodule_search_locations:
        return None
    names = ("libonnxruntime.dylib", "onnxruntime.dll")
    found = []
    for root in spec.submodule_search_locations:
        capi = Path(root) / "capi"
        if capi.is_dir():
            found += [p for p in capi.iterdir() if p.name.startswith("libonnxruntime.so") or p.name in names]
    return str(sorted(found)[-1]) if found else None


def point_to_runtime() -> None:
    """Sets `ORT_DYLIB_PATH` to the wheel's library unless it is set already."""
    if not os.environ.get("ORT_DYLIB_PATH"):
        lib = wheel_library()
        if lib is not None:
            os.environ["ORT_DYLIB_PATH"] = lib
