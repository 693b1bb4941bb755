"""stir from Python: tracer stirring by run-and-tumble dipole swimmers (spherical squirmers).

Bindings of the stir Rust library (PyO3): the fast D_rr estimator (:func:`drr`), the
entrainment-reorientation split (:func:`split`), the time-free displacement distribution
(:func:`pdf`), scenes (:class:`Scene`, :func:`quickstart`) and the event engine (:func:`run`).

Units: plain numbers are in swimmer units, radius a = 1 and speed V = 1 (lengths in a, times
in a/V, densities in 1/a^3, diffusivities in a*V), unless the swimmer's radius and speed are
given with units (``radius="1um", speed="20um/s"``, or a ``preset``); any length, time or
density may then carry its own unit as a string (``lam="40um"``). Results are in swimmer
units.

Same seed, same bits: every result is the same on any thread count and equal to the binary's
(``stir drr ... --csv``, ``stir run``) for the same scene and seed.

Long calls release the GIL; Ctrl-C raises ``KeyboardInterrupt`` within about a second (units
of work in flight finish first; see docs/python.md). No signal handler is installed.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _stir
from ._stir import SceneError, StirError, TooMuchWork

__all__ = [
    "DriftIntegrals",
    "DrrResult",
    "MsdTable",
    "PassResult",
    "PdfResult",
    "RunResult",
    "ScanResult",
    "Scene",
    "SceneError",
    "SplitResult",
    "StirError",
    "TooMuchWork",
    "drr",
    "pdf",
    "quickstart",
    "run",
    "scan",
    "split",
    "straight_pass",
]

__version__: str = _stir.__version__

Quantity = Union[float, int, str]
Progress = Union[None, bool, Callable[[int, int], Any]]


def _callback(progress: Progress, label: str) -> Optional[Callable[[int, int], Any]]:
    """``progress=``: a callable ``(done, total)``, or ``True`` for a bar (tqdm if installed,
    else a line on standard error)."""
    if progress is None or progress is False:
        return None
    if callable(progress):
        return progress
    try:
        from tqdm.auto import tqdm  # type: ignore

        bar = tqdm(desc=label, unit="unit")

        def report(done: int, total: int) -> None:
            if total and bar.total != total:
                bar.total = total
            bar.update(done - bar.n)

        return report
    except ImportError:

        def report(done: int, total: int) -> None:
            end = "\n" if total and done >= total else "\r"
            sys.stderr.write(f"stir {label}: {done}/{total}{end}")
            sys.stderr.flush()

        return report


def _kw(**kw: Any) -> Dict[str, Any]:
    """The keywords that were given (``None`` means: the default)."""
    return {k: v for k, v in kw.items() if v is not None}


def _se(x: Optional[float]) -> float:
    return float("nan") if x is None else float(x)


@dataclass(frozen=True)
class DrrResult:
    """The fast D_rr estimate (:func:`drr`).

    ``ratio`` = D/D_bulk (long-time), ``d`` = D (length^2/time; a*V in swimmer units),
    ``single_run_ratio`` = D_1/D_bulk (one run per chain), ``correlation_ratio`` = the
    correlation correction (ratio - single_run_ratio), ``lag_ratios`` each lag's
    contribution to ``ratio``; every ``*_stderr`` is one standard error (``None`` when
    undefined, with fewer than two samples; NaN inside ``lag_ratios_stderr``).
    """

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
    warnings: List[str] = field(default_factory=list)
    """What the estimate's user should know: an automatic chain cut with tumble correlation
    left (the long-time D is low), or every run excluded (then 0 ± 0 is no measurement)."""
    csv: str = field(repr=False, default="")
    """The row of ``stir drr --csv`` (header and one line), the same bytes as the binary's
    except ``wall_s``."""

    @classmethod
    def _of(cls, d: Dict[str, Any]) -> "DrrResult":
        d = dict(d)
        d["lag_ratios"] = np.asarray(d["lag_ratios"], dtype=float)
        d["lag_ratios_stderr"] = np.asarray(d["lag_ratios_stderr"], dtype=float)
        return cls(**d)


@dataclass(frozen=True)
class ScanResult:
    """A sweep of the fast estimator (:func:`scan`): numpy arrays, one entry per point.

    ``x`` = lam/L in boxes, lam/a in open space; ``lam`` (length), ``box`` (length; inf in
    open space), ``bc``, ``ratio`` = D/D_bulk with ``ratio_stderr``, ``single_run_ratio``
    with its stderr, ``d`` (length^2/time) with ``d_stderr``, ``d_bulk``, ``chain``,
    ``samples``, ``wall_s`` (s); NaN marks an undefined standard error. ``csv`` is the
    binary's scan.csv (the same bytes but ``wall_s``).
    """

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
    csv: str = field(repr=False, default="")

    _COLUMNS = (
        "x", "lam", "box", "bc", "ratio", "ratio_stderr", "single_run_ratio",
        "single_run_ratio_stderr", "d", "d_stderr", "d_bulk", "chain", "samples", "wall_s",
    )

    @classmethod
    def _of(cls, d: Dict[str, Any]) -> "ScanResult":
        arrays = {k: np.asarray(d[k]) for k in cls._COLUMNS}
        for k in cls._COLUMNS:
            if k not in ("bc", "chain", "samples"):
                arrays[k] = arrays[k].astype(float)
        return cls(csv=d["csv"], **arrays)

    def to_pandas(self) -> Any:
        """The sweep as a pandas DataFrame (needs pandas)."""
        import pandas as pd  # type: ignore

        return pd.DataFrame({c: getattr(self, c) for c in self._COLUMNS})


@dataclass(frozen=True)
class SplitResult:
    """The split D_total = D_rr + D_entr + residual in open space (:func:`split`), each in
    units of n V a^4, with one standard error each (``None`` when undefined).

    ``d_ride`` and ``d_ride_lag`` (n V a^4) are the parts of D_total carried by runs that
    start with the tracer in the closed-streamline region (the rides) and by their lag
    terms; ``capture``, ``shell``, ``shell_width`` are the capture weights used and
    ``capture_drawn``, ``capture_runs``, ``capture_steps`` their cost. ``csv`` is the text of
    ``stir split --csv`` (the same bytes but ``wall_s``).
    """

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
    csv: str = field(repr=False, default="")


@dataclass(frozen=True)
class DriftIntegrals:
    """The drift integrals of straight passes over the starts rho in [rho_min, rho_max]
    (:func:`straight_pass` with ``drift=True``).

    ``drift_volume`` = integral of dz 2 pi rho d rho / a^3 and ``entrainment`` = (1/6)
    integral of |Delta|^2 2 pi rho d rho / a^4 (D_entr per unit active flux n V, in a^4), each
    with its quadrature error estimate; ``passes`` straight passes were integrated,
    ``converged`` is whether every piece met its quadrature target.
    """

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


@dataclass(frozen=True)
class PassResult:
    """Straight passes of one squirmer past a tracer (:func:`straight_pass`, the CLI's
    ``stir pass``): one entry per impact parameter ``rho`` of the arrays ``dz`` (lab
    displacement along the path), ``drho`` (away from it), ``psi_error`` (stream-function
    drift), ``steps``, ``rejected``, ``body_contacts``, ``trapped``, ``complete`` and
    ``wall_s``; ``drift`` the :class:`DriftIntegrals` (``None`` without ``drift=True``).
    ``csv`` is the text of ``stir pass --csv`` (the same bytes but ``wall_s``).
    """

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
    csv: str = field(repr=False, default="")


@dataclass(frozen=True)
class PdfResult:
    """The predicted displacement distribution (:func:`pdf`): one row per (time, threshold).

    ``t`` (time), ``x`` (length), ``p_x`` = P(|dx| > x) with ``p_x_stderr``, ``density`` the
    density of |dx| at x (1/length) with ``density_stderr``, as numpy masked arrays: a value
    below the inversion's ``floor`` (1e-6; for the density, x * density below it) is masked,
    as ``stir pdf`` leaves its cell empty; ``times`` holds, per output
    time, ``var_x`` (sigma_x^2, length^2), the characteristic function ``q``, ``log_phi``
    and its stderr, and the sample counts.
    """

    t: np.ndarray
    x: np.ndarray
    p_x: np.ndarray
    p_x_stderr: np.ndarray
    density: np.ndarray
    density_stderr: np.ndarray
    times: List[Dict[str, Any]]
    wall_s: float
    floor: float = 1e-6

    def to_pandas(self) -> Any:
        """The rows as a pandas DataFrame (needs pandas); masked values are NaN there."""
        import pandas as pd  # type: ignore

        cols = ["t", "x", "p_x", "p_x_stderr", "density", "density_stderr"]
        return pd.DataFrame({c: np.ma.filled(getattr(self, c), np.nan) for c in cols})


@dataclass(frozen=True)
class MsdTable:
    """``[measure.msd]``'s result: MSD(t) (length^2) at the output times ``t`` (time), its
    standard error between realizations (NaN with one realization), the per-axis MSDs, and
    the long-time fit MSD = c + 6 D t: ``d`` (length^2/time) with ``d_stderr`` (jackknife),
    ``ratio`` = D/D_bulk; ``counters`` are the engine's work counters."""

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
    summary: str = field(repr=False, default="")

    @classmethod
    def _of(cls, d: Dict[str, Any]) -> "MsdTable":
        d = dict(d)
        for k in ("t", "msd", "msd_stderr", "msd_x", "msd_y", "msd_z"):
            d[k] = np.asarray(d[k], dtype=float)
        d["samples"] = np.asarray(d["samples"], dtype=np.int64)
        fit = d.get("fit")
        d["d"] = None if fit is None else fit["d"]
        d["d_stderr"] = None if fit is None else fit["d_stderr"]
        return cls(**d)

    def to_pandas(self) -> Any:
        """MSD(t) as a pandas DataFrame (needs pandas)."""
        import pandas as pd  # type: ignore

        cols = ["t", "msd", "msd_stderr", "msd_x", "msd_y", "msd_z", "samples"]
        return pd.DataFrame({c: getattr(self, c) for c in cols})


@dataclass(frozen=True)
class RunResult:
    """What :func:`run` computed: each measure the scene has (``None`` otherwise)."""

    name: str
    seed: int
    drr: Optional[DrrResult]
    scan: Optional[ScanResult]
    split: Optional[List[SplitResult]]
    msd: Optional[MsdTable]
    out: Optional[str]


class Scene:
    """A validated scene (TOML schema v1): see docs/python.md and the README's scene keys."""

    __slots__ = ("_inner",)

    def __init__(self, inner: "_stir.Scene") -> None:
        self._inner = inner

    @classmethod
    def from_toml(cls, path_or_text: Union[str, "os.PathLike[str]"]) -> "Scene":
        """A scene from a file path or from TOML text (text when it holds a newline or an
        ``=``, or is not an existing file). Raises :class:`SceneError` naming the file (or
        ``<string>``), the key and the allowed range."""
        if isinstance(path_or_text, os.PathLike):
            return cls(_stir.Scene.from_toml_file(os.fspath(path_or_text)))
        s = str(path_or_text)
        if "\n" not in s and "=" not in s:
            return cls(_stir.Scene.from_toml_file(s))
        return cls(_stir.Scene.from_toml_text(s))

    @classmethod
    def from_dict(cls, tables: Dict[str, Any]) -> "Scene":
        """A scene from nested dicts shaped like the TOML file (``{"version": 1, "swimmer":
        {...}, ...}``), validated by the same rules."""
        return cls(_stir.Scene.from_dict(tables))

    def to_toml(self) -> str:
        """The resolved scene as TOML, every default written out; parses back to an equal
        scene."""
        return self._inner.to_toml()

    def with_run(self, seed: Optional[int] = None, threads: Optional[int] = None) -> "Scene":
        """A copy with ``[run] seed`` and ``threads`` replaced."""
        return Scene(self._inner.with_run(seed=seed, threads=threads))

    @property
    def name(self) -> str:
        """``name``."""
        return self._inner.name

    @property
    def seed(self) -> int:
        """``[run] seed``."""
        return self._inner.seed

    @property
    def threads(self) -> int:
        """``[run] threads`` (0 = all cores)."""
        return self._inner.threads

    @property
    def measures(self) -> List[str]:
        """The ``[measure.*]`` tables present: ``drr``, ``scan``, ``split``, ``msd``."""
        return list(self._inner.measures)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Scene) and self._inner == other._inner

    def __repr__(self) -> str:
        return repr(self._inner)


def quickstart() -> Scene:
    """The embedded quickstart scene (``scenarios/quickstart.toml``, what ``stir run`` runs
    without a file): beta = 2 pushers, fixed runs lam = 40 in a periodic box L = 200, a
    D_rr estimate to 0.2% and a 16-realization event-driven MSD run."""
    return Scene(_stir.quickstart())


def drr(
    *,
    beta: Optional[float] = None,
    lam: Optional[Quantity] = None,
    bc: str = "unbounded",
    box: Optional[Quantity] = None,
    exclusion: Optional[Quantity] = None,
    samples: Optional[Union[int, float]] = None,
    rel_error: Optional[float] = None,
    max_samples: Optional[Union[int, float]] = None,
    chain: Union[str, int] = "auto",
    seed: Optional[int] = None,
    threads: int = 0,
    force: bool = False,
    radius: Optional[Quantity] = None,
    speed: Optional[Quantity] = None,
    run_law: Optional[str] = None,
    tumble: Optional[str] = None,
    density: Optional[Quantity] = None,
    volume_fraction: Optional[Quantity] = None,
    swimmers: Optional[Union[int, float]] = None,
    preset: Optional[str] = None,
    progress: Progress = None,
) -> DrrResult:
    """Fast estimate of D_rr, the far-field tracer diffusivity, as ``stir drr``.

    beta: dipole strength beta = kappa/(V a^2) (> 0 pusher, < 0 puller; default 2).
    lam: mean run length lambda (length; default 100, or the preset's).
    bc: ``"unbounded"``, ``"periodic"`` or ``"antipodal"``; box: box side L (length).
    exclusion: exclusion radius epsilon (length; default the radius a; 0 = point dipole).
    samples: sampled chains (default 1e6 unless rel_error); rel_error: sample until the
    relative standard error of D is reached (at most max_samples, default 1e9).
    chain: correlation lags, ``"auto"`` or a number. seed: master seed (default 1);
    threads: workers (0 = all cores; changes no bit). force: run even beyond the cost limit
    (else :class:`TooMuchWork`). radius, speed: a and V (e.g. ``"1um"``, ``"20um/s"``; they
    set the units of plain numbers). run_law: ``"fixed"`` or ``"exponential"``. tumble:
    ``"uniform"``, ``"angle:DEG"`` or ``"cos:G"``. density (1/length^3, default 1e-6),
    volume_fraction or swimmers (count in the box). preset: ``e_coli``, ``c_reinhardtii``,
    ``janus_colloid``. progress: a callable ``(done, total)`` or ``True``.

    Bad values raise :class:`SceneError` naming the keyword.
    """
    kw = _kw(
        beta=beta, lam=lam, bc=bc, box=box, exclusion=exclusion, samples=samples,
        rel_error=rel_error, max_samples=max_samples, chain=chain, seed=seed,
        threads=threads, force=force, radius=radius, speed=speed, run_law=run_law,
        tumble=tumble, density=density, volume_fraction=volume_fraction,
        swimmers=swimmers, preset=preset,
    )
    return DrrResult._of(_stir.drr(progress=_callback(progress, "drr"), **kw))


def scan(
    *,
    beta: Optional[float] = None,
    box: Optional[Union[Quantity, Sequence[Quantity]]] = None,
    bc: Union[str, Sequence[str]] = ("periodic", "antipodal"),
    values: Optional[Sequence[float]] = None,
    x_from: Optional[float] = None,
    x_to: Optional[float] = None,
    points: Optional[int] = None,
    exclusion: Optional[Quantity] = None,
    samples: Optional[Union[int, float]] = None,
    rel_error: Optional[float] = None,
    max_samples: Optional[Union[int, float]] = None,
    chain: Union[str, int] = "auto",
    seed: Optional[int] = None,
    threads: int = 0,
    force: bool = False,
    radius: Optional[Quantity] = None,
    speed: Optional[Quantity] = None,
    run_law: Optional[str] = None,
    tumble: Optional[str] = None,
    density: Optional[Quantity] = None,
    volume_fraction: Optional[Quantity] = None,
    preset: Optional[str] = None,
    progress: Progress = None,
) -> ScanResult:
    """Sweep D/D_bulk against lam/L in boxes (``box`` = one side or a list, each convention
    of ``bc``) or against lam in open space (``box=None``), as ``stir scan``.

    The points are ``values`` (lam/L with boxes, lam in open space, in the order given) or
    ``points`` log-spaced values from ``x_from`` to ``x_to`` (defaults 13, 0.01, 10, as
    ``stir scan --points/--from/--to``), not both. In boxes every (bc, box, value) is a
    point, in that nesting order. The other keywords are those of :func:`drr`; ``samples``
    or ``rel_error`` apply to every point.
    """
    if box is not None and isinstance(box, (int, float, str)):
        box = [box]
    if isinstance(bc, str):
        bc = [bc]
    kw = _kw(
        beta=beta, box=None if box is None else list(box), bc=list(bc),
        values=None if values is None else [float(v) for v in values], x_from=x_from,
        x_to=x_to, points=points, exclusion=exclusion, samples=samples,
        rel_error=rel_error, max_samples=max_samples, chain=chain, seed=seed,
        threads=threads, force=force, radius=radius, speed=speed, run_law=run_law,
        tumble=tumble, density=density, volume_fraction=volume_fraction, preset=preset,
    )
    return ScanResult._of(_stir.scan(progress=_callback(progress, "scan"), **kw))


def split(
    *,
    beta: Optional[float] = None,
    lam: Optional[Quantity] = None,
    exclusion: Optional[Quantity] = None,
    near_radius: Optional[Quantity] = None,
    tolerance: Optional[float] = None,
    capture: Optional[float] = None,
    shell: Optional[float] = None,
    shell_width: Optional[float] = None,
    samples: Optional[Union[int, float]] = None,
    rel_error: Optional[float] = None,
    max_samples: Optional[Union[int, float]] = None,
    chain: Union[str, int] = "auto",
    seed: Optional[int] = None,
    threads: int = 0,
    force: bool = False,
    radius: Optional[Quantity] = None,
    speed: Optional[Quantity] = None,
    run_law: Optional[str] = None,
    tumble: Optional[str] = None,
    density: Optional[Quantity] = None,
    preset: Optional[str] = None,
    progress: Progress = None,
) -> SplitResult:
    """The entrainment-reorientation split D_total = D_rr + D_entr + residual in open space,
    as ``stir split`` (values in units of n V a^4).

    near_radius: R_near (length; default 5 a): runs passing closer are integrated in the
    full squirmer field; tolerance: the near-field integrator's relative tolerance (default
    1e-8). capture, shell: weights of the capture and separatrix-shell components of the
    chains' proposal, each in [0, 0.9] with capture + shell <= 0.9; shell_width: the shell's
    half-width in cos(theta), in (0, 1). None of the three: the defaults of ``stir split``
    (by |beta| and lam); a missing one takes its default; ``capture=0, shell=0`` is the
    natural-rate estimator. The other keywords are those of :func:`drr`.
    """
    kw = _kw(
        beta=beta, lam=lam, exclusion=exclusion, near_radius=near_radius,
        tolerance=tolerance, capture=capture, shell=shell, shell_width=shell_width,
        samples=samples, rel_error=rel_error,
        max_samples=max_samples, chain=chain, seed=seed, threads=threads, force=force,
        radius=radius, speed=speed, run_law=run_law, tumble=tumble, density=density,
        preset=preset,
    )
    return SplitResult(**_stir.split(progress=_callback(progress, "split"), **kw))


def pdf(
    *,
    t: Union[Quantity, Sequence[Quantity]],
    beta: Optional[float] = None,
    lam: Optional[Quantity] = None,
    box: Optional[Quantity] = None,
    x: Optional[Sequence[Quantity]] = None,
    horizon: Optional[Quantity] = None,
    exclusion: Optional[Quantity] = None,
    density: Optional[Quantity] = None,
    samples: Optional[Union[int, float]] = None,
    seed: Optional[int] = None,
    threads: int = 0,
    force: bool = False,
    radius: Optional[Quantity] = None,
    speed: Optional[Quantity] = None,
    run_law: Optional[str] = None,
    tumble: Optional[str] = None,
    preset: Optional[str] = None,
    progress: Progress = None,
) -> PdfResult:
    """Time-free prediction of the displacement distribution P(|dx| > x) at times ``t``
    (time, >= 0), as ``stir pdf``.

    box: periodic box side L (length; default open space); x: thresholds (length; default
    8 per decade around the core); horizon: exclusion horizon (time, >= every t; default the
    last t); samples per output time (default 2e5); density default 1e-6. The other keywords
    are those of :func:`drr`.
    """
    if isinstance(t, (int, float, str)):
        t = [t]
    kw = _kw(
        t=list(t), beta=beta, lam=lam, box=box, x=None if x is None else list(x),
        horizon=horizon, exclusion=exclusion, density=density, samples=samples,
        seed=seed, threads=threads, force=force, radius=radius, speed=speed,
        run_law=run_law, tumble=tumble, preset=preset,
    )
    d = _stir.pdf(progress=_callback(progress, "pdf"), **kw)
    arrays = {k: np.asarray(d[k], dtype=float) for k in ("t", "x")}
    # Below the inversion's floor (``floor``, 1e-6) a value is not resolved: masked, as
    # ``stir pdf`` leaves its cell empty.
    for keys, mask in ((("p_x", "p_x_stderr"), "p_x_below_floor"),
                       (("density", "density_stderr"), "density_below_floor")):
        m = np.asarray(d[mask], dtype=bool)
        for k in keys:
            arrays[k] = np.ma.masked_array(np.asarray(d[k], dtype=float), mask=m)
    return PdfResult(times=d["times"], wall_s=d["wall_s"], floor=d["floor"], **arrays)


def run(
    scene: Scene,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    *,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    force: bool = False,
    overwrite: bool = False,
    progress: Progress = None,
) -> RunResult:
    """Every measure of ``scene`` (``[measure.scan]``, ``[measure.drr]``, ``[measure.split]``,
    ``[measure.msd]``), as ``stir run`` (with a ``[measure.scan]``, ``[measure.drr]`` gives
    the sweep's stopping rule and is not run alone); writes the output set (scan.csv,
    drr.csv, msd.csv, summary.csv, msd.svg, scene.toml, manifest) into ``out`` when given.
    seed, threads override ``[run]``.
    """
    kw = _kw(
        out=None if out is None else os.fspath(out), seed=seed, threads=threads,
        force=force, overwrite=overwrite,
    )
    d = _stir.run(scene._inner, progress=_callback(progress, scene.name), **kw)
    return RunResult(
        name=d["name"],
        seed=d["seed"],
        drr=DrrResult._of(d["drr"]) if "drr" in d else None,
        scan=ScanResult._of(d["scan"]) if "scan" in d else None,
        split=[SplitResult(**s) for s in d["split"]] if "split" in d else None,
        msd=MsdTable._of(d["msd"]) if "msd" in d else None,
        out=None if out is None else os.fspath(out),
    )


def straight_pass(
    *,
    beta: Optional[float] = None,
    rho: Union[None, float, Sequence[float]] = None,
    length: Optional[float] = None,
    radius: Optional[float] = None,
    speed: Optional[float] = None,
    tolerance: Optional[float] = None,
    drift: bool = False,
    rho_max: Optional[float] = None,
) -> PassResult:
    """Straight passes of one squirmer past a tracer, as ``stir pass``: the swimmer moves
    along +z from z = -length/2 to +length/2 past the tracer's start (rho, 0, 0), integrated
    in the full squirmer field with the tracer moving.

    beta: dipole strength (default 2); rho: impact parameters (a number or a sequence, each
    >= 0); length: path length S (default 1000); radius, speed: a and V (plain numbers,
    default 1); tolerance: the integrator's relative tolerance (default 1e-8, in [1e-14,
    1e-2]); drift: also the drift volume and entrainment integral over rho in [0, rho_max]
    (default rho_max = 30 radius). Give ``rho`` or ``drift=True``.
    """
    kw = _kw(
        beta=beta, rho=rho, length=length, radius=radius, speed=speed, tolerance=tolerance,
        rho_max=rho_max,
    )
    d = _stir.straight_pass(drift=drift, **kw)
    arrays = {
        "rho": float, "dz": float, "drho": float, "psi_error": float, "steps": np.int64,
        "rejected": np.int64, "body_contacts": np.int64, "trapped": bool, "complete": bool,
        "wall_s": float,
    }
    for k, t in arrays.items():
        d[k] = np.asarray(d[k], dtype=t)
    if d["drift"] is not None:
        d["drift"] = DriftIntegrals(**d["drift"])
    return PassResult(**d)
