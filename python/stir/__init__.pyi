"""Type stubs of the stir package (see __init__.py and docs/python.md for the units)."""

import os
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

import numpy as np

Quantity = Union[float, int, str]
Progress = Union[None, bool, Callable[[int, int], Any]]

__version__: str

class SceneError(ValueError):
    """Bad input: the library's one-line message naming the source, key and allowed range."""

class TooMuchWork(RuntimeError):
    """The estimated work or memory is beyond stir's cost limits; pass force=True."""

class StirError(RuntimeError):
    """A run-time failure (an output folder that cannot be written, a thread pool)."""

class DrrResult:
    ratio: float
    ratio_stderr: Optional[float]
    d: float
    d_stderr: Optional[float]
    d_bulk: float
    single_run_ratio: float
    single_run_ratio_stderr: Optional[float]
    correlation_ratio: float
    correlation_ratio_stderr: Optional[float]
    lag_ratios: np.ndarray
    lag_ratios_stderr: np.ndarray
    chain: int
    samples: int
    runs: int
    excluded_runs: int
    wall_s: float
    lam: float
    box: Optional[float]
    bc: str
    run_law: str
    tumble: str
    beta: float
    exclusion: float
    density: float
    seed: int
    warnings: List[str]
    csv: str

class DriftIntegrals:
    drift_volume: float
    drift_volume_error: float
    entrainment: float
    entrainment_error: float
    rho_min: float
    rho_max: float
    length: float
    passes: int
    converged: bool
    wall_s: float

class PassResult:
    beta: float
    length: float
    radius: float
    speed: float
    tolerance: float
    rho: np.ndarray
    dz: np.ndarray
    drho: np.ndarray
    psi_error: np.ndarray
    steps: np.ndarray
    rejected: np.ndarray
    body_contacts: np.ndarray
    trapped: np.ndarray
    complete: np.ndarray
    wall_s: np.ndarray
    drift: Optional[DriftIntegrals]
    csv: str

class SplitResult:
    d_total: float
    d_total_stderr: Optional[float]
    d_rr: float
    d_rr_stderr: Optional[float]
    d_entr: float
    d_entr_stderr: Optional[float]
    residual: float
    residual_stderr: Optional[float]
    near_part: float
    near_part_stderr: Optional[float]
    chain: int
    samples: int
    near_runs: int
    trapped_runs: int
    steps: int
    inside_body: int
    d_ride: float
    d_ride_stderr: Optional[float]
    d_ride_lag: float
    d_ride_lag_stderr: Optional[float]
    capture: float
    shell: float
    shell_width: float
    capture_drawn: int
    capture_runs: int
    capture_steps: int
    wall_s: float
    beta: float
    lam: float
    near_radius: float
    tolerance: float
    seed: int
    csv: str

class PdfResult:
    t: np.ndarray
    x: np.ndarray
    p_x: np.ndarray
    p_x_stderr: np.ndarray
    density: np.ndarray
    density_stderr: np.ndarray
    times: List[Dict[str, Any]]
    wall_s: float
    floor: float
    def to_pandas(self) -> Any: ...

class MsdTable:
    t: np.ndarray
    msd: np.ndarray
    msd_stderr: np.ndarray
    msd_x: np.ndarray
    msd_y: np.ndarray
    msd_z: np.ndarray
    samples: np.ndarray
    d: Optional[float]
    d_stderr: Optional[float]
    fit: Optional[Dict[str, Any]]
    effect_fits: Dict[str, Optional[Dict[str, Any]]]
    d_bulk: float
    ratio: Optional[float]
    ratio_stderr: Optional[float]
    realizations: int
    planned: int
    wall_s: float
    side: float
    swimmers: int
    tracers: int
    counters: Dict[str, int]
    summary: str
    def to_pandas(self) -> Any: ...

class RunResult:
    name: str
    seed: int
    drr: Optional[DrrResult]
    scan: Optional[ScanResult]
    split: Optional[List[SplitResult]]
    msd: Optional[MsdTable]
    out: Optional[str]

class ScanResult:
    x: np.ndarray
    lam: np.ndarray
    box: np.ndarray
    bc: np.ndarray
    ratio: np.ndarray
    ratio_stderr: np.ndarray
    single_run_ratio: np.ndarray
    single_run_ratio_stderr: np.ndarray
    d: np.ndarray
    d_stderr: np.ndarray
    d_bulk: np.ndarray
    chain: np.ndarray
    samples: np.ndarray
    wall_s: np.ndarray
    csv: str
    def to_pandas(self) -> Any: ...

class Scene:
    @classmethod
    def from_toml(cls, path_or_text: Union[str, os.PathLike[str]]) -> Scene: ...
    @classmethod
    def from_dict(cls, tables: Dict[str, Any]) -> Scene: ...
    def to_toml(self) -> str: ...
    def with_run(self, seed: Optional[int] = ..., threads: Optional[int] = ...) -> Scene: ...
    @property
    def name(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def threads(self) -> int: ...
    @property
    def measures(self) -> List[str]: ...

def quickstart() -> Scene: ...
def drr(
    *,
    beta: Optional[float] = ...,
    lam: Optional[Quantity] = ...,
    bc: str = ...,
    box: Optional[Quantity] = ...,
    exclusion: Optional[Quantity] = ...,
    samples: Optional[Union[int, float]] = ...,
    rel_error: Optional[float] = ...,
    max_samples: Optional[Union[int, float]] = ...,
    chain: Union[str, int] = ...,
    seed: Optional[int] = ...,
    threads: int = ...,
    force: bool = ...,
    radius: Optional[Quantity] = ...,
    speed: Optional[Quantity] = ...,
    run_law: Optional[str] = ...,
    tumble: Optional[str] = ...,
    density: Optional[Quantity] = ...,
    volume_fraction: Optional[Quantity] = ...,
    swimmers: Optional[Union[int, float]] = ...,
    preset: Optional[str] = ...,
    progress: Progress = ...,
) -> DrrResult: ...
def scan(
    *,
    beta: Optional[float] = ...,
    box: Optional[Union[Quantity, Sequence[Quantity]]] = ...,
    bc: Union[str, Sequence[str]] = ...,
    values: Optional[Sequence[float]] = ...,
    x_from: Optional[float] = ...,
    x_to: Optional[float] = ...,
    points: Optional[int] = ...,
    exclusion: Optional[Quantity] = ...,
    samples: Optional[Union[int, float]] = ...,
    rel_error: Optional[float] = ...,
    max_samples: Optional[Union[int, float]] = ...,
    chain: Union[str, int] = ...,
    seed: Optional[int] = ...,
    threads: int = ...,
    force: bool = ...,
    radius: Optional[Quantity] = ...,
    speed: Optional[Quantity] = ...,
    run_law: Optional[str] = ...,
    tumble: Optional[str] = ...,
    density: Optional[Quantity] = ...,
    volume_fraction: Optional[Quantity] = ...,
    preset: Optional[str] = ...,
    progress: Progress = ...,
) -> ScanResult: ...
def split(
    *,
    beta: Optional[float] = ...,
    lam: Optional[Quantity] = ...,
    exclusion: Optional[Quantity] = ...,
    near_radius: Optional[Quantity] = ...,
    tolerance: Optional[float] = ...,
    capture: Optional[float] = ...,
    shell: Optional[float] = ...,
    shell_width: Optional[float] = ...,
    samples: Optional[Union[int, float]] = ...,
    rel_error: Optional[float] = ...,
    max_samples: Optional[Union[int, float]] = ...,
    chain: Union[str, int] = ...,
    seed: Optional[int] = ...,
    threads: int = ...,
    force: bool = ...,
    radius: Optional[Quantity] = ...,
    speed: Optional[Quantity] = ...,
    run_law: Optional[str] = ...,
    tumble: Optional[str] = ...,
    density: Optional[Quantity] = ...,
    preset: Optional[str] = ...,
    progress: Progress = ...,
) -> SplitResult: ...
def pdf(
    *,
    t: Union[Quantity, Sequence[Quantity]],
    beta: Optional[float] = ...,
    lam: Optional[Quantity] = ...,
    box: Optional[Quantity] = ...,
    x: Optional[Sequence[Quantity]] = ...,
    horizon: Optional[Quantity] = ...,
    exclusion: Optional[Quantity] = ...,
    density: Optional[Quantity] = ...,
    samples: Optional[Union[int, float]] = ...,
    seed: Optional[int] = ...,
    threads: int = ...,
    force: bool = ...,
    radius: Optional[Quantity] = ...,
    speed: Optional[Quantity] = ...,
    run_law: Optional[str] = ...,
    tumble: Optional[str] = ...,
    preset: Optional[str] = ...,
    progress: Progress = ...,
) -> PdfResult: ...
def run(
    scene: Scene,
    out: Optional[Union[str, os.PathLike[str]]] = ...,
    *,
    seed: Optional[int] = ...,
    threads: Optional[int] = ...,
    force: bool = ...,
    overwrite: bool = ...,
    progress: Progress = ...,
) -> RunResult: ...
def straight_pass(
    *,
    beta: Optional[float] = ...,
    rho: Union[None, float, Sequence[float]] = ...,
    length: Optional[float] = ...,
    radius: Optional[float] = ...,
    speed: Optional[float] = ...,
    tolerance: Optional[float] = ...,
    drift: bool = ...,
    rho_max: Optional[float] = ...,
) -> PassResult: ...
