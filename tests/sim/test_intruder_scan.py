"""The intruder planner's candidate scan, evaluated for every radius at once: the same plans.

The scan of :func:`~ccm_opt.sim.guidance.intruder.plan_intruder` evaluates its candidate
maneuvers (planning radius, side) together, each with its own fixed-point iteration. It must
make the plans the candidate-by-candidate scan made, to the last bit: the fixture
``tests/data/intruder_plans.json.gz`` holds every field of the plans of 150 encounters (and of
a few flights) as the candidate-by-candidate planner made them, floats as their hexadecimal
strings, recorded on the machine that wrote the batched scan. Where the last bits of a float
could differ between machines (another C library's ``sin``), that comparison is skipped,
never loosened: ``test_the_plans_are_the_recorded_ones`` runs only where the recorded
platform's libm gives the recorded sines.

Regenerate (only from the candidate-by-candidate planner) with
``python tests/sim/test_intruder_scan.py``.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import math
import pathlib
import sys

import numpy as np
import pytest

from ccm_opt import Obstacle, Scenario, Vehicle
from ccm_opt.sim.guidance.intruder import IntruderGuidance, plan_intruder
from ccm_opt.sim.obstacles import Track
from ccm_opt.sim.replay import simulate
from ccm_opt.studies.encounters import intruder_scenario

FIXTURE = pathlib.Path(__file__).parents[1] / "data" / "intruder_plans.json.gz"
PROBE = [0.1 * k for k in range(1, 200)]  # angles whose sines identify the C library


def _at_detection(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, float]:
    """The straight flight's state where the range to the moving centre falls to dd (the
    first root of ``|r0 - w t|**2 = dd**2``), or the start if it is already within dd."""
    p0, v = np.asarray(scenario.start, float), np.asarray(scenario.velocity, float)
    r0 = scenario.obstacle.position(0.0) - p0
    w = v - scenario.obstacle.velocity(0.0)
    a, b = float(w @ w), -2.0 * float(r0 @ w)
    c = float(r0 @ r0) - scenario.detection_distance**2
    disc = b * b - 4 * a * c
    t = 0.0 if c <= 0 or disc < 0 else max((-b - math.sqrt(disc)) / (2 * a), 0.0)
    return p0 + v * t, v, t


def encounters() -> list[tuple[str, Scenario, str]]:
    """The encounters of the fixture: (label, scenario, maneuver)."""
    rng = np.random.default_rng(2026)
    out = []
    for k in range(90):  # as the benchmark's family draws them
        s = intruder_scenario(
            rng.uniform(0.3, 2.8),
            rng.uniform(5.0, 60.0),
            speed=rng.uniform(60.0, 120.0),
            miss=rng.uniform(0.0, 100.0),
        )
        out.append(("family", s, "sharp" if k % 6 == 5 else "curvature"))
    for k in range(20):  # short detection: encounters that cannot be won (_sufficient_dd)
        s = intruder_scenario(
            rng.uniform(0.0, math.pi),
            rng.uniform(20.0, 90.0),
            speed=rng.uniform(60.0, 120.0),
            detection_distance=rng.uniform(200.0, 320.0),
            miss=rng.uniform(0.0, 60.0),
            a_max=rng.uniform(2.0, 5.0) * 9.80665,
        )
        out.append(("short", s, "sharp" if k % 4 == 3 else "curvature"))
    for k in range(16):  # intruders faster than the vehicle (the iteration need not converge)
        v = rng.uniform(50.0, 90.0)
        s = intruder_scenario(
            rng.uniform(0.0, math.pi),
            v * rng.uniform(1.05, 2.5),
            speed=v,
            miss=rng.uniform(0.0, 120.0),
        )
        out.append(("fast", s, "sharp" if k % 4 == 1 else "curvature"))
    for k in range(4):  # at rest
        s = intruder_scenario(0.0, 0.0, speed=rng.uniform(50.0, 110.0), miss=30.0 * k)
        out.append(("rest", s, "sharp" if k == 3 else "curvature"))
    for k in range(20):  # off the maneuver's plane (p != 0), slow and near (geometries None)
        v = rng.uniform(30.0, 80.0)
        u = v * np.array([rng.uniform(-0.9, 0.9), rng.uniform(-0.5, 0.5), rng.uniform(-0.2, 0.2)])
        dd = rng.uniform(120.0, 400.0)
        rs = dd * rng.uniform(0.2, 0.6)
        lateral, vertical = rng.uniform(-0.5, 0.5) * rs, rng.uniform(-0.4, 0.4) * rs
        center = [dd * rng.uniform(0.6, 1.6), lateral, vertical]
        s = Scenario(
            start=[0.0, 0.0, 0.0],
            velocity=[v, 0.0, 0.0],
            obstacle=Obstacle(center, 0.2 * rs, velocity=u.tolist()),
            r_sphere=rs,
            detection_distance=dd,
            vehicle=Vehicle(a_max=rng.uniform(3.0, 12.0) * 9.80665),
        )
        out.append(("3d", s, "sharp" if k % 5 == 2 else "curvature"))
    return out


def flights() -> list[tuple[Scenario, dict]]:
    """A few flights of the law (the distance rule, the sharp turn, a track's re-plan)."""
    rng = np.random.default_rng(7)
    out = []
    for k in range(6):
        s = intruder_scenario(
            rng.uniform(0.5, 2.5),
            rng.uniform(10.0, 50.0),
            speed=rng.uniform(60.0, 100.0),
            miss=rng.uniform(0.0, 80.0),
        )
        out.append(
            (
                s,
                dict(
                    transition="distance" if k % 2 else "heading",
                    maneuver=("curvature", "sharp")[k % 3 == 2],
                ),
            )
        )
    # head-on, turning towards the avoiding side mid-maneuver: re-planned from there
    c0 = np.array([1200.0, 20.0, 0.0])
    p1 = c0 + np.array([-20.0, 0.0, 0.0]) * 14.0
    p2 = p1 + np.array([-12.0, -16.0, 0.0]) * 60
    track = Track((0.0, 14.0, 74.0), (tuple(c0), tuple(p1), tuple(p2)))
    s = Scenario([0, 0, 0], [40, 0, 0], Obstacle(None, 10.0, motion=track), 100.0, 500.0)
    out.append((s.replace(vehicle=Vehicle(a_max=3 * 9.80665)), {}))
    return out


def _bits(value):
    """A plan's value as JSON, every float as its hexadecimal string (the bits)."""
    if isinstance(value, bool | str) or value is None:
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        return float(value).hex()
    if isinstance(value, np.ndarray):
        return [_bits(x) for x in value.tolist()]
    if dataclasses.is_dataclass(value):
        return {f.name: _bits(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, list | tuple):
        return [_bits(x) for x in value]
    raise TypeError(type(value))


def _plans() -> list:
    got = []
    for _, s, maneuver in encounters():
        pos, vel, t = _at_detection(s)
        got.append(_bits(plan_intruder(s, pos, vel, maneuver, t)))
    return got


def _flown() -> list:
    got = []
    for s, kw in flights():
        traj = simulate(s, guidance=IntruderGuidance(s, **kw), dt=0.1)
        got.append(
            dict(
                plan=_bits(traj.plan),
                status=traj.status,
                events=[[e.name, float(e.time).hex()] for e in traj.events],
                last=_bits(np.asarray(traj.position[-1])),
            )
        )
    return got


def _probe() -> list:
    return [math.sin(x).hex() for x in PROBE]


def record() -> None:  # pragma: no cover - run by hand from the candidate-by-candidate planner
    data = dict(probe=_probe(), plans=_plans(), flights=_flown())
    FIXTURE.parent.mkdir(exist_ok=True)
    with gzip.open(FIXTURE, "wt") as fh:
        json.dump(data, fh, separators=(",", ":"))


@pytest.fixture(scope="module")
def recorded():
    with gzip.open(FIXTURE, "rt") as fh:
        return json.load(fh)


if __name__ == "__main__":  # pragma: no cover
    record()
    sys.exit(0)


def _same_libm(recorded) -> bool:
    return recorded["probe"] == _probe()


def test_the_plans_are_the_recorded_ones(recorded):
    if not _same_libm(recorded):
        pytest.skip("another C library's sine: the recorded bits are this platform's")
    got = _plans()
    labels = [label for label, _, _ in encounters()]
    assert len(got) == len(recorded["plans"]) == len(labels)
    bad = [
        (k, labels[k])
        for k, (a, b) in enumerate(zip(got, recorded["plans"], strict=True))
        if a != b
    ]
    assert bad == []


def test_the_flights_are_the_recorded_ones(recorded):
    if not _same_libm(recorded):
        pytest.skip("another C library's sine: the recorded bits are this platform's")
    assert _flown() == recorded["flights"]
