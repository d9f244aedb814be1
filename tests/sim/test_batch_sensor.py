"""Rated sensors on the lockstep batch engine, against the single-case replay.

A :class:`~ccm_opt.sim.sensors.Sensor` is asked in cruise at its updates ``k / rate`` (or,
continuous, at every output sample and placed by bisection) by both engines through the same
functions (:mod:`~ccm_opt.sim.replay.sensing`), its noise drawn from the case's own
generator in the same order: the same updates see the obstacle, so the flights are the same
to the integrators' tolerances. The comparison is the batch suite's (``test_batch``): the
single-case replay tightened is the arbiter, the default one is held to it by the triangle
inequality.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pandas as pd
import pytest
from test_batch import METRIC_TOL, POSITION_TOL, SWITCH_TOL, TIGHT, _encounter, _gaps

from ccm_opt.sim.dynamic_models import FirstOrderLag
from ccm_opt.sim.guidance import ReactiveGuidance
from ccm_opt.sim.obstacles import Obstacle
from ccm_opt.sim.replay import batch_scope, simulate, simulate_batch
from ccm_opt.sim.scenario import Scenario
from ccm_opt.sim.sensors import PerfectSensor, Sensor
from ccm_opt.studies.encounters import intruder_scenario
from ccm_opt.studies.thesis import scenario as thesis_scenario

# four ratings: all round at 10 Hz; noisy and narrow at 5 Hz; continuous (bisected); short,
# noisy and fast (late detections, inside the sphere or never)
RATINGS = {
    "10 Hz": Sensor(400.0, 360.0, 10.0),
    "noisy 5 Hz": Sensor(300.0, 60.0, 5.0, range_noise=5.0, bearing_noise=2.0, seed=3),
    "continuous": Sensor(350.0, 90.0, None),
    "short 20 Hz": Sensor(120.0, 120.0, 20.0, range_noise=2.0, bearing_noise=1.0, seed=5),
}


def _planar(rng) -> Scenario:
    """A static obstacle ahead of a planar cruise, off the path by less than its sphere."""
    speed = rng.uniform(20.0, 120.0)
    dd = rng.uniform(150.0, 600.0)
    rs = dd * rng.uniform(0.15, 0.8)
    heading = rng.uniform(-np.pi, np.pi)
    t = np.array([math.cos(heading), math.sin(heading), 0.0])
    side = np.array([-t[1], t[0], 0.0])
    miss = rs * rng.uniform(-0.9, 0.9)
    start = np.append(rng.uniform(-500.0, 500.0, 2), 0.0)
    center = start + (dd + rng.uniform(10.0, 300.0)) * t + miss * side
    return Scenario(tuple(start), tuple(speed * t), Obstacle(tuple(center)), rs, dd)


_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:e[-+]?\d+)?")


def _same_detail(a: str, b: str) -> bool:
    """The same text, and its numbers the same but for rounding: within 1e-6 (a distance of
    0 m is 3e-13 m on the other engine) plus a unit of their sixth printed digit (1e-5)."""
    if _NUMBER.split(a) != _NUMBER.split(b):
        return False
    x, y = (np.array(_NUMBER.findall(d), dtype=float) for d in (a, b))
    return bool(np.all(np.abs(x - y) <= 1e-6 + 1e-5 * np.abs(x)))


def _fly_both(cases, sensor, dt=0.05, guidance=None):
    """The batch's flights and the single-case replay's, default and tightened (the law of
    each built by ``guidance(scenario)`` when given)."""
    result = simulate_batch(cases, dt=dt, sensor=sensor, guidance=guidance, trajectories=True)
    assert (result.table["engine"] == "batch").all()

    def law(sc):
        return None if guidance is None else guidance(sc)

    single = [simulate(sc, dt=dt, sensor=sensor, guidance=law(sc)) for sc in cases]
    tight = [simulate(sc, dt=dt, sensor=sensor, guidance=law(sc), **TIGHT) for sc in cases]
    return result, single, tight


def _agree(cases, sensor, dt=0.05, guidance=None, flown=None) -> pd.DataFrame:
    """Both engines fly ``cases`` with ``sensor`` alike (module notes); the per-case gaps.
    ``flown``: the flights of :func:`_fly_both` already made."""
    result, single, tight = flown or _fly_both(cases, sensor, dt, guidance)
    rows = []
    for s, b, ref in zip(single, result.trajectories, tight, strict=True):
        assert b.status == s.status and _same_detail(b.detail, s.detail), (b.detail, s.detail)
        assert len(b.events) == len(s.events)
        to_single, own, to_tight = _gaps(s, b), _gaps(ref, s), _gaps(ref, b)
        for measure, tol in (
            ("switch", SWITCH_TOL),
            ("position", POSITION_TOL),
            ("metric", METRIC_TOL),
        ):
            assert to_tight[measure] <= tol, (measure, to_tight)
            assert to_single[measure] <= tol + own[measure], (measure, to_single, own)
        rows.append({"status": b.status, "events": len(b.events), **to_single})
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def family():
    """Sixty planar encounters, fifteen per rating, flown by both engines."""
    flown = {}
    for rating, sensor in RATINGS.items():
        rng = np.random.default_rng([2601, len(rating)])
        cases = [_planar(rng) for _ in range(15)]
        flown[rating] = cases, _fly_both(cases, sensor)
    return flown


@pytest.mark.parametrize("rating", list(RATINGS))
def test_rated_sensors_agree_with_the_single_case_replay(family, rating):
    cases, flown = family[rating]
    gaps = _agree(cases, RATINGS[rating], flown=flown)
    assert len(gaps) == 15


def test_the_ratings_detect_early_late_and_never(family):
    """The family is not all of one kind: the short sensor detects late or never."""
    statuses = set()
    for rating, (_, (result, _, _)) in family.items():
        table = result.table
        statuses |= set(table["status"])
        if rating == "short 20 Hz":
            assert (table["events"] == 0).any() and (table["events"] > 0).any()
    assert {"ok", "Sphere_Violated"} <= statuses


@pytest.mark.parametrize("rating", ["10 Hz", "noisy 5 Hz", "short 20 Hz"])
def test_a_detection_is_at_an_update_the_single_case_replays(family, rating):
    rate = RATINGS[rating].rate
    _, (result, single, _) = family[rating]
    for s, b in zip(single, result.trajectories, strict=True):
        if not b.events:
            assert not s.events
            continue
        k = b.events[0].time * rate  # the update k / rate, as an integer
        assert abs(k - round(k)) <= 1e-9 * max(1.0, k)
        assert round(k) == round(s.events[0].time * rate)


def test_a_detection_at_the_start_is_the_sensors_first_update():
    # the thesis's encounters begin 212 m from the obstacle: inside a 250 m range at t = 0
    gaps = _agree([thesis_scenario(k) for k in (1, 2, 3)], Sensor(250.0, 360.0, 10.0))
    assert (gaps["events"] > 0).all()
    flown = simulate_batch(
        [thesis_scenario(1)], sensor=Sensor(250.0, 360.0, 10.0), trajectories=True
    )
    assert flown.trajectories[0].events[0].time == 0.0


# 3D encounters, and vehicles that do not fly the command exactly
VEHICLES = {
    "3d, noisy": ("3d", Sensor(350.0, 90.0, 10.0, range_noise=3.0, seed=2), None),
    "3d, continuous": ("3d", Sensor(350.0, 90.0, None), None),
    "a lag, anticipated": (
        "horizontal",
        Sensor(350.0, 90.0, 10.0, range_noise=3.0, seed=2),
        lambda s: ReactiveGuidance(s, dynamics=FirstOrderLag(0.3), anticipate=True),
    ),
    "a stiff lag (RODAS4), continuous": (
        "horizontal",
        Sensor(350.0, 90.0, None),
        lambda s: ReactiveGuidance(s, dynamics=FirstOrderLag(1e-4)),
    ),
}


@pytest.mark.parametrize("name", list(VEHICLES))
def test_rated_sensors_agree_in_3d_and_on_lagging_vehicles(name):
    plane, sensor, guidance = VEHICLES[name]
    rng = np.random.default_rng([2606, len(name)])
    gaps = _agree([_encounter(rng, plane) for _ in range(4)], sensor, guidance=guidance)
    assert (gaps["events"] > 0).any()


def test_noise_is_drawn_per_case_from_its_seed():
    """The seed decides the detection: each seed's batch is its single-case replays."""
    sc = thesis_scenario(1)
    times = {}
    for seed in range(6):
        sensor = Sensor(200.0, 360.0, 10.0, range_noise=30.0, seed=seed)
        flown = simulate_batch([sc], sensor=sensor, trajectories=True).trajectories[0]
        single = simulate(sc, sensor=sensor)
        assert flown.events[0].time == pytest.approx(single.events[0].time, abs=1e-12)
        times[seed] = flown.events[0].time
    assert len(set(times.values())) > 1


def test_a_case_is_the_same_alone_or_in_a_batch():
    # each case draws from its own generator and takes its own steps: bit for bit
    rng = np.random.default_rng(2603)
    cases = [_planar(rng) for _ in range(20)]
    for sensor in (RATINGS["noisy 5 Hz"], RATINGS["continuous"]):
        together = simulate_batch(cases, dt=0.05, sensor=sensor, trajectories=True)
        for k in (3, 11):
            alone = simulate_batch(cases[k : k + 1], dt=0.05, sensor=sensor, trajectories=True)
            a, b = together.trajectories[k], alone.trajectories[0]
            np.testing.assert_array_equal(a.t, b.t)
            np.testing.assert_array_equal(a.position, b.position)
            assert [e.time for e in a.events] == [e.time for e in b.events]
            pd.testing.assert_series_equal(
                together.table.drop(columns="case").iloc[k],
                alone.table.drop(columns="case").iloc[0],
                check_names=False,
                check_exact=True,
            )


def test_intruders_with_a_rated_sensor_agree():
    rng = np.random.default_rng(2604)
    cases = [
        intruder_scenario(
            rng.uniform(0.3, 2.8),
            rng.uniform(5.0, 60.0),
            speed=rng.uniform(60.0, 120.0),
            miss=rng.uniform(0.0, 100.0),
        )
        for _ in range(6)
    ]
    sensor = Sensor(500.0, 120.0, 10.0, range_noise=3.0, bearing_noise=1.0, seed=4)
    gaps = _agree(cases, sensor, dt=0.1)
    assert (gaps["events"] > 0).any()


def _popping(sc, pop_up_time):
    o = sc.obstacle
    return dataclasses.replace(sc, obstacle=Obstacle(o.center, o.radius, pop_up_time=pop_up_time))


def test_a_pop_up_obstacle_with_a_rated_sensor_flies_on_the_batch_engine_alike():
    # the rated sensor is asked from t = 0 either way, its answer masked before the pop-up;
    # the cruise starts 212 m from the obstacle and closes on it, inside the 250 m range
    # (to 19 sigma of the noise): the detection is at the first update at or after the
    # pop-up, 1.0 and 2.0 s exactly on one
    sensor = Sensor(250.0, 360.0, 10.0, range_noise=2.0, seed=1)
    pops = (0.55, 1.0, 2.0, 4.0)
    cases = [_popping(thesis_scenario(1), t) for t in pops]
    gaps = _agree(cases, sensor)
    assert (gaps["events"] > 0).all()
    result = simulate_batch(cases, sensor=sensor, trajectories=True)
    detected = [flown.events[0].time for flown in result.trajectories]
    np.testing.assert_allclose(detected, [0.6, 1.0, 2.0, 4.0], rtol=0, atol=1e-12)


def test_the_scope_takes_rated_sensors_not_a_perfect_sensors_pop_up():
    sc = thesis_scenario(1)
    rated = Sensor(200.0, 90.0, 10.0)
    assert batch_scope(ReactiveGuidance(sc), sc, rated, None) == ""
    assert batch_scope(ReactiveGuidance(sc), _popping(sc, 1.0), rated, None) == ""
    why = batch_scope(ReactiveGuidance(sc), _popping(sc, 1.0), PerfectSensor(), None)
    assert why.startswith("a pop-up obstacle")


@pytest.mark.slow
@pytest.mark.parametrize("rating", list(RATINGS))
def test_many_rated_cases_agree(rating):
    rng = np.random.default_rng([2605, len(rating)])
    gaps = _agree([_planar(rng) for _ in range(100)], RATINGS[rating], dt=0.1)
    assert len(gaps) == 100
