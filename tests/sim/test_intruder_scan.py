"""The intruder planner's candidate scan, evaluated for every radius at once: the same plans.

The scan of :func:`~ccm_opt.sim.guidance.intruder.plan_intruder` evaluates its candidate
maneuvers (planning radius, side) together, each with its own fixed-point iteration. It must
make the plans the candidate-by-candidate scan made, to the last bit. Two kinds of evidence:

* on any machine, the candidates evaluated together against each evaluated alone (the same
  operations give the same bits, whatever they are), and a serial CasADi map against single
  calls;
* the fixture ``tests/data/intruder_plans.json.gz``: every field of the plans of 150
  encounters (and of 7 flights) as the candidate-by-candidate planner made them, floats as
  their hexadecimal strings. The last bits of a plan rest on the C library (``sin``, ``atan2``,
  ``pow``, ...), so the fixture is compared only where the C library gives the recorded bits
  at a probe of its functions (skipped elsewhere, never loosened).

The fixture was written by :func:`record` from the candidate-by-candidate planner (the commit
before the scan was batched); it is not to be rewritten from the code under test.
"""

from __future__ import annotations

import dataclasses
import functools
import gzip
import json
import math
import pathlib
import sys

import numpy as np
import pytest

from ccm_opt import Obstacle, Scenario, Vehicle
from ccm_opt._casadi import columns_call, scalar_call
from ccm_opt.models.cone import collision_cone
from ccm_opt.models.geometry import maneuver as three_arc_maneuver
from ccm_opt.models.geometry import sharp_maneuver
from ccm_opt.sim.guidance.intruder import (
    _PER_REGION,
    IntruderGuidance,
    _Encounter,
    _grid,
    _hermite_bounds,
    _hermite_lower,
    _linspace_rows,
    plan_intruder,
)
from ccm_opt.sim.obstacles import Track
from ccm_opt.sim.replay import simulate
from ccm_opt.studies.encounters import intruder_scenario

FIXTURE = pathlib.Path(__file__).parents[1] / "data" / "intruder_plans.json.gz"
PROBE = [0.37 * k + 0.01 for k in range(1, 200)]  # arguments that identify the C library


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


@functools.cache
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
    if isinstance(value, dict):
        return {k: _bits(v) for k, v in value.items()}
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
    """The C library's functions the planner's numbers go through, at a few arguments."""
    out = []
    for x in PROBE:
        y = 1.0 / x
        values = (
            math.sin(x),
            math.cos(x),
            math.atan2(y, x),
            math.asin(x / (1 + x)),
            math.acos(y / (1 + y)),
        )
        out.append([v.hex() for v in (*values, x**2, x**3, x**4, math.hypot(x, y))])
    return out


def record() -> None:  # pragma: no cover - run by hand from the candidate-by-candidate planner
    data = dict(probe=_probe(), plans=_plans(), flights=_flown())
    FIXTURE.parent.mkdir(exist_ok=True)
    with gzip.open(FIXTURE, "wt") as fh:
        json.dump(data, fh, separators=(",", ":"))


@pytest.fixture(scope="module")
def recorded():
    with gzip.open(FIXTURE, "rt") as fh:
        return json.load(fh)


def _encounter(label: str, k: int) -> _Encounter:
    """The planner's encounter at detection of the ``k``-th fixture encounter of a family."""
    s, maneuver = [(s, m) for lab, s, m in encounters() if lab == label][k]
    pos, vel, t = _at_detection(s)
    center, u = s.obstacle.position(t), s.obstacle.velocity(t)
    return _Encounter(s, pos, vel, center, u, maneuver)


@pytest.mark.parametrize(
    "label, k",
    [("family", 0), ("family", 5), ("short", 3), ("short", 7), ("fast", 1), ("3d", 4)],
)
def test_the_candidates_evaluated_together_are_each_candidate(label, k):
    """Bit for bit, on this machine: the same operations, whatever their numbers."""
    enc = _encounter(label, k)
    radii = _grid(enc).tolist()
    one_by_one = [enc.candidate(r, t) for t in (1.0, -1.0) for r in radii]
    together = enc.candidates(radii + radii, [1.0] * len(radii) + [-1.0] * len(radii))
    assert len(together) == len(one_by_one)
    assert [c is None for c in together] == [c is None for c in one_by_one]
    assert [_bits(c) for c in together] == [_bits(c) for c in one_by_one]
    within = enc.candidates(radii + radii, [1.0] * len(radii) + [-1.0] * len(radii), True)
    assert [_bits(c) for c in within] == [
        _bits(c if c and c["a_ok"] else None) for c in one_by_one
    ]


def test_the_fixture_covers_what_the_scan_must_reproduce():
    """Candidates without a geometry, iterations stopped by _FIXED_POINT_MAX, both maneuvers,
    encounters that cannot be won: the fixture's plans go through each."""
    kinds = {"none": 0, "capped": 0}
    for label, k in [("3d", j) for j in range(20)] + [("fast", j) for j in range(4)]:
        enc = _encounter(label, k)
        radii = _grid(enc).tolist()
        cands = enc.candidates(radii + radii, [1.0] * len(radii) + [-1.0] * len(radii))
        kinds["none"] += sum(c is None for c in cands)
        kinds["capped"] += float(np.linalg.norm(enc.u)) > enc.speed
    assert kinds["none"] > 0 and kinds["capped"] > 0
    with gzip.open(FIXTURE, "rt") as fh:
        plans = json.load(fh)["plans"]
    assert {p["maneuver"] for p in plans} == {"curvature", "sharp"}
    assert sum(p["needed"] and not p["feasible"] for p in plans) >= 20
    assert any(not p["needed"] for p in plans)


@pytest.mark.parametrize("fn", [three_arc_maneuver, sharp_maneuver, collision_cone])
@pytest.mark.parametrize("k", [1, 3, 40])
def test_a_serial_map_evaluates_each_column_as_a_single_call(fn, k):
    rng = np.random.default_rng(k)
    if fn is collision_cone:
        args = (rng.normal(size=(k, 3)) * 300, rng.normal(size=3) * 50, 150.0)
        rows = [(a, args[1], args[2]) for a in args[0]]
    else:
        dd = rng.uniform(300.0, 900.0, k)
        rs = dd * rng.uniform(0.1, 0.9, k)
        h = rs * rng.uniform(-0.9, 0.9, k)
        args = (75.0, dd, rs, h)
        rows = list(zip([75.0] * k, dd, rs, h, strict=True))
    names = fn.output_names
    got = columns_call(fn, k, names, *args)
    for j, row in enumerate(rows):
        one = scalar_call(fn, *row)
        for name in names:
            assert np.asarray(got[name][j]).tobytes() == np.asarray(one[name]).tobytes(), name


def test_rows_of_linspace_take_each_rows_own_branch():
    """A zero-width region among others: numpy's call on arrays would divide every row
    first; each row here is numpy's call on that row alone."""
    start = np.array([0.0, 1.5, 2.0, 1e-310])
    stop = np.array([0.7, 1.5, 2.0 + 3e-16, 3e-310])
    rows = _linspace_rows(start, stop)
    for a, b, row in zip(start, stop, rows, strict=True):
        assert row.tobytes() == np.linspace(a, b, _PER_REGION + 1).tobytes()


def test_hermite_bounds_of_rows_are_the_bounds_of_each_row():
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.0, 1.0, (4, 30)), axis=1)
    f, fd, snap = rng.normal(size=(3, 4, 30))
    bounds = _hermite_bounds(t, f, fd, np.abs(snap[:, :-1]))
    for j in range(4):
        assert bounds[j].min() == _hermite_lower(t[j], f[j], fd[j], np.abs(snap[j, :-1]))


if __name__ == "__main__":  # pragma: no cover
    record()
    sys.exit(0)


def _same_libm(recorded) -> bool:
    return recorded["probe"] == _probe()


def test_the_plans_are_the_recorded_ones(recorded):
    if not _same_libm(recorded):
        pytest.skip("another C library: the recorded bits are those of the recording's")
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
        pytest.skip("another C library: the recorded bits are those of the recording's")
    assert _flown() == recorded["flights"]
