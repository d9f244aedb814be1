"""Joint optimization of the speed and the avoidance radius (thesis Sec. 6.4.2, beyond it).

The problem of Eqs. 6.22-6.34, with the acceleration limits of Eqs. 6.9-6.10 as constraints::

    minimize    cost(V, R_sphere)
    subject to  V**2 / R_sphere <= a_max,   V**2 / R2 <= a_max          (6.9, 6.10)
                r_obstacle <= R_sphere <= dd,   V_stall <= V <= V_max   (6.26-6.29)

The thesis concludes that it has "no unique solution". For its pointwise cost (Eq. 6.14),
``cost = V**4 g(R_sphere / dd) / dd**2`` grows with V at every radius, so the optimum is the
boundary point V = V_stall (lambda_3 > 0) with the radius rule of the fixed-speed problem;
the energy integral (``~ V**3``) behaves the same. Pricing time (``"energy_time"``) balances
``J ~ V**3`` against ``T ~ 1/V`` at an interior speed; :func:`pareto_front` traces energy
against time over speed. Every solution carries its multipliers, a KKT certificate and a check
that the optimum is unique (second-order sufficient conditions).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pandas as pd

from .._casadi import SymbolicFunction, interruptible, nlp_options, nlpsol
from .._validation import check_choice, positive_scalar, whole_number
from .._validation import time_weight as time_weight_of
from ..errors import InvalidParameterError
from ..models import geometry
from ..models.objectives import OBJECTIVES
from .radius import _in_range
from .results import SUCCESS, KKTCertificate, status_categorical

__all__ = [
    "JointMultipliers",
    "SpeedRadiusSolution",
    "optimize_speed_and_radius",
    "pareto_front",
]

IPOPT_DEFAULTS = {"tol": 1e-10, "bound_relax_factor": 0.0}
"""Ipopt options of the joint NLP unless overridden (silence comes from the registry,
:data:`~ccm_opt._casadi.NLP_SOLVERS`)."""

SQPMETHOD_DEFAULTS = {"tol_du": 1e-10, "tol_pr": 1e-10}
"""``sqpmethod`` options of the joint NLP unless overridden: Ipopt's ``tol`` as SQP's stopping
test (the QP solver ``qrqp`` comes from the registry)."""

NLP_DEFAULTS = {"ipopt": IPOPT_DEFAULTS, "sqpmethod": SQPMETHOD_DEFAULTS}
"""The joint problem's defaults for each solver of :data:`~ccm_opt._casadi.NLP_SOLVERS`."""
_NAMES = ("a_region2", "a_region13", "obstacle", "detection", "v_stall", "v_max")


@dataclass(frozen=True)
class JointMultipliers:
    """Multipliers of the joint problem (Eqs. 6.22 and 6.9-6.10), all non-negative.

    Attributes
    ----------
    a_region2, a_region13 : float
        Of the acceleration limits ``V**2/R_sphere <= a_max`` and ``V**2/R2 <= a_max``.
    obstacle, detection : float
        lambda_1 and lambda_2 of Eq. 6.22: ``r_obstacle <= R_sphere`` and ``R_sphere <= dd``.
    v_stall, v_max : float
        lambda_3 and lambda_4 of Eq. 6.22: ``V_stall <= V`` and ``V <= V_max``.
    """

    a_region2: float
    a_region13: float
    obstacle: float
    detection: float
    v_stall: float
    v_max: float


@dataclass(frozen=True)
class SpeedRadiusSolution:
    """Solution of the joint speed-radius problem (Sec. 6.4.2.1).

    Attributes
    ----------
    detection_distance, obstacle_radius, a_max, v_stall, v_max : float
        The problem [m, m, m/s^2, m/s, m/s].
    objective : str
        ``"thesis"``, ``"energy"`` or ``"energy_time"``.
    time_weight : float
        Price on time of ``"energy_time"`` [m^2/s^4] (0 otherwise).
    feasible : bool
        False when no speed in range admits a radius within the limits.
    status : str
        A short code of :data:`~ccm_opt.optimize.results.STATUSES`: the solver's return status,
        or ``"Infeasible_Limits"`` when no speed in range admits a radius.
    detail : str
        The case's numbers behind the status (for ``"Infeasible_Limits"``: the radii the
        limits demand at ``v_stall``); ``""`` when there is nothing to add.
    speed, r_sphere, r2 : float
        Optimal speed [m/s], avoidance radius and auxiliary radius [m].
    a_region2, a_region13 : float
        Lateral accelerations [m/s^2].
    cost, energy, duration : float
        Objective value, energy integral (Eq. 6.8) [m^2/s^3] and maneuver duration [s].
    active : tuple of str
        Names of the active constraints (as in :class:`JointMultipliers`).
    multipliers : JointMultipliers
        Multipliers of every constraint, in physical units.
    kkt : KKTCertificate
        Residuals of Eqs. 6.23-6.34 at the solution (relative, as in the radius problem).
    unique : bool
        True when the optimum is strict: either as many active constraints with positive
        multipliers as variables (the active set pins it) or a positive definite Hessian of
        the Lagrangian on the tangent space of the active constraints.
    reduced_hessian_eig : float
        Smallest eigenvalue of that reduced Hessian (NaN when the active set pins the point).
    note : str
        What the solution says about the thesis's question (the boundary optimum).
    iterations : int
        The solver's iterations (Ipopt's, or SQP's major iterations).
    """

    detection_distance: float
    obstacle_radius: float
    a_max: float
    v_stall: float
    v_max: float
    objective: str
    time_weight: float
    feasible: bool
    status: str
    detail: str
    speed: float
    r_sphere: float
    r2: float
    a_region2: float
    a_region13: float
    cost: float
    energy: float
    duration: float
    active: tuple
    multipliers: JointMultipliers
    kkt: KKTCertificate
    unique: bool
    reduced_hessian_eig: float
    note: str
    iterations: int

    @property
    def success(self) -> bool:
        """True for a feasible problem whose solve succeeded."""
        return self.feasible and self.status in SUCCESS

    def to_dict(self) -> dict:
        """Flat dictionary: multipliers as ``mu_*`` and the certificate as ``kkt_*``."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        mult, kkt = d.pop("multipliers"), d.pop("kkt")
        d["active"] = ",".join(self.active)
        d.update({f"mu_{k}": v for k, v in dataclasses.asdict(mult).items()})
        d.update({f"kkt_{k}": v for k, v in dataclasses.asdict(kkt).items()})
        return d

    def to_dataframe(self) -> pd.DataFrame:
        """One-row DataFrame of :meth:`to_dict` (``status`` a Categorical)."""
        frame = pd.DataFrame([self.to_dict()])
        frame["status"] = status_categorical(frame["status"])
        return frame

    def _repr_html_(self) -> str:
        return self.to_dataframe().T.rename(columns={0: "value"}).to_html()


@functools.cache
def _parts(objective: str) -> SymbolicFunction:
    """Cost, constraints c <= 0 (6.9, 6.10, 6.26-6.29), their derivatives and the Hessian of
    the Lagrangian with respect to z = (V, R_sphere), for given multipliers."""
    cost_fn = OBJECTIVES[objective].casadi

    def build(v, rs, dd, ro, am, vs, vm, w, mu):
        z = ca.vertcat(v, rs)
        f = cost_fn(v, dd, rs, w)
        lat = geometry.lateral_acceleration.casadi
        rr = geometry.r2.casadi(dd, rs, 0)
        c = ca.vertcat(lat(v, rs) - am, lat(v, rr) - am, ro - rs, rs - dd, vs - v, v - vm)
        lag = f + ca.dot(mu, c)
        hess = ca.hessian(lag, z)[0]
        duration = geometry.maneuver.named(v, dd, rs, 0)["total_duration"]
        energy = geometry.energy_integral.casadi(v, dd, rs, 0)
        return [f, ca.gradient(f, z), c, ca.jacobian(c, z), hess, rr, energy, duration]

    ins = [(n, 1) for n in ("v", "rs", "dd", "ro", "am", "vs", "vm", "w")] + [("mu", 6)]
    outs = [
        ("f", (1, 1)),
        ("df", (2, 1)),
        ("c", (6, 1)),
        ("dc", (6, 2)),
        ("hess", (2, 2)),
        ("r2", (1, 1)),
        ("energy", (1, 1)),
        ("duration", (1, 1)),
    ]
    return SymbolicFunction(f"joint_{objective}", ins, outs, build)


@functools.cache
def _solver(objective: str, options: tuple, solver: str = "ipopt") -> ca.Function:
    """The NLP on z = (V / V_max, R_sphere / dd); cost divided by its value at a reference."""
    cost_fn = OBJECTIVES[objective].casadi
    y, x = ca.SX.sym("y"), ca.SX.sym("x")
    p = ca.SX.sym("p", 5)  # v_max, dd, a_max, time weight, reference cost
    vm, dd, am, w, ref = (p[i] for i in range(5))
    v, rs = y * vm, x * dd
    lat = geometry.lateral_acceleration.casadi
    g = ca.vertcat(lat(v, rs), lat(v, geometry.r2.casadi(dd, rs, 0))) / am - 1
    nlp = {"x": ca.vertcat(y, x), "p": p, "f": cost_fn(v, dd, rs, w) / ref, "g": g}
    return nlpsol(f"joint_{objective}_{solver}", solver, nlp, options)


_KEYWORDS = {
    "optimize_speed_and_radius": (
        "detection_distance",
        "obstacle_radius",
        "a_max",
        "v_stall",
        "v_max",
        "objective",
        "time_weight",
        "solver",
    ),
    "pareto_front": (
        "detection_distance",
        "obstacle_radius",
        "a_max",
        "v_stall",
        "v_max",
        "n_points",
        "solver",
    ),
}


def _validate(dd, ro, am, vs, vm, objective, time_weight, options, function, solver="ipopt"):
    vals = {}
    for name, value in (
        ("detection_distance", dd),
        ("obstacle_radius", ro),
        ("a_max", am),
        ("v_stall", vs),
        ("v_max", vm),
    ):
        vals[name] = float(_in_range(name, positive_scalar(name, value)))
    if vals["detection_distance"] <= vals["obstacle_radius"]:
        raise InvalidParameterError("detection_distance", dd, f"must exceed obstacle_radius={ro}")
    if vals["v_max"] < vals["v_stall"]:
        raise InvalidParameterError("v_max", vm, f"must be at least v_stall={vs}")
    check_choice("objective", objective, OBJECTIVES)
    w = float(_in_range("time_weight", time_weight_of(objective, time_weight), allow_zero=True))
    defaults = NLP_DEFAULTS.get(solver, {}) if isinstance(solver, str) else {}
    key = nlp_options(solver, defaults, options, function=function, keywords=_KEYWORDS[function])
    return vals, w, key


def optimize_speed_and_radius(
    detection_distance: float,
    obstacle_radius: float,
    a_max: float,
    v_stall: float,
    v_max: float,
    objective: str = "thesis",
    time_weight: float | None = None,
    solver: str = "ipopt",
    **solver_options,
) -> SpeedRadiusSolution:
    """Optimal speed and avoidance radius together (Eqs. 6.22-6.34 with 6.9-6.10).

    Parameters
    ----------
    detection_distance : float
        Detection distance dd [m].
    obstacle_radius : float
        Physical obstacle radius [m] (lower bound of R_sphere, Eq. 6.26).
    a_max : float
        Lateral-acceleration limit [m/s^2].
    v_stall, v_max : float
        Speed limits of Eq. 6.12 [m/s].
    objective : {"thesis", "energy", "energy_time"}, default "thesis"
        The cost (see :mod:`ccm_opt.models.objectives`).
    time_weight : float, optional
        Price on maneuver time [m^2/s^4], required by ``"energy_time"``.
    solver : {"ipopt", "sqpmethod"}, default "ipopt"
        The NLP solver (a name of :data:`~ccm_opt._casadi.NLP_SOLVERS`): Ipopt's
        interior-point method, or CasADi's ``sqpmethod`` (sequential quadratic programming,
        Sec. 6.3, with the active-set QP solver ``qrqp``). Both stop at ``1e-10`` (Ipopt's
        ``tol``, SQP's ``tol_du`` and ``tol_pr``) and the same active-set polish follows, so
        the optimum, multipliers and certificate agree.
    **solver_options
        Passed to the solver (Ipopt's options, or ``sqpmethod``'s).

    Returns
    -------
    SpeedRadiusSolution
        The optimum with its multipliers, KKT certificate, uniqueness check and a note.

    Raises
    ------
    InvalidParameterError
        For non-positive or non-finite inputs, inputs outside
        :data:`~ccm_opt.optimize.radius.INPUT_RANGE`, ``dd <= obstacle_radius``, ``v_max <
        v_stall``, an unknown objective or solver, a missing or misplaced ``time_weight``, or
        an option value the solver rejects.
    TypeError
        For a keyword that is neither a parameter nor an option of the solver, before any
        solve.

    Notes
    -----
    Feasibility is decided before the solve: the admissible radii (Eq. 6.13) shrink as the
    speed grows, so the problem is feasible exactly when they are not empty at ``v_stall``.

    The multipliers are read from the solver's ``lam_x`` and ``lam_g``, whose sign CasADi fixes
    for every plugin (positive at an upper bound, negative at a lower one), and scaled back to
    physical units; the polish then refines them with the point.

    Examples
    --------
    >>> import ccm_opt
    >>> sol = ccm_opt.optimize_speed_and_radius(200.0, 50.0, 5 * ccm_opt.G0, 20.0, 200.0)
    >>> round(sol.speed, 6), sol.active, sol.unique
    (20.0, ('v_stall',), True)
    >>> sqp = ccm_opt.optimize_speed_and_radius(200.0, 50.0, 5 * ccm_opt.G0, 20.0, 200.0,
    ...                                         solver="sqpmethod")
    >>> abs(sqp.r_sphere - sol.r_sphere) < 1e-9 * sol.r_sphere, sqp.status
    (True, 'Solve_Succeeded')
    """
    vals, w, key = _validate(
        detection_distance,
        obstacle_radius,
        a_max,
        v_stall,
        v_max,
        objective,
        time_weight,
        solver_options,
        "optimize_speed_and_radius",
        solver,
    )
    dd, ro, am = vals["detection_distance"], vals["obstacle_radius"], vals["a_max"]
    vs, vm = vals["v_stall"], vals["v_max"]
    base = dict(
        detection_distance=dd,
        obstacle_radius=ro,
        a_max=am,
        v_stall=vs,
        v_max=vm,
        objective=objective,
        time_weight=w,
    )
    lo, hi, _, _ = geometry.radius_bounds(vs, dd, ro, am)
    if lo > hi:
        nan = float("nan")
        detail = (
            f"even at v_stall = {vs:.6g} m/s the radius must be >= {lo:.6g} m and <= {hi:.6g} m"
        )
        return SpeedRadiusSolution(
            **base,
            feasible=False,
            status="Infeasible_Limits",
            detail=detail,
            speed=nan,
            r_sphere=nan,
            r2=nan,
            a_region2=nan,
            a_region13=nan,
            cost=nan,
            energy=nan,
            duration=nan,
            active=(),
            multipliers=JointMultipliers(*[nan] * 6),
            kkt=KKTCertificate(nan, nan, nan, nan),
            unique=False,
            reduced_hessian_eig=nan,
            note="no speed in range admits a radius within the limits",
            iterations=0,
        )
    ref = float(OBJECTIVES[objective](vm, dd, 0.5 * dd, w))
    nlp = _solver(objective, key, solver)
    with interruptible() as stop:
        res = nlp(
            x0=[vs / vm, 0.5 * (lo + hi) / dd],
            p=[vm, dd, am, w, ref],
            lbx=[vs / vm, ro / dd],
            ubx=[1.0, 1.0],
            lbg=-np.inf,
            ubg=0.0,
        )
        stop.check(nlp.stats())
    stats = nlp.stats()
    y, x = np.asarray(res["x"]).ravel()
    lam_x, lam_g = np.asarray(res["lam_x"]).ravel(), np.asarray(res["lam_g"]).ravel()
    v, rs = float(y * vm), float(x * dd)
    mu = np.array(
        [
            max(lam_g[0], 0.0) * ref / am,
            max(lam_g[1], 0.0) * ref / am,
            max(-lam_x[1], 0.0) * ref / dd,
            max(lam_x[1], 0.0) * ref / dd,
            max(-lam_x[0], 0.0) * ref / vm,
            max(lam_x[0], 0.0) * ref / vm,
        ]
    )
    scale = np.array([am, am, ro, dd, vs, vm])
    args = (dd, ro, am, vs, vm, w)
    v, rs, mu, active_mask = _polish(objective, v, rs, mu, args, scale)
    f, df, c, dc, hess, rr, energy, duration = _parts(objective)(v, rs, *args, mu)
    z = np.array([v, rs])
    kkt = KKTCertificate(
        stationarity=float(np.max(np.abs(df + dc.T @ mu) * z) / f),
        primal_feasibility=float(np.max(np.maximum(c, 0.0) / scale)),
        complementarity=float(np.max(np.abs(mu * c)) / f),
        dual_feasibility=float(np.max(np.maximum(-mu, 0.0) * scale) / f),
    )
    active = tuple(
        n for n, a in zip(_NAMES, active_mask, strict=True) if a and mu[_NAMES.index(n)] > 0
    )
    unique, eig = _strict_minimum(dc[active_mask], mu[active_mask], hess, f / np.outer(z, z))
    note = _note(objective, v, vs, mu, df)
    return SpeedRadiusSolution(
        **base,
        feasible=True,
        status=stats["return_status"],
        detail="",
        speed=v,
        r_sphere=rs,
        r2=rr,
        a_region2=v**2 / rs,
        a_region13=v**2 / rr,
        cost=f,
        energy=energy,
        duration=duration,
        active=active,
        multipliers=JointMultipliers(*map(float, mu)),
        kkt=kkt,
        unique=unique,
        reduced_hessian_eig=eig,
        note=note,
        iterations=stats["iter_count"],
    )


def _polish(objective, v, rs, mu, args, scale, slack=1e-4):
    """Active-set polish of the solver's answer: Newton on the KKT equations of the constraints
    that are (nearly) active, so an active bound is met exactly rather than O(mu) inside.

    An interior point stops ``O(mu / lambda)`` short of an active constraint, which for a
    small multiplier can be 1e-4 m. The constraints within ``slack`` (relative) of their limit
    are taken as active; Newton's method on ``grad f + J_A' mu_A = 0, c_A = 0`` from the solver's
    point and multipliers lands on them to rounding. The polished point is kept only if its
    multipliers are non-negative, the other constraints hold and the residual is smaller;
    otherwise the solver's point stays, with the multipliers of inactive constraints set to zero.
    """
    parts = _parts(objective)

    def residual(z, m, act):
        _, df, c, dc, _, _, _, _ = parts(*z, *args, m)
        return np.concatenate([df + dc[act].T @ m[act], c[act]]), df, c, dc

    z0 = np.array([v, rs])
    c0 = parts(*z0, *args, mu)[2]
    act = np.abs(c0) <= slack * scale
    base_mu = np.where(act, mu, 0.0)
    if not act.any():
        return v, rs, base_mu, act
    z, m = z0.copy(), base_mu.copy()
    for _ in range(30):
        res, _, _, dc = residual(z, m, act)
        if np.max(np.abs(res[:2]) * z) <= 1e-13 * max(1.0, abs(float(parts(*z, *args, m)[0]))):
            if np.max(np.abs(res[2:]) / scale[act], initial=0.0) <= 1e-14:
                break
        hess = parts(*z, *args, m)[4]
        jac = dc[act]
        k = np.block([[hess, jac.T], [jac, np.zeros((jac.shape[0], jac.shape[0]))]])
        step = np.linalg.lstsq(k, -res, rcond=None)[0]
        z, m[act] = z + step[:2], m[act] + step[2:]
    _, _, c, _ = residual(z, m, act)
    ok = np.all(m[act] >= 0) and np.all(c[~act] <= 0) and np.all(np.isfinite(z))
    ok = ok and np.all(np.abs(c[act]) <= 1e-9 * scale[act])
    if not ok:
        return v, rs, base_mu, act
    return float(z[0]), float(z[1]), m, act


def _strict_minimum(jac_active, mu_active, hess, hess_scale) -> tuple[bool, float]:
    """Second-order sufficient conditions at a KKT point of a problem in two variables."""
    strong = jac_active[mu_active > 1e-9 * np.abs(mu_active).max(initial=1.0)]
    if strong.shape[0] and np.linalg.matrix_rank(strong) == 2:
        return True, float("nan")  # two strongly active constraints pin the point
    basis = np.eye(2)
    if strong.shape[0]:
        _, _, vt = np.linalg.svd(strong)
        basis = vt[np.linalg.matrix_rank(strong) :].T
    reduced = basis.T @ (hess / hess_scale) @ basis  # dimensionless: scaled by f / z_i z_j
    eig = float(np.linalg.eigvalsh(reduced).min())
    return eig > 1e-9, eig


def _note(objective, v, vs, mu, df) -> str:
    if objective == "energy_time":
        return "the price on time balances energy (~V^3) against duration (~1/V)"
    at_stall = mu[4] > 0 and abs(v - vs) <= 1e-7 * vs
    what = "pointwise cost V^4 g(R/dd)/dd^2" if objective == "thesis" else "energy ~ V^3"
    if at_stall:
        return (
            f"the {what} grows with the speed at every radius (dcost/dV = {df[0]:.4g} > 0 here), "
            f"so the optimum is the boundary V = v_stall with lambda_3 = {mu[4]:.4g} > 0: the "
            "thesis's 'no unique solution' is this boundary optimum"
        )
    return "optimum not on the stall speed"


def pareto_front(
    detection_distance: float,
    obstacle_radius: float,
    a_max: float,
    v_stall: float,
    v_max: float,
    n_points: int = 15,
    solver: str = "ipopt",
    **solver_options,
) -> pd.DataFrame:
    """Energy against maneuver time over speed: the Pareto front of the joint problem.

    At each speed both the energy integral and the duration grow with R_sphere, so the front
    is the curve ``(T(V), J(V))`` flown at the smallest admissible radius, for V from
    ``v_stall`` to the fastest feasible speed. Each point is computed as the solution of the
    ``"energy_time"`` problem whose price on time is the front's slope there,
    ``w = -dJ/dT``, so it comes with its multipliers, KKT certificate and uniqueness check.

    Parameters
    ----------
    detection_distance, obstacle_radius, a_max, v_stall, v_max : float
        As in :func:`optimize_speed_and_radius`.
    n_points : int, default 15
        Number of points, evenly spaced in speed.
    solver, **solver_options
        As in :func:`optimize_speed_and_radius`.

    Returns
    -------
    pandas.DataFrame
        One row per point, the columns of :meth:`SpeedRadiusSolution.to_dict`, ordered by
        speed: energy increases and duration decreases along it (``status`` a Categorical).

    Raises
    ------
    InvalidParameterError
        As :func:`optimize_speed_and_radius`, for ``n_points < 2``, or when no speed in
        range is feasible.
    TypeError
        For a keyword that is neither a parameter nor an option of the solver (``n=`` for
        ``n_points=``), before any solve.

    Examples
    --------
    >>> import ccm_opt
    >>> front = ccm_opt.pareto_front(300.0, 50.0, 5 * ccm_opt.G0, 20.0, 100.0, n_points=4)
    >>> bool(front["energy"].is_monotonic_increasing), bool(front["unique"].all())
    (True, True)
    """
    vals, _, _ = _validate(
        detection_distance,
        obstacle_radius,
        a_max,
        v_stall,
        v_max,
        "energy",
        None,
        solver_options,
        "pareto_front",
        solver,
    )
    whole_number("n_points", n_points, minimum=2)
    dd, ro, am = vals["detection_distance"], vals["obstacle_radius"], vals["a_max"]
    vs, vm = vals["v_stall"], vals["v_max"]
    lo, hi, _, _ = geometry.radius_bounds(vs, dd, ro, am)
    if lo > hi:
        raise InvalidParameterError("v_stall", v_stall, "no speed in range is feasible")
    v_top = _fastest_feasible(dd, ro, am, vs, vm)
    speeds = np.linspace(vs, v_top, n_points)
    weights = _front_slope(speeds, dd, ro, am)
    # The ends are corners of the front, optimal for a whole range of prices; pricing them
    # from inside that range keeps their active constraints strongly active (non-degenerate):
    # w = 0 is the minimum-energy end on v_stall (the thesis's boundary optimum), and twice
    # the slope at the fast end holds the corner where v_max or both acceleration limits bind.
    weights[0], weights[-1] = 0.0, 2.0 * weights[-1]
    rows = []
    for w in weights:
        sol = optimize_speed_and_radius(
            dd, ro, am, vs, vm, "energy_time", float(w), solver, **solver_options
        )
        rows.append(sol.to_dict())
    frame = pd.DataFrame(rows)
    frame["status"] = status_categorical(frame["status"])
    return frame


def _fastest_feasible(dd, ro, am, vs, vm) -> float:
    """Largest speed in [vs, vm] with an admissible radius (Eq. 6.13), by bisection: the
    admissible range shrinks monotonically as the speed grows."""

    def feasible(v):
        lo, hi, _, _ = geometry.radius_bounds(v, dd, ro, am)
        return lo <= hi

    if feasible(vm):
        return vm
    a, b = vs, vm
    for _ in range(60):
        mid = 0.5 * (a + b)
        a, b = (mid, b) if feasible(mid) else (a, mid)
    return a


def _front_slope(speeds, dd, ro, am) -> np.ndarray:
    """Price on time that makes each speed optimal: ``w = -(dJ/dV) / (dT/dV)`` along the front,
    with R_sphere = R_min(V), derived with CasADi."""
    v = ca.SX.sym("v")
    rs = geometry.radius_bounds.named(v, dd, ro, am)["r_min"]
    j = geometry.energy_integral.casadi(v, dd, rs, 0)
    t = geometry.maneuver.named(v, dd, rs, 0)["total_duration"]
    slope = ca.Function("slope", [v], [-ca.gradient(j, v) / ca.gradient(t, v)])
    return np.array([max(float(slope(s)), 0.0) for s in speeds])
