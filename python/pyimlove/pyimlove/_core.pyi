"""The native module (Rust, pyo3): the imlove library's `register` over arrays or files."""

from os import PathLike
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
DEFAULT_MODEL: str
MIN_POINTS: int
OPTION_NAMES: List[str]
LIBRARY_OPTION_FIELDS: List[str]

class ImloveError(ValueError):
    """A pair's inputs or an option cannot be used: the CLI's one-line message."""

class ModelError(RuntimeError):
    """The model or ONNX Runtime could not be found, loaded or run."""

_Path = Union[str, PathLike[str]]
_Cloud = Union[_Path, Tuple[npt.NDArray[np.float32], Optional[Union[npt.NDArray[np.uint8], npt.NDArray[np.float64]]]]]
_Image = Union[_Path, npt.NDArray[np.uint8]]

def default_model_dir(anchor: Optional[_Path] = None) -> str: ...
def default_options() -> Dict[str, Any]: ...
def check_options(options: Optional[Dict[str, Any]] = None) -> None: ...
def read_ply(path: _Path) -> Tuple[npt.NDArray[np.float32], Optional[npt.NDArray[np.uint8]]]:
    """A PLY cloud as the CLI reads it: (float32 N x 3 points, uint8 N x 3 colours or None); NaN
    points are kept (`register` drops them)."""
def read_image(path: _Path) -> npt.NDArray[np.uint8]:
    """An image as the CLI reads it: H x W x 3 uint8 (grey, RGBA and 16-bit converted)."""

class Registrar:
    def __init__(self, model: _Path, threads: int = 2) -> None: ...
    @property
    def model_dir(self) -> str: ...
    @property
    def model_name(self) -> str: ...
    @property
    def threads(self) -> int: ...
    @property
    def loads(self) -> int: ...
    def register(self, p: _Cloud, q: _Cloud, image: _Image, options: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
        """A dict of `report` (JSON text), `T`, `{p,q}_{points,frustum,overlap}`, `notes`,
        `dropped` and `seconds`."""
