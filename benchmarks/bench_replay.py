"""Replay benchmark: ``ccm_opt.sim.replay`` against a ``scipy.integrate.solve_ivp`` replay.

The Table 1 scenario is replayed many times by :func:`ccm_opt.sim.replay` (CVODES through
``casadi.integrator``, switches located as events) and by the replay a user would otherwise
write: the same guidance state machine, each region integrated by ``solve_ivp`` (DOP853) with
its terminal event detection, at the same tolerances and the same output grid. Both replays
are compared against the closed-form geometry (circles and lines).
"""

from __future__ import annotations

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


def _median_time(fn, repeats, batches=3):
    times = []
    for _ in range(batches):
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def run(quick: bool = False) -> list[dict]:
    """Replays per second of both methods, their ratio and their geometry errors."""
    scenario = thesis_scenario(1)
    repeats = 20 if quick else 200
    traj = simulate(scenario)  # warm the integrator caches
    err_ccm = traj.geometry_error()
    t_ivp, x_ivp = replay_solve_ivp(scenario)
    ref = reference_path(scenario, t_ivp)[0]
    err_ivp = float(np.max(np.linalg.norm(x_ivp[:, 0:3] - ref, axis=1)))
    sec_ccm = _median_time(lambda: simulate(scenario), repeats)
    sec_ivp = _median_time(lambda: replay_solve_ivp(scenario), max(repeats // 10, 2))
    sec_ivp *= repeats / max(repeats // 10, 2)
    rate_ccm, rate_ivp = repeats / sec_ccm, repeats / sec_ivp
    # CVODES-Adams is less accurate than DOP853 at equal tolerances: also time simulate at the
    # tolerance where its error is below the baseline's, for an equal-accuracy comparison.
    tight = TOL / 10
    err_tight = simulate(scenario, abstol=tight, reltol=tight).geometry_error()
    sec_tight = _median_time(lambda: simulate(scenario, abstol=tight, reltol=tight), repeats)
    rate_tight = repeats / sec_tight
    note = f"Table 1, tol {TOL:g}, dt 0.01 s; max error vs closed form"
    return [
        {
            "benchmark": "replay",
            "method": f"ccm_opt.simulate (cvodes, tol {tight:g})",
            "cases": repeats,
            "seconds": sec_tight,
            "rate": rate_tight,
            "ratio": rate_tight / rate_ivp,
            "note": f"equal accuracy; max error vs closed form {err_tight:.2e} m",
        },
        {
            "benchmark": "replay",
            "method": "ccm_opt.simulate (cvodes)",
            "cases": repeats,
            "seconds": sec_ccm,
            "rate": rate_ccm,
            "ratio": rate_ccm / rate_ivp,
            "note": f"{note} {err_ccm:.2e} m",
        },
        {
            "benchmark": "replay",
            "method": "solve_ivp DOP853 + events",
            "cases": repeats,
            "seconds": sec_ivp,
            "rate": rate_ivp,
            "ratio": 1.0,
            "note": f"{note} {err_ivp:.2e} m",
        },
    ]


if __name__ == "__main__":
    for row in run():
        print(row)
