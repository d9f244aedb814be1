"""Optimal avoidance radius (thesis Sec. 6.4.1) on Ipopt or SQP, one case or a batch.

The problem, for a speed V, detection distance dd, obstacle radius r_obstacle and limit a_max:

    minimize    cost(R_sphere)                       ("thesis": Eq. 6.14, "energy": Eq. 6.8)
    subject to  V**2 / R_sphere <= a_max             (6.9,  region 2)
                V**2 / R2       <= a_max             (6.10, regions 1 and 3; R2 from Eq. 4.8)
                r_obstacle <= R_sphere <= dd         (6.11)

Both acceleration limits are monotone in R_sphere, so, as the thesis does in Eq. 6.13, they
combine with 6.11 into the bounds ``R_min <= R_sphere <= R_max``; the NLP solver solves the
problem in that form (bounds on the one decision variable, scaled to ``R_sphere / dd``), which
keeps the KKT system of a batch diagonal. The solver is Ipopt (an interior-point method) or
CasADi's ``sqpmethod`` (sequential quadratic programming, Sec. 6.3, with the active-set QP
solver ``qrqp``), chosen by name in :data:`~ccm_opt._casadi.NLP_SOLVERS`. The multipliers of the
four original constraints follow from the bound multipliers at the polished answer, and the
KKT certificate checks them against CasADi's derivatives of the original, unscaled problem, so
it certifies the problem as stated above, whichever solver found the point.

A batch is one NLP: its cases are separable, so one solver run with one variable per case
solves them all at once (in chunks of up to 4096 cases).

For a vehicle that lags the command by an effective delay ``lead`` (a dynamics model's
``lead``), the obstacle constraint (6.11) is on the sphere the vehicle keeps,
``R_sphere - V lead sin(chi1) >= r_obstacle`` (the lag's first-order loss,
:data:`~ccm_opt.models.lag.lag_clearance_loss`); it too is a lower bound on ``R_sphere``
(see :func:`optimize_radius`, Notes), so every method solves the same bounded problem.

Every input lies in :data:`INPUT_RANGE` (SI units): within it every quantity the problem
evaluates (``V**2 / a_max``, the costs up to ``V**4 / R**2`` and their derivatives) is a finite
float, so a case beyond the limits is an answer with its numbers, never an overflow.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import math
import os
import warnings
from concurrent.futures import ThreadPoolExecutor

import casadi as ca
import numpy as np
import pandas as pd
from tqdm import tqdm  # the text bar: no widget library needed in notebooks

from .._cache import CacheWarning, cached_library, library_dir
from .._casadi import (
    NLP_SOLVERS,
    SymbolicFunction,
    default_options,
    interruptible,
    nlp_options,
    plugin_options,
)
from .._validation import (
    broadcast_named,
    check_choice,
    check_flag,
    check_scalars,
    in_range,
    positive_array,
    whole_number,
)
from .._validation import time_weight as time_weight_of
from ..errors import InvalidParameterError
from ..models import geometry
from ..models.lag import lag_clearance_loss
from ..models.objectives import CLOSED_FORM_RATIO, OBJECTIVES
from .results import (
    CONSTRAINTS,
    KKTCertificate,
    Multipliers,
    RadiusSolution,
    _lagged_keys,
    status_categorical,
)

__all__ = [
    "INPUT_RANGE",
    "METHODS",
    "NLP_DEFAULTS",
    "OBJECTIVES",
    "KKTCertificate",
    "Multipliers",
    "RadiusSolution",
    "compile_radius_nlps",
    "optimize_radius",
    "optimize_radius_batch",
]

METHODS = ("kkt", "closed_form", "grid")
"""``kkt``: an NLP solver (Ipopt or SQP); ``closed_form``: stationary point clipped to the
bounds; ``grid``: 1 m grid."""

IPOPT_DEFAULTS = {
    # Ipopt starts near the answer (the best of nine probe radii), hence a small barrier
    "mu_init": 1e-3,
    # Ipopt finds the active set and a point within ~1e-6; the active-set polish after it
    # (two projected Newton steps, see _polish) takes the answer the last way to rounding,
    # so a tighter tol would only add iterations.
    "tol": 1e-6,
    # The Hessian of a batch is diagonal, so its factorisation is exact and the iterative
    # refinement Ipopt does by default only costs time (about a third of a solve).
    "min_refinement_steps": 0,
    # Keep the iterates inside the true bounds, so an active bound is met to ~1e-10 relative.
    "bound_relax_factor": 0.0,
}
"""Ipopt options of the radius NLP unless overridden (keyword arguments of the solvers);
silence comes from the registry, :data:`~ccm_opt._casadi.NLP_SOLVERS`."""

SQPMETHOD_DEFAULTS = {
    # the stopping test of Ipopt's tol, on the scaled problem (cost / its value at dd / 2,
    # R_sphere / dd); the polish after it takes the answer the rest of the way, as for Ipopt
    "tol_du": 1e-6,
    "tol_pr": 1e-6,
}
"""``sqpmethod`` options of the radius NLP unless overridden (the QP solver ``qrqp`` and
silence come from the registry, :data:`~ccm_opt._casadi.NLP_SOLVERS`)."""

NLP_DEFAULTS = {"ipopt": IPOPT_DEFAULTS, "sqpmethod": SQPMETHOD_DEFAULTS}
"""The radius problem's defaults for each solver of :data:`~ccm_opt._casadi.NLP_SOLVERS`."""
_MAX_CHUNK = {"ipopt": 4096, "sqpmethod": 256}
"""Cases per NLP for each solver. An active-set QP takes one iteration per bound it activates,
each costing O(cases), so SQP's work grows as the square of a chunk: 256 keeps it near
Ipopt's time per case (an interior-point iteration costs O(cases), whatever the active set)."""
_MAX_GRID = 10**7  # radii a grid may scan in one call (80 MB of costs)

INPUT_RANGE = (1e-50, 1e50)
"""Smallest and largest magnitude of every number given to the radius and joint problems
(speeds [m/s], lengths [m], accelerations [m/s^2], the price on time [m^2/s^4], the lead
[s]; the obstacle radius, the price on time and the lead may also be 0). Far beyond anything
physical, and narrow enough that every quantity evaluated from them stays a finite float (the
fourth power of a speed over the square of a radius included): a value outside raises
:class:`~ccm_opt.errors.InvalidParameterError`."""


def _in_range(name: str, arr, allow_zero: bool = False) -> np.ndarray:
    """``arr`` (already finite and positive, or non-negative) within :data:`INPUT_RANGE`."""
    return in_range(name, arr, INPUT_RANGE, allow_zero=allow_zero, source="INPUT_RANGE")


# --------------------------------------------------------------------------------------------
# symbolic pieces, built once per objective


@functools.cache
def _kkt_parts(objective: str) -> SymbolicFunction:
    """Cost, its derivative, the four constraints of Sec. 6.4.1 and their derivatives."""
    cost_fn = OBJECTIVES[objective].casadi

    def build(v, dd, ro, amax, rs, w):
        f = cost_fn(v, dd, rs, w)
        rr = geometry.r2.casadi(dd, rs, 0)
        lat = geometry.lateral_acceleration.casadi
        c = ca.vertcat(lat(v, rs) - amax, lat(v, rr) - amax, ro - rs, rs - dd)
        return [f, ca.gradient(f, rs), c, ca.jacobian(c, rs)]

    names = ("speed", "detection_distance", "obstacle_radius", "a_max", "r", "time_weight")
    ins = [(n, 1) for n in names]
    outs = [("f", (1, 1)), ("df", (1, 1)), ("c", (4, 1)), ("dc", (4, 1))]
    return SymbolicFunction(f"kkt_{objective}", ins, outs, build)


@functools.cache
def _derivatives(objective: str) -> SymbolicFunction:
    """First and second derivative of the cost with respect to R_sphere."""
    cost_fn = OBJECTIVES[objective].casadi

    def build(v, dd, rs, w):
        df = ca.gradient(cost_fn(v, dd, rs, w), rs)
        return [df, ca.gradient(df, rs)]

    ins = [("speed", 1), ("detection_distance", 1), ("r", 1), ("time_weight", 1)]
    return SymbolicFunction(f"d_{objective}", ins, [("df", (1, 1)), ("d2f", (1, 1))], build)


@functools.cache
def _lag_parts() -> SymbolicFunction:
    """The lag's clearance loss ``V lead sin(chi1)`` on the path and its derivative in R."""

    def build(v, dd, lead, rs):
        loss = lag_clearance_loss.casadi(v, lead, dd, rs, 0.0)[0]
        return [loss, ca.gradient(loss, rs)]

    ins = [("speed", 1), ("detection_distance", 1), ("lead", 1), ("r", 1)]
    return SymbolicFunction("lag_loss", ins, [("loss", (1, 1)), ("dloss", (1, 1))], build)


def _lagged_root(rho, kappa, max_iter=100):
    """The root ``x`` of ``x (1 - kappa / (1 + x**2)) = rho``, ``0 <= kappa < 1``, ``rho >= 0``.

    Safeguarded Newton, vectorised: the root lies in ``[rho, rho + kappa / 2]`` (the loss
    ``kappa x / (1 + x**2)`` is between 0 and ``kappa / 2``), a bracket each iterate narrows;
    a Newton step that leaves it is replaced by bisection. The derivative is at least
    ``1 - kappa`` (see :func:`optimize_radius`, Notes), so Newton converges quadratically
    and stops when a step is below a few rounding units of the root.
    """
    eps = np.finfo(float).eps
    lo, hi = rho.copy(), rho + 0.5 * kappa
    # the root of x (1 - kappa / (1 + rho**2)) = rho: the loss's slope at the obstacle
    x = np.clip(rho * (1 + rho**2) / (1 + rho**2 - kappa), lo, hi)
    todo = np.ones(x.shape, dtype=bool)
    for _ in range(max_iter):
        xi, k, r = x[todo], kappa[todo], rho[todo]
        s = 1.0 + xi * xi
        phi = xi - k * xi / s - r
        dphi = 1.0 - k * (1.0 - xi * xi) / (s * s)
        lo_i = np.where(phi <= 0, xi, lo[todo])
        hi_i = np.where(phi >= 0, xi, hi[todo])
        new = xi - phi / dphi
        outside = ~((new >= lo_i) & (new <= hi_i))
        new = np.where(outside, 0.5 * (lo_i + hi_i), new)
        done = np.abs(new - xi) <= 4 * eps * np.abs(xi)
        x[todo], lo[todo], hi[todo] = new, lo_i, hi_i
        todo[np.flatnonzero(todo)[done]] = False
        if not todo.any():
            break
    return x


def _lagged_obstacle(v, dd, ro, lead):
    """The lower bound the lagged obstacle constraint sets, and where the lag's loss is valid.

    Returns ``r_obstacle_lagged`` (``r_obstacle`` itself where ``lead = 0``, NaN where the
    first-order loss is not valid) and ``2 V lead < dd``.
    """
    valid = 2.0 * v * lead < dd
    out = np.where(valid, ro, np.nan)
    lag = valid & (lead > 0)
    if lag.any():
        d = dd[lag]
        x = _lagged_root(ro[lag] / d, 2.0 * v[lag] * lead[lag] / d)
        out[lag] = np.maximum(x * d, ro[lag])  # the root is never below r_obstacle
    return out, valid


def _bound_multipliers(rs, lo, hi, df):
    """lambda_1, lambda_2 of Eq. 6.14 from stationarity at a point on or inside the bounds."""
    at_lo, at_hi = rs <= lo, rs >= hi
    lam_lo = np.where(at_lo, np.maximum(df, 0.0), 0.0)
    lam_hi = np.where(at_hi & ~at_lo, np.maximum(-df, 0.0), 0.0)
    return lam_lo, lam_hi


def _polish(v, dd, w, lo, hi, rs, objective, steps=2):
    """Active-set polish of an interior-point answer: projected Newton steps on the cost.

    An interior-point solution sits ``O(mu / lambda)`` inside an active bound, which for a
    bound with a tiny multiplier can be 1e-5 m; a few projected Newton steps from Ipopt's
    point put it on the bound (or on the stationary point) to rounding. The step is kept only
    where it reduces the projected-gradient residual, so it can never worsen an answer.
    """
    deriv = _derivatives(objective)

    def residual(r, df):
        return np.abs(r - np.clip(r - df * (hi - lo), lo, hi))

    df0, d2f = _evaluate(deriv, v, dd, rs, w)
    new, df, res0 = rs, df0, residual(rs, df0)
    for _ in range(steps):
        step = np.where(d2f > 0, -df / np.where(d2f > 0, d2f, 1.0), 0.0)
        new = np.clip(new + step, lo, hi)
        df, d2f = _evaluate(deriv, v, dd, new, w)
    better = residual(new, df) <= res0
    rs, df = np.where(better, new, rs), np.where(better, df, df0)
    return rs, *_bound_multipliers(rs, lo, hi, df)


_BLOCK = 64
"""Cases per symbolic block of a large chunk's NLP (see :func:`_solver`)."""


@functools.cache
def _block(objective: str, b: int, slot: int) -> ca.Function:
    """The scaled cost of ``b`` cases, summed: ``(x [b], p [4 x b]) -> f``, one SX function.

    Each case's cost is divided by its value at ``R_sphere = dd / 2`` so that every case is
    equally well scaled, whatever its speed and distance; ``x = R_sphere / dd``; the rows of
    ``p`` are speed, detection distance, time weight and cost at ``dd / 2``.
    """
    cost_fn = OBJECTIVES[objective].casadi.map(b)
    x = ca.SX.sym("x", b)
    p = ca.SX.sym("p", 4, b)
    v, dd, w, ref = p[0, :], p[1, :], p[2, :], p[3, :]
    f = ca.sum2(cost_fn(v, dd, x.T * dd, w) / ref)
    return ca.Function(f"radius_{objective}_block{b}_{slot}", [x, p], [f], ["x", "p"], ["f"])


@functools.cache
def _solver(
    objective: str, n: int, options: tuple, slot: int = 0, solver: str = "ipopt"
) -> ca.Function:
    """NLP solver for ``n`` separable cases: decision ``x = R_sphere / dd``, one per case.

    The cost is :func:`_block`'s scaled cost. Up to :data:`_BLOCK` cases it is one SX
    expression; beyond, ``n`` is a multiple of :data:`_BLOCK` (:func:`_padded_size`) and the
    NLP maps one block function over ``n / _BLOCK`` blocks. Building a solver differentiates
    its expression (gradient, Hessian, their sparsity): a flat expression of ``n`` cases costs
    O(n) symbolic work (0.7 s at 4096 cases), a map of one block costs that of one block, a few
    milliseconds whatever ``n``, and evaluates each block as fast as the flat expression (the
    Hessian stays diagonal). ``slot`` gives each thread its own solver instance, and its own
    block function.

    For Ipopt, the NLP's functions compiled by :func:`compile_radius_nlps` are used when they are
    in the cache (the library of :func:`_nlp_library`: the same problem, one case's cost mapped).
    """
    opts = plugin_options(solver, options)
    name = f"radius_{objective}_{n}_{solver}"
    library = _nlp_library(objective, n) if solver == "ipopt" else None
    if library is not None:
        try:
            return ca.nlpsol(name, NLP_SOLVERS[solver].plugin, str(library), opts)
        except RuntimeError as err:  # not the library it should be: solve uncompiled
            warnings.warn(
                f"{library} is not a radius NLP ({str(err).splitlines()[-1]}): solving uncompiled",
                CacheWarning,
                stacklevel=2,
            )
    if n <= _BLOCK:
        x = ca.SX.sym("x", n)
        p = ca.SX.sym("p", 4 * n)
        f = _block(objective, n, slot)(x, ca.reshape(p, 4, n))
    else:
        m = n // _BLOCK
        x = ca.MX.sym("x", n)
        p = ca.MX.sym("p", 4 * n)
        f = ca.sum2(
            _block(objective, _BLOCK, slot).map(m)(ca.reshape(x, _BLOCK, m), ca.reshape(p, 4, n))
        )
    if opts.get("qpsol") == "qrqp" and isinstance(opts.get("qpsol_options"), dict):
        # an active-set QP activates one bound per iteration and a batch can have a bound
        # active in every case: allow that many, and more (qrqp's default is 1000)
        opts["qpsol_options"].setdefault("max_iter", max(1000, 2 * n + 10))
    nlp = {"x": x, "p": p, "f": f}
    return ca.nlpsol(name, NLP_SOLVERS[solver].plugin, nlp, opts)


def _evaluate(fn: SymbolicFunction, *args) -> tuple[np.ndarray, ...]:
    """``fn``'s numeric call at 1-D arrays of one length (or scalars), its outputs as a tuple
    (one output or several alike)."""
    out = fn(*args)
    return out if isinstance(out, tuple) else (out,)


# --------------------------------------------------------------------------------------------
# compiled functions


def _hot_formulas(objective: str) -> list[SymbolicFunction]:
    """The formulas a batch of ``objective`` evaluates at every case."""
    return [
        OBJECTIVES[objective],
        _derivatives(objective),
        _kkt_parts(objective),
        geometry.radius_bounds,
        geometry.r2,
        _lag_parts(),
    ]


def _oracle(objective: str, n: int) -> dict:
    """The NLP of :func:`_solver` for compiling: one case's scaled cost mapped over ``n``.

    Compiled, a loop over one case runs as fast as a loop over blocks of 64, and its C code
    is a 64th of the size: it compiles in a fraction of a second, not three."""
    x = ca.MX.sym("x", n)
    p = ca.MX.sym("p", 4 * n)
    f = ca.sum2(_block(objective, 1, 0).map(n)(x.T, ca.reshape(p, 4, n)))
    return {"x": x, "p": p, "f": f}


def _oracle_key(objective: str, n: int) -> str:
    """The text fixing :func:`_oracle`'s generated code: one case's code, ``n``, the recipe."""
    gen = ca.CodeGenerator(f"radius_{objective}_case", {"with_header": False})
    gen.add(_block(objective, 1, 0))
    return gen.dump() + f"\n/* {n} cases: x [n], p [4 n], f = sum of the case map; ipopt */\n"


_NLP_PARTS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")


@functools.cache
def _nlp_library(objective: str, n: int, build: bool = False):
    """The compiled library of the ``n``-case NLP's functions, or None (see
    :func:`compile_radius_nlps`).

    Without ``build`` only looked up, and only where the cache's directory exists."""
    if not build and not library_dir().exists():
        return None

    def source() -> str:
        quiet = default_options("ipopt", {})
        nlp = ca.nlpsol(f"radius_{objective}_{n}", "ipopt", _oracle(objective, n), quiet)
        gen = ca.CodeGenerator(f"radius_{objective}_{n}", {"with_header": False})
        gen.add(nlp.oracle())
        for part in _NLP_PARTS:  # the functions Ipopt calls, by the names nlpsol loads
            gen.add(nlp.get_function(part))
        return gen.dump()

    return cached_library(
        f"radius_{objective}_{n}", source, key=_oracle_key(objective, n), build=build
    )


def _all_chunk_sizes() -> list[int]:
    """Every solver size a chunk is padded to (:func:`_padded_size`), up to the largest chunk."""
    small = [1 << k for k in range(_BLOCK.bit_length())]
    return small + list(range(2 * _BLOCK, _MAX_CHUNK["ipopt"] + 1, _BLOCK))


def compile_radius_nlps(objectives=None, batch_sizes=None, threads: int | None = None) -> int:
    """Compile the radius batch's functions with the C compiler, once per machine.

    The formulas a batch evaluates at every case and the NLP functions Ipopt calls (cost,
    gradient, Hessian) are written as C by CasADi, compiled by the system C compiler and kept
    in the user's cache directory (:func:`ccm_opt._cache.cache_dir`: ``CCM_OPT_CACHE_DIR``,
    else ``$XDG_CACHE_HOME/ccm_opt``, else ``~/.cache/ccm_opt``). Every later batch, in this
    process or any other, loads them from there without being asked; nothing is compiled
    unless this function is called.

    Parameters
    ----------
    objectives : sequence of str, optional
        The objectives to compile for; default all of :data:`OBJECTIVES`.
    batch_sizes : sequence of int, optional
        Numbers of feasible cases whose chunks' NLPs to compile (a batch of 10,000 cases
        runs four chunks of 2,560 padded cases); default every chunk size a batch can have
        (70 sizes, about 0.3 s each per objective, compiled ``threads`` at a time).
    threads : int, optional
        Compilers run side by side; default the number of cores.

    Returns
    -------
    int
        The number of libraries now in the cache for these objectives and sizes (fewer than
        asked, with a :class:`~ccm_opt._cache.CacheWarning` each, when a compile failed or no
        C compiler was found: those functions run uncompiled, as before).

    Raises
    ------
    InvalidParameterError
        For an unknown objective or a batch size that is not a positive whole number.

    Notes
    -----
    Why an explicit call, and not a compile in the background of the first batch: compiling
    every size takes a minute of the machine's cores and writes to the user's disk, which a
    library call should not do unasked; a background compile would also make the first
    batches' timings depend on when it finished. Called once (a setup step, or the first
    line of a long study), it makes every later process as fast as a warm one.

    The compiled functions are the same CasADi expressions compiled without contracting a
    multiply and an add (:data:`ccm_opt._cache.FLAGS`): the formulas give the same numbers
    bit for bit, and the NLP the same iterates to rounding (its cost's sum is over cases,
    not blocks of 64). Only Ipopt's NLP is compiled; ``solver="sqpmethod"`` uses the
    compiled formulas and its own NLP.

    Examples
    --------
    Once per machine, ``ccm_opt.optimize.radius.compile_radius_nlps()``. Without a C compiler it
    warns and compiles nothing, and every batch runs uncompiled, as before:

    >>> import os, tempfile, warnings
    >>> os.environ["CCM_OPT_CACHE_DIR"] = tempfile.mkdtemp()
    >>> os.environ["CC"] = "no-such-compiler"
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     compile_radius_nlps(["energy"], batch_sizes=[100])
    0
    >>> str(caught[0].message)[:18]
    'no C compiler foun'
    >>> del os.environ["CCM_OPT_CACHE_DIR"], os.environ["CC"]
    """
    objs = list(OBJECTIVES) if objectives is None else list(objectives)
    for obj in objs:
        check_choice("objective", obj, OBJECTIVES)
    if batch_sizes is None:
        sizes = _all_chunk_sizes()
    else:
        sizes = sorted(
            {
                int(_padded_size(e1 - e0))
                for n in batch_sizes
                for e0, e1 in _chunk_edges(whole_number("batch_sizes", n), "ipopt")
                if e1 > e0
            }
        )
    if threads is None:
        threads = os.cpu_count() or 1
    whole_number("threads", threads)
    formulas = list({id(fn): fn for obj in objs for fn in _hot_formulas(obj)}.values())
    jobs = [(obj, n) for obj in objs for n in sizes]
    with ThreadPoolExecutor(max(1, int(threads))) as pool:
        done = list(pool.map(lambda fn: fn.compile(build=True), formulas))
        libs = list(pool.map(lambda job: _nlp_library(*job, build=True), jobs))
    _nlp_library.cache_clear()
    _solver.cache_clear()
    return sum(done) + sum(lib is not None for lib in libs)


# --------------------------------------------------------------------------------------------
# solving


def _validate(
    speed,
    detection_distance,
    obstacle_radius,
    a_max,
    objective,
    method,
    options,
    time_weight,
    function,
    solver="ipopt",
    lead=None,
):
    check_choice("objective", objective, OBJECTIVES)
    check_choice("method", method, METHODS)
    check_choice("solver", solver, NLP_SOLVERS)
    if method != "kkt" and solver != "ipopt":
        raise InvalidParameterError("solver", solver, f"applies to method='kkt', not {method!r}")
    weight = _in_range("time_weight", time_weight_of(objective, time_weight), True)
    arrays = {
        "speed": positive_array("speed", speed),
        "detection_distance": positive_array("detection_distance", detection_distance),
        # a point obstacle (radius 0, as in the thesis's Tables 1-3) is a valid case
        "obstacle_radius": positive_array("obstacle_radius", obstacle_radius, allow_zero=True),
        "a_max": positive_array("a_max", a_max),
    }
    for name, arr in arrays.items():
        _in_range(name, arr, allow_zero=name == "obstacle_radius")
    arrays["time_weight"] = weight
    if lead is None:  # not given: no lag
        arrays["lead"] = np.zeros(())
    else:
        arrays["lead"] = _in_range("lead", positive_array("lead", lead, allow_zero=True), True)
    v, dd, ro, am, w, lag = broadcast_named(**arrays)
    bad = dd <= ro
    if bad.any():
        i = np.flatnonzero(bad.ravel())[0]
        raise InvalidParameterError(
            "detection_distance",
            float(dd.ravel()[i]),
            f"must exceed obstacle_radius={float(ro.ravel()[i])}",
        )
    key = None  # the solver's options, for method="kkt" only
    if method == "kkt":
        key = nlp_options(
            solver, NLP_DEFAULTS[solver], options, function=function, keywords=_KEYWORDS[function]
        )
    elif options:
        # a misspelled keyword is a TypeError whatever the method; a real option is misplaced
        nlp_options(
            solver, NLP_DEFAULTS[solver], options, function=function, keywords=_KEYWORDS[function]
        )
        raise InvalidParameterError(
            f"{solver}_options", options, f"{solver} options apply to method='kkt', not {method!r}"
        )
    return v, dd, ro, am, w, lag, key


def _infeasible_detail(r_min, r_max, r2_low, r13_high, ro, dd, v=0.0, lead=0.0) -> str:
    """The detail of ``Infeasible_Limits``: which limits collide, and the radii they demand
    (``ro`` the obstacle's bound, lagged when ``lead > 0``)."""
    if not 2 * v * lead < dd:
        return (
            f"the lag's loss V lead = {v * lead:.6g} m is not small against dd / 2 = "
            f"{0.5 * dd:.6g} m"
        )
    obstacle = (
        "lagged obstacle constraint (6.11 with the lag's loss)"
        if lead > 0
        else ("obstacle radius (6.11)")
    )
    low = "region-2 acceleration limit (6.9)" if r2_low >= ro else obstacle
    high = "region-1/3 acceleration limit (6.10)" if r13_high <= dd else "detection distance"
    return (
        f"the {low} needs r_sphere >= {r_min:.6g} m but the {high} needs r_sphere <= {r_max:.6g} m"
    )


def _padded_size(m: int) -> int:
    """Solver size for a chunk of ``m`` cases: powers of two up to 64, then multiples of 64,
    so a bounded set of cached solvers serves every batch with little padding."""
    return 1 << (m - 1).bit_length() if m <= 64 else -(-m // 64) * 64


def _start(v, dd, w, lo, hi, objective, probes=9):
    """The NLP's starting radius: the best of a few probes spread over [R_min, R_max]."""
    frac = np.linspace(0.02, 0.98, probes)
    radii = lo[:, None] + (hi - lo)[:, None] * frac
    rep = (np.repeat(a, probes) for a in (v, dd))
    (cost,) = _evaluate(OBJECTIVES[objective], *rep, radii.ravel(), np.repeat(w, probes))
    return radii[np.arange(v.size), np.argmin(cost.reshape(v.size, probes), axis=1)]


def _nlp_chunk(v, dd, w, lo, hi, ref, x0, objective, options, slot, solver="ipopt"):
    """One solver run over a chunk of cases; returns x [m], status and iteration count."""
    m = v.size
    pad = _padded_size(m) - m
    par = np.pad(np.vstack([v, dd, w, ref]), ((0, 0), (0, pad)), mode="edge")
    lbx = np.pad(lo / dd, (0, pad), mode="edge")
    ubx = np.pad(hi / dd, (0, pad), mode="edge")
    start = np.pad(x0 / dd, (0, pad), mode="edge")
    nlp = _solver(objective, m + pad, options, slot, solver)
    # through a buffer on the arrays themselves, as _evaluate does: no conversion to CasADi
    # matrices; the arguments not set (lbg, ubg, lam_x0, lam_g0) are zero, their defaults
    ins = {"x0": start, "p": np.ascontiguousarray(par.T).ravel(), "lbx": lbx, "ubx": ubx}
    out = np.empty(m + pad)
    buf, run = nlp.buffer()
    for name, arr in ins.items():
        buf.set_arg(nlp.index_in(name), memoryview(arr))
    buf.set_res(nlp.index_out("x"), memoryview(out))
    with interruptible() as stop:
        run()
        stats = buf.stats()
        stop.check(stats)
    x = out[:m] * dd
    status = np.full(m, stats["return_status"], dtype=object)
    iters = np.full(m, stats["iter_count"])
    if not stats["success"] and m > 1:
        # one hard case must not spoil its neighbors: solve each case on its own
        for i in range(m):
            one = slice(i, i + 1)
            args = (v[one], dd[one], w[one], lo[one], hi[one], ref[one], x0[one])
            x[one], status[one], iters[one] = _nlp_chunk(*args, objective, options, slot, solver)
    return x, status, iters


def _chunk_edges(n: int, solver: str) -> list[tuple[int, int]]:
    """The chunks of ``n`` cases, as (start, stop). The chunking depends on ``n`` alone, so
    the answer does not depend on ``threads``; an even number of chunks (from 512 cases on)
    keeps two cores busy."""
    n_chunks = -(-n // _MAX_CHUNK[solver])
    if n >= 512:
        n_chunks += n_chunks % 2
    edges = np.linspace(0, n, n_chunks + 1).astype(int).tolist()
    return list(itertools.pairwise(edges))


def _solve_kkt(v, dd, w, lo, hi, objective, options, threads, progress=False, solver="ipopt"):
    """The NLP on feasible cases, polished; returns r_sphere, lambda_1, lambda_2, status, iters.

    Chunks run on ``threads`` threads (CasADi releases the GIL inside the solver), each with
    solvers of its own; with ``progress`` a tqdm bar on standard error counts the cases of the
    chunks done. Every step is per case (the scale, the start, the solve, the polish), so each
    thread does them on its own chunks: the answer is the same whatever the chunking.
    """
    n = v.size
    edges = [e0 for e0, _ in _chunk_edges(n, solver)] + [n]
    n_chunks = len(edges) - 1
    threads = max(1, min(threads, n_chunks))
    rs, status, iters = np.empty(n), np.empty(n, dtype=object), np.empty(n, dtype=int)
    lam_lo, lam_hi = np.empty(n), np.empty(n)

    # no bar at all unless asked: a disabled tqdm still creates a multiprocessing lock the
    # first time, a few milliseconds of a first call
    bar = tqdm(total=n, unit="case", desc="optimize_radius_batch") if progress else None

    def work(slot: int) -> None:
        for k in range(slot, n_chunks, threads):
            sl = slice(edges[k], edges[k + 1])
            case = (v[sl], dd[sl], w[sl], lo[sl], hi[sl])
            (ref,) = _evaluate(OBJECTIVES[objective], v[sl], dd[sl], 0.5 * dd[sl], w[sl])
            x0 = _start(*case, objective)
            x, status[sl], iters[sl] = _nlp_chunk(*case, ref, x0, objective, options, slot, solver)
            rs[sl], lam_lo[sl], lam_hi[sl] = _polish(*case, x, objective)
            if bar is not None:
                bar.update(int(edges[k + 1] - edges[k]))  # tqdm's update is thread-safe

    with bar or contextlib.nullcontext(), interruptible():  # Ctrl-C stops the batch
        if threads == 1:
            work(0)
        else:
            with ThreadPoolExecutor(threads) as pool:
                list(pool.map(work, range(threads)))
    return rs, lam_lo, lam_hi, status, iters


def _solve_closed_form(v, dd, w, lo, hi, objective):
    rs = np.clip(CLOSED_FORM_RATIO[objective] * dd, lo, hi)
    df = _evaluate(_derivatives(objective), v, dd, rs, w)[0]
    return rs, *_bound_multipliers(rs, lo, hi, df)


def _solve_grid(v, dd, w, lo, hi, objective, step):
    """The thesis's direct experimentation: every multiple of ``step`` in [R_min, R_max]."""
    first, last = np.ceil(lo / step), np.floor(hi / step)
    counts = np.maximum(last - first + 1, 0)
    if counts.sum() > _MAX_GRID:
        raise InvalidParameterError(
            "grid_step",
            step,
            f"gives {counts.sum():.3g} grid radii; at most {_MAX_GRID:g} "
            "are scanned in one call (a coarser grid, or method='kkt')",
        )
    counts = counts.astype(int)
    rs = np.full(v.size, np.nan)
    has = counts > 0
    if has.any():
        idx = np.repeat(np.flatnonzero(has), counts[has])
        starts = np.cumsum(counts[has]) - counts[has]
        k = first[idx] + np.arange(idx.size) - np.repeat(starts, counts[has])
        radii = k * step
        cost = np.asarray(OBJECTIVES[objective](v[idx], dd[idx], radii, w[idx]))
        best = np.minimum.reduceat(cost, starts)
        pick = cost == np.repeat(best, counts[has])
        # the smallest radius among equal costs, as a scan from R_min would keep
        first_pick = np.minimum.reduceat(np.where(pick, radii, np.inf), starts)
        rs[has] = first_pick
    return rs, has


def _solve(
    speed,
    detection_distance,
    obstacle_radius,
    a_max,
    objective,
    method,
    options,
    threads=1,
    grid_step=None,
    time_weight=None,
    function="optimize_radius",
    progress=False,
    solver="ipopt",
    lead=None,
):
    v, dd, ro, am, w, lead, key = _validate(
        speed,
        detection_distance,
        obstacle_radius,
        a_max,
        objective,
        method,
        options,
        time_weight,
        function,
        solver,
        lead,
    )
    if grid_step is not None and method != "grid":
        raise InvalidParameterError("grid_step", grid_step, "applies to method='grid' only")
    if grid_step is not None and np.ndim(grid_step) != 0:
        raise InvalidParameterError("grid_step", grid_step, "must be a scalar")
    grid_step = 1.0 if grid_step is None else float(positive_array("grid_step", grid_step))
    _in_range("grid_step", grid_step)
    shape = v.shape
    v, dd, ro, am, w, lead = (a.ravel().astype(float) for a in (v, dd, ro, am, w, lead))
    n = v.size
    # the obstacle's bound: r_obstacle, or for a lagging vehicle the radius that keeps it
    ro_bound, lag_valid = _lagged_obstacle(v, dd, ro, lead)
    r_min, r_max, r2_low, r13_high = _evaluate(geometry.radius_bounds, v, dd, ro_bound, am)
    r_min = np.where(lag_valid, r_min, np.nan)  # no bound where the lag's loss is not valid
    feasible = r_min <= r_max
    cols = {
        "speed": v,
        "detection_distance": dd,
        "obstacle_radius": ro,
        "a_max": am,
        "time_weight": w,
        "lead": lead,
        "objective": np.full(n, objective, dtype=object),
        "method": np.full(n, method, dtype=object),
        "feasible": feasible.copy(),
        "status": np.empty(n, dtype=object),
        "detail": np.full(n, "", dtype=object),
        "active": np.full(n, "infeasible", dtype=object),
        "r_sphere": np.full(n, np.nan),
        "r_min": r_min,
        "r_max": r_max,
        "iterations": np.zeros(n, dtype=int),
    }
    lam_lo, lam_hi = np.full(n, np.nan), np.full(n, np.nan)
    f = np.flatnonzero(feasible)
    if f.size:
        args = (v[f], dd[f], w[f], r_min[f], r_max[f])
        if method == "kkt":
            rs, llo, lhi, st, it = _solve_kkt(*args, objective, key, threads, progress, solver)
            cols["iterations"][f] = it
        elif method == "closed_form":
            rs, llo, lhi = _solve_closed_form(*args, objective)
            st = "Solved_Closed_Form"
        else:
            rs, on_grid = _solve_grid(*args, objective, grid_step)
            llo = lhi = np.nan
            st = np.where(on_grid, "Solved_Grid", "Infeasible_Grid").astype(object)
            for i in f[~on_grid]:
                cols["detail"][i] = (
                    f"no multiple of {grid_step:g} m lies in [r_min, r_max] = "
                    f"[{r_min[i]:.6g}, {r_max[i]:.6g}] m"
                )
            cols["feasible"][f] = on_grid
        cols["r_sphere"][f], lam_lo[f], lam_hi[f], cols["status"][f] = rs, llo, lhi, st
    cols["status"][~feasible] = "Infeasible_Limits"
    for i in np.flatnonzero(~feasible):
        cols["detail"][i] = _infeasible_detail(
            r_min[i], r_max[i], r2_low[i], r13_high[i], ro_bound[i], dd[i], v[i], lead[i]
        )
    step = grid_step if method == "grid" else None
    _finish(cols, lam_lo, lam_hi, ro, am, w, r2_low >= ro_bound, r13_high <= dd, objective, step)
    return cols, shape


def _finish(
    cols, lam_lo, lam_hi, ro, am, w, lower_is_accel, upper_is_accel, objective, grid_step=None
):
    """Accelerations, cost, active set, per-constraint multipliers and the KKT certificate.

    Infeasible cases are evaluated at ``dd / 2`` and then masked with NaN: their overflows
    (a cost of ``V**4 / R**2`` far beyond the limits) are meaningless, so numpy stays quiet
    about them.
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        _finish_columns(
            cols, lam_lo, lam_hi, ro, am, w, lower_is_accel, upper_is_accel, objective, grid_step
        )


def _finish_columns(
    cols, lam_lo, lam_hi, ro, am, w, lower_is_accel, upper_is_accel, objective, grid_step
):
    v, dd, rs, lead = cols["speed"], cols["detection_distance"], cols["r_sphere"], cols["lead"]
    ok = cols["feasible"]
    rs_safe = np.where(ok, rs, 0.5 * dd)
    f, df, c, dc = _evaluate(_kkt_parts(objective), v, dd, ro, am, rs_safe, w)
    cols["kept"] = rs.copy()
    lag = lead > 0
    if lag.any():
        # the obstacle constraint on the sphere kept: r_obstacle - (R - loss(R)) <= 0
        loss, dloss = _evaluate(_lag_parts(), v[lag], dd[lag], lead[lag], rs_safe[lag])
        c[lag, 2] = ro[lag] - (rs_safe[lag] - loss)
        dc[lag, 2] = -(1.0 - dloss)
        cols["kept"][lag] = np.where(ok[lag], rs_safe[lag] - loss, np.nan)
    acc = c[:, :2] + am[:, None]
    (cols["r2"],) = _evaluate(geometry.r2, dd, rs_safe, 0.0)
    cols["a_region2"], cols["a_region13"] = acc[:, 0], acc[:, 1]
    cols["cost"] = f
    # the thesis's bound multipliers belong to whichever original constraint sets that bound
    mu = np.zeros((v.size, 4))
    mu[:, 0] = np.where(lower_is_accel, lam_lo / -dc[:, 0], 0.0)
    mu[:, 2] = np.where(lower_is_accel, 0.0, lam_lo / -dc[:, 2])
    mu[:, 1] = np.where(upper_is_accel, lam_hi / dc[:, 1], 0.0)
    mu[:, 3] = np.where(upper_is_accel, 0.0, lam_hi / dc[:, 3])
    # lengths are scaled by the obstacle radius, or by dd for a point obstacle
    scale = np.column_stack([am, am, np.where(ro > 0, ro, dd), dd])
    cols["kkt_stationarity"] = np.abs(df + np.sum(mu * dc, axis=1)) * rs_safe / f
    cols["kkt_primal_feasibility"] = np.max(np.maximum(c, 0.0) / scale, axis=1)
    cols["kkt_complementarity"] = np.max(np.abs(mu * c), axis=1) / f
    cols["kkt_dual_feasibility"] = np.max(np.maximum(-mu, 0.0) * scale, axis=1) / f
    for j, name in enumerate(CONSTRAINTS):
        cols[f"mu_{name}"] = mu[:, j]
    cols["lambda_lower"], cols["lambda_upper"] = lam_lo, lam_hi
    if grid_step is None:
        tol = 1e-7 * dd
        at_lo = np.abs(rs - cols["r_min"]) <= tol
        at_hi = np.abs(rs - cols["r_max"]) <= tol
    else:  # on a grid a bound is active when its nearest grid radius is picked, cost rising
        at_lo = (rs - cols["r_min"] < grid_step) & (df > 0)
        at_hi = (cols["r_max"] - rs < grid_step) & (df < 0)
    both = at_lo & at_hi  # R_min == R_max: the multiplier tells which bound holds it
    at_lo = np.where(both, ~(np.nan_to_num(lam_hi) > np.nan_to_num(lam_lo)), at_lo)
    cols["active"] = np.where(at_lo, "lower", np.where(at_hi, "upper", "interior")).astype(object)
    for key in ("r2", "a_region2", "a_region13", "cost"):
        cols[key] = np.where(ok, cols[key], np.nan)
    for key in [k for k in cols if k.startswith(("kkt_", "mu_", "lambda_"))]:
        cols[key] = np.where(ok & np.isfinite(lam_lo), cols[key], np.nan)
    cols["active"][~ok] = "infeasible"


_COLUMNS = [
    "speed",
    "detection_distance",
    "obstacle_radius",
    "a_max",
    "time_weight",
    "objective",
    "method",
    "feasible",
    "status",
    "detail",
    "active",
    "r_sphere",
    "r2",
    "r_min",
    "r_max",
    "a_region2",
    "a_region13",
    "cost",
    "mu_a_region2",
    "mu_a_region13",
    "mu_obstacle",
    "mu_detection",
    "lambda_lower",
    "lambda_upper",
    "kkt_stationarity",
    "kkt_primal_feasibility",
    "kkt_complementarity",
    "kkt_dual_feasibility",
    "iterations",
]

_LAGGED_COLUMNS = _lagged_keys(_COLUMNS)
"""The columns of a batch given a ``lead``: ``lead`` after ``time_weight``, ``kept`` after
``r_sphere``."""

_KEYWORDS = {
    "optimize_radius": (
        "speed",
        "detection_distance",
        "obstacle_radius",
        "a_max",
        "objective",
        "method",
        "grid_step",
        "time_weight",
        "solver",
        "lead",
        "vehicle",
    ),
    "optimize_radius_batch": (
        "speed",
        "detection_distance",
        "obstacle_radius",
        "a_max",
        "objective",
        "method",
        "threads",
        "grid_step",
        "time_weight",
        "progress",
        "solver",
        "lead",
        "vehicle",
    ),
}
"""The parameters of each public function, listed when a keyword is neither one of them nor
an option of the solver."""


def _vehicle_lead(vehicle, lead, a_max, function: str):
    """The lead a ``vehicle=`` argument gives (its ``dynamics.lead``; 0 without one).

    A vehicle's own finite ``a_max`` must be the ``a_max`` argument (to 1e-12): the radius is
    sized for one limit, and a vehicle that says another is a conflict, refused rather than
    one of the two silently used. A vehicle without a limit (``a_max = inf``, the default)
    takes the argument's.
    """
    if vehicle is None:
        return lead
    if lead is not None and (function == "optimize_radius_batch" or lead != 0.0):
        raise InvalidParameterError("lead", lead, "is the vehicle's own: give vehicle or lead")
    dynamics = getattr(vehicle, "dynamics", None)
    if dynamics is None:
        raise InvalidParameterError("vehicle", vehicle, "must be a Vehicle (with .dynamics)")
    own = float(getattr(vehicle, "a_max", math.inf))
    try:
        given = np.asarray(a_max, dtype=float)
    except (TypeError, ValueError):  # not numbers: the input checks name a_max
        given = np.asarray(own)
    if math.isfinite(own) and not np.all(np.abs(given - own) <= 1e-12 * own):
        raise InvalidParameterError(
            "vehicle",
            vehicle,
            f"has a_max={own:.9g} m/s^2 but a_max={a_max!r} is given: "
            "size for one limit (the same a_max, or a vehicle without one)",
        )
    return float(getattr(dynamics, "lead", 0.0))


def optimize_radius(
    speed: float,
    detection_distance: float,
    obstacle_radius: float,
    a_max: float,
    objective: str = "thesis",
    method: str = "kkt",
    grid_step: float | None = None,
    time_weight: float | None = None,
    solver: str = "ipopt",
    lead: float = 0.0,
    vehicle=None,
    **solver_options,
) -> RadiusSolution:
    """Optimal avoidance-zone radius for one case (Sec. 6.4.1, Eqs. 6.9-6.21).

    Parameters
    ----------
    speed : float
        Speed V [m/s].
    detection_distance : float
        Detection distance dd [m]; must exceed ``obstacle_radius``.
    obstacle_radius : float
        Physical obstacle radius [m]; 0 for a point obstacle.
    a_max : float
        Lateral-acceleration limit [m/s^2] (``5 * ccm_opt.G0`` for the thesis's 5 g).
    objective : {"thesis", "energy", "energy_time"}, default "thesis"
        ``"thesis"``: the pointwise cost of Eq. 6.14, which reproduces Tables 5 and 7;
        ``"energy"``: the energy integral of Eq. 6.8; ``"energy_time"``: the energy integral
        plus ``time_weight`` times the maneuver duration (see :mod:`ccm_opt.models.objectives`).
    method : {"kkt", "closed_form", "grid"}, default "kkt"
        ``"kkt"`` solves the NLP with ``solver``; ``"closed_form"`` clips the objective's
        stationary point to ``[R_min, R_max]``; ``"grid"`` scans whole metres as the thesis's
        direct experimentation did.
    grid_step : float, optional
        Spacing of the ``"grid"`` method's radii [m]; default 1 m. Only with ``method="grid"``.
    time_weight : float, optional
        Price of one second of maneuver [m^2/s^4]; required by, and only by,
        ``objective="energy_time"``.
    solver : {"ipopt", "sqpmethod"}, default "ipopt"
        The NLP solver of ``method="kkt"`` (a name of :data:`~ccm_opt._casadi.NLP_SOLVERS`):
        Ipopt's interior-point method, or CasADi's ``sqpmethod``, the sequential quadratic
        programming of Sec. 6.3, whose QP subproblems the active-set solver ``qrqp`` solves.
        Both give the same radius, multipliers and certificate (see Notes).
    lead : float, default 0
        The vehicle's effective delay [s], >= 0: a dynamics model's ``lead`` (0 for the
        ideal point mass of the thesis). With ``lead > 0`` the obstacle constraint (6.11) is
        on the sphere the lagging vehicle keeps, ``R_sphere - V lead sin(chi1) >=
        r_obstacle`` (see Notes); a case whose loss is not small, ``2 V lead >= dd``, is
        infeasible (``status="Infeasible_Limits"``, the detail naming the lag).
    vehicle : Vehicle, optional
        Size for this vehicle: ``lead`` is its ``dynamics.lead`` (0 for the ideal point
        mass); give one of ``vehicle`` and ``lead``. ``a_max`` stays the argument above; a
        vehicle with a finite ``a_max`` of its own must have that one (a conflict raises).
    **solver_options
        Passed to the solver; only with ``method="kkt"``. Ipopt's options (e.g.
        ``tol=1e-12``, ``max_iter=50``) or ``sqpmethod``'s (e.g. ``tol_du=1e-10``,
        ``max_iter=20``, ``qpsol="qpoases"``, ``qpsol_options={...}``).

    Returns
    -------
    RadiusSolution
        Radius, accelerations, cost, active bound, multipliers and KKT certificate; its
        ``status`` is a code of :data:`~ccm_opt.optimize.results.STATUSES` and its
        ``detail`` the case's numbers (the limits that collide, for ``Infeasible_Limits``).

    Raises
    ------
    InvalidParameterError
        For non-positive or non-finite inputs (a negative or non-finite ``lead``), inputs
        outside :data:`INPUT_RANGE`, ``detection_distance <= obstacle_radius``, a ``vehicle``
        whose own ``a_max`` is not ``a_max``, an unknown objective, method or solver, a
        solver other than Ipopt with a method other than ``"kkt"``, or an option value the
        solver does not accept. Infeasible limits are not an error: they give
        ``feasible=False``, ``status="Infeasible_Limits"`` and ``active="infeasible"``.
    TypeError
        For a keyword that is neither a parameter nor an option of the solver, before any
        solve.

    Notes
    -----
    The bounds are ``R_min = max(r_obstacle, V**2/a_max)`` and ``R_max = -V**2/a_max +
    sqrt((V**2/a_max)**2 + dd**2)`` (Eq. 6.13). The thesis cost's stationary point is
    ``R_sphere = 0.523464 dd`` whatever the speed; the energy integral grows with
    ``R_sphere``, so its optimum is always ``R_min``.

    Either solver stops near the optimum (``tol=1e-6`` for Ipopt, ``tol_du=tol_pr=1e-6`` for
    ``sqpmethod``, both on the scaled problem) and the same two projected Newton steps on the
    cost polish its point; the multipliers then follow from stationarity at the polished
    point (Eqs. 6.15-6.18), so they and the certificate mean the same for either solver.
    ``iterations`` counts the solver's own iterations (Ipopt's barrier iterations, or SQP's
    major iterations, one QP each).

    *A vehicle that lags.* On the path ``sin(chi1) = 2 dd R / (dd**2 + R**2)``
    (:data:`~ccm_opt.models.lag.lag_clearance_loss`), so the sphere kept is
    ``f(R) = R (1 - c / (dd**2 + R**2))`` with ``c = 2 V lead dd``, and

    ``f'(R) = 1 - c (dd**2 - R**2) / (dd**2 + R**2)**2 >= 1 - c / dd**2 = 1 - 2 V lead / dd``

    (for ``|R| <= dd`` the fraction is largest at ``R = 0``, its numerator largest and its
    denominator least; beyond ``dd`` it is negative). So when ``2 V lead < dd``, ``f`` is
    increasing, ``f(0) = 0``, and ``f(R) >= r_obstacle`` is the bound ``R >=
    r_obstacle_lagged = f^{-1}(r_obstacle)``, the one real root of the cubic ``R**3 -
    r_obstacle R**2 + (dd**2 - c) R - r_obstacle dd**2 = 0``, which lies in ``[r_obstacle,
    r_obstacle + V lead]`` (solved by safeguarded Newton to rounding). Then ``R_min =
    max(r_obstacle_lagged, V**2 / a_max)`` and every method solves the problem above on the
    new bounds. When ``2 V lead >= dd`` the loss ``V lead`` is not small against the
    geometry and the first-order loss it rests on is no longer valid: the case is infeasible.

    Where the lagged bound is active, stationarity of the bounded problem, ``cost'(R) =
    lambda_1``, and of the original one, ``cost'(R) - mu_obstacle f'(R) = 0`` (the
    constraint ``r_obstacle - f(R) <= 0``), give ``mu_obstacle = lambda_1 / f'(R)``: the
    cost's sensitivity to the radius the vehicle must keep, ``d cost* / d r_obstacle``, and
    the ``obstacle_lagged`` multiplier of
    :func:`~ccm_opt.optimize.vehicle_radius.optimize_radius_for_vehicle`. The certificate checks
    the lagged constraint; ``kept`` is ``f(R_sphere)``. With ``lead = 0`` every number is
    the thesis problem's.

    Examples
    --------
    >>> import ccm_opt
    >>> sol = ccm_opt.optimize_radius(75.0, 300.0, 50.0, 5 * ccm_opt.G0)
    >>> round(sol.r_sphere, 2), sol.active, sol.kkt.satisfied()
    (157.04, 'interior', True)
    >>> late = ccm_opt.optimize_radius(75.0, 100.0, 50.0, 5 * ccm_opt.G0)
    >>> late.status
    'Infeasible_Limits'
    >>> late.detail  # doctest: +NORMALIZE_WHITESPACE
    'the region-2 acceleration limit (6.9) needs r_sphere >= 114.718 m but the region-1/3
    acceleration limit (6.10) needs r_sphere <= 37.4668 m'

    A vehicle lagging by 0.2 s needs a larger sphere to keep the obstacle's 40 m:

    >>> lagged = ccm_opt.optimize_radius(30.0, 150.0, 40.0, 5 * ccm_opt.G0,
    ...                                  objective="energy", lead=0.2)
    >>> round(lagged.r_sphere, 4), round(lagged.kept, 6), lagged.active
    (43.1907, 40.0, 'lower')
    >>> round(lagged.multipliers.obstacle, 4)  # the lag's price, per metre kept
    5.7726
    """
    lead = _vehicle_lead(vehicle, lead, a_max, "optimize_radius")
    arrays = (speed, detection_distance, obstacle_radius, a_max)
    names = ("speed", "detection_distance", "obstacle_radius", "a_max", "time_weight", "lead")
    values = dict(zip(names, (*arrays, time_weight, lead), strict=True))
    check_scalars(values, "optimize_radius_batch")
    cols, _ = _solve(
        *arrays,
        objective,
        method,
        solver_options,
        1,
        grid_step,
        time_weight,
        "optimize_radius",
        solver=solver,
        lead=lead,
    )
    return RadiusSolution.from_dict({k: cols[k][0] for k in _LAGGED_COLUMNS})


def optimize_radius_batch(
    speed,
    detection_distance,
    obstacle_radius,
    a_max,
    objective: str = "thesis",
    method: str = "kkt",
    threads: int | None = None,
    grid_step: float | None = None,
    time_weight=None,
    progress: bool = False,
    solver: str = "ipopt",
    lead=None,
    vehicle=None,
    **solver_options,
) -> pd.DataFrame:
    """Optimal avoidance radius for many cases, one row per case (Sec. 6.4.1, Eqs. 6.9-6.21).

    The inputs broadcast against each other like numpy arrays. With ``method="kkt"`` all
    feasible cases form one separable NLP (chunks of up to 4096 cases), solved by one solver
    run per chunk; if a chunk's run fails (``stats()["success"]`` false), its cases are solved
    one by one so a hard case cannot spoil its neighbors.

    Parameters
    ----------
    speed, detection_distance, obstacle_radius, a_max : float or array_like
        As in :func:`optimize_radius`, broadcast together.
    objective, method, solver, **solver_options
        As in :func:`optimize_radius`.
    grid_step, time_weight : float or array_like, optional
        As in :func:`optimize_radius`; ``time_weight`` broadcasts with the other inputs.
    threads : int, optional
        Threads solving chunks side by side (each with its own solver instance; CasADi
        releases the GIL inside the solver). Default: the number of cores, at most 4. Results
        do not depend on it.
    progress : bool, default False
        Show a tqdm bar on standard error, counting the cases of the solver's chunks as they
        finish (``method="kkt"``; the other methods are vectorized and take no time to
        speak of).
    lead : float or array_like, optional
        The vehicle's effective delay [s], >= 0, as in :func:`optimize_radius`, broadcast
        with the other inputs. Not given: no lag, and the columns below; given (any value,
        0 included): the columns ``lead`` (after ``time_weight``) and ``kept`` (after
        ``r_sphere``) besides. A row with ``lead = 0`` is the row without a lead, bit for
        bit.
    vehicle : Vehicle, optional
        As in :func:`optimize_radius`: every case sized with its ``dynamics.lead`` (the
        ``lead`` and ``kept`` columns included); its own finite ``a_max``, if any, must be
        every case's ``a_max``.

    Returns
    -------
    pandas.DataFrame
        One row per case in C order of the broadcast shape, with the columns
        ``speed, detection_distance, obstacle_radius, a_max, time_weight, objective, method,
        feasible, status, detail, active, r_sphere, r2, r_min, r_max, a_region2, a_region13,
        cost``, the multipliers ``mu_a_region2, mu_a_region13, mu_obstacle, mu_detection,
        lambda_lower, lambda_upper``, the certificate ``kkt_stationarity,
        kkt_primal_feasibility, kkt_complementarity, kkt_dual_feasibility`` and
        ``iterations``. ``status`` is a pandas Categorical over the codes of
        :data:`~ccm_opt.optimize.results.STATUSES` (a few distinct values however many
        rows); ``detail`` holds each case's numbers (``""`` when there is nothing to add).

    Raises
    ------
    InvalidParameterError
        As :func:`optimize_radius`, and for shapes that do not broadcast.
    TypeError
        As :func:`optimize_radius`.

    Examples
    --------
    >>> import numpy as np, ccm_opt
    >>> df = ccm_opt.optimize_radius_batch(75.0, np.arange(100, 1001, 100), 50.0, 5 * ccm_opt.G0)
    >>> df["active"].tolist()[:3]
    ['infeasible', 'lower', 'interior']
    >>> df["status"].value_counts().to_dict()
    {'Solve_Succeeded': 9, 'Infeasible_Limits': 1}
    >>> sqp = ccm_opt.optimize_radius_batch(75.0, np.arange(100, 1001, 100), 50.0,
    ...                                     5 * ccm_opt.G0, solver="sqpmethod")
    >>> bool(np.allclose(sqp["r_sphere"], df["r_sphere"], rtol=1e-9, equal_nan=True))
    True
    >>> lagged = ccm_opt.optimize_radius_batch(30.0, 150.0, 40.0, 5 * ccm_opt.G0,
    ...                                        objective="energy", lead=[0.0, 0.2, 3.0])
    >>> lagged[["lead", "r_sphere", "kept"]].round(4).values.tolist()
    [[0.0, 40.0, 40.0], [0.2, 43.1907, 40.0], [3.0, nan, nan]]
    >>> lagged["detail"].iloc[2]
    "the lag's loss V lead = 90 m is not small against dd / 2 = 75 m"
    """
    lead = _vehicle_lead(vehicle, lead, a_max, "optimize_radius_batch")
    if threads is None:
        threads = min(os.cpu_count() or 1, 4)
    whole_number("threads", threads)
    check_flag("progress", progress)
    with interruptible():  # Ctrl-C stops the batch, whichever library swallowed it
        cols, _ = _solve(
            speed,
            detection_distance,
            obstacle_radius,
            a_max,
            objective,
            method,
            solver_options,
            int(threads),
            grid_step,
            time_weight,
            "optimize_radius_batch",
            bool(progress),
            solver,
            lead,
        )
    frame = pd.DataFrame({k: cols[k] for k in (_COLUMNS if lead is None else _LAGGED_COLUMNS)})
    frame["status"] = status_categorical(cols["status"])
    return frame
