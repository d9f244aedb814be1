"""The optimal avoidance for the vehicle that flies it: a time-domain transcription of its model.

:mod:`~ccm_opt.ocp.transcription` plans for the ideal point mass, which flies every commanded
acceleration the moment it is commanded. A lagging vehicle (a
:class:`~ccm_opt.sim.dynamic_models.FirstOrderLag`, a bank-to-turn
:class:`~ccm_opt.sim.dynamic_models.CoordinatedTurn`, ...) or one whose speed trades with height
(:class:`~ccm_opt.sim.dynamic_models.GravityPointMass`) flies something else; the yardstick for it
is the optimum of its own dynamics. Here the state is the model's own state ``x`` (position,
velocity and whatever the model carries: a lagged acceleration, its rate, a bank angle) and
the control is the command ``u``, the NED acceleration the guidance would give (in the plane
of the maneuver for a planar search), and the dynamics are the model's ``rhs`` exactly::

    minimize    J = integral |a_lat(x, u)|**2 dt  (+ eps integral |u|**2 dt)     (Eq. 6.8)
    subject to  x_dot = model.rhs(x, u)
                x(0) = steady flight at the detection point
                |a_lat(x, u)| <= a_max,  |u| <= a_max                             (Eq. 6.9)
                |p - c| >= R  (the physical obstacle, at rest)
                at t = T: along-track distance L, no cross-track offset, the commanded
                direction, the model's own states (lag, bank) at rest;  T free, <= T_max

with ``a_lat = v_dot - (v_dot . v) v / |v|**2`` the flown lateral acceleration (the part of
the velocity's rate perpendicular to it), what a replay measures for the vehicle
(``TrajectoryMetrics.energy``), so that the CCM replay and this optimum are compared like with
like.

Notes
-----
Transcription: direct collocation on ``n`` intervals of the free duration ``T``, the
command linear on each interval (its values at the nodes the variables), the state a
polynomial of degree :data:`DEGREE` through the interval's start and the :data:`DEGREE` Radau
points (Radau IIA, order ``2 DEGREE - 1`` at the interval ends; the last Radau point is the
interval's end, so continuity is the shared variable). The ``n - 2`` intervals between the
first and the last are equal; the first (the onset interval) and the last (the settling
interval) have free lengths of at most theirs (the onset's at least :data:`ONSET_MIN` of
theirs), and the command may jump at their inner ends (nodes 1 and ``n - 1``); elsewhere it
is continuous.

Why (the command a lag needs). The cost does not depend on the command, which acts only
through the dynamics (``a' = (u - a) / tau`` for a first-order lag): the optimal command is
at a bound (``|u| = a_max``) or on a singular arc, where it is whatever flies the wanted
acceleration, ``u = a + tau a'``. At detection the lag flies ``a = 0`` while the least-energy
path wants an acceleration at once, so the optimum commands ``a_max`` for a short time
(``tau ln(a_max / (a_max - a))``, 0.045 s for ``tau = 0.1`` s on Table 5's dd = 300 m) and
jumps to the singular arc; at the rejoin it jumps to ``-a_max`` for the time that brings the
lag to rest. A command continuous on a fixed mesh spreads each jump over an interval and
rings after it: the energy converged at first order or worse (917.16, 916.23, 915.03 m^2/s^3
at 40, 80, 160 intervals, 8 clearance samples). With the two free end intervals and the
jumps at their inner ends, both bang arcs are represented exactly; the remaining errors are
the clearance margin and the singular arc's kinks, of second order: 913.465 and 913.450 at
40 and 80 intervals (16 samples). On an interval of fixed length, bringing a fast lag to rest
would cost ``O(h)`` of energy (2 % at 40 intervals) that the vehicle does not pay; with the
free end intervals the optimum tends to the point mass's as ``tau -> 0`` (``O(tau)``).

Collocation rather than multiple shooting with explicit steps because the lags may be stiff:
a ``tau`` of 1e-3 s would need RK4 steps below 3 ms for stability, while Radau IIA is
stiffly accurate (L-stable) at any step, and in the limit ``tau -> 0`` its collocation
equations become the algebraic ``a = a_c`` of the ideal point mass.

Cost: the flown energy by the Radau quadrature of each interval (its ``DEGREE`` points,
exact for polynomials of degree ``2 DEGREE - 2``), plus :data:`REGULARIZATION` times the
command's ``integral |u|**2 dt``. The command's part along the velocity is not flown, so
without the term the problem would have a flat direction at every interval; the term pins
it at 0. It costs at most ``REGULARIZATION * integral |u*|**2 dt`` of flown energy (the
optimum ``u*`` of the unregularized problem is admissible), about ``REGULARIZATION`` of the
energy, since ``|u| ~ |a_lat|`` along the optimum.

Clearance: imposed at ``n_sub`` points of every interval (and at the end), on the state
polynomial, against the obstacle radius plus a margin for the dip between samples
(the driver's ``clearance_margin``, with the arc length between samples bounded by the
largest speed times the sample spacing in time and the curvature by the largest
``|a_lat| / |v|**2``); the driver sizes the margin on the solution (a fixed point) and checks
the path re-flown.

End conditions: the CCM's rejoin point (along-track distance ``L``, no cross-track offset in
the free directions: 1 in the plane, 2 in 3D), the velocity along the commanded direction,
and the model's own states at rest there: a state block of three (a lagged acceleration or
its rate, NED vectors carried with the velocity) has no component along the free lateral
directions, any other state (a bank angle) is zero. The speed is free (a
:class:`~ccm_opt.sim.dynamic_models.GravityPointMass` may end slower). The components the motion
cannot have (out of the plane in a planar search, along the velocity for a lag) are not
imposed: they are zero by the dynamics, and imposing them too would make the constraints
dependent.

Scaling: time by ``T_ref = L / V``, positions by ``L`` about the detection point, velocities
by ``V``, the command and the flown acceleration by ``a_max`` (``V**2 / L`` without a
limit), each block of the model's own states by its largest norm along the initial guess,
the cost by ``a_ref**2 T_ref``; the scales are parameters, so one cached solver serves every
encounter of a model and mesh.

Accuracy: the collocation error is set by the interval against the model's fastest time
constant (``h / tau``): at 20 intervals of 0.4 s a FirstOrderLag of ``tau = 0.5`` s is
re-flown to 3e-7 m, one of 0.3 s to 2e-5 m; the driver checks it (``state_error``).

Supported: any model of the seam with ``command_size`` 3 and position and velocity as its
first six states (:mod:`~ccm_opt.sim.dynamic_models`; models with clipped rates, a jerk limit or a
roll-rate limit, are non-smooth: Ipopt may not converge on them, and says so in the status),
a static obstacle, a planar or a 3D search. Not supported: a moving obstacle (the driver
refuses it), models commanded otherwise than by an acceleration (``AnglePointMass``: the
ideal point mass, which :mod:`~ccm_opt.ocp.transcription` plans for).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pandas as pd

from .._casadi import interruptible, nlp_options
from ..models.kinematics import turn_rate_vector
from ..sim.trajectory import FlightPath
from .transcription import (
    IPOPT_DEFAULTS,
    MAX_SLOPE,
    ipopt_solver,
    region_events,
    run_solver,
)

__all__ = [
    "DEGREE",
    "ONSET_MIN",
    "REGULARIZATION",
    "VehicleOptimum",
    "VehicleSolution",
    "solve_vehicle",
]

DEGREE = 5
"""Radau collocation degree: 5 points an interval, order 9 at the interval ends."""

REGULARIZATION = 1e-6
"""Weight of ``integral |u|**2 dt`` against the flown energy in the cost (module notes): it
removes the command's unflown direction and moves the energy by about this fraction."""

ONSET_MIN = 0.1
"""The onset interval is at least this fraction of the regular intervals (module notes): an
interval allowed to shrink to nothing leaves its command without influence, and Ipopt can
stop there with the command on the wrong bound (913.46 against 916.36 m^2/s^3 at 80
intervals for ``FirstOrderLag(0.1)`` on Table 5's dd = 300 m)."""

_INTEGRATOR = {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 100000}
_DENSE = 32  # samples an interval where the solution's speed and curvature are read
_N_PAR = 21  # origin 3, frame 9, L, V, a_ref, T_ref, center 3, clearance radius, T_max


@functools.cache
def _collocation(degree: int, n_sub: int) -> tuple[np.ndarray, ...]:
    """Radau points ``tau`` (with 0 first), the derivative matrix ``C[r, j] = l_r'(tau_j)``,
    the quadrature weights of the Radau points and the interpolation ``P[i, r] = l_r(i /
    n_sub)`` of the degree-``degree`` Lagrange basis through ``tau``."""
    tau = np.append(0.0, ca.collocation_points(degree, "radau"))
    basis = [np.poly1d(np.polyfit(tau, np.eye(degree + 1)[r], degree)) for r in range(degree + 1)]
    deriv = np.array([[np.polyder(b)(t) for t in tau] for b in basis])
    radau = tau[1:]
    weights = np.array(
        [
            np.polyint(np.poly1d(np.polyfit(radau, np.eye(degree)[j], degree - 1)))(1.0)
            for j in range(degree)
        ]
    )
    s = np.arange(n_sub) / n_sub
    interp = np.array([[b(x) for b in basis] for x in s])
    return tau, deriv, weights, interp


def _blocks(model) -> list[tuple[int, ...]]:
    """The model's own states (after position and velocity) as blocks: threes when their
    count is a multiple of three (NED vectors), else one by one."""
    extra = model.state_size - 6
    if extra > 0 and extra % 3 == 0:
        return [tuple(range(6 + 3 * b, 9 + 3 * b)) for b in range(extra // 3)]
    return [(i,) for i in range(6, model.state_size)]


def _perp(a, v):
    """The part of ``a`` perpendicular to ``v`` (CasADi)."""
    return a - (ca.dot(a, v) / ca.dot(v, v)) * v


@functools.cache
def _model_functions(model) -> tuple[ca.Function, ca.Function]:
    """``f(x, u)``: the model's rhs; ``a(x, u)``: its flown lateral acceleration."""
    x, u = ca.SX.sym("x", model.state_size), ca.SX.sym("u", 3)
    rhs = model.rhs(x, u)
    f = ca.Function(f"{model.name}_rhs", [x, u], [rhs])
    a = ca.Function(f"{model.name}_a_lat", [x, u], [_perp(rhs[3:6], x[3:6])])
    return f, a


@functools.cache
def _interval_function(model, dims: int, n_sub: int, limited: bool) -> ca.Function:
    """One interval of the transcription (module notes), to be mapped over the mesh: from
    its scaled states (``nx`` by ``DEGREE + 1``), the scaled command at its ends, its length
    [s] and the parameters of :func:`build_vehicle_ocp`, the collocation residuals, the flown
    energy and ``integral |u|**2 dt`` [m^2/s^3], the a_lat limit at the Radau points, the
    clearance samples and the heading limit."""
    nx, d, m = model.state_size, DEGREE, dims + 1
    tau, deriv, weights, interp = _collocation(d, n_sub)
    f, a_fun = _model_functions(model)
    Xi, u0, u1 = ca.SX.sym("X", nx, d + 1), ca.SX.sym("u0", m), ca.SX.sym("u1", m)
    h, p = ca.SX.sym("h"), ca.SX.sym("p", _N_PAR + nx)
    frame, length, speed, a_ref = ca.reshape(p[3:12], 3, 3).T, p[12], p[13], p[14]
    center, radius, scale = p[16:19], p[19], p[_N_PAR:]
    offset = ca.vertcat(p[0:3], ca.DM.zeros(nx - 3))
    states = [offset + scale * Xi[:, r] for r in range(d + 1)]
    cos_max = 1.0 / math.sqrt(1.0 + MAX_SLOPE**2)  # cos(70 deg): the point mass's limit
    dyn, acc, heading, clear = [], [], [], []
    energy, reg = 0, 0
    for j in range(1, d + 1):
        u_j = u0 + tau[j] * (u1 - u0)
        u = a_ref * frame[0:m, :].T @ u_j
        reg += h * weights[j - 1] * a_ref**2 * ca.sumsqr(u_j)
        slope = sum(deriv[r, j] * Xi[:, r] for r in range(d + 1))
        dyn.append(slope - h * f(states[j], u) / scale)
        a_lat = a_fun(states[j], u)
        energy += h * weights[j - 1] * ca.sumsqr(a_lat)
        if limited:
            acc.append(ca.sumsqr(a_lat) / a_ref**2 - 1)
        v = states[j][3:6]
        heading.append(cos_max * ca.norm_2(v) / speed - ca.dot(frame[0, :].T, v) / speed)
    for i in range(n_sub):
        pos = sum(interp[i, r] * states[r][0:3] for r in range(d + 1))
        clear.append((radius**2 - ca.sumsqr(pos - center)) / length**2)
    outs = [
        ca.vertcat(*dyn),
        energy,
        reg,
        ca.vertcat(*acc) if acc else ca.SX(0, 1),
        ca.vertcat(*clear),
        ca.vertcat(*heading),
    ]
    return ca.Function(f"{model.name}_interval_{dims}_{n_sub}", [Xi, u0, u1, h, p], outs)


@functools.cache
def build_vehicle_ocp(
    model, n: int, dims: int, n_sub: int, limited: bool, options: tuple, progress: bool = False
) -> tuple[ca.Function, dict]:
    """Ipopt solver of the vehicle transcription (module notes) with ``n`` intervals; cached.

    Parameters
    ----------
    model : VehicleDynamics
        The vehicle model (hashable), ``command_size`` 3.
    n : int
        Intervals.
    dims : {1, 2}
        Free cross-track directions: 1 (the plane of the first two local axes) or 2 (3D).
    n_sub : int
        Clearance samples an interval.
    limited : bool
        Whether the command and the flown acceleration are bounded by ``a_ref``.
    options : tuple
        Ipopt options (the key of :func:`~ccm_opt._casadi.nlp_options`).
    progress : bool, default False
        Call an iteration callback (``layout["callback"]``, advancing its ``bar``).

    Returns
    -------
    solver : casadi.Function
        Variables: the scaled states at the start and at every Radau point (``nx`` by
        ``n DEGREE + 1``, column-major), the scaled command (``2`` or ``3`` by ``n``, in the
        local frame's first axes) and ``T / T_ref``. Parameters: origin (3), frame rows (9),
        ``L``, ``V``, ``a_ref``, ``T_ref``, obstacle center (3), clearance radius, the state
        scales (``nx``).
    layout : dict
        Index ranges of the variables and the constraint groups, ``n_g``, the function
        ``aux`` (energy, regularization [m^2/s^3]) and ``callback``.
    """
    nx, d = model.state_size, DEGREE
    m = dims + 1
    interval = _interval_function(model, dims, n_sub, limited)
    p = ca.MX.sym("p", _N_PAR + nx)
    origin, frame = p[0:3], ca.reshape(p[3:12], 3, 3).T
    length, speed, a_ref, t_ref = p[12], p[13], p[14], p[15]
    center, radius, cap, scale = p[16:19], p[19], p[20], p[_N_PAR:]
    offset = ca.vertcat(origin, ca.DM.zeros(nx - 3))
    X = ca.MX.sym("X", nx, n * d + 1)
    U = ca.MX.sym("U", m, n + 1)  # at the nodes, from the right (the last: from the left)
    J = ca.MX.sym("J", m, 2)  # from the left at nodes 1 and n - 1: the command may jump there
    R = ca.MX.sym("R")  # the first, onset interval (module notes), scaled by T_ref
    T = ca.MX.sym("T")  # the n - 2 intervals between, scaled by T_ref
    S = ca.MX.sym("S")  # the last, settling interval (module notes)
    blocks = ca.horzcat(*[X[:, k * d : k * d + d + 1] for k in range(n)])
    h = ca.horzcat(R, ca.repmat(T / (n - 2), 1, n - 2), S) * t_ref
    ends = ca.horzcat(J[:, 0], U[:, 2 : n - 1], J[:, 1], U[:, n])
    dyn, energy, reg, acc, clear, heading = interval.map(n)(blocks, U[:, :-1], ends, h, p)
    both = ca.horzcat(U, J)
    cmd = ca.vec(ca.sum1(both**2) - 1) if limited else ca.MX(0, 1)
    end = offset + scale * X[:, -1]
    local = frame @ (end[0:3] - origin) / length
    lateral = frame[1 : 1 + dims, :]
    rest = [local[0] - 1, local[1 : 1 + dims], lateral @ end[3:6] / speed]
    for block in _blocks(model):
        if len(block) == 3:
            rest.append(lateral @ end[block[0] : block[0] + 3] / scale[block[0]])
        else:
            rest.append(end[block[0]] / scale[block[0]])
    last = (radius**2 - ca.sumsqr(end[0:3] - center)) / length**2
    groups = {
        "dynamics": ca.vec(dyn),
        "a_lat": ca.vec(acc),
        "command": cmd,
        "clearance": ca.vertcat(ca.vec(clear), last),
        "heading": ca.vec(heading),
        "end": ca.vertcat(*rest),
        "settling": ca.vertcat(R - T / (n - 2), S - T / (n - 2), ONSET_MIN * T / (n - 2) - R),
        "duration": (R + T + S) / cap - 1,
    }
    layout, start = {}, 0
    for name, item in groups.items():
        layout[name] = slice(start, start + item.numel())
        start += item.numel()
    g = ca.vertcat(*groups.values())
    w = ca.vertcat(ca.vec(X), ca.vec(U), ca.vec(J), R, T, S)
    energy, reg = ca.sum2(energy), ca.sum2(reg)
    cost = (energy + REGULARIZATION * reg) / (a_ref**2 * t_ref)
    nlp = {"x": w, "p": p, "f": cost, "g": g}
    solver, callback = ipopt_solver(
        f"vehicle_ocp_{model.name}_{n}_{dims}", nlp, options, progress, expand=True
    )
    size_x = nx * (n * d + 1)
    size_u = m * (n + 1)
    size_j = 2 * m
    layout.update(
        X=slice(0, size_x),
        U=slice(size_x, size_x + size_u),
        J=slice(size_x + size_u, size_x + size_u + size_j),
        R=size_x + size_u + size_j,
        T=size_x + size_u + size_j + 1,
        S=size_x + size_u + size_j + 2,
        n_g=g.numel(),
        n_w=w.numel(),
        aux=ca.Function("aux", [w, p], [energy, reg]),
        callback=callback,  # kept alive with the solver that calls it
    )
    return solver, layout


class VehicleSolution(dict):
    """Raw solution of :func:`solve_vehicle` (a plain mapping; its keys in that function)."""


def solve_vehicle(
    model,
    x0: np.ndarray,
    frame: np.ndarray,
    length: float,
    obstacle: np.ndarray,
    clearance_radius: float,
    a_max: float,
    dims: int,
    guess: dict,
    n: int,
    n_sub: int = 8,
    t_max: float = math.inf,
    options: dict | None = None,
    progress=None,
) -> VehicleSolution:
    """Solve the vehicle transcription once (module notes).

    Parameters
    ----------
    model : VehicleDynamics
        The vehicle model, ``command_size`` 3, position and velocity first.
    x0 : ndarray (state_size,)
        Its state at detection (steady flight); its position is the local origin.
    frame : ndarray (3, 3)
        Rows: the commanded direction, the avoidance direction, their normal (NED).
    length : float
        Along-track distance from detection to the rejoin point, L [m].
    obstacle : ndarray (3,)
        Obstacle center, NED [m].
    clearance_radius : float
        The distance the clearance samples keep from the center [m] (radius plus margin).
    a_max : float
        Bound on ``|u|`` and on the flown ``|a_lat|`` [m/s^2]; inf for none.
    dims : {1, 2}
        Free cross-track directions (plane or 3D).
    guess : dict
        ``"t"`` (n + 1,) node times [s] (the first ``n - 1`` intervals equal),
        ``"X"`` (n DEGREE + 1, state_size) NED states at the start and the Radau points,
        ``"U"`` (n + 1, 3) NED commands at the nodes, ``"scale"`` (state_size,) the scales of
        the model's own states (positions and velocities are scaled by ``L`` and ``V``).
    n, n_sub : int
        Intervals and clearance samples an interval.
    t_max : float, default inf
        Bound on the duration [s].
    options : dict, optional
        Ipopt options.
    progress : tqdm bar, optional
        Advanced by one at each Ipopt iteration.

    Returns
    -------
    VehicleSolution
        ``t`` (n + 1,) node times after detection [s]; ``states`` (n + 1, state_size) and
        ``points`` (n DEGREE + 1, state_size) NED states at the nodes and at every
        collocation point; ``command`` (n + 1, 3) NED at the nodes [m/s^2]; ``duration``
        [s]; ``energy`` (flown, without the regularization) and ``regularization``
        (``integral |u|**2 dt``) [m^2/s^3]; ``speed_max`` [m/s] and ``curvature_max`` [1/m]
        of the state polynomials on dense samples, and ``dense`` (their positions, (M, 3));
        ``status``, ``success``, ``iterations``, ``stats``, ``guess`` (to start the next
        solve from) and the multipliers ``lam_dynamics``, ``lam_a_lat``, ``lam_command``,
        ``lam_clearance``, ``lam_heading``, ``lam_end``, ``lam_settling``, ``lam_duration``.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt import FirstOrderLag
    >>> from ccm_opt.ocp.time_domain import DEGREE, solve_vehicle
    >>> lag, n, V, L = FirstOrderLag(0.3), 12, 50.0, 600.0
    >>> t = np.linspace(0.0, L / V, n * DEGREE + 1)  # a straight guess past a side obstacle
    >>> X = np.zeros((t.size, 9))
    >>> X[:, 0], X[:, 3] = V * t, V
    >>> nodes = np.linspace(0.0, L / V, n + 1)
    >>> guess = {"t": nodes, "X": X, "U": np.zeros((n + 1, 3)), "scale": np.ones(9)}
    >>> sol = solve_vehicle(lag, X[0], np.eye(3), L, np.array([300.0, 40.0, 0.0]), 50.0,
    ...                     30.0, 1, guess, n)
    >>> sol["success"], bool(sol["energy"] > 0)
    (True, True)
    """
    key = nlp_options("ipopt", IPOPT_DEFAULTS, options or {})
    times = np.asarray(guess["t"], dtype=float)
    limited = bool(np.isfinite(a_max))
    solver, lay = build_vehicle_ocp(model, n, dims, n_sub, limited, key, progress is not None)
    nx, m = model.state_size, dims + 1
    x0, frame = np.asarray(x0, dtype=float), np.asarray(frame, dtype=float)
    origin, speed = x0[0:3], float(np.linalg.norm(x0[3:6]))
    t_ref = length / speed
    a_ref = a_max if limited else speed**2 / length
    scale = np.concatenate([[length] * 3, [speed] * 3, np.asarray(guess["scale"])[6:]])
    offset = np.concatenate([origin, np.zeros(nx - 3)])
    par = np.concatenate(
        [
            origin,
            frame.ravel(),
            [length, speed, a_ref, t_ref],
            np.asarray(obstacle, dtype=float),
            [clearance_radius],
            [t_max / t_ref if np.isfinite(t_max) else 1e3],
            scale,
        ]
    )
    command0 = np.asarray(guess["U"], dtype=float)
    before0 = np.asarray(guess.get("U_before", command0), dtype=float)
    w0 = np.concatenate(
        [
            ((np.asarray(guess["X"]) - offset) / scale).ravel(),
            (command0 @ frame[:m].T / a_ref).ravel(),
            (before0[[1, n - 1]] @ frame[:m].T / a_ref).ravel(),
            [times[1] / t_ref, (times[-2] - times[1]) / t_ref, (times[-1] - times[-2]) / t_ref],
        ]
    )
    lbx, ubx = np.full(lay["n_w"], -np.inf), np.full(lay["n_w"], np.inf)
    lbx[:nx] = ubx[:nx] = (x0 - offset) / scale
    lbx[lay["T"]], lbx[lay["R"]], lbx[lay["S"]] = 0.25, 0.0, 0.0
    lbg, ubg = np.full(lay["n_g"], -np.inf), np.zeros(lay["n_g"])
    lbg[lay["dynamics"]] = lbg[lay["end"]] = 0.0
    res, stats = run_solver(
        solver, lay, progress, x0=w0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg
    )
    w = np.asarray(res["x"]).ravel()
    lam = np.asarray(res["lam_g"]).ravel()
    energy, reg = (float(v) for v in lay["aux"](w, par))
    points = offset + scale * w[lay["X"]].reshape((-1, nx))
    command = a_ref * w[lay["U"]].reshape((n + 1, m)) @ frame[:m]
    before = command.copy()
    before[[1, n - 1]] = a_ref * w[lay["J"]].reshape((2, m)) @ frame[:m]
    onset, main, last = (float(w[lay[k]]) * t_ref for k in ("R", "T", "S"))
    t = np.concatenate([[0.0], onset + np.linspace(0.0, main, n - 1), [onset + main + last]])
    duration = float(t[-1])
    speed_max, curvature_max, dense = _polynomial_reading(model, points, command, before, n)
    out = VehicleSolution(
        t=t,
        states=points[::DEGREE],
        points=points,
        command=command,
        command_before=before,
        duration=duration,
        energy=energy,
        regularization=reg,
        speed_max=speed_max,
        curvature_max=curvature_max,
        dense=dense,
        status=stats["return_status"],
        success=bool(stats["success"]),
        iterations=int(stats["iter_count"]),
        stats={k: v for k, v in stats.items() if isinstance(v, int | float | str | bool)},
        guess={"t": t, "X": points, "U": command, "U_before": before, "scale": scale},
    )
    for name in (
        "dynamics",
        "a_lat",
        "command",
        "clearance",
        "heading",
        "end",
        "settling",
        "duration",
    ):
        out[f"lam_{name}"] = lam[lay[name]]
    return out


def _polynomial_reading(model, points, command, before, n):
    """Largest speed and ``|a_lat| / |v|**2`` on :data:`_DENSE` samples an interval of the
    state polynomials, and the positions there."""
    _, _, _, interp = _collocation(DEGREE, _DENSE)
    nx = model.state_size
    cols = points[: n * DEGREE].reshape(n, DEGREE, nx)
    nodes = np.concatenate([cols, points[DEGREE::DEGREE][:, None]], axis=1)  # (n, d+1, nx)
    samples = np.einsum("ir,krx->kix", interp, nodes).reshape(-1, nx)
    samples = np.vstack([samples, points[-1]])
    u = _command_samples(command, np.arange(_DENSE) / _DENSE, before)[1:]
    u = np.vstack([u, command[-1]])
    _, a_fun = _model_functions(model)
    a_lat = np.asarray(a_fun.map(samples.shape[0])(samples.T, u.T)).T
    v2 = np.sum(samples[:, 3:6] ** 2, axis=1)
    curvature = np.linalg.norm(a_lat, axis=1) / v2
    return float(np.sqrt(v2.max())), float(curvature.max()), samples[:, 0:3]


def _command_samples(command, fractions, before=None) -> np.ndarray:
    """The command (n + 1, 3) at the nodes, linear on each interval from ``command[k]`` to
    ``before[k + 1]`` (its value from the left, ``command`` when it does not jump), at the
    start and at ``fractions`` of every interval: (1 + n len(fractions), 3)."""
    command, f = np.asarray(command, dtype=float), np.asarray(fractions, dtype=float)
    before = command if before is None else np.asarray(before, dtype=float)
    inner = command[:-1, None] + f[None, :, None] * (before[1:, None] - command[:-1, None])
    return np.vstack([command[:1], inner.reshape(-1, 3)])


@functools.cache
def _interval_integrator(model, grid: tuple) -> ca.Function:
    """CVODES over one interval of the piecewise-linear command: ``x' = h f(x, u(s))`` for
    ``s`` in ``[0, 1]``, ``u(s) = u_0 + s (u_1 - u_0)``, parameters ``[u_0, u_1, h]``, the
    states at the fractions ``grid``."""
    x, q, s = ca.SX.sym("x", model.state_size), ca.SX.sym("q", 7), ca.SX.sym("s")
    u = q[0:3] + s * (q[3:6] - q[0:3])
    ode = {"x": x, "p": q, "t": s, "ode": q[6] * model.rhs(x, u)}
    return ca.integrator(f"{model.name}_interval", "cvodes", ode, 0.0, list(grid), _INTEGRATOR)


def _reintegrate(model, x0, command, times, grid, before=None) -> np.ndarray:
    """The model flown from ``x0`` under the piecewise-linear ``command`` (n + 1, 3, at the
    nodes ``times`` [s], from ``command[k]`` to ``before[k + 1]`` on interval ``k``), by
    CVODES: the states at ``x0`` and at the fractions ``grid`` of every interval,
    (1 + n len(grid), state_size)."""
    command = np.asarray(command, dtype=float)
    before = command if before is None else np.asarray(before, dtype=float)
    n = len(command) - 1
    integ = _interval_integrator(model, tuple(float(g) for g in grid))
    steps = np.diff(np.asarray(times, dtype=float))
    out, x = [np.asarray(x0, dtype=float)], np.asarray(x0, dtype=float)
    with interruptible() as stop:
        for k in range(n):
            try:
                par = np.concatenate([command[k], before[k + 1], [steps[k]]])
                xf = np.asarray(integ(x0=x, p=par)["xf"]).T
            except RuntimeError:
                stop.check()
                raise
            out.append(xf)
            x = xf[-1]
    return np.vstack(out)


def _flown_acceleration(model, states, command) -> np.ndarray:
    """The flown lateral acceleration (N, 3) at states (N, nx) under commands (N, 3)."""
    _, a_fun = _model_functions(model)
    return np.asarray(a_fun.map(len(states))(np.asarray(states).T, np.asarray(command).T)).T


def _vehicle_guess(model, x0, t, position, velocity, acceleration, n) -> dict:
    """Initial guess from a reference flight (times from detection, NED position, velocity,
    acceleration): positions and velocities from it at the collocation points, the command
    its acceleration at the nodes, the model's own states those of the model flown open loop
    under that command (which the reference flight need not match)."""
    t, keep = np.unique(np.asarray(t, dtype=float), return_index=True)
    duration = float(t[-1])
    tau = _collocation(DEGREE, 1)[0]
    times = np.append(0.0, (np.arange(n)[:, None] + tau[1:]).ravel()) * duration / n
    nodes = np.linspace(0.0, duration, n + 1)

    def at(values, when):
        values = np.asarray(values, dtype=float)[keep]
        return np.column_stack([np.interp(when, t, values[:, i]) for i in range(3)])

    command = at(acceleration, nodes)
    X = np.zeros((times.size, model.state_size))
    X[:, 0:3], X[:, 3:6] = at(position, times), at(velocity, times)
    scale = np.ones(model.state_size)
    if model.state_size > 6:
        flown = _reintegrate(model, x0, command, nodes, tau[1:])
        X[:, 6:] = flown[:, 6:]
        for block in _blocks(model):
            size = float(np.max(np.linalg.norm(flown[:, list(block)], axis=1)))
            scale[list(block)] = size if size > 0 else 1.0
    X[0] = x0
    return {"t": nodes, "X": X, "U": command, "scale": scale}


def _vehicle_flight_path(
    model, scenario, ccm, frame, x0, t_det, command, times, a_max, per=16, command_before=None
):
    """The FlightPath of the optimum: the CCM replay's cruise to detection, the model re-flown
    under the optimal command (``per`` samples an interval), then flown on with no command
    for as long as the replay flies after its rejoin (at least the maneuver's duration).
    Returns the path, the re-flown states at the nodes and at every sample of the maneuver,
    and the re-flown energy (trapezoid) [m^2/s^3]."""
    times = np.asarray(times, dtype=float)
    duration = float(times[-1])
    grid = np.arange(1, per + 1) / per
    states = _reintegrate(model, x0, command, times, grid, command_before)
    u = _command_samples(command, grid, command_before)
    t_loc = np.append(0.0, (times[:-1, None] + grid * np.diff(times)[:, None]).ravel())
    tail = max(duration, float(ccm.t[-1] - ccm.event_time(4)))
    after = _reintegrate(
        model, states[-1], np.zeros((per + 1, 3)), np.linspace(0.0, tail, per + 1), grid
    )[1:]
    t_after = np.arange(1, after.shape[0] + 1) * tail / after.shape[0]
    # the rejoin twice: the maneuver's last sample, and the first of the flight after it
    both = np.vstack([states, states[-1:], after])
    acc = _flown_acceleration(model, both, np.vstack([u, np.zeros((1 + after.shape[0], 3))]))
    maneuver = acc[: states.shape[0]]
    energy = float(np.trapezoid(np.sum(maneuver**2, axis=1), t_loc))
    region = np.full(states.shape[0], 2)
    flips = np.flatnonzero(np.diff(np.sign(maneuver @ frame[1])) != 0)
    if flips.size >= 2:
        region[: flips[0] + 1], region[flips[-1] + 1 :] = 1, 3
    before = ccm.t <= t_det
    t_rej = t_det + duration
    t = np.concatenate([ccm.t[before], t_det + t_loc, [t_rej], t_rej + t_after])
    velocity = both[:, 3:6]
    turn = turn_rate_vector(velocity, acc, np.sum(velocity**2, axis=1))
    regions = np.concatenate(
        [np.zeros(int(before.sum()), int), region, np.full(after.shape[0] + 1, 4)]
    )
    events = region_events(t, regions)
    peak = float(np.max(np.linalg.norm(maneuver, axis=1)))
    path = FlightPath(
        scenario=scenario,
        t=t,
        position=np.vstack([ccm.position[before], both[:, 0:3]]),
        velocity=np.vstack([ccm.velocity[before], velocity]),
        region=regions,
        turn_rate=np.vstack([ccm.turn_rate[before], turn]),
        events=tuple(events),
        clearance_radius=scenario.obstacle.radius,
        a_lat_peak=peak,
        exceeds_a_max=bool(peak > a_max * (1 + 1e-6)),
        status="ok",
    )
    return path, states[::per], states, energy


@dataclass(frozen=True, eq=False)
class VehicleOptimum:
    """The optimum's states and command for the vehicle model (beyond the thesis).

    Attributes
    ----------
    model : VehicleDynamics
        The model the optimum was planned for.
    t : ndarray (n + 1,)
        Times of the mesh nodes after detection [s].
    states : ndarray (n + 1, state_size)
        The model's states at the nodes, as transcribed (NED).
    command : ndarray (n + 1, 3)
        The optimal command at the nodes, from the right (at the last node, from the left),
        linear on each interval (NED acceleration [m/s^2]).
    resimulated_states : ndarray (n + 1, state_size)
        The states at the nodes when the model is re-flown from detection under ``command``
        by CVODES (tolerances 1e-10).
    state_error : float
        Largest distance between the transcribed and re-flown positions at the nodes [m].
    resimulated_energy : float
        ``integral |a_lat|**2 dt`` of the re-flown maneuver (trapezoid on its dense
        samples) [m^2/s^3].
    regularization : float
        ``integral |u|**2 dt`` of the command [m^2/s^3]; the cost carried
        :data:`REGULARIZATION` times it.
    command_before : ndarray (n + 1, 3) or None
        The command at the nodes from the left: on interval ``k`` it runs linearly from
        ``command[k]`` to ``command_before[k + 1]``. It differs from ``command`` at nodes 1
        and ``n - 1``, where the command may jump (module notes); None for a command
        continuous at every node.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt import FirstOrderLag
    >>> from ccm_opt.ocp.time_domain import VehicleOptimum
    >>> z = VehicleOptimum(FirstOrderLag(0.1), np.zeros(2), np.zeros((2, 9)), np.zeros((2, 3)),
    ...                    np.zeros((2, 9)), 0.0, 0.0, 0.0)
    >>> z.to_dataframe().shape
    (2, 13)
    """

    model: object
    t: np.ndarray
    states: np.ndarray
    command: np.ndarray
    resimulated_states: np.ndarray
    state_error: float
    resimulated_energy: float
    regularization: float
    command_before: np.ndarray | None = None

    def to_dataframe(self) -> pd.DataFrame:
        """The nodes: ``t``, ``x0 .. x{state_size - 1}`` and the command there
        (``u_north, u_east, u_down``)."""
        data = {"t": self.t}
        data.update({f"x{i}": self.states[:, i] for i in range(self.states.shape[1])})
        u = self.command
        data.update({f"u_{axis}": u[:, i] for i, axis in enumerate(("north", "east", "down"))})
        return pd.DataFrame(data)
