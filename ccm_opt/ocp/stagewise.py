"""The transcription ordered stage by stage, for the structure-exploiting OCP solver fatrop.

The problem is that of :mod:`~ccm_opt.ocp.transcription`, written so that an OCP solver sees
its stages: the state at node ``k`` is ``x_k = (y_k, q_k, u_k, tau_k)`` (offset, slope,
``y''`` and the scaled clock ``tau = V t / L``), the control of interval ``k`` is
``v_k = u_{k+1}``, and each interval is one stage::

    x_{k+1} = F(x_k, v_k)                                  (gap-closing constraint)
    y_{k+1} = y_k + h q_k + h**2 u_k / 2 + h**2 (v_k - u_k) / 6     (the exact cubic)
    q_{k+1} = q_k + h (u_k + v_k) / 2,   u_{k+1} = v_k
    tau_{k+1} = tau_k + h / 6 (|r'(x_k)| + 4 |r'(x_k + h/2)| + |r'(x_{k+1})|)

with the interval's a_lat and clearance samples as its path constraints and its Simpson
energy term as its cost. The clock ``tau`` is the duration of the transcription summed stage
by stage (the same Simpson terms), so the bound ``T <= T_max`` is a constraint of the last
stage only. Every expression is the one of :func:`~ccm_opt.ocp.transcription.build_ocp`: the
feasible set and the energy are the same, and the two solutions agree to the solvers'
tolerances. Variables are ordered ``[x_0, v_0, x_1, v_1, ..., x_n]`` and the constraints of
stage ``k`` are its gap followed by its path constraints, the order fatrop's
``structure_detection="auto"`` reads.

The stage is one CasADi function called ``n`` times, so its C code (and its derivatives')
is small: with a C compiler, :func:`compile_fatrop_path` compiles the solver's functions once per
machine into the user cache directory (:func:`ccm_opt._cache.cached_library`, keyed by the
CasADi and ccm_opt versions and the generated code itself), and every later solver loads
them; a library that fails its checksum or does not load is rebuilt, and a compiler that is
missing or fails leaves the functions uncompiled, with a warning. Nothing is compiled
unasked.
"""

from __future__ import annotations

import functools
import os
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

from .._cache import CacheWarning, cached_library
from .._casadi import buffered_call, buffered_stats, interruptible
from ..models.hermite import interval_offset, interval_second, interval_slope
from . import reflight
from .transcription import MAX_SLOPE, LocalSolution, _integrands, _sample_time

__all__ = ["FATROP_DEFAULTS", "build_stagewise", "compile_fatrop_path", "solve_stagewise"]

_FATROP_SILENCE = {"print_level": 0}
"""fatrop's silence: the solver's part of the defaults (the registry of
:mod:`ccm_opt._casadi` holds NLP solvers of ``nlp_options``, not fatrop), apart from the
problem's own."""

FATROP_DEFAULTS = {
    **_FATROP_SILENCE,
    "tol": 1e-8,
    "mu_init": 1e-5,
    "mu_superlinear_decrease_power": 2.0,
}
"""fatrop's options of the transcription: silent (:data:`_FATROP_SILENCE`), Ipopt's
tolerance; the barrier starts at 1e-5 and falls quadratically once it falls superlinearly
(fatrop's defaults, 1e-1 and 1.5, take about 1.8 times the iterations on Table 5: 126 against
70 over its nine encounters, the guess being close to a solution in shape and every bound far
from active)."""


def _stage(dims: int, n_sub: int, turns: int | None) -> ca.Function:
    """One interval of the transcription: (x_k, v_k, x_{k+1}, x position, p) -> (gap, path
    constraints, Simpson energy term)."""
    moving = turns is not None
    n_par = 8 + (3 + 4 * turns if moving else 0)
    nx = 3 * dims + 1
    x, v, nxt = ca.SX.sym("x", nx), ca.SX.sym("v", dims), ca.SX.sym("next", nx)
    pos, p = ca.SX.sym("pos"), ca.SX.sym("p", n_par)
    h, c_acc, ro, obs = p[0], p[1], p[3], p[4:7]
    y, q, u, tau = x[:dims], x[dims : 2 * dims], x[2 * dims : 3 * dims], x[3 * dims]
    du = v - u
    qm, um = q + h * u / 2 + h * du / 8, (u + v) / 2
    q1 = q + h * (u + v) / 2
    (f0, k0, s0), (fm, km, sm), (f1, _, s1) = (
        _integrands(q, u),
        _integrands(qm, um),
        _integrands(q1, v),
    )
    acc, clear = [k0, km], []
    for j in range(n_sub):
        s = h * j / n_sub
        off = interval_offset(y, q, u, v - u, h, s)
        if j:
            slope = interval_slope(q, u, du, h, s)
            acc.append(_integrands(slope, interval_second(u, du, h, s))[1])
        center = obs
        if moving:
            when = _sample_time(tau, q, u, du, h, s) if j else tau
            center = obs + p[8:11] * when
            for i in range(turns):
                t_i, du_i = p[11 + 4 * i], p[12 + 4 * i : 15 + 4 * i]
                center = center + du_i * ca.fmax(when - t_i, 0)
        rel = ca.vertcat(pos + s - center[0], off - center[1 : 1 + dims])
        if dims == 1:
            rel = ca.vertcat(rel, center[2])
        clear.append(ro**2 - ca.sumsqr(rel))
    step = ca.vertcat(
        interval_offset(y, q, u, v - u, h, h), q1, v, tau + h / 6 * (s0 + 4 * sm + s1)
    )
    path = ca.vertcat(ca.vertcat(*acc) * c_acc**2 - 1, *clear)
    return ca.Function(
        "ocp_stage", [x, v, nxt, pos, p], [nxt - step, path, h / 6 * (f0 + 4 * fm + f1)]
    )


@functools.cache
def build_stagewise(
    n: int, dims: int, n_sub: int, turns: int | None = None, compiled: bool | str = True
) -> tuple[ca.Function, dict]:
    """fatrop solver of the stage-wise transcription with ``n`` intervals; cached.

    Parameters
    ----------
    n, dims, n_sub : int
        Intervals, cross-track components (1 or 2) and clearance samples per interval.
    turns : int, optional
        The moving obstacle's number of later velocity changes (None: at rest), as
        :func:`~ccm_opt.ocp.transcription.build_ocp`; the parameters are the same.
    compiled : bool or "build", default True
        Use the solver's functions compiled with the system's C compiler when the cache
        holds them (module notes); ``"build"`` compiles them first when it does not (what
        :func:`compile_fatrop_path` does, about 10 s per problem size). Without a compiler, or when
        compiling fails, they are evaluated by CasADi's virtual machine, with a warning.

    Returns
    -------
    solver : casadi.Function
        The ``nlpsol`` of fatrop (``structure_detection="auto"``).
    layout : dict
        ``lbg``, ``ubg``, ``nx`` (state size), ``step`` (variables per stage), the slices
        ``gap``, ``path`` (arrays of constraint indices per stage), ``final``, ``aux``
        (energy and duration of a solution) and ``compiled`` (whether it is).

    Notes
    -----
    The stage function ``F`` of the module notes; the NLP is ``min sum_k E_k(x_k, v_k)``
    subject to the gaps ``x_{k+1} - F(x_k, v_k) = 0``, the path constraints ``<= 0``, the
    initial conditions ``y_0 = q_0 = tau_0 = 0`` (after the first gap) and, at the last
    node, its a_lat limit, ``y_n = q_n = 0`` and ``tau_n <= T_max V / L``.

    Examples
    --------
    >>> from ccm_opt.ocp.stagewise import build_stagewise
    >>> solver, layout = build_stagewise(4, 1, 2, compiled=False)
    >>> layout["nx"], layout["step"], solver.size_in("x0")[0]
    (4, 5, 24)
    """
    stage = _stage(dims, n_sub, turns)
    nx, n_par = 3 * dims + 1, stage.size_in(4)[0]
    p = ca.MX.sym("p", n_par)
    xs = [ca.MX.sym(f"x{k}", nx) for k in range(n + 1)]
    vs = [ca.MX.sym(f"v{k}", dims) for k in range(n)]
    w, g, lbg, ubg, equality = [], [], [], [], []
    gaps, paths, energy = [], [], 0

    def add(expr, lower, upper) -> np.ndarray:
        start = sum(e.numel() for e in g)
        g.append(expr)
        lbg.append(np.full(expr.numel(), lower))
        ubg.append(np.full(expr.numel(), upper))
        equality.extend([lower == upper] * expr.numel())
        return np.arange(start, start + expr.numel())

    for k in range(n):
        w += [xs[k], vs[k]]
        gap, path, cost = stage(xs[k], vs[k], xs[k + 1], k * p[0], p)
        energy += cost
        gaps.append(add(gap, 0.0, 0.0))
        if k == 0:
            add(ca.vertcat(xs[0][: 2 * dims], xs[0][3 * dims]), 0.0, 0.0)
        paths.append(add(path, -np.inf, 0.0))
    last = xs[n]
    w.append(last)
    q_n, u_n = last[dims : 2 * dims], last[2 * dims : 3 * dims]
    final_acc = add(_integrands(q_n, u_n)[1] * p[1] ** 2 - 1, -np.inf, 0.0)
    add(last[: 2 * dims], 0.0, 0.0)
    final_time = add(last[3 * dims] - p[7], -np.inf, 0.0)
    wv, gv = ca.vertcat(*w), ca.vertcat(*g)
    nlp = {"x": wv, "p": p, "f": energy, "g": gv}
    opts = {
        "structure_detection": "auto",
        "equality": equality,
        "print_time": False,
        "fatrop": dict(FATROP_DEFAULTS),
    }
    name = f"ocp_stagewise_{n}_{dims}_{n_sub}_{'rest' if turns is None else turns}"
    lib = None
    if compiled:

        def source() -> str:
            symbolic = ca.nlpsol(name, "fatrop", nlp, opts)
            with tempfile.TemporaryDirectory() as tmp:
                cwd = os.getcwd()
                try:  # generate_dependencies writes into the working directory
                    os.chdir(tmp)
                    symbolic.generate_dependencies(f"{name}.c")
                    return Path(tmp, f"{name}.c").read_text()
                finally:
                    os.chdir(cwd)

        # the stage function and the recipe fix the source: a look-up generates none
        key = "\n".join(
            [stage.serialize(), name, repr(sorted(opts["fatrop"].items())), repr(equality)]
        )
        lib = cached_library(name, source, key=key, build=compiled == "build")
    solver = None
    if lib is not None:
        try:
            solver = ca.nlpsol(name, "fatrop", str(lib), opts)
        except RuntimeError as err:  # not the library it should be: solve uncompiled
            warnings.warn(
                f"{lib} is not a fatrop NLP ({str(err).splitlines()[-1]}): solving uncompiled",
                CacheWarning,
                stacklevel=2,
            )
            lib = None
    if solver is None:
        solver = ca.nlpsol(name, "fatrop", nlp, {**opts, "expand": True})
    aux = ca.Function("aux", [wv, p], [energy, last[3 * dims]]).expand()
    layout = {
        "lbg": np.concatenate(lbg),
        "ubg": np.concatenate(ubg),
        "nx": nx,
        "step": nx + dims,
        "gap": np.array(gaps),
        "path": np.array(paths),
        "final_a_lat": final_acc,
        "final_time": final_time,
        "aux": aux,
        "compiled": lib is not None,
    }
    return solver, layout


def compile_fatrop_path(
    n_intervals: int = 40, spaces: tuple = ("plane", "3d"), clearance_samples: int = 16
) -> dict:
    """Compile the fast path's functions once per machine, into the user cache.

    ``optimal_avoidance(..., solver="fatrop")`` uses compiled functions when the cache holds
    them and CasADi's virtual machine otherwise: compiling is never done unasked (it takes
    about 10 s of the cores per problem size and writes to the user's disk). Later processes
    load what is cached. Compiled are the fatrop transcription's functions and, by
    :func:`ccm_opt.ocp.reflight.compile_reflights`, the re-flight and the path curvature that the
    driver evaluates on its samples.

    Parameters
    ----------
    n_intervals : int, default 40
        The mesh of ``optimal_avoidance`` (its default). Its companion mesh, of half the
        intervals, and its first refinement, of twice as many (the estimate of the gap to the
        continuous optimum, :func:`~ccm_opt.optimal_avoidance`), are compiled too.
    spaces : tuple of {"plane", "3d"}, default both
        The searches to compile for.
    clearance_samples : int, default 16
        As ``optimal_avoidance``'s (its default).

    Returns
    -------
    dict
        ``{space: compiled}``: whether each space's transcription and re-flight are compiled
        (False without a compiler, warned).

    Examples
    --------
    >>> from ccm_opt.ocp import stagewise
    >>> stagewise.compile_fatrop_path  # doctest: +ELLIPSIS
    <function compile_fatrop_path at ...>
    """
    done = {}
    meshes = sorted({max(n_intervals // 2, 4), n_intervals, 2 * n_intervals})
    flown = [reflight.compile_reflights(n, spaces) for n in (n_intervals, 2 * n_intervals)]
    for space in spaces:
        dims = 1 if space == "plane" else 2
        build_stagewise.cache_clear()  # a solver built before without the library is dropped
        built = [
            build_stagewise(n, dims, clearance_samples, None, "build")[1]["compiled"]
            for n in meshes
        ]
        done[space] = all(built) and all(f[space] for f in flown)
    build_stagewise.cache_clear()
    return done


def solve_stagewise(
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
    max_slope: float = MAX_SLOPE,
    motion: tuple | None = None,
    compiled: bool = True,
    warm: LocalSolution | None = None,
) -> LocalSolution:
    """Solve the stage-wise transcription once with fatrop.

    Parameters
    ----------
    speed, a_max, obstacle, obstacle_radius, length, dims, guess : as in solve_local
        As :func:`~ccm_opt.ocp.transcription.solve_local`.
    n, n_sub, t_max, max_slope, motion : as in solve_local
        As :func:`~ccm_opt.ocp.transcription.solve_local`.
    compiled : bool, default True
        Use compiled functions (:func:`build_stagewise`).
    warm : LocalSolution, optional
        A previous solution of this shape: its multipliers start the solver (the primal
        start is ``guess``).

    Returns
    -------
    LocalSolution
        The fields of :func:`~ccm_opt.ocp.transcription.solve_local`, the multipliers mapped
        to its constraint groups (the dynamics as ``(q, y)`` pairs per interval, the
        duration's scaled as its ``T / T_max - 1 <= 0``), plus ``lam_w``, ``lam_g`` (this
        transcription's own, for a warm start).

    Notes
    -----
    The problem of :func:`~ccm_opt.ocp.transcription.build_ocp`, in the variables of the
    module notes: ``u_{k+1} = v_k``, the clock summing the Simpson duration terms.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.ocp.stagewise import solve_stagewise
    >>> n = 40
    >>> x = np.linspace(0.0, 600.0, n + 1)
    >>> bump = 80.0 * np.sin(np.pi * x / 600.0) ** 2
    >>> slope = np.gradient(bump, x)
    >>> guess = (bump[None], slope[None], np.gradient(slope, x)[None])
    >>> sol = solve_stagewise(75.0, 49.0, np.array([300.0, 20.0, 0.0]), 50.0, 600.0, 1, guess,
    ...                       n, compiled=False)
    >>> sol.success, bool(sol.energy > 0)
    (True, True)
    """
    turns = None if motion is None else len(motion[1])
    solver, lay = build_stagewise(n, dims, n_sub, turns, compiled)
    c_acc = speed**2 / (a_max * length) if np.isfinite(a_max) else 0.0
    t_cap = t_max * speed / length if np.isfinite(t_max) else 1e3
    par = np.concatenate(
        [[1.0 / n, c_acc, 0.0, obstacle_radius / length], np.asarray(obstacle) / length, [t_cap]]
    )
    if motion is not None:
        turn_par = [
            [t_j * speed / length, *(np.asarray(du_j, dtype=float) / speed)]
            for t_j, du_j in motion[1]
        ]
        par = np.concatenate([par, np.asarray(motion[0], dtype=float) / speed, np.ravel(turn_par)])
    y0, q0, u0 = (np.asarray(a, dtype=float) for a in guess)
    rate = np.sqrt(1.0 + np.sum(q0**2, axis=0))  # the guess's clock (trapezoid)
    clock = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) / n)])
    nx, step = lay["nx"], lay["step"]
    states = np.vstack([y0 / length, q0, u0 * length, clock[None]])  # (nx, n + 1)
    w0 = np.zeros(n * step + nx)
    index = np.arange(n + 1) * step
    for i in range(nx):
        w0[index + i] = states[i]
    for i in range(dims):
        w0[index[:-1] + nx + i] = states[2 * dims + i, 1:]
    lbx, ubx = np.full(w0.size, -np.inf), np.full(w0.size, np.inf)
    for i in range(dims):
        lbx[index + dims + i], ubx[index + dims + i] = -max_slope, max_slope
    lbg, ubg = lay["lbg"], lay["ubg"]
    lam_x0, lam_g0 = (
        (np.zeros(w0.size), np.zeros(lbg.size)) if warm is None else (warm.lam_w, warm.lam_g)
    )
    # through the solver's buffer: no conversion of its arrays to CasADi matrices and back
    args = {
        "x0": w0,
        "p": par,
        "lbx": lbx,
        "ubx": ubx,
        "lbg": lbg,
        "ubg": ubg,
        "lam_x0": lam_x0,
        "lam_g0": lam_g0,
    }
    with interruptible() as stop:
        res = buffered_call(solver, *(args[solver.name_in(i)] for i in range(solver.n_in())))
        stats = buffered_stats(solver)
        stop.check(stats)
    res = dict(zip(solver.name_out(), res, strict=True))
    w, lam = res["x"], res["lam_g"]
    e, t = (float(a[0]) for a in buffered_call(lay["aux"], w, par))
    status = stats.get("return_status")
    node = w[: n * step + nx].copy()
    node_idx = np.arange(n + 1)[:, None] * step + np.arange(nx)[None, :]
    states = node[node_idx].T  # (nx, n + 1)
    gap = lam[lay["gap"]]  # (n, nx): y, q, u, tau
    path = lam[lay["path"]]  # (n, n_sub + 1 + n_sub)
    moving = {}
    if motion is not None:
        moving = {"tau": states[3 * dims] * length / speed, "lam_time": gap[:, 3 * dims]}
    return LocalSolution(
        x=np.linspace(0.0, length, n + 1),
        y=length * states[0:dims],
        q=1.0 * states[dims : 2 * dims],
        u=1.0 / length * states[2 * dims : 3 * dims],
        energy=speed**3 / length * e,
        duration=t * length / speed,
        status="Solve_Succeeded" if stats["success"] else f"fatrop_status_{status}",
        success=bool(stats["success"]),
        iterations=int(stats["iter_count"]),
        stats={k: v for k, v in stats.items() if isinstance(v, int | float | str | bool)},
        lam_dynamics=np.hstack([gap[:, dims : 2 * dims], gap[:, :dims]]).ravel(),
        lam_a_lat=np.concatenate([path[:, : n_sub + 1].ravel(), lam[lay["final_a_lat"]]]),
        lam_clearance=path[:, n_sub + 1 :].ravel(),
        lam_duration=lam[lay["final_time"]] * t_cap,
        **moving,
        lam_w=res["lam_x"],
        lam_g=lam,
    )
