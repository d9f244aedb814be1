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

What a new user meets first, on 10,000 random cases of V 20-70 m/s, dd 200-1000 m, an
obstacle of 50 m and 5 g (every case feasible): the first ``optimize_radius_batch`` in a fresh
Python process (a subprocess per repeat, every solver and function build included, the import
of ccm_opt timed apart), the warm batch in this process, and the scipy loop on the same cases,
all measured in the same run; ratios are against that scipy loop, and each note gives the
spread (lowest to highest) of the repeats. The solvers are built in the process, in a few
milliseconds (a mapped block function, see ``ccm_opt.optimize.radius``); these rows run with an
empty cache directory, so nothing compiled is loaded.

Compiled: the same 10,000 cases with the functions compiled by
``ccm_opt.optimize.radius.compile_radius_nlps`` into a temporary cache directory (the compile is
timed once), the warm batch with and without them in this process, and the first call of a fresh
process whose cache is warm; ratios are against the uncompiled warm batch of the same run.
"""

from __future__ import annotations

import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

import ccm_opt
from benchmarks import median_seconds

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


FIRST_CALL_RANGES = {"speed": (20.0, 70.0), "detection_distance": (200.0, 1000.0)}
"""The cases of the first-call rows: uniform in these ranges, obstacle 50 m, a_max 5 g."""

_FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
import ccm_opt
t1 = time.perf_counter()
rng = np.random.default_rng({seed})
v, dd = rng.uniform({v0}, {v1}, {n}), rng.uniform({d0}, {d1}, {n})
t2 = time.perf_counter()
df = ccm_opt.optimize_radius_batch(v, dd, 50.0, 5 * ccm_opt.G0)
t3 = time.perf_counter()
print(json.dumps({{"import": t1 - t0, "call": t3 - t2, "feasible": int(df["feasible"].sum())}}))
"""


def first_call_cases(n: int, seed: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """The first-call rows' cases (the same draws as the fresh process makes)."""
    rng = np.random.default_rng(seed)
    (v0, v1), (d0, d1) = FIRST_CALL_RANGES.values()
    return rng.uniform(v0, v1, n), rng.uniform(d0, d1, n)


def fresh_first_call(n: int, seed: int = 2, cache: str | None = None) -> dict:
    """Time the first ``optimize_radius_batch`` of ``n`` cases in a new Python process.

    ``cache`` is its cache directory of compiled functions (default: the one this process
    uses). Returns the seconds of ``import ccm_opt`` and of the call (every build included),
    and the number of feasible cases.
    """
    (v0, v1), (d0, d1) = FIRST_CALL_RANGES.values()
    code = "import json\n" + _FIRST_CALL.format(seed=seed, n=n, v0=v0, v1=v1, d0=d0, d1=d1)
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    if cache is not None:
        env["CCM_OPT_CACHE_DIR"] = cache
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=root, env=env
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _spread(times: list[float], n: int) -> str:
    """The median rate and the lowest to highest rate of repeated timings of ``n`` cases."""
    return f"{n / max(times):,.0f}-{n / min(times):,.0f} cases/s over {len(times)} runs"


def _timed_row(
    benchmark: str, method: str, times: list[float], n: int, base: float, note: str
) -> dict:
    """A row of ``n`` cases timed ``times`` [s]: the median rate, its ratio to ``base``
    [cases/s] and the spread of the rates before the note."""
    sec = statistics.median(times)
    return {
        "benchmark": benchmark,
        "method": method,
        "cases": n,
        "seconds": sec,
        "rate": n / sec,
        "ratio": n / sec / base,
        "note": f"{_spread(times, n)}; {note}",
    }


def first_call_rows(quick: bool = False) -> list[dict]:
    """The first call in a fresh process and the warm batch, against the scipy loop."""
    n, repeats = 10_000, (2 if quick else 7)
    v, dd = first_call_cases(n)
    am = 5 * G0
    fresh = [fresh_first_call(n) for _ in range(repeats)]
    t_first = [f["call"] for f in fresh]
    t_import = statistics.median(f["import"] for f in fresh)

    ccm_opt.optimize_radius_batch(v, dd, 50.0, am)  # this process's first call
    t_warm = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        batch = ccm_opt.optimize_radius_batch(v, dd, 50.0, am)
        t_warm.append(time.perf_counter() - t0)

    scipy_r = np.empty(n)
    t_scipy = []
    for _ in range(max(2, repeats // 2)):
        t0 = time.perf_counter()
        for i in range(n):
            scipy_r[i] = scipy_radius(v[i], dd[i], 50.0, am)
        t_scipy.append(time.perf_counter() - t0)
    ref = batch["r_sphere"].to_numpy()
    d_scipy = float(np.nanmax(np.abs(scipy_r - ref)))
    scipy_rate = n / statistics.median(t_scipy)

    def row(method: str, times: list[float], note: str) -> dict:
        return _timed_row("radius first call", method, times, n, scipy_rate, note)

    return [
        row(
            "optimize_radius_batch, first call in a fresh process",
            t_first,
            f"every build included; import ccm_opt {t_import:.2f} s besides (median); "
            f"{fresh[0]['feasible']} feasible; ratio against the scipy loop",
        ),
        row("optimize_radius_batch, warm", t_warm, "ratio against the scipy loop"),
        row(
            "loop of scipy minimize_scalar (same cases)",
            t_scipy,
            f"max |r - batch| = {d_scipy:.1e} m",
        ),
    ]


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


def _warm_times(v, dd, repeats: int) -> list[float]:
    ccm_opt.optimize_radius_batch(v, dd, 50.0, 5 * G0)  # builds (or loads) the solvers
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ccm_opt.optimize_radius_batch(v, dd, 50.0, 5 * G0)
        times.append(time.perf_counter() - t0)
    return times


def compiled_rows(quick: bool = False) -> list[dict]:
    """The warm batch with and without compiled functions, and the first call of a fresh
    process whose cache is warm, on the first-call rows' 10,000 cases."""
    from ccm_opt.optimize import radius

    n, repeats = 10_000, (3 if quick else 9)
    v, dd = first_call_cases(n)
    before = os.environ.get("CCM_OPT_CACHE_DIR")
    with tempfile.TemporaryDirectory() as cold, tempfile.TemporaryDirectory() as warm:
        try:
            os.environ["CCM_OPT_CACHE_DIR"] = cold
            radius._solver.cache_clear()
            t_plain = _warm_times(v, dd, repeats)
            os.environ["CCM_OPT_CACHE_DIR"] = warm
            t0 = time.perf_counter()
            built = radius.compile_radius_nlps(["thesis"], batch_sizes=[n])
            t_compile = time.perf_counter() - t0
            t_compiled = _warm_times(v, dd, repeats)
            fresh = [fresh_first_call(n, cache=warm) for _ in range(repeats // 2 + 1)]
        finally:
            if before is None:
                os.environ.pop("CCM_OPT_CACHE_DIR", None)
            else:
                os.environ["CCM_OPT_CACHE_DIR"] = before
            radius._solver.cache_clear()
            radius._nlp_library.cache_clear()
            for obj in OBJECTIVE_NAMES:
                for fn in radius._hot_formulas(obj):
                    fn._compiled = None
    base = n / statistics.median(t_plain)

    def row(method: str, times: list[float], note: str) -> dict:
        return _timed_row("radius compiled", method, times, n, base, note)

    return [
        row("optimize_radius_batch, warm, uncompiled", t_plain, "the baseline of these rows"),
        row(
            "optimize_radius_batch, warm, compiled",
            t_compiled,
            f"{built} libraries compiled once in {t_compile:.1f} s (radius.compile_radius_nlps)",
        ),
        row(
            "optimize_radius_batch, first call in a fresh process, cache warm",
            [f["call"] for f in fresh],
            "the compiled libraries loaded from the cache",
        ),
    ]


OBJECTIVE_NAMES = ("thesis", "energy", "energy_time")


def run(quick: bool = False) -> list[dict]:
    """Time the three ways, and the two with a lead, on 10,000 cases (1,000 with ``quick``);
    then the first call in a fresh process and the warm batch against the scipy loop, and
    the batch with compiled functions against the batch without."""
    empty = tempfile.mkdtemp()  # no compiled functions unless the compiled rows make them
    before = os.environ.get("CCM_OPT_CACHE_DIR")
    os.environ["CCM_OPT_CACHE_DIR"] = empty
    try:
        rows = first_call_rows(quick) + _three_ways(quick)
    finally:
        if before is None:
            os.environ.pop("CCM_OPT_CACHE_DIR", None)
        else:
            os.environ["CCM_OPT_CACHE_DIR"] = before
        os.rmdir(empty)
    return rows + compiled_rows(quick)


def _three_ways(quick: bool) -> list[dict]:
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
            median_seconds(lambda: ccm_opt.optimize_radius_batch(v, dd, ro, am), 1),
            median_seconds(lambda: ccm_opt.optimize_radius_batch(v, dd, ro, am, lead=lead), 1),
        )
        for _ in range(7)
    ]
    t_batch = statistics.median(r[0] for r in runs)
    t_lagged = statistics.median(r[1] for r in runs)

    singles = np.empty(n)

    def loop_single():
        for i in range(n):
            singles[i] = ccm_opt.optimize_radius(v[i], dd[i], ro[i], am[i]).r_sphere

    t_single = median_seconds(loop_single, 1)

    scipy_r = np.empty(n)

    def loop_scipy():
        for i in range(n):
            scipy_r[i] = scipy_radius(v[i], dd[i], ro[i], am[i])

    t_scipy = median_seconds(loop_scipy, 3)

    m = n // 10
    vehicle_r = np.empty(m)

    def loop_vehicle():
        for i in range(m):
            vehicle_r[i] = ccm_opt.optimize_radius_for_vehicle(
                v[i], dd[i], ro[i], am[i], lead[i]
            ).r_sphere

    t_vehicle = median_seconds(loop_vehicle, 1)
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
