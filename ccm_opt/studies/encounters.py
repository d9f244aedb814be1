"""Intruder encounters by class: head-on, crossing at any angle, overtaking, a faster intruder.

An encounter is set up as a collision: the vehicle flies its commanded line at speed V, the
intruder flies a straight line at speed U, and both would reach the same point at the same
time (the collision point, ``lead_time`` after the start) unless the vehicle avoids. The
*crossing angle* is the angle between the intruder's velocity and the vehicle's: 0 for an
intruder ahead on the same course (the vehicle overtakes it, or it overtakes the vehicle when
faster), pi/2 for one crossing from the right, pi for head-on. A lateral ``miss`` displaces the
intruder's line perpendicular to the relative velocity, so that the straight flights miss by
that distance: a non-colliding course.

Notes
-----
With the vehicle at the origin flying north at V, ``v = (V, 0, 0)``, the intruder's velocity is
``u = U (cos theta, sin theta, 0)`` and the collision point ``P = v t_c``. The intruder starts
at ``c0 = P - u t_c + m n``, with ``n`` the horizontal unit vector perpendicular to the
relative velocity ``w = v - u`` and ``m`` the miss. The relative position is then
``c(t) - p(t) = c0 - w t`` and its closest approach is ``|m|`` at ``t_c``, with range
``t_c |w|`` at the start. The lead time defaults to the time the range closes by
``1.25 dd`` (the start is outside the detection range: the encounter begins in cruise).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .._validation import check_instance, positive_array, real_number
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..ocp.driver import optimal_avoidance
from ..optimize.intruder_radius import optimize_encounter_batch
from ..sim.guidance.cone_law import ConeGuidance
from ..sim.obstacles import Obstacle
from ..sim.replay import default_t_final, simulate
from ..sim.scenario import Scenario
from ..sim.vehicles import Vehicle

__all__ = [
    "ENCOUNTER_CLASSES",
    "compare_intruder_laws",
    "detection_range_study",
    "intruder_scenario",
]

ENCOUNTER_CLASSES = {
    "head-on": math.pi,
    "crossing": math.pi / 2,
    "oblique": math.pi / 4,
    "overtaking": 0.0,
}
"""Crossing angles [rad] of the named encounter classes (a faster intruder is any class with
``intruder_speed > speed``)."""


def intruder_scenario(
    crossing_angle: float | str,
    intruder_speed: float,
    *,
    speed: float = 75.0,
    detection_distance: float = 600.0,
    r_sphere: float = 150.0,
    obstacle_radius: float = 50.0,
    a_max: float = 5 * G0,
    miss: float = 0.0,
    lead_time: float | None = None,
) -> Scenario:
    """A level encounter with an intruder on a collision (or given-miss) course.

    Parameters
    ----------
    crossing_angle : float or str
        Angle between the intruder's velocity and the vehicle's [rad], or a name of
        :data:`ENCOUNTER_CLASSES`.
    intruder_speed : float
        Intruder speed U [m/s] (0 gives the thesis's static obstacle on the path).
    speed : float, default 75
        Vehicle speed V [m/s].
    detection_distance : float, default 600
        Detection distance dd [m].
    r_sphere : float, default 150
        Avoidance radius to keep from the intruder's centre [m].
    obstacle_radius : float, default 50
        The intruder's physical radius [m].
    a_max : float, default 5 g
        The vehicle's lateral-acceleration limit [m/s^2].
    miss : float, default 0
        Miss distance of the straight flights [m] (0: a collision course).
    lead_time : float, optional
        Time from the start to the collision point [s]; default ``1.25 dd / |v - u|``.

    Returns
    -------
    Scenario
        Horizontal plane, the vehicle at the origin flying north, the intruder a
        :class:`~ccm_opt.sim.obstacles.ConstantVelocity` obstacle, named after the class.

    Raises
    ------
    InvalidParameterError
        For an unknown class name, non-finite or negative numbers, an intruder with the
        vehicle's own velocity (the range never closes), or a lead time that starts the
        vehicle inside the detection range.

    Examples
    --------
    >>> from ccm_opt.studies.encounters import intruder_scenario
    >>> s = intruder_scenario("head-on", 25.0)
    >>> s.obstacle.velocity(0.0).round(6).tolist(), round(s.obstacle.center[0], 3)
    ([-25.0, 0.0, 0.0], 750.0)
    """
    if isinstance(crossing_angle, str):
        if crossing_angle not in ENCOUNTER_CLASSES:
            raise InvalidParameterError(
                "crossing_angle",
                crossing_angle,
                f"must be an angle or one of {list(ENCOUNTER_CLASSES)}",
            )
        name, theta = crossing_angle, ENCOUNTER_CLASSES[crossing_angle]
    else:
        theta = real_number("crossing_angle", crossing_angle)
        name = f"crossing {math.degrees(theta):g} deg"
    u_speed = real_number("intruder_speed", intruder_speed, nonneg=True)
    v_speed = real_number("speed", speed, positive=True)
    dd = real_number("detection_distance", detection_distance, positive=True)
    miss = real_number("miss", miss)
    v = np.array([v_speed, 0.0, 0.0])
    u = u_speed * np.array([math.cos(theta), math.sin(theta), 0.0])
    w = v - u
    closing = float(np.linalg.norm(w))
    if closing <= 1e-12 * v_speed:
        raise InvalidParameterError(
            "intruder_speed",
            intruder_speed,
            "with the vehicle's own velocity the range never closes",
        )
    t_c = real_number("lead_time", lead_time, positive=True, allow_none=True)
    if t_c is None:
        t_c = 1.25 * dd / closing
    start_range = math.hypot(t_c * closing, miss)
    if start_range <= dd:
        raise InvalidParameterError(
            "lead_time",
            t_c,
            f"starts the vehicle {start_range:g} m from the intruder, inside dd={dd:g} m",
        )
    n = np.array([-w[1], w[0], 0.0]) / closing  # horizontal, perpendicular to w
    c0 = v * t_c - u * t_c + miss * n
    intruder = Obstacle(c0, obstacle_radius, velocity=u)
    return Scenario(
        (0.0, 0.0, 0.0),
        tuple(v),
        intruder,
        r_sphere,
        dd,
        vehicle=Vehicle(a_max=a_max),
        name=f"intruder {name}, U {u_speed:g} m/s",
    )


LAWS = ("ccm", "cone", "optimal")
"""The flights :func:`compare_intruder_laws` compares."""


def compare_intruder_laws(scenario: Scenario, laws=LAWS) -> tuple[pd.DataFrame, dict]:
    """The extended CCM, the classical collision-cone law and the optimum on one encounter.

    Parameters
    ----------
    scenario : Scenario
        An encounter (static or moving obstacle; a numeric ``r_sphere``).
    laws : sequence of {"ccm", "cone", "optimal"}, default all
        ``"ccm"``: :func:`~ccm_opt.sim.replay.simulate`'s default law (against an intruder
        :class:`~ccm_opt.IntruderGuidance`); ``"cone"``: :class:`~ccm_opt.ConeGuidance`, flown
        for twice the default ``t_final`` (its return is slower); ``"optimal"``:
        :func:`~ccm_opt.optimal_avoidance` (least energy, clear of the *physical* obstacle,
        which it grazes: it keeps no avoidance sphere).

    Returns
    -------
    table : pandas.DataFrame
        One row per law: ``status``, ``min_distance`` [m] (to the obstacle's centre where it
        is), ``separation`` [m] (past the obstacle's surface), ``peak_a_lat_g`` [g],
        ``energy`` [m^2/s^3] and ``duration`` [s] of the maneuver.
    flights : dict
        The flights (Trajectory, or the optimum's FlightPath), by law.

    Raises
    ------
    InvalidParameterError
        For an unknown law, and as the flights raise.

    Examples
    --------
    >>> from ccm_opt.studies.encounters import compare_intruder_laws, intruder_scenario
    >>> table, _ = compare_intruder_laws(intruder_scenario("crossing", 25.0), ["ccm", "cone"])
    >>> table["status"].tolist(), bool((table["min_distance"] > 150 * (1 - 1e-6)).all())
    (['ok', 'ok'], True)
    """
    laws = list(laws)
    for law in laws:
        if law not in LAWS:
            raise InvalidParameterError("laws", law, f"must be among {list(LAWS)}")
    check_instance("scenario", scenario, Scenario, "a Scenario")
    scenario.single_obstacle("compare_intruder_laws()")
    rows, flights = {}, {}
    for law in laws:
        if law == "ccm":
            path = simulate(scenario)
            status = path.status
        elif law == "cone":
            t_final = 2 * default_t_final(scenario)
            path = simulate(scenario, t_final=t_final, guidance=ConeGuidance(scenario))
            status = path.status
        else:
            best = optimal_avoidance(scenario)
            path, status = best.trajectory, best.status
        m = path.metrics()
        rows[law] = {
            "status": status,
            "min_distance": m.min_distance,
            "separation": m.min_distance - scenario.obstacle.radius,
            "peak_a_lat_g": m.peak_a_lat_max / G0,
            "energy": m.energy,
            "duration": m.maneuver_duration,
        }
        flights[law] = path
    return pd.DataFrame.from_dict(rows, orient="index"), flights


def detection_range_study(
    intruder_speeds,
    classes=("head-on", "crossing"),
    *,
    speed: float = 75.0,
    obstacle_radius: float = 50.0,
    a_max: float = 5 * G0,
) -> pd.DataFrame:
    """The detection range an intruder encounter needs, against the closing speed.

    For each class and intruder speed, :func:`~ccm_opt.optimize_encounter_batch` is asked for
    an encounter detected too late to be won (at 1.5 obstacle radii), and reports the
    detection distance that would have sufficed: the least dd at which a three-arc maneuver
    around the predicted passage point, within a_max, keeps the physical obstacle clear.

    Parameters
    ----------
    intruder_speeds : array_like
        Intruder speeds U [m/s] (0: the static obstacle).
    classes : sequence of str, default ("head-on", "crossing")
        Names of :data:`ENCOUNTER_CLASSES`.
    speed, obstacle_radius, a_max : float
        The vehicle's speed [m/s], the obstacle's radius [m], the vehicle's limit [m/s^2].

    Returns
    -------
    pandas.DataFrame
        One row per (class, U): ``encounter``, ``intruder_speed``, ``closing_speed``
        (``|v - u|`` [m/s]), ``detection_distance_needed`` [m] (inf where no range suffices)
        and ``static_need`` (``sqrt(3) V**2 / a_max``, the static obstacle's, Eq. 6.13's
        R_min <= R_max with R_min = V^2/a_max).

    Raises
    ------
    InvalidParameterError
        For an unknown class or a negative or non-finite speed.

    Examples
    --------
    >>> from ccm_opt.studies.encounters import detection_range_study
    >>> t = detection_range_study([0.0])
    >>> bool(abs(t["detection_distance_needed"].iloc[0] / t["static_need"].iloc[0] - 1) < 1e-5)
    True
    """
    speeds = positive_array("intruder_speeds", intruder_speeds, allow_zero=True).ravel()
    for name in classes:
        if name not in ENCOUNTER_CLASSES:
            raise InvalidParameterError(
                "classes", name, f"must be among {list(ENCOUNTER_CLASSES)}"
            )
    v = real_number("speed", speed, positive=True)
    names = [n for n in classes for _ in speeds]
    u = np.tile(speeds, len(classes))
    theta = np.array([ENCOUNTER_CLASSES[n] for n in names])
    late = 1.5 * obstacle_radius
    table = optimize_encounter_batch(v, late, obstacle_radius, a_max, u, theta)
    closing = np.hypot(v - u * np.cos(theta), u * np.sin(theta))
    return pd.DataFrame(
        {
            "encounter": names,
            "intruder_speed": u,
            "closing_speed": closing,
            "detection_distance_needed": table["detection_distance_needed"].to_numpy(),
            "static_need": math.sqrt(3) * v**2 / a_max,
        }
    )
