"""Radius problem: the batched Ipopt NLP against a loop of single solves and a scipy loop.

The same random cases are solved three ways in one run:

* ``optimize_radius_batch`` (one separable NLP per chunk, polished),
* a Python loop calling ``optimize_radius`` once per case (one Ipopt run each),
* a Python loop of ``scipy.optimize.minimize_scalar(method="bounded")`` on the thesis cost
  written out in plain Python, the way a user would without ccm_opt;

and, for a vehicle that lags (an effective delay ``lead`` of 0.02-0.2 s per case), the
dynamics-aware batch ``optimize_radius_batch(..., lead=lead)`` on the same cases beside
today's batch, and against a loop of the single-case NLP ``optimize_radius_for_vehicle`` (on
a tenth of the cases: one Ipopt run each).

Rates are cases per second from the median of repeated runs; ratios are against the batch.
The answers are compared too: the largest radius difference to the batch is in the note.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np
from scipy.optimize import minimize_scalar

import ccm_opt

G0 = ccm_opt.G0


def cases(n: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    """Random cases in the thesis's ranges: V 20-100 m/s, dd 150-1000 m, obstacle 10-100 m,
    a_max 2-8 g (some infeasible, as in Tables 5 and 7)."""
    rng = np.random.default_rng(seed)
    return (
        rng.uniform(20, 100, n),
        rng.uniform(150, 1000, n),
        rng.uniform(10, 100, n),
        rng.uniform(2, 8, n) * G0,
    )


def leads(n: int, seed: int = 1) -> np.ndarray:
    """A vehicle's effective delay for each case: 0.02-0.2 s."""
    return np.random.default_rng(seed).uniform(0.02, 0.2, n)


def scipy_radius(v: float, dd: float, ro: float, am: float) -> float:
    """The thesis radius the plain way: bounds by hand, then a bounded scalar search."""
    k = v * v / am
    lo, hi = max(ro, k), min(dd, -k + math.sqrt(k * k + dd * dd))
    if lo > hi:
        return math.nan

    def cost(r: float) -> float:
        r2 = (dd * dd - r * r) / (2 * r)
        return (v * v / r) ** 2 + (v * v / r2) ** 2

    return minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-8}).x


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def run(quick: bool = False) -> list[dict]:
    """Time the three ways, and the two with a lead, on 10,000 cases (1,000 with ``quick``)."""
    n = 1_000 if quick else 10_000
    v, dd, ro, am = cases(n)
    ccm_opt.optimize_radius_batch(v, dd, ro, am)  # build and cache the solvers once
    t0 = time.perf_counter()
    ccm_opt.optimize_radius_batch(v[:1], dd[:1], ro[:1], am[:1])
    build = time.perf_counter() - t0

    lead = leads(n)
    batch = ccm_opt.optimize_radius_batch(v, dd, ro, am)
    lagged = ccm_opt.optimize_radius_batch(v, dd, ro, am, lead=lead)
    # the batches with and without a lead alternate, so that a slow spell of the machine
    # weighs on both alike; each rate is the median of its seven runs
    runs = [
        (
            _median_time(lambda: ccm_opt.optimize_radius_batch(v, dd, ro, am), 1),
            _median_time(lambda: ccm_opt.optimize_radius_batch(v, dd, ro, am, lead=lead), 1),
        )
        for _ in range(7)
    ]
    t_batch = statistics.median(r[0] for r in runs)
    t_lagged = statistics.median(r[1] for r in runs)

    singles = np.empty(n)

    def loop_single():
        for i in range(n):
            singles[i] = ccm_opt.optimize_radius(v[i], dd[i], ro[i], am[i]).r_sphere

    t_single = _median_time(loop_single, 1)

    scipy_r = np.empty(n)

    def loop_scipy():
        for i in range(n):
            scipy_r[i] = scipy_radius(v[i], dd[i], ro[i], am[i])

    t_scipy = _median_time(loop_scipy, 3)

    m = n // 10
    vehicle_r = np.empty(m)

    def loop_vehicle():
        for i in range(m):
            vehicle_r[i] = ccm_opt.optimize_radius_for_vehicle(v[i], dd[i], ro[i], am[i],
                                                               lead[i]).r_sphere  # fmt: skip

    t_vehicle = _median_time(loop_vehicle, 1)
    lag_r = lagged["r_sphere"].to_numpy()
    d_vehicle = float(np.nanmax(np.abs(vehicle_r - lag_r[:m]) / lag_r[:m]))
    same_lag = bool(np.array_equal(np.isnan(lag_r[:m]), np.isnan(vehicle_r)))
    lag_rate = n / t_lagged

    ref = batch["r_sphere"].to_numpy()
    d_single = float(np.nanmax(np.abs(singles - ref)))
    d_scipy = float(np.nanmax(np.abs(scipy_r - ref)))
    same_feasible = bool(np.array_equal(np.isnan(ref), np.isnan(scipy_r)))
    rate = n / t_batch
    return [
        {
            "benchmark": "radius",
            "method": "optimize_radius_batch",
            "cases": n,
            "seconds": t_batch,
            "rate": rate,
            "ratio": 1.0,
            "note": f"{int(batch['feasible'].sum())} feasible; one-off solver build "
            f"excluded (a new size costs {build:.2f} s)",
        },
        {
            "benchmark": "radius",
            "method": "loop of optimize_radius",
            "cases": n,
            "seconds": t_single,
            "rate": n / t_single,
            "ratio": rate / (n / t_single),
            "note": f"max |r - batch| = {d_single:.1e} m",
        },
        {
            "benchmark": "radius",
            "method": "loop of scipy minimize_scalar",
            "cases": n,
            "seconds": t_scipy,
            "rate": n / t_scipy,
            "ratio": rate / (n / t_scipy),
            "note": f"max |r - batch| = {d_scipy:.1e} m; same infeasible set: {same_feasible}",
        },
        {
            "benchmark": "radius",
            "method": "optimize_radius_batch(lead=0.02-0.2 s)",
            "cases": n,
            "seconds": t_lagged,
            "rate": lag_rate,
            "ratio": 1.0,
            "note": f"{int(lagged['feasible'].sum())} feasible; "
            f"{t_lagged / t_batch:.2f}x the time of the batch without a lead",
        },
        {
            "benchmark": "radius",
            "method": "loop of optimize_radius_for_vehicle",
            "cases": m,
            "seconds": t_vehicle,
            "rate": m / t_vehicle,
            "ratio": lag_rate / (m / t_vehicle),
            "note": f"max |r - lagged batch| / r = {d_vehicle:.1e}; "
            f"same infeasible set: {same_lag}",
        },
    ]
