"""Parameter sweeps at scale: grids, executors, a checkpointed store and resume.

A sweep is the Cartesian product of grids over the five case parameters :data:`AXES`
(speed, detection distance, avoidance radius, obstacle radius, a_max). Its cases are cut in
fixed chunks (in C order of the grid); each chunk is one unit of work:

* ``mode="kkt"``: the optimal radius of each case by the batched Ipopt solve
  (:func:`ccm_opt.optimize_radius_batch`, one NLP per chunk). With an ``r_sphere`` axis the
  radius is given, not optimized: each row evaluates that radius in closed form (its
  feasibility, the limits it breaks, accelerations and cost, Eqs. 4.8, 6.9-6.14) beside the
  KKT optimum of its case (``r_sphere_opt``, ``cost_opt``), and ``best`` marks the cheapest
  feasible radius of each case;
* ``mode="experiment"``: direct experimentation, every case flown by the simulator and
  measured on its trajectory (:func:`ccm_opt.studies.experiment.simulate_cases`); it needs an
  ``r_sphere`` axis, and ``best`` marks the cheapest feasible radius as above;
* ``mode="field"`` (:func:`sweep_fields`, over its own axes
  :data:`~ccm_opt.studies.sweeps.chunks.FIELD_AXES`: density, sensor range, seed): random
  obstacle fields (:func:`~ccm_opt.studies.fields.random_field`), each drawn from its
  case's seed and flown by :func:`~ccm_opt.studies.fields.fly_field`.

Chunks run serially, on local processes (``workers=N``) or on a Dask cluster
(``scheduler=``). A chunk's result depends only on its cases, so every executor gives the
same table. With ``store=`` each chunk is written, as it finishes, to a Parquet file of a
store directory (temporary name, then an atomic rename, and its checksum recorded) beside a
``manifest.json`` recording the grid, the mode, the options and the chunking; ``resume=True``
carries on after an interruption without recomputing finished chunks, a store of another
sweep is refused, and so is a second sweep writing a store at the same time
(:mod:`~ccm_opt.studies.sweeps.store`). A chunk is stored only when every case of it
finished: a Ctrl-C stops the sweep and never leaves a cut-short case in the store.

Sizes are checked before anything is allocated: a grid of more than ``max_cases`` cases
(:data:`MAX_CASES` by default) is refused, naming its size and how to raise the limit.
"""

from __future__ import annotations

import contextlib
import inspect
import json
import math
import sys
import time
from collections.abc import Mapping, Sized
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm  # the text bar: no widget library needed in notebooks

from ..._casadi import nlp_options
from ..._validation import (
    check_choice,
    check_flag,
    no_unknown_keywords,
    real_array,
    unique_grid,
    whole_number,
)
from ..._validation import time_weight as time_weight_of
from ...errors import InvalidParameterError, SweepIncompleteError
from ...models.objectives import OBJECTIVES
from ...optimize.radius import IPOPT_DEFAULTS
from ...optimize.results import status_categorical
from ..experiment import check_case_options, mark_best
from ..fields import (
    FIELD_KINDS,
    SENSOR_FIELD_OF_VIEW,
    SENSOR_RATE,
    check_field_size,
    field_sensor,
    random_field,
)
from .chunks import AXES, FIELD_AXES, STATUS_DETAIL, SweepSpec, chunk_rows
from .executors import check_workers, connect, execute, incomplete_error
from .store import check_store, open_store, read_store, write_chunk

__all__ = [
    "AXES",
    "MAX_CASES",
    "MODES",
    "STATUS_CODES",
    "SweepIncompleteError",
    "SweepResult",
    "check_grid_size",
    "load_sweep",
    "sweep",
    "sweep_fields",
]

MAX_CASES = 10_000_000
"""The largest sweep :func:`sweep` runs unless told otherwise (``max_cases=``, CLI
``--max-cases``): ten million cases, a table of about 2 GB in memory, and hours of work in
``mode="experiment"``. A grid is measured before anything is allocated."""

STATUS_CODES = {
    "Evaluated": "kkt with radii: the given radius breaks no limit",
    "Infeasible_Limits": "the case breaks a limit, named in detail (and in limit)",
    "Failed": "the case's solve or simulation raised an error, shown in detail",
}
"""The status codes a sweep itself gives, beside those of the solve and the simulation: a
``kkt`` row has the codes of :func:`ccm_opt.optimize_radius_batch` (Ipopt's return status
such as ``Solve_Succeeded``, or why a case is infeasible), an ``experiment`` row those of
:func:`ccm_opt.studies.experiment.simulate_cases` (``Simulated``, ``Not_Flown``,
``Simulation_Incomplete``, ...)."""

MODES = ("kkt", "experiment")
"""``kkt``: batched Ipopt solve per chunk; ``experiment``: one simulation per case. (The
third mode, ``"field"``, has its own axes and its own entry point, :func:`sweep_fields`.)"""

_DEFAULT_CHUNK = {"kkt": 4096, "experiment": 2048, "field": 20}
"""Cases per chunk by mode: one KKT NLP; for ``experiment``, one stack of the lockstep
engine, whose per-case cost falls as its stack grows (some 600 cases/s at 250 cases a
chunk, 1,000 at 1024 and 1,200 at 2048 and more, serially)."""


# ------------------------------------------------------------------------------ results
@dataclass(frozen=True)
class SweepResult:
    """A sweep's table, its grid and how it was made.

    Attributes
    ----------
    data : pandas.DataFrame
        Tidy table, one row per case in grid order: ``case`` (the flat index in C order of
        the grid), the five :data:`AXES` columns, then the mode's columns (those of
        :func:`ccm_opt.optimize_radius_batch` for ``kkt`` without a radius axis, of
        :func:`ccm_opt.studies.experiment.simulate_cases` for ``experiment``; see :func:`sweep`);
        for ``field``, the three axes of :func:`sweep_fields` and its columns.
        ``status`` (and ``status_opt`` with radii) is a short code, a pandas Categorical over
        a finite set (:data:`STATUS_CODES` and those of the solve or the simulation, the
        solve's first: :func:`ccm_opt.optimize.results.status_categorical`); the
        per-case text (numbers, messages) is in ``detail`` (``detail_opt``), ``""`` when
        there is nothing to add.
    axes : dict of str to ndarray
        The grid: the values of each of :data:`AXES`, in order.
    mode : str
        ``"kkt"``, ``"experiment"`` or ``"field"``.
    options : dict
        The per-case options recorded in the store's manifest.
    store : pathlib.Path or None
        Where the chunks are kept.
    complete : bool
        False for a partial store read by :func:`load_sweep` (missing rows are absent).
    chunks_computed, chunks_reused : int
        Chunks computed by this call and chunks found finished in the store.
    seconds : float
        Wall time of the call [s].
    damaged : dict of int to str
        Chunks of a store read by :func:`load_sweep` whose files are there but not whole
        (a checksum that does not match, a file that cannot be read), with the reason: their
        rows are absent, and resuming the sweep recomputes them.
    """

    data: pd.DataFrame
    axes: dict
    mode: str
    options: dict
    store: Path | None = None
    complete: bool = True
    chunks_computed: int = 0
    chunks_reused: int = 0
    seconds: float = float("nan")
    damaged: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.data)

    def __repr__(self) -> str:
        grid = " x ".join(f"{k}[{len(v)}]" for k, v in self.axes.items())
        state = "complete" if self.complete else "partial"
        if self.damaged:
            state += f", damaged chunks {sorted(self.damaged)}"
        where = f", store={str(self.store)!r}" if self.store else ""
        return f"<SweepResult mode={self.mode!r} {grid}: {len(self)} rows, {state}{where}>"

    def to_dataframe(self) -> pd.DataFrame:
        """The tidy table (:attr:`data`)."""
        return self.data

    @property
    def dims(self) -> tuple[str, ...]:
        """The axes with more than one value: the dimensions of :meth:`grid`."""
        return tuple(k for k, v in self.axes.items() if len(v) > 1)

    def grid(self, value: str, squeeze: bool = True) -> np.ndarray:
        """One column as an array over the grid.

        Parameters
        ----------
        value : str
            A column of :attr:`data`.
        squeeze : bool, default True
            Drop the axes with a single value (the array is then over :attr:`dims`);
            False keeps every axis of :attr:`axes`.

        Returns
        -------
        ndarray
            ``out[i, j, ...]`` is the value at ``axes[dims[0]][i], axes[dims[1]][j], ...``;
            NaN (or None) where a partial sweep has no row.

        Examples
        --------
        >>> from ccm_opt import G0
        >>> from ccm_opt.studies.sweeps import sweep
        >>> res = sweep([50.0, 75.0], [300.0, 400.0, 500.0], 50.0, 5 * G0)
        >>> res.dims, res.grid("r_sphere").shape
        (('speed', 'detection_distance'), (2, 3))
        """
        if value not in self.data.columns:
            raise InvalidParameterError("value", value, f"is not a column; {list(self.data)}")
        col = self.data[value].to_numpy()
        n = math.prod(len(v) for v in self.axes.values())
        fill = np.nan if col.dtype.kind in "fiu" else None
        dtype = float if col.dtype.kind in "fiu" else object
        out = np.full(n, fill, dtype=dtype)
        out[self.data["case"].to_numpy()] = col
        out = out.reshape([len(v) for v in self.axes.values()])
        if squeeze:
            out = out.reshape([len(self.axes[d]) for d in self.dims])
        return out

    def unstack(self, value: str, columns: str | None = None) -> pd.DataFrame:
        """One column as a wide DataFrame: ``columns`` (default: the last of :attr:`dims`)
        across, the other dims down.

        Examples
        --------
        >>> from ccm_opt import G0
        >>> from ccm_opt.studies.sweeps import sweep
        >>> res = sweep([50.0, 75.0], [300.0, 400.0], 50.0, 5 * G0)
        >>> res.unstack("r_sphere").shape
        (2, 2)
        """
        dims = list(self.dims) or ["speed"]
        columns = dims[-1] if columns is None else columns
        check_choice("columns", columns, dims)
        return self.data.set_index(dims)[value].unstack(columns)

    def to_xarray(self):
        """The table as an ``xarray.Dataset`` over :attr:`dims` (needs xarray installed).

        Without xarray, :meth:`grid` and :meth:`unstack` give the same views with numpy and
        pandas.
        """
        try:
            import xarray  # noqa: F401 - pandas needs it for to_xarray
        except ImportError:
            raise ImportError(
                "to_xarray needs xarray (pip install xarray); grid() and unstack() give the "
                "same views without it"
            ) from None
        dims = list(self.dims) or ["speed"]
        return self.data.drop(columns=["case"]).set_index(dims).to_xarray()

    def plot(self, value: str = "r_sphere", **options):
        """A column as a heat map over two swept axes
        (:func:`~ccm_opt.plots.optimization_figures.plot_sweep_heatmap`).

        Parameters
        ----------
        value : str, default "r_sphere"
            A numeric column.
        **options
            ``x``, ``y``, ``select``, ``scale``, ``label``, ``ax`` as there.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from ...plots.optimization_figures import plot_sweep_heatmap  # drawn on request only

        return plot_sweep_heatmap(self, value, **options)


def _assemble(spec: SweepSpec, frames: list[pd.DataFrame]) -> pd.DataFrame:
    data = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if len(data):
        data = data.sort_values("case", kind="stable").reset_index(drop=True)
        for status in STATUS_DETAIL:
            if status in data:  # a few codes over any number of rows
                data[status] = status_categorical(data[status].to_numpy())
        if "r_sphere" in spec.axes:
            by = [k for k in AXES if k != "r_sphere"]
            data["best"] = mark_best(data, by).to_numpy()
    return data


def _result(spec, data, store, complete, computed, reused, seconds, damaged=None):
    axes = {k: np.asarray(v, dtype=float) for k, v in spec.axes.items()}
    return SweepResult(
        data,
        axes,
        spec.mode,
        spec.options,
        store,
        complete,
        computed,
        reused,
        seconds,
        dict(damaged or {}),
    )


# ------------------------------------------------------------------------------ driver
def _options(mode, objective, time_weight, limit_tol, ipopt_options, integrator_options):
    check_choice("mode", mode, MODES)
    given = {"limit_tol": limit_tol, "integrator_options": integrator_options}
    if mode == "kkt":
        for name, value in given.items():
            if value is not None:
                raise InvalidParameterError(name, value, "applies to mode='experiment' only")
        ipopt = dict(ipopt_options or {})
        check_choice("objective", objective, OBJECTIVES)
        weight = float(time_weight_of(objective, time_weight))
        nlp_options("ipopt", IPOPT_DEFAULTS, ipopt)
        options = {"objective": objective, "time_weight": weight, "ipopt_options": ipopt}
    else:
        if ipopt_options is not None:
            raise InvalidParameterError("ipopt_options", ipopt_options, "applies to mode='kkt'")
        limit_tol = 1e-6 if limit_tol is None else limit_tol
        integ = dict(integrator_options or {})
        weight = check_case_options(objective, time_weight, limit_tol, integ)
        options = {
            "objective": objective,
            "time_weight": weight,
            "limit_tol": float(limit_tol),
            "integrator_options": integ,
        }
    try:
        json.dumps(options, allow_nan=False)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            "options", options, "solver options must be plain numbers or strings"
        ) from None
    return options


def check_grid_size(sizes: Mapping[str, int], max_cases: int = MAX_CASES, given=None) -> int:
    """The number of cases of a grid with these axis lengths, refused above ``max_cases``.

    Called before any grid is allocated (with lengths counted, not values made), so that a
    grid too large is an error naming its size instead of a process killed for its memory.

    Parameters
    ----------
    sizes : mapping of str to int
        The number of values of each axis, by name.
    max_cases : int, default :data:`MAX_CASES`
        The largest number of cases allowed.
    given : mapping of str to object, optional
        What was given for each axis (the text of a command-line range, say), shown in the
        error; default the lengths.

    Returns
    -------
    int
        The number of cases, the product of ``sizes``.

    Raises
    ------
    InvalidParameterError
        Naming the largest axis, the grid's shape and size, and the limit.

    Examples
    --------
    >>> check_grid_size({"speed": 9, "detection_distance": 18})
    162
    >>> check_grid_size({"speed": 1_000_000_001}, given={"speed": "0:1e9:1"})
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: speed='0:1e9:1': gives a grid of 1,000,000,001 cases ...
    """
    max_cases = whole_number("max_cases", max_cases)
    n = math.prod(int(v) for v in sizes.values())
    if n > max_cases:
        name = max(sizes, key=lambda k: sizes[k])
        shape = " x ".join(f"{k} {sizes[k]:,}" for k in sizes)
        value = (given or {}).get(name, sizes[name])
        raise InvalidParameterError(
            name,
            value,
            f"gives a grid of {n:,} cases ({shape}), more than the limit of {max_cases:,}: "
            "pass max_cases= (CLI --max-cases) to allow more",
        )
    return n


def _length(value) -> int:
    """The number of values of a grid as given, without making an array of it."""
    if value is None:
        return 1
    if isinstance(value, np.ndarray):
        return int(value.size)
    return len(value) if isinstance(value, Sized) and not isinstance(value, str) else 1


def _spec(mode, grids: dict, options, chunk_size, max_cases) -> SweepSpec:
    check_grid_size({k: _length(v) for k, v in grids.items() if v is not None}, max_cases)
    axes = {}
    for name in AXES:
        if grids[name] is not None:
            axes[name] = tuple(float(x) for x in unique_grid(name, grids[name]))
    if mode == "experiment" and "r_sphere" not in axes:
        raise InvalidParameterError(
            "r_sphere", None, "mode='experiment' flies given radii: pass an r_sphere grid"
        )
    dd_min, ro_max = min(axes["detection_distance"]), max(axes["obstacle_radius"])
    if dd_min <= ro_max:
        raise InvalidParameterError(
            "detection_distance",
            dd_min,
            f"must exceed every obstacle_radius of the grid (the largest is {ro_max:g})",
        )
    if chunk_size is None:
        chunk_size = _DEFAULT_CHUNK[mode]
    return SweepSpec(axes, mode, options, whole_number("chunk_size", chunk_size))


def sweep(
    speed,
    detection_distance,
    obstacle_radius,
    a_max,
    r_sphere=None,
    *,
    mode: str = "kkt",
    objective: str = "thesis",
    time_weight: float | None = None,
    store=None,
    resume: bool = False,
    workers: int | None = None,
    scheduler=None,
    chunk_size: int | None = None,
    progress: bool | None = None,
    max_cases: int = MAX_CASES,
    limit_tol: float | None = None,
    ipopt_options: dict | None = None,
    integrator_options: dict | None = None,
) -> SweepResult:
    """Sweep a grid of cases with the KKT solve or direct experimentation; one row per case.

    Parameters
    ----------
    speed, detection_distance, obstacle_radius, a_max : float or 1-D array_like
        Grids of V [m/s], dd [m], the physical obstacle radius [m] and the acceleration
        limit [m/s^2]; a number is a grid of one value. The sweep is their Cartesian product.
    r_sphere : float or 1-D array_like, optional
        A grid of avoidance radii [m]. Required by ``mode="experiment"``; with
        ``mode="kkt"`` the given radii are evaluated in closed form beside the KKT optimum.
    mode : {"kkt", "experiment"}, default "kkt"
        ``"kkt"``: the optimal radius by Ipopt (:func:`ccm_opt.optimize_radius_batch`, one
        batched NLP per chunk). ``"experiment"``: each case flown by the simulator and
        measured on its trajectory (:func:`ccm_opt.studies.experiment.simulate_cases`).
    objective : {"thesis", "energy", "energy_time"}, default "thesis"
        The cost; ``time_weight`` prices maneuver time for ``"energy_time"`` (only).
    time_weight : float, optional
        Price of one second of maneuver [m^2/s^4].
    store : str or path-like, optional
        Directory for the checkpoint store: a ``manifest.json`` (grid, mode, options,
        chunking and their hash), one Parquet file per finished chunk, each written under a
        temporary name and renamed atomically, and their checksums. The sweep locks it while
        it runs: a second sweep into the same store is refused
        (:class:`~ccm_opt.errors.StoreLockedError`).
    resume : bool, default False
        Carry on the sweep in ``store``: finished chunks are read, not recomputed, and a
        chunk file that is not whole is recomputed. A store made by a different grid or
        options is refused; an empty or absent store starts.
    workers : int, optional
        Local worker processes (forked from a fresh forkserver, or spawned); default serial.
        As with any such pool, a script must call :func:`sweep` under
        ``if __name__ == "__main__":``.
    scheduler : str or distributed.Client, optional
        Run the chunks on a Dask cluster: its address (``"tcp://host:8786"``) or a client.
    chunk_size : int, optional
        Cases per chunk (default 4096 for ``kkt``, one NLP; 2048 for ``experiment``, one stack
        of the lockstep engine). Part of the sweep's identity: a chunk's KKT batch is one NLP,
        so it fixes the results (an experiment's rows are the same at any size).
    progress : bool, optional
        Progress bar (tqdm) on standard error: default when it is a terminal; True always,
        False never.
    max_cases : int, default :data:`MAX_CASES`
        The largest grid allowed, checked before anything is allocated
        (:func:`check_grid_size`).
    limit_tol, integrator_options
        ``mode="experiment"`` only: the relative tolerance of the limit checks on measured
        values (default 1e-6) and options of the simulator's integrator. Without options the
        cases fly on the lockstep engine (:func:`~ccm_opt.sim.replay.simulate_batch`); with
        them, case by case on :func:`~ccm_opt.sim.replay.simulate`, whose options they are
        (:func:`~ccm_opt.studies.experiment.simulate_cases`).
    ipopt_options : dict, optional
        ``mode="kkt"`` only: options passed to Ipopt.

    Returns
    -------
    SweepResult
        ``data`` has one row per case: ``case`` and the grid values, then for ``kkt`` the
        columns of :func:`ccm_opt.optimize_radius_batch`; for ``kkt`` with radii ``feasible,
        status, limit, r2, r_min, r_max, a_region2, a_region13, cost`` of the given radius
        and ``r_sphere_opt, cost_opt, active_opt, status_opt`` of the KKT optimum; for
        ``experiment`` the measured columns of :func:`~ccm_opt.studies.experiment.simulate_cases`.
        With radii, ``best`` marks the cheapest feasible radius of each case. Each
        ``status`` is a short code (a Categorical; :data:`STATUS_CODES`), its text in
        ``detail``.

    Raises
    ------
    InvalidParameterError
        Before any work: empty, non-finite, non-positive or repeated grid values, a grid of
        more than ``max_cases`` cases, a detection distance not beyond every obstacle radius,
        unknown or misplaced options, a store that is not a path, cannot be written or holds
        another sweep, bad ``workers`` or ``chunk_size``, an unreachable scheduler.
    StoreLockedError
        When another process is writing ``store``; nothing is computed.
    SweepIncompleteError
        When whole chunks failed (a lost process); the others are in the store. A case
        whose solve or simulation fails is not an error: its row has the status.
    KeyboardInterrupt
        On Ctrl-C; the chunks finished before it are in the store, and no chunk it cut
        short.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt import G0
    >>> from ccm_opt.studies.sweeps import sweep
    >>> res = sweep(75.0, np.arange(100.0, 1001.0, 100.0), 50.0, 5 * G0)
    >>> res.data["active"].tolist()[:3], round(float(res.data["r_sphere"][2]), 2)
    (['infeasible', 'lower', 'interior'], 157.04)
    """
    start = time.perf_counter()
    options = _options(mode, objective, time_weight, limit_tol, ipopt_options, integrator_options)
    grids = {
        "speed": speed,
        "detection_distance": detection_distance,
        "r_sphere": r_sphere,
        "obstacle_radius": obstacle_radius,
        "a_max": a_max,
    }
    spec = _spec(mode, grids, options, chunk_size, max_cases)
    return _sweep(spec, store, resume, workers, scheduler, progress, start)


def _sweep(spec, store, resume, workers, scheduler, progress, start) -> SweepResult:
    """Check the executor and store arguments, hold the store, run the chunks not done."""
    workers = check_workers(workers, scheduler)
    check_flag("resume", resume)
    check_flag("progress", progress, allow_none=True)
    if resume and store is None:
        raise InvalidParameterError("resume", resume, "needs a store to resume from")
    if store is not None:
        check_store(store)
    client, owned = connect(scheduler) if scheduler is not None else (None, False)
    try:
        with contextlib.ExitStack() as held:
            if store is not None:  # locked until the sweep ends
                path, done = held.enter_context(open_store(store, spec, resume))
            else:
                path, done = None, {}
            result = _run(spec, path, done, workers, client, progress, start)
    finally:
        if owned:
            client.close()
    return result


def _run(spec, path, done, workers, client, progress, start) -> SweepResult:
    """Compute the chunks not ``done`` (the store, if any, held): the whole table."""
    todo = [k for k in range(spec.n_chunks) if k not in done]
    frames: dict[int, pd.DataFrame] = dict(done)
    show = sys.stderr.isatty() if progress is None else bool(progress)
    reused_rows = sum(chunk_rows(spec, k) for k in done)
    with tqdm(
        total=spec.n_cases,
        initial=reused_rows,
        unit="case",
        disable=not show,
        desc=f"sweep ({spec.mode})",
        smoothing=0.1,
    ) as bar:

        def on_done(k: int, frame: pd.DataFrame) -> None:
            if path is not None:
                write_chunk(path, spec, k, frame)
            frames[k] = frame
            bar.update(len(frame))

        failures = execute(spec, todo, workers or 1, client, on_done) if todo else []
    if failures:
        raise incomplete_error(failures, spec.n_chunks, path)
    data = _assemble(spec, [frames[k] for k in range(spec.n_chunks)])
    return _result(spec, data, path, True, len(todo), len(done), time.perf_counter() - start)


def _field_grid(name: str, value, none_is_zero: bool = False) -> tuple[float, ...]:
    """A field sweep's axis: finite numbers >= 0, none twice (None as 0 if allowed)."""
    items = list(value) if isinstance(value, list | tuple | range | np.ndarray) else [value]
    if none_is_zero:
        items = [0.0 if x is None else x for x in items]
    arr = np.atleast_1d(real_array(name, items))
    if arr.ndim != 1 or arr.size == 0:
        raise InvalidParameterError(name, value, "must be a number or a 1-D sequence of them")
    for x in arr:
        if not (np.isfinite(x) and x >= 0):
            raise InvalidParameterError(name, float(x), "must be finite and >= 0")
    _, first = np.unique(arr, return_index=True)
    if first.size != arr.size:
        raise InvalidParameterError(
            name, float(np.delete(arr, first)[0]), "appears twice in the grid"
        )
    return tuple(float(x) for x in arr)


_FIELD_OPTIONS = tuple(
    name
    for name in inspect.signature(random_field).parameters
    if name not in ("density", "kind", "seed")
)


def sweep_fields(
    densities,
    sensor_ranges=(None,),
    seeds: int = 10,
    *,
    kind: str = "static",
    base_seed: int = 0,
    store=None,
    resume: bool = False,
    workers: int | None = None,
    scheduler=None,
    chunk_size: int | None = None,
    progress: bool | None = None,
    max_cases: int = MAX_CASES,
    **field_options,
) -> SweepResult:
    """Sweep random obstacle fields over density, sensor range and seed; one row per case.

    The ``"field"`` mode of the sweeps: the store, its lock and checksums, resume and the
    executors are those of :func:`sweep`.

    Parameters
    ----------
    densities : float or 1-D array_like
        Obstacles per km^2 of the corridor (:func:`~ccm_opt.studies.fields.random_field`),
        finite, >= 0, none twice.
    sensor_ranges : float, None or sequence of them, default (None,)
        Sensor ranges [m]: None or 0.0 for the perfect sensor (detection at the detection
        distance; recorded as ``0.0`` in the ``sensor_range`` axis and column, where JSON has
        no room for None or inf), else ``Sensor(range, field_of_view=120, rate=10)``
        (:func:`~ccm_opt.studies.fields.field_sensor`).
    seeds : int, default 10
        Replicates per (density, sensor range): the ``seed`` axis is ``0 .. seeds - 1``.
    kind : {"static", "moving", "mixed"}, default "static"
        The fields' obstacles (:data:`~ccm_opt.studies.fields.FIELD_KINDS`).
    base_seed : int, default 0
        The sweep's seed: replicate ``i`` draws its fields from
        :func:`~ccm_opt.studies.fields.case_seed` ``(base_seed, i)``.
    store, resume, workers, scheduler, progress, max_cases
        As in :func:`sweep`.
    chunk_size : int, optional
        Cases per chunk (default 20).
    **field_options
        The other options of :func:`~ccm_opt.studies.fields.random_field` (``length``,
        ``width``, ``speed``, ``r_sphere``, ``detection_distance``, ``obstacle_radius``,
        ``a_max``, ``intruder_speed``, ``pop_up_fraction``, ``plane``); recorded, with the
        defaults of those not given, in the store's manifest.

    Returns
    -------
    SweepResult
        ``mode="field"``, axes ``density``, ``sensor_range``, ``seed``; ``data`` has one row
        per case in grid order (the seed fastest): ``case``, ``density``, ``sensor_range``,
        ``seed`` (int), ``name`` (the field's), then the columns of
        :func:`~ccm_opt.studies.fields.fly_field`, ``status`` a Categorical beside its
        ``detail``. A case whose field or flight raises an error has the status
        ``"Failed"`` (counts 0, measures NaN). Rebuild a case's field with
        :func:`~ccm_opt.studies.sweeps.chunks.field_scenario` ``(result.options, density,
        seed)``.

    Raises
    ------
    InvalidParameterError
        Before any work: a bad grid, kind, seed count, base seed or field option (the field
        of the first case is drawn to check them), and as :func:`sweep`.
    TypeError
        For an option :func:`~ccm_opt.studies.fields.random_field` does not take.
    StoreLockedError, SweepIncompleteError, KeyboardInterrupt
        As :func:`sweep`.

    Notes
    -----
    The table is reproducible: a case's field is a function of ``base_seed``, its seed index,
    its density and the options only (:func:`~ccm_opt.studies.fields.case_seed`, no global
    random state), so the same rows come serially, on workers, on a cluster and resumed.
    Within a replicate every sensor range flies the same field and the densities' fields are
    nested (common random numbers).

    Examples
    --------
    >>> from ccm_opt.studies.sweeps.run import sweep_fields
    >>> res = sweep_fields([2.0, 4.0], seeds=2, length=800.0, width=300.0)
    >>> res.dims, len(res), res.data["seed"].tolist()
    (('density', 'seed'), 4, [0, 1, 0, 1])
    """
    start = time.perf_counter()
    no_unknown_keywords("sweep_fields", field_options, _FIELD_OPTIONS)
    check_choice("kind", kind, FIELD_KINDS)
    base_seed = whole_number("base_seed", base_seed, minimum=0)
    n_seeds = whole_number("seeds", seeds)
    sizes = {"density": _length(densities), "sensor_range": _length(sensor_ranges)}
    check_grid_size({**sizes, "seed": n_seeds}, max_cases)
    values = (
        _field_grid("densities", densities),
        _field_grid("sensor_ranges", sensor_ranges, none_is_zero=True),
        tuple(float(i) for i in range(n_seeds)),
    )
    axes = dict(zip(FIELD_AXES, values, strict=True))
    for r in axes["sensor_range"]:
        field_sensor(r)
    # every option as random_field takes it, defaults included; its first field checks them,
    # after the densest field's expected size (a field too large to draw is refused at once)
    defaults = {k: p.default for k, p in inspect.signature(random_field).parameters.items()}
    given = {k: field_options.get(k, defaults[k]) for k in _FIELD_OPTIONS}
    check_field_size(max(axes["density"]), given["length"], given["width"])
    random_field(axes["density"][0], kind=kind, seed=0, **given)
    recorded = {
        k: v if k == "plane" else float(v) for k, v in given.items() if k != "intruder_speed"
    }
    recorded["intruder_speed"] = [float(x) for x in given["intruder_speed"]]
    if recorded["a_max"] == math.inf:
        recorded["a_max"] = None  # JSON has no inf
    options = {
        "kind": kind,
        "base_seed": base_seed,
        "field": recorded,
        "sensor": {"field_of_view": SENSOR_FIELD_OF_VIEW, "rate": SENSOR_RATE},
    }
    if chunk_size is None:
        chunk_size = _DEFAULT_CHUNK["field"]
    spec = SweepSpec(axes, "field", options, whole_number("chunk_size", chunk_size))
    return _sweep(spec, store, resume, workers, scheduler, progress, start)


def load_sweep(store) -> SweepResult:
    """Read a sweep store, finished or not, without computing anything.

    Parameters
    ----------
    store : str or path-like
        A directory written by :func:`sweep`.

    Another process may be writing the store: it is read as it stands, without waiting, each
    chunk whole or absent, never a mix. A store of the previous format (``ccm_opt.sweep/1``,
    whose status columns held their text) is read too, its statuses split into code and
    detail.

    Returns
    -------
    SweepResult
        The rows of the finished chunks; ``complete`` says whether every chunk is there, and
        ``damaged`` lists the chunk files that are there but not whole (their rows absent).

    Raises
    ------
    InvalidParameterError
        When ``store`` is not a path or has no readable manifest.

    Examples
    --------
    >>> import tempfile
    >>> from ccm_opt import G0
    >>> from ccm_opt.studies.sweeps import load_sweep, sweep
    >>> path = tempfile.mkdtemp() + "/store"
    >>> _ = sweep([50.0, 75.0], 300.0, 50.0, 5 * G0, store=path)
    >>> res = load_sweep(path)
    >>> len(res), res.complete
    (2, True)
    """
    spec, frames, damaged = read_store(store)
    data = _assemble(spec, [frames[k] for k in sorted(frames)])
    complete = len(frames) == spec.n_chunks
    return _result(spec, data, Path(store), complete, 0, len(frames), float("nan"), damaged)
