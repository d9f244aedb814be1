"""Optimal avoidance trajectory: ccm_opt's transcription against a plain CasADi Opti model.

For each Table 5 scenario (V = 75 m/s, obstacle radius 50 m, a_max = 5 g, dd = 200-1000 m)
the same problem is solved

* by :func:`ccm_opt.optimal_avoidance`, cold and warm-started from the CCM replay, and
* by the obvious formulation a user writes with ``casadi.Opti``: time-parameterised
  kinematics (position, heading), RK4 multiple shooting on 200 intervals, free final time,
  the lateral acceleration piecewise constant, warm-started from the same CCM path.

Times are medians of repeated solves after the first (which builds the solvers): the Ipopt
solve of ``optimal_avoidance`` (its ``solve_time``; the whole call, with the CCM warm start, the
integrator re-flight and the Trajectory, is in the note) against ``Opti.solve()``. The energies
are compared, and the ratio is the baseline's median time over ccm_opt's warm one.
"""

from __future__ import annotations

import statistics
import time

import casadi as ca
import numpy as np

from ccm_opt.ocp.driver import optimal_avoidance
from ccm_opt.sim.replay import simulate
from ccm_opt.studies.thesis import study_scenario

SHOOTING_INTERVALS = 200


def table5_scenario(dd: float):
    """Table 5's encounter at detection distance ``dd``, with the thesis's optimal radius."""
    return study_scenario(75.0, dd)


class OptiBaseline:
    """Energy-optimal avoidance with Opti, RK4 multiple shooting, free final time (planar)."""

    def __init__(self, speed, a_max, obstacle_xy, r_obs, length, n=SHOOTING_INTERVALS):
        opti = ca.Opti()
        self.x, self.a, self.t = opti.variable(3, n + 1), opti.variable(1, n), opti.variable()
        s, a = ca.MX.sym("s", 3), ca.MX.sym("a")
        rhs = ca.Function("f", [s, a], [ca.vertcat(speed * ca.cos(s[2]),
                                                   speed * ca.sin(s[2]), a / speed)])  # fmt: skip
        dt = self.t / n
        for k in range(n):
            xk, ak = self.x[:, k], self.a[k]
            k1 = rhs(xk, ak)
            k2 = rhs(xk + dt / 2 * k1, ak)
            k3 = rhs(xk + dt / 2 * k2, ak)
            k4 = rhs(xk + dt * k3, ak)
            opti.subject_to(self.x[:, k + 1] == xk + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        opti.subject_to(self.x[:, 0] == 0)
        opti.subject_to(self.x[:, n] == ca.vertcat(length, 0, 0))
        dx, dy = self.x[0, :] - obstacle_xy[0], self.x[1, :] - obstacle_xy[1]
        opti.subject_to(dx**2 + dy**2 >= r_obs**2)
        opti.subject_to(opti.bounded(-a_max, self.a, a_max))
        opti.subject_to(self.t >= length / speed)
        opti.minimize(ca.sumsqr(self.a) * dt)
        opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
        self.opti, self.n, self.speed = opti, n, speed

    def solve(self, guess_x, guess_a, guess_t):
        self.opti.set_initial(self.x, guess_x)
        self.opti.set_initial(self.a, guess_a)
        self.opti.set_initial(self.t, guess_t)
        sol = self.opti.solve()
        return float(sol.value(self.opti.f)), sol.stats()["return_status"]


def _ccm_guess(ccm, n):
    """The CCM maneuver resampled at n + 1 times: local (x, y, heading) and a_lat."""
    plan = ccm.plan
    inside = (ccm.region >= 1) & (ccm.region <= 3)
    t = ccm.t[inside]
    frame = np.vstack([plan.tangent, plan.avoid_direction])
    loc = (ccm.position[inside] - plan.detection_point) @ frame.T
    vel = ccm.velocity[inside] @ frame.T
    grid = np.linspace(t[0], t[-1], n + 1)
    t_u, keep = np.unique(t, return_index=True)
    xs = np.vstack([np.interp(grid, t_u, loc[keep, i]) for i in range(2)])
    heading = np.unwrap(np.arctan2(vel[keep, 1], vel[keep, 0]))
    chi = np.interp(grid, t_u, heading)
    a = ccm.scenario.speed * np.diff(chi) / np.diff(grid)
    return np.vstack([xs, chi]), a, t[-1] - t[0]


def _median(fn, repeats):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def run(quick: bool = False) -> list[dict]:
    """Median solve times over the Table 5 scenarios (dd = 200-1000 m; 3 of them if quick)."""
    distances = (300.0, 600.0, 1000.0) if quick else tuple(np.arange(200.0, 1001.0, 100.0))
    repeats = 3 if quick else 5
    warm, cold, plain, gaps, calls = [], [], [], [], []
    for dd in distances:
        scenario = table5_scenario(dd)
        ccm = simulate(scenario)
        optimal_avoidance(scenario, ccm=ccm, warm_start="ccm")  # build once
        runs = [optimal_avoidance(scenario, ccm=ccm, warm_start="ccm") for _ in range(repeats)]
        best = runs[0]
        warm.append(statistics.median(r.solve_time for r in runs))

        def call(s=scenario, c=ccm):
            return optimal_avoidance(s, ccm=c, warm_start="ccm")

        calls.append(_median(call, repeats))
        colds = [optimal_avoidance(scenario, ccm=ccm, warm_start="cold") for _ in range(repeats)]
        cold.append(statistics.median(r.solve_time for r in colds))
        plan = ccm.plan
        obstacle = (np.asarray(scenario.obstacle.center) - plan.detection_point) @ np.vstack(
            [plan.tangent, plan.avoid_direction]).T  # fmt: skip
        length = float((ccm.position[np.searchsorted(ccm.t, ccm.event_time(4))]
                        - plan.detection_point) @ plan.tangent)  # fmt: skip
        base = OptiBaseline(scenario.speed, scenario.vehicle.a_max, obstacle, 50.0, length)
        gx, ga, gt = _ccm_guess(ccm, SHOOTING_INTERVALS)
        energy, _ = base.solve(gx, ga, gt)  # build once
        plain.append(_median(lambda b=base, g=(gx, ga, gt): b.solve(*g), repeats))
        gaps.append(abs(energy - best.energy) / best.energy)
    t_warm, t_cold, t_plain, t_call = (statistics.median(x) for x in (warm, cold, plain, calls))
    n = len(distances)
    return [
        {"benchmark": "optimal", "method": "optimal_avoidance, warm (CCM)", "cases": n,
         "seconds": t_warm, "rate": 1 / t_warm, "ratio": 1.0,
         "note": f"Ipopt solve; the whole call with checks and replay: {1e3 * t_call:.0f} ms"},
        {"benchmark": "optimal", "method": "optimal_avoidance, cold", "cases": n,
         "seconds": t_cold, "rate": 1 / t_cold, "ratio": t_cold / t_warm,
         "note": "smooth bump guess, no CCM"},
        {"benchmark": "optimal", "method": "Opti + RK4 shooting, 200 intervals", "cases": n,
         "seconds": t_plain, "rate": 1 / t_plain, "ratio": t_plain / t_warm,
         "note": f"energy differs from ccm_opt's by at most {100 * max(gaps):.3f} %"},
    ]  # fmt: skip
