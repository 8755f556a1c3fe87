"""Type stubs of the extension module ``cgmr._cgmr`` (re-exported by ``cgmr``)."""

import os
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, os.PathLike]
_Array = npt.ArrayLike
_F64 = npt.NDArray[np.float64]

REGIONS: Tuple[str, str, str]
LASA_MOTIONS: List[str]

class Error(Exception):
    """The base of every error cgmr raises."""

class InputError(Error, ValueError):
    """A bad input (shape, dimension, non-finite value, setting, file contents)."""

class FileError(Error, OSError):
    """A file or folder that cannot be read or written."""

class Demonstration:
    """One demonstrated trajectory: times ``t`` (n), positions ``x`` and velocities ``v`` (n x m)."""

    def __init__(
        self, t: _Array, x: _Array, v: Optional[_Array] = None, id: Optional[str] = None
    ) -> None: ...
    @property
    def t(self) -> _F64: ...
    @property
    def x(self) -> _F64: ...
    @property
    def v(self) -> _F64: ...
    @property
    def id(self) -> Optional[str]: ...
    @property
    def dim(self) -> int: ...
    @property
    def duration(self) -> float: ...
    @property
    def start(self) -> _F64: ...
    @property
    def end(self) -> _F64: ...
    def __len__(self) -> int: ...
    def __eq__(self, other: object) -> bool: ...

class LearnReport:
    """What learning did."""

    @property
    def n_components(self) -> int: ...
    @property
    def n_samples(self) -> int: ...
    @property
    def certified_rate(self) -> float: ...
    @property
    def scores(self) -> List[Dict[str, Any]]: ...
    @property
    def timings(self) -> Dict[str, float]: ...

class Rollout:
    """A rollout; unpacks as ``times, positions, omega, region``."""

    times: _F64
    positions: _F64
    omega: _F64
    region: npt.NDArray[np.uint8]
    outcome: str
    tolerance: float
    switch_time: float
    stalled: bool
    substeps: int
    @property
    def converged(self) -> bool: ...
    def __len__(self) -> int: ...
    def __iter__(self) -> Iterator[Any]: ...

class Controller:
    """The online controller of one motion."""

    def step(self, x: _Array, dt: float, out: Optional[_F64] = None) -> _F64: ...
    def restart(self, start: _Array) -> None: ...
    def set_target(self, target: _Array) -> None: ...
    def certified_distance(self, x: _Array) -> float: ...
    @property
    def target(self) -> _F64: ...
    @property
    def time(self) -> float: ...
    @property
    def omega(self) -> float: ...
    @property
    def switched(self) -> bool: ...
    @property
    def region(self) -> Optional[int]: ...

class Gmr:
    """Gaussian mixture regression: the conditional mean of the outputs given the inputs."""

    @property
    def n_inputs(self) -> int: ...
    @property
    def n_outputs(self) -> int: ...
    @property
    def n_components(self) -> int: ...
    def predict(self, X: _Array) -> _F64: ...

class Model:
    """A learned, stabilised C-GMR model."""

    @property
    def dim(self) -> int: ...
    @property
    def target(self) -> _F64: ...
    @property
    def n_components(self) -> int: ...
    @property
    def certified_rate(self) -> float: ...
    @property
    def max_stable_dt(self) -> float: ...
    @property
    def t_max(self) -> float: ...
    @property
    def gmr(self) -> Gmr: ...
    def rollout(
        self,
        start: _Array,
        dt: Optional[float] = None,
        *,
        integrator: str = "euler",
        max_time: Optional[float] = None,
        tolerance: Optional[float] = None,
        keep_every: Optional[int] = None,
    ) -> Rollout: ...
    def velocity(
        self, X: _Array, omega: Optional[float] = None, *, start: Optional[_Array] = None
    ) -> _F64: ...
    def regions(self, X: _Array, *, start: Optional[_Array] = None) -> npt.NDArray[np.uint8]: ...
    def controller(self, start: _Array) -> Controller: ...
    def with_target(self, target: _Array) -> "Model": ...
    def save(self, path: _Path) -> None: ...
    def to_bytes(self) -> bytes: ...
    @staticmethod
    def from_bytes(data: bytes) -> "Model": ...
    def __eq__(self, other: object) -> bool: ...

class _Mixture:
    def __init__(self, weights: _Array, means: _Array, covariances: _Array) -> None: ...
    @staticmethod
    def fit(
        X: _Array,
        n_components: int,
        *,
        tol: float,
        reg_covar: float,
        max_iter: int,
        n_init: int,
        seed: int,
        standardize: bool,
    ) -> Tuple["_Mixture", Dict[str, Any]]: ...
    dim: int
    n_components: int
    n_parameters: int
    weights: _F64
    means: _F64
    covariances: _F64
    def score_samples(self, X: _Array) -> _F64: ...
    def predict_proba(self, X: _Array) -> _F64: ...
    def regression(self, n_inputs: int) -> Gmr: ...

def read_csv(path: _Path) -> List[Demonstration]: ...
def write_csv(demos: Sequence[Demonstration], path: _Path) -> None: ...
def load(path: _Path) -> Model: ...
def lasa_find_dir(dir: Optional[_Path] = None) -> str: ...
def lasa_load(name: str, dir: Optional[_Path] = None) -> Tuple[str, float, List[Demonstration]]: ...
def learn(
    demos: Any,
    lo: int,
    hi: int,
    target: Optional[_Array] = None,
    *,
    criterion: Optional[str] = None,
    subsample: Optional[int] = None,
    alpha: Optional[float] = None,
    ball_fraction: Optional[float] = None,
    t_max_factor: Optional[float] = None,
    rate: Optional[float] = None,
    measure: Optional[str] = None,
    gamma: Optional[float] = None,
    stall: Optional[float] = None,
    seed: Optional[int] = None,
    n_init: Optional[int] = None,
    tol: Optional[float] = None,
    reg_covar: Optional[float] = None,
    max_iter: Optional[int] = None,
    time_based_init: Optional[bool] = None,
) -> Tuple[Model, LearnReport]: ...
def dtw_distance(a: _Array, b: _Array) -> float: ...
def dtw_area(a: _Array, b: _Array) -> float: ...
def swept_error_area(
    demo_times: _Array, demo_positions: _Array, times: _Array, positions: _Array
) -> float: ...
def velocity_error(demo_velocities: _Array, predicted_velocities: _Array) -> float: ...
def synthetic(
    shape: str = "curved_approach",
    *,
    dim: int = 2,
    demos: int = 3,
    samples: int = 200,
    dt: float = 0.01,
    scale: float = 10.0,
    target: Optional[_Array] = None,
    spread: Optional[float] = None,
    decay: Optional[float] = None,
    noise: Optional[float] = None,
    seed: Optional[int] = None,
) -> List[Demonstration]: ...
