"""pyimlove: imlove's registration of low-overlap point cloud pairs, from Python. The keyword
options of `register` are the CLI's register options (snake_case); their defaults are the CLI's,
the library's `PipelineOptions::default()`: `default_options()` gives them."""

from concurrent.futures import Executor
from os import PathLike
from typing import Any, Dict, Iterable, List, Literal, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt
from typing_extensions import Unpack

from ._core import DEFAULT_MODEL as DEFAULT_MODEL
from ._core import MIN_POINTS as MIN_POINTS
from ._core import OPTION_NAMES as OPTION_NAMES
from ._core import ImloveError as ImloveError
from ._core import ModelError as ModelError
from ._core import __version__ as __version__
from ._core import read_image as read_image
from ._core import read_ply as read_ply
from ._result import Masks as Masks
from ._result import Result as Result

_Path = Union[str, PathLike[str]]
# An N x 3 array, a (points, colours) pair (colours: N x 3 uint8, or floats in 0..1), an object with
# `.points` and optionally `.colors` (open3d.geometry.PointCloud), or a PLY path.
Cloud = Union[npt.ArrayLike, Tuple[npt.ArrayLike, Optional[npt.ArrayLike]], Any, _Path]
# An H x W x 3 uint8 array (H x W grey and RGBA are converted), a PIL image, or a path.
Image = Union[npt.NDArray[np.uint8], Any, _Path]

DEFAULT_THREADS: int

class Options(TypedDict, total=False):
    """`register`'s keyword options: the CLI's register options in snake_case, with its defaults."""

    voxel: float
    estimator: Literal["robust", "soft"]
    refine: Literal["none", "icp"]
    icp_voxel: float
    ransac_iterations: int
    ransac_confidence: float
    max_rotation: float
    rotation_prior: float
    match_samples: int
    features: Literal["both", "learned", "fpfh"]
    selection: Literal["pooled", "per-set", "balanced", "overlap", "verified"]
    overlap_guide: float
    frustum_cut: float
    photo_pose: bool
    photo_gate: float
    sensor: Literal["auto", "found", "origin"]
    half_turn_gate: float
    draw: int
    redraw_gate: float
    first_pass_gate: float
    photo_on_one_thread: bool
    units: Literal["auto", "m", "cm", "mm"]

def default_model_dir() -> str: ...
def default_options() -> Dict[str, Any]: ...

class Registrar:
    def __init__(self, model: Optional[_Path] = None, threads: int = 2) -> None: ...
    @property
    def model_dir(self) -> str: ...
    @property
    def model_name(self) -> str: ...
    @property
    def threads(self) -> int: ...
    @property
    def loads(self) -> int: ...
    def register(
        self,
        p: Cloud,
        q: Cloud,
        image: Image,
        **options: Unpack[Options],
    ) -> Result: ...
    def register_many(
        self,
        pairs: Iterable[Sequence[Any]],
        jobs: int = 1,
        executor: Optional[Executor] = None,
        progress: bool = True,
        errors: Literal["raise", "return"] = "raise",
        **options: Unpack[Options],
    ) -> List[Union[Result, BaseException]]: ...

def register(
    p: Cloud,
    q: Cloud,
    image: Image,
    *,
    model: Optional[_Path] = None,
    threads: int = 2,
    **options: Unpack[Options],
) -> Result: ...
