"""Direct transcription of the optimal avoidance problem in the along-track coordinate.

The vehicle flies at constant speed V from the detection point to the rejoin point, both on
the commanded line. With the along-track distance ``x`` as the independent variable (the
avoidance never turns the velocity back, |heading change| < 90 deg), the path is
``r(x) = (x, y(x))`` with the cross-track offset ``y`` of 1 (planar) or 2 (3D) components, and
the problem reads::

    minimize   J = integral a_lat**2 dt = V**3 integral kappa**2 |r'| dx        (Eq. 6.8)
    subject to y'' = u                        (exact for u piecewise linear in x)
               V**2 kappa <= a_max            (Eq. 6.9: the lateral-acceleration limit)
               |r - r_obstacle| >= r_obstacle (the physical obstacle)
               y = y' = 0 at x = 0 and x = L  (on the commanded line, commanded direction)
               T = integral |r'| / V dx <= T_max  (free time, bounded)
               |y'| <= tan(70 deg)            (the along-track coordinate stays a good parameter)

with ``kappa**2 = (|r'|**2 |r''|**2 - (r'.r'')**2) / |r'|**6``. Since ``u`` is piecewise linear,
``y`` is a cubic on each interval and the dynamics are met exactly by linear equalities; the
integrals use Simpson's rule with the exact midpoint values, and the clearance is imposed at
``n_sub`` points of every interval, evaluated on the cubic. Everything here is in the local
frame: origin at the detection point, first axis along the commanded direction.

A moving obstacle (beyond the thesis, which names it as further work, Sec. 7.1) adds the
time as a state: ``tau_k`` at every node, with one equality an interval,

::

    tau_{k+1} - tau_k = h / 6 (|r'(x_k)| + 4 |r'(x_k + h/2)| + |r'(x_{k+1})|) / V,

the interval's own Simpson term, so that ``tau_n`` is the duration above exactly (the same
sum). A clearance sample at ``s`` into the interval is at ``tau_k + s / 6 (|r'(x_k)| +
4 |r'(x_k + s/2)| + |r'(x_k + s)|) / V`` (Simpson on ``[x_k, x_k + s]``, on the exact slope
of the cubic). ``|r'| = sqrt(1 + |y'|**2)`` is smooth, so both rules err by at most
``s**5 max|d^4 |r'| / dx^4| / (2880 V)``: on a 20 m interval of a path whose slope varies
over 100 m, about 1e-11 s, far below anything the clearance can feel. The obstacle centre is
piecewise affine in time (constant velocity, or a :class:`~ccm_opt.sim.obstacles.Track`'s
straight segments), written as one expression valid at every time::

    c(tau) = c_0 + u_0 tau + sum_j du_j max(tau - tau_j, 0)

(the velocity ``u_0`` at detection, and the change ``du_j`` of velocity at each later turn
``tau_j`` of the track), and the clearance is ``|r(x) - c(tau(x))| >= r_obstacle``.
"""

from __future__ import annotations

import dataclasses
import functools

import casadi as ca
import numpy as np

from .._casadi import interruptible, nlp_options
from ..models.hermite import interval_offset, interval_second, interval_slope
from ..models.kinematics import path_curvature
from ..sim.guidance.base import Event

__all__ = [
    "MAX_SLOPE",
    "REGION_NAMES",
    "LocalSolution",
    "build_ocp",
    "ipopt_solver",
    "path_samples",
    "region_events",
    "run_solver",
    "solve_local",
]

# the adaptive barrier update takes about two thirds of the monotone one's iterations here
IPOPT_DEFAULTS = {"tol": 1e-8, "mu_strategy": "adaptive"}
"""Ipopt options of the transcription unless overridden: the problem's own tolerance and
barrier strategy (Ipopt's silence is the solver registry's default,
:data:`ccm_opt._casadi.NLP_SOLVERS`, merged under these by
:func:`~ccm_opt._casadi.nlp_options`)."""
MAX_SLOPE = float(np.tan(np.radians(70.0)))
"""Default bound on the path's slope: headings within 70 deg of the commanded direction."""


def _integrands(p, u):
    """``kappa**2 |r'|``, ``kappa**2`` and ``|r'|`` of the path with slope p and y'' = u
    (:data:`~ccm_opt.models.kinematics.path_curvature`)."""
    pad = ca.DM.zeros(2 - p.shape[0])
    c = path_curvature.named(ca.vertcat(p, pad), ca.vertcat(u, pad))
    return c["curvature_squared"] * c["arc_rate"], c["curvature_squared"], c["arc_rate"]


class _IterationCallback(ca.Callback):
    """Ipopt's iteration callback: advances :attr:`bar` (a tqdm bar, or None) by one."""

    def __init__(self, name: str, sizes: dict) -> None:
        ca.Callback.__init__(self)
        self.sizes, self.bar = sizes, None
        self.construct(name, {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self.sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg) -> list:
        if self.bar is not None:
            self.bar.update(1)
        return [0]


def ipopt_solver(name: str, nlp: dict, options: tuple, progress: bool, expand: bool = False):
    """Ipopt on ``nlp``, and the iteration callback that drives a progress bar (or None).

    Parameters
    ----------
    name : str
        The solver's name (the callback's is ``name + "_iterations"``).
    nlp : dict
        ``x``, ``p``, ``f``, ``g`` (CasADi SX).
    options : tuple of (str, value)
        Ipopt's options.
    progress : bool
        Build the callback (:class:`_IterationCallback`; set its ``bar`` per solve).
    expand : bool, default False
        Expand an MX problem into SX before solving (CasADi's ``expand``): its derivatives
        are then evaluated without the MX virtual machine's overhead per call.

    Returns
    -------
    solver : casadi.Function
    callback : _IterationCallback or None
        To be kept alive with the solver that calls it.

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt.ocp.transcription import ipopt_solver
    >>> x, p = ca.SX.sym("x"), ca.SX.sym("p")
    >>> solver, callback = ipopt_solver("demo", {"x": x, "p": p, "f": (x - p) ** 2, "g": x},
    ...                                 (("print_level", 0), ("sb", "yes")), False)
    >>> round(float(solver(x0=0, p=3.0, lbg=-10, ubg=10)["x"]), 6), callback
    (3.0, None)
    """
    opts = {"print_time": False, "calc_lam_p": False, "ipopt": dict(options), "expand": expand}
    callback = None
    if progress:
        w, g, p = nlp["x"], nlp["g"], nlp["p"]
        sizes = {
            "x": w.numel(),
            "f": 1,
            "g": g.numel(),
            "lam_x": w.numel(),
            "lam_g": g.numel(),
            "lam_p": p.numel(),
        }
        callback = _IterationCallback(f"{name}_iterations", sizes)
        opts["iteration_callback"] = callback
    return ca.nlpsol(name, "ipopt", nlp, opts), callback


@functools.cache
def build_ocp(
    n: int,
    dims: int,
    n_sub: int,
    options: tuple,
    progress: bool = False,
    turns: int | None = None,
) -> tuple[ca.Function, dict]:
    """Ipopt solver of the transcription with ``n`` intervals; cached.

    The transcription is dimensionless: lengths are divided by the track length L, so the
    along-track coordinate runs over [0, 1], the slopes are unchanged and ``u`` is ``L y''``;
    this keeps the NLP equally well scaled for every encounter. Returns the solver and the
    layout: index ranges of the variables and constraint groups. Parameters ``p``: interval
    length h = 1 / n, ``c = V**2 / (a_max L)`` (0 without a limit), obstacle radius / L,
    obstacle center / L (local, 3), ``T_max V / L``. With ``progress`` the solver calls an
    iteration callback, ``layout["callback"]``, which advances the tqdm bar set as its
    ``bar`` attribute.

    With ``turns`` (an int, the number of later velocity changes of the obstacle; 0 for
    constant velocity) the obstacle moves (module notes): the variables gain the time
    ``tau`` [scaled by V / L] at each node, the constraints a last group ``"time"`` (one
    equality an interval), and the parameters, after the eight above, ``u_0 / V`` (3) and,
    for each turn, ``tau_j V / L`` and ``du_j / V`` (4 each). The obstacle center above is
    then its position at detection. ``turns=None`` builds the static problem, unchanged.
    """
    moving = turns is not None
    n_par = 8 + (3 + 4 * turns if moving else 0)
    p = ca.SX.sym("p", n_par)
    h, c_acc, ro, obs, t_max = p[0], p[1], p[3], p[4:7], p[7]
    y = ca.SX.sym("y", dims, n + 1)
    q = ca.SX.sym("q", dims, n + 1)  # slope y'
    u = ca.SX.sym("u", dims, n + 1)  # y''
    tau = ca.SX.sym("tau", n + 1) if moving else None  # time V / L at the nodes
    dyn, acc, clear, clock = [], [], [], []
    energy, duration = 0, 0
    for k in range(n):
        du = u[:, k + 1] - u[:, k]
        dyn.append(q[:, k + 1] - q[:, k] - h * (u[:, k] + u[:, k + 1]) / 2)
        dyn.append(
            y[:, k + 1] - interval_offset(y[:, k], q[:, k], u[:, k], u[:, k + 1] - u[:, k], h, h)
        )
        qm = q[:, k] + h * u[:, k] / 2 + h * du / 8
        um = (u[:, k] + u[:, k + 1]) / 2
        (f0, k0, s0), (fm, km, sm), (f1, _, s1) = (
            _integrands(q[:, k], u[:, k]),
            _integrands(qm, um),
            _integrands(q[:, k + 1], u[:, k + 1]),
        )
        energy += h / 6 * (f0 + 4 * fm + f1)
        duration += h / 6 * (s0 + 4 * sm + s1)
        if moving:
            clock.append(tau[k + 1] - tau[k] - h / 6 * (s0 + 4 * sm + s1))
        acc += [k0, km]
        for j in range(n_sub):
            s = h * j / n_sub
            off = interval_offset(y[:, k], q[:, k], u[:, k], u[:, k + 1] - u[:, k], h, s)
            if j:  # the a_lat limit between nodes too: u is linear and q quadratic in s
                slope = interval_slope(q[:, k], u[:, k], du, h, s)
                acc.append(_integrands(slope, interval_second(u[:, k], du, h, s))[1])
            center = obs
            if moving:  # the obstacle where it is when the vehicle reaches this sample
                when = _sample_time(tau[k], q[:, k], u[:, k], du, h, s) if j else tau[k]
                center = obs + p[8:11] * when
                for i in range(turns):
                    t_i, du_i = p[11 + 4 * i], p[12 + 4 * i : 15 + 4 * i]
                    center = center + du_i * ca.fmax(when - t_i, 0)
            rel = ca.vertcat(k * h + s - center[0], off - center[1 : 1 + dims])
            if dims == 1:
                rel = ca.vertcat(rel, center[2])  # the out-of-plane offset is not free
            clear.append(ro**2 - ca.sumsqr(rel))
    acc.append(_integrands(q[:, n], u[:, n])[1])
    n_acc = len(acc)
    g = ca.vertcat(
        *dyn,
        ca.vertcat(*acc) * c_acc**2 - 1,  # (V**2 kappa / a_max)**2 <= 1
        ca.vertcat(*clear),
        duration / t_max - 1,
        *clock,
    )
    w = ca.vertcat(ca.vec(y), ca.vec(q), ca.vec(u), *([tau] if moving else []))
    # the energy is V**3 / L times this integral
    solver, callback = ipopt_solver(
        f"ocp_{n}_{dims}", {"x": w, "p": p, "f": energy, "g": g}, options, progress
    )
    m = dims * (n + 1)
    n_fixed = 2 * dims * n + n_acc + n * n_sub + 1
    layout = {
        "y": slice(0, m),
        "q": slice(m, 2 * m),
        "u": slice(2 * m, 3 * m),
        "dynamics": slice(0, 2 * dims * n),
        "a_lat": slice(2 * dims * n, 2 * dims * n + n_acc),
        "clearance": slice(2 * dims * n + n_acc, 2 * dims * n + n_acc + n * n_sub),
        "duration": slice(n_fixed - 1, n_fixed),
        "n_g": g.numel(),
        "aux": ca.Function("aux", [w, p], [energy, duration]),
        "callback": callback,  # kept alive with the solver that calls it
    }
    if moving:
        layout["tau"] = slice(3 * m, 3 * m + n + 1)
        layout["time"] = slice(n_fixed, n_fixed + n)
    return solver, layout


def _arc_rate(slope):
    """``|r'(x)| = sqrt(1 + |y'|**2)`` (the arc rate of :data:`path_curvature`)."""
    return ca.sqrt(1 + ca.sumsqr(slope))


def _sample_time(tau0, q0, u0, du, h, s):
    """Time (scaled by V / L) at ``s`` into an interval that starts at ``tau0``: Simpson's
    rule on ``[0, s]`` of the exact arc rate of the cubic (module notes)."""

    def rate(z):
        return _arc_rate(interval_slope(q0, u0, du, h, z))

    return tau0 + s / 6 * (rate(0) + 4 * rate(s / 2) + rate(s))


def run_solver(solver, layout: dict, progress, **arguments) -> tuple[dict, dict]:
    """One interruptible solve: the iteration callback (if any) drives ``progress`` meanwhile.

    Parameters
    ----------
    solver : casadi.Function
        An ``nlpsol`` solver.
    layout : dict
        Its layout, with ``"callback"`` (an iteration callback, or None).
    progress : tqdm bar or None
        Set as the callback's ``bar`` for the solve, and cleared after it.
    **arguments
        The solver's inputs (``x0``, ``p``, ``lbx``, ...).

    Returns
    -------
    result, stats : dict
        The solver's outputs and its ``stats()``.

    Raises
    ------
    KeyboardInterrupt
        When the solve was interrupted (:func:`~ccm_opt._casadi.interruptible`).

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt.ocp.transcription import run_solver
    >>> x = ca.SX.sym("x")
    >>> solver = ca.nlpsol("s", "ipopt", {"x": x, "f": (x - 2) ** 2},
    ...                    {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"})
    >>> res, stats = run_solver(solver, {"callback": None}, None, x0=0.0)
    >>> round(float(res["x"]), 6), stats["success"]
    (2.0, True)
    """
    callback = layout.get("callback")
    if callback is not None:
        callback.bar = progress
    try:
        with interruptible() as stop:
            res = solver(**arguments)
            stop.check(solver.stats())
    finally:
        if callback is not None:
            callback.bar = None
    return res, solver.stats()


REGION_NAMES = {1: "detection", 2: "inflection", 3: "inflection", 4: "commanded line regained"}
"""What the optimal path's region labels are named where they begin: the detection, the
changes of the curvature's sign, and the rejoin."""


def region_events(t, regions) -> list:
    """The events where an optimal path's region label changes (named by :data:`REGION_NAMES`).

    Parameters
    ----------
    t : array_like (N,)
        Sample times [s].
    regions : array_like of int (N,)
        The region of each sample (0 before detection, 4 after the rejoin).

    Returns
    -------
    list of Event
        One per change, at the first sample of the new region.

    Examples
    --------
    >>> from ccm_opt.ocp.transcription import region_events
    >>> [(e.time, e.name) for e in region_events([0.0, 1.0, 2.0, 3.0], [0, 1, 1, 4])]
    [(1.0, 'detection'), (3.0, 'commanded line regained')]
    """
    regions = np.asarray(regions)
    events, prev = [], 0
    for k in np.flatnonzero(np.diff(regions) != 0):
        nxt = int(regions[k + 1])
        events.append(Event(float(t[k + 1]), REGION_NAMES.get(nxt, "region"), prev, nxt))
        prev = nxt
    return events


@dataclasses.dataclass(frozen=True, eq=False)
class LocalSolution:
    """One solve of the transcription, in the local frame.

    The path at the nodes and the solver's word (:func:`solve_local`,
    :func:`~ccm_opt.ocp.stagewise.solve_stagewise`).

    Attributes
    ----------
    x : np.ndarray
        Along-track coordinate of the nodes [m], ``(n + 1,)``.
    y : np.ndarray
        Cross-track offsets at the nodes [m], ``(dims, n + 1)``.
    q : np.ndarray
        Slopes ``y'`` at the nodes, ``(dims, n + 1)``.
    u : np.ndarray
        Second derivatives ``y''`` at the nodes [1/m], ``(dims, n + 1)``.
    energy : float
        ``integral a_lat**2 dt`` of the transcribed path [m^2/s^3] (Eq. 6.8).
    duration : float
        Maneuver time [s].
    status : str
        The solver's return status (Ipopt's, or ``"Solve_Succeeded"`` and
        ``"fatrop_status_<code>"`` for fatrop).
    success : bool
        Whether the solver converged.
    iterations : int
        The solver's iterations.
    stats : dict
        The solver's statistics (scalars).
    lam_dynamics : np.ndarray | None
        Multipliers of the dynamics (slope and offset equalities, per interval).
    lam_a_lat : np.ndarray | None
        Multipliers of the a_lat limit (nodes and samples between them).
    lam_clearance : np.ndarray | None
        Multipliers of the clearance samples.
    lam_duration : np.ndarray | None
        Multiplier of the duration bound ``T / T_max - 1 <= 0``.
    tau : np.ndarray | None
        For a moving obstacle, the time after detection at each node [s]; else None.
    lam_time : np.ndarray | None
        For a moving obstacle, multipliers of the clock's equalities; else None.
    lam_w : np.ndarray | None
        fatrop's multipliers of its own variables (to warm-start a re-solve); None for Ipopt.
    lam_g : np.ndarray | None
        fatrop's multipliers of its own constraints (to warm-start a re-solve); None for Ipopt.
    """

    x: np.ndarray
    y: np.ndarray
    q: np.ndarray
    u: np.ndarray
    energy: float
    duration: float
    status: str
    success: bool
    iterations: int
    stats: dict
    lam_dynamics: np.ndarray | None = None
    lam_a_lat: np.ndarray | None = None
    lam_clearance: np.ndarray | None = None
    lam_duration: np.ndarray | None = None
    tau: np.ndarray | None = None
    lam_time: np.ndarray | None = None
    lam_w: np.ndarray | None = None
    lam_g: np.ndarray | None = None

    @property
    def multipliers(self) -> dict:
        """The multipliers that are set, by constraint group (the ``lam_`` fields without
        their prefix, in the order declared)."""
        names = ("dynamics", "a_lat", "clearance", "duration", "time", "w", "g")
        values = ((name, getattr(self, f"lam_{name}")) for name in names)
        return {name: value for name, value in values if value is not None}


def solve_local(
    speed: float,
    a_max: float,
    obstacle: np.ndarray,
    obstacle_radius: float,
    length: float,
    dims: int,
    guess: tuple[np.ndarray, np.ndarray, np.ndarray],
    n: int,
    n_sub: int = 4,
    t_max: float = np.inf,
    options: dict | None = None,
    max_slope: float = MAX_SLOPE,
    progress=None,
    motion: tuple | None = None,
) -> LocalSolution:
    """Solve the transcription once.

    Parameters
    ----------
    speed, a_max, obstacle_radius : float
        V [m/s], the acceleration limit [m/s^2], the physical obstacle radius [m].
    obstacle : ndarray (3,)
        Obstacle center in the local frame [m] (at detection, for a moving obstacle).
    length : float
        Along-track distance from detection to rejoin, L [m].
    dims : {1, 2}
        Cross-track components: 1 in the plane of the first two local axes, 2 in 3D.
    guess : (y, q, u)
        Initial guess at the n + 1 nodes, each (dims, n + 1).
    n, n_sub : int
        Intervals and clearance samples per interval.
    t_max : float
        Upper bound on the maneuver duration [s].
    options : dict
        Ipopt options.
    max_slope : float
        Bound on ``|y'|`` at the nodes: the heading relative to the commanded line stays
        within ``atan(max_slope)`` (70 deg by default), where the along-track coordinate is a
        good parameter of the path.
    progress : tqdm bar, optional
        Advanced by one at each Ipopt iteration.
    motion : (ndarray (3,), sequence of (float, ndarray (3,))), optional
        A moving obstacle, in the local frame: its velocity at detection ``u_0`` [m/s] and,
        for each later turn, its time after detection ``tau_j`` [s] and change of velocity
        ``du_j`` [m/s] (module notes). None (the default) for an obstacle at rest: the
        static problem.

    Returns
    -------
    LocalSolution
        The nodes ``x``, the path ``y``, ``q``, ``u`` (dims, n + 1), ``energy`` [m^2/s^3],
        ``duration`` [s], ``status``, ``success``, ``iterations``, ``stats`` and the
        multipliers ``lam_dynamics``, ``lam_a_lat``, ``lam_clearance``, ``lam_duration``; with
        ``motion`` also ``tau``, the time after detection at each node [s], and ``lam_time``.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.ocp.transcription import solve_local
    >>> n = 40  # a bump around an obstacle 20 m right of a 600 m track
    >>> x = np.linspace(0.0, 600.0, n + 1)
    >>> bump = 80.0 * np.sin(np.pi * x / 600.0) ** 2
    >>> slope = np.gradient(bump, x)
    >>> guess = (bump[None], slope[None], np.gradient(slope, x)[None])
    >>> sol = solve_local(75.0, 49.0, np.array([300.0, 20.0, 0.0]), 50.0, 600.0, 1, guess, n)
    >>> sol.success, bool(sol.energy > 0)
    (True, True)
    """
    key = nlp_options("ipopt", IPOPT_DEFAULTS, options or {})
    turns = None if motion is None else len(motion[1])
    solver, lay = build_ocp(n, dims, n_sub, key, progress is not None, turns)
    c_acc = speed**2 / (a_max * length) if np.isfinite(a_max) else 0.0
    t_cap = t_max * speed / length if np.isfinite(t_max) else 1e3
    par = np.concatenate(
        [[1.0 / n, c_acc, 0.0, obstacle_radius / length], np.asarray(obstacle) / length, [t_cap]]
    )
    y0, q0, u0 = (np.asarray(a, dtype=float) for a in guess)
    w0 = np.concatenate(
        [(y0 / length).ravel(order="F"), q0.ravel(order="F"), (u0 * length).ravel(order="F")]
    )
    if motion is not None:
        turn_par = [
            [t_j * speed / length, *(np.asarray(du_j, dtype=float) / speed)]
            for t_j, du_j in motion[1]
        ]
        par = np.concatenate([par, np.asarray(motion[0], dtype=float) / speed, np.ravel(turn_par)])
        rate = np.sqrt(1.0 + np.sum(q0**2, axis=0))  # the guess's clock (trapezoid)
        clock = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) / n)])
        w0 = np.concatenate([w0, clock])
    lbx, ubx = np.full(w0.size, -np.inf), np.full(w0.size, np.inf)
    lbx[lay["q"]], ubx[lay["q"]] = -max_slope, max_slope
    for name in ("y", "q"):
        base = lay[name].start
        for node in (0, n):
            idx = base + node * dims + np.arange(dims)
            lbx[idx] = ubx[idx] = 0.0
    if motion is not None:
        lbx[lay["tau"]] = 0.0
        ubx[lay["tau"].start] = 0.0  # the clock starts at detection
    lbg = np.full(lay["n_g"], -np.inf)
    lbg[lay["dynamics"]] = 0.0
    ubg = np.zeros(lay["n_g"])
    if motion is not None:
        lbg[lay["time"]] = 0.0
    res, stats = run_solver(
        solver, lay, progress, x0=w0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg
    )
    w = np.asarray(res["x"]).ravel()
    lam = np.asarray(res["lam_g"]).ravel()
    e, t = (float(a) for a in lay["aux"](w, par))
    path = {
        name: scale * w[lay[name]].reshape((dims, n + 1), order="F")
        for name, scale in (("y", length), ("q", 1.0), ("u", 1.0 / length))
    }
    groups = ["dynamics", "a_lat", "clearance", "duration"]
    moving = {}
    if motion is not None:
        moving["tau"] = w[lay["tau"]] * length / speed
        groups.append("time")
    return LocalSolution(
        x=np.linspace(0.0, length, n + 1),
        **path,
        energy=speed**3 / length * e,
        duration=t * length / speed,
        status=stats["return_status"],
        success=bool(stats["success"]),
        iterations=int(stats["iter_count"]),
        stats={k: v for k, v in stats.items() if isinstance(v, int | float | str | bool)},
        **moving,
        **{f"lam_{name}": lam[lay[name]] for name in groups},
    )


def path_samples(sol: LocalSolution, per_interval: int = 20) -> tuple[np.ndarray, ...]:
    """Dense samples of the transcribed path: x, offsets y (dims, m), slopes, y''.

    Parameters
    ----------
    sol : LocalSolution
        From :func:`solve_local`.
    per_interval : int, default 20
        Samples in each interval, on the exact cubic of the transcription.

    Returns
    -------
    x : ndarray (M,)
        Along-track coordinate [m].
    y, slope, curvature : ndarray (dims, M)
        Offsets ``y`` [m], slopes ``y'`` and second derivatives ``y''`` [1/m].

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.ocp.transcription import LocalSolution, path_samples
    >>> x = np.linspace(0.0, 2.0, 3)  # y = x**2 / 2 on two intervals
    >>> sol = LocalSolution(x=x, y=(x**2 / 2)[None], q=x[None], u=np.ones((1, 3)), energy=0.0,
    ...                     duration=2.0, status="", success=True, iterations=0, stats={})
    >>> xs, ys, qs, us = path_samples(sol, per_interval=2)
    >>> xs.tolist(), ys.round(6).tolist()
    ([0.0, 0.5, 1.0, 1.5, 2.0], [[0.0, 0.125, 0.5, 1.125, 2.0]])
    """
    x, y, q, u = sol.x, sol.y, sol.q, sol.u
    h = x[1] - x[0]
    s = np.linspace(0.0, h, per_interval, endpoint=False)
    k = np.repeat(np.arange(x.size - 1), per_interval)
    ss = np.tile(s, x.size - 1)
    u0, du = u[:, k], u[:, k + 1] - u[:, k]
    ys = interval_offset(y[:, k], q[:, k], u0, du, h, ss)
    qs = interval_slope(q[:, k], u0, du, h, ss)
    us = interval_second(u0, du, h, ss)
    xs = np.append(x[k] + ss, x[-1])
    return (
        xs,
        np.column_stack([ys, y[:, -1:]]),
        np.column_stack([qs, q[:, -1:]]),
        np.column_stack([us, u[:, -1:]]),
    )
