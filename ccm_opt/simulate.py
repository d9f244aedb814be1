"""Integrator-based replay of the reactive avoidance maneuver (thesis Sec. 4.3, Figs. 11-20).

:func:`simulate` flies a :class:`~ccm_opt.scenario.Scenario` under the
:class:`~ccm_opt.guidance.ReactiveGuidance` state machine. A ``casadi.integrator`` (CVODES by
default) propagates the kinematics of :data:`~ccm_opt.guidance.planar_rhs` with the region's
turn-rate vector; each call returns a whole output grid, on which the signal that ends the
region (:data:`~ccm_opt.guidance.guidance_signals`) and its time derivative are evaluated
inside the same CasADi function. A sign change brackets the switch; a cubic Hermite root of
the signal, then Newton steps on fresh integrator calls, place it to the integrator's
tolerance, not to the output grid. The closed-form geometry only sizes the integration
horizon (how many output points to ask for); it never decides a switch.

The integrators are built once per (method, options, grid size, signal) and cached. Positions
are integrated relative to the region's start point, which keeps the relative tolerance
meaningful far from the origin.
"""

from __future__ import annotations

import functools
import math
import threading
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pandas as pd

from .errors import InvalidParameterError
from .guidance import (
    MANEUVERS,
    SIGNALS,
    Event,
    ManeuverPlan,
    ReactiveGuidance,
    closest_approach_time,
    guidance_signals,
    planar_rhs,
    reference_path,
    turn_acceleration,
)
from .kinematics import heading_elevation
from .scenario import Scenario

__all__ = [
    "DEFAULT_INTEGRATOR_OPTIONS",
    "Trajectory",
    "TrajectoryMetrics",
    "default_t_final",
    "simulate",
]

DEFAULT_INTEGRATOR_OPTIONS = {
    "cvodes": {
        "abstol": 1e-10,
        "reltol": 1e-10,
        "linear_multistep_method": "adams",
        "nonlinear_solver_iteration": "functional",
    },
    "idas": {"abstol": 1e-10, "reltol": 1e-10},
    "rk": {"number_of_finite_elements": 4},
    "collocation": {"number_of_finite_elements": 2, "interpolation_order": 4},
}
"""Options used for each integrator method unless overridden. The problem is not stiff, so
CVODES runs its Adams method with functional iteration (no Jacobian)."""

# Output-grid sizes of the cached integrators: steps of at most 25% keep the overshoot past a
# predicted switch small; longer flights take several calls of the largest.
_LADDER = tuple(sorted({k * 2**e for e in range(2, 9) for k in (4, 5, 6, 7)}))
_LOCAL = threading.local()  # per-thread CasADi buffers: a buffer is not re-entrant
_MIN_STEPS = 16  # output steps at least in a region whose end is located as an event


# --------------------------------------------------------------------------- integrators
class _Segment:
    """One cached CasADi function: integrate an output grid and evaluate one signal on it."""

    def __init__(self, method: str, options: tuple, n: int, signal: str | None) -> None:
        x = ca.SX.sym("x", 6)
        omega = ca.SX.sym("omega", 3)
        h = ca.SX.sym("h")
        q = ca.SX.sym("q", 11)
        rhs = planar_rhs.casadi(x, omega)
        dae = {"x": x, "p": ca.vertcat(omega, h), "ode": h * rhs}
        grid = [float(k) for k in range(n + 1)]
        integ = ca.integrator(f"replay_{n}", method, dae, 0.0, grid, dict(options))
        x0, om, hh, qq = (
            ca.MX.sym(nm, k) for nm, k in [("x0", 6), ("om", 3), ("h", 1), ("q", 11)]
        )
        xs = integ(x0=x0, p=ca.vertcat(om, hh))["xf"]
        rows = [xs]
        if signal is not None:
            sig = guidance_signals.casadi(x[0:3], x[3:6], q[0:3], q[3], q[4:7], q[7:10], q[10])[
                SIGNALS.index(signal)
            ]
            gdot = ca.jtimes(sig, x, rhs)
            fsig = ca.Function("signal", [x, omega, q], [ca.vertcat(sig, gdot)])
            mapped = fsig.map(f"signal_{n}", "serial", n + 1, [1, 2], [])
            rows.append(mapped(xs, om, qq))
        self.rows = 6 + (2 if signal is not None else 0)
        self.n = n
        fn = ca.Function(f"segment_{n}", [x0, om, hh, qq], [ca.vertcat(*rows)])
        self._fn = fn  # keep alive: the buffer refers to it
        self._buf, self._eval = fn.buffer()
        self._x0, self._om, self._h, self._q = np.zeros(6), np.zeros(3), np.zeros(1), np.zeros(11)
        self._out = np.zeros(self.rows * (n + 1))
        for k, arr in enumerate((self._x0, self._om, self._h, self._q)):
            self._buf.set_arg(k, memoryview(arr))
        self._buf.set_res(0, memoryview(self._out))

    def __call__(self, x0, omega, h, q) -> np.ndarray:
        """Output grid ``(rows, n + 1)``: state, then signal and its rate; column 0 is ``x0``."""
        self._x0[:] = x0
        self._om[:] = omega
        self._h[0] = h
        self._q[:] = q
        self._eval()
        return self._out.reshape(self.n + 1, self.rows).T.copy()


def _segment(method: str, options: tuple, n: int, signal: str | None) -> _Segment:
    cache = getattr(_LOCAL, "segments", None)
    if cache is None:
        cache = _LOCAL.segments = {}
    key = (method, options, n, signal)
    seg = cache.get(key)
    if seg is None:
        seg = cache[key] = _Segment(method, options, n, signal)
    return seg


@functools.lru_cache(maxsize=64)
def _check_integrator(method: str, options: tuple) -> None:
    """Build tiny integrators to reject an unknown method or option before any work."""
    x = ca.SX.sym("x")

    def build(opts):
        ca.integrator("check", method, {"x": x, "ode": -x}, 0.0, 1.0, dict(opts))

    try:
        build(())
    except RuntimeError as err:
        raise InvalidParameterError("method", method, str(err).splitlines()[-1][:200]) from None
    for key, value in options:
        try:
            build(((key, value),))
        except RuntimeError as err:
            raise InvalidParameterError(key, value, str(err).splitlines()[-1][:200]) from None
    try:
        build(options)
    except RuntimeError as err:
        raise InvalidParameterError(
            "integrator_options", dict(options), str(err).splitlines()[-1][:200]
        ) from None


# --------------------------------------------------------------------------- event location
def _hermite_root(g0, g1, d0, d1, span) -> float:
    """Root in [0, 1] of the cubic Hermite interpolant of a signal over one output step."""
    a0, a1 = d0 * span, d1 * span
    lo, hi = 0.0, 1.0
    u = g0 / (g0 - g1)
    for _ in range(30):
        u2, u3 = u * u, u * u * u
        f = (2 * u3 - 3 * u2 + 1) * g0 + (u3 - 2 * u2 + u) * a0 + (-2 * u3 + 3 * u2) * g1
        f += (u3 - u2) * a1
        if f == 0.0:
            return u
        if (f > 0) == (g0 > 0):
            lo = u
        else:
            hi = u
        df = (6 * u2 - 6 * u) * (g0 - g1) + (3 * u2 - 4 * u + 1) * a0 + (3 * u2 - 2 * u) * a1
        step = u - f / df if df != 0.0 else 0.5 * (lo + hi)
        u = step if lo < step < hi else 0.5 * (lo + hi)
        if hi - lo < 1e-15:
            break
    return u


class _Run:
    """Samples collected during one replay, as lists of per-chunk arrays."""

    def __init__(self) -> None:
        self.t: list[np.ndarray] = []
        self.x: list[np.ndarray] = []
        self.region: list[np.ndarray] = []

    def add(self, t, x, region: int) -> None:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.size:
            self.t.append(t)
            self.x.append(np.reshape(x, (6, -1)))
            self.region.append(np.full(t.shape, region, dtype=int))


@dataclass(frozen=True)
class _Context:
    method: str
    options: tuple
    dt: float  # output step
    every: int  # 0: continuous guidance; k: the law is sampled every k output steps
    event_tol: float


def _shift(x, base):
    x = np.array(x, dtype=float)
    x[0:3] += base if x.ndim == 1 else base[:, None]
    return x


def _fly_region(run, law, q, t0, x0, t_end, ctx: _Context, include_start=True):
    """Integrate one region from ``(t0, x0)``; return ``(t, x)`` of its end event, or None."""
    base = np.array(x0[0:3], dtype=float)
    qs = np.array(q, dtype=float)
    qs[0:3] -= base  # integrate positions relative to the region's start point
    qs[4:7] -= base
    state = np.concatenate([np.zeros(3), x0[3:6]])
    omega = np.asarray(law.turn_rate, dtype=float)
    h, eps = ctx.dt, 1e-12 * max(1.0, abs(t_end))
    pred = law.predicted_duration
    if not ctx.every and 0.0 < pred < _MIN_STEPS * h:
        # A region shorter than a few output steps is sampled finer, so that a signal which
        # leaves zero and comes back (region 2) is bracketed rather than stepped over.
        h = pred / _MIN_STEPS
    t_start, flown, first = t0, 0, include_start
    while True:
        remaining = t_end - t0
        if remaining <= eps:
            if first:
                run.add(t0, _shift(state, base), law.region)
            return None
        horizon = remaining
        if math.isfinite(law.predicted_duration):
            ahead = 1.05 * law.predicted_duration + 2 * h - (t0 - t_start)
            horizon = min(remaining, max(ahead, 2 * h))
        need = max(1, math.ceil(horizon / h - 1e-9))
        n = next((k for k in _LADDER if k >= need), _LADDER[-1])
        out = _segment(ctx.method, ctx.options, n, law.signal)(state, omega, h, qs)
        times = t0 + h * np.arange(n + 1)
        last = int(np.searchsorted(times, t_end - eps, side="right")) - 1
        hit = None
        if law.signal is not None and last >= 1:
            g = law.direction * out[6, : last + 1]
            if ctx.every:  # discrete guidance loop: test the condition on its samples only
                k = np.arange(1, last + 1)
                ks = k[((flown + k) % ctx.every == 0) & (g[1:] >= 0)]
            else:
                ks = np.flatnonzero((g[1:] >= 0) & (g[:-1] < 0)) + 1
            hit = int(ks[0]) if len(ks) else None
        lo = 0 if first else 1
        if hit is not None:
            run.add(times[lo:hit], _shift(out[:6, lo:hit], base), law.region)
            if ctx.every:
                t_hit, x_hit = times[hit], out[:6, hit]
            else:
                t_hit, x_hit = _refine(out, hit, times, omega, qs, law.signal, ctx)
            x_hit = _shift(x_hit, base)
            run.add(t_hit, x_hit, law.region)
            return t_hit, x_hit
        run.add(times[lo : last + 1], _shift(out[:6, lo : last + 1], base), law.region)
        if last < n or times[n] >= t_end - eps:
            if times[last] < t_end - eps:
                tail = _segment(ctx.method, ctx.options, 1, None)
                end = tail(out[:6, last], omega, t_end - times[last], qs)
                run.add(t_end, _shift(end[:6, 1], base), law.region)
            return None
        state, t0, flown, first = out[:6, n].copy(), times[n], flown + n, False
        if h < ctx.dt and t0 - t_start > 2 * pred:  # not where predicted: normal steps
            h = ctx.dt


def _refine(out, k, times, omega, qs, signal, ctx: _Context):
    """Place the zero crossing between output columns k-1 and k to ``event_tol``."""
    span = times[k] - times[k - 1]
    g0, g1, d0, d1 = out[6, k - 1], out[6, k], out[7, k - 1], out[7, k]
    tau = _hermite_root(g0, g1, d0, d1, span) * span
    one = _segment(ctx.method, ctx.options, 1, signal)
    res = one(out[:6, k - 1], omega, tau, qs)
    for _ in range(8):
        g, gd = res[6, 1], res[7, 1]
        step = g / gd if gd != 0.0 else 0.0
        if abs(step) <= ctx.event_tol or not 0.0 < tau - step <= 2 * span:
            break
        tau -= step
        res = one(out[:6, k - 1], omega, tau, qs)
    return times[k - 1] + tau, res[:6, 1]


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class TrajectoryMetrics:
    """Figures of merit of a replayed maneuver.

    Attributes
    ----------
    min_distance : float
        Minimum distance to the obstacle centre over the samples [m] (``r_sphere`` for a
        maneuver flown exactly).
    min_distance_time : float
        When it occurs [s].
    peak_a_lat : tuple of 5 float
        Peak ``|a_lat|`` in regions 0 (cruise), 1, 2, 3 and 4 (rejoined) [m/s^2]; NaN for a
        region not flown. Eq. 3.6: ``V**2 / radius`` on each arc.
    peak_a_lat_max : float
        Largest of them [m/s^2].
    energy : float
        ``integral of a_lat**2 dt`` over the flight [m^2/s^3] (Eq. 6.8); the sharp turn's heading
        jumps are impulses and are not in it (see ``Trajectory.events``).
    maneuver_duration : float
        Time from detection to the rejoin [s] (NaN without a complete maneuver).
    path_length : float
        Distance flown during the maneuver [m].
    time_lost : float
        Maneuver duration minus the time the straight flight needs between the same two
        points of the commanded trajectory [s].
    rejoin_offset : float
        Distance from the commanded trajectory at the rejoin [m].
    rejoin_heading_error : float
        Angle between the velocity after the rejoin and the commanded direction [rad].
    """

    min_distance: float
    min_distance_time: float
    peak_a_lat: tuple[float, float, float, float, float]
    peak_a_lat_max: float
    energy: float
    maneuver_duration: float
    path_length: float
    time_lost: float
    rejoin_offset: float
    rejoin_heading_error: float

    def to_series(self) -> pd.Series:
        """The metrics as a labelled pandas Series (one entry per region for the peaks)."""
        data = {k: v for k, v in self.__dict__.items() if k != "peak_a_lat"}
        for region, value in enumerate(self.peak_a_lat):
            data[f"peak_a_lat_region{region}"] = value
        return pd.Series(data, name="metrics")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A replayed flight: samples, region switches, the plan flown and its metrics.

    Attributes
    ----------
    scenario : Scenario
        The scenario flown.
    maneuver : str
        ``"curvature"`` or ``"sharp"``.
    t : ndarray (N,)
        Sample times [s], non-decreasing: a region switch appears twice, as the last sample of
        the region ending and the first of the region starting.
    position, velocity : ndarray (N, 3)
        NED position [m] and velocity [m/s].
    region : ndarray (N,) of int
        0 cruise, 1, 2, 3 the maneuver regions, 4 rejoined.
    turn_rate : ndarray (N, 3)
        Turn-rate vector commanded at each sample [rad/s].
    events : tuple of Event
        Time, name and regions of each switch (with the sharp turn's heading jumps).
    plan : ManeuverPlan or None
        The maneuver decided at detection (None without detection).
    r_sphere : float
        The avoidance radius flown [m].
    radius_source : str
        Why that radius: ``"given"`` or the ``optimize_radius`` call that chose it.
    a_lat_peak : float
        Largest commanded lateral acceleration [m/s^2].
    exceeds_a_max : bool
        Whether it exceeds the vehicle's ``a_max`` (the maneuver is flown anyway, not clipped).
    status : str
        ``"ok"``, or what went wrong or was not flown, joined by ``"; "``.
    method : str
        The ``casadi.integrator`` plugin.
    integrator_options : dict
        The options it ran with.
    guidance_rate : float or None
        Rate of the discrete guidance loop [Hz], None for continuous guidance.
    """

    scenario: Scenario
    maneuver: str
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    region: np.ndarray
    turn_rate: np.ndarray
    events: tuple[Event, ...]
    plan: ManeuverPlan | None
    r_sphere: float
    radius_source: str
    a_lat_peak: float
    exceeds_a_max: bool
    status: str
    method: str
    integrator_options: dict
    guidance_rate: float | None

    @functools.cached_property
    def _angles(self) -> tuple[np.ndarray, np.ndarray]:
        chi, gamma = heading_elevation(self.velocity)
        return np.atleast_1d(chi), np.atleast_1d(gamma)

    @property
    def heading(self) -> np.ndarray:
        """Heading chi of the velocity at each sample [rad] (Eq. 3.5)."""
        return self._angles[0]

    @property
    def elevation(self) -> np.ndarray:
        """Elevation gamma at each sample, positive nose-up [rad] (Eq. 3.4, NED sign)."""
        return self._angles[1]

    @functools.cached_property
    def plane_angle(self) -> np.ndarray:
        """Flight direction within the plane of the maneuver, continuous [rad].

        The heading, unwrapped, in the horizontal plane; in the vertical plane the elevation
        measured from the commanded horizontal direction, ``atan2(-w, v_h)``, which keeps
        counting past +-90 deg where :attr:`elevation` (``asin``, Eq. 3.4) folds back and the
        heading flips by 180 deg.
        """
        if self.scenario.plane == "horizontal":
            return np.unwrap(self.heading)
        horizontal = np.asarray(self.scenario.velocity[:2], dtype=float)
        horizontal /= np.linalg.norm(horizontal)
        return np.unwrap(np.arctan2(-self.velocity[:, 2], self.velocity[:, :2] @ horizontal))

    @functools.cached_property
    def a_lat(self) -> np.ndarray:
        """Signed lateral acceleration at each sample [m/s^2] (Eq. 3.6).

        Its norm is ``|omega x v|``; it is positive towards the right of the heading
        (horizontal plane) or the up side (vertical plane) of the scenario's plane.
        """
        acc = np.reshape(turn_acceleration(self.velocity, self.turn_rate), (-1, 3))
        tangent = np.asarray(self.scenario.velocity) / self.scenario.speed
        from .guidance import plane_frame

        side = plane_frame(self.scenario)[1]
        normal = np.cross(tangent, side)
        toward = np.cross(normal, self.velocity)
        sign = np.where(np.einsum("ij,ij->i", acc, toward) < 0, -1.0, 1.0)
        return sign * np.linalg.norm(acc, axis=1)

    def to_dataframe(self) -> pd.DataFrame:
        """The samples as a DataFrame: t, position, velocity, angles [deg], a_lat, region."""
        return pd.DataFrame(
            {
                "t": self.t,
                "north": self.position[:, 0],
                "east": self.position[:, 1],
                "down": self.position[:, 2],
                "v_north": self.velocity[:, 0],
                "v_east": self.velocity[:, 1],
                "v_down": self.velocity[:, 2],
                "heading_deg": np.degrees(self.heading),
                "elevation_deg": np.degrees(self.elevation),
                "a_lat": self.a_lat,
                "region": self.region,
            }
        )

    def events_dataframe(self) -> pd.DataFrame:
        """The region switches as a DataFrame."""
        rows = [e.__dict__ for e in self.events]
        cols = ["time", "name", "region_from", "region_to", "heading_jump"]
        return pd.DataFrame(rows, columns=cols)

    def event_time(self, region_to: int) -> float:
        """Time of the switch into ``region_to`` (NaN when it did not happen)."""
        return next(
            (e.time for e in self.events if e.region_to == region_to != e.region_from), math.nan
        )

    @functools.cached_property
    def _metrics(self) -> TrajectoryMetrics:
        center = np.asarray(self.scenario.obstacle.center)
        dist = np.linalg.norm(self.position - center, axis=1)
        k = int(np.argmin(dist))
        a = np.abs(self.a_lat)
        peaks = tuple(
            float(a[self.region == r].max()) if np.any(self.region == r) else math.nan
            for r in range(5)
        )
        energy = float(np.trapezoid(a**2, self.t)) if len(self.t) > 1 else 0.0
        t_det, t_rej = self.event_time(1), self.event_time(4)
        nan = math.nan
        duration = length = lost = offset = heading_error = nan
        if math.isfinite(t_det) and math.isfinite(t_rej):
            inside = (self.region >= 1) & (self.region <= 3)
            speed = np.linalg.norm(self.velocity[inside], axis=1)
            length = float(np.trapezoid(speed, self.t[inside]))
            duration = t_rej - t_det
            tangent = self.plan.tangent
            first, last = np.flatnonzero(inside)[[0, -1]]
            gained = float((self.position[last] - self.position[first]) @ tangent)
            lost = duration - gained / self.scenario.speed
            rel = self.position[last] - np.asarray(self.scenario.start)
            offset = float(np.linalg.norm(rel - (rel @ tangent) * tangent))
            after = np.flatnonzero(self.region == 4)[0]
            v = self.velocity[after]
            heading_error = float(np.arccos(np.clip(v @ tangent / np.linalg.norm(v), -1, 1)))
        return TrajectoryMetrics(
            min_distance=float(dist[k]),
            min_distance_time=float(self.t[k]),
            peak_a_lat=peaks,
            peak_a_lat_max=float(np.nanmax(peaks)) if np.any(np.isfinite(peaks)) else nan,
            energy=energy,
            maneuver_duration=duration,
            path_length=length,
            time_lost=lost,
            rejoin_offset=offset,
            rejoin_heading_error=heading_error,
        )

    def metrics(self) -> TrajectoryMetrics:
        """Minimum distance, peak accelerations, energy, duration, time lost, rejoin errors."""
        return self._metrics

    def reference_position(self) -> np.ndarray:
        """Closed-form position at the sample times (:func:`~ccm_opt.guidance.reference_path`)."""
        return reference_path(self.scenario, self.t, self.maneuver)[0]

    def geometry_error(self) -> float:
        """Largest distance between the replayed and the closed-form positions [m]."""
        return float(np.max(np.linalg.norm(self.position - self.reference_position(), axis=1)))


# --------------------------------------------------------------------------- driver
_METHODS = tuple(DEFAULT_INTEGRATOR_OPTIONS)


def _positive(name, value, allow_none=False):
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise InvalidParameterError(name, value, "must be a positive number")
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise InvalidParameterError(name, value, "must be positive and finite")
    return x


def default_t_final(scenario: Scenario) -> float:
    """Default end time of a replay: ``2 t_cpa + 2 dd / V`` [s].

    ``t_cpa`` is the time to the closest point of approach on the commanded path (0 if it is
    behind); the rejoin lies ``d <= dd`` beyond it, so the default covers the maneuver and
    some cruise after it.
    """
    t_close = closest_approach_time(scenario)
    return 2 * max(t_close, 0.0) + 2 * scenario.detection_distance / scenario.speed


def simulate(
    scenario: Scenario,
    maneuver: str = "curvature",
    t_final: float | None = None,
    dt: float = 0.01,
    *,
    guidance_rate: float | None = None,
    method: str = "cvodes",
    event_tol: float = 1e-10,
    **integrator_options,
) -> Trajectory:
    """Replay the reactive avoidance maneuver with a ``casadi.integrator`` (Sec. 4.3).

    Parameters
    ----------
    scenario : Scenario
        The encounter.
    maneuver : {"curvature", "sharp"}, default "curvature"
        The three-arc maneuver of Ch. 4, or the sharp turn of Eq. 4.1.
    t_final : float, optional
        End time [s]. Default: twice the time to the closest point of approach on the
        commanded path plus ``2 dd / V``, which covers the maneuver and some cruise after it.
    dt : float, default 0.01
        Output step [s]. Switches are located independently of it.
    guidance_rate : float, optional
        Rate of a discrete guidance loop [Hz]: the switching conditions are tested only every
        ``1 / guidance_rate`` seconds and the commanded turn is held in between (the output
        step then divides that period). Default: continuous guidance, switches located as
        events.
    method : {"cvodes", "idas", "rk", "collocation"}, default "cvodes"
        The ``casadi.integrator`` plugin.
    event_tol : float, default 1e-10
        Tolerance on the time of each switch [s].
    **integrator_options
        Options of the plugin (e.g. ``abstol``, ``reltol``), merged over
        :data:`DEFAULT_INTEGRATOR_OPTIONS`. Unknown options raise.

    Returns
    -------
    Trajectory
        Samples, switches, the plan flown and, via ``metrics()``, its figures of merit.

    Raises
    ------
    InvalidParameterError
        For a bad scenario, maneuver, time, rate, method or integrator option (before any work).

    Examples
    --------
    >>> from ccm_opt.scenario import thesis_scenario
    >>> from ccm_opt.simulate import simulate
    >>> traj = simulate(thesis_scenario(1))
    >>> [e.name for e in traj.events]
    ['detection', 'tangent point', 'leave avoidance circle', 'commanded heading regained']
    >>> round(traj.metrics().min_distance, 6), traj.geometry_error() < 1e-4
    (50.0, True)
    """
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    if maneuver not in MANEUVERS:
        raise InvalidParameterError("maneuver", maneuver, f"must be one of {list(MANEUVERS)}")
    dt = _positive("dt", dt)
    t_final = _positive("t_final", t_final, allow_none=True)
    rate = _positive("guidance_rate", guidance_rate, allow_none=True)
    event_tol = _positive("event_tol", event_tol)
    if method not in _METHODS:
        raise InvalidParameterError("method", method, f"must be one of {list(_METHODS)}")
    options = {**DEFAULT_INTEGRATOR_OPTIONS[method], **integrator_options}
    options_key = tuple(sorted(options.items()))
    try:
        hash(options_key)
    except TypeError:
        raise InvalidParameterError(
            "integrator_options", integrator_options, "values must be numbers or strings"
        ) from None
    _check_integrator(method, options_key)
    if t_final is None:
        t_final = default_t_final(scenario)
    every = 0
    if rate is not None:
        every = max(1, round(1.0 / (rate * dt)))
        dt = 1.0 / (rate * every)
    ctx = _Context(method, options_key, dt, every, event_tol)

    guidance = ReactiveGuidance(scenario, maneuver)
    run = _Run()
    events: list[Event] = []
    status: list[str] = []
    t, x = 0.0, np.concatenate([scenario.start, scenario.velocity])
    include = True
    if guidance.detects(x):  # the start is already within dd, closing
        run.add(t, x, 0)
        event, x = guidance.switch(t, x)
        events.append(event)
    try:
        while True:
            law = guidance.law()
            end = _fly_region(run, law, guidance.signal_parameters(), t, x, t_final, ctx, include)
            if end is None:
                break
            t, x_end = end
            event, x = guidance.switch(t, x_end)
            events.append(event)
            include = event.region_to != event.region_from or event.heading_jump != 0.0
    except RuntimeError as err:
        status.append(f"integrator failed at t={t:g}: {str(err).splitlines()[-1][:160]}")
    tt = np.concatenate(run.t)
    xx = np.concatenate(run.x, axis=1).T
    region = np.concatenate(run.region)
    plan = guidance.plan
    table = np.zeros((5, 3))
    if plan is not None and plan.needed:
        for law in plan.laws:
            table[law.region] = law.turn_rate
    turn = table[region]
    peak = float(np.max(np.linalg.norm(turn, axis=1)) * scenario.speed)
    a_max = scenario.vehicle.a_max
    exceeds = bool(peak > a_max * (1 + 1e-9))
    if plan is None:
        status.append("no detection before t_final")
    elif not plan.needed:
        status.append("no maneuver: the commanded path clears the avoidance zone")
    elif guidance.region != 4 and not status:
        status.append(f"incomplete: t_final={t_final:g} s came before the rejoin")
    if exceeds:
        status.append(f"a_max exceeded: peak a_lat {peak:.6g} m/s^2 > a_max {a_max:.6g} m/s^2")
    return Trajectory(
        scenario=scenario,
        maneuver=maneuver,
        t=tt,
        position=np.ascontiguousarray(xx[:, 0:3]),
        velocity=np.ascontiguousarray(xx[:, 3:6]),
        region=region,
        turn_rate=turn,
        events=tuple(events),
        plan=plan,
        r_sphere=scenario.r_sphere,
        radius_source=scenario.radius_source,
        a_lat_peak=peak,
        exceeds_a_max=exceeds,
        status="; ".join(status) or "ok",
        method=method,
        integrator_options=dict(options),
        guidance_rate=rate,
    )


# --------------------------------------------------------------------------- command line
def add_simulate_command(subparsers) -> None:
    """Register ``ccm-opt simulate`` on an ``argparse`` sub-parser collection.

    ``ccm-opt simulate --scenario thesis-1|thesis-2|FILE.toml [--maneuver curvature|sharp]
    [--plot out.png] [--csv out.csv] [--dt DT] [--t-final T] [--guidance-rate HZ]``
    """
    p = subparsers.add_parser(
        "simulate",
        help="replay the avoidance maneuver of a scenario and print its metrics",
        description="Replay the CCM avoidance maneuver with a casadi.integrator.",
    )
    p.add_argument("--scenario", required=True, help="thesis-1, thesis-2 or a TOML file")
    p.add_argument("--maneuver", choices=MANEUVERS, default="curvature")
    p.add_argument("--dt", type=float, default=0.01, help="output step [s]")
    p.add_argument("--t-final", type=float, default=None, help="end time [s]")
    p.add_argument("--guidance-rate", type=float, default=None, help="discrete loop [Hz]")
    p.add_argument("--plot", help="save the trajectory and time histories to this image")
    p.add_argument("--csv", help="save the samples to this CSV file")
    p.set_defaults(run=run_simulate, func=run_simulate)


def scenario_from_name(name: str) -> Scenario:
    """``thesis-1`` / ``thesis-2`` (Tables 1-2) or a TOML file path."""
    from .scenario import load_scenario, thesis_scenario

    if name in ("thesis-1", "thesis-2"):
        return thesis_scenario(int(name[-1]))
    return load_scenario(name)


def run_simulate(args) -> int:
    """Run ``ccm-opt simulate`` for parsed ``args``; print the metrics; return the exit code."""
    scenario = scenario_from_name(args.scenario)
    traj = simulate(
        scenario,
        args.maneuver,
        t_final=args.t_final,
        dt=args.dt,
        guidance_rate=args.guidance_rate,
    )
    print(f"scenario   {scenario.name or args.scenario} ({scenario.plane} plane)")
    print(f"maneuver   {traj.maneuver}, r_sphere {traj.r_sphere:g} m ({traj.radius_source})")
    print(f"status     {traj.status}")
    print(traj.events_dataframe().to_string(index=False))
    print(traj.metrics().to_series().to_string())
    if args.csv:
        traj.to_dataframe().to_csv(args.csv, index=False)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        from .plotting import plot_replay

        plot_replay(traj, args.plot)
    return 0
