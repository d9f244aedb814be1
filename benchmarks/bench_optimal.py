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

The whole call (the time a user waits: solves, margin fixed point, re-flight, checks,
FlightPath and the estimate of the gap to the continuous optimum, whose companion mesh and any
refinement are solves too; the CCM replay given) is timed for Ipopt (today's default) and the
fast path (``solver="fatrop"``: the stage-wise transcription, its functions compiled once per
machine), against two Opti baselines: the handicapped one above, and a competent one, the
same OCP with inline expressions (no function call per RK4 stage), RK4 on 200 intervals, a
smooth bump as the guess. Each whole-call row gives the median over the scenarios of each
scenario's median, and the spread (the smallest and largest scenario median).
"""

from __future__ import annotations

import statistics

import casadi as ca
import numpy as np

from benchmarks import median_seconds
from ccm_opt.ocp import stagewise
from ccm_opt.ocp.driver import optimal_avoidance
from ccm_opt.sim.replay import simulate
from ccm_opt.studies.thesis import study_scenario

SHOOTING_INTERVALS = 200


def table5_scenario(dd: float):
    """Table 5's encounter at detection distance ``dd``, with the thesis's optimal radius."""
    return study_scenario(75.0, dd)


def _build_opti(target, speed, a_max, obstacle_xy, r_obs, length, n, rhs, options):
    """The planar energy-optimal OCP in Opti: RK4 multiple shooting of ``rhs``, free time."""
    opti = ca.Opti()
    target.x, target.a, target.t = opti.variable(3, n + 1), opti.variable(1, n), opti.variable()
    dt = target.t / n
    for k in range(n):
        xk, ak = target.x[:, k], target.a[k]
        k1 = rhs(xk, ak)
        k2 = rhs(xk + dt / 2 * k1, ak)
        k3 = rhs(xk + dt / 2 * k2, ak)
        k4 = rhs(xk + dt * k3, ak)
        opti.subject_to(target.x[:, k + 1] == xk + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
    opti.subject_to(target.x[:, 0] == 0)
    opti.subject_to(target.x[:, n] == ca.vertcat(length, 0, 0))
    dx, dy = target.x[0, :] - obstacle_xy[0], target.x[1, :] - obstacle_xy[1]
    opti.subject_to(dx**2 + dy**2 >= r_obs**2)
    opti.subject_to(opti.bounded(-a_max, target.a, a_max))
    opti.subject_to(target.t >= length / speed)
    opti.minimize(ca.sumsqr(target.a) * dt)
    opti.solver("ipopt", {"print_time": False, **options}, {"print_level": 0, "sb": "yes"})
    target.opti, target.n, target.speed = opti, n, speed


class OptiBaseline:
    """Energy-optimal avoidance with Opti, RK4 multiple shooting, free final time (planar):
    the dynamics an MX function called in every RK4 stage, as first written here."""

    def __init__(self, speed, a_max, obstacle_xy, r_obs, length, n=SHOOTING_INTERVALS):
        s, a = ca.MX.sym("s", 3), ca.MX.sym("a")
        rhs = ca.Function(
            "f", [s, a], [ca.vertcat(speed * ca.cos(s[2]), speed * ca.sin(s[2]), a / speed)]
        )
        _build_opti(self, speed, a_max, obstacle_xy, r_obs, length, n, rhs, {})

    def solve(self, guess_x, guess_a, guess_t):
        self.opti.set_initial(self.x, guess_x)
        self.opti.set_initial(self.a, guess_a)
        self.opti.set_initial(self.t, guess_t)
        sol = self.opti.solve()
        return float(sol.value(self.opti.f)), sol.stats()["return_status"]


class CompetentOpti:
    """The same OCP as :class:`OptiBaseline`, written as a competent user does: inline
    expressions in every RK4 stage (no MX function call), expanded to SX, started from a
    smooth bump."""

    def __init__(self, speed, a_max, obstacle_xy, r_obs, length, n=SHOOTING_INTERVALS):
        def rhs(s, a):
            return ca.vertcat(speed * ca.cos(s[2]), speed * ca.sin(s[2]), a / speed)

        _build_opti(self, speed, a_max, obstacle_xy, r_obs, length, n, rhs, {"expand": True})
        self.length, self.obstacle, self.r_obs = length, obstacle_xy, r_obs

    def bump(self):
        """A smooth bump clearing the obstacle by 10 % of its radius, at constant speed."""
        s = np.linspace(0.0, 1.0, self.n + 1)
        height = self.r_obs + max(-self.obstacle[1], 0.0) + 0.1 * self.r_obs
        y = height * np.sin(np.pi * s) ** 2
        chi = np.arctan(height * np.pi / self.length * np.sin(2 * np.pi * s))
        t = self.length / self.speed * 1.1
        a = self.speed * np.diff(chi) / (t / self.n)
        return np.vstack([self.length * s, y, chi]), a, t

    def solve(self):
        gx, ga, gt = self.bump()
        self.opti.set_initial(self.x, gx)
        self.opti.set_initial(self.a, ga)
        self.opti.set_initial(self.t, gt)
        sol = self.opti.solve()
        return float(sol.value(self.opti.f)), sol.stats()["return_status"]


def _spread(per_case):
    """(median, smallest, largest) of per-scenario medians."""
    return statistics.median(per_case), min(per_case), max(per_case)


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


def run(quick: bool = False) -> list[dict]:
    """Median solve times over the Table 5 scenarios (dd = 200-1000 m; 3 of them if quick)."""
    distances = (300.0, 600.0, 1000.0) if quick else tuple(np.arange(200.0, 1001.0, 100.0))
    repeats = 3 if quick else 5
    warm, cold, plain, gaps, calls = [], [], [], [], []
    whole = {"ipopt": [], "fatrop": [], "competent": [], "handicapped": []}
    fast_gaps, competent_gaps, refined = [], [], 0
    # once per machine (cached)
    compiled = stagewise.compile_fatrop_path(spaces=("plane",))["plane"]
    for dd in distances:
        scenario = table5_scenario(dd)
        ccm = simulate(scenario)
        optimal_avoidance(scenario, ccm=ccm, warm_start="ccm")  # build once
        runs = [optimal_avoidance(scenario, ccm=ccm, warm_start="ccm") for _ in range(repeats)]
        best = runs[0]
        warm.append(statistics.median(r.solve_time for r in runs))

        def call(s=scenario, c=ccm):
            return optimal_avoidance(s, ccm=c, warm_start="ccm")

        calls.append(median_seconds(call, repeats))
        colds = [optimal_avoidance(scenario, ccm=ccm, warm_start="cold") for _ in range(repeats)]
        cold.append(statistics.median(r.solve_time for r in colds))
        plan = ccm.plan
        obstacle = (np.asarray(scenario.obstacle.center) - plan.detection_point) @ np.vstack(
            [plan.tangent, plan.avoid_direction]
        ).T
        length = float(
            (ccm.position[np.searchsorted(ccm.t, ccm.event_time(4))] - plan.detection_point)
            @ plan.tangent
        )
        base = OptiBaseline(scenario.speed, scenario.vehicle.a_max, obstacle, 50.0, length)
        gx, ga, gt = _ccm_guess(ccm, SHOOTING_INTERVALS)
        energy, _ = base.solve(gx, ga, gt)  # build once
        plain.append(median_seconds(lambda b=base, g=(gx, ga, gt): b.solve(*g), repeats))
        gaps.append(abs(energy - best.energy) / best.energy)
        whole["handicapped"].append(plain[-1])
        ipopt_first = optimal_avoidance(scenario, ccm=ccm)
        for solver in ("ipopt", "fatrop"):

            def cold_call(s=scenario, c=ccm, solver=solver):
                return optimal_avoidance(s, ccm=c, solver=solver)

            first = cold_call()  # builds the solver (loading the compiled functions)
            whole[solver].append(median_seconds(cold_call, repeats))
            if solver == "ipopt":
                refined += len(first.meshes) > 2
            if solver == "fatrop":
                fast_gaps.append(abs(first.energy - ipopt_first.energy) / ipopt_first.energy)
        competent = CompetentOpti(scenario.speed, scenario.vehicle.a_max, obstacle, 50.0, length)
        e_comp, _ = competent.solve()
        whole["competent"].append(median_seconds(competent.solve, repeats))
        competent_gaps.append(abs(e_comp - ipopt_first.energy) / ipopt_first.energy)
    t_warm, t_cold, t_plain, t_call = (statistics.median(x) for x in (warm, cold, plain, calls))
    n = len(distances)
    rows = [
        {
            "benchmark": "optimal",
            "method": "optimal_avoidance, warm (CCM)",
            "cases": n,
            "seconds": t_warm,
            "rate": 1 / t_warm,
            "ratio": 1.0,
            "note": f"Ipopt solve; the whole call with checks and replay: {1e3 * t_call:.0f} ms",
        },
        {
            "benchmark": "optimal",
            "method": "optimal_avoidance, cold",
            "cases": n,
            "seconds": t_cold,
            "rate": 1 / t_cold,
            "ratio": t_cold / t_warm,
            "note": "smooth bump guess, no CCM",
        },
        {
            "benchmark": "optimal",
            "method": "Opti + RK4 shooting, 200 intervals",
            "cases": n,
            "seconds": t_plain,
            "rate": 1 / t_plain,
            "ratio": t_plain / t_warm,
            "note": f"energy differs from ccm_opt's by at most {100 * max(gaps):.3f} %",
        },
    ]
    med = {k: _spread(v) for k, v in whole.items()}
    base = med["ipopt"][0]
    labels = {
        "ipopt": (
            "optimal_avoidance whole call, Ipopt (default)",
            "the gap estimate's companion mesh included, and a refinement where the gap "
            f"asks for one (on {refined} of {n})",
        ),
        "fatrop": (
            "optimal_avoidance whole call, fatrop (fast path)",
            f"{'compiled' if compiled else 'uncompiled'} stage-wise transcription; "
            f"energy within {100 * max(fast_gaps):.2g} % of Ipopt's",
        ),
        "competent": (
            "competent Opti: inline RK4, 200 intervals, bump guess",
            f"Opti.solve(); energy differs by at most {100 * max(competent_gaps):.3f} %",
        ),
        "handicapped": (
            "handicapped Opti: MX call per RK4 stage, CCM guess",
            "Opti.solve(), as the row above",
        ),
    }
    for key, (method, note) in labels.items():
        mid, low, high = med[key]
        rows.append(
            {
                "benchmark": "optimal",
                "method": method,
                "cases": n,
                "seconds": mid,
                "rate": 1 / mid,
                "ratio": mid / base,
                "note": f"{note}; scenario medians {1e3 * low:.1f}-{1e3 * high:.1f} ms",
            }
        )
    return rows
