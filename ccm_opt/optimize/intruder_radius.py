"""Sizing the avoidance maneuver against an intruder at constant velocity, on Ipopt.

The radius problem of Sec. 6.4.1 generalised to an encounter: the vehicle flies the three arcs
of Ch. 4 around the obstacle's *predicted* position at passage
(:mod:`~ccm_opt.models.intruder_geometry`), and the radius R of region 2's arc is chosen so that

    minimize    cost(R)                               (thesis, energy or energy_time)
    subject to  V**2 / R  <= a_max                    (6.9,  region 2)
                V**2 / R2 <= a_max                    (6.10, regions 1 and 3; R2 of Eq. 4.8
                                                       at the predicted point)
                h(R) < R,  R < range(R)               (the geometry exists; 6.11's R < dd)
                clearance_j(R) <= 0, every j          (6.11 against the moving obstacle)

with ``h`` and ``range`` the predicted point's offset and distance (functions of R through
the passage time) and ``clearance_j`` the certified bounds of
:data:`~ccm_opt.models.intruder_geometry.encounter_clearance`. For a static obstacle the clearance
of region 2 is exactly ``r_obstacle - R`` and every other entry is slack, so the problem is
the radius problem, and its answers are :func:`~ccm_opt.optimize.radius.optimize_radius`'s.

A batch is one separable NLP per chunk of cases (one variable ``R / dd`` each), as
:func:`~ccm_opt.optimize.radius.optimize_radius_batch`. Before it, a scan of radii per case
finds the admissible interval (its edges by bisection) and the start; after it, an
active-set polish (Newton on the active constraint, or on the cost's derivative) takes the
answer to rounding and gives the multipliers from stationarity, which the KKT certificate
checks against CasADi's derivatives of the problem as stated above.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
import pandas as pd

from .._casadi import SymbolicFunction, interruptible, nlp_options, nlpsol
from .._validation import (
    broadcast_named,
    check_choice,
    check_flag,
    check_scalars,
    positive_array,
    real_array,
)
from .._validation import time_weight as time_weight_of
from ..errors import InvalidParameterError
from ..models import cone, intruder_geometry
from ..models.objectives import OBJECTIVES
from .results import (
    ENCOUNTER_CONSTRAINTS,
    EncounterMultipliers,
    EncounterSolution,
    KKTCertificate,
    status_categorical,
)

__all__ = ["EncounterSolution", "optimize_encounter", "optimize_encounter_batch"]

IPOPT_DEFAULTS = {"mu_init": 1e-3, "tol": 1e-8, "bound_relax_factor": 0.0}
"""Ipopt options of the encounter NLP unless overridden (silence comes from the registry,
:data:`~ccm_opt._casadi.NLP_SOLVERS`)."""

_CHUNK = 64
_SCAN = 48  # radii of each scan stage
_BISECT = 40  # bisection steps on an interval edge (2**-40 of a grid step)
_NC = 4 + 3 * intruder_geometry.CLEARANCE_SAMPLES + 1
_INPUTS = (
    "speed",
    "detection_distance",
    "intruder_speed",
    "crossing_angle",
    "side",
    "protected_radius",
    "a_max",
    "time_weight",
    "r_sphere",
)


@functools.cache
def _parts(objective: str) -> SymbolicFunction:
    """Cost, its derivative, the constraints ``c <= 0`` and their derivatives, per case."""

    def build(v, dd, u, theta, side, rp, amax, w, rs):
        costs = intruder_geometry.encounter_costs.named(v, dd, u, theta, side, rs, w)
        p = intruder_geometry.predicted_passage.named(v, dd, u, theta, side, rs)
        clear = intruder_geometry.encounter_clearance.named(v, dd, u, theta, side, rs, rp)
        f = costs[objective]
        c = ca.vertcat(
            costs["a_region2"] - amax,
            costs["a_region13"] - amax,
            p["offset"] - rs,
            rs - p["range"],
            clear["clearance"],
        )
        ok = ca.logic_and(ca.fabs(p["residual"]) <= 1e-9 * (1 + p["t_pass"]), p["along"] > 0)
        return [f, ca.gradient(f, rs), c, ca.jacobian(c, rs), ok, clear["distance_bound"]]

    outs = [
        ("f", (1, 1)),
        ("df", (1, 1)),
        ("c", (_NC, 1)),
        ("dc", (_NC, 1)),
        ("converged", (1, 1)),
        ("distance_bound", (1, 1)),
    ]
    return SymbolicFunction(f"encounter_{objective}", [(n, 1) for n in _INPUTS], outs, build)


def _evaluate(objective, case, rs):
    """The parts at radii ``rs`` (shape (n,) or (n, m)) for the cases (columns of ``case``)."""
    rs = np.asarray(rs, dtype=float)
    shape = rs.shape
    cols = [np.broadcast_to(a.reshape(-1, *([1] * (rs.ndim - 1))), shape).ravel() for a in case]
    with np.errstate(all="ignore"):
        f, df, c, dc, ok, bound = _parts(objective)(*cols, rs.ravel())
    c, dc = np.reshape(c, (-1, _NC)), np.reshape(dc, (-1, _NC))
    c, dc = c.reshape(*shape, _NC), dc.reshape(*shape, _NC)
    ok = np.reshape(ok, shape) > 0.5
    return np.reshape(f, shape), np.reshape(df, shape), c, dc, ok, np.reshape(bound, shape)


def _admissible(c, ok):
    """Within a_max and with the geometry defined (constraints 0-3), the fixed point found."""
    finite = np.all(np.isfinite(c), axis=-1)
    return ok & finite & np.all(c[..., :4] <= 0, axis=-1) & (c[..., 2] < 0) & (c[..., 3] < 0)


def _edge(objective, case, inside, outside):
    """Bisection between an admissible radius and an inadmissible one, towards the edge."""
    for _ in range(_BISECT):
        mid = 0.5 * (inside + outside)
        good = _admissible(*_evaluate(objective, case, mid)[2:5:2])
        inside, outside = np.where(good, mid, inside), np.where(good, outside, mid)
    return inside


def _scan(objective, case):
    """Admissible interval [lo, hi] of each case, the feasible start and the kept distance.

    Returns lo, hi (NaN where no radius is admissible), the best feasible radius on a grid
    of the interval (NaN where none), and the largest certified distance bound over it.
    """
    v, dd, u, theta, _, rp, amax, _ = case
    n = v.size
    k = v**2 / amax
    closing = np.maximum(v - u * np.cos(theta), 1e-9 * v)
    top = 1.1 * np.maximum(dd, dd * v / closing) + rp
    # the scan must reach past the admissible radii: double the top while it is admissible
    for _ in range(40):
        _, _, c_top, _, ok_top, _ = _evaluate(objective, case, top)
        more = _admissible(c_top, ok_top)
        if not more.any():
            break
        top = np.where(more, 2 * top, top)
    frac = np.linspace(0.0, 1.0, _SCAN)
    grid = k[:, None] + (top - k)[:, None] * frac
    _, _, c, _, ok, _ = _evaluate(objective, case, grid)
    good = _admissible(c, ok) & (grid[:, :1] < top[:, None])
    any_good = good.any(axis=1)
    first = np.argmax(good, axis=1)
    # the block of admissible grid radii that starts at the first one
    after = ~good & (np.arange(_SCAN)[None, :] > first[:, None])
    last = np.where(after.any(axis=1), np.argmax(after, axis=1) - 1, _SCAN - 1)
    rows = np.arange(n)
    lo, hi = grid[rows, first], grid[rows, last]
    sub = any_good & (first > 0)
    if sub.any():
        lo[sub] = _edge(
            objective, tuple(a[sub] for a in case), lo[sub], grid[rows[sub], first[sub] - 1]
        )
    sup = any_good & (last < _SCAN - 1)
    if sup.any():
        hi[sup] = _edge(
            objective, tuple(a[sup] for a in case), hi[sup], grid[rows[sup], last[sup] + 1]
        )
    lo, hi = np.where(any_good, lo, np.nan), np.where(any_good, hi, np.nan)
    fine = np.where(any_good, lo, k)[:, None] + np.where(any_good, hi - lo, 0)[:, None] * frac
    f, _, c, _, ok, bound = _evaluate(objective, case, fine)
    adm = _admissible(c, ok) & any_good[:, None]
    feas = adm & np.all(c[..., 4:] <= 0, axis=-1)
    best = np.where(feas, f, np.inf).argmin(axis=1)
    start = np.where(feas.any(axis=1), fine[rows, best], np.nan)
    kept = np.where(adm, bound, -np.inf)
    j = kept.argmax(axis=1)
    kept_r, kept_d = fine[rows, j], kept[rows, j]
    # the best grid radius for the clearance, refined by golden section on its neighbours
    step = np.where(any_good, (hi - lo) / (_SCAN - 1), 0.0)
    a, b = np.maximum(kept_r - step, lo), np.minimum(kept_r + step, hi)
    g = (np.sqrt(5) - 1) / 2
    for _ in range(30):
        x1, x2 = b - g * (b - a), a + g * (b - a)
        d1 = _kept(objective, case, x1)
        d2 = _kept(objective, case, x2)
        left = d1 >= d2
        a, b = np.where(left, a, x1), np.where(left, x2, b)
    mid = 0.5 * (a + b)
    d_mid = _kept(objective, case, mid)
    better = any_good & (d_mid > kept_d)
    kept_d = np.where(better, d_mid, kept_d)
    rescue = np.isnan(start) & better & (_clear(objective, case, mid))
    start = np.where(rescue, mid, start)
    kept_d = np.where(any_good, kept_d, np.nan)
    return lo, hi, start, kept_d


def _kept(objective, case, rs):
    _, _, c, _, ok, bound = _evaluate(objective, case, rs)
    return np.where(_admissible(c, ok), bound, -np.inf)


def _clear(objective, case, rs):
    _, _, c, _, ok, _ = _evaluate(objective, case, rs)
    return _admissible(c, ok) & np.all(c[..., 4:] <= 0, axis=-1)


@functools.cache
def _solver(objective: str, n: int, options: tuple) -> ca.Function:
    """Ipopt over ``n`` separable cases: ``x = R / dd``, constraints scaled to order one."""
    fn = _parts(objective).casadi
    x = ca.SX.sym("x", n)
    p = ca.SX.sym("p", 9, n)  # the case (8 rows) and the cost at the start
    fs, gs = [], []
    for i in range(n):
        args = [p[j, i] for j in range(8)]
        dd, amax, rp = args[1], args[6], args[5]
        f, _, c, _, _, _ = fn(*args, x[i] * dd)
        scale = ca.vertcat(amax, amax, dd, dd, ca.DM.ones(_NC - 4) * 1.0)
        scale[4:] = ca.fmax(rp, 1e-3 * dd)
        fs.append(f / p[8, i])
        gs.append(c[1:] / scale[1:])  # the region-2 limit is the bound lbx
    nlp = {"x": x, "p": ca.vec(p), "f": ca.sum1(ca.vertcat(*fs)), "g": ca.vertcat(*gs)}
    return nlpsol(f"encounter_{objective}_{n}", "ipopt", nlp, options)


def _ipopt(objective, case, lo, hi, start, options):
    """Ipopt over chunks of the cases; returns R [m], status and iterations."""
    n = start.size
    x, status, iters = np.empty(n), np.empty(n, dtype=object), np.zeros(n, dtype=int)
    ref = _evaluate(objective, case, start)[0]
    for s in range(0, n, _CHUNK):
        sl = slice(s, min(s + _CHUNK, n))
        m = sl.stop - sl.start
        size = 1 << (m - 1).bit_length()
        pad = size - m
        par = np.vstack([a[sl] for a in case] + [ref[sl]])
        par = np.pad(par, ((0, 0), (0, pad)), mode="edge")
        dd = np.pad(case[1][sl], (0, pad), mode="edge")
        lbx = np.pad(lo[sl], (0, pad), mode="edge") / dd
        ubx = np.pad(hi[sl], (0, pad), mode="edge") / dd
        x0 = np.pad(start[sl], (0, pad), mode="edge") / dd
        nlp = _solver(objective, size, options)
        with interruptible() as stop:
            res = nlp(x0=x0, p=par.T.ravel(), lbx=lbx, ubx=ubx, ubg=0)
            stats = nlp.stats()
            stop.check(stats)
        x[sl] = (np.asarray(res["x"]).ravel() * dd)[:m]
        status[sl] = stats["return_status"]
        iters[sl] = stats["iter_count"]
    return x, status, iters


def _certificate(f, df, c, dc, mu, rs, scale):
    """KKT residuals as :class:`KKTCertificate` fields (arrays), as the radius problem's."""
    with np.errstate(all="ignore"):
        return {
            "stationarity": np.abs(df + np.sum(mu * dc, axis=1)) * rs / np.abs(f),
            "primal_feasibility": np.max(np.maximum(c, 0.0) / scale, axis=1),
            "complementarity": np.max(np.abs(mu * c), axis=1) / np.abs(f),
            "dual_feasibility": np.max(np.maximum(-mu, 0.0) * scale, axis=1) / np.abs(f),
        }


def _polish(objective, case, rs, lo, hi, steps=4):
    """Active-set polish and multipliers: Newton on the blocking constraint, or on dcost/dR.

    The constraints are monotone near the answer; the blocking ones are those nearly active
    whose gradient opposes the cost's descent. Each gives its root by Newton's method from
    Ipopt's point, and the most restrictive root is the answer; with none, Newton on the
    cost's derivative. The multiplier of the active constraint follows from stationarity,
    ``mu = -dcost/dR / dc/dR`` (Eqs. 6.15-6.18); every other multiplier is 0.
    """
    f, df, c, dc, _, _ = _evaluate(objective, case, rs)
    n = rs.size
    scale = _scales(case)
    near = (c >= -1e-4 * scale) & (dc * df[:, None] < 0)
    new = rs.copy()
    interior = ~near.any(axis=1)
    for _ in range(steps):
        _, df_i, _, _, _, _ = _evaluate(objective, case, new)
        h = 1e-6 * new
        d2 = (_evaluate(objective, case, new + h)[1] - _evaluate(objective, case, new - h)[1]) / (
            2 * h
        )
        step = np.where(d2 > 0, -df_i / np.where(d2 > 0, d2, 1.0), 0.0)
        new = np.where(interior, np.clip(new + step, lo, hi), new)
    roots = np.tile(rs[:, None], (1, _NC))
    for _ in range(steps):
        cr = np.empty_like(roots)
        dr = np.empty_like(roots)
        for j in np.flatnonzero(near.any(axis=0)):
            _, _, cj, dcj, _, _ = _evaluate(objective, case, roots[:, j])
            cr[:, j], dr[:, j] = cj[:, j], dcj[:, j]
            roots[:, j] = np.where(near[:, j], roots[:, j] - cj[:, j] / dcj[:, j], roots[:, j])
    up = df > 0  # descent lowers R: the blocking root is the largest
    cand = np.where(near, roots, np.where(up[:, None], -np.inf, np.inf))
    pick = np.where(up, cand.argmax(axis=1), cand.argmin(axis=1))
    rows = np.arange(n)
    new = np.where(interior, new, cand[rows, pick])
    f2, df2, c2, dc2, _, _ = _evaluate(objective, case, new)
    mu = np.zeros((n, _NC))
    with np.errstate(all="ignore"):
        mu[rows, pick] = np.where(interior, 0.0, np.maximum(-df2 / dc2[rows, pick], 0.0))
    mu0 = np.zeros((n, _NC))
    with np.errstate(all="ignore"):
        mu0[rows, pick] = np.where(interior, 0.0, np.maximum(-df / dc[rows, pick], 0.0))
    cert_new = _certificate(f2, df2, c2, dc2, mu, new, scale)
    cert_old = _certificate(f, df, c, dc, mu0, rs, scale)
    worst_new = np.nan_to_num(np.max(np.column_stack(list(cert_new.values())), axis=1), nan=np.inf)
    worst_old = np.nan_to_num(np.max(np.column_stack(list(cert_old.values())), axis=1), nan=np.inf)
    better = worst_new <= worst_old
    keep = better[:, None]
    rs = np.where(better, new, rs)
    mu = np.where(keep, mu, mu0)
    f, df, c, dc = (
        np.where(better.reshape(-1, *[1] * (a.ndim - 1)), a2, a)
        for a, a2 in ((f, f2), (df, df2), (c, c2), (dc, dc2))
    )
    cert = _certificate(f, df, c, dc, mu, rs, scale)
    return rs, f, c, mu, cert


def _scales(case):
    v, dd, _, _, _, rp, amax, _ = case
    n = v.size
    scale = np.empty((n, _NC))
    scale[:, :2] = amax[:, None]
    scale[:, 2:4] = dd[:, None]
    scale[:, 4:] = np.where(rp > 0, rp, dd)[:, None]
    return scale


def _needed_distance(objective, case, rel=1e-6):
    """The smallest detection distance with a feasible radius (doubling, then bisection)."""
    dd = case[1]
    lo_f, hi_f = np.ones(dd.size), np.full(dd.size, 2.0)
    ok = np.zeros(dd.size, dtype=bool)
    for _ in range(16):
        todo = ~ok
        if not todo.any():
            break
        trial = tuple(a[todo] for a in case)
        trial = (trial[0], dd[todo] * hi_f[todo], *trial[2:])
        found = ~np.isnan(_scan(objective, trial)[2])
        idx = np.flatnonzero(todo)
        ok[idx[found]] = True
        lo_f[idx[~found]] = hi_f[idx[~found]]
        hi_f[idx[~found]] *= 2.0
    while np.any(ok & (hi_f - lo_f > rel * hi_f)):
        mid = 0.5 * (lo_f + hi_f)
        trial = (case[0], dd * mid, *case[2:])
        found = ~np.isnan(_scan(objective, trial)[2])
        hi_f, lo_f = np.where(found, mid, hi_f), np.where(found, lo_f, mid)
    return np.where(ok, dd * hi_f, np.inf)


def _validate(
    speed,
    detection_distance,
    obstacle_radius,
    a_max,
    intruder_speed,
    crossing_angle,
    objective,
    side,
    protected_radius,
    time_weight,
    function,
    options,
):
    check_choice("objective", objective, OBJECTIVES)
    arrays = {
        "speed": positive_array("speed", speed),
        "detection_distance": positive_array("detection_distance", detection_distance),
        "obstacle_radius": positive_array("obstacle_radius", obstacle_radius, allow_zero=True),
        "a_max": positive_array("a_max", a_max),
        "intruder_speed": positive_array("intruder_speed", intruder_speed, allow_zero=True),
    }
    angle = real_array("crossing_angle", crossing_angle)
    if angle.size == 0 or not np.all(np.isfinite(angle)):
        bad = angle[~np.isfinite(angle)].flat[0].item() if angle.size else crossing_angle
        raise InvalidParameterError("crossing_angle", bad, "must be finite (not NaN or inf)")
    arrays["crossing_angle"] = angle
    if side is None:
        arrays["side"] = np.zeros(())
    else:
        sides = real_array("side", side)
        if not np.all(np.isin(sides, (-1.0, 1.0))):
            raise InvalidParameterError("side", side, "must be +1 (left), -1 (right) or None")
        arrays["side"] = sides
    if protected_radius is None:
        arrays["protected_radius"] = arrays["obstacle_radius"]
    else:
        arrays["protected_radius"] = positive_array(
            "protected_radius", protected_radius, allow_zero=True
        )
    arrays["time_weight"] = time_weight_of(objective, time_weight)
    out = dict(zip(arrays, broadcast_named(**arrays), strict=True))
    bad = out["protected_radius"] < out["obstacle_radius"]
    if bad.any():
        raise InvalidParameterError(
            "protected_radius",
            float(out["protected_radius"][bad][0]),
            "must be at least obstacle_radius",
        )
    bad = out["detection_distance"] <= out["protected_radius"]
    if bad.any():
        raise InvalidParameterError(
            "detection_distance",
            float(out["detection_distance"][bad][0]),
            "must exceed the protected radius: the intruder starts inside the sphere",
        )
    key = nlp_options(
        "ipopt", IPOPT_DEFAULTS, options, function=function, keywords=_KEYWORDS[function]
    )
    return out, key


_KEYWORDS = {
    f: (
        "speed",
        "detection_distance",
        "obstacle_radius",
        "a_max",
        "intruder_speed",
        "crossing_angle",
        "objective",
        "side",
        "protected_radius",
        "time_weight",
        "shortfall",
    )
    for f in ("optimize_encounter", "optimize_encounter_batch")
}


def _solve_sides(objective, cols, key, shortfall):
    """Every case on the side it asks for (each side separately, the side 0 meaning both)."""
    n = cols["speed"].size
    out = {name: np.full(n, np.nan) for name in _FLOATS}
    out["status"] = np.full(n, "", dtype=object)
    out["detail"] = np.full(n, "", dtype=object)
    out["active"] = np.full(n, "", dtype=object)
    out["clearance_sample"] = np.full(n, -1, dtype=int)
    out["iterations"] = np.zeros(n, dtype=int)
    out["feasible"] = np.zeros(n, dtype=bool)
    v, dd, u, theta = (
        cols[k] for k in ("speed", "detection_distance", "intruder_speed", "crossing_angle")
    )
    rp, side0 = cols["protected_radius"], cols["side"]
    # the cone test in relative velocity: only an intruder on a colliding course is avoided
    rel_v = np.stack([v - u * np.cos(theta), -u * np.sin(theta)], axis=-1)
    rel_r = np.stack([dd, np.zeros(n)], axis=-1)
    miss, t_cpa, _, inside = cone.collision_cone.planar(rel_r, rel_v, rp)
    inside = np.atleast_1d(inside) > 0.5
    # an intruder moving along the path (or at rest) makes the two sides mirror images
    mirror = u * np.sin(theta) == 0
    per_side = {}
    for s in (1.0, -1.0):
        want = inside & ((side0 == s) | ((side0 == 0) & ((s > 0) | ~mirror)))
        if want.any():
            case = tuple(
                np.full(want.sum(), s) if k == "side" else cols[k][want]
                for k in (
                    "speed",
                    "detection_distance",
                    "intruder_speed",
                    "crossing_angle",
                    "side",
                    "protected_radius",
                    "a_max",
                    "time_weight",
                )
            )
            per_side[s] = (np.flatnonzero(want), _one_side(objective, case, key, shortfall))
    out["cost_left"], out["cost_right"] = np.full(n, np.nan), np.full(n, np.nan)
    for s, (idx, res) in per_side.items():
        column = "cost_left" if s > 0 else "cost_right"
        out[column][idx] = np.where(res["feasible"], res["cost"], np.nan)
    mirrored = (side0 == 0) & mirror
    out["cost_right"] = np.where(mirrored, out["cost_left"], out["cost_right"])
    chosen = np.where(side0 != 0, side0, 1.0)
    both = (side0 == 0) & inside
    # left unless right is lower beyond rounding (a symmetric encounter keeps the left)
    left_cost = np.nan_to_num(out["cost_left"], nan=np.inf)
    right_cost = np.nan_to_num(out["cost_right"], nan=np.inf)
    right_better = right_cost < left_cost - 1e-9 * np.where(
        np.isfinite(left_cost), np.abs(left_cost), 0.0
    )
    chosen = np.where(both & right_better, -1.0, chosen)
    out["side"] = chosen
    for s, (idx, res) in per_side.items():
        mine = chosen[idx] == s
        for name, col in res.items():
            out[name][idx[mine]] = col[mine]
    clear = ~inside
    out["feasible"][clear] = True
    out["status"][clear] = "No_Conflict"
    out["min_distance"][clear] = np.where(np.atleast_1d(t_cpa) > 0, np.atleast_1d(miss), dd)[clear]
    out["cost"][clear] = 0.0
    for i in np.flatnonzero(clear):
        out["detail"][i] = (
            f"the straight course passes {out['min_distance'][i]:.6g} m from "
            f"the centre (protected radius {rp[i]:.6g} m)"
        )
    out["separation"] = out["min_distance"] - cols["obstacle_radius"]
    return out


_FLOATS = (
    "r_sphere",
    "r2",
    "r_min",
    "r_max",
    "t_pass",
    "predicted_x",
    "predicted_y",
    "range",
    "min_distance",
    "a_region2",
    "a_region13",
    "cost",
    "separation_kept",
    "detection_distance_needed",
    *[f"mu_{c}" for c in ENCOUNTER_CONSTRAINTS],
    *[
        f"kkt_{f}"
        for f in ("stationarity", "primal_feasibility", "complementarity", "dual_feasibility")
    ],
)


def _one_side(objective, case, key, shortfall):
    """The sizing of conflicting cases on one side: scan, Ipopt, polish, shortfall."""
    n = case[0].size
    lo, hi, start, kept = _scan(objective, case)
    res = {name: np.full(n, np.nan) for name in _FLOATS}
    res["status"] = np.full(n, "", dtype=object)
    res["detail"] = np.full(n, "", dtype=object)
    res["active"] = np.full(n, "infeasible", dtype=object)
    res["clearance_sample"] = np.full(n, -1, dtype=int)
    res["iterations"] = np.zeros(n, dtype=int)
    feasible = ~np.isnan(start)
    res["feasible"] = feasible
    res["r_min"], res["r_max"] = lo, hi
    f = np.flatnonzero(feasible)
    if f.size:
        sub = tuple(a[f] for a in case)
        x, status, iters = _ipopt(objective, sub, lo[f], hi[f], start[f], key)
        # a failed run still ends near the answer; the start is a feasible fallback
        x = np.where(np.isfinite(x), x, start[f])
        rs, cost, _, mu, cert = _polish(objective, sub, x, lo[f], hi[f])
        res["r_sphere"][f], res["cost"][f] = rs, cost
        res["status"][f], res["iterations"][f] = status, iters
        for j, name in enumerate(ENCOUNTER_CONSTRAINTS[:4]):
            res[f"mu_{name}"][f] = mu[:, j]
        res["mu_clearance"][f] = mu[:, 4:].sum(axis=1)
        binding = mu[:, 4:].argmax(axis=1)
        res["clearance_sample"][f] = np.where(mu[:, 4:].max(axis=1) > 0, binding, -1)
        for name, val in cert.items():
            res[f"kkt_{name}"][f] = val
        active = np.where(
            mu[:, :4].max(axis=1) >= mu[:, 4:].max(axis=1),
            np.array(ENCOUNTER_CONSTRAINTS[:4], dtype=object)[mu[:, :4].argmax(1)],
            "clearance",
        )
        res["active"][f] = np.where(mu.max(axis=1) > 0, active, "interior")
        p = intruder_geometry.predicted_passage.named(*sub[:5], rs)
        costs = intruder_geometry.encounter_costs.named(*sub[:5], rs, sub[7])
        res["t_pass"][f], res["range"][f], res["r2"][f] = p["t_pass"], p["range"], p["r2"]
        res["predicted_x"][f] = p["along"]
        res["predicted_y"][f] = -sub[4] * p["offset"]
        res["a_region2"][f], res["a_region13"][f] = costs["a_region2"], costs["a_region13"]
        res["min_distance"][f] = _dense_min_distance(sub, rs)
    infeasible = np.flatnonzero(~feasible)
    if infeasible.size:
        sub = tuple(a[infeasible] for a in case)
        res["separation_kept"][infeasible] = kept[infeasible] - 0.0
        need = _needed_distance(objective, sub) if shortfall else np.full(infeasible.size, np.nan)
        res["detection_distance_needed"][infeasible] = need
        no_radius = np.isnan(lo[infeasible])
        res["status"][infeasible] = np.where(
            no_radius, "Infeasible_Limits", "Infeasible_Encounter"
        )
        for i, j in enumerate(infeasible):
            if no_radius[i]:
                text = "no radius satisfies the acceleration limits (6.9-6.10) at this range"
            else:
                text = (
                    f"no radius within a_max keeps {case[5][j]:.6g} m from the moving "
                    f"centre; the best keeps {kept[j]:.6g} m"
                )
            if shortfall:
                text += f"; a detection distance of {need[i]:.6g} m would suffice"
            res["detail"][j] = text
    return res


def _dense_min_distance(case, rs, samples=2001):
    """The least distance to the moving centre on a dense time grid and after the rejoin."""
    v, dd, u, theta, side = case[:5]
    p = intruder_geometry.predicted_passage.named(v, dd, u, theta, side, rs)
    total = 2 * (p["r2"] + rs) * p["chi1"] / v
    t = np.linspace(0.0, 1.0, samples)[None, :] * np.atleast_1d(total)[:, None]
    args = [
        np.broadcast_to(np.atleast_1d(a)[:, None], t.shape) for a in (v, dd, u, theta, side, rs)
    ]
    veh, obs, _ = intruder_geometry.encounter_point(t, *args)
    dist = np.sqrt(((veh - obs) ** 2).sum(axis=-1)).min(axis=-1)
    clear = intruder_geometry.encounter_clearance.named(v, dd, u, theta, side, rs, 0.0)
    after = np.atleast_1d(clear["clearance"])[..., -1] * -1.0  # (0 - L) / R with r_p = 0
    after = np.sqrt(np.maximum(after * rs, 0.0))
    return np.minimum(dist, after)


_COLUMNS = [
    "speed",
    "detection_distance",
    "obstacle_radius",
    "a_max",
    "intruder_speed",
    "crossing_angle",
    "protected_radius",
    "time_weight",
    "objective",
    "side",
    "feasible",
    "status",
    "detail",
    "active",
    "r_sphere",
    "r2",
    "r_min",
    "r_max",
    "t_pass",
    "predicted_x",
    "predicted_y",
    "range",
    "min_distance",
    "separation",
    "a_region2",
    "a_region13",
    "cost",
    "cost_left",
    "cost_right",
    "separation_kept",
    "detection_distance_needed",
    *[f"mu_{c}" for c in ENCOUNTER_CONSTRAINTS],
    "clearance_sample",
    "kkt_stationarity",
    "kkt_primal_feasibility",
    "kkt_complementarity",
    "kkt_dual_feasibility",
    "iterations",
]


def _solve(
    speed,
    detection_distance,
    obstacle_radius,
    a_max,
    intruder_speed,
    crossing_angle,
    objective,
    side,
    protected_radius,
    time_weight,
    shortfall,
    options,
    function,
):
    check_flag("shortfall", shortfall)
    arrays, key = _validate(
        speed,
        detection_distance,
        obstacle_radius,
        a_max,
        intruder_speed,
        crossing_angle,
        objective,
        side,
        protected_radius,
        time_weight,
        function,
        options,
    )
    shape = arrays["speed"].shape
    cols = {k: a.ravel().astype(float) for k, a in arrays.items()}
    with interruptible():
        out = _solve_sides(objective, cols, key, bool(shortfall))
    out["separation_kept"] = out["separation_kept"] - cols["obstacle_radius"]
    table = {**cols, **out, "objective": np.full(cols["speed"].size, objective, dtype=object)}
    return {k: table[k] for k in _COLUMNS}, shape


def optimize_encounter(
    speed: float,
    detection_distance: float,
    obstacle_radius: float,
    a_max: float,
    intruder_speed: float,
    crossing_angle: float,
    objective: str = "thesis",
    side: float | None = None,
    protected_radius: float | None = None,
    time_weight: float | None = None,
    shortfall: bool = True,
    **solver_options,
) -> EncounterSolution:
    """Optimal three-arc maneuver against an intruder at constant velocity (Eqs. 6.9-6.21).

    Parameters
    ----------
    speed : float
        Vehicle speed V [m/s].
    detection_distance : float
        Distance dd to the obstacle centre at detection, the obstacle on the commanded path
        [m]; must exceed the protected radius.
    obstacle_radius : float
        Physical obstacle radius [m]; 0 for a point obstacle.
    a_max : float
        Lateral-acceleration limit [m/s^2].
    intruder_speed : float
        Obstacle speed U [m/s]; 0 is the static problem of :func:`optimize_radius`.
    crossing_angle : float
        Angle of the intruder's velocity from the vehicle's commanded velocity [rad]: 0
        overtaking (same direction), pi head-on, pi/2 crossing from right to left.
    objective : {"thesis", "energy", "energy_time"}, default "thesis"
        As in :func:`optimize_radius`.
    side : {+1, -1, None}, default None
        Side of the turn (+1 left, -1 right); None solves both and keeps the lower cost
        (``cost_left`` and ``cost_right`` report both).
    protected_radius : float, optional
        The distance to the moving centre the maneuver must keep [m]; default
        ``obstacle_radius`` (Eq. 6.11). A larger value adds a required separation.
    time_weight : float, optional
        Price on time, for and only for ``objective="energy_time"`` [m^2/s^4].
    shortfall : bool, default True
        For an encounter that cannot be won, also find the detection distance that would
        have sufficed (a bisection; False skips it and leaves NaN).
    **solver_options
        Ipopt options (e.g. ``tol=1e-10``).

    Returns
    -------
    EncounterSolution
        The radius, the predicted point, the clearance kept, the cost, the multipliers and
        the KKT certificate, or the shortfall of an encounter that cannot be won.

    Raises
    ------
    InvalidParameterError
        For a non-positive speed, distance or a_max, a negative or non-finite intruder
        speed, a non-finite crossing angle, a side other than +-1, a protected radius below
        the obstacle radius, or an intruder that starts inside the protected sphere.
    TypeError
        For a keyword that is neither a parameter nor an Ipopt option.

    Notes
    -----
    The maneuver and its clearance bound are derived in :mod:`ccm_opt.models.intruder_geometry`;
    the problem is stated in :mod:`ccm_opt.optimize.intruder_radius`. The status is Ipopt's
    return status for a solved case, ``"No_Conflict"`` when the cone test in relative
    velocity (:func:`~ccm_opt.models.cone.collision_cone`) says the straight course keeps
    the protected radius, ``"Infeasible_Limits"`` when no radius meets the acceleration
    limits (6.9-6.10) with the geometry defined, and ``"Infeasible_Encounter"`` when some
    do but none keeps the clearance. The shortfall of the last two: ``separation_kept``,
    the largest certified separation from the obstacle's surface over the admissible
    radii (a scan refined by golden section), and ``detection_distance_needed``, the
    smallest detection distance at which the scan finds a feasible radius (doubling, then
    bisection to 1e-6 relative; the scan is a grid of radii, so an admissible interval
    narrower than its spacing may be missed, and infeasible encounters whose feasibility
    is not monotone in the distance get the first feasible distance the doubling finds).

    For ``U = 0`` the region-2 clearance entries are ``r_obstacle - R`` exactly, the other
    constraints of the static problem are 6.9-6.11 themselves, and the polish takes both
    problems to the same point: the radius, cost and multipliers are those of
    :func:`optimize_radius` (``mu_clearance`` its ``mu_obstacle``). A static case whose
    obstacle radius exceeds R_max, there ``"Infeasible_Limits"``, is here
    ``"Infeasible_Encounter"`` (the clearance is what fails).

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt import G0
    >>> from ccm_opt.optimize import optimize_encounter
    >>> static = optimize_encounter(75.0, 300.0, 50.0, 5 * G0, 0.0, 0.0)
    >>> round(static.r_sphere, 2), static.kkt.satisfied()
    (157.04, True)
    >>> head_on = optimize_encounter(75.0, 600.0, 50.0, 5 * G0, 25.0, np.pi)
    >>> head_on.feasible, head_on.min_distance >= 50.0, head_on.kkt.satisfied()
    (True, True, True)
    """
    check_scalars(
        {
            "speed": speed,
            "detection_distance": detection_distance,
            "obstacle_radius": obstacle_radius,
            "a_max": a_max,
            "intruder_speed": intruder_speed,
            "crossing_angle": crossing_angle,
            "side": side,
            "protected_radius": protected_radius,
            "time_weight": time_weight,
        },
        "optimize_encounter_batch",
    )
    cols, _ = _solve(
        speed,
        detection_distance,
        obstacle_radius,
        a_max,
        intruder_speed,
        crossing_angle,
        objective,
        side,
        protected_radius,
        time_weight,
        shortfall,
        solver_options,
        "optimize_encounter",
    )
    row = {k: cols[k][0] for k in _COLUMNS}
    return _solution(row)


def _solution(row) -> EncounterSolution:
    mult = EncounterMultipliers(
        **{c: float(row.pop(f"mu_{c}")) for c in ENCOUNTER_CONSTRAINTS},
        clearance_sample=int(row.pop("clearance_sample")),
    )
    kkt = KKTCertificate(
        **{
            k: float(row.pop(f"kkt_{k}"))
            for k in ("stationarity", "primal_feasibility", "complementarity", "dual_feasibility")
        }
    )
    typed = {k: (v.item() if hasattr(v, "item") else v) for k, v in row.items()}
    return EncounterSolution(multipliers=mult, kkt=kkt, **typed)


def optimize_encounter_batch(
    speed,
    detection_distance,
    obstacle_radius,
    a_max,
    intruder_speed,
    crossing_angle,
    objective: str = "thesis",
    side=None,
    protected_radius=None,
    time_weight=None,
    shortfall: bool = True,
    **solver_options,
) -> pd.DataFrame:
    """Optimal maneuvers for many encounters, one row per case (Eqs. 6.9-6.21 extended).

    The inputs broadcast like numpy arrays; the conflicting cases of each side form
    separable NLPs of up to 64 cases, solved by one Ipopt run each.

    Parameters
    ----------
    speed, detection_distance, obstacle_radius, a_max, intruder_speed, crossing_angle
        As in :func:`optimize_encounter`, float or array_like, broadcast together.
    objective, shortfall, **solver_options
        As in :func:`optimize_encounter`.
    side, protected_radius, time_weight : float or array_like, optional
        As in :func:`optimize_encounter`, broadcast with the other inputs.

    Returns
    -------
    pandas.DataFrame
        One row per case in C order of the broadcast shape, with the fields of
        :class:`EncounterSolution` as columns (the multipliers as ``mu_*`` and
        ``clearance_sample``, the certificate as ``kkt_*``); ``status`` is a Categorical.

    Raises
    ------
    InvalidParameterError
        As :func:`optimize_encounter`, and for shapes that do not broadcast.
    TypeError
        As :func:`optimize_encounter`.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt import G0
    >>> from ccm_opt.optimize import optimize_encounter_batch
    >>> df = optimize_encounter_batch(75.0, 600.0, 50.0, 5 * G0,
    ...                               [0.0, 25.0, 25.0], [0.0, np.pi, np.pi / 2])
    >>> df["status"].tolist()
    ['Solve_Succeeded', 'Solve_Succeeded', 'No_Conflict']
    """
    cols, _ = _solve(
        speed,
        detection_distance,
        obstacle_radius,
        a_max,
        intruder_speed,
        crossing_angle,
        objective,
        side,
        protected_radius,
        time_weight,
        shortfall,
        solver_options,
        "optimize_encounter_batch",
    )
    frame = pd.DataFrame(cols)
    frame["status"] = status_categorical(cols["status"])
    return frame
