"""Speed benchmarks of ccm_opt against the baselines a user would otherwise write.

Each ``bench_*.py`` module defines ``run(quick=False) -> list[dict]``; every dict is one row
with the keys ``benchmark``, ``method``, ``cases``, ``seconds`` (median wall time of the whole
batch), ``rate`` (cases per second), ``ratio`` (how many times faster ccm_opt is than this row,
measured in the same run: 1 on ccm_opt's own rows) and ``note``. ``python -m benchmarks``
runs them all and prints one table.
"""

import statistics
import time


def median_seconds(fn, repeats: int) -> float:
    """The median wall time of ``repeats`` calls of ``fn()`` [s]."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)
