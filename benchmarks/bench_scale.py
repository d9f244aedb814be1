"""Scale benchmark: a million random encounters end to end, and the memory they take.

Random encounters of the direct-experimentation family (speeds 20-127 m/s, radii 50-265 m
at dd = 300 m, the obstacle on the path at the detection distance), drawn a chunk at a time
by a generator, flown and measured by :func:`~ccm_opt.sim.replay.simulate_batch` (an
iterator of cases is consumed a chunk at a time), the table written to Parquet. Run in a
fresh process, so that its peak resident memory (``ru_maxrss``) is this run's alone, with the
compiled steps already in the user's cache. ``--quick`` flies 10,000 encounters.
"""

from __future__ import annotations

import json
import subprocess
import sys

_CODE = """
import json, resource, sys, tempfile, time
from pathlib import Path
import numpy as np
from ccm_opt.sim.replay import simulate_batch
from ccm_opt.studies.experiment import case_scenario

n = int(sys.argv[1])
def encounters(left, seed=2025):
    rng = np.random.default_rng(seed)
    while left:
        k = min(left, 4096)
        for v, r in zip(rng.uniform(20.0, 127.0, k), rng.uniform(50.0, 265.0, k)):
            yield case_scenario(float(v), 300.0, float(r))
        left -= k

simulate_batch(encounters(8, seed=1), dt=0.05)  # the compiled steps loaded
start = time.perf_counter()
table = simulate_batch(encounters(n), dt=0.05).table
with tempfile.TemporaryDirectory() as folder:
    table.to_parquet(Path(folder) / "rows.parquet")
seconds = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
print(json.dumps(dict(seconds=seconds, peak_mib=peak, ok=int((table["status"] == "ok").sum()))))
"""


def run(quick: bool = False) -> list[dict]:
    """Cases per second and the peak memory of one end-to-end run in a fresh process."""
    n = 10_000 if quick else 1_000_000
    out = subprocess.run(
        [sys.executable, "-c", _CODE, str(n)], capture_output=True, text=True, check=True
    )
    got = json.loads(out.stdout.strip().splitlines()[-1])
    return [
        dict(
            benchmark="scale",
            method="batch",
            cases=n,
            seconds=got["seconds"],
            rate=n / got["seconds"],
            ratio=1.0,
            note=f"end to end (draw, fly, measure, Parquet); peak {got['peak_mib']:.0f} MiB; "
            f"{got['ok']:,} ok",
        )
    ]
