"""Type stubs of the native module lobes._lobes (re-exported by the lobes package)."""

import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
DEFAULT_ALBEDO_SAMPLES: int
DEFAULT_FIT_PAIRS: int
DEFAULT_ALBEDO_WEIGHT: float

ArrayLike = npt.ArrayLike
MaterialSpec = Union[str, "os.PathLike[str]", Mapping[str, Any], "Material"]

class MaterialError(ValueError):
    """A material that is wrong; the message names the origin, field and allowed values."""

    origin: str
    field: str
    message: str

class SceneError(ValueError):
    """A scene that is wrong; the message names the file, line, field and allowed values."""

class Material:
    """A validated material: one model of lobes with its parameters. Immutable, picklable."""

    def __init__(self, spec: MaterialSpec) -> None: ...
    @property
    def model(self) -> str: ...
    @property
    def params(self) -> Dict[str, Any]: ...
    @property
    def isotropic(self) -> bool: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def to_json(self) -> str: ...
    def info(self) -> List[Tuple[str, str]]: ...
    def eval(self, wi: ArrayLike, wo: ArrayLike, cosine: bool = False, out: Optional[np.ndarray] = None) -> np.ndarray:
        """f(wi, wo) (or f cos theta_i) for directions of shape (..., 3); returns (..., 3)."""
    def pdf(self, wo: ArrayLike, wi: ArrayLike) -> np.ndarray:
        """The sampling density pdf(wo, wi) in 1/sr; returns shape (...)."""
    def sample(
        self,
        wo: ArrayLike,
        n: Optional[int] = None,
        u: Optional[ArrayLike] = None,
        seed: int = 0,
    ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(wi, weight = f cos / pdf, pdf); lost samples are zeros."""
    def albedo(
        self,
        theta_o: ArrayLike,
        phi_o: Optional[ArrayLike] = None,
        samples: int = ...,
        seed: int = 0,
    ) -> Tuple[np.ndarray, np.ndarray]:
        """(E, stderr) of shape (..., 3) at angles in degrees."""
    def __eq__(self, other: object) -> bool: ...
    def __hash__(self) -> int: ...

def models() -> Dict[str, Dict[str, Any]]: ...
def presets() -> Dict[str, Dict[str, Any]]: ...
def export_glsl(material: MaterialSpec, target: str = "gl330") -> str: ...
def render(
    scene: Union[str, "os.PathLike[str]", Mapping[str, Any]],
    spp: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    progress: Optional[Callable[[int, int], Any]] = None,
    sampler: Optional[str] = None,
) -> np.ndarray: ...
def fit(
    data: MaterialSpec,
    model: str,
    *,
    lobes: Optional[int] = None,
    fix: Optional[Mapping[str, Any]] = None,
    init: Optional[MaterialSpec] = None,
    loss: str = "cbrt",
    seed: int = 1,
    starts: int = 8,
    pairs: int = ...,
    max_iterations: Optional[int] = None,
    albedo_weight: float = ...,
    progress: Optional[Callable[[int, int, int, float], Any]] = None,
) -> Tuple[Material, Dict[str, Any]]: ...
