"""The two 3D forms side by side: the thesis's equations against the geometric turn (Ch. 5).

:func:`compare_forms` replays one scenario in both forms of :func:`ccm_opt.sim.replay.simulate`
and tabulates what a user asks of an avoidance maneuver: clearance from the avoidance sphere,
peak lateral acceleration, energy (the integral of Eq. 6.8), time to settle, deviation from a
plane and the rejoin errors. :func:`compare_directions` does it over a spread of directions
of flight built like Table 3 (:func:`direction_scenario`), where the thesis form's
singularities (level flight heading South, vertical flight) and its coupling show.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .._validation import check_instance, real_number
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..models.kinematics import velocity_ned
from ..ocp.driver import OptimalAvoidance, optimal_avoidance
from ..sim.obstacles import Obstacle
from ..sim.replay import simulate
from ..sim.scenario import Scenario
from ..sim.trajectory import FORMS, STATUSES
from .thesis import scenario as thesis_scenario

__all__ = [
    "COMPARISON_COLUMNS",
    "DIRECTIONS",
    "CcmAgainstOptimal",
    "compare_directions",
    "compare_forms",
    "direction_scenario",
    "fly_ccm_and_optimal",
    "fly_maneuver_variants",
]

COMPARISON_COLUMNS = (
    "settled",
    "clearance",
    "min_distance",
    "peak_a_lat_g",
    "energy",
    "settle_time",
    "plane_deviation",
    "rejoin_offset",
    "rejoin_heading_error_deg",
    "status",
    "detail",
)
"""Columns of :func:`compare_forms` and :func:`compare_directions`, in order."""

DIRECTIONS = tuple(
    [(60.0, 30.0)]
    + [(chi, gamma) for gamma in (0.0, 30.0, -45.0, 75.0) for chi in (0.0, 90.0, 180.0, 240.0)]
    + [(0.0, 90.0), (0.0, -90.0), (45.0, 89.5), (1e-6, 0.0)]
)
"""Default (heading, elevation) spread [deg]: Table 3 first, then level, climbing, diving and
steep flight in four headings, straight up and down, 0.5 deg from vertical, and a heading
1e-6 deg off North (where the thesis's first fix no longer applies)."""


def direction_scenario(heading_deg: float, elevation_deg: float, base=None) -> Scenario:
    """Table 3's encounter flown in another direction: obstacle ahead on the path.

    Parameters
    ----------
    heading_deg, elevation_deg : float
        Direction of flight [deg] (Eq. 3.8).
    base : Scenario, optional
        Supplies the start, speed, obstacle distance, ``r_sphere``, ``detection_distance``,
        vehicle and ``avoidance`` (default :func:`~ccm_opt.studies.thesis.scenario` (3)).

    Returns
    -------
    Scenario
        ``plane="3d"``, velocity ``velocity_ned(V, heading, elevation)`` and the obstacle at
        the base's distance along it, named ``"heading H elevation E"``.

    Examples
    --------
    >>> from ccm_opt.studies.comparisons import direction_scenario
    >>> s = direction_scenario(0.0, 90.0)
    >>> [round(v, 9) + 0.0 for v in s.velocity], s.obstacle.center[2]
    ([0.0, 0.0, -30.0], -200.0)
    """
    base = thesis_scenario(3) if base is None else base
    check_instance("base", base, Scenario, "a Scenario")
    chi = math.radians(real_number("heading_deg", heading_deg))
    gamma = math.radians(real_number("elevation_deg", elevation_deg))
    distance = float(np.linalg.norm(np.subtract(base.obstacle.center, base.start)))
    start = np.asarray(base.start, dtype=float)
    velocity = tuple(velocity_ned(base.speed, chi, gamma))
    center = tuple(start + velocity_ned(distance, chi, gamma))
    avoidance = base.avoidance if base.plane == "3d" else None
    turn = base.turn if avoidance in ("horizontal", "vertical") else None
    return base.replace(
        plane="3d",
        velocity=velocity,
        obstacle=Obstacle(center, base.obstacle.radius),
        avoidance=avoidance,
        turn=turn,
        name=f"heading {heading_deg:g} elevation {elevation_deg:g}",
    )


def _row(traj) -> dict:
    m = traj.metrics()
    return {
        "settled": m.settled,
        "clearance": m.clearance,
        "min_distance": m.min_distance,
        "peak_a_lat_g": m.peak_a_lat_max / G0,
        "energy": m.energy,
        "settle_time": m.maneuver_duration,
        "plane_deviation": m.plane_deviation,
        "rejoin_offset": m.rejoin_offset,
        "rejoin_heading_error_deg": math.degrees(m.rejoin_heading_error),
        "status": traj.status,
        "detail": traj.detail,
    }


def _forms(forms) -> tuple[str, ...]:
    forms = (forms,) if isinstance(forms, str) else tuple(forms)
    for form in forms:
        if form not in FORMS:
            raise InvalidParameterError("form", form, f"must be one of {list(FORMS)}")
    return forms


def compare_forms(scenario: Scenario, forms: Iterable[str] = FORMS, **options) -> pd.DataFrame:
    """Replay one scenario in each form and tabulate the figures of merit (Ch. 5, Table 3).

    Parameters
    ----------
    scenario : Scenario
        The encounter (any plane; Table 3 is ``thesis_scenario(3)``).
    forms : iterable of str, default ("geometric", "thesis")
        Forms of :func:`~ccm_opt.sim.replay.simulate`.
    **options
        Passed to :func:`~ccm_opt.sim.replay.simulate` (``dt``, ``t_final``, ``elevation_band``,
        ``settle_tol``, integrator options, ...).

    Returns
    -------
    DataFrame
        Indexed by form, the columns of :data:`COMPARISON_COLUMNS`: ``settled`` (the maneuver
        ended and the vehicle is on the commanded line and direction,
        :data:`~ccm_opt.sim.trajectory.SETTLE_TOL`), ``clearance`` (minimum distance to the center
        minus ``r_sphere`` [m]; negative: the sphere is crossed), ``min_distance`` [m],
        ``peak_a_lat_g`` [g], ``energy`` (integral of ``a_lat**2`` [m^2/s^3], Eq. 6.8),
        ``settle_time`` (detection to settled [s]), ``plane_deviation`` (from the best plane
        through the commanded line [m]), ``rejoin_offset`` (from the commanded line where
        settled [m]), ``rejoin_heading_error_deg``, ``status`` (a code of
        :data:`~ccm_opt.sim.trajectory.STATUSES`, as a pandas Categorical) and ``detail``
        (its text).

    Examples
    --------
    >>> from ccm_opt.studies.comparisons import compare_forms
    >>> from ccm_opt import thesis
    >>> table = compare_forms(thesis.scenario(3))
    >>> table["clearance"].round(2).tolist(), table["settled"].tolist()
    ([-0.0, -6.1], [True, False])
    >>> table["status"].tolist()
    ['ok', 'Sphere_Violated']
    """
    check_instance("scenario", scenario, Scenario, "a Scenario")
    scenario.single_obstacle("compare_forms()")
    rows = {form: _row(simulate(scenario, form=form, **options)) for form in _forms(forms)}
    table = pd.DataFrame.from_dict(rows, orient="index", columns=list(COMPARISON_COLUMNS))
    table["status"] = pd.Categorical(table["status"], categories=list(STATUSES))
    table.index.name = "form"
    return table


def compare_directions(
    directions: Iterable[tuple[float, float]] = DIRECTIONS,
    base: Scenario | None = None,
    forms: Iterable[str] = FORMS,
    **options,
) -> pd.DataFrame:
    """:func:`compare_forms` over a spread of directions of flight (Table 3's encounter).

    Parameters
    ----------
    directions : iterable of (float, float), default :data:`DIRECTIONS`
        (heading, elevation) pairs [deg].
    base : Scenario, optional
        As in :func:`direction_scenario`.
    forms : iterable of str, default ("geometric", "thesis")
        Forms to fly.
    **options
        Passed to :func:`~ccm_opt.sim.replay.simulate`.

    Returns
    -------
    DataFrame
        Indexed by ``(heading_deg, elevation_deg, form)``, the columns of
        :data:`COMPARISON_COLUMNS`.

    Examples
    --------
    >>> from ccm_opt.studies.comparisons import compare_directions
    >>> table = compare_directions([(180.0, 0.0)])
    >>> table["settled"].tolist(), bool(table.loc[(180.0, 0.0, "thesis"), "clearance"] < 0)
    ([True, False], True)
    """
    forms = _forms(forms)
    frames = []
    for chi, gamma in directions:
        table = compare_forms(direction_scenario(chi, gamma, base), forms, **options)
        table.index = pd.MultiIndex.from_tuples(
            [(float(chi), float(gamma), f) for f in table.index],
            names=["heading_deg", "elevation_deg", "form"],
        )
        frames.append(table)
    if not frames:
        raise InvalidParameterError("directions", directions, "must name at least one direction")
    table = pd.concat(frames)
    table["status"] = pd.Categorical(table["status"], categories=list(STATUSES))
    return table


def fly_maneuver_variants(
    scenario: Scenario, maneuvers: Iterable[str] = ("curvature", "sharp"), dt: float = 0.01
) -> dict:
    """The sharp turn (Eq. 4.1) and the curvature maneuver (Ch. 4) flown on one scenario.

    Parameters
    ----------
    scenario : Scenario
        The encounter (e.g. ``ccm_opt.studies.thesis.scenario(1)``, Table 1).
    maneuvers : sequence of {"curvature", "sharp"}, default ("curvature", "sharp")
        The variants to fly, in this order.
    dt : float, default 0.01
        Output step of the replays [s].

    Returns
    -------
    dict of str to Trajectory
        ``simulate(scenario, maneuver, dt=dt)`` for each maneuver, in the order given (what
        :func:`~ccm_opt.plots.plot_maneuver_variants` draws).

    Raises
    ------
    InvalidParameterError
        For every check of :func:`~ccm_opt.sim.replay.simulate`.

    Examples
    --------
    >>> from ccm_opt.studies.comparisons import fly_maneuver_variants
    >>> from ccm_opt.studies.thesis import scenario
    >>> sorted(fly_maneuver_variants(scenario(1)))
    ['curvature', 'sharp']
    """
    return {m: simulate(scenario, m, dt=dt) for m in maneuvers}


@dataclass(frozen=True)
class CcmAgainstOptimal:
    """CCM at the thesis's and the energy-optimal radius, and the optimal trajectory.

    Attributes
    ----------
    optimal : OptimalAvoidance
        :func:`~ccm_opt.ocp.driver.optimal_avoidance` of the scenario.
    flights : dict of str to Trajectory
        ``"ccm_thesis"`` and ``"ccm_energy"``: the scenario flown at the optimal radius of
        each objective; then ``"optimal"``, the optimum's trajectory, when it has one.
    """

    optimal: OptimalAvoidance
    flights: dict


def fly_ccm_and_optimal(scenario: Scenario, **options) -> CcmAgainstOptimal:
    """Fly CCM at the thesis's and at the energy-optimal radius, and solve the optimum.

    Parameters
    ----------
    scenario : Scenario
        The encounter, with a finite ``vehicle.a_max`` and an obstacle radius > 0 (they size
        both CCM radii, as in :func:`~ccm_opt.ocp.driver.compare_with_optimal`).
    **options
        Passed to :func:`~ccm_opt.ocp.driver.optimal_avoidance`.

    Returns
    -------
    CcmAgainstOptimal
        What :func:`~ccm_opt.plots.plot_ccm_vs_optimal` draws.

    Raises
    ------
    InvalidParameterError
        As :func:`~ccm_opt.ocp.driver.optimal_avoidance` (checked first, before any work),
        or when the vehicle's limits leave no radius.

    Examples
    --------
    >>> import ccm_opt
    >>> from ccm_opt.studies.comparisons import fly_ccm_and_optimal
    >>> s = ccm_opt.Scenario([0, 0, 0], [75, 0, 0], ccm_opt.Obstacle([1100, 0, 0], 50.0),
    ...                      "optimal", 300.0, vehicle=ccm_opt.Vehicle(a_max=5 * ccm_opt.G0))
    >>> list(fly_ccm_and_optimal(s).flights)
    ['ccm_thesis', 'ccm_energy', 'optimal']
    """
    best = optimal_avoidance(scenario, **options)  # first: it checks the options before work
    flights = {}
    for label, objective in (("ccm_thesis", "thesis"), ("ccm_energy", "energy")):
        flights[label] = simulate(scenario.replace(r_sphere="optimal", objective=objective))
    if best.trajectory is not None:
        flights["optimal"] = best.trajectory
    return CcmAgainstOptimal(best, flights)
