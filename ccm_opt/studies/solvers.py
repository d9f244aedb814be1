"""Ipopt against SQP on the thesis's tables: the NLP methods of Sec. 6.3 side by side.

Sec. 6.3 of the thesis surveys the methods for a constrained NLP (penalty and barrier methods,
quadratic programming, gradient projection, sequential quadratic programming) before it
solves the radius problem of Sec. 6.4.1. ccm_opt solves that problem with Ipopt (a barrier,
interior-point method) by default, and with CasADi's ``sqpmethod`` (SQP, its QP subproblems
solved by the active-set solver ``qrqp``) on request: :func:`compare_solvers` runs both on
every row of Table 5 or Table 7 and puts their answers, iterations, statuses, certificates and
times side by side, with the closed form as the reference.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from .._validation import whole_number
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..optimize.radius import optimize_radius
from ..optimize.results import status_categorical
from .thesis import TABLE4, TABLE6

__all__ = ["SOLVERS", "compare_solvers"]

SOLVERS = ("ipopt", "sqpmethod")
"""The NLP solvers compared, in the order of the table's columns."""


def _rows(table):
    """(name of the varied column, [(speed, detection distance)], obstacle radius, a_max)."""
    if isinstance(table, bool) or table not in (5, 7):
        raise InvalidParameterError(
            "table", table, "the thesis's result tables are 5 (detection distance) and 7 (speed)"
        )
    if table == 5:
        p = TABLE4
        cases = [(p["speed"], float(dd)) for dd in p["detection_distance"]]
        return "detection_distance", cases, p["obstacle_radius"], p["a_max_g"] * G0
    p = TABLE6
    cases = [(float(v), p["detection_distance"]) for v in p["speed"]]
    return "speed", cases, p["obstacle_radius"], p["a_max_g"] * G0


def compare_solvers(table: int = 5, repeats: int = 5) -> pd.DataFrame:
    """Ipopt and SQP on every row of Table 5 or 7 (Sec. 6.3 methods, Sec. 6.4.1 problem).

    Each row's radius problem (the thesis's cost, Eq. 6.14, under Eqs. 6.9-6.11) is solved
    on its own by :func:`~ccm_opt.optimize.radius.optimize_radius` with ``method="kkt"`` and
    each solver, and by ``method="closed_form"`` for reference.

    Parameters
    ----------
    table : {5, 7}, default 5
        Table 5 (V = 75 m/s, dd = 100-1000 m) or Table 7 (dd = 200 m, V = 20-100 m/s), with
        the parameters of Tables 4 and 6 (obstacle radius 50 m, 5 g).
    repeats : int, default 5
        Timed calls per row and solver (after one untimed call that builds the solver).

    Returns
    -------
    pandas.DataFrame
        One row per row of the table, with the columns: the varied input (``detection_distance``
        or ``speed`` [m/s or m]); ``r_sphere_closed_form`` [m]; for each solver ``s`` of
        :data:`SOLVERS`: ``r_sphere_s`` [m], ``iterations_s`` (the solver's iterations),
        ``status_s`` (a Categorical of :data:`~ccm_opt.optimize.results.STATUSES`),
        ``kkt_s`` (the certificate's largest residual, dimensionless) and ``seconds_s`` (the
        median time of one ``optimize_radius`` call, the same run for both solvers); then
        ``difference`` (SQP's radius minus Ipopt's [m]), ``multiplier_difference`` (the
        largest difference of the multipliers of Eqs. 6.9-6.11, relative to the largest
        multiplier) and ``time_ratio`` (SQP's time over Ipopt's). Infeasible rows have NaN
        radii, 0 iterations and ``"Infeasible_Limits"`` for both solvers.

    Raises
    ------
    InvalidParameterError
        For a table other than 5 or 7, or ``repeats`` below 1.

    Notes
    -----
    Both solvers stop at the radius problem's tolerance (Ipopt's ``tol=1e-6``, SQP's
    ``tol_du=tol_pr=1e-6``, on the scaled problem) and the same projected-Newton polish
    follows, so the radii agree to rounding. Times depend on the machine; only their ratio,
    measured in the same run, means something.

    Examples
    --------
    >>> from ccm_opt.studies.solvers import compare_solvers
    >>> df = compare_solvers(7, repeats=1)
    >>> df[["speed", "r_sphere_ipopt", "r_sphere_sqpmethod"]].round(2).head(2)
       speed  r_sphere_ipopt  r_sphere_sqpmethod
    0   20.0          104.69              104.69
    1   30.0          104.69              104.69
    >>> float(df["difference"].abs().max()) < 1e-9, df["status_sqpmethod"].iloc[-1]
    (True, 'Infeasible_Limits')
    """
    whole_number("repeats", repeats, minimum=1)
    key, cases, ro, am = _rows(table)
    rows = []
    for v, dd in cases:
        row = {key: v if key == "speed" else dd}
        closed = optimize_radius(v, dd, ro, am, method="closed_form")
        row["r_sphere_closed_form"] = closed.r_sphere
        mults = {}
        for solver in SOLVERS:
            sol = optimize_radius(v, dd, ro, am, solver=solver)  # builds and caches the solver
            seconds = []
            for _ in range(int(repeats)):
                start = time.perf_counter()
                optimize_radius(v, dd, ro, am, solver=solver)
                seconds.append(time.perf_counter() - start)
            row[f"r_sphere_{solver}"] = sol.r_sphere
            row[f"iterations_{solver}"] = sol.iterations
            row[f"status_{solver}"] = sol.status
            row[f"kkt_{solver}"] = sol.kkt.max_residual
            row[f"seconds_{solver}"] = float(np.median(seconds))
            m = sol.multipliers
            mults[solver] = np.array([m.a_region2, m.a_region13, m.obstacle, m.detection])
        first, second = SOLVERS
        row["difference"] = row[f"r_sphere_{second}"] - row[f"r_sphere_{first}"]
        scale = np.max(np.abs(mults[first]))
        gap = np.max(np.abs(mults[second] - mults[first]))
        row["multiplier_difference"] = float(gap / scale) if scale > 0 else float(gap)
        row["time_ratio"] = row[f"seconds_{second}"] / row[f"seconds_{first}"]
        rows.append(row)
    frame = pd.DataFrame(rows)
    for solver in SOLVERS:
        frame[f"status_{solver}"] = status_categorical(frame[f"status_{solver}"])
    return frame
