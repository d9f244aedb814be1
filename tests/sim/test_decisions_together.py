"""The laws' decisions taken together: a case decides alike alone or among others.

The lockstep engine asks a class of law for the switches of all its cases that switch in one
iteration at once (``Guidance.switch_many``, ``sense_many``), and the planar law plans all
its detections in one call (``plans_about``). Each test holds a row's result to the same
call on that row alone, to the last bit (``pickle`` of the results: every float's bits and
every array's), and the geometry to closed forms.
"""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest

from ccm_opt.sim.guidance import ReactiveGuidance
from ccm_opt.sim.guidance.base import (
    GuidanceBase,
    Region,
    arc_centers_ned,
    arc_centers_rows,
    straight_law,
)
from ccm_opt.sim.guidance.intruder import IntruderGuidance
from ccm_opt.sim.guidance.planar import plan_about, plans_about
from ccm_opt.sim.obstacles import Obstacle
from ccm_opt.sim.replay.events import _hermite_root
from ccm_opt.sim.scenario import Scenario
from ccm_opt.studies.encounters import intruder_scenario


def _bits(value) -> bytes:
    return pickle.dumps(value)


def _rows(rng, n):
    """Detection states about spheres: on and off the path, in and out of the plane, the
    turn forced or not, the cone test overridden or not, both maneuvers and planes."""
    scenarios, pos, vel, kinds, times, centers, radii, turns, needed = ([] for _ in range(9))
    for k in range(n):
        plane = ("horizontal", "vertical", "3d")[k % 3]
        speed = rng.uniform(20.0, 150.0)
        v = np.array([speed, 0.0, 0.0])
        dd = rng.uniform(150.0, 600.0)
        rs = dd * rng.uniform(0.1, 0.9)
        lateral = 0.0 if k % 4 == 0 else rs * rng.uniform(-1.2, 1.2)
        lift = 0.0 if plane != "3d" else rs * rng.uniform(-1.1, 1.1)
        start = rng.uniform(-100.0, 100.0, 3)
        center = start + np.array([math.sqrt(max(dd**2 - lateral**2, 1.0)), lateral, lift])
        scenarios.append(
            Scenario(
                tuple(start),
                tuple(v),
                Obstacle(tuple(center)),
                rs,
                dd,
                plane=plane,
                turn=("left", "right", None)[k % 3] if plane == "horizontal" else None,
            )
        )
        pos.append(start)
        vel.append(v)
        kinds.append(("curvature", "sharp")[(k // 2) % 2])
        times.append(rng.uniform(0.0, 5.0))
        centers.append(center)
        radii.append(rs)
        turns.append((None, -1, 1)[k % 5 % 3])
        needed.append((None, None, True, False)[k % 7 % 4])
    return scenarios, pos, vel, kinds, times, centers, radii, turns, needed


def test_each_row_is_planned_as_alone():
    rows = _rows(np.random.default_rng(11), 60)
    scenarios, pos, vel, kinds, times, centers, radii, turns, needed = rows
    together = plans_about(*rows[:7], turns=turns, needed=needed)
    assert len(together) == 60
    assert {p.needed for p in together} == {True, False}
    assert {p.maneuver for p in together if p.needed} == {"curvature", "sharp"}
    for k, plan in enumerate(together):
        alone = plan_about(
            scenarios[k],
            pos[k],
            vel[k],
            kinds[k],
            times[k],
            centers[k],
            radii[k],
            turn=turns[k],
            needed=needed[k],
        )
        assert _bits(plan) == _bits(alone), k


def test_the_rows_are_the_thesis_geometry():
    """On the path in the plane (h = p = 0): Eq. 4.8's r2 = (dd^2 - r^2) / (2 r), the middle
    arc about the obstacle itself, and the turns V / radius."""
    rng = np.random.default_rng(12)
    n = 20
    dd = rng.uniform(200.0, 600.0, n)
    rs = dd * rng.uniform(0.1, 0.9, n)
    speed = rng.uniform(20.0, 120.0, n)
    scenarios = [
        Scenario((0.0, 0.0, 0.0), (v, 0.0, 0.0), Obstacle((d, 0.0, 0.0)), r, d)
        for v, d, r in zip(speed, dd, rs, strict=True)
    ]
    plans = plans_about(
        scenarios,
        np.zeros((n, 3)),
        np.column_stack([speed, np.zeros(n), np.zeros(n)]),
        ["curvature"] * n,
        [0.0] * n,
        np.column_stack([dd, np.zeros(n), np.zeros(n)]),
        rs,
    )
    for plan, v, d, r in zip(plans, speed, dd, rs, strict=True):
        assert plan.needed
        assert plan.r2 == pytest.approx((d * d - r * r) / (2 * r), rel=1e-12)
        np.testing.assert_allclose(plan.centers[1], [d, 0.0, 0.0], atol=1e-9)
        rates = [abs(law.turn_rate[2]) for law in plan.laws]
        np.testing.assert_allclose(rates, [v / plan.r2, v / r, v / plan.r2], rtol=1e-12)


def test_arc_centers_of_rows_are_each_rows_own():
    rng = np.random.default_rng(13)
    n = 25
    t = rng.normal(size=(n, 3))
    t /= np.linalg.norm(t, axis=1)[:, None]
    side = np.cross(t, rng.normal(size=(n, 3)))
    side /= np.linalg.norm(side, axis=1)[:, None]
    points = rng.uniform(-500.0, 500.0, (n, 3))
    dd = rng.uniform(200.0, 600.0, n)
    rs = dd * rng.uniform(0.1, 0.9, n)
    h = rs * rng.uniform(-0.9, 0.9, n)
    rows = arc_centers_rows(points, t, side, dd, rs, h)
    assert rows.shape == (n, 3, 3)
    for k in range(n):
        alone = arc_centers_ned(points[k], t[k], side[k], dd[k], rs[k], h[k])
        assert rows[k].tobytes() == alone.tobytes()
        # the middle centre is the obstacle's projection: sqrt(dd^2 - h^2) ahead, h against n
        ahead = math.sqrt(dd[k] ** 2 - h[k] ** 2)
        np.testing.assert_allclose(
            rows[k, 1], points[k] + ahead * t[k] - h[k] * side[k], atol=1e-8
        )
    assert arc_centers_rows(points[:0], t[:0], side[:0], [], [], []).shape == (0, 3, 3)


def _laws(rng, n):
    """Planar laws of every kind, each in cruise, at detection, or flying region 1-3."""
    laws, times, states = [], [], []
    for k in range(n):
        dd = rng.uniform(200.0, 500.0)
        rs = dd * rng.uniform(0.2, 0.8)
        speed = rng.uniform(30.0, 100.0)
        lateral = rs * rng.uniform(-0.7, 0.7)
        sc = Scenario(
            (0.0, 0.0, 0.0), (speed, 0.0, 0.0), Obstacle((dd + 50.0, lateral, 0.0)), rs, dd
        )
        law = ReactiveGuidance(
            sc,
            maneuver=("curvature", "sharp")[k % 2],
            transition=("heading", "distance")[k // 2 % 2],
            margin=(0.0, 5.0)[k // 4 % 2],
        )
        if k % 8 >= 6:  # a law that anticipates: its plan a lead ahead (the lead of a lag)
            law.lead = 0.05
        x = np.array([50.0, 0.0, 0.0, speed, 0.0, 0.0])
        region = k % 5
        if region:  # fly on from a detection
            law.switch(1.0, x)
            law.region = Region(min(region, 3)) if law.plan.needed else law.region
        laws.append(law)
        times.append(1.0 + 0.1 * region)
        states.append(x + rng.normal(scale=1e-3, size=6))
    return laws, times, states


def test_switches_together_are_each_laws_own():
    laws, times, states = _laws(np.random.default_rng(14), 40)
    assert len({int(law.region) for law in laws}) >= 3
    alone = [copy.deepcopy(law) for law in laws]
    together = ReactiveGuidance.switch_many(laws, times, [s.copy() for s in states])
    for k, (law, one) in enumerate(zip(laws, alone, strict=True)):
        event, state = one.switch(times[k], states[k].copy())
        assert _bits((event, state)) == _bits(together[k]), k
        assert _bits(law.plan) == _bits(one.plan) and law.region == one.region, k


def test_a_law_with_its_own_plan_plans_case_by_case():
    """The intruder law plans by its own search: together, each of its laws decides alone."""
    scenarios = [intruder_scenario(a, 30.0, speed=80.0, miss=10.0) for a in (0.5, 1.5, 2.5)]
    laws = [IntruderGuidance(s) for s in scenarios]
    alone = [copy.deepcopy(law) for law in laws]
    states = [law.initial_state() for law in laws]
    together = IntruderGuidance.switch_many(laws, [0.0] * 3, states)
    for k, one in enumerate(alone):
        assert _bits(one.switch(0.0, states[k])) == _bits(together[k])
        assert _bits(one.plan) == _bits(laws[k].plan)


class _Counting(GuidanceBase):
    """A law that never turns and counts which of its members decide."""

    calls: list

    def __init__(self) -> None:
        self.calls = []
        self.region, self.plan = Region.CRUISE, None

    def law(self):
        return straight_law(self.region, self.plan, 1.0)

    def switch(self, time, state):
        self.calls.append("switch")
        return ("switched", time), state


class _OwnSense(_Counting):
    def sense(self, time, state, seen):
        self.calls.append("sense")
        return ("sensed", time, tuple(seen)), state


def test_sensing_together_is_each_laws_own_sense():
    plain = [_Counting(), _Counting()]
    own = [_OwnSense(), _OwnSense()]
    x = [np.zeros(6), np.ones(6)]
    assert [e for e, _ in _Counting.sense_many(plain, [1.0, 2.0], x, [0])] == [
        ("switched", 1.0),
        ("switched", 2.0),
    ]
    assert [e for e, _ in _OwnSense.sense_many(own, [1.0, 2.0], x, [0])] == [
        ("sensed", 1.0, (0,)),
        ("sensed", 2.0, (0,)),
    ]
    assert [law.calls for law in plain + own] == [["switch"]] * 2 + [["sense"]] * 2


def test_a_switch_root_on_python_floats_is_the_root_on_numpy_scalars():
    """The engine locates its switches on Python floats (five times cheaper than on numpy's
    scalars): the same roots, inside the bracket, an exact root at the first guess kept
    (``g1 = -g0`` without slopes: the interpolant is 0 at 1/2)."""
    rng = np.random.default_rng(15)
    n = 200
    rows = np.column_stack(
        [
            -rng.uniform(1e-6, 10.0, n),
            rng.uniform(1e-6, 10.0, n),
            rng.normal(scale=20.0, size=n),
            rng.normal(scale=20.0, size=n),
            rng.uniform(1e-4, 0.5, n),
        ]
    )
    scalars = [_hermite_root(*row) for row in rows]  # numpy's float64 scalars
    floats = [_hermite_root(*row) for row in rows.tolist()]
    assert np.array(scalars).tobytes() == np.array(floats).tobytes()
    assert all(0.0 <= u <= 1.0 for u in floats)
    assert _hermite_root(-2.0, 2.0, 0.0, 0.0, 0.1) == 0.5
