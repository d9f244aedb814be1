"""The thesis's tables as data, and their reproduction side by side with ccm_opt's numbers.

Tables 4 and 6 give the parameters of the avoidance-zone optimization (Sec. 6.4.3.1); Tables 5
and 7 its results, kept cell by cell as the thesis prints them (:data:`PRINTED`).
:func:`printed_rounding` finds how the thesis turned each column's exact values into its
digits; :func:`reproduce_table` solves every row again and calls a cell agreeing only when
ours, put through that column's rule to the printed digits, is the printed value. Every other
cell carries a reason from :data:`REASONS` and a note with the figures behind it.
"""

from __future__ import annotations

import decimal
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .._validation import check_choice
from ..errors import InvalidParameterError
from ..models import geometry
from ..models.kinematics import velocity_ned
from ..ocp.driver import compare_with_optimal
from ..optimize.joint import SpeedRadiusSolution, optimize_speed_and_radius
from ..optimize.radius import METHODS, optimize_radius, optimize_radius_batch
from ..sim.obstacles import Obstacle
from ..sim.replay import simulate
from ..sim.scenario import Scenario
from ..sim.trajectory import Trajectory
from ..sim.vehicles import Vehicle

__all__ = [
    "PRINTED",
    "QUANTITIES",
    "REASONS",
    "ROUNDINGS",
    "TABLE4",
    "TABLE5",
    "TABLE6",
    "TABLE7",
    "JointLandscape",
    "RadiusCurves",
    "compare_objectives",
    "fly_study_cases",
    "joint_landscape",
    "optimality_gap",
    "printed_rounding",
    "radius_curves",
    "radius_optima",
    "reproduce_table",
    "scenario",
    "speed_optima",
    "study_scenario",
]

TABLE4 = {
    "obstacle_radius": 50.0,
    "a_max_g": 5.0,
    "speed": 75.0,
    "detection_distance": tuple(range(100, 1001, 100)),
}
"""Table 4: parameters of the detection-distance study (Table 5)."""

TABLE6 = {
    "obstacle_radius": 50.0,
    "a_max_g": 5.0,
    "detection_distance": 200.0,
    "speed": tuple(range(20, 101, 10)),
}
"""Table 6: parameters of the speed study (Table 7)."""

_COLS = ["r_min", "r_max", "r_sphere", "a_region2_g", "a_region13_g", "cost_g2"]
QUANTITIES = tuple(_COLS)
"""Columns of Tables 5 and 7: bounds and radius [m], accelerations [g], L [g^2]."""

# parameter -> (min radius, max radius, radius [m], a2 [g], a13 [g], L [g^2]) as the text of
# the thesis prints them; None is its "No Solution"
PRINTED = {
    5: {
        100: None,
        200: ("115", "115", "115", "4.98", "4.92", "49"),
        300: ("115", "206", "157", "3.65", "2.75", "21"),
        400: ("115", "301", "210", "2.73", "2.07", "11.8"),
        500: ("115", "398", "262", "2.19", "1.65", "7.5"),
        600: ("115", "496", "314", "1.83", "1.38", "5.23"),
        700: ("115", "594", "366", "1.57", "1.18", "3.85"),
        800: ("115", "693", "419", "1.37", "1.04", "2.94"),
        900: ("115", "792", "471", "1.22", "0.92", "2.32"),
        1000: ("115", "891", "523", "1.1", "0.83", "1.88"),
    },
    7: {
        20: ("50", "192", "104.7", "0.39", "0.3", "0.24"),
        30: ("50", "182", "104.7", "0.88", "0.67", "1.2"),
        40: ("50", "170", "104.7", "1.56", "1.18", "3.81"),
        50: ("51", "155", "104.7", "2.43", "1.83", "9.3"),
        60: ("74", "139", "104.7", "3.5", "2.65", "19.3"),
        70: ("100", "123", "104.7", "4.77", "3.6", "35.8"),
        80: None,
        90: None,
        100: None,
    },
}
"""Tables 5 and 7 cell by cell, as the thesis's text prints them (None: "No Solution").

The text drops trailing zeros ("1.1", "0.3", "9.3"), so a cell's printed digits are its
decimals as printed: "4.98" has two, "11.8" one, "49" none."""


def _number(text: str) -> int | float:
    return float(text) if "." in text else int(text)


TABLE5 = {
    k: None if row is None else tuple(_number(c) for c in row) for k, row in PRINTED[5].items()
}
"""Table 5 of the thesis, as printed (as numbers; :data:`PRINTED` holds the text)."""

TABLE7 = {
    k: None if row is None else tuple(_number(c) for c in row) for k, row in PRINTED[7].items()
}
"""Table 7 of the thesis, as printed (as numbers; :data:`PRINTED` holds the text)."""

ROUNDINGS = ("round", "truncate", "either", "ceil", "floor")
"""How a column's exact values become its printed digits: rounded half up, truncated, either
of the two (the column mixes them, or shows no difference), or the whole metre at or above
(``ceil``) or at or below (``floor``) the value."""

REASONS = {
    "solution": "the thesis reports no solution where we find one, or the reverse",
    "on_bound": "our optimum lies on a bound of Eq. 6.13 (lambda_1 or lambda_2 > 0, "
    "Eq. 6.19), and the thesis prints the values at its grid's radius inside the range",
    "thesis_grid": "the thesis's radius is not the optimum of its own grid: Eq. 6.14's L is "
    "lower at another radius of that grid",
    "typo": "no radius gives the row's printed accelerations together, rounded or truncated "
    "(Eqs. 3.6, 4.8): likely a misprint",
    "not_from_radius": "the printed value is neither the rounded nor the truncated value of "
    "the equations at the thesis's own radius, though nearby radii give the row's printed "
    "accelerations",
    "printed_radius": "the printed value follows from the thesis's radius as printed, which "
    "ours equals to its digits, and not from ours: the two values straddle a rounding edge",
    "unexplained": "none of the above explains the difference",
}
"""Why a cell of :func:`reproduce_table` disagrees: code -> meaning (the code is in each
quantity's ``"reason"`` column, the figures in the row's note)."""

_RULE_OF_BOUND = {"r_min": "ceil", "r_max": "floor"}
_SOURCE = {
    "r_min": "R_min of Eq. 6.13 (the smallest whole metre of the admissible range)",
    "r_max": "R_max of Eq. 6.13 (the largest whole metre of the admissible range)",
    "r_sphere": "the optimum of Eq. 6.14 (closed form, clipped to the bounds)",
    "a_region2_g": "Eq. 3.6 at the printed radius",
    "a_region13_g": "Eqs. 3.6 and 4.8 at the printed radius",
    "cost_g2": "L of Eq. 6.14 at the printed radius",
}
_ACCELERATIONS = ("a_region2_g", "a_region13_g", "cost_g2")
_MODES = {
    "round": decimal.ROUND_HALF_UP,
    "truncate": decimal.ROUND_DOWN,
    "ceil": decimal.ROUND_CEILING,
    "floor": decimal.ROUND_FLOOR,
}


def _tables(number: int):
    if number == 5:
        p, key = TABLE4, "detection_distance"
        data = PRINTED[5]
        v, dd = np.full(len(data), p["speed"]), np.array(list(data), dtype=float)
    elif number == 7:
        p, key = TABLE6, "speed"
        data = PRINTED[7]
        v, dd = np.array(list(data), dtype=float), np.full(len(data), p["detection_distance"])
    else:
        raise InvalidParameterError(
            "table",
            number,
            "the thesis's result tables are 5 and 7 (Tables 4 and 6 are their "
            "parameters: ccm_opt.studies.thesis.TABLE4 and TABLE6)",
        )
    return p, data, key, v, dd


def _decimals(text: str) -> int:
    return len(text.partition(".")[2])


def _digits(x: float, text: str, mode: str) -> decimal.Decimal:
    """``x`` (its exact binary value) to the decimals ``text`` prints, by ``mode``."""
    return decimal.Decimal(float(x)).quantize(
        decimal.Decimal(1).scaleb(-_decimals(text)), rounding=_MODES[mode]
    )


def _modes(rule: str) -> tuple[str, ...]:
    return ("round", "truncate") if rule == "either" else (rule,)


def _prints_as(x: float, text: str, rule: str) -> bool:
    """Whether ``x`` put through ``rule`` to the decimals of ``text`` is the printed value."""
    return any(_digits(x, text, m) == decimal.Decimal(text) for m in _modes(rule))


def _shown(x: float, text: str, rule: str) -> str:
    """What ``rule`` makes of ``x`` at the printed decimals: '1.03', or '2.44 or 2.43'."""
    return " or ".join(dict.fromkeys(str(_digits(x, text, m)) for m in _modes(rule)))


def _more(x: float, text: str) -> str:
    """``x`` with three decimals more than ``text`` prints: where the rounding edge lies."""
    return f"{x:.{_decimals(text) + 3}f}"


def _grid_step(table: int) -> float:
    """The finest radius resolution a table prints (Table 7's 104.7 m needs 0.1 m)."""
    rows = [row for row in PRINTED[table].values() if row is not None]
    return 10.0 ** -max(_decimals(row[2]) for row in rows)


def _limits(params) -> tuple[float, float]:
    return params["obstacle_radius"], params["a_max_g"] * geometry.G0


def _at_printed_radius(table: int) -> dict[str, np.ndarray]:
    """The exact values the thesis's digits come from, row by row (NaN: "No Solution").

    The bounds and the radius from Eqs. 6.13-6.14, the accelerations and L from Eqs. 3.6,
    4.8 and 6.14 at the radius the thesis prints.
    """
    params, data, _, v, dd = _tables(table)
    ro, a_max = _limits(params)
    has = np.array([row is not None for row in data.values()])
    out = {q: np.full(len(data), np.nan) for q in _COLS}
    bounds = geometry.radius_bounds.named(v[has], dd[has], ro, a_max)
    best = optimize_radius_batch(v[has], dd[has], ro, a_max, method="closed_form")
    rs = np.array([float(row[2]) for row in data.values() if row is not None])
    a_lat = np.asarray(geometry.maneuver.named(v[has], dd[has], rs)["a_lat"])
    out["r_min"][has], out["r_max"][has] = bounds["r_min"], bounds["r_max"]
    out["r_sphere"][has] = best["r_sphere"].to_numpy()
    out["a_region2_g"][has] = a_lat[:, 1] / geometry.G0
    out["a_region13_g"][has] = a_lat[:, 0] / geometry.G0
    out["cost_g2"][has] = geometry.pointwise_cost(v[has], dd[has], rs) / geometry.G0**2
    return out


def printed_rounding(table: int) -> pd.DataFrame:
    """How the thesis turned each column of Table 5 or 7 into its printed digits.

    Parameters
    ----------
    table : {5, 7}
        The result table.

    Returns
    -------
    pandas.DataFrame
        Indexed by :data:`QUANTITIES` (``quantity``), with columns

        - ``rule``: one of :data:`ROUNDINGS`, the rule :func:`reproduce_table` applies to
          our value of that column;
        - ``source``: the exact value the printed digits are compared with;
        - ``rounded``, ``truncated``: the rows (tuples of the table's parameter) whose printed
          digits only rounding half up, or only truncation, of the exact value gives;
        - ``unexplained``: the rows whose printed digits the rule does not give.

    Raises
    ------
    InvalidParameterError
        For a table other than 5 or 7.

    Notes
    -----
    The bounds are ``ceil(R_min)`` and ``floor(R_max)`` of Eq. 6.13 by what they are, the
    smallest and largest radius of the thesis's 1 m grid inside the admissible range. For the
    other columns the printed digits are compared with an exact value: the radius with the
    optimum of Eq. 6.14 (a grid's optimum is its radius nearest the continuous one), the
    accelerations and L with Eqs. 3.6, 4.8 and 6.14 at the radius the thesis prints (what its
    direct experimentation evaluated). A column whose rows show rounding and never truncation
    (a row where only rounding gives the printed digits, none where only truncation does)
    rounds; the reverse truncates; a column with rows of both kinds, or with neither kind,
    is ``"either"``: a value agrees there when its rounded or its truncated digits are the
    printed ones. Table 5 has rows of both kinds in every acceleration column and in L (its
    dd = 200 m row truncates 4.9877 g to 4.98, its dd = 500-1000 m rows round); Table 7
    rounds ``a_region2_g`` and L and mixes ``a_region13_g``.

    Examples
    --------
    >>> from ccm_opt.studies.thesis import printed_rounding
    >>> rules = printed_rounding(7)
    >>> rules["rule"].to_dict()  # doctest: +NORMALIZE_WHITESPACE
    {'r_min': 'ceil', 'r_max': 'floor', 'r_sphere': 'round', 'a_region2_g': 'round',
     'a_region13_g': 'either', 'cost_g2': 'round'}
    >>> rules.loc["a_region13_g", "truncated"], rules.loc["a_region13_g", "unexplained"]
    ((50,), (30,))
    """
    _, data, _, _, _ = _tables(table)
    exact = _at_printed_radius(table)
    rows = []
    for j, q in enumerate(_COLS):
        rounded, truncated, evidence = [], [], []
        for i, (key, row) in enumerate(data.items()):
            if row is None:
                continue
            by_round = _prints_as(exact[q][i], row[j], "round")
            by_trunc = _prints_as(exact[q][i], row[j], "truncate")
            evidence.append((key, row[j], exact[q][i]))
            if by_round and not by_trunc:
                rounded.append(key)
            elif by_trunc and not by_round:
                truncated.append(key)
        if q in _RULE_OF_BOUND:
            rule = _RULE_OF_BOUND[q]
        elif rounded and not truncated:
            rule = "round"
        elif truncated and not rounded:
            rule = "truncate"
        else:
            rule = "either"
        unexplained = tuple(k for k, text, x in evidence if not _prints_as(x, text, rule))
        rows.append(
            {
                "rule": rule,
                "source": _SOURCE[q],
                "rounded": tuple(rounded),
                "truncated": tuple(truncated),
                "unexplained": unexplained,
            }
        )
    return pd.DataFrame(rows, index=pd.Index(_COLS, name="quantity"))


def _edges(text: str) -> tuple[float, float]:
    """``[lo, hi)``: the positive values whose rounded or truncated digits are ``text``."""
    p, h = float(text), 10.0 ** -_decimals(text)
    return p - h / 2, p + h


def _radii_printing(v: float, dd: float, a2_text: str, a13_text: str):
    """The radii whose region-2 and region-1/3 accelerations print as the given texts.

    Returns ``((lo, hi) for a_region2, (lo, hi) for a_region13)`` [m], the ends open or
    closed as derived below; a radius gives both texts when it lies in both intervals.

    Notes
    -----
    A positive value prints as ``P`` to ``d`` decimals, rounded half up or truncated, iff it
    lies in ``[P - h/2, P + h)``, ``h = 10**-d``. ``a_region2 = V**2/R`` (Eq. 3.6) falls as R
    grows, so it prints as P2 iff ``V**2/hi < R <= V**2/lo`` (in SI units): the region-2
    radius bound of Eq. 6.9 with ``a_max`` at the interval's edges. ``a_region13 = V**2/R2``
    with ``R2 = (dd**2 - R**2)/(2R)`` (Eq. 4.8) grows with R, so it prints as P13 iff
    ``R_max13(lo) <= R < R_max13(hi)``, with ``R_max13(a) = -V**2/a + sqrt((V**2/a)**2 +
    dd**2)`` the region-1/3 bound of Eqs. 6.10 and 6.13 at the limit ``a``.
    """
    lo2, hi2 = (e * geometry.G0 for e in _edges(a2_text))
    lo13, hi13 = (e * geometry.G0 for e in _edges(a13_text))
    b = geometry.radius_bounds.named
    region2 = (
        float(b(v, dd, 0.0, hi2)["r_min_region2"]),
        float(b(v, dd, 0.0, lo2)["r_min_region2"]),
    )
    region13 = (
        float(b(v, dd, 0.0, lo13)["r_max_region13"]),
        float(b(v, dd, 0.0, hi13)["r_max_region13"]),
    )
    return region2, region13


def reproduce_table(table: int, method: str = "kkt") -> pd.DataFrame:
    """Tables 5 and 7 of the thesis next to ccm_opt's solution, cell by cell.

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
        Indexed by the table's varying parameter. Columns are a two-level index. For each of
        :data:`QUANTITIES`: ``(quantity, "thesis")`` the printed value, ``(quantity,
        "ours")`` ours, ``(quantity, "delta")`` ours minus the thesis's, ``(quantity,
        "agrees")`` whether ours, put through the column's rule of :func:`printed_rounding`
        to the decimals the thesis prints in that cell, is the printed value, and
        ``(quantity, "reason")`` a code of :data:`REASONS` where it is not (a Categorical,
        ``""`` where it agrees). Then ``("solution", "thesis" | "ours")`` (False for "No
        Solution"), ``("agrees", "")`` (every cell of the row agrees, "No Solution" with "No
        Solution") and ``("note", "")``: the figures behind each disagreeing cell. The
        bounds are shown as the thesis tabulates them, ``ceil(R_min)`` and ``floor(R_max)``:
        the whole metres inside the admissible range.

    Raises
    ------
    InvalidParameterError
        For a table other than 5 or 7, or an unknown method.

    Notes
    -----
    The reasons are tried in this order. For an acceleration or L whose printed digits do
    not follow from the thesis's own radius (:func:`printed_rounding`'s ``unexplained``):
    ``"typo"`` when no radius gives the row's two printed accelerations together (the radii
    that give each are intervals in closed form, Eqs. 3.6, 4.8 and 6.9-6.13 with ``a_max`` at
    the edges of the printed digits), ``"not_from_radius"`` otherwise. Then ``"on_bound"``
    when our optimum sits on R_min or R_max (Table 5's dd = 200 m: R_min = V^2/a_max =
    114.72 m, lambda_1 > 0, where ``a_region2 = a_max`` = 5.00 g, while the thesis prints
    4.98 g, the truncated value at its grid's 115 m); ``"thesis_grid"`` when the grid of
    the thesis's resolution (1 m, or 0.1 m for Table 7) has its optimum of Eq. 6.14 at
    another radius than the printed one; ``"printed_radius"`` when our radius gives the
    printed radius; ``"unexplained"`` otherwise, and for a bound the equations do not give.
    ``"solution"`` marks every cell of a row where only one side has a solution.

    Examples
    --------
    >>> import ccm_opt
    >>> t7 = ccm_opt.reproduce_table(7)
    >>> bool(t7.loc[70, ("agrees", "")])
    True
    >>> t7.loc[30, ("a_region13_g", "reason")]
    'typo'
    """
    check_choice("method", method, METHODS)
    params, data, key, v, dd = _tables(table)
    ro, a_max = _limits(params)
    step = _grid_step(table)
    rounding = printed_rounding(table)
    rules = rounding["rule"].to_dict()
    at_thesis = _at_printed_radius(table)
    sol = optimize_radius_batch(
        v, dd, ro, a_max, method=method, **({"grid_step": step} if method == "grid" else {})
    )
    own_grid = optimize_radius_batch(v, dd, ro, a_max, method="grid", grid_step=step)
    exact = {
        "r_min": sol["r_min"].to_numpy(),
        "r_max": sol["r_max"].to_numpy(),
        "r_sphere": sol["r_sphere"].to_numpy(),
        "a_region2_g": sol["a_region2"].to_numpy() / geometry.G0,
        "a_region13_g": sol["a_region13"].to_numpy() / geometry.G0,
        "cost_g2": sol["cost"].to_numpy() / geometry.G0**2,
    }
    ours = dict(exact, r_min=np.ceil(exact["r_min"]), r_max=np.floor(exact["r_max"]))
    feasible = sol["feasible"].to_numpy()
    rows = []
    for i, (param, printed) in enumerate(data.items()):
        row, reasons = {}, {}
        for j, q in enumerate(_COLS):
            t = math.nan if printed is None else float(printed[j])
            o = float(ours[q][i]) if feasible[i] else math.nan
            row[(q, "thesis")], row[(q, "ours")], row[(q, "delta")] = t, o, o - t
            if printed is None or not feasible[i]:
                reason = "" if (printed is None) == (not feasible[i]) else "solution"
            elif _prints_as(exact[q][i], printed[j], rules[q]):
                reason = ""
            elif q in _ACCELERATIONS and param in rounding.loc[q, "unexplained"]:
                r2_, r13_ = _radii_printing(v[i], dd[i], printed[3], printed[4])
                reason = (
                    "typo" if max(r2_[0], r13_[0]) > min(r2_[1], r13_[1]) else ("not_from_radius")
                )
            elif q in _RULE_OF_BOUND:
                reason = "unexplained"
            elif sol["active"].iloc[i] in ("lower", "upper"):
                reason = "on_bound"
            elif not math.isclose(own_grid["r_sphere"].iloc[i], float(printed[2])):
                reason = "thesis_grid"
            elif _prints_as(exact["r_sphere"][i], printed[2], rules["r_sphere"]):
                reason = "printed_radius"
            else:
                reason = "unexplained"
            row[(q, "agrees")], row[(q, "reason")] = not reason, reason
            if reason:
                reasons.setdefault(reason, []).append(q)
        row[("solution", "thesis")] = printed is not None
        row[("solution", "ours")] = bool(feasible[i])
        row[("agrees", "")] = not reasons
        context = dict(
            i=i,
            printed=printed,
            sol=sol.iloc[i],
            exact=exact,
            rules=rules,
            at_thesis=at_thesis,
            own_grid=float(own_grid["r_sphere"].iloc[i]),
            step=step,
            v=float(v[i]),
            dd=float(dd[i]),
        )
        row[("note", "")] = "; ".join(
            _note(reason, quantities, **context) for reason, quantities in reasons.items()
        )
        rows.append(row)
    out = pd.DataFrame(rows, index=pd.Index(list(data), name=key))
    out.columns = pd.MultiIndex.from_tuples(out.columns)
    for q in _COLS:
        out[(q, "reason")] = pd.Categorical(out[(q, "reason")], categories=["", *REASONS])
    return out


def _note(
    reason, quantities, *, i, printed, sol, exact, rules, at_thesis, own_grid, step, v, dd
) -> str:
    """The figures behind the cells of one row that disagree for one reason."""
    names = ", ".join(quantities)
    if reason == "solution":
        said = "no solution" if printed is None else "a solution"
        ours = ": ".join(str(sol[k]) for k in ("status", "detail") if sol[k])
        return f"{names} ({reason}): the thesis reports {said}; ours: {ours}"
    col = {q: _COLS.index(q) for q in _COLS}
    rs_text = printed[2]

    def at_radius(qs):
        return ", ".join(
            f"{q} = {_more(at_thesis[q][i], printed[col[q]])} "
            f"({_shown(at_thesis[q][i], printed[col[q]], rules[q])}"
            f", printed {printed[col[q]]})"
            for q in qs
            if q in _ACCELERATIONS
        )

    def ours_gives(qs):
        return ", ".join(
            f"{q} = {_more(exact[q][i], printed[col[q]])} "
            f"({_shown(exact[q][i], printed[col[q]], rules[q])}"
            f", printed {printed[col[q]]})"
            for q in qs
        )

    if reason in ("typo", "not_from_radius"):
        (lo2, hi2), (lo13, hi13) = _radii_printing(v, dd, printed[3], printed[4])
        text = (
            f"{names} ({reason}): at the thesis's own r_sphere = {rs_text} m the equations "
            f"give {at_radius(quantities)}; a_region2 prints as {printed[3]} for r_sphere in "
            f"{lo2:.2f}-{hi2:.2f} m and a_region13 as {printed[4]} for {lo13:.2f}-{hi13:.2f} m "
            "(rounded or truncated)"
        )
        if reason == "typo":
            return text + ": no radius gives both, so the printed value is likely a misprint"
        return text + f": radii {max(lo2, lo13):.2f}-{min(hi2, hi13):.2f} m give both"
    if reason == "on_bound":
        bound = "R_min" if sol["active"] == "lower" else "R_max"
        return (
            f"{names} ({reason}): ours is the optimum on the bound {bound} = "
            f"{sol['r_sphere']:.2f} m, where {ours_gives(quantities)}; the thesis prints the "
            f"values at its grid's r_sphere = {rs_text} m, where the equations give "
            f"{at_radius(quantities)}"
        )
    if reason == "thesis_grid":
        cost = geometry.pointwise_cost(v, dd, np.array([own_grid, float(rs_text)]))
        cost = np.asarray(cost).ravel() / geometry.G0**2
        text = (
            f"{names} ({reason}): the thesis prints r_sphere = {rs_text} m, but on its own "
            f"{step:g} m grid L (Eq. 6.14) is least at {own_grid:g} m: {cost[0]:.5f} g^2 "
            f"against {cost[1]:.5f} g^2 at {rs_text} m (ours: r_sphere = "
            f"{exact['r_sphere'][i]:.2f} m)"
        )
        shown = at_radius(quantities)
        return text + (f"; at {rs_text} m the equations give {shown}" if shown else "")
    if reason == "printed_radius":
        return (
            f"{names} ({reason}): at the thesis's r_sphere = {rs_text} m the equations give "
            f"{at_radius(quantities)}; at ours, {exact['r_sphere'][i]:.3f} m ({rs_text} m to "
            f"the printed digits), {ours_gives(quantities)}"
        )
    return f"{names} ({reason}): ours gives {ours_gives(quantities)}"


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
    bound R_min, while the thesis cost balances both accelerations at 0.523464 dd. On Table
    5's grid the saving grows from 21 % (dd = 300 m) to 37 % (dd = 1000 m); at dd = 200 m the
    thesis's radius is R_min too, and the saving is 0.

    Examples
    --------
    >>> from ccm_opt.studies.thesis import compare_objectives
    >>> saving = 100 * compare_objectives(5)[("energy_saving", "")]
    >>> [round(saving[dd]) for dd in (200, 300, 1000)]
    [0, 21, 37]
    """
    params, data, key, v, dd = _tables(table)
    a_max = params["a_max_g"] * geometry.G0
    choices = {"thesis": None, "energy": None}
    if time_weight is not None:
        choices["energy_time"] = time_weight
    out = {}
    for objective, weight in choices.items():
        sol = optimize_radius_batch(
            v, dd, params["obstacle_radius"], a_max, objective=objective, time_weight=weight
        )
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
            scenario = study_scenario(
                speed, distance, params["obstacle_radius"], params["a_max_g"]
            )
            energy = compare_with_optimal(scenario, **options)["energy"]
            row = {f"energy_{k}": energy[k] for k in ("ccm_thesis", "ccm_energy", "optimal")}
        rows.append(row)
    out = pd.DataFrame(rows, index=pd.Index(list(data), name=key))
    for k in ("ccm_thesis", "ccm_energy"):
        out[f"ratio_{k}"] = out[f"energy_{k}"] / out["energy_optimal"]
    return out


def study_scenario(
    speed: float,
    detection_distance: float,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    r_sphere="optimal",
):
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


def fly_study_cases(
    speeds, detection_distances, obstacle_radius: float = 50.0, a_max_g: float = 5.0
) -> list[Trajectory]:
    """Fly the avoidance-zone study's encounters at the optimal radius (Figs. 29-34).

    Parameters
    ----------
    speeds, detection_distances : sequence of float
        V [m/s] and dd [m] of each case, paired (the same length).
    obstacle_radius, a_max_g : float, default 50, 5
        r_obstacle [m] and a_max [g] (Tables 4 and 6).

    Returns
    -------
    list of Trajectory
        ``simulate(study_scenario(V, dd, ...), dt=2 dd / V / 400)`` for each case, in order
        (what the figures of :mod:`ccm_opt.plots.study_figures` draw).

    Raises
    ------
    InvalidParameterError
        For a case without an admissible radius, and every check of ``simulate``.
    ValueError
        For sequences of different lengths.

    Examples
    --------
    >>> from ccm_opt.studies.thesis import fly_study_cases
    >>> (traj,) = fly_study_cases([75.0], [300.0])
    >>> round(traj.r_sphere, 2)
    157.04
    """
    out = []
    for v, dd in zip(speeds, detection_distances, strict=True):
        sc = study_scenario(v, dd, obstacle_radius, a_max_g)
        out.append(simulate(sc, dt=2 * dd / v / 400))
    return out


@dataclass(frozen=True)
class RadiusCurves:
    """Table 5 or 7 solved on a fine grid (Eqs. 6.13-6.14).

    Attributes
    ----------
    table : int
        5 (over the detection distance) or 7 (over the speed).
    x : ndarray
        The grid of the table's parameter (dd [m] or V [m/s]).
    solutions : pandas.DataFrame
        :func:`~ccm_opt.optimize.radius.optimize_radius_batch` at each point of ``x``.
    """

    table: int
    x: np.ndarray
    solutions: pd.DataFrame


def radius_curves(table: int = 5, n_points: int = 181) -> RadiusCurves:
    """Solve Table 5 or 7's radius problem on a fine grid of its parameter (Eqs. 6.13-6.14).

    Parameters
    ----------
    table : {5, 7}, default 5
        Table 5 (detection distance 100-1000 m at 75 m/s) or Table 7 (speed 20-100 m/s at
        dd = 200 m), with Tables 4 and 6's r_obstacle = 50 m and a_max = 5 g.
    n_points : int, default 181
        Points of the grid, solved in one batch.

    Returns
    -------
    RadiusCurves

    Raises
    ------
    InvalidParameterError
        For a table other than 5 or 7.

    Examples
    --------
    >>> from ccm_opt.studies.thesis import radius_curves
    >>> curves = radius_curves(7, n_points=9)
    >>> curves.x[0], len(curves.solutions)
    (np.float64(20.0), 9)
    """
    if table not in (5, 7):
        raise InvalidParameterError("table", table, "the result tables are 5 and 7")
    p = TABLE4 if table == 5 else TABLE6
    key = "detection_distance" if table == 5 else "speed"
    x = np.linspace(p[key][0], p[key][-1], n_points)
    a_max = p["a_max_g"] * geometry.G0
    if table == 5:
        sol = optimize_radius_batch(p["speed"], x, p["obstacle_radius"], a_max)
    else:
        sol = optimize_radius_batch(x, p["detection_distance"], p["obstacle_radius"], a_max)
    return RadiusCurves(table, x, sol)


def radius_optima(
    speed: float = 75.0,
    detection_distance: float = 300.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    objectives=("thesis", "energy"),
) -> dict:
    """The optimal radius of one encounter under each objective (Eqs. 6.8, 6.14).

    Parameters
    ----------
    speed, detection_distance, obstacle_radius, a_max_g : float
        V [m/s], dd [m], r_obstacle [m], a_max [g].
    objectives : sequence of str, default ("thesis", "energy")
        Objectives of :func:`~ccm_opt.optimize.radius.optimize_radius`.

    Returns
    -------
    dict of str to RadiusSolution
        By objective, in order.

    Raises
    ------
    InvalidParameterError
        For every check of :func:`~ccm_opt.optimize.radius.optimize_radius`.

    Examples
    --------
    >>> from ccm_opt.studies.thesis import radius_optima
    >>> {k: round(s.r_sphere, 1) for k, s in radius_optima().items()}
    {'thesis': 157.0, 'energy': 114.7}
    """
    a_max = a_max_g * geometry.G0
    return {
        objective: optimize_radius(
            speed, detection_distance, obstacle_radius, a_max, objective=objective
        )
        for objective in objectives
    }


@dataclass(frozen=True)
class JointLandscape:
    """The fixed-speed optima over the speed range and the joint optimum (Sec. 6.4.2).

    Attributes
    ----------
    speeds : ndarray
        The speed grid [m/s].
    solutions : pandas.DataFrame
        :func:`~ccm_opt.optimize.radius.optimize_radius_batch` at each speed.
    joint : SpeedRadiusSolution
        :func:`~ccm_opt.optimize.joint.optimize_speed_and_radius` (Eq. 6.22).
    """

    speeds: np.ndarray
    solutions: pd.DataFrame
    joint: SpeedRadiusSolution


def joint_landscape(
    detection_distance: float = 200.0,
    obstacle_radius: float = 50.0,
    a_max_g: float = 5.0,
    v_stall: float = 20.0,
    v_max: float = 200.0,
    n: int = 161,
) -> JointLandscape:
    """Solve the radius at each speed and the joint speed-radius problem (Eq. 6.22).

    Parameters
    ----------
    detection_distance, obstacle_radius, a_max_g : float
        dd [m], r_obstacle [m], a_max [g].
    v_stall, v_max : float
        The speed limits [m/s] (the thesis's 20 and 200).
    n : int, default 161
        Speeds of the grid.

    Returns
    -------
    JointLandscape

    Raises
    ------
    InvalidParameterError
        For every check of the two solvers.

    Examples
    --------
    >>> from ccm_opt.studies.thesis import joint_landscape
    >>> round(joint_landscape(n=5).joint.speed, 1)  # the optimum is on V_stall
    20.0
    """
    a_max = a_max_g * geometry.G0
    v = np.linspace(v_stall, v_max, n)
    sol = optimize_radius_batch(v, detection_distance, obstacle_radius, a_max)
    joint = optimize_speed_and_radius(detection_distance, obstacle_radius, a_max, v_stall, v_max)
    return JointLandscape(v, sol, joint)


def speed_optima(speeds, detection_distance: float, obstacle_radius: float, a_max: float) -> dict:
    """Ipopt's radius under the thesis cost (Eq. 6.14) at each speed.

    Parameters
    ----------
    speeds : sequence of float
        V [m/s].
    detection_distance, obstacle_radius : float
        dd [m], r_obstacle [m].
    a_max : float
        The lateral-acceleration limit [m/s^2].

    Returns
    -------
    dict of float to RadiusSolution
        :func:`~ccm_opt.optimize.radius.optimize_radius` by speed, in order (the stars of
        :func:`~ccm_opt.plots.plot_experiment_vs_ipopt`, an
        :class:`~ccm_opt.studies.experiment.ExperimentResult`'s speeds ascending).

    Raises
    ------
    InvalidParameterError
        For every check of :func:`~ccm_opt.optimize.radius.optimize_radius`.

    Examples
    --------
    >>> from ccm_opt import G0
    >>> from ccm_opt.studies.thesis import speed_optima
    >>> optima = speed_optima([40.0, 60.0], 200.0, 50.0, 5 * G0)
    >>> {v: round(s.r_sphere, 1) for v, s in optima.items()}
    {40.0: 104.7, 60.0: 104.7}
    """
    return {
        speed: optimize_radius(speed, detection_distance, obstacle_radius, a_max)
        for speed in speeds
    }
