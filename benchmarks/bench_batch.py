"""Batch benchmark: ``simulate_batch`` against the single-case replay and a vectorised RK4.

Three families, each flown by the lockstep engine, by the single-case replay case by case, and
(the first) by the strongest baseline a competent user would write: the same guidance law
objects, every case integrated together by a fixed-step numpy RK4, each switch located by
linear interpolation of its signal between two steps.

* ``experiment``: the thesis's direct-experimentation cases, 23,328 of them (108 speeds
  20-127 m/s x 216 radii 50-265 m at dd = 300 m, the obstacle on the path at the detection
  distance), flown and measured by ``simulate_cases`` (``engine="batch"`` and
  ``engine="single"``), and by ``sweep(mode="experiment", workers=2)`` on two processes (the
  issue's two cores; the pool's start-up included);
* ``intruders``: 200 random level encounters with constant-velocity intruders (the intruder
  law's plan, a search over candidate maneuvers, takes most of each case's time);
* ``lags``: 1,000 random encounters of first-order-lag vehicles, 250 at each of four time
  constants (0.05, 0.1, 0.2, 0.5 s), as a lag study flies them.

Medians of interleaved rounds; the single-case replay on a subset (its rate is per case). The
RK4's step is a quarter of the case's output step, and its note gives its worst switch-time
error against the engine's. A fresh process's first call (the compiled cache warm) is timed
against a warm call on 10,000 cases.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

import numpy as np

from ccm_opt.models.geometry import G0
from ccm_opt.sim.dynamic_models import FirstOrderLag
from ccm_opt.sim.guidance import ReactiveGuidance
from ccm_opt.sim.obstacles import Obstacle
from ccm_opt.sim.replay import default_t_final, simulate, simulate_batch
from ccm_opt.sim.scenario import Scenario
from ccm_opt.sim.vehicles import Vehicle
from ccm_opt.studies.encounters import intruder_scenario
from ccm_opt.studies.experiment import _case_dt, case_scenario, simulate_cases
from ccm_opt.studies.sweeps import sweep

A_MAX = 5 * G0


def experiment_grid(quick: bool) -> tuple[np.ndarray, np.ndarray]:
    """Speeds and radii of the experiment family, one entry per case."""
    speeds = np.arange(20.0, 128.0, 12.0 if quick else 1.0)
    radii = np.arange(50.0, 266.0, 12.0 if quick else 1.0)
    v, r = np.meshgrid(speeds, radii, indexing="ij")
    return v.ravel(), r.ravel()


def _intruders(n: int) -> list[Scenario]:
    rng = np.random.default_rng(26)
    return [
        intruder_scenario(
            rng.uniform(0.3, 2.8),
            rng.uniform(5.0, 60.0),
            speed=rng.uniform(60.0, 120.0),
            miss=rng.uniform(0.0, 100.0),
        )
        for _ in range(n)
    ]


def _lags(n: int) -> list[Scenario]:
    rng = np.random.default_rng(27)
    cases = []
    for k in range(n):
        tau = (0.05, 0.1, 0.2, 0.5)[k % 4]
        vehicle = Vehicle(a_max=8 * G0, dynamics=FirstOrderLag(tau))
        dd = rng.uniform(200.0, 500.0)
        rs = dd * rng.uniform(0.2, 0.6)
        cases.append(
            Scenario(
                (0.0, 0.0, 0.0),
                (rng.uniform(30.0, 90.0), 0.0, 0.0),
                Obstacle((dd + 50.0, rs * rng.uniform(-0.8, 0.8), 0.0)),
                rs,
                dd,
                vehicle=vehicle,
            )
        )
    return cases


# ------------------------------------------------------------------ the competent baseline
def _signals(name, pos, vel, q):
    """The law's switching signal of rows of states, written out in numpy."""
    center, dd, origin, n, ell = q[:, 0:3], q[:, 3], q[:, 4:7], q[:, 7:10], q[:, 10]
    rel = pos - center
    if name == "detection":
        return np.linalg.norm(rel, axis=1) - dd
    if name == "range_rate":
        return np.einsum("ij,ij->i", rel, vel) / np.linalg.norm(rel, axis=1)
    if name == "path_offset":
        return np.einsum("ij,ij->i", pos - origin, n) - ell
    return np.einsum("ij,ij->i", vel, n) / np.linalg.norm(vel, axis=1)


def rk4_batch(scenarios, dt) -> list[list[float]]:
    """Fly the point-mass cases together by fixed-step RK4 (step ``dt / 4`` per case), each
    switch placed by linear interpolation of its signal; the switch times of each case."""
    n = len(scenarios)
    laws = [ReactiveGuidance(s) for s in scenarios]
    x = np.array([law.initial_state() for law in laws])
    t = np.zeros(n)
    h = np.asarray(dt, dtype=float) / 4
    t_end = np.array([default_t_final(s) for s in scenarios])
    switches: list[list[float]] = [[] for _ in range(n)]
    for i, law in enumerate(laws):
        if law.detects(x[i]):
            _, x[i] = law.switch(0.0, x[i])
            switches[i].append(0.0)
    omega = np.array([law.command_parameters() for law in laws])
    q = np.array([law.signal_parameters() for law in laws])
    names = [law.law().signal for law in laws]
    sign = np.array([law.law().direction for law in laws], dtype=float)
    g = np.full(n, np.nan)

    def rhs(y, w):
        v = y[:, 3:6]
        return np.hstack([v, np.cross(w, v)])

    def signal(rows):
        out = np.full(len(rows), np.nan)
        for name in {names[i] for i in rows} - {None}:
            sel = np.array([names[i] == name for i in rows])
            idx = rows[sel]
            out[sel] = _signals(name, x[idx, 0:3], x[idx, 3:6], q[idx])
        return out

    g[:] = signal(np.arange(n))
    active = np.ones(n, dtype=bool)
    while active.any():
        idx = np.flatnonzero(active)
        y, w, hh = x[idx], omega[idx], h[idx, None]
        k1 = rhs(y, w)
        k2 = rhs(y + hh / 2 * k1, w)
        k3 = rhs(y + hh / 2 * k2, w)
        k4 = rhs(y + hh * k3, w)
        old = x[idx].copy()
        x[idx] = y + hh / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t[idx] += h[idx]
        g_old, g_new = g[idx].copy(), signal(idx)
        crossed = (sign[idx] * g_old < 0) & (sign[idx] * g_new >= 0)
        g[idx] = g_new
        for j in np.flatnonzero(crossed):
            i = idx[j]
            s = g_old[j] / (g_old[j] - g_new[j])
            t_s = t[i] - h[i] + s * h[i]
            x_s = old[j] + s * (x[i] - old[j])
            _, x[i] = laws[i].switch(t_s, x_s)
            x[i, 0:3] = x_s[0:3]
            t[i] = t_s
            switches[i].append(t_s)
            law = laws[i].law()
            omega[i], q[i] = laws[i].command_parameters(), laws[i].signal_parameters()
            names[i], sign[i] = law.signal, law.direction
            g[i] = signal(np.array([i]))[0]
        active[idx] = t[idx] < t_end[idx]
    return switches


# ------------------------------------------------------------------ timing
def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def _median_rounds(ways: dict, rounds: int) -> dict:
    """Median seconds of each way over interleaved rounds."""
    spent = {name: [] for name in ways}
    for _ in range(rounds):
        for name, fn in ways.items():
            spent[name].append(_timed(fn)[1])
    return {name: statistics.median(s) for name, s in spent.items()}


def _fresh_process(n: int) -> float:
    """Seconds of a first ``simulate_cases`` call on ``n`` cases in a new process."""
    code = (
        "import time, numpy as np\n"
        "from benchmarks.bench_batch import experiment_grid, A_MAX\n"
        "from ccm_opt.studies.experiment import simulate_cases\n"
        f"v, r = experiment_grid(False); v, r = v[:{n}], r[:{n}]\n"
        "t = time.perf_counter(); simulate_cases(v, 300.0, r, 50.0, A_MAX)\n"
        "print(time.perf_counter() - t)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def run(quick: bool = False) -> list[dict]:
    """Cases per second of each engine on each family, and the baseline's."""
    rows = []
    rounds = 1 if quick else 3
    v, r = experiment_grid(quick)
    n = v.size
    simulate_cases(v[:50], 300.0, r[:50], 50.0, A_MAX)  # warm: compiled steps loaded
    m = min(n, 300)
    sub = np.linspace(0, n - 1, m).astype(int)
    scen = [case_scenario(float(a), 300.0, float(b)) for a, b in zip(v, r, strict=True)]
    dts = np.array([_case_dt(float(a), 300.0) for a in v])
    k = min(n, 2000)
    grid = dict(
        speed=np.unique(v),
        detection_distance=300.0,
        obstacle_radius=50.0,
        a_max=A_MAX,
        r_sphere=np.unique(r),
    )
    ways = {
        "batch": lambda: simulate_cases(v, 300.0, r, 50.0, A_MAX),
        "workers": lambda: sweep(**grid, mode="experiment", workers=2),
        "single": lambda: simulate_cases(v[sub], 300.0, r[sub], 50.0, A_MAX, engine="single"),
        "rk4": lambda: rk4_batch(scen[:k], dts[:k]),
    }
    spent = _median_rounds(ways, rounds)
    exact = simulate_batch(scen[:k], dt=dts[:k], trajectories=True, metrics=False).trajectories
    rk4 = rk4_batch(scen[:k], dts[:k])
    worst = max(
        abs(a - e.time)
        for sw, traj in zip(rk4, exact, strict=True)
        for a, e in zip(sw, traj.events, strict=False)
    )
    base = n / spent["batch"]
    for method, cases, note in (
        ("batch", n, "simulate_cases(engine='batch'): flown and measured"),
        ("workers", n, "sweep(mode='experiment', workers=2): the same cases on 2 processes"),
        ("single", m, "simulate_cases(engine='single') on a subset"),
        ("rk4", k, f"numpy RK4 at dt/4, switches by interpolation (worst {worst:.1e} s off)"),
    ):
        rate = cases / spent[method]
        rows.append(
            dict(
                benchmark="batch experiment",
                method=method,
                cases=cases,
                seconds=spent[method],
                rate=rate,
                ratio=base / rate,
                note=note,
            )
        )
    for family, cases in (
        ("intruders", _intruders(200 if quick else 2000)),
        ("lags", _lags(100 if quick else 1000)),
    ):
        simulate_batch(cases[:5], dt=0.05, metrics=False)
        few = cases[: max(20, len(cases) // 10)]
        ways = {
            "batch": lambda cases=cases: simulate_batch(cases, dt=0.05, metrics=False),
            "single": lambda few=few: [simulate(s, dt=0.05) for s in few],
        }
        spent = _median_rounds(ways, rounds)
        base = len(cases) / spent["batch"]
        for method, count in (("batch", len(cases)), ("single", len(few))):
            rate = count / spent[method]
            rows.append(
                dict(
                    benchmark=f"batch {family}",
                    method=method,
                    cases=count,
                    seconds=spent[method],
                    rate=rate,
                    ratio=base / rate,
                    note="simulate_batch(metrics=False)" if method == "batch" else "simulate loop",
                )
            )
    if not quick:
        warm = _timed(lambda: simulate_cases(v[:10_000], 300.0, r[:10_000], 50.0, A_MAX))[1]
        fresh = _fresh_process(10_000)
        rows.append(
            dict(
                benchmark="batch first call",
                method="fresh process",
                cases=10_000,
                seconds=fresh,
                rate=10_000 / fresh,
                ratio=fresh / warm,
                note=f"warm call {warm:.2f} s; ratio = fresh / warm",
            )
        )
    return rows
