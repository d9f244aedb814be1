"""The transcribed path as a :class:`~ccm_opt.FlightPath`: cruise, the optimal maneuver on
the exact cubics of the transcription (regions 1-3 split where the lateral acceleration changes
sign), cruise after the rejoin."""

from __future__ import annotations

import numpy as np

from ..models.hermite import interval_slope
from ..models.kinematics import path_curvature, turn_rate_vector
from ..sim.trajectory import FlightPath, Trajectory
from .margin import _planar_pad
from .transcription import path_samples, region_events

__all__: list[str] = []


def _flight_path(sol, ccm: Trajectory, frame, origin, speed, t_det, t_rej, a_max):
    """A FlightPath: the CCM replay's cruise before and after, the optimal path between."""
    dense = _dense_path(sol)
    xs, norm = dense[0][0], dense[1]["arc_rate"]
    # time along the path; the trapezoid's small error is removed by scaling it to the
    # transcription's own (Simpson) duration
    ds = np.diff(xs) * 0.5 * (norm[1:] + norm[:-1])
    t_loc = np.concatenate([[0.0], np.cumsum(ds)])
    t_loc *= sol.duration / t_loc[-1]
    before, after = ccm.t <= t_det, ccm.t >= t_rej
    shift = (t_det + t_loc[-1]) - t_rej
    cruise = (
        (ccm.t[before], ccm.position[before], ccm.velocity[before]),
        (ccm.t[after] + shift, ccm.position[after], ccm.velocity[after]),
    )
    return _assemble(sol, ccm.scenario, frame, origin, speed, t_det, a_max, t_loc, cruise, dense)


def _straight_flight_path(sol, scenario, frame, origin, speed, t_det, a_max, tail):
    """A FlightPath for a moving obstacle: straight cruise from the start to detection, the
    optimal path (its clock integrated accurately: the obstacle's position depends on it),
    straight cruise on the commanded line for ``tail`` seconds after the rejoin."""
    t_loc = _path_clock(sol, per_interval=20) / speed
    v = np.asarray(scenario.velocity, dtype=float)
    t0 = np.linspace(0.0, t_det, 50) if t_det > 0 else np.zeros(0)
    rejoin, t_rej = origin + sol.x[-1] * frame[0], t_det + t_loc[-1]
    t1 = np.linspace(0.0, tail, 200)
    cruise = (
        (t0, np.asarray(scenario.start) + np.outer(t0, v), np.tile(v, (t0.size, 1))),
        (t_rej + t1, rejoin + np.outer(t1, v), np.tile(v, (t1.size, 1))),
    )
    return _assemble(sol, scenario, frame, origin, speed, t_det, a_max, t_loc, cruise)


def _path_clock(sol, per_interval: int) -> np.ndarray:
    """Arc length [m] from detection at the samples of :func:`path_samples`: Gauss-Legendre
    (5 points) on each step of the exact cubic's arc rate, to rounding."""
    x, q, u = sol.x, sol.q, sol.u
    h = x[1] - x[0]
    nodes, weights = np.polynomial.legendre.leggauss(5)
    edges = np.linspace(0.0, h, per_interval + 1)
    a, b = edges[:-1, None], edges[1:, None]
    z = 0.5 * (a + b) + 0.5 * (b - a) * nodes  # (per_interval, 5)
    du = (u[:, 1:] - u[:, :-1])[:, :, None, None]
    slope = interval_slope(q[:, :-1, None, None], u[:, :-1, None, None], du, h, z)
    rate = np.sqrt(1.0 + np.sum(slope**2, axis=0))  # (n, per_interval, 5)
    steps = 0.5 * (b - a)[:, 0] * (rate @ weights)
    return np.concatenate([[0.0], np.cumsum(steps.ravel())])


def _dense_path(sol) -> tuple[tuple, dict]:
    """The samples of the transcribed path a FlightPath is made of (:func:`path_samples`, 20
    per interval) and their :data:`path_curvature` outputs."""
    samples = path_samples(sol, per_interval=20)
    return samples, path_curvature.named(_planar_pad(samples[2]), _planar_pad(samples[3]))


def _assemble(sol, scenario, frame, origin, speed, t_det, a_max, t_loc, cruise, dense=None):
    """The FlightPath of the optimal path (local clock ``t_loc``) between two cruises, each
    ``(t, position, velocity)``; ``dense`` is :func:`_dense_path` when already computed."""
    (xs, ys, qs, us), c = dense or _dense_path(sol)
    dims = ys.shape[0]
    pad = np.zeros((2 - dims, xs.size))
    curv, norm = c["curvature"].T, c["arc_rate"]  # local frame; |r'(x)|
    t_hat = np.vstack([np.ones_like(xs), qs, pad]) / norm
    pos = origin + (np.vstack([xs, ys, pad])).T @ frame
    vel = speed * t_hat.T @ frame
    acc = speed**2 * curv.T @ frame
    omega = turn_rate_vector(vel, acc, speed**2)
    # regions 1-3: where the acceleration towards the avoidance side changes sign, the
    # optimal path's analogue of the CCM's three arcs
    region = np.full(xs.size, 2)
    flips = np.flatnonzero(np.diff(np.sign(us[0])) != 0)
    if flips.size >= 2:
        region[: flips[0] + 1], region[flips[-1] + 1 :] = 1, 3
    (tb, pb, vb), (ta, pa, va) = cruise
    t = np.concatenate([tb, t_det + t_loc, ta])
    position = np.vstack([pb, pos, pa])
    velocity = np.vstack([vb, vel, va])
    regions = np.concatenate([np.zeros(tb.size, int), region, np.full(ta.size, 4)])
    turn = np.vstack([np.zeros((tb.size, 3)), omega, np.zeros((ta.size, 3))])
    events = region_events(t, regions)
    peak = float(np.max(np.linalg.norm(acc, axis=1)))
    return FlightPath(
        scenario=scenario,
        t=t,
        position=position,
        velocity=velocity,
        region=regions,
        turn_rate=turn,
        events=tuple(events),
        clearance_radius=scenario.obstacle.radius,
        a_lat_peak=peak,
        exceeds_a_max=bool(peak > a_max * (1 + 1e-6)),
        status="ok",
    )
