"""`Registrar`: a model loaded once and reused for every pair; `register`: the same through a
shared default one per (model folder, threads)."""

from __future__ import annotations

import logging
import os
import threading
from typing import Any, Dict, Iterable, List, Optional, Tuple, Union

from . import _batch, _core
from ._inputs import cloud_arg, image_arg
from ._result import Result

log = logging.getLogger("pyimlove")

PathLike = Union[str, "os.PathLike[str]"]

#: ONNX Runtime intra-op threads per model copy, as `imlove register --threads`.
DEFAULT_THREADS = 2


def default_model_dir() -> str:
    """The model used when none is named, found as the CLI finds it: `$IMLOVE_MODEL`, else the
    shipped default (`models/imlove-kitchen-i6`) of the repo this package lies in or was built
    in, else `models/imlove-kitchen-i6` in the working directory."""
    return os.fspath(_core.default_model_dir(os.path.abspath(__file__)))


def default_options() -> Dict[str, Any]:
    """`register`'s options and their defaults (the CLI's)."""
    return dict(_core.default_options())


class Registrar:
    """The model in `model` (a folder; default: `default_model_dir()`), loaded once with `threads`
    ONNX Runtime intra-op threads and reused for every pair. Calls from several threads at once
    each get their own copy of the model (loaded when first needed; `loads` counts them)."""

    def __init__(self, model: Optional[PathLike] = None, threads: int = DEFAULT_THREADS):
        model_dir = default_model_dir() if model is None else os.fspath(model)
        self._core = _core.Registrar(os.path.abspath(model_dir), int(threads))

    @property
    def model_dir(self) -> str:
        return os.fspath(self._core.model_dir)

    @property
    def model_name(self) -> str:
        return self._core.model_name

    @property
    def threads(self) -> int:
        return self._core.threads

    @property
    def loads(self) -> int:
        """Copies of the model loaded so far (1 unless calls overlapped)."""
        return self._core.loads

    def __repr__(self) -> str:
        return f"Registrar(model={self.model_dir!r}, threads={self.threads})  # {self.model_name}"

    def __reduce__(self):
        # Sent to another process (a pool's, a cluster's), it loads the model there anew.
        return (Registrar, (self.model_dir, self.threads))

    def register(self, p: Any, q: Any, image: Any, **options: Any) -> Result:
        """Registers P to Q with `image`: T with T·P ≈ Q, as `imlove register`. `p`, `q`: N x 3
        arrays, `(points, colours)` pairs, objects with `.points` (and `.colors`) such as
        `open3d.geometry.PointCloud`, or PLY paths; `image`: H x W x 3 uint8 array, PIL image or
        path; `options`: the CLI's register options by their snake_case names. Raises
        `ImloveError` for bad inputs or options and `ModelError` when the model cannot run."""
        raw = self._core.register(cloud_arg("P", p), cloud_arg("Q", q), image_arg(image), options)
        for level, note in raw["notes"]:
            log.log(logging.WARNING if level == "warning" else logging.INFO, note)
        return Result.from_core(raw)

    def register_many(
        self,
        pairs: Iterable[Tuple[Any, Any, Any]],
        jobs: int = 1,
        executor: Any = None,
        progress: bool = True,
        errors: str = "raise",
        **options: Any,
    ) -> List[Union[Result, BaseException]]:
        """Registers every `(p, q, image)` of `pairs` (inputs as for `register`); results in the
        order of `pairs`. `jobs`: pairs at once in this process (threads, each with its own copy of
        the model). `executor`: any `concurrent.futures.Executor`-like object (a process pool, a
        Dask or Ray cluster's executor): each pair is submitted to it, and each worker process
        loads the model once (from this registrar's `model_dir`, which the workers must see).
        `progress`: a tqdm bar where tqdm is installed. `errors`: `"raise"` raises the first
        failure; `"return"` puts the exception in that pair's place."""
        return _batch.register_many(self, list(pairs), jobs, executor, progress, errors, options)


_shared: Dict[Tuple[str, int], Registrar] = {}
_shared_lock = threading.Lock()


def shared_registrar(model: Optional[PathLike] = None, threads: int = DEFAULT_THREADS) -> Registrar:
    """The process's one `Registrar` for (model folder, threads), made on first use."""
    key = (os.path.abspath(default_model_dir() if model is None else os.fspath(model)), int(threads))
    with _shared_lock:
        if key not in _shared:
            _shared[key] = Registrar(*key)
        return _shared[key]


def register(p: Any, q: Any, image: Any, *, model: Optional[PathLike] = None, threads: int = DEFAULT_THREADS,
             **options: Any) -> Result:
    """`Registrar(model, threads).register(p, q, image, **options)` with the model loaded once per
    process: the shortcut for one pair or a few."""
    return shared_registrar(model, threads).register(p, q, image, **options)
