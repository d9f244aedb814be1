"""The optimal avoidance trajectory: the yardstick for the CCM maneuver (beyond the thesis).

For the vehicle and obstacle of a :class:`~ccm_opt.Scenario`, :func:`optimal_avoidance`
finds the path of least energy (Eq. 6.8, ``integral of a_lat**2 dt``) that leaves the commanded
line at the CCM's detection point and returns to it, with the commanded direction, where the
CCM maneuver rejoins it, keeping ``|a_lat| <= a_max`` and clear of the *physical* obstacle (not
of the avoidance sphere). It is a direct transcription in the along-track coordinate
(:mod:`~ccm_opt.ocp.transcription`), solved by Ipopt, warm-started from the CCM replay. The
result holds a :class:`~ccm_opt.FlightPath`, so the simulator's metrics and plots apply; its
three regions are the three arcs of the CCM's analogue: the lateral acceleration's sign.

:func:`compare_with_optimal` puts CCM with the thesis's radius, CCM with the energy-optimal
radius and the optimal trajectory side by side.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
import pandas as pd

from .._validation import check_choice, real_number, whole_number
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..models.kinematics import path_curvature
from ..sim.guidance.base import Event
from ..sim.replay import simulate
from ..sim.scenario import Scenario, resolve_radius
from ..sim.trajectory import FlightPath, Trajectory
from .transcription import path_samples, solve_local

__all__ = ["OptimalAvoidance", "compare_with_optimal", "optimal_avoidance"]

SPACES = ("plane", "3d")
WARM_STARTS = ("ccm", "cold")


@dataclass(frozen=True, eq=False)
class OptimalAvoidance:
    """The optimal avoidance trajectory and how it was found.

    Attributes
    ----------
    trajectory : FlightPath or None
        The flight (cruise, the optimal maneuver in regions 1-3 split where the lateral
        acceleration changes sign, cruise after the rejoin), its clearance measured against the
        physical obstacle; None when Ipopt found no path.
    feasible : bool
        Whether Ipopt converged to a path meeting every constraint.
    status : str
        Ipopt's return status.
    energy : float
        ``integral of a_lat**2 dt`` over the maneuver [m^2/s^3] (Eq. 6.8).
    duration, path_length : float
        Maneuver time [s] and length [m].
    peak_a_lat : float
        Largest lateral acceleration [m/s^2].
    min_clearance : float
        Smallest distance to the obstacle center along the transcribed path, sampled densely
        between the collocation points [m].
    resimulated_clearance : float
        The same along the path re-flown by a ``casadi.integrator`` under the optimal control
        (the lateral acceleration as a function of the along-track position) [m].
    rejoin_error : float
        Distance of the re-flown end point from the rejoin point [m].
    rejoin_heading_error : float
        Angle between the re-flown end velocity and the commanded direction [rad].
    ccm : Trajectory
        The CCM replay that fixed the detection and rejoin points and the warm start.
    n_intervals : int
        Mesh intervals.
    warm_start : str
        ``"ccm"`` or ``"cold"``.
    iterations : int
        Ipopt iterations.
    solve_time : float
        Wall time of the Ipopt call [s].
    stats : dict
        Ipopt's statistics (scalars).
    multipliers : dict of ndarray
        Multipliers of the dynamics, the a_lat limit (nodes and midpoints), the clearance
        samples and the duration bound.
    """

    trajectory: FlightPath | None
    feasible: bool
    status: str
    energy: float
    duration: float
    path_length: float
    peak_a_lat: float
    min_clearance: float
    resimulated_clearance: float
    rejoin_error: float
    rejoin_heading_error: float
    ccm: Trajectory = field(repr=False)
    n_intervals: int
    warm_start: str
    iterations: int
    solve_time: float
    stats: dict = field(repr=False)
    multipliers: dict = field(repr=False)

    def to_series(self) -> pd.Series:
        """The scalar results as a labeled Series."""
        keys = ["feasible", "status", "energy", "duration", "path_length", "peak_a_lat",
                "min_clearance", "resimulated_clearance", "rejoin_error",
                "rejoin_heading_error", "n_intervals", "warm_start", "iterations",
                "solve_time"]  # fmt: skip
        return pd.Series({k: getattr(self, k) for k in keys}, name="optimal")


def _frame(plan) -> np.ndarray:
    """Rows: commanded direction, avoidance direction, plane normal (the CCM plan's frame)."""
    return np.vstack([plan.tangent, plan.avoid_direction, plan.normal])


def _ccm_guess(ccm: Trajectory, frame, origin, x_nodes, dims):
    """The CCM path between detection and rejoin, in the local frame, at the mesh nodes."""
    inside = (ccm.region >= 1) & (ccm.region <= 3)
    loc = (ccm.position[inside] - origin) @ frame.T
    vel = ccm.velocity[inside] @ frame.T
    x, keep = np.unique(loc[:, 0], return_index=True)
    y = np.vstack([np.interp(x_nodes, x, loc[keep, 1 + i]) for i in range(dims)])
    q = np.vstack([np.interp(x_nodes, x, vel[keep, 1 + i] / vel[keep, 0]) for i in range(dims)])
    u = np.gradient(q, x_nodes, axis=1)
    return y, q, u


def _cold_guess(obstacle, r_obs, x_nodes, dims):
    """A smooth bump clearing the obstacle on the avoidance side, knowing nothing of CCM."""
    length = x_nodes[-1]
    height = r_obs - min(obstacle[1], 0.0) + 0.1 * r_obs
    shape = np.sin(np.pi * x_nodes / length) ** 2
    slope = np.pi / length * np.sin(2 * np.pi * x_nodes / length)
    curve = 2 * (np.pi / length) ** 2 * np.cos(2 * np.pi * x_nodes / length)
    y, q, u = (np.zeros((dims, x_nodes.size)) for _ in range(3))
    y[0], q[0], u[0] = height * shape, height * slope, height * curve
    return y, q, u


def _planar_pad(a) -> np.ndarray:
    """(dims, m) cross-track values as (m, 2): a planar path's second component is 0."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    return np.vstack([a, np.zeros((2 - a.shape[0], a.shape[1]))]).T


def _max_curvature(q, u) -> float:
    """Largest curvature of a path with slopes ``q`` and ``y'' = u`` (both (dims, m)) [1/m]."""
    squared = path_curvature.named(_planar_pad(q), _planar_pad(u))["curvature_squared"]
    return float(np.sqrt(np.max(np.maximum(squared, 0.0))))


def _sag(spacing, q, kappa) -> float:
    """Largest dip below two clearance samples ``spacing`` apart along the track of a path of
    curvature <= ``kappa``: ``ds**2 kappa / 8`` with the arc length ds between samples (the
    distance to the center has second derivative >= -kappa along the arc)."""
    ds = spacing * math.sqrt(1 + float(np.max(np.sum(np.asarray(q) ** 2, axis=0))))
    return ds**2 * kappa / 8


def _resimulate(sol, frame, origin, speed, center, t0):
    """Re-fly the optimal control with CVODES: the point mass of Eqs. 3.2-3.3 under the
    lateral acceleration that the transcribed path prescribes at each along-track position."""
    x_nodes, dims = sol["x"], sol["u"].shape[0]
    u_of_x = ca.interpolant("u", "linear", [x_nodes], sol["u"].ravel(order="F").tolist())
    state = ca.MX.sym("s", 6)
    pos, vel = state[:3], state[3:]
    f = ca.DM(frame)
    loc_v = f @ vel
    xl = ca.dot(f[0, :].T, pos - ca.DM(origin))
    ddy = ca.vertcat(0, u_of_x(ca.fmin(ca.fmax(xl, 0), x_nodes[-1])), *([0] * (2 - dims)))
    slope = loc_v[1:3] / loc_v[0]  # y'(x) from the current velocity
    curv = path_curvature.named(slope, ddy[1:3])["curvature"]
    acc = f.T @ (speed**2 * curv)
    grid = np.linspace(0.0, sol["duration"], 4001)  # dense: the clearance between samples
    ode = {"x": state, "ode": ca.vertcat(vel, acc)}
    opts = {"abstol": 1e-11, "reltol": 1e-11}
    integ = ca.integrator("resim", "cvodes", ode, 0.0, grid[1:], opts)
    v0 = speed * frame[0]
    out = np.asarray(integ(x0=np.concatenate([origin, v0]))["xf"]).T
    path = np.vstack([origin, out[:, :3]])
    clearance = float(np.min(np.linalg.norm(path - center, axis=1)))
    end, v_end = out[-1, :3], out[-1, 3:]
    target = origin + x_nodes[-1] * frame[0]
    cosang = np.clip(v_end @ frame[0] / np.linalg.norm(v_end), -1.0, 1.0)
    return clearance, float(np.linalg.norm(end - target)), float(np.arccos(cosang))


def _flight_path(sol, ccm: Trajectory, frame, origin, speed, t_det, t_rej, a_max):
    """A FlightPath: the CCM replay's cruise before and after, the optimal path between."""
    xs, ys, qs, us = path_samples(sol, per_interval=20)
    dims = ys.shape[0]
    pad = np.zeros((2 - dims, xs.size))
    c = path_curvature.named(_planar_pad(qs), _planar_pad(us))
    curv, norm = c["curvature"].T, c["arc_rate"]  # local frame; |r'(x)|
    t_hat = np.vstack([np.ones_like(xs), qs, pad]) / norm
    # time along the path; the trapezoid's small error is removed by scaling it to the
    # transcription's own (Simpson) duration
    ds = np.diff(xs) * 0.5 * (norm[1:] + norm[:-1])
    t_loc = np.concatenate([[0.0], np.cumsum(ds)])
    t_loc *= sol["duration"] / t_loc[-1]
    pos = origin + (np.vstack([xs, ys, pad])).T @ frame
    vel = speed * t_hat.T @ frame
    acc = speed**2 * curv.T @ frame
    omega = np.cross(vel, acc) / speed**2
    # regions 1-3: where the acceleration towards the avoidance side changes sign, the
    # optimal path's analogue of the CCM's three arcs
    region = np.full(xs.size, 2)
    flips = np.flatnonzero(np.diff(np.sign(us[0])) != 0)
    if flips.size >= 2:
        region[: flips[0] + 1], region[flips[-1] + 1 :] = 1, 3
    before, after = ccm.t <= t_det, ccm.t >= t_rej
    shift = (t_det + t_loc[-1]) - t_rej
    t = np.concatenate([ccm.t[before], t_det + t_loc, ccm.t[after] + shift])
    position = np.vstack([ccm.position[before], pos, ccm.position[after]])
    velocity = np.vstack([ccm.velocity[before], vel, ccm.velocity[after]])
    regions = np.concatenate([np.zeros(before.sum(), int), region, np.full(after.sum(), 4)])
    turn = np.vstack([np.zeros((before.sum(), 3)), omega, np.zeros((after.sum(), 3))])
    names = {1: "detection", 2: "inflection", 3: "inflection", 4: "commanded line regained"}
    events, prev = [], 0
    for k in np.flatnonzero(np.diff(regions) != 0):
        nxt = int(regions[k + 1])
        events.append(Event(float(t[k + 1]), names.get(nxt, "region"), prev, nxt))
        prev = nxt
    peak = float(np.max(np.linalg.norm(acc, axis=1)))
    return FlightPath(
        scenario=ccm.scenario, t=t, position=position, velocity=velocity, region=regions,
        turn_rate=turn, events=tuple(events), clearance_radius=ccm.scenario.obstacle.radius,
        a_lat_peak=peak, exceeds_a_max=bool(peak > a_max * (1 + 1e-6)), status="ok",
    )  # fmt: skip


def optimal_avoidance(
    scenario: Scenario,
    n_intervals: int = 40,
    warm_start: str = "ccm",
    space: str = "plane",
    max_duration: float | None = None,
    clearance_samples: int = 8,
    ccm: Trajectory | None = None,
    **ipopt_options,
) -> OptimalAvoidance:
    """Least-energy avoidance path for a scenario's vehicle and obstacle (beyond the thesis).

    Parameters
    ----------
    scenario : Scenario
        The encounter; its vehicle's ``a_max`` bounds the lateral acceleration (an unlimited
        vehicle leaves it unbounded).
    n_intervals : int, default 40
        Mesh intervals along the track. Doubling it changes the energy by far less than 0.5 %.
    warm_start : {"ccm", "cold"}, default "ccm"
        Initial guess: the CCM replay's path, or a smooth bump that knows only the obstacle.
    space : {"plane", "3d"}, default "plane"
        Search in the CCM's plane of maneuver, or in 3D (both cross-track directions free).
    max_duration : float, optional
        Upper bound on the maneuver time [s] (the time is otherwise free).
    clearance_samples : int, default 8
        Points per interval where the clearance is imposed.
    ccm : Trajectory, optional
        A CCM replay of ``scenario`` to start from (default: ``simulate(scenario)``).
    **ipopt_options
        Passed to Ipopt.

    Returns
    -------
    OptimalAvoidance
        The trajectory, energy, clearance checks, Ipopt's statistics and multipliers.

    Raises
    ------
    InvalidParameterError
        For a bad argument, or a scenario whose CCM replay has no complete maneuver (no
        obstacle on the way: nothing to avoid).

    Notes
    -----
    The start and end points, both on the commanded line, are those of the CCM replay:
    detection at distance dd, rejoin where the CCM's third arc ends (2 d along the track).
    The clearance is imposed against the obstacle radius plus the largest dip the path can
    make between two samples, ``ds**2 kappa / 8`` for curvature kappa (sized on the guess,
    checked on the solution and solved again if it was too small; typically under 1 mm), so
    the continuous path clears the obstacle too, which the re-simulation checks.

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.ocp.driver import optimal_avoidance
    >>> best = optimal_avoidance(thesis.scenario(1))
    >>> best.feasible, best.energy < best.ccm.metrics().energy
    (True, True)
    """
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    whole_number("n_intervals", n_intervals, minimum=4)
    whole_number("clearance_samples", clearance_samples, minimum=1)
    check_choice("warm_start", warm_start, WARM_STARTS)
    check_choice("space", space, SPACES)
    real_number("max_duration", max_duration, positive=True, allow_none=True)
    scenario = resolve_radius(scenario)
    ccm = simulate(scenario) if ccm is None else ccm
    t_det, t_rej = ccm.event_time(1), ccm.event_time(4)
    if ccm.plan is None or not ccm.plan.needed or not math.isfinite(t_rej):
        raise InvalidParameterError(
            "scenario", scenario.name or scenario, "its CCM replay has no complete maneuver"
        )
    frame, origin = _frame(ccm.plan), np.asarray(ccm.plan.detection_point, dtype=float)
    end = ccm.position[np.searchsorted(ccm.t, t_rej)]
    length = float((end - origin) @ frame[0])
    center = np.asarray(scenario.obstacle.center, dtype=float)
    obstacle = frame @ (center - origin)
    speed, r_obs = scenario.speed, scenario.obstacle.radius
    a_max = scenario.vehicle.a_max
    dims = 1 if space == "plane" else 2
    x_nodes = np.linspace(0.0, length, n_intervals + 1)
    if warm_start == "ccm":
        guess = _ccm_guess(ccm, frame, origin, x_nodes, dims)
    else:
        guess = _cold_guess(obstacle, r_obs, x_nodes, dims)
    spacing = length / n_intervals / clearance_samples
    kappa = 2 * _max_curvature(guess[1], guess[2])
    if math.isfinite(a_max):
        kappa = min(kappa, a_max / speed**2)
    margin, solve_time, iterations = _sag(spacing, guess[1], kappa), 0.0, 0
    for _ in range(3):  # the margin is sized on the guess, then checked on the solution
        t0 = time.perf_counter()
        sol = solve_local(speed, a_max, obstacle, r_obs + margin, length, dims, guess,
                          n_intervals, clearance_samples, max_duration or math.inf,
                          ipopt_options)  # fmt: skip
        solve_time += time.perf_counter() - t0
        iterations += sol["iterations"]
        if not sol["success"]:
            break
        _, _, qs, us = path_samples(sol, per_interval=8)
        need = _sag(spacing, qs, _max_curvature(qs, us))
        if need <= margin:
            break
        margin, guess = 1.25 * need, (sol["y"], sol["q"], sol["u"])
    multipliers = {k[4:]: v for k, v in sol.items() if k.startswith("lam_")}
    common = dict(ccm=ccm, n_intervals=n_intervals, warm_start=warm_start,
                  iterations=iterations, solve_time=solve_time, stats=sol["stats"],
                  multipliers=multipliers, status=sol["status"])  # fmt: skip
    if not sol["success"]:
        nan = math.nan
        return OptimalAvoidance(trajectory=None, feasible=False, energy=nan, duration=nan,
                                path_length=nan, peak_a_lat=nan, min_clearance=nan,
                                resimulated_clearance=nan, rejoin_error=nan,
                                rejoin_heading_error=nan, **common)  # fmt: skip
    traj = _flight_path(sol, ccm, frame, origin, speed, t_det, t_rej, a_max)
    inside = (traj.region >= 1) & (traj.region <= 3)
    clearance = float(np.min(np.linalg.norm(traj.position[inside] - center, axis=1)))
    resim = _resimulate(sol, frame, origin, speed, center, t_det)
    return OptimalAvoidance(
        trajectory=traj, feasible=True, energy=sol["energy"], duration=sol["duration"],
        path_length=speed * sol["duration"], peak_a_lat=traj.a_lat_peak,
        min_clearance=clearance, resimulated_clearance=resim[0], rejoin_error=resim[1],
        rejoin_heading_error=resim[2], **common,
    )  # fmt: skip


def compare_with_optimal(scenario: Scenario, **options) -> pd.DataFrame:
    """CCM with the thesis's radius, CCM with the energy-optimal radius, and the optimum.

    Parameters
    ----------
    scenario : Scenario
        The encounter; its vehicle's limits size both CCM radii with
        :func:`ccm_opt.optimize_radius` (objectives ``"thesis"`` and ``"energy"``).
    **options
        Passed to :func:`optimal_avoidance`.

    Returns
    -------
    pandas.DataFrame
        Rows ``ccm_thesis``, ``ccm_energy``, ``optimal``; columns ``r_sphere`` [m],
        ``energy`` [m^2/s^3], ``energy_ratio`` (energy over the optimum's), ``peak_a_lat_g``
        [g], ``min_clearance`` [m], ``duration`` [s], ``path_length`` [m] and ``note`` (how
        the radius was chosen, Ipopt's status, or why a variant could not be flown: an
        energy-optimal radius on the obstacle bound is the obstacle's own surface).

    Raises
    ------
    InvalidParameterError
        As :func:`optimal_avoidance`, and when the vehicle's limits leave no CCM radius.

    Examples
    --------
    >>> from ccm_opt import Obstacle, Scenario, Vehicle
    >>> from ccm_opt.ocp.driver import compare_with_optimal
    >>> import ccm_opt
    >>> s = Scenario([0, 0, 0], [75, 0, 0], Obstacle([1100, 0, 0], 50.0), 157.0, 300.0,
    ...              vehicle=Vehicle(a_max=5 * ccm_opt.G0))
    >>> table = compare_with_optimal(s)
    >>> bool(table.loc["optimal", "energy"] <= table["energy"].min())
    True
    """
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    if not math.isfinite(scenario.vehicle.a_max):
        raise InvalidParameterError("vehicle.a_max", scenario.vehicle.a_max,
                                    "sizing the CCM radii needs a finite limit")  # fmt: skip
    if scenario.obstacle.radius <= 0:
        raise InvalidParameterError("obstacle.radius", scenario.obstacle.radius,
                                    "sizing the CCM radii needs a radius > 0")  # fmt: skip
    rows, flights = {}, {}
    for label, objective in (("ccm_thesis", "thesis"), ("ccm_energy", "energy")):
        try:
            flights[label] = simulate(scenario.replace(r_sphere="optimal", objective=objective))
        except InvalidParameterError as err:  # e.g. the radius is the obstacle's own surface
            rows[label] = {"note": f"not flown: {err}"}
    if not flights:
        raise InvalidParameterError("scenario", scenario.name or scenario,
                                    "the vehicle's limits leave no CCM radius to fly")  # fmt: skip
    best = optimal_avoidance(scenario, ccm=next(iter(flights.values())), **options)
    for label, traj in flights.items():
        m = traj.metrics()
        rows[label] = {"r_sphere": traj.r_sphere, "energy": m.energy,
                       "peak_a_lat_g": m.peak_a_lat_max / G0, "min_clearance": m.min_distance,
                       "duration": m.maneuver_duration, "path_length": m.path_length,
                       "note": traj.radius_source}  # fmt: skip
    rows["optimal"] = {"r_sphere": math.nan, "energy": best.energy,
                       "peak_a_lat_g": best.peak_a_lat / G0, "min_clearance": best.min_clearance,
                       "duration": best.duration, "path_length": best.path_length,
                       "note": best.status}  # fmt: skip
    order = ["ccm_thesis", "ccm_energy", "optimal"]
    table = pd.DataFrame([rows[k] for k in order], index=order)
    table.insert(2, "energy_ratio", table["energy"] / best.energy)
    return table
