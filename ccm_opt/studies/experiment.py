"""Direct experimentation: the thesis's radius search, flown case by case in the simulator.

The thesis chose its avoidance radii by direct experimentation (Tables 4-7): every radius of a
grid was tried, the accelerations it needs were read off, the cases beyond the limits were
discarded and the cheapest remaining radius kept. Here every ``(speed, r_sphere)`` case is
flown by :func:`ccm_opt.sim.replay.simulate`, and everything is measured on the simulated
trajectory, not taken from the closed-form geometry:

* the peak lateral acceleration ``|omega x v|`` in region 2 and in regions 1 and 3 (Eq. 3.6),
  against ``a_max`` (limits 6.9 and 6.10);
* the closest approach to the obstacle center, against the physical obstacle radius (6.11);
* the cost: the thesis's pointwise ``L = a_region2**2 + a_region13**2`` (Eq. 6.14), the
  energy integral of ``a_lat**2`` over the flight (Eq. 6.8), or that plus a price on the
  maneuver's duration.

A radius at or beyond the detection distance cannot be flown (the vehicle would start inside
the avoidance zone): it is recorded as infeasible for the detection limit (6.11). The closed
simulator's output step is about 1/80 of ``2 dd / V``; switches are located by the simulator
as events, independently of it.
"""

from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass

import numpy as np
import pandas as pd
from tqdm import tqdm  # the text bar: no widget library needed in notebooks

from .._casadi import check_integrator
from .._validation import (
    check_choice,
    positive_array,
    positive_scalar,
    real_number,
    unique_grid,
    whole_number,
)
from .._validation import time_weight as time_weight_of
from ..errors import CCMError, InvalidParameterError
from ..models.objectives import OBJECTIVES, measured_cost
from ..sim.obstacles import Obstacle
from ..sim.replay import DEFAULT_INTEGRATOR_OPTIONS, SIMULATE_KEYWORDS, simulate, simulate_batch
from ..sim.replay.batch import CHUNK, ENGINES
from ..sim.scenario import Scenario
from ..sim.vehicles import Vehicle

__all__ = [
    "CASE_STATUSES",
    "COLUMNS",
    "LIMITS",
    "MAX_CASES",
    "ExperimentResult",
    "case_scenario",
    "check_case_options",
    "direct_experimentation",
    "limit_status",
    "mark_best",
    "simulate_cases",
]

LIMITS = {
    "a_region2": "region-2 acceleration limit (6.9)",
    "a_region13": "region-1/3 acceleration limit (6.10)",
    "obstacle": "obstacle radius (6.11)",
    "detection": "detection distance (6.11)",
}
"""Name -> description of each limit a case can break, in the order they are reported."""

COLUMNS = [
    "speed",
    "detection_distance",
    "r_sphere",
    "obstacle_radius",
    "a_max",
    "time_weight",
    "objective",
    "feasible",
    "status",
    "detail",
    "limit",
    "a_region2",
    "a_region13",
    "min_distance",
    "energy",
    "duration",
    "cost",
]
"""Columns of :func:`simulate_cases`, in order."""

CASE_STATUSES = {
    "Simulated": "flown, every limit kept",
    "Infeasible_Limits": "flown, breaks the limits named in ``limit`` (and in ``detail``)",
    "Not_Flown": "r_sphere >= dd: the vehicle would start inside the avoidance zone",
    "Simulation_Incomplete": "flown, but the replay's status is not ok (it is in ``detail``)",
    "Failed": "the replay raised an error (its type and message are in ``detail``)",
}
"""The ``status`` codes of a simulated case (the ``status`` column, a pandas Categorical)."""

MAX_CASES = 100_000
"""Most cases :func:`simulate_cases` and :func:`direct_experimentation` fly unless their
``max_cases`` raises it (checked before any allocation); each case is a replay of a few
milliseconds. Larger grids belong in :func:`ccm_opt.sweep` (``mode="experiment"``), which
checkpoints and runs in parallel."""

_SAMPLES = 80  # output points per 2 dd / V of flight; switches do not depend on them
# what a case's replay may raise and the case records; anything else (an interrupt, a bug)
# propagates
_CASE_ERRORS = (CCMError, RuntimeError, ArithmeticError, np.linalg.LinAlgError)
_CASE_KEYWORDS = (
    "speed",
    "detection_distance",
    "r_sphere",
    "obstacle_radius",
    "a_max",
    "objective",
    "time_weight",
    "limit_tol",
    "progress",
    "max_cases",
    "engine",
)
_SET_PER_CASE = ("scenario", "maneuver", "t_final", "dt", "guidance")
_PASSED_ON = tuple(k for k in SIMULATE_KEYWORDS if k not in _SET_PER_CASE)  # to simulate
_VETTED: set[str] = set()  # integrator options vetted by a short replay already


def check_case_options(
    objective,
    time_weight,
    limit_tol,
    integrator_options,
    function: str = "simulate_cases",
    keywords=_CASE_KEYWORDS,
) -> float:
    """Check the options shared by every simulated case, before any work.

    Parameters
    ----------
    objective : str
        One of :data:`~ccm_opt.models.objectives.OBJECTIVES`.
    time_weight : float or None
        Its price on time (``"energy_time"`` only).
    limit_tol : float
        Relative tolerance of the limit checks, in [0, 1).
    integrator_options : dict
        Keywords of :func:`ccm_opt.simulate` (all but those set per case: ``t_final``,
        ``dt``, ``maneuver``, ``guidance``) and the integrator plugin's options, vetted once
        per set by one very short replay.
    function : str, default "simulate_cases"
        The public function that took them as keyword arguments (named in a TypeError).
    keywords : sequence of str
        Its own parameters, listed in that TypeError.

    Returns
    -------
    float
        The time weight (0 for the objectives without one).

    Raises
    ------
    TypeError
        For a keyword that is neither ``function``'s nor an option of the integrator.
    InvalidParameterError
        For a bad objective, time weight, tolerance or option value.

    Examples
    --------
    >>> from ccm_opt.studies.experiment import check_case_options
    >>> check_case_options("energy_time", 2.0, 1e-6, {})
    2.0
    """
    check_choice("objective", objective, OBJECTIVES)
    weight = float(time_weight_of(objective, time_weight))
    real_number("limit_tol", limit_tol, nonneg=True, below=1.0)
    method = integrator_options.get("method", "cvodes")
    check_choice("method", method, tuple(DEFAULT_INTEGRATOR_OPTIONS))
    plugin = {k: v for k, v in integrator_options.items() if k not in _PASSED_ON}
    taken = [*keywords, *_PASSED_ON]
    for key in plugin:  # these of simulate's keywords are set per case, not passed on
        if key in _SET_PER_CASE:
            raise TypeError(
                f"{function}() got an unexpected keyword argument {key!r} (it takes "
                f"{', '.join(taken)}, or a {method} option)"
            )
    options = {**DEFAULT_INTEGRATOR_OPTIONS[method], **plugin}
    check_integrator(method, options, function=function, keywords=taken)
    key = repr(sorted(integrator_options.items()))
    if key not in _VETTED:  # the simulator's own way, once per set of options
        simulate(case_scenario(30.0, 75.0, 50.0), t_final=1e-3, dt=1e-3, **integrator_options)
        _VETTED.add(key)
    return weight


def _check_cases(n: int, max_cases, name: str) -> None:
    """Refuse more than ``max_cases`` cases, before any allocation."""
    if n > max_cases:
        raise InvalidParameterError(
            name,
            f"{n:,} cases",
            f"more than the limit max_cases={max_cases:,}; raise max_cases, or run the grid "
            'as ccm_opt.sweep(mode="experiment") (checkpointed, parallel)',
        )


def case_scenario(speed: float, dd: float, rs: float) -> Scenario:
    """One case of the experiment as a scenario: straight flight north, detection at the start.

    Parameters
    ----------
    speed, dd, rs : float
        V [m/s], the detection distance [m] and R_sphere [m].

    Returns
    -------
    Scenario
        Start at the origin, velocity ``[V 0 0]``, the obstacle a point at ``[dd 0 0]``: its
        physical radius is a limit checked on the flown trajectory, not a property the
        guidance uses.

    Examples
    --------
    >>> from ccm_opt.studies.experiment import case_scenario
    >>> case_scenario(75.0, 300.0, 157.0).obstacle.center
    (300.0, 0.0, 0.0)
    """
    return Scenario(
        (0.0, 0.0, 0.0), (speed, 0.0, 0.0), _point_obstacle(dd), rs, dd, vehicle=_NO_LIMITS
    )


_NO_LIMITS = Vehicle()  # a scenario's default vehicle, made once (frozen: shared safely)


def _point_obstacle(dd) -> Obstacle:
    """The point obstacle at ``[dd 0 0]`` (one per detection distance: a frozen obstacle is
    shared safely; anything but a float is checked afresh, with the obstacle's own errors)."""
    if type(dd) is float:
        return _point_at(dd)
    return Obstacle((dd, 0.0, 0.0))


@functools.lru_cache(maxsize=1024)
def _point_at(dd: float) -> Obstacle:
    return Obstacle((dd, 0.0, 0.0))


def _blank() -> dict:
    """A row before its case is flown: nothing measured, infeasible."""
    nan = math.nan
    row = dict.fromkeys(("a_region2", "a_region13", "min_distance", "energy", "duration"), nan)
    row.update(cost=nan, feasible=False, limit="", detail="")
    return row


def _not_flown(row: dict) -> dict:
    row["limit"] = "detection"
    row["status"] = "Not_Flown"
    row["detail"] = f"r_sphere >= dd breaks the {LIMITS['detection']}"
    return row


def _case_dt(speed: float, dd: float) -> float:
    """The output step: about ``_SAMPLES`` per 2 dd / V, the length of the chord the
    maneuver spans (it only places samples: switches are events)."""
    return 2.0 * dd / (speed * _SAMPLES)


def _fly(speed, dd, rs, ro, am, objective, weight, limit_tol, options) -> dict:
    """Simulate one case and measure it; a failing replay is a row, an interrupt is not."""
    row = _blank()
    if rs >= dd:
        return _not_flown(row)
    try:
        traj = simulate(
            case_scenario(speed, dd, rs), "curvature", dt=_case_dt(speed, dd), **options
        )
    except _CASE_ERRORS as err:  # a case that fails is recorded, the sweep goes on
        row["status"] = "Failed"
        row["detail"] = f"{type(err).__name__}: {str(err).splitlines()[0][:160]}"
        return row
    return _measured(row, traj, ro, am, objective, weight, limit_tol)


def _batch_rows(v, dd, rs, ro, am, objective, weight, limit_tol, progress) -> list[dict]:
    """The rows of the cases flown by the lockstep engine, a chunk at a time (memory bounded
    by the chunk's trajectories); ``progress`` is told each case as its chunk ends."""
    rows = [_not_flown(_blank()) if rs[i] >= dd[i] else None for i in range(v.size)]
    flown = [i for i in range(v.size) if rows[i] is None]
    done = v.size - len(flown)
    if progress is not None:
        for k in range(done):
            progress(k + 1)
    for start in range(0, len(flown), CHUNK):
        part = flown[start : start + CHUNK]
        result = simulate_batch(
            [case_scenario(float(v[i]), float(dd[i]), float(rs[i])) for i in part],
            "curvature",
            dt=[_case_dt(float(v[i]), float(dd[i])) for i in part],
            engine="batch",
            trajectories=True,
            metrics=False,
        )
        for i, traj in zip(part, result.trajectories, strict=True):
            rows[i] = _measured(
                _blank(), traj, float(ro[i]), float(am[i]), objective, weight, limit_tol
            )
            done += 1
            if progress is not None:
                progress(done)
    return rows


def _measured(row, traj, ro, am, objective, weight, limit_tol) -> dict:
    """The case's row measured on its flown trajectory (either engine's)."""
    nan = math.nan
    region, t = traj.region, traj.t
    (o0, o1, o2), (v0, v1, v2) = traj.turn_rate.T, traj.velocity.T
    # |omega x v| (Eq. 3.6), written out: np.cross costs more than the replay's tail
    cross = np.empty((3, len(t)))
    np.subtract(o1 * v2, o2 * v1, out=cross[0])
    np.subtract(o2 * v0, o0 * v2, out=cross[1])
    np.subtract(o0 * v1, o1 * v0, out=cross[2])
    a_sq = np.einsum("ij,ij->j", cross, cross)
    # the peaks of the regions' samples (a max of the same numbers, without copying them out;
    # -inf, below any square, only where a region has none)
    peak2 = np.maximum.reduce(a_sq, where=region == 2, initial=-math.inf)
    peak13 = np.maximum.reduce(a_sq, where=(region == 1) | (region == 3), initial=-math.inf)
    a2 = math.sqrt(peak2) if peak2 != -math.inf else nan
    a13 = math.sqrt(peak13) if peak13 != -math.inf else nan
    d_min = float(traj.obstacle_distance.min())
    # np.trapezoid(a_sq, t), its own operations
    energy = float(((t[1:] - t[:-1]) * (a_sq[1:] + a_sq[:-1]) / 2.0).sum())
    duration = traj.event_time(4) - traj.event_time(1)
    cost = measured_cost(objective, a2, a13, energy, duration, weight)
    row.update(
        a_region2=a2,
        a_region13=a13,
        min_distance=d_min,
        energy=energy,
        duration=duration,
        cost=cost,
    )
    if traj.status != "ok":
        row["status"] = "Simulation_Incomplete"
        row["detail"] = f"{traj.status}: {traj.detail}" if traj.detail else traj.status
        return row
    tests = (a2 > am * (1 + limit_tol), a13 > am * (1 + limit_tol), d_min < ro * (1 - limit_tol))
    broken = [name for name, bad in zip(LIMITS, tests, strict=False) if bad]
    row["limit"] = ",".join(broken)
    row["feasible"] = not broken
    status = limit_status(row["limit"], "Simulated")
    row["status"], _, row["detail"] = status.partition(": ")
    return row


def limit_status(limit: str, ok: str) -> str:
    """Status of a case: ``ok``, or which limits of :data:`LIMITS` it breaks.

    Parameters
    ----------
    limit : str
        The broken limits, names of :data:`LIMITS` joined by commas ("" for none).
    ok : str
        The status of a case within every limit.

    Returns
    -------
    str
        ``ok``, or ``"Infeasible_Limits: breaks the ..."`` naming each limit: the code, then
        the detail after ``": "`` (``str.partition(": ")`` splits them).

    Examples
    --------
    >>> from ccm_opt.studies.experiment import limit_status
    >>> limit_status("", "Simulated"), limit_status("a_region2", "Simulated")
    ('Simulated', 'Infeasible_Limits: breaks the region-2 acceleration limit (6.9)')
    """
    if not limit:
        return ok
    return "Infeasible_Limits: breaks the " + ", ".join(LIMITS[n] for n in limit.split(","))


def simulate_cases(
    speed,
    detection_distance,
    r_sphere,
    obstacle_radius,
    a_max,
    objective: str = "thesis",
    time_weight: float | None = None,
    limit_tol: float = 1e-6,
    progress=None,
    max_cases: int = MAX_CASES,
    engine: str = "auto",
    **integrator_options,
) -> pd.DataFrame:
    """Fly and measure a list of cases, one simulation each; one row per case.

    Parameters
    ----------
    speed, detection_distance, r_sphere, obstacle_radius, a_max : float or array_like
        The cases, broadcast together to one dimension: V [m/s], dd [m], R_sphere [m],
        physical obstacle radius [m] and the lateral-acceleration limit [m/s^2].
    objective : {"thesis", "energy", "energy_time"}, default "thesis"
        The cost measured: ``a_region2**2 + a_region13**2`` (Eq. 6.14), the energy integral
        of ``a_lat**2`` (Eq. 6.8), or that plus ``time_weight`` times the duration.
    time_weight : float, optional
        Price of one second of maneuver [m^2/s^4]; required by, and only by,
        ``"energy_time"``.
    limit_tol : float, default 1e-6
        Relative tolerance of the limit checks on the measured values (the integrator's
        error, so a radius exactly on a bound counts as within it).
    progress : callable, optional
        Called with the number of cases done after each case (for progress bars).
    max_cases : int, default :data:`MAX_CASES`
        Most cases flown (checked before any allocation).
    engine : {"auto", "batch", "single"}, default "auto"
        Which replay flies the cases (:data:`~ccm_opt.sim.replay.batch.ENGINES`): the
        lockstep engine :func:`~ccm_opt.sim.replay.simulate_batch` (``"auto"``, unless
        integrator options are given, which are the single-case replay's), or
        :func:`~ccm_opt.sim.replay.simulate` case by case. The two agree to the
        integrators' tolerances (about 1e-7 m and 1e-9 s).
    **integrator_options
        Passed to :func:`~ccm_opt.sim.replay.simulate` (e.g. ``reltol``, ``abstol``); they
        choose the single-case replay.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COLUMNS`: the case, ``feasible``, ``status`` (a pandas Categorical of
        the codes of :data:`CASE_STATUSES`: ``Simulated``, ``Infeasible_Limits``,
        ``Not_Flown``, ``Simulation_Incomplete`` or ``Failed``), ``detail`` (the per-case
        text, ``""`` when there is none), ``limit`` (the broken limits of :data:`LIMITS`,
        comma-separated), the measured ``a_region2, a_region13`` [m/s^2], ``min_distance``
        [m], ``energy`` [m^2/s^3], ``duration`` [s] and ``cost``.

    Raises
    ------
    InvalidParameterError
        For non-positive or non-finite cases, more than ``max_cases``, an unknown objective,
        a missing or misplaced ``time_weight``, or integrator options the simulator rejects.
        A case whose simulation fails is not an error: its row says so.
    TypeError
        For a keyword that is neither a parameter nor an integrator option.
    KeyboardInterrupt
        For Ctrl-C: an interrupted case is never a row.

    Examples
    --------
    >>> from ccm_opt import G0
    >>> from ccm_opt.studies.experiment import simulate_cases
    >>> df = simulate_cases(75.0, 300.0, [157.0, 100.0], 50.0, 5 * G0)
    >>> df["feasible"].tolist(), df["limit"].tolist()
    ([True, False], ['', 'a_region2'])
    >>> a2, cost = df["a_region2"].tolist()[0], df["cost"].tolist()[0]
    >>> round(a2 / G0, 2), round(cost / G0**2, 2)
    (3.65, 20.94)
    """
    max_cases = whole_number("max_cases", max_cases)
    if progress is not None and not callable(progress):
        raise InvalidParameterError("progress", progress, "must be callable or None")
    names = ("speed", "detection_distance", "r_sphere", "obstacle_radius", "a_max")
    values = (speed, detection_distance, r_sphere, obstacle_radius, a_max)
    arrays = [positive_array(n, v) for n, v in zip(names, values, strict=True)]
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError:
        shapes = {n: np.shape(a) for n, a in zip(names, arrays, strict=True)}
        raise InvalidParameterError("shapes", shapes, "do not broadcast together") from None
    _check_cases(math.prod(shape), max_cases, "speed")
    weight = check_case_options(objective, time_weight, limit_tol, integrator_options)
    engine = _engine(engine, integrator_options)
    arrays = [np.ravel(a) for a in np.broadcast_arrays(*arrays)]
    return _simulate_arrays(
        *arrays, objective, weight, limit_tol, integrator_options, progress, engine
    )


def _engine(engine, options) -> str:
    """The replay that flies the cases: ``engine``, with ``"auto"`` resolved."""
    check_choice("engine", engine, ENGINES)
    if engine == "auto":
        return "single" if options else "batch"
    if engine == "batch" and options:
        raise InvalidParameterError(
            "engine",
            engine,
            f"flies its own Runge-Kutta pair; the integrator options {sorted(options)} are "
            "the single-case replay's (engine='single')",
        )
    return engine


def _simulate_arrays(
    v, dd, rs, ro, am, objective, weight, limit_tol, options, progress=None, engine="single"
) -> pd.DataFrame:
    """:func:`simulate_cases` on validated 1-D arrays, by the chosen engine."""
    if engine == "batch":
        rows = _batch_rows(v, dd, rs, ro, am, objective, weight, limit_tol, progress)
    else:
        rows = []
        for i in range(v.size):
            case = (float(v[i]), float(dd[i]), float(rs[i]), float(ro[i]), float(am[i]))
            rows.append(_fly(*case, objective, weight, limit_tol, options))
            if progress is not None:
                progress(i + 1)
    n = v.size
    cols = {
        "speed": v,
        "detection_distance": dd,
        "r_sphere": rs,
        "obstacle_radius": ro,
        "a_max": am,
        "time_weight": np.full(n, weight),
        "objective": [objective] * n,
    }
    for key in COLUMNS[7:]:
        cols[key] = [r[key] for r in rows]
    frame = pd.DataFrame(cols, columns=COLUMNS)
    frame["feasible"] = frame["feasible"].astype(bool)
    for key in ("objective", "detail", "limit"):
        frame[key] = frame[key].astype(str)
    frame["status"] = pd.Categorical(frame["status"], categories=list(CASE_STATUSES))
    return frame


def mark_best(frame: pd.DataFrame, by: list[str]) -> pd.Series:
    """True on the cheapest feasible row of each group (the smallest radius among ties).

    Parameters
    ----------
    frame : pandas.DataFrame
        Cases with ``feasible``, ``cost`` and ``r_sphere`` columns.
    by : list of str
        The columns that define a group (empty: one group).

    Returns
    -------
    pandas.Series of bool
        Indexed like ``frame``.

    Examples
    --------
    >>> import pandas as pd
    >>> from ccm_opt.studies.experiment import mark_best
    >>> df = pd.DataFrame({"feasible": [True, True, False], "cost": [2.0, 1.0, 0.5],
    ...                    "r_sphere": [100.0, 110.0, 120.0]})
    >>> mark_best(df, []).tolist()
    [False, True, False]
    """
    best = pd.Series(False, index=frame.index)
    ok = frame[frame["feasible"] & np.isfinite(frame["cost"])]
    if len(ok):
        ordered = ok.sort_values(["cost", "r_sphere"], kind="stable")
        keys = ordered[by] if by else pd.Series(0, index=ordered.index)
        first = ordered.index[~keys.duplicated(keep="first").to_numpy()]
        best[first] = True
    return best


@dataclass(frozen=True)
class ExperimentResult:
    """Result of :func:`direct_experimentation`.

    Attributes
    ----------
    cases : pandas.DataFrame
        One row per ``(speed, r_sphere)`` case, speed-major: the columns of
        :func:`simulate_cases` and ``best`` (True on the cheapest feasible radius of each
        speed).
    best_per_speed : pandas.DataFrame
        Indexed by speed: the best row of each speed (NaN radius and ``feasible=False``
        when no radius of the grid is feasible at that speed), with ``n_feasible``.
    best : pandas.Series or None
        The cheapest feasible case overall (None when no case is feasible).
    detection_distance, obstacle_radius, a_max : float
        The fixed parameters [m, m, m/s^2].
    objective : str
        The cost measured.
    """

    cases: pd.DataFrame
    best_per_speed: pd.DataFrame
    best: pd.Series | None
    detection_distance: float
    obstacle_radius: float
    a_max: float
    objective: str

    def to_dataframe(self) -> pd.DataFrame:
        """The table of all cases (:attr:`cases`)."""
        return self.cases

    def plot(self):
        """Every simulated case's cost against Ipopt's radius, speed by speed
        (:func:`~ccm_opt.plots.optimization_figures.plot_experiment_vs_ipopt`).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from ..plots.optimization_figures import plot_experiment_vs_ipopt  # drawn on request only

        return plot_experiment_vs_ipopt(self)


def direct_experimentation(
    speeds,
    radii,
    detection_distance: float,
    obstacle_radius: float,
    a_max: float,
    objective: str = "thesis",
    time_weight: float | None = None,
    limit_tol: float = 1e-6,
    progress: bool | None = None,
    max_cases: int = MAX_CASES,
    engine: str = "auto",
    **integrator_options,
) -> ExperimentResult:
    """The thesis's direct experimentation: simulate every (speed, radius), keep the best.

    Every case of the grid ``speeds x radii`` is flown by :func:`ccm_opt.sim.replay.simulate`;
    its accelerations, closest approach and cost are measured on the trajectory, the cases
    beyond a limit are marked infeasible with the limit they break, and the cheapest
    feasible radius of each speed, and of the whole grid, is reported. On a 1 m grid of
    radii this is how Tables 5 and 7 were made; the answers agree with
    :func:`ccm_opt.optimize_radius` to the grid's resolution.

    Parameters
    ----------
    speeds : float or 1-D array_like
        Speeds V [m/s] (distinct).
    radii : float or 1-D array_like
        Avoidance-zone radii R_sphere to try [m] (distinct).
    detection_distance, obstacle_radius, a_max : float
        dd [m], the physical obstacle radius [m] and the lateral-acceleration limit [m/s^2].
    objective, time_weight, limit_tol, **integrator_options
        As in :func:`simulate_cases`.
    progress : bool, optional
        Show a progress bar (tqdm) on standard error; default: when it is a terminal.
        For parallel runs and checkpoints use :func:`ccm_opt.studies.sweeps` with
        ``mode="experiment"``.
    max_cases : int, default :data:`MAX_CASES`
        Most cases ``len(speeds) * len(radii)`` flown (checked before any allocation).
    engine : {"auto", "batch", "single"}, default "auto"
        Which replay flies the cases, as in :func:`simulate_cases`.

    Returns
    -------
    ExperimentResult
        All cases, the best per speed and the best overall.

    Raises
    ------
    InvalidParameterError
        For empty, non-finite, non-positive or repeated grid values, more than
        ``max_cases`` cases, non-scalar fixed parameters, ``detection_distance <=
        obstacle_radius``, and everything :func:`simulate_cases` rejects; all before any
        simulation.
    TypeError
        For a keyword that is neither a parameter nor an integrator option.

    Notes
    -----
    With ``objective="thesis"`` the measured cost is ``L = (V**2/R_sphere)**2 +
    (V**2/R2)**2`` (Eq. 6.14) as flown; the best radius of a 1 m grid is the grid point
    nearest the optimum 0.5235 dd when that is admissible, else ``ceil(R_min)`` or
    ``floor(R_max)`` (Eq. 6.13).

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt import G0
    >>> from ccm_opt.studies.experiment import direct_experimentation
    >>> res = direct_experimentation([75.0], np.arange(150.0, 166.0), 300.0, 50.0, 5 * G0)
    >>> float(res.best["r_sphere"]), round(float(res.best["cost"]) / G0**2, 2)
    (157.0, 20.94)
    """
    v = unique_grid("speeds", speeds)
    rs = unique_grid("radii", radii)
    fixed = {}
    for name, value in (
        ("detection_distance", detection_distance),
        ("obstacle_radius", obstacle_radius),
        ("a_max", a_max),
    ):
        fixed[name] = positive_scalar(name, value)
    dd, ro, am = fixed["detection_distance"], fixed["obstacle_radius"], fixed["a_max"]
    if dd <= ro:
        raise InvalidParameterError("detection_distance", dd, f"must exceed obstacle_radius={ro}")
    max_cases = whole_number("max_cases", max_cases)
    _check_cases(v.size * rs.size, max_cases, "radii")
    engine = _engine(engine, integrator_options)
    if progress is not None and not isinstance(progress, bool | np.bool_):
        raise InvalidParameterError("progress", progress, "must be True, False or None")
    weight = check_case_options(
        objective,
        time_weight,
        limit_tol,
        integrator_options,
        "direct_experimentation",
        ("speeds", "radii", "detection_distance", "obstacle_radius", "a_max", *_CASE_KEYWORDS[5:]),
    )
    vv, rr = (a.ravel() for a in np.meshgrid(v, rs, indexing="ij"))
    n = vv.size
    show = sys.stderr.isatty() if progress is None else bool(progress)
    with tqdm(total=n, unit="case", disable=not show, desc="direct experimentation") as bar:
        cases = _simulate_arrays(
            vv,
            np.full(n, dd),
            rr,
            np.full(n, ro),
            np.full(n, am),
            objective,
            weight,
            limit_tol,
            integrator_options,
            lambda k: bar.update(1),
            engine,
        )
    cases["best"] = mark_best(cases, ["speed"])
    per = []
    for speed, group in cases.groupby("speed", sort=False):
        pick = group[group["best"]]
        row = pick.iloc[0].copy() if len(pick) else pd.Series({"speed": speed, "feasible": False})
        row["n_feasible"] = int(group["feasible"].sum())
        per.append(row)
    best_per_speed = pd.DataFrame(per).set_index("speed")
    best_per_speed = best_per_speed.reindex(
        columns=[c for c in cases.columns if c != "speed"] + ["n_feasible"]
    )
    best_per_speed["feasible"] = best_per_speed["feasible"].astype(bool)
    ok = cases[cases["best"]]
    best = None
    if len(ok):
        best = ok.loc[mark_best(ok, [])].iloc[0]
    return ExperimentResult(cases, best_per_speed, best, dd, ro, am, objective)
