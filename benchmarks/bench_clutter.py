"""Clutter: replays of a 20-obstacle random field against single-obstacle replays.

* The field: :func:`ccm_opt.studies.fields.random_field` at 20 obstacles per 1.2 km^2 (the
  default 2000 m x 600 m corridor, V = 30 m/s, dd = 150 m, r_sphere = 50 m, 5 g), a fixed
  seed whose count is exactly 20, flown by :func:`ccm_opt.simulate` (the clutter law:
  threat selection, enclosing spheres, re-planning, returns to the line).
* The baselines: the field's first obstacle alone (the single-obstacle law, over the field's
  own ``t_final`` so that both replays fly the same length of corridor; and the clutter law
  on that one obstacle), and Table 1's scenario 1.
* The same replays with a ``Sensor(range=150, field_of_view=120, rate=10)``.

Medians of repeated replays after the first (which builds the integrators). The ratio is a
row's time over the first-obstacle-alone replay with the same sensor; the field rows' note
gives the cost of each obstacle beyond the first as a fraction of that single replay,
``(t_20 - t_1) / (19 t_1)``.
"""

from __future__ import annotations

import statistics
import time

from ccm_opt import Sensor, simulate
from ccm_opt.sim.guidance.clutter_law import ClutterGuidance
from ccm_opt.sim.replay import default_t_final
from ccm_opt.studies.fields import random_field
from ccm_opt.studies.thesis import scenario as thesis_scenario

N_OBSTACLES = 20
DENSITY = N_OBSTACLES / 1.2  # per km^2 of the 2000 m x 600 m corridor
SEED = 38  # a seed whose Poisson count at this density is exactly 20


def _median(fn, repeats: int) -> tuple[float, object]:
    result = fn()  # build once
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def run(quick: bool = False) -> list[dict]:
    """Replays per second of a 20-obstacle field against one obstacle, perfect sensor and a
    150 m sensor."""
    repeats = 3 if quick else 15
    field = random_field(DENSITY, seed=SEED)
    if field.obstacle_count != N_OBSTACLES:
        raise RuntimeError(f"the benchmark field has {field.obstacle_count} obstacles, not 20")
    t_final = default_t_final(field)
    first = field.replace(obstacles=[field.obstacles[0]], name="first obstacle alone")
    thesis = thesis_scenario(1)
    rows = []
    sensors = {"perfect sensor": None, "sensor 150 m, 120 deg, 10 Hz": Sensor(150.0, 120.0, 10.0)}
    for label, sensor in sensors.items():
        runs = {
            "field": lambda s=sensor: simulate(field, sensor=s),
            "alone": lambda s=sensor: simulate(first, t_final=t_final, sensor=s),
            "alone, clutter law": lambda s=sensor: simulate(
                first, t_final=t_final, sensor=s, guidance=ClutterGuidance(first)
            ),
            "thesis": lambda s=sensor: simulate(thesis, sensor=s),
        }
        timed = {key: _median(fn, repeats) for key, fn in runs.items()}
        t_one = timed["alone"][0]
        t_field, traj = timed["field"]
        extra = (t_field - t_one) / ((N_OBSTACLES - 1) * t_one)
        maneuvers = sum(m.kind != "return" for m in traj.maneuvers)
        notes = {
            "field": f"status {traj.status}, {maneuvers} maneuvers, {traj.integrator_calls} "
            f"integrator calls; each extra obstacle costs {extra:.3f} of a single replay",
            "alone": f"the single-obstacle law, t_final {t_final:.4g} s (the field's); "
            f"{timed['alone'][1].integrator_calls} calls",
            "alone, clutter law": f"{timed['alone, clutter law'][1].integrator_calls} calls",
            "thesis": f"Table 1 scenario 1, default t_final; "
            f"{timed['thesis'][1].integrator_calls} calls",
        }
        names = {
            "field": f"simulate, {N_OBSTACLES}-obstacle static field (seed {SEED})",
            "alone": "simulate, its first obstacle alone",
            "alone, clutter law": "simulate, its first obstacle alone, clutter law",
            "thesis": "simulate, thesis scenario 1",
        }
        for key, (seconds, _) in timed.items():
            rows.append(
                {
                    "benchmark": "clutter",
                    "method": f"{names[key]} ({label})",
                    "cases": N_OBSTACLES if key == "field" else 1,
                    "seconds": seconds,
                    "rate": 1.0 / seconds,
                    "ratio": seconds / t_one,
                    "note": notes[key],
                }
            )
    return rows
