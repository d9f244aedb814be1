"""The batch engine: many single-obstacle encounters flown in lockstep, one row each.

:func:`simulate_batch` is the second implementation of the replay. It flies the same laws
through the same :class:`~ccm_opt.sim.guidance.base.Guidance` contract as
:func:`~ccm_opt.sim.replay.simulate`, with the same sampling of each region and the same
switch rule, but integrates every case of a batch together: a stacked state, one embedded
Runge-Kutta step per case and iteration (:mod:`~ccm_opt.sim.replay.lockstep`, each case with
its own step size and error control), each case's switches located on its own, regions
advanced by masks, and a finished case dropped from the stack. The law is asked only at its
switches, case by case; the trajectory judges itself as in the single-case replay.
"""

from __future__ import annotations

import dataclasses
import html
import inspect
import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..._casadi import interruptible
from ..._validation import check_choice, positive_array, real_number, whole_number
from ...errors import InvalidParameterError
from ..scenario import Scenario, resolve_radius
from ..trajectory import Trajectory, TrajectoryMetrics
from .flight import _KNOBS, _prepare, _replay, simulate
from .messages import _solver_messages
from .settings import ReplaySettings
from .stack import _fly_lockstep

__all__ = ["BATCH_LIMIT", "CHUNK", "ENGINES", "BatchResult", "batch_scope", "simulate_batch"]

ENGINES = ("auto", "batch", "single")
"""Which engine flies a batch: ``"auto"`` (the lockstep engine where :func:`batch_scope`
admits a case, the single-case replay otherwise), ``"batch"`` (refuse a case outside its
scope) or ``"single"`` (every case by :func:`~ccm_opt.sim.replay.simulate`)."""

BATCH_LIMIT = 1_000_000
"""Most cases :func:`simulate_batch` takes in one call unless its ``max_cases`` raises it
(checked before any allocation); larger studies go through :func:`ccm_opt.sweep`'s chunks."""

CHUNK = 4096
"""Cases integrated together (the stack): memory is bounded by the chunk, not the batch."""

# the law's knobs simulate_batch does not take: simulate's defaults, read from its signature
_SIMULATE = inspect.signature(simulate).parameters
_BAND = _SIMULATE["elevation_band"].default
_SETTLE = _SIMULATE["settle_tol"].default
_METRIC_FIELDS = [f.name for f in dataclasses.fields(TrajectoryMetrics)]


def _metric_columns() -> list[str]:
    """The table's columns of :class:`~ccm_opt.sim.trajectory.TrajectoryMetrics`: a tuple
    field (``peak_a_lat``, one value per region) as one column per region."""
    probe = TrajectoryMetrics.__dataclass_fields__
    cols = []
    for name in _METRIC_FIELDS:
        if "tuple" in str(probe[name].type):
            cols += [f"{name}_{k}" for k in range(5)]
        else:
            cols.append(name)
    return cols


METRIC_COLUMNS = _metric_columns()
COLUMNS = ["case", "engine", "status", "detail", "events", "steps", *METRIC_COLUMNS]
"""The columns of :attr:`BatchResult.table`, in order."""


def batch_scope(guidance, scenario, sensor, rate) -> str:
    """Why the lockstep engine cannot fly a prepared case ("" when it can).

    Parameters
    ----------
    guidance : Guidance
        The law built for the case.
    scenario : Scenario
        The case, its radius resolved.
    sensor : SensorModel
        The sensor.
    rate : float or None
        The guidance rate (None: continuous).

    Returns
    -------
    str
        ``""``, or the reason the case stays on the single-case replay: a law that watches
        several obstacles (a field), a pop-up obstacle under the perfect sensor (its test is
        asked once, at the appearance), a discrete guidance loop, or a law other than the
        geometric forms (the thesis's 3D equations). A stiff vehicle model is in scope: its
        cases take RODAS4 steps (:mod:`~ccm_opt.sim.replay.lockstep`). So is a rated
        :class:`~ccm_opt.sim.sensors.Sensor`, with or without a pop-up obstacle: it is
        asked in cruise at the single-case replay's instants, drawing its noise from the
        case's own generator in the same order (:mod:`~ccm_opt.sim.replay.sensing`), so a
        case detects alike on either engine and in any batch.

    Examples
    --------
    >>> from ccm_opt.sim.guidance import ReactiveGuidance
    >>> from ccm_opt.sim.replay.batch import batch_scope
    >>> from ccm_opt.sim.sensors import PerfectSensor, Sensor
    >>> from ccm_opt.studies.thesis import scenario
    >>> batch_scope(ReactiveGuidance(scenario(1)), scenario(1), PerfectSensor(), None)
    ''
    >>> rated = Sensor(range=200.0, field_of_view=90.0, rate=10.0, range_noise=2.0, seed=1)
    >>> batch_scope(ReactiveGuidance(scenario(1)), scenario(1), rated, None)
    ''
    >>> batch_scope(ReactiveGuidance(scenario(1)), scenario(1), PerfectSensor(), 50.0)
    'a discrete guidance loop (guidance_rate)'
    """
    if guidance.watches:
        return "a law that watches several obstacles (a field)"
    if sensor.ideal and scenario.obstacle.pop_up_time:
        return "a pop-up obstacle (the sensor is asked at its appearance)"
    if rate is not None:
        return "a discrete guidance loop (guidance_rate)"
    if guidance.dynamics.command_size != 3:
        return "the thesis's 3D equations (the angle state)"
    return ""


@dataclass(frozen=True)
class BatchResult:
    """The cases of a batch flown, one row each in input order.

    Attributes
    ----------
    table : pandas.DataFrame
        Columns :data:`COLUMNS`: ``case`` (the input position), ``engine`` (``"batch"`` or
        ``"single"``), ``status`` and ``detail`` (of :data:`~ccm_opt.sim.trajectory.STATUSES`,
        as the single-case replay judges them), ``events`` (switches), ``steps`` (Runge-Kutta
        steps, or integrator calls of the single-case replay) and every field of
        :class:`~ccm_opt.sim.trajectory.TrajectoryMetrics` (``peak_a_lat`` as one column per
        region).
    trajectories : tuple of Trajectory or None
        The flights themselves, when asked for (``trajectories=True``).
    """

    table: pd.DataFrame
    trajectories: tuple[Trajectory, ...] | None = None

    def to_dataframe(self) -> pd.DataFrame:
        """The table (a copy)."""
        return self.table.copy()

    def __len__(self) -> int:
        return len(self.table)

    def summary(self) -> pd.Series:
        """Cases per status."""
        return self.table["status"].value_counts()

    def samples(self) -> pd.DataFrame:
        """Every flight's samples, one row each: the ragged samples as one long table.

        Returns
        -------
        pandas.DataFrame
            Columns ``case``, ``t`` [s], ``region``, ``north``, ``east``, ``down`` [m] and
            ``v_north``, ``v_east``, ``v_down`` [m/s], the cases in input order and each
            case's samples in time order (``DataFrame.to_parquet`` writes it as it is).

        Raises
        ------
        InvalidParameterError
            When the flights were not kept (``simulate_batch(..., trajectories=False)``).

        Examples
        --------
        >>> from ccm_opt.sim.replay import simulate_batch
        >>> from ccm_opt.studies.thesis import scenario
        >>> rows = simulate_batch([scenario(1), scenario(3)], trajectories=True).samples()
        >>> rows.groupby("case").size().tolist(), rows.columns[:4].tolist()
        ([1361, 2007], ['case', 't', 'region', 'north'])
        """
        names = ("north", "east", "down")
        columns = ["case", "t", "region", *names, *(f"v_{n}" for n in names)]
        parts = [pd.DataFrame(part, columns=columns) for part in self._samples()]
        return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=columns)

    def _samples(self):
        """Each flight's samples as a dict of the :meth:`samples` columns (refused when the
        flights were not kept)."""
        if self.trajectories is None:
            raise InvalidParameterError(
                "trajectories", None, "were not kept: fly with simulate_batch(trajectories=True)"
            )
        for case, traj in zip(self.table["case"], self.trajectories, strict=True):
            part = {"case": np.full(traj.t.size, case), "t": traj.t, "region": traj.region}
            for k, n in enumerate(("north", "east", "down")):
                part[n], part[f"v_{n}"] = traj.position[:, k], traj.velocity[:, k]
            yield part

    def to_xarray(self):
        """The table and the ragged samples as one ``xarray.Dataset`` (needs xarray).

        Returns
        -------
        xarray.Dataset
            Dimensions ``case`` (the table's rows, every column a variable over it) and
            ``sample`` (every flight's samples end to end, in case and time order: ``t``,
            ``region``, ``north``, ``east``, ``down``, ``v_north``, ``v_east``, ``v_down``,
            each with its ``units``, and ``sample_case``, the case of each sample). It is the
            CF conventions' *contiguous ragged array*: ``row_size`` over ``case`` counts each
            case's samples (its ``sample_dimension`` attribute names ``sample``), so the
            samples of case ``k`` are the slice from ``row_size[:k].sum()`` of length
            ``row_size[k]``. ``Dataset.to_netcdf`` writes it as it is.

        Raises
        ------
        InvalidParameterError
            When the flights were not kept (``simulate_batch(..., trajectories=False)``).
        ImportError
            Without xarray (``pip install ccm_opt[xarray]``); :meth:`samples` gives the same
            samples as a pandas table.

        Examples
        --------
        >>> from ccm_opt.sim.replay import simulate_batch
        >>> from ccm_opt.studies.thesis import scenario
        >>> ds = simulate_batch([scenario(1), scenario(3)], trajectories=True).to_xarray()
        >>> ds.sizes["case"], ds.sizes["sample"], ds["row_size"].values.tolist()
        (2, 3368, [1361, 2007])
        >>> float(ds["min_distance"][1].round(6)), str(ds["t"].attrs["units"])
        (50.0, 's')
        """
        try:
            import xarray
        except ImportError:
            raise ImportError(
                "to_xarray needs xarray (pip install ccm_opt[xarray]); samples() gives the "
                "same samples as a pandas table"
            ) from None
        parts = list(self._samples())
        names = ("t", "region", "north", "east", "down", "v_north", "v_east", "v_down")
        units = dict(t="s", region="1", **dict.fromkeys(names[2:5], "m"))
        units.update(dict.fromkeys(names[5:], "m/s"))
        joined = {
            n: np.concatenate([p[n] for p in parts]) if parts else np.zeros(0)
            for n in ("case", *names)
        }
        data = {n: ("sample", joined[n], {"units": units[n]}) for n in names}
        data["sample_case"] = ("sample", joined["case"].astype(np.int64), {})
        for column in self.table.columns:
            if column != "case":
                data[column] = ("case", self.table[column].to_numpy())
        sizes = np.array([p["t"].size for p in parts], dtype=np.int64)
        data["row_size"] = ("case", sizes, {"sample_dimension": "sample"})
        coords = {"case": self.table["case"].to_numpy(dtype=np.int64)}
        return xarray.Dataset(data, coords=coords)

    def _repr_html_(self) -> str:
        counts = ", ".join(f"{k}: {v}" for k, v in self.summary().items())
        head = f"<p><b>BatchResult</b>: {len(self)} cases ({html.escape(counts)})</p>"
        return head + self.table.head(10)._repr_html_()


def simulate_batch(
    scenarios,
    maneuver: str = "curvature",
    t_final: float | None = None,
    dt: float = 0.01,
    *,
    transition: str = "heading",
    sensor=None,
    guidance=None,
    event_tol: float = 1e-10,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    engine: str = "auto",
    trajectories: bool = False,
    metrics: bool = True,
    max_cases: int = BATCH_LIMIT,
) -> BatchResult:
    """Fly many single-obstacle encounters in lockstep, to the single-case replay's accuracy.

    Parameters
    ----------
    scenarios : sequence or iterable of Scenario
        The cases, each flown by the law :func:`~ccm_opt.sim.replay.simulate` would build
        for it (:class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance`, or
        :class:`~ccm_opt.sim.guidance.intruder.IntruderGuidance` against a moving obstacle).
        A sequence is checked whole before any work; an iterator (a generator of cases) is
        consumed and checked :data:`CHUNK` cases at a time, so that a million cases need not
        be held at once.
    maneuver : {"curvature", "sharp"}, default "curvature"
        The maneuver of every case.
    t_final : float, optional
        End time of every case [s]; default each case's own
        (:func:`~ccm_opt.sim.replay.default_t_final`, or longer if its law says so).
    dt : float or array_like, default 0.01
        Output step [s]: the samples of each region, as in the single-case replay; one for
        every case, or one per case.
    transition : {"heading", "distance"}, default "heading"
        How region 3 ends (:data:`~ccm_opt.sim.guidance.base.TRANSITIONS`).
    sensor : SensorModel, optional
        Default the perfect sensor. A rated sensor flies on the lockstep engine too, each
        case drawing its noise from its own ``sensor.generator()``, as it would alone
        (:func:`batch_scope`).
    guidance : callable, optional
        ``guidance(scenario) -> Guidance``: the law of each case, built from its scenario
        (``lambda s: ReactiveGuidance(s, anticipate=True)``); default the law
        :func:`~ccm_opt.sim.replay.simulate` builds. A law is a state machine, flown once: a
        factory, not a law, is given.
    event_tol : float, default 1e-10
        Tolerance of the switch times [s] (Newton's last step).
    rtol, atol : float, default 1e-10
        The Runge-Kutta pair's relative and absolute error tolerances per step (those of the
        single-case replay's CVODES).
    engine : {"auto", "batch", "single"}, default "auto"
        :data:`ENGINES`: with ``"auto"`` a case outside :func:`batch_scope` is flown by the
        single-case replay, and its row says so (``engine``); with ``"batch"`` such a case is
        refused before any work.
    trajectories : bool, default False
        Also return every flight (:attr:`BatchResult.trajectories`; memory then grows with
        the batch, the table alone does not).
    metrics : bool, default True
        Measure every case (the metric columns); with False the table has the columns up to
        ``steps`` only (a caller that measures the trajectories itself saves the metrics'
        time, which exceeds the flight's).
    max_cases : int, default :data:`BATCH_LIMIT`
        Most cases taken (checked before any allocation).

    Returns
    -------
    BatchResult
        One row per case, in input order.

    Raises
    ------
    InvalidParameterError
        For a scenario that is not a :class:`~ccm_opt.sim.scenario.Scenario` (naming its
        position), a field of several obstacles, more than ``max_cases``, a bad option, or,
        with ``engine="batch"``, a case outside the engine's scope (naming it and why).
        A case that fails to integrate is a row with its status, not an error. An iterator
        is refused at the chunk that holds its first bad case or passes ``max_cases``, after
        the chunks before it were flown; one output step per case needs a sequence.
    KeyboardInterrupt
        For Ctrl-C (never a partial result).

    Notes
    -----
    Each region is sampled as the single-case replay samples it (the output grid from the
    region's start, finer for a region predicted shorter than 16 steps, in calls sized by
    the same ladder), its switch bracketed by a sign change of the region's signal between
    two samples and placed by a cubic Hermite root then Newton steps on fresh Runge-Kutta
    steps from the sample before, to ``event_tol``. Each case takes its own Dormand-Prince
    5(4) steps (:mod:`~ccm_opt.sim.replay.lockstep`), as long as its error control allows,
    landing on the end of each call, and the samples inside a step are the pair's
    continuous extension (of order 4), as CVODES's are its interpolant; a stiff vehicle
    model (a lag of milliseconds or less) takes RODAS4 steps instead, a linearly implicit
    method that is stable at any step, landing on every sample. The two engines thus agree to the
    integrators' tolerances: positions to about 1e-7 m, switch times to about 1e-9 s on the
    thesis's encounters (the tests hold them to 1e-6 m and 1e-7 s).

    What stays on the single-case replay (:func:`batch_scope`): fields of several
    obstacles, pop-up obstacles under the perfect sensor, discrete guidance loops and the
    thesis's 3D equations.

    Examples
    --------
    >>> from ccm_opt.sim.replay import simulate_batch
    >>> from ccm_opt.studies.thesis import scenario
    >>> result = simulate_batch([scenario(1), scenario(2), scenario(3)])
    >>> result.table["status"].tolist()
    ['ok', 'ok', 'ok']
    >>> [round(d, 6) for d in result.table["min_distance"]]
    [50.0, 50.0, 50.0]
    """
    check_choice("engine", engine, ENGINES)
    max_cases = whole_number("max_cases", max_cases)
    for name, flag in (("trajectories", trajectories), ("metrics", metrics)):
        if not isinstance(flag, bool):
            raise InvalidParameterError(name, flag, "must be True or False")
    if guidance is not None and not callable(guidance):
        raise InvalidParameterError(
            "guidance", guidance, "must be a callable guidance(scenario) -> Guidance, or None"
        )
    rtol = real_number("rtol", rtol, positive=True)
    atol = real_number("atol", atol, positive=True)
    if isinstance(scenarios, Sequence):
        cases = scenarios
        _check_count(len(cases), max_cases)
        for k, sc in enumerate(cases):
            _check_case(k, sc)
        settings = _settings(dt, event_tol, len(cases))
    else:
        try:
            cases = iter(scenarios)
        except TypeError:
            raise InvalidParameterError(
                "scenarios", scenarios, "must be a sequence or an iterable of Scenario"
            ) from None
        if np.ndim(dt):
            raise InvalidParameterError(
                "dt", "one step per case", "needs the cases as a sequence (their number known)"
            )
        settings = None
    step = None if settings is not None else ReplaySettings(dt=dt, event_tol=event_tol)
    columns = COLUMNS if metrics else COLUMNS[: COLUMNS.index("steps") + 1]
    frames: list[pd.DataFrame] = []
    flown: list[Trajectory] = []
    memo: dict = {}  # what every case's preparation shares (checked once: _prepare)
    with interruptible() as stop, _solver_messages() as said:

        def prepare(k: int, sc: Scenario):
            made = None if guidance is None else guidance(resolve_radius(sc))
            setting = step if settings is None else settings[k]
            return _prepare(
                sc,
                maneuver,
                t_final,
                "geometric",
                None,
                _BAND,
                _SETTLE,
                made,
                transition,
                sensor,
                setting,
                _KNOBS,
                {},
                memo,
            )

        if engine == "batch" and settings is not None and len(cases) > CHUNK:
            for k, sc in enumerate(cases):  # every case checked before any is flown
                _engine(k, sc, prepare(k, sc), engine)
        for first, part in _chunks(cases, max_cases):
            if settings is None:
                for k, sc in enumerate(part, first):
                    _check_case(k, sc)
            prepared = [prepare(k, sc) for k, sc in enumerate(part, first)]
            engines = [_engine(first + j, part[j], f, engine) for j, f in enumerate(prepared)]
            rows: list[dict | None] = [None] * len(part)
            trajs: list[Trajectory | None] = [None] * len(part)
            lock = [j for j, e in enumerate(engines) if e == "batch"]
            for i, traj, steps in _fly_lockstep([prepared[j] for j in lock], maneuver, rtol, atol):
                j = lock[i]
                rows[j], trajs[j] = _row(first + j, "batch", traj, steps, metrics), traj
            stop.check()
            for j, e in enumerate(engines):
                if e == "single":
                    traj = _replay(prepared[j], maneuver, stop, said)
                    rows[j] = _row(first + j, "single", traj, traj.integrator_calls, metrics)
                    trajs[j] = traj
            frames.append(pd.DataFrame(rows, columns=columns))
            if trajectories:
                flown += trajs
    if not frames:
        table = pd.DataFrame(columns=columns)
    else:
        table = pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]
    return BatchResult(table, tuple(flown) if trajectories else None)


def _check_count(n: int, max_cases: int) -> None:
    """Refuse more than ``max_cases`` cases (before any allocation)."""
    if n > max_cases:
        raise InvalidParameterError(
            "scenarios",
            f"{n:,} cases",
            f"more than the limit max_cases={max_cases:,}; raise max_cases, or run the study "
            "through ccm_opt.sweep (chunked, resumable)",
        )


def _check_case(k: int, sc) -> None:
    """Refuse the ``k``-th case if it is not a single-obstacle :class:`Scenario`."""
    if not isinstance(sc, Scenario):
        raise InvalidParameterError(f"scenarios[{k}]", sc, "must be a Scenario")
    if sc.obstacle is None:
        raise InvalidParameterError(
            f"scenarios[{k}]",
            sc,
            f"is a field of {sc.obstacle_count} obstacles; simulate_batch flies "
            "single-obstacle encounters (fly a field with simulate)",
        )


def _engine(k: int, sc: Scenario, flight, engine: str) -> str:
    """Which engine flies the ``k``-th case (refusing, with ``engine="batch"``, one outside
    the lockstep engine's scope)."""
    why = "single"
    if engine != "single":
        why = batch_scope(flight.guidance, flight.scenario, flight.sensor, flight.rate)
    if why and engine == "batch":
        raise InvalidParameterError(
            f"scenarios[{k}]", sc, f"is outside the batch engine's scope: {why}"
        )
    return "single" if why else "batch"


def _chunks(cases, max_cases: int):
    """``(first, part)``: the cases, :data:`CHUNK` at a time (an iterator is consumed a chunk
    at a time, refused as soon as it exceeds ``max_cases``)."""
    if isinstance(cases, Sequence):
        for first in range(0, len(cases), CHUNK):
            yield first, cases[first : first + CHUNK]
        return
    first = 0
    while part := list(itertools.islice(cases, CHUNK)):
        _check_count(first + len(part), max_cases)
        yield first, part
        first += len(part)


def _settings(dt, event_tol, n: int) -> list[ReplaySettings]:
    """Each case's replay settings: one output step for all, or one per case."""
    if not np.ndim(dt):
        return [ReplaySettings(dt=dt, event_tol=event_tol)] * n
    steps = positive_array("dt", dt)
    if steps.shape != (n,):
        raise InvalidParameterError(
            "dt", f"shape {steps.shape}", f"must be a scalar, or one step per case ({n},)"
        )
    made: dict[float, ReplaySettings] = {}
    for h in map(float, steps):
        if h not in made:
            made[h] = ReplaySettings(dt=h, event_tol=event_tol)
    return [made[float(h)] for h in steps]


def _row(case: int, engine: str, traj: Trajectory, steps: int, metrics: bool) -> dict:
    """One row of the table: the case, its status and (with ``metrics``) every metric."""
    row = {
        "case": case,
        "engine": engine,
        "status": traj.status,
        "detail": traj.detail,
        "events": len(traj.events),
        "steps": int(steps),
    }
    if not metrics:
        return row
    measured = traj.metrics()
    for name in _METRIC_FIELDS:
        value = getattr(measured, name)
        if isinstance(value, tuple):
            row.update({f"{name}_{k}": v for k, v in enumerate(value)})
        else:
            row[name] = value
    return row
