"""The thesis's tables as data, and their reproduction side by side with ccm_opt's numbers.

Tables 4 and 6 give the parameters of the avoidance-zone optimization (Sec. 6.4.3.1); Tables 5
and 7 its results. :func:`reproduce_table` solves every row again with the chosen method and
returns the thesis's value, ours and the difference for each column, with a note wherever the
two disagree beyond the thesis's printed digits.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .._validation import check_choice
from ..errors import InvalidParameterError
from ..models import geometry
from ..models.kinematics import velocity_ned
from ..ocp.driver import compare_with_optimal
from ..optimize.radius import METHODS, optimize_radius_batch
from ..sim.obstacles import Obstacle
from ..sim.scenario import Scenario
from ..sim.vehicles import Vehicle

__all__ = [
    "QUANTITIES",
    "TABLE4",
    "TABLE5",
    "TABLE6",
    "TABLE7",
    "TOLERANCES",
    "compare_objectives",
    "optimality_gap",
    "reproduce_table",
    "scenario",
    "study_scenario",
]

TABLE4 = {"obstacle_radius": 50.0, "a_max_g": 5.0, "speed": 75.0,
          "detection_distance": tuple(range(100, 1001, 100))}  # fmt: skip
"""Table 4: parameters of the detection-distance study (Table 5)."""

TABLE6 = {"obstacle_radius": 50.0, "a_max_g": 5.0, "detection_distance": 200.0,
          "speed": tuple(range(20, 101, 10))}  # fmt: skip
"""Table 6: parameters of the speed study (Table 7)."""

_COLS = ["r_min", "r_max", "r_sphere", "a_region2_g", "a_region13_g", "cost_g2"]
QUANTITIES = tuple(_COLS)
"""Columns of Tables 5 and 7: bounds and radius [m], accelerations [g], L [g^2]."""

# Table 5: detection distance [m] -> (min radius, max radius, radius, a2 [g], a13 [g], L [g^2]);
# None is the thesis's "No Solution".
TABLE5 = {
    100: None,
    200: (115, 115, 115, 4.98, 4.92, 49),
    300: (115, 206, 157, 3.65, 2.75, 21),
    400: (115, 301, 210, 2.73, 2.07, 11.8),
    500: (115, 398, 262, 2.19, 1.65, 7.5),
    600: (115, 496, 314, 1.83, 1.38, 5.23),
    700: (115, 594, 366, 1.57, 1.18, 3.85),
    800: (115, 693, 419, 1.37, 1.04, 2.94),
    900: (115, 792, 471, 1.22, 0.92, 2.32),
    1000: (115, 891, 523, 1.1, 0.83, 1.88),
}
"""Table 5 of the thesis, as printed."""

# Table 7: speed [m/s] -> the same columns.
TABLE7 = {
    20: (50, 192, 104.7, 0.39, 0.3, 0.24),
    30: (50, 182, 104.7, 0.88, 0.67, 1.2),
    40: (50, 170, 104.7, 1.56, 1.18, 3.81),
    50: (51, 155, 104.7, 2.43, 1.83, 9.3),
    60: (74, 139, 104.7, 3.5, 2.65, 19.3),
    70: (100, 123, 104.7, 4.77, 3.6, 35.8),
    80: None,
    90: None,
    100: None,
}
"""Table 7 of the thesis, as printed."""

TOLERANCES = {
    "r_min": 0.0,
    "r_max": 0.0,
    "r_sphere": 1.0,
    "a_region2_g": 0.015,
    "a_region13_g": 0.015,
    "cost_g2": 0.025,
}
"""Agreement within the thesis's printed digits: the bounds exactly (as whole metres), the
radius within 1 m (0.1 m where the thesis prints a decimal, 104.7), the accelerations within
0.015 g, and L within 2.5 % (relative)."""


def _tables(number: int):
    if number == 5:
        p, data, key = TABLE4, TABLE5, "detection_distance"
        v, dd = np.full(len(data), p["speed"]), np.array(list(data), dtype=float)
    elif number == 7:
        p, data, key = TABLE6, TABLE7, "speed"
        v, dd = np.array(list(data), dtype=float), np.full(len(data), p["detection_distance"])
    else:
        raise InvalidParameterError(
            "table", number, "the thesis's result tables are 5 and 7 (Tables 4 and 6 are their "
            "parameters: ccm_opt.studies.thesis.TABLE4 and TABLE6)"
        )  # fmt: skip
    return p, data, key, v, dd


def _resolution(value: float) -> float:
    """Printed resolution of a radius: 1 m for whole numbers, 0.1 m for one decimal."""
    return 1.0 if float(value).is_integer() else 0.1


def _grid_step(data: dict) -> float:
    """The finest radius resolution a table prints (Table 7's 104.7 m needs 0.1 m)."""
    radii = [row[2] for row in data.values() if row is not None]
    return min(_resolution(r) for r in radii)


def reproduce_table(table: int, method: str = "kkt") -> pd.DataFrame:
    """Tables 5 and 7 of the thesis next to ccm_opt's solution, column by column.

    Parameters
    ----------
    table : {5, 7}
        Table 5 (detection distances 100-1000 m at 75 m/s) or Table 7 (speeds 20-100 m/s at
        dd = 200 m); obstacle radius 50 m and a_max = 5 g in both (Tables 4 and 6).
    method : {"kkt", "closed_form", "grid"}, default "kkt"
        How to solve each row (see :func:`ccm_opt.optimize_radius`). ``"grid"`` scans radii
        at the resolution the table prints: 1 m for Table 5, 0.1 m for Table 7.

    Returns
    -------
    pandas.DataFrame
        Indexed by the table's varying parameter. Columns are a two-level index:
        ``(quantity, "thesis" | "ours" | "delta")`` for each of :data:`QUANTITIES`, then
        ``("solution", "thesis" | "ours")`` (False for "No Solution"), ``("agrees", "")``
        (every quantity within :data:`TOLERANCES`) and ``("note", "")`` explaining each
        disagreement. The bounds are shown as the thesis tabulates them: ``ceil(R_min)``
        and ``floor(R_max)``, the whole metres inside the admissible range.

    Raises
    ------
    InvalidParameterError
        For a table other than 5 or 7, or an unknown method.

    Notes
    -----
    Table 5's dd = 200 m row: the thesis's radius is its 1 m grid's 115 m, while the
    continuous optimum sits on the lower bound ``R_min = 114.72 m`` (Eq. 6.19, lambda_1 > 0)
    where ``a_region2 = a_max`` = 5.00 g; the thesis prints 4.98 g, its value at 115 m. The
    note on that row gives the accelerations the equations give at the thesis's radius.

    Examples
    --------
    >>> import ccm_opt
    >>> t7 = ccm_opt.reproduce_table(7)
    >>> bool(t7.loc[70, ("agrees", "")])
    True
    """
    check_choice("method", method, METHODS)
    params, data, key, v, dd = _tables(table)
    step = _grid_step(data)
    a_max = params["a_max_g"] * geometry.G0
    sol = optimize_radius_batch(v, dd, params["obstacle_radius"], a_max, method=method,
                                **({"grid_step": step} if method == "grid" else {}))  # fmt: skip
    ours = pd.DataFrame(
        {
            "r_min": np.ceil(sol["r_min"]),
            "r_max": np.floor(sol["r_max"]),
            "r_sphere": sol["r_sphere"],
            "a_region2_g": sol["a_region2"] / geometry.G0,
            "a_region13_g": sol["a_region13"] / geometry.G0,
            "cost_g2": sol["cost"] / geometry.G0**2,
        }
    )
    ours[~sol["feasible"].to_numpy()] = np.nan
    rows = []
    for i, printed in enumerate(data.values()):
        row = {}
        th = (
            dict.fromkeys(_COLS, math.nan)
            if printed is None
            else dict(zip(_COLS, printed, strict=True))
        )
        ok_all = (printed is not None) == bool(sol["feasible"].iloc[i])
        bad = []
        for q in _COLS:
            t, o = th[q], float(ours[q].iloc[i])
            delta = o - t
            row[(q, "thesis")], row[(q, "ours")], row[(q, "delta")] = t, o, delta
            if printed is None or not sol["feasible"].iloc[i]:
                continue
            tol = TOLERANCES[q]
            if q == "r_sphere":
                tol = min(tol, _resolution(t))
            err = abs(delta) / abs(t) if q == "cost_g2" else abs(delta)
            if not err <= tol + 1e-12:
                bad.append(q)
        ok_all = ok_all and not bad
        row[("solution", "thesis")] = printed is not None
        row[("solution", "ours")] = bool(sol["feasible"].iloc[i])
        row[("agrees", "")] = ok_all
        row[("note", "")] = _note(bad, th, sol.iloc[i], printed, params) if not ok_all else ""
        rows.append(row)
    out = pd.DataFrame(rows, index=pd.Index(list(data), name=key))
    out.columns = pd.MultiIndex.from_tuples(out.columns)
    return out


def _note(bad, th, sol_row, printed, params) -> str:
    """Explain a disagreement: what the equations give at the thesis's own radius."""
    if (printed is None) != (not sol_row["feasible"]):
        said = "no solution" if printed is None else "a solution"
        ours = ": ".join(str(sol_row[k]) for k in ("status", "detail") if sol_row[k])
        return f"the thesis reports {said}; ours: {ours}"
    v, dd, rs = sol_row["speed"], sol_row["detection_distance"], th["r_sphere"]
    a_lat = geometry.maneuver.named(v, dd, rs)["a_lat"]
    cost = geometry.pointwise_cost(v, dd, rs) / geometry.G0**2
    text = (
        f"{', '.join(bad)} outside the printed digits. Ours is the {sol_row['active']} optimum "
        f"r_sphere = {sol_row['r_sphere']:.2f} m; at the thesis's r_sphere = {rs:g} m the "
        f"equations give a_region2 = {a_lat[1] / geometry.G0:.3f} g, a_region13 = "
        f"{a_lat[0] / geometry.G0:.3f} g, L = {cost:.3f} g^2"
    )
    at_thesis = {"a_region2_g": a_lat[1] / geometry.G0, "a_region13_g": a_lat[0] / geometry.G0}
    fits = all(abs(at_thesis[q] - th[q]) <= TOLERANCES[q] for q in bad if q in at_thesis) and not {
        "r_min",
        "r_max",
    } & set(bad)
    if fits:
        text += ": the thesis's digits follow from its own radius"
    return text


def compare_objectives(table: int, time_weight: float | None = None) -> pd.DataFrame:
    """The radius each objective picks on a thesis grid, and the energy and time it costs.

    Parameters
    ----------
    table : {5, 7}
        The grid of Table 5 (detection distance) or Table 7 (speed), with Tables 4 and 6's
        obstacle radius and a_max.
    time_weight : float, optional
        If given, ``"energy_time"`` with this price on time [m^2/s^4] joins the comparison.

    Returns
    -------
    pandas.DataFrame
        Indexed by the grid's parameter; a two-level column index
        ``(quantity, objective)`` for ``r_sphere`` [m], ``energy`` (Eq. 6.8) [m^2/s^3],
        ``duration`` [s], ``cost_g2`` (Eq. 6.14's L) [g^2] and ``a_peak_g`` [g], plus
        ``("energy_saving", "")``: the fraction of the thesis radius's energy the energy
        objective saves. Infeasible rows are NaN.

    Raises
    ------
    InvalidParameterError
        For a table other than 5 or 7.

    Notes
    -----
    The energy integral grows with R_sphere, so the energy objective always takes the lower
    bound R_min, while the thesis cost balances both accelerations at 0.523464 dd.

    Examples
    --------
    >>> from ccm_opt.studies.thesis import compare_objectives
    >>> study = compare_objectives(5)
    >>> bool((study[("energy_saving", "")].dropna() >= 0).all())
    True
    """
    params, data, key, v, dd = _tables(table)
    a_max = params["a_max_g"] * geometry.G0
    choices = {"thesis": None, "energy": None}
    if time_weight is not None:
        choices["energy_time"] = time_weight
    out = {}
    for objective, weight in choices.items():
        sol = optimize_radius_batch(v, dd, params["obstacle_radius"], a_max, objective=objective,
                                    time_weight=weight)  # fmt: skip
        rs = sol["r_sphere"].to_numpy()
        m = geometry.maneuver.named(v, dd, rs)
        out[("r_sphere", objective)] = rs
        out[("energy", objective)] = geometry.energy_integral(v, dd, rs)
        out[("duration", objective)] = m["total_duration"]
        out[("cost_g2", objective)] = geometry.pointwise_cost(v, dd, rs) / geometry.G0**2
        out[("a_peak_g", objective)] = np.max(m["a_lat"], axis=-1) / geometry.G0
    frame = pd.DataFrame(out, index=pd.Index(list(data), name=key))
    frame[("energy_saving", "")] = 1 - frame[("energy", "energy")] / frame[("energy", "thesis")]
    frame.columns = pd.MultiIndex.from_tuples(frame.columns)
    return frame


_THESIS = {
    1: dict(
        name="thesis-1",
        plane="horizontal",
        start=(0.0, 0.0, 10.0),
        velocity=(30.0, 30.0, 0.0),
        obstacle=(150.0, 150.0, 10.0),
        r_sphere=50.0,
        detection_distance=75.0,
    ),
    2: dict(
        name="thesis-2",
        plane="vertical",
        start=(0.0, 0.0, 0.0),
        velocity=(30.0, 0.0, 30.0),
        obstacle=(150.0, 0.0, 150.0),
        r_sphere=50.0,
        detection_distance=75.0,
    ),
    3: dict(
        name="thesis-3",
        plane="3d",
        start=(0.0, 0.0, 0.0),
        velocity=tuple(velocity_ned(30.0, math.radians(60.0), math.radians(30.0))),
        obstacle=tuple(velocity_ned(200.0, math.radians(60.0), math.radians(30.0))),
        r_sphere=50.0,
        detection_distance=100.0,
    ),
}


def scenario(number: int, **changes) -> Scenario:
    """The simulation scenarios of the thesis: Tables 1 (horizontal), 2 (vertical) and 3 (3D).

    Parameters
    ----------
    number : {1, 2, 3}
        Table number.
    **changes
        Fields to override (e.g. ``r_sphere="optimal", vehicle=Vehicle(a_max=...)``).

    Returns
    -------
    Scenario
        Table 1: start ``[0 0 10]`` m, obstacle ``[150 150 10]`` m, V ``[30 30 0]`` m/s,
        R_sphere 50 m, dd 75 m. Table 2: start ``[0 0 0]``, obstacle ``[150 0 150]``,
        V ``[30 0 30]``, R_sphere 50, dd 75. Table 3 (``plane="3d"``, avoidance ``"away"``):
        start ``[0 0 0]``, heading 60 deg, elevation 30 deg, V 30 m/s (velocity by Eq. 3.8),
        obstacle 200 m ahead on the direction of flight, R_sphere 50, dd 100. The tables give
        no obstacle radius; it is 0.

    Raises
    ------
    InvalidParameterError
        For another table number, or changes that make the scenario invalid.

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> thesis.scenario(1).plane, thesis.scenario(2).plane
    ('horizontal', 'vertical')
    >>> s = thesis.scenario(3)
    >>> [round(v, 6) for v in s.velocity], s.avoidance
    ([12.990381, 22.5, -15.0], 'away')
    """
    if number not in _THESIS:
        raise InvalidParameterError("number", number, f"must be one of {sorted(_THESIS)}")
    data = dict(_THESIS[number])
    data["obstacle"] = Obstacle(data["obstacle"])
    data.update(changes)
    return Scenario(**data)


def optimality_gap(table: int = 5, **options) -> pd.DataFrame:
    """How many times the optimal avoidance energy each CCM variant spends, on a thesis grid.

    Every row of the table is flown as the thesis flew it (start at the origin, obstacle at
    [1100 0 0] m, Sec. 6.4.3.1) with CCM at the thesis's radius, CCM at the energy-optimal
    radius, and the optimal avoidance trajectory (:func:`ccm_opt.optimal_avoidance`).

    Parameters
    ----------
    table : {5, 7}, default 5
        The grid: Table 5 (detection distance) or Table 7 (speed).
    **options
        Passed to :func:`ccm_opt.optimal_avoidance`.

    Returns
    -------
    pandas.DataFrame
        Indexed by the grid's parameter, with the energies [m^2/s^3] ``energy_ccm_thesis``,
        ``energy_ccm_energy``, ``energy_optimal`` and the ratios ``ratio_ccm_thesis`` and
        ``ratio_ccm_energy`` (CCM energy over the optimum's). Rows the thesis reports as
        "No Solution" are NaN.

    Raises
    ------
    InvalidParameterError
        For a table other than 5 or 7.

    Examples
    --------
    >>> from ccm_opt.studies.thesis import optimality_gap
    >>> gap = optimality_gap(5)
    >>> bool((gap["ratio_ccm_thesis"].dropna() > 1).all())
    True
    """

    params, data, key, v, dd = _tables(table)
    rows = []
    for speed, distance, printed in zip(v, dd, data.values(), strict=True):
        row = dict.fromkeys(["energy_ccm_thesis", "energy_ccm_energy", "energy_optimal"], np.nan)
        if printed is not None:
            scenario = study_scenario(speed, distance, params["obstacle_radius"],
                                      params["a_max_g"])  # fmt: skip
            energy = compare_with_optimal(scenario, **options)["energy"]
            row = {f"energy_{k}": energy[k] for k in ("ccm_thesis", "ccm_energy", "optimal")}
        rows.append(row)
    out = pd.DataFrame(rows, index=pd.Index(list(data), name=key))
    for k in ("ccm_thesis", "ccm_energy"):
        out[f"ratio_{k}"] = out[f"energy_{k}"] / out["energy_optimal"]
    return out


def study_scenario(speed: float, detection_distance: float, obstacle_radius: float = 50.0,
                   a_max_g: float = 5.0, r_sphere="optimal"):  # fmt: skip
    """An encounter of the avoidance-zone study (Sec. 6.4.3.1, Tables 4-7, Figs. 29-34).

    Parameters
    ----------
    speed : float
        V [m/s], flying north from the origin.
    detection_distance : float
        dd [m].
    obstacle_radius : float, default 50
        Physical obstacle radius [m] (Tables 4 and 6).
    a_max_g : float, default 5
        The vehicle's lateral-acceleration limit [g] (Tables 4 and 6).
    r_sphere : float, ``"optimal"`` or RadiusSolution, default ``"optimal"``
        As in :class:`ccm_opt.Scenario`: by default the thesis's optimal radius.

    Returns
    -------
    Scenario
        Start at the origin, velocity [V 0 0], the obstacle at [1100 0 0] m ("In the
        simulations, the obstacle is on [1100- 0- 0] m").

    Raises
    ------
    InvalidParameterError
        When the scenario cannot be flown (e.g. no admissible radius).

    Examples
    --------
    >>> from ccm_opt import resolve_radius
    >>> from ccm_opt.studies.thesis import study_scenario
    >>> round(resolve_radius(study_scenario(75.0, 300.0)).r_sphere, 2)
    157.04
    """

    return Scenario(
        (0.0, 0.0, 0.0),
        (float(speed), 0.0, 0.0),
        Obstacle((1100.0, 0.0, 0.0), float(obstacle_radius)),
        r_sphere,
        float(detection_distance),
        vehicle=Vehicle(a_max=a_max_g * geometry.G0),
        name=f"V {speed:g} m/s, dd {detection_distance:g} m",
    )
