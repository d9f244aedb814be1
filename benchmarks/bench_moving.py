"""Moving obstacles: replays of intruder encounters against the static replay, and the batched
encounter sizing against a loop of single solves.

* Replays: each encounter class at 25 m/s (:func:`ccm_opt.intruder_scenario`; head-on,
  crossing, oblique, overtaking) flown by :func:`ccm_opt.simulate` (the CCM against an
  intruder, with its planning-radius search at detection), against the same scenarios with
  the intruder at rest (the thesis's maneuver). Medians of repeated replays after the first
  (which builds the integrators); the ratio is the intruder's time over the static one.
* Sizing: :func:`ccm_opt.optimize_encounter_batch` on random encounters (V 40-90 m/s, dd
  300-900 m, U 0-30 m/s, any crossing angle, one side) against a loop of
  :func:`ccm_opt.optimize_encounter` on the same cases; the ratio is the loop's time over the
  batch's.
"""

from __future__ import annotations

import math
import statistics

import numpy as np

from benchmarks import median_seconds
from ccm_opt import G0, intruder_scenario, optimize_encounter, optimize_encounter_batch, simulate
from ccm_opt.studies.encounters import ENCOUNTER_CLASSES


def run(quick: bool = False) -> list[dict]:
    """Replays per second and sized cases per second, intruder against static and batch
    against loop."""
    repeats = 3 if quick else 15
    moving, still = [], []
    for name in ENCOUNTER_CLASSES:
        intruder = intruder_scenario(name, 25.0)
        at_rest = intruder_scenario(name, 0.0)
        simulate(intruder), simulate(at_rest)  # build once
        moving.append(median_seconds(lambda s=intruder: simulate(s), repeats))
        still.append(median_seconds(lambda s=at_rest: simulate(s), repeats))
    t_moving, t_still = statistics.median(moving), statistics.median(still)

    n = 16 if quick else 64
    rng = np.random.default_rng(13)
    cases = dict(
        speed=rng.uniform(40.0, 90.0, n),
        detection_distance=rng.uniform(300.0, 900.0, n),
        intruder_speed=rng.uniform(0.0, 30.0, n),
        crossing_angle=rng.uniform(-math.pi, math.pi, n),
    )
    common = dict(obstacle_radius=50.0, a_max=5 * G0, side=1.0, shortfall=False)

    def batch():
        return optimize_encounter_batch(**cases, **common)

    def loop():
        return [
            optimize_encounter(
                *(cases[k][i] for k in ("speed", "detection_distance")),
                common["obstacle_radius"],
                common["a_max"],
                cases["intruder_speed"][i],
                cases["crossing_angle"][i],
                side=1.0,
                shortfall=False,
            )
            for i in range(n)
        ]

    batch()  # build once
    sizes = 1 if quick else 3
    t_batch, t_loop = median_seconds(batch, sizes), median_seconds(loop, sizes)
    solved = int((batch()["feasible"]).sum())
    return [
        {
            "benchmark": "moving",
            "method": "simulate, intruder at 25 m/s (4 classes)",
            "cases": len(moving),
            "seconds": t_moving,
            "rate": 1 / t_moving,
            "ratio": t_moving / t_still,
            "note": "the CCM around the predicted passage point",
        },
        {
            "benchmark": "moving",
            "method": "simulate, the same encounters at rest",
            "cases": len(still),
            "seconds": t_still,
            "rate": 1 / t_still,
            "ratio": 1.0,
            "note": "the thesis's maneuver",
        },
        {
            "benchmark": "moving",
            "method": "optimize_encounter_batch",
            "cases": n,
            "seconds": t_batch,
            "rate": n / t_batch,
            "ratio": 1.0,
            "note": f"{solved} of {n} random encounters feasible",
        },
        {
            "benchmark": "moving",
            "method": "loop of optimize_encounter",
            "cases": n,
            "seconds": t_loop,
            "rate": n / t_loop,
            "ratio": t_loop / t_batch,
            "note": "one NLP per case",
        },
    ]
