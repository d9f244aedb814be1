"""Replay benchmark: ``ccm_opt.sim.replay`` against a ``scipy.integrate.solve_ivp`` replay.

The Table 1 scenario is replayed many times by :func:`ccm_opt.sim.replay` (CVODES through
``casadi.integrator``, switches located as events) and by the replay a user would otherwise
write: the same guidance state machine, each region integrated by ``solve_ivp`` (DOP853) with
its terminal event detection, at the same tolerances and the same output grid. Both replays
are compared against the closed-form geometry (circles and lines).
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

from ccm_opt.sim.guidance import ReactiveGuidance, reference_path
from ccm_opt.sim.replay import DEFAULT_INTEGRATOR_OPTIONS, default_t_final, simulate
from ccm_opt.studies.thesis import scenario as thesis_scenario

TOL = DEFAULT_INTEGRATOR_OPTIONS["cvodes"]["reltol"]


def _signal(name, x, q):
    """The guidance signals written out in numpy, as a solve_ivp user would."""
    pos, vel = x[0:3], x[3:6]
    center, dd, origin, n, ell = q[0:3], q[3], q[4:7], q[7:10], q[10]
    rel = pos - center
    if name == "detection":
        return np.linalg.norm(rel) - dd
    if name == "range_rate":
        return rel @ vel / np.linalg.norm(rel)
    if name == "path_offset":
        return (pos - origin) @ n - ell
    return vel @ n / np.linalg.norm(vel)


def replay_solve_ivp(scenario, maneuver="curvature", t_final=None, dt=0.01, tol=TOL):
    """The same maneuver replayed with ``solve_ivp`` and its event detection."""
    if t_final is None:
        t_final = default_t_final(scenario)
    guidance = ReactiveGuidance(scenario, maneuver)
    t, x = 0.0, np.concatenate([scenario.start, scenario.velocity])
    ts, xs = [], []
    while t < t_final:
        law = guidance.law()
        omega = np.asarray(law.turn_rate)
        q = guidance.signal_parameters()

        def rhs(_t, y, omega=omega):
            return np.concatenate([y[3:6], np.cross(omega, y[3:6])])

        events = None
        if law.signal is not None:

            def event(_t, y, name=law.signal, q=q):
                return _signal(name, y, q)

            event.terminal = True
            event.direction = law.direction
            events = [event]
        grid = np.arange(t, t_final, dt)
        sol = solve_ivp(
            rhs, (t, t_final), x, method="DOP853", t_eval=grid, events=events, rtol=tol, atol=tol
        )
        ts.append(sol.t)
        xs.append(sol.y.T)
        if sol.status != 1:
            break
        t, x = float(sol.t_events[0][0]), sol.y_events[0][0]
        ts.append([t])
        xs.append([x])
        _, x = guidance.switch(t, x)
    return np.concatenate(ts), np.concatenate(xs)


def _planar_events(name, q, speed, down):
    """The guidance signals of the horizontal plane as scalar functions of ``[n, e, psi]``."""
    cn, ce, cd, dd, on, oe, nn, ne, ell = (float(q[k]) for k in (0, 1, 2, 3, 4, 5, 7, 8, 10))
    dz2 = (down - cd) ** 2
    if name == "detection":
        return lambda _t, y: math.sqrt((y[0] - cn) ** 2 + (y[1] - ce) ** 2 + dz2) - dd
    if name == "range_rate":
        return lambda _t, y: (y[0] - cn) * math.cos(y[2]) + (y[1] - ce) * math.sin(y[2])
    if name == "path_offset":
        return lambda _t, y: (y[0] - on) * nn + (y[1] - oe) * ne - ell
    return lambda _t, y: math.cos(y[2]) * nn + math.sin(y[2]) * ne


def replay_planar_solve_ivp(scenario, maneuver="curvature", t_final=None, dt=0.01, tol=TOL):
    """The strongest ``solve_ivp`` replay of a horizontal maneuver a competent user writes.

    Three states ``[north, east, heading]`` at the constant speed V, a scalar right-hand side
    ``(V cos psi, V sin psi, r)`` with ``r`` the region's turn rate about the down axis, the
    switching signals as scalar terminal events, and the phases from the same guidance state
    machine (:class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance`). A step is at most the
    region's predicted duration: DOP853 crosses a straight leg in one step, and would jump
    over the zero of a signal that falls and rises again within it (the detection distance
    on the way past, region 2's offset).
    """
    if t_final is None:
        t_final = default_t_final(scenario)
    guidance = ReactiveGuidance(scenario, maneuver)
    speed, down = scenario.speed, scenario.start[2]
    vn, ve = scenario.velocity[0], scenario.velocity[1]
    t, y = 0.0, np.array([scenario.start[0], scenario.start[1], math.atan2(ve, vn)])
    ts, ys = [], []
    while t < t_final:
        law = guidance.law()
        rate = float(law.turn_rate[2])

        def rhs(_t, x, rate=rate):
            return (speed * math.cos(x[2]), speed * math.sin(x[2]), rate)

        events = None
        if law.signal is not None:
            event = _planar_events(law.signal, guidance.signal_parameters(), speed, down)
            event.terminal = True
            event.direction = law.direction
            events = [event]
        grid = np.arange(t, t_final, dt)
        # a step may not jump over a signal's zero and back: at most the region's own time
        step = law.predicted_duration if law.predicted_duration > 0 else np.inf
        sol = solve_ivp(
            rhs,
            (t, t_final),
            y,
            method="DOP853",
            t_eval=grid,
            events=events,
            rtol=tol,
            atol=tol,
            max_step=step,
        )
        ts.append(sol.t)
        ys.append(sol.y.T)
        if sol.status != 1:
            break
        t, y = float(sol.t_events[0][0]), sol.y_events[0][0]
        ts.append([t])
        ys.append([y])
        state = [y[0], y[1], down, speed * math.cos(y[2]), speed * math.sin(y[2]), 0.0]
        _, state = guidance.switch(t, np.asarray(state))
        y = np.array([state[0], state[1], math.atan2(state[4], state[3])])
    t, y = np.concatenate(ts), np.concatenate(ys)
    return t, np.column_stack([y[:, 0], y[:, 1], np.full(len(t), down)])


def _median_time(fn, repeats, batches=3):
    times = []
    for _ in range(batches):
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _interleaved(fns, repeats, rounds=7) -> list[list[float]]:
    """Seconds of ``repeats`` calls of each function, in ``rounds`` rounds; within a round
    each runs its batch right after the other, so that a change of the machine's load falls
    on all of them alike (the per-round ratios are then steadier than separate timings)."""
    times = [[] for _ in fns]
    for _ in range(rounds):
        for k, fn in enumerate(fns):
            start = time.perf_counter()
            for _ in range(repeats):
                fn()
            times[k].append(time.perf_counter() - start)
    return times


def _closed_form_error(scenario, t, positions) -> float:
    """The largest distance of a replay's samples from the closed-form path [m]."""
    ref = reference_path(scenario, t)[0]
    return float(np.max(np.linalg.norm(positions - ref, axis=1)))


def run(quick: bool = False) -> list[dict]:
    """Replays per second of ``simulate`` and of both ``solve_ivp`` replays, at equal accuracy.

    The strongest baseline is :func:`replay_planar_solve_ivp` (three states, scalar
    right-hand side) at the fastest of the tolerances whose error against the closed form is
    at most ``simulate``'s at its default tolerance; it is also timed at ``simulate``'s
    tolerance, and :func:`replay_solve_ivp` (six states, numpy temporaries) is kept beside it.
    Every ratio is against the equal-accuracy baseline, measured in the same run.
    """
    scenario = thesis_scenario(1)
    repeats = 20 if quick else 200
    err_ccm = simulate(scenario).geometry_error()  # also warms the integrator caches
    tols = [TOL * 10.0**k for k in (4, 3, 2, 1, 0)]
    errors = {}
    for tol in tols:
        t_pl, x_pl = replay_planar_solve_ivp(scenario, tol=tol)
        errors[tol] = _closed_form_error(scenario, t_pl, x_pl)
    accurate = [tol for tol in tols if errors[tol] <= err_ccm] or [TOL]
    t_ivp, x_ivp = replay_solve_ivp(scenario)
    err_ivp = _closed_form_error(scenario, t_ivp, x_ivp[:, 0:3])
    few = max(repeats // 4, 2)

    def per_replays(fn, n):
        return _median_time(fn, n) * repeats / n

    # the baseline is the fastest of the tolerances as accurate as simulate (a competent user
    # tunes it); each is timed, and the fastest kept
    timed = {
        tol: per_replays(lambda tol=tol: replay_planar_solve_ivp(scenario, tol=tol), few)
        for tol in accurate
    }
    equal = min(timed, key=timed.get)
    # simulate against that baseline: interleaved rounds, the ratio of each round
    batch = max(repeats // 10, 2)
    t_eq, t_ccm = _interleaved(
        [lambda: replay_planar_solve_ivp(scenario, tol=equal), lambda: simulate(scenario)], batch
    )
    ratios = sorted(a / b for a, b in zip(t_eq, t_ccm, strict=True))
    sec_eq = statistics.median(t_eq) * repeats / batch
    sec_ccm = statistics.median(t_ccm) * repeats / batch
    sec_pl = timed.get(TOL) or per_replays(lambda: replay_planar_solve_ivp(scenario), few)
    sec_ivp = per_replays(lambda: replay_solve_ivp(scenario), few)
    rate_eq = repeats / sec_eq
    spread = (
        f"{statistics.median(ratios):.2f}x ({ratios[0]:.2f}-{ratios[-1]:.2f}) the "
        f"baseline over {len(ratios)} interleaved rounds; "
    )
    note = "Table 1, dt 0.01 s; max error vs closed form"

    def row(method, seconds, error, extra=""):
        rate = repeats / seconds
        return {
            "benchmark": "replay",
            "method": method,
            "cases": repeats,
            "seconds": seconds,
            "rate": rate,
            "ratio": rate / rate_eq,
            "note": f"{extra}{note} {error:.2e} m",
        }

    return [
        row(f"ccm_opt.simulate (cvodes, tol {TOL:g})", sec_ccm, err_ccm, spread),
        row(
            f"solve_ivp DOP853, 3 scalar states (tol {equal:g})",
            sec_eq,
            errors[equal],
            "baseline, equal accuracy; ",
        ),
        row(f"solve_ivp DOP853, 3 scalar states (tol {TOL:g})", sec_pl, errors[TOL]),
        row(f"solve_ivp DOP853, 6 numpy states (tol {TOL:g})", sec_ivp, err_ivp),
    ]


if __name__ == "__main__":
    for row in run():
        print(row)
