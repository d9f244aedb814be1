"""The planning margin that makes a vehicle with dynamics keep the avoidance sphere (shooting).

A vehicle that answers the command late flies the three arcs inside the sphere it plans. To
first order the loss is ``V lead sin(chi1)`` (:data:`~ccm_opt.models.lag.lag_clearance_loss`),
and a law that anticipates (``ReactiveGuidance(..., anticipate=True)``) removes that first
order, which leaves a cut of order ``lead**2``: centimetres on Table 1. No closed form
removes every order for every model, so :func:`keep_sphere` closes the gap by shooting on what
is flown: the law plans on a sphere ``margin`` metres wider (``ReactiveGuidance(...,
margin=...)``), the replay measures the least distance the vehicle actually keeps, and a
secant iteration on the margin drives that distance onto ``r_sphere``.

The replay still judges the flight against ``r_sphere``: the margin only moves the plan. When
no margin the vehicle can fly (the widened sphere must leave the three arcs a detection
distance beyond it, and their accelerations within ``a_max`` and what the model can fly)
keeps the sphere, the result says so, with the shortfall at the widest admissible plan. A
replay that does not fly past its closest approach (the integrator failed, the replay
stalled, or ``t_final`` came first) measures no least distance: the result then carries that
replay's status, with no margin claimed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._validation import real_number, whole_number
from ..errors import InvalidParameterError
from .guidance.base import Region
from .guidance.planar import ReactiveGuidance
from .obstacles import is_moving
from .replay import default_t_final, simulate
from .trajectory import Trajectory

__all__ = ["KEEPING_STATUSES", "UNFINISHED", "SphereKeeping", "flown_min_distance", "keep_sphere"]

UNFINISHED = ("Integrator_Failed", "Guidance_Stalled", "Simulation_Incomplete")
"""The replay statuses (:data:`~ccm_opt.sim.trajectory.STATUSES`) of a flight that stopped
before it showed its closest approach, so that its least distance is no measurement."""

KEEPING_STATUSES = ("ok", "Cannot_Keep_Sphere", "Not_Converged", *UNFINISHED)
"""What :func:`keep_sphere` reports: the sphere kept to ``rtol``; no admissible margin keeps
it (``shortfall`` says by how much); the iteration ran out of steps; or a code of
:data:`UNFINISHED`, the replay of the margin tried last stopped before its closest approach
(``detail`` says why; the least distance and the shortfall are NaN)."""

_GIVE_UP = 1e-4  # of r_sphere: the margins of no use are bracketed this closely
_SAMPLES_PER_RADIUS = 500  # output samples per r_sphere / V of flight, for the flown distance


@dataclass(frozen=True)
class SphereKeeping:
    """The least planning margin with which a vehicle keeps the sphere, and the flight.

    Attributes
    ----------
    margin : float
        The planning margin [m] (0 when the vehicle keeps the sphere as planned; for a status
        of :data:`UNFINISHED`, the margin whose replay stopped).
    plan_radius : float
        ``r_sphere + margin`` [m], the sphere the law plans on.
    r_sphere : float
        The sphere kept [m].
    min_distance : float
        The least distance to the obstacle's centre the flight keeps [m]
        (:func:`flown_min_distance`); NaN when the replay stopped before its closest approach.
    shortfall : float
        ``max(0, r_sphere - min_distance)`` [m]: 0 when kept (to ``rtol``); NaN with
        ``min_distance``.
    status : str
        One of :data:`KEEPING_STATUSES`.
    iterations : int
        Replays flown.
    trajectory : Trajectory
        The replay with ``margin`` (the widest admissible one when the sphere cannot be kept).
    detail : str
        Why the status is not ``"ok"`` ('' when it is).
    """

    margin: float
    plan_radius: float
    r_sphere: float
    min_distance: float
    shortfall: float
    status: str
    iterations: int
    trajectory: Trajectory
    detail: str = ""

    @property
    def kept(self) -> bool:
        """Whether the sphere is kept (``status == "ok"``)."""
        return self.status == "ok"

    def to_dict(self) -> dict:
        """The numbers, the status and its detail (not the trajectory)."""
        return {
            k: getattr(self, k)
            for k in (
                "margin",
                "plan_radius",
                "r_sphere",
                "min_distance",
                "shortfall",
                "status",
                "iterations",
                "detail",
            )
        }

    def __repr__(self) -> str:
        return (
            f"SphereKeeping(margin={self.margin:.6g} m, min_distance="
            f"{self.min_distance:.9g} m, shortfall={self.shortfall:.3g} m, "
            f"status={self.status!r})"
        )


def flown_min_distance(trajectory: Trajectory) -> float:
    """The least distance from the flown path to the obstacle's centre, between samples too.

    Parameters
    ----------
    trajectory : Trajectory
        A replay of a single-obstacle scenario.

    Returns
    -------
    float
        ``min_t |p(t) - c(t)|`` [m]: the least sampled distance refined by the parabola through
        it and its two neighbours.

    Raises
    ------
    InvalidParameterError
        For a trajectory of a field (several obstacles).

    Notes
    -----
    The distance is smooth at its minimum (the vehicle's velocity is continuous), so with
    samples ``d_{k-1}, d_k, d_{k+1}`` a step ``dt`` apart the parabola's vertex
    ``d_k - (d_{k+1} - d_{k-1})**2 / (8 (d_{k+1} - 2 d_k + d_{k-1}))`` is the minimum to
    ``O(dt**3)``, where the least sample alone is within ``O(dt**2)``. At the output step
    :func:`keep_sphere` uses (``r_sphere / (500 V)``) the refined value agrees with a ten
    times finer replay to about 1e-10 of the radius (test).

    Examples
    --------
    >>> from ccm_opt import simulate, thesis
    >>> from ccm_opt.sim.keeping import flown_min_distance
    >>> round(flown_min_distance(simulate(thesis.scenario(1), dt=0.005)), 6)  # r_sphere 50
    50.0
    """
    if trajectory.scenario.obstacle is None:
        raise InvalidParameterError("trajectory", "a field", "must be of a single obstacle")
    d = trajectory.obstacle_distances[:, 0]
    k = int(np.argmin(d))
    if 0 < k < len(d) - 1 and np.isclose(
        trajectory.t[k + 1] - trajectory.t[k], trajectory.t[k] - trajectory.t[k - 1]
    ):
        lo, mid, hi = d[k - 1], d[k], d[k + 1]
        bend = hi - 2 * mid + lo
        if bend > 0:
            return float(mid - (hi - lo) ** 2 / (8 * bend))
    return float(d[k])


def _unfinished(trajectory: Trajectory) -> str | None:
    """The code of :data:`UNFINISHED` that says why a replay shows no closest approach, or None.

    Parameters
    ----------
    trajectory : Trajectory
        A replay of :func:`keep_sphere`'s (a single static obstacle).

    Returns
    -------
    str or None
        ``"Integrator_Failed"``, ``"Guidance_Stalled"`` or ``"Simulation_Incomplete"``; None
        for a flight whose least distance is a measurement.

    Notes
    -----
    The replay's own status says when the integrator failed or the replay stalled (they
    outrank every verdict). ``Simulation_Incomplete`` ranks below ``Sphere_Violated``, so the
    flight itself is read. Flown to the replay's default horizon
    (:func:`~ccm_opt.sim.replay.default_t_final`, ``2 t_cpa + 2 dd / V``: twice the time to
    the planned path's closest approach, and a cruise beyond) it has passed the obstacle,
    and its least distance is what it shows, also for a vehicle still turning there (one that
    cannot turn in time, or not in the maneuver's plane at all). Stopped earlier by a shorter
    ``t_final``, it has not flown its closest approach while its distance still shrinks at
    the end (the least sample is the last, or the last step closes), nor while the law is
    still in region 1 or 2, turning around the obstacle, where a lagging vehicle's distance
    dips again where the arcs join.
    """
    if trajectory.status in ("Integrator_Failed", "Guidance_Stalled"):
        return trajectory.status
    if trajectory.t[-1] >= default_t_final(trajectory.scenario) * (1 - 1e-12):
        return None
    d = trajectory.obstacle_distances[:, 0]
    closing = len(d) < 2 or int(np.argmin(d)) == len(d) - 1 or bool(d[-1] < d[-2])
    turning = int(trajectory.region[-1]) < Region.REGION3
    return "Simulation_Incomplete" if closing or turning else None


def keep_sphere(
    scenario,
    maneuver: str = "curvature",
    anticipate: bool = True,
    dynamics=None,
    transition: str = "heading",
    rtol: float = 1e-7,
    max_iter: int = 20,
    **simulate_options,
) -> SphereKeeping:
    """The least planning margin with which the scenario's vehicle keeps ``r_sphere`` (shooting).

    Parameters
    ----------
    scenario : Scenario
        A single static obstacle, its radius resolved; its ``vehicle.dynamics`` is the model
        flown (any of :mod:`~ccm_opt.sim.dynamic_models`, or the ideal point mass).
    maneuver : {"curvature", "sharp"}, default "curvature"
        The variant, as in :class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance`.
    anticipate : bool, default True
        Fly the anticipating law (a lead early, module notes), which leaves a second-order cut
        for the margin to close; False closes the thesis's law's first-order one.
    dynamics : VehicleDynamics, optional
        The vehicle model flown; default the scenario's ``vehicle.dynamics``.
    transition : {"heading", "distance"}, default "heading"
        How region 3 ends, as in :class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance`.
    rtol : float, default 1e-7
        The flown least distance is brought within ``rtol r_sphere`` of ``r_sphere`` (above it
        by at most that, below it by at most that), in (0, 1e-3].
    max_iter : int, default 20
        Most replays flown, >= 2.
    **simulate_options
        Passed to :func:`~ccm_opt.sim.replay.simulate` (``t_final``, ``abstol``, ...); ``dt``
        defaults to ``r_sphere / (500 V)``, fine enough for :func:`flown_min_distance`.

    Returns
    -------
    SphereKeeping
        The margin, the distance kept, the shortfall and the status; the replay flown. A
        replay that stops before its closest approach ends the search with its status (a
        code of :data:`UNFINISHED`, ``kept`` False): a result, not an exception.

    Raises
    ------
    InvalidParameterError
        For a field, a moving obstacle, an unresolved radius, a ``rtol`` outside (0, 1e-3], a
        ``max_iter`` below 2, or a ``guidance`` option (the law is this function's).

    Notes
    -----
    Let ``d(m)`` be the least distance the vehicle keeps when the law plans on
    ``r_sphere + m``. Widening the plan moves the whole maneuver outwards by about as much,
    so ``d'(m) = 1 + O(lead / T)`` (``T`` the maneuver's time scale): the secant iteration
    ``m_{k+1} = m_k - (d(m_k) - R) (m_k - m_{k-1}) / (d(m_k) - d(m_{k-1}))``, started from
    ``m_0 = 0`` and ``m_1 = R - d(0)``, converges superlinearly, in two or three replays
    after the first on Table 1 with a lag. The root is kept bracketed once it is: a step out
    of the bracket is replaced by bisection.

    A margin is admissible while the widened sphere leaves the three arcs (Eq. 4.8 needs the
    detection distance, in the plane, beyond the radius) and their planned accelerations
    within the vehicle's ``a_max`` and within what its model can fly, its
    ``lateral_acceleration_max`` where it has one (a bank-to-turn vehicle's ``g sqrt(n_max**2
    - 1)``: 4.90 g for ``load_factor_max = 5``, below the tables' 5 g). A margin that is not
    is bisected back towards the widest admissible one; when even that leaves ``d < R (1 -
    rtol)`` the status is ``Cannot_Keep_Sphere`` with ``shortfall = R - d`` there, and the
    detail compares the accelerations planned with those flown (a bank-to-turn vehicle in
    the vertical plane flies none).

    Examples
    --------
    >>> from ccm_opt import Scenario, Vehicle, thesis
    >>> from ccm_opt.sim.dynamic_models import FirstOrderLag
    >>> from ccm_opt.sim.keeping import keep_sphere
    >>> s = thesis.scenario(1, vehicle=Vehicle(dynamics=FirstOrderLag(0.05)))
    >>> k = keep_sphere(s)
    >>> k.status, round(k.margin, 4), abs(k.min_distance - s.r_sphere) < 1e-7 * s.r_sphere
    ('ok', 0.0829, True)
    """
    scenario.single_obstacle("keep_sphere")
    if is_moving(scenario.obstacle):
        raise InvalidParameterError(
            "scenario.obstacle", scenario.obstacle, "must be static: the margin is planned at rest"
        )
    if not isinstance(scenario.r_sphere, float):
        raise InvalidParameterError(
            "scenario.r_sphere", scenario.r_sphere, "must be resolved (resolve_radius)"
        )
    rtol = real_number("rtol", rtol, positive=True, below=1e-3 * (1 + 1e-12))
    max_iter = whole_number("max_iter", max_iter)
    if max_iter < 2:
        raise InvalidParameterError("max_iter", max_iter, "must be at least 2")
    if "guidance" in simulate_options:
        raise InvalidParameterError(
            "guidance", simulate_options["guidance"], "is keep_sphere's own (with the margin)"
        )
    radius = scenario.r_sphere
    simulate_options.setdefault("dt", radius / (_SAMPLES_PER_RADIUS * scenario.speed))
    model = scenario.vehicle.dynamics if dynamics is None else dynamics
    # what the model can fly bounds the plan too: a bank-to-turn vehicle g sqrt(n_max**2 - 1)
    a_max = min(scenario.vehicle.a_max, model.lateral_acceleration_max)
    flights: dict[float, tuple[float, Trajectory, bool]] = {}
    stopped: list[float] = []  # the margin whose replay stopped before its closest approach

    def fly(margin: float) -> tuple[float, Trajectory, bool]:
        """``d(margin)``, the replay, and whether the margin is admissible (NaN, and not
        admissible, for a replay that stopped before its closest approach)."""
        if margin not in flights:
            law = ReactiveGuidance(scenario, maneuver, dynamics, transition, anticipate, margin)
            traj = simulate(scenario, maneuver, guidance=law, **simulate_options)
            plan = law.plan
            arcs = (
                plan is None
                or not plan.needed
                or bool(
                    plan.r_effective < plan.dd_effective
                    and math.isfinite(plan.r2 if maneuver == "curvature" else plan.ell)
                    and np.nanmax(plan.a_lat) <= a_max * (1 + 1e-9)
                )
            )
            if _unfinished(traj):
                stopped.append(margin)
                flights[margin] = (math.nan, traj, False)
            else:
                flights[margin] = (flown_min_distance(traj), traj, arcs)
        return flights[margin]

    def result(margin: float, status: str) -> SphereKeeping:
        d, traj, _ = flights[margin]
        detail = ""
        if status in UNFINISHED:
            detail = (
                f"the replay planned {margin:.6g} m beyond r_sphere stopped before its "
                f"closest approach ({traj.status}: {traj.detail})"
            )
        elif status == "Cannot_Keep_Sphere":
            plan = traj.plan
            asked = math.nan if plan is None or not plan.needed else float(np.nanmax(plan.a_lat))
            detail = (
                f"no admissible margin keeps r_sphere {radius:g} m: {d:.9g} m kept at "
                f"the widest, {margin:.6g} m, whose plan asks up to {asked:.4g} m/s^2 "
                f"(limit {a_max:.4g} m/s^2) where the vehicle flew up to "
                f"{traj.a_lat_peak:.4g} m/s^2"
            )
        elif status == "Not_Converged":
            detail = f"{len(flights)} replays (max_iter) without reaching rtol={rtol:g}"
        short = radius - d
        return SphereKeeping(
            margin=margin,
            plan_radius=radius + margin,
            r_sphere=radius,
            min_distance=d,
            shortfall=short if math.isnan(short) else max(0.0, short),
            status=status,
            iterations=len(flights),
            trajectory=traj,
            detail=detail,
        )

    def stop(margin: float) -> SphereKeeping:
        return result(margin, _unfinished(flights[margin][1]))

    d0, _, arcs0 = fly(0.0)
    if stopped:
        return stop(0.0)
    if d0 >= radius * (1 - rtol):
        return result(0.0, "ok")  # kept as planned
    if not arcs0:  # the plan is beyond the limits already: a wider one is further
        return result(0.0, "Cannot_Keep_Sphere")
    lo, f_lo = 0.0, d0 - radius  # the margin too small that keeps the most, its residual
    prev, f_prev = lo, f_lo
    hi = bad = math.inf  # the least margin too large; the least one of no use
    trial = -f_lo
    while len(flights) < max_iter:
        if not lo < trial < min(hi, bad):  # out of the bracket: bisect it (or widen it)
            top = min(hi, bad)
            trial = 0.5 * (lo + top) if math.isfinite(top) else 2 * max(trial, lo, rtol * radius)
        d, _, arcs = fly(trial)
        if stopped:
            return stop(trial)
        f = d - radius
        if arcs and abs(f) <= rtol * radius:
            return result(trial, "ok")
        if not arcs or f <= f_lo:  # beyond the limits, or widening keeps no more: of no use
            bad = trial
            if bad - lo <= _GIVE_UP * radius:
                return result(lo, "Cannot_Keep_Sphere")
            trial = 0.5 * (lo + bad)
            continue
        if f < 0:
            lo, f_lo = trial, f
        else:
            hi = trial
        step = f * (trial - prev) / (f - f_prev) if f != f_prev else math.inf  # inf: bisect
        trial, prev, f_prev = trial - step, trial, f
    return result(lo if math.isinf(hi) else hi, "Not_Converged")
