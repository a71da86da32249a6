"""pyimlove: imlove's registration of low-overlap point cloud pairs, from Python.

The Rust crate's `register` (the same code and defaults as `imlove register`) over numpy arrays,
Open3D clouds, PIL images or files; the GIL is released while it runs. Not the training package
(`imlove`, PyTorch), which trains and exports the models this one runs.

    import pyimlove
    P, Q, image = pyimlove.read_ply("P.ply"), pyimlove.read_ply("Q.ply"), pyimlove.read_image("I.png")
    r = pyimlove.register(P, Q, image)            # P, Q: N x 3 arrays or (points, colours); image: H x W x 3 uint8
    r.T, r.confidence, r.estimated_overlap         # and r.report: `imlove register --json`

    reg = pyimlove.Registrar(threads=2)            # the model loaded once, reused for each pair
    results = reg.register_many(pairs, jobs=2)     # or executor=ProcessPoolExecutor(...), Dask, Ray
"""

from ._runtime import point_to_runtime

point_to_runtime()

from ._core import (  # noqa: E402
    DEFAULT_MODEL,
    MIN_POINTS,
    OPTION_NAMES,
    ImloveError,
    ModelError,
    __version__,
    read_image,
    read_ply,
)
from ._registrar import (  # noqa: E402
    DEFAULT_THREADS,
    Registrar,
    default_model_dir,
    default_options,
    register,
)
from ._result import Masks, Result  # noqa: E402

__all__ = [
    "DEFAULT_MODEL",
    "DEFAULT_THREADS",
    "MIN_POINTS",
    "OPTION_NAMES",
    "ImloveError",
    "Masks",
    "ModelError",
    "Registrar",
    "Result",
    "__version__",
    "default_model_dir",
    "default_options",
    "read_image",
    "read_ply",
    "register",
]
