"""`Registrar.register_many`: pairs one after the other, on threads of this process, or through
an executor (a process pool, a Dask or Ray cluster) whose workers each load the model once."""

from __future__ import annotations

import concurrent.futures as cf
from typing import TYPE_CHECKING, Any, Callable, Dict, List, Optional, Tuple, Union

from . import _core
from ._inputs import cloud_arg, image_arg
from ._result import Result

if TYPE_CHECKING:
    from ._registrar import Registrar

Outcome = Union[Result, BaseException]


def _bar(total: int, progress: bool):
    if not progress:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="pair")


def register_in_worker(model_dir: str, threads: int, options: Dict[str, Any], p: Any, q: Any, image: Any) -> Result:
    """One pair in an executor's worker, with that process's shared registrar (a top-level
    function, so that it pickles)."""
    from ._registrar import shared_registrar

    return shared_registrar(model_dir, threads).register(p, q, image, **options)


def _triple(pair: Any) -> Tuple[Any, Any, Any]:
    pair = tuple(pair)
    if len(pair) != 3:
        raise ValueError(f"a pair is (p, q, image), got {len(pair)} items")
    return pair


def _portable(pair: Any) -> Tuple[Any, Any, Any]:
    """`pair` as paths and arrays (checked here, pickled cheaply), whatever objects it came as."""
    p, q, image = _triple(pair)
    return cloud_arg("P", p), cloud_arg("Q", q), image_arg(image)


def _collect(futures: List[Any], bar: Any, errors: str) -> List[Optional[Outcome]]:
    out: List[Optional[Outcome]] = [None] * len(futures)
    index = {id(f): i for i, f in enumerate(futures)}
    # Real concurrent.futures futures are taken as they finish; other Future-like objects in order.
    done = cf.as_completed(futures) if all(isinstance(f, cf.Future) for f in futures) else futures
    try:
        for f in done:
            i = index[id(f)]
            try:
                out[i] = f.result()
            except Exception as e:
                if errors == "raise":
                    raise
                out[i] = e
            if bar is not None:
                bar.update(1)
    except BaseException:
        for f in futures:
            f.cancel()
        raise
    return out


def register_many(registrar: "Registrar", pairs: List[Any], jobs: int, executor: Any, progress: bool, errors: str,
                  options: Dict[str, Any]) -> List[Outcome]:
    if errors not in ("raise", "return"):
        raise ValueError(f"errors: {errors!r} is not one of raise, return")
    if int(jobs) < 1:
        raise ValueError(f"jobs: {jobs!r} is not a number of jobs >= 1")
    _core.check_options(options)
    bar = _bar(len(pairs), progress)
    try:
        if executor is None and int(jobs) == 1:
            return [_one(lambda: registrar.register(*_triple(pair), **options), errors, bar) for pair in pairs]
        # Each pair's inputs are checked and made portable here; a bad one fails before it is sent.
        ready = [_one(lambda: _portable(pair), errors, None) for pair in pairs]
        todo = [i for i, x in enumerate(ready) if not isinstance(x, BaseException)]
        if bar is not None:
            bar.update(len(pairs) - len(todo))
        out: List[Any] = list(ready)
        if executor is not None:
            futures = [executor.submit(register_in_worker, registrar.model_dir, registrar.threads, options, *ready[i])
                       for i in todo]
            done = _collect(futures, bar, errors)
        else:
            # Threads share this process's pool: each pair's photo pose on a thread of its own, so
            # that it does not hold up the other pairs' work (the same results; `eval --jobs`).
            options = {"photo_on_one_thread": True, **options}
            with cf.ThreadPoolExecutor(int(jobs)) as pool:
                done = _collect([pool.submit(registrar.register, *ready[i], **options) for i in todo], bar, errors)
        for i, r in zip(todo, done):
            out[i] = r
        return out
    finally:
        if bar is not None:
            bar.close()


def _one(call: Callable[[], Any], errors: str, bar: Any) -> Any:
    """`call()`, or with `errors="return"` the exception it raised."""
    try:
        return call()
    except Exception as e:
        if errors == "raise":
            raise
        return e
    finally:
        if bar is not None:
            bar.update(1)
