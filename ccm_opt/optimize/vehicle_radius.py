"""The avoidance radius for a vehicle that lags: the lag's clearance loss as a constraint.

The radius problem of Sec. 6.4.1 (:mod:`~ccm_opt.optimize.radius`) assumes the ideal point
mass. A vehicle whose lateral acceleration lags the command by an effective delay ``lead``
(:mod:`~ccm_opt.sim.dynamic_models`) flies the thesis's law ``V lead sin(chi1)`` inside the
sphere it plans (:data:`~ccm_opt.models.lag.lag_clearance_loss`). Sized for that vehicle the
obstacle constraint (6.11) becomes one on the sphere actually kept:

    minimize    cost(R_sphere)                                    (Eq. 6.14 or 6.8)
    subject to  V**2 / R_sphere <= a_max                          (6.9)
                V**2 / R2(dd, R_sphere) <= a_max                  (6.10)
                r_obstacle <= R_sphere - V lead sin(chi1)         (6.11 with the lag's loss)
                R_sphere <= dd                                    (6.11)

solved by Ipopt on the one variable, with the multipliers of the four constraints and the
KKT stationarity residual. With ``lead = 0`` it is the thesis's problem, and gives
:func:`~ccm_opt.optimize.radius.optimize_radius`'s answer.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._casadi import default_options
from .._validation import real_number
from ..errors import InvalidParameterError
from ..models import geometry
from ..models.lag import lag_clearance_loss
from ..models.objectives import OBJECTIVES

__all__ = ["VEHICLE_CONSTRAINTS", "VehicleRadiusSolution", "optimize_radius_for_vehicle"]

VEHICLE_CONSTRAINTS = ("a_region2", "a_region13", "obstacle_lagged", "detection")
"""The constraints of the vehicle's radius problem, in the order of its multipliers."""

IPOPT_DEFAULTS = {"tol": 1e-12, "constr_viol_tol": 1e-12, "bound_relax_factor": 0.0}
"""Ipopt options of the lagging vehicle's radius NLP (silence comes from the registry,
:data:`~ccm_opt._casadi.NLP_SOLVERS`)."""

_KKT_TOL = 1e-6


@dataclass(frozen=True)
class VehicleRadiusSolution:
    """The avoidance radius for a lagging vehicle, with its multipliers.

    Attributes
    ----------
    speed, detection_distance, obstacle_radius, a_max, lead : float
        The case [m/s, m, m, m/s^2, s].
    objective : str
        ``"thesis"`` or ``"energy"``.
    r_sphere : float
        The optimal avoidance radius [m] (NaN when infeasible).
    cost : float
        The objective there.
    feasible : bool
        Whether every constraint holds.
    status : str
        Ipopt's return status, or ``"Infeasible_Limits"``.
    kept : float
        The sphere the lagging vehicle keeps, ``R_sphere - V lead sin(chi1)`` [m].
    multipliers : dict of str to float
        Of :data:`VEHICLE_CONSTRAINTS` (non-negative; ``obstacle_lagged`` prices the lag).
    stationarity : float
        ``|dcost/dx + sum_i mu_i dg_i/dx|`` with ``x = R_sphere / dd``, relative to the cost.
    """

    speed: float
    detection_distance: float
    obstacle_radius: float
    a_max: float
    lead: float
    objective: str
    r_sphere: float
    cost: float
    feasible: bool
    status: str
    kept: float
    multipliers: dict
    stationarity: float

    def __repr__(self) -> str:
        return (
            f"VehicleRadiusSolution(r_sphere={self.r_sphere:.6g}, kept={self.kept:.6g}, "
            f"lead={self.lead:g}, status={self.status!r})"
        )


@functools.lru_cache(maxsize=8)
def _problem(objective: str):
    """The NLP in ``x = R_sphere / dd``, parameters ``[V, dd, r_obstacle, a_max, lead]``."""
    x, p = ca.SX.sym("x"), ca.SX.sym("p", 5)
    v, dd, ro, am, lead = (p[k] for k in range(5))
    rs = x * dd
    cost = OBJECTIVES[objective].casadi(v, dd, rs, 0.0)
    loss = lag_clearance_loss.casadi(v, lead, dd, rs, 0.0)[0]
    rr = geometry.r2.casadi(dd, rs, 0.0)
    g = ca.vertcat(v**2 / rs - am, v**2 / rr - am, ro - (rs - loss), rs - dd)
    scale = ca.vertcat(am, am, dd, dd)
    solver = ca.nlpsol(
        "vehicle_radius",
        "ipopt",
        {"x": x, "p": p, "f": cost, "g": g / scale},
        default_options("ipopt", IPOPT_DEFAULTS),
    )
    parts = ca.Function(
        "parts", [x, p], [cost, ca.gradient(cost, x), g, ca.jacobian(g, x), scale, rs - loss]
    )
    return solver, parts


def optimize_radius_for_vehicle(
    speed: float,
    detection_distance: float,
    obstacle_radius: float,
    a_max: float,
    lead: float,
    objective: str = "thesis",
) -> VehicleRadiusSolution:
    """The avoidance radius that keeps the obstacle clear for a vehicle that lags (Ipopt).

    Parameters
    ----------
    speed, detection_distance, obstacle_radius, a_max : float
        As in :func:`~ccm_opt.optimize.radius.optimize_radius` [m/s, m, m, m/s^2].
    lead : float
        The vehicle's effective delay [s], >= 0: a model's ``lead``
        (:class:`~ccm_opt.sim.dynamic_models.FirstOrderLag` ``tau``, ...); 0 for the ideal point
        mass.
    objective : {"thesis", "energy"}, default "thesis"
        The cost.

    Returns
    -------
    VehicleRadiusSolution
        The radius, the sphere it keeps, the multipliers (``obstacle_lagged`` is the price of
        the lag's loss) and the KKT residual; ``feasible=False`` with
        ``status="Infeasible_Limits"`` when no radius satisfies the constraints.

    Raises
    ------
    InvalidParameterError
        For a non-positive speed, detection distance or a_max, a negative obstacle radius or
        lead, a detection distance not beyond the obstacle, or an unknown objective.

    Notes
    -----
    The lagged constraint ``R - V lead sin(chi1(R)) >= r_obstacle`` uses the first-order loss
    of :data:`~ccm_opt.models.lag.lag_clearance_loss` (on the path, ``sin(chi1) = 2 dd R /
    (dd**2 + R**2)``), exact to first order in ``lead``. The multipliers come from Ipopt on the
    scaled constraints and are rescaled to the constraints above; the stationarity residual
    is evaluated with CasADi's derivatives at the returned point.

    Examples
    --------
    >>> from ccm_opt import G0
    >>> from ccm_opt.optimize.vehicle_radius import optimize_radius_for_vehicle
    >>> ideal = optimize_radius_for_vehicle(30.0, 150.0, 40.0, 5 * G0, 0.0, "energy")
    >>> lagged = optimize_radius_for_vehicle(30.0, 150.0, 40.0, 5 * G0, 0.2, "energy")
    >>> round(ideal.r_sphere, 4), round(lagged.r_sphere, 4), round(lagged.kept, 6)
    (40.0, 43.1907, 40.0)
    >>> round(lagged.multipliers["obstacle_lagged"], 4)  # the lag's price, per metre kept
    5.7726
    """
    v = real_number("speed", speed, positive=True)
    dd = real_number("detection_distance", detection_distance, positive=True)
    ro = real_number("obstacle_radius", obstacle_radius, nonneg=True)
    am = real_number("a_max", a_max, positive=True)
    lead = real_number("lead", lead, nonneg=True)
    if objective not in ("thesis", "energy"):
        raise InvalidParameterError("objective", objective, 'must be "thesis" or "energy"')
    if dd <= ro:
        raise InvalidParameterError("detection_distance", dd, f"must exceed {ro:g}")
    solver, parts = _problem(objective)
    p = [v, dd, ro, am, lead]
    k = v * v / am
    lo = max(ro, k) / dd
    hi = (-k + math.hypot(k, dd)) / dd  # Eq. 6.13's R_max
    x0 = min(max(0.5 * (lo + hi), lo), 1.0) if hi > lo else lo
    sol = solver(x0=x0, p=p, lbx=1e-9, ubx=1.0, ubg=0.0)
    status = solver.stats()["return_status"]
    x = float(sol["x"])
    cost, grad, g, jac, scale, kept = (np.ravel(np.asarray(a, dtype=float)) for a in parts(x, p))
    mu = np.ravel(np.asarray(sol["lam_g"], dtype=float)) / scale
    mu = np.where(mu > 0, mu, 0.0)
    lam_x = float(sol["lam_x"])  # the box 0 < x <= 1 is never active at a feasible point
    feasible = bool(np.all(g <= 1e-8 * scale))
    # stationarity in x = R / dd, relative to the cost (the gradient of a dimensionless x)
    residual = abs(grad[0] + float(mu @ jac) + lam_x) / max(abs(float(cost[0])), 1e-300)
    if not feasible:
        status = "Infeasible_Limits"
    return VehicleRadiusSolution(
        speed=v,
        detection_distance=dd,
        obstacle_radius=ro,
        a_max=am,
        lead=lead,
        objective=objective,
        r_sphere=x * dd if feasible else math.nan,
        cost=float(cost[0]) if feasible else math.nan,
        feasible=feasible,
        status=status,
        kept=float(kept[0]) if feasible else math.nan,
        multipliers=dict(zip(VEHICLE_CONSTRAINTS, (float(m) for m in mu), strict=True)),
        stationarity=float(residual),
    )
