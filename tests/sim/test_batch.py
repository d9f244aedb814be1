"""The lockstep batch engine against the single-case replay, family by family.

Each family is a seeded random batch flown by both engines: the same status and event names,
switch times within 1e-7 s, positions at every common output sample within 1e-6 m, every
metric within 1e-6 (relative, or absolute below 1). The kinetic energy lost is measured
relative to V**2 / 2 and the potential energy's peak as a height. Along an arc about the
obstacle the distance is flat: the time of the least distance may be any at which it is
least, and the separation (refined beside the closest sample) differs by the path's
interpolation error there. A sample only one engine has must
lie on a switch: a short region's grid is sized to end on its predicted switch, so which side
of its last sample the switch falls on is decided at the integrators' tolerance.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.geometry import G0
from ccm_opt.sim.dynamic_models import FirstOrderLag, SecondOrderLag
from ccm_opt.sim.guidance import ConeGuidance, ReactiveGuidance
from ccm_opt.sim.obstacles import ConstantVelocity, Obstacle, Track
from ccm_opt.sim.replay import batch_scope, simulate, simulate_batch
from ccm_opt.sim.replay.batch import COLUMNS
from ccm_opt.sim.scenario import Scenario
from ccm_opt.sim.sensors import PerfectSensor, Sensor
from ccm_opt.sim.trajectory import TrajectoryMetrics
from ccm_opt.sim.vehicles import Vehicle
from ccm_opt.studies.encounters import intruder_scenario
from ccm_opt.studies.experiment import case_scenario
from ccm_opt.studies.thesis import scenario as thesis_scenario

POSITION_TOL, SWITCH_TOL, METRIC_TOL = 1e-6, 1e-7, 1e-6


def _gaps(single, batch) -> dict:
    """How far the batch engine's flight is from the single-case replay's (asserting what
    must be equal on the way)."""
    assert batch.status == single.status, (single.detail, batch.detail)
    assert [e.name for e in batch.events] == [e.name for e in single.events]
    switch = max(
        (abs(a.time - b.time) for a, b in zip(single.events, batch.events, strict=True)), default=0
    )
    # the output samples away from the switches are common to both, in the same order; a
    # sample on a switch (its own, or a grid's that ends on it) is one engine's or both
    window = max(1e-6, 2 * switch)
    events = np.array([e.time for e in (*single.events, *batch.events)] or [np.inf])
    off_s = np.min(np.abs(single.t[:, None] - events), axis=1) > window
    off_b = np.min(np.abs(batch.t[:, None] - events), axis=1) > window
    assert np.array_equal(single.region[off_s], batch.region[off_b])
    # a region's grid starts at its switch: the grids differ by the switch times' gap, and
    # the batch's positions are carried to the single-case sample's instant along the
    # velocity (the error of that, a |dt|^2 / 2, is below 1e-12 m)
    shift = single.t[off_s] - batch.t[off_b]
    assert np.all(np.abs(shift) <= max(SWITCH_TOL, switch) + 1e-12)  # the grids' own rounding
    pos_s = single.position[off_s]
    pos_b = batch.position[off_b] + batch.velocity[off_b] * shift[:, None]
    position = float(np.max(np.abs(pos_s - pos_b))) if len(pos_s) else 0.0
    metric, worst_metric = 0.0, ""
    ms, mb = single.metrics(), batch.metrics()
    # on an arc about the obstacle the distance is flat: its time is any of the arc's, and
    # the batch's must be one at which the single-case flight is at its least distance too
    at = np.interp(mb.min_distance_time, single.t, single.obstacle_distance)
    assert abs(at - ms.min_distance) <= POSITION_TOL * max(1.0, ms.min_distance)
    # the separation refines the least distance on the two steps beside the closest sample,
    # which along that arc is any of its samples: the steps differ, and with them the cubic
    # Hermite path's departure from the arc, about chord**4 / (384 r**3) (a chord c of an arc
    # of radius r); both engines' values must lie within it of each other
    chord = np.linalg.norm(np.diff(single.position, axis=0), axis=1).max()
    hermite = 2 * chord**4 / (384 * single.scenario.r_sphere**3)
    assert abs(ms.separation - mb.separation) <= hermite + POSITION_TOL * max(1, ms.separation)
    for f in dataclasses.fields(TrajectoryMetrics):
        if f.name in ("min_distance_time", "separation"):
            continue
        a, b = np.ravel(getattr(ms, f.name)), np.ravel(getattr(mb, f.name))
        if a.dtype == bool:
            assert np.array_equal(a, b), f.name
            continue
        both_nan = np.isnan(a) & np.isnan(b)
        assert np.array_equal(np.isnan(a), np.isnan(b)), f.name
        # the kinetic energy lost is a difference of V**2 / 2 (0 to rounding for the point
        # mass): its scale is V**2 / 2, not its value
        # and the potential energy's peak is g times a height, compared as the height
        scale = {
            "kinetic_energy_lost": single.scenario.speed**2 / 2,
            "potential_energy_peak": G0,
        }.get(f.name, np.abs(a))
        with np.errstate(invalid="ignore"):
            gap = np.abs(a - b) / np.maximum(1.0, scale)
        worst = float(np.max(np.where(both_nan, 0.0, gap), initial=0.0))
        if worst > metric:
            metric, worst_metric = worst, f.name
    return {"switch": switch, "position": position, "metric": metric, "which": worst_metric}


TIGHT = {"reltol": 1e-13, "abstol": 1e-13}  # the arbiter: the single-case replay, tightened


def _agree(scenarios, dt=0.05, guidance=None, **kw) -> pd.DataFrame:
    """Fly ``scenarios`` by both engines; the per-case gaps, each within its tolerance.

    The single-case replay at its default tolerance is itself some 1e-7 m from the exact
    flight, and up to 1e-5 where a switch is ill-conditioned (CVODES places the end of a
    short region 1e-8 s off, or of an arc of 9 km radius 1e-6 s late). The same replay at
    ``TIGHT`` tolerances is the arbiter: the batch must be within each tolerance of it, and
    within each tolerance plus the default replay's own measured gap of the default replay
    (the triangle inequality, with no other allowance).
    """
    result = simulate_batch(scenarios, dt=dt, guidance=guidance, trajectories=True, **kw)
    assert (result.table["engine"] == "batch").all()
    rows = []
    for sc, flown in zip(scenarios, result.trajectories, strict=True):

        def law(sc=sc):
            return None if guidance is None else guidance(sc)

        single = simulate(sc, dt=dt, guidance=law(), **kw)
        tight = simulate(sc, dt=dt, guidance=law(), **kw, **TIGHT)
        to_single, own, to_tight = _gaps(single, flown), _gaps(tight, single), _gaps(tight, flown)
        rows.append(
            {
                **{f"{k}": v for k, v in to_single.items()},
                **{f"{k}_own": v for k, v in own.items()},
                **{f"{k}_tight": v for k, v in to_tight.items()},
            }
        )
    gaps = pd.DataFrame(rows)
    for measure, tol in (
        ("switch", SWITCH_TOL),
        ("position", POSITION_TOL),
        ("metric", METRIC_TOL),
    ):
        assert gaps[f"{measure}_tight"].max() <= tol, gaps.loc[gaps[f"{measure}_tight"].idxmax()]
        assert (gaps[measure] <= tol + gaps[f"{measure}_own"]).all(), measure
    return gaps


def _experiment(rng, n):
    """The direct-experimentation family: detection at the start, obstacle on the path."""
    v = rng.uniform(20.0, 200.0, n)
    dd = rng.uniform(100.0, 600.0, n)
    rs = dd * rng.uniform(0.1, 0.95, n)
    return [case_scenario(*c) for c in zip(v, dd, rs, strict=True)]


def _encounter(rng, plane: str):
    """A static obstacle ahead, off the path (and off the plane in 3D), found in cruise."""
    speed = rng.uniform(20.0, 120.0)
    dd = rng.uniform(150.0, 600.0)
    rs = dd * rng.uniform(0.15, 0.8)
    heading, elevation = rng.uniform(-np.pi, np.pi), 0.0
    if plane == "3d":
        elevation = rng.uniform(-0.5, 0.5)
    t = np.array(
        [
            math.cos(elevation) * math.cos(heading),
            math.cos(elevation) * math.sin(heading),
            -math.sin(elevation),
        ]
    )
    side = np.cross(t, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    up = np.cross(t, side)
    miss = rs * rng.uniform(0.0, 0.9)
    angle = rng.uniform(-np.pi, np.pi) if plane == "3d" else rng.choice([0.0, np.pi])
    offset = miss * (math.cos(angle) * side + math.sin(angle) * up)
    start = rng.uniform(-500.0, 500.0, 3) * [1, 1, 0.1]
    center = start + (dd + rng.uniform(10.0, 300.0)) * t + offset
    return Scenario(tuple(start), tuple(speed * t), Obstacle(tuple(center)), rs, dd, plane=plane)


def test_tables_1_to_3_agree():
    gaps = _agree([thesis_scenario(k) for k in (1, 2, 3)], dt=0.01)
    assert len(gaps) == 3


def test_the_experiment_family_agrees():
    _agree(_experiment(np.random.default_rng(25), 150), dt=0.1)


@pytest.mark.parametrize("maneuver", ["curvature", "sharp"])
@pytest.mark.parametrize("transition", ["heading", "distance"])
@pytest.mark.parametrize("plane", ["horizontal", "3d"])
def test_random_encounters_agree(maneuver, transition, plane):
    rng = np.random.default_rng([25, len(maneuver), len(transition), len(plane)])
    cases = [_encounter(rng, plane) for _ in range(25)]
    _agree(cases, maneuver=maneuver, transition=transition)


def test_intruders_agree():
    rng = np.random.default_rng(2501)
    cases = [
        intruder_scenario(
            rng.uniform(0.3, 2.8),
            rng.uniform(5.0, 60.0),
            speed=rng.uniform(60.0, 120.0),
            miss=rng.uniform(0.0, 100.0),
        )
        for _ in range(30)
    ]
    _agree(cases, dt=0.1)


def test_the_cone_law_agrees():
    # the cone law places its command's positions at the origin of the last signals asked
    # for: the batch engine asks for them in the single-case replay's order (signals first;
    # asked the other way round, its regions flew about a stale origin)
    rng = np.random.default_rng(2506)
    cases = [
        intruder_scenario(
            rng.uniform(0.3, 2.8), rng.uniform(5.0, 40.0), speed=rng.uniform(40.0, 90.0)
        )
        for _ in range(6)
    ]
    result = simulate_batch(cases, dt=0.1, guidance=ConeGuidance, trajectories=True)
    for sc, flown in zip(cases, result.trajectories, strict=True):
        single = simulate(sc, dt=0.1, guidance=ConeGuidance(sc))
        tight = simulate(sc, dt=0.1, guidance=ConeGuidance(sc), **TIGHT)
        to_tight = _gaps(tight, flown)
        assert to_tight["position"] <= POSITION_TOL and to_tight["metric"] <= METRIC_TOL
        own = _gaps(tight, single)["position"]
        assert _gaps(single, flown)["position"] <= POSITION_TOL + own
        # the line is regained asymptotically: that switch's signal crosses with a small
        # slope, so its time is ill-conditioned (the positions are not: checked above); the
        # default replay places it up to 6e-5 s from the tightened one, the batch engine
        # within 1e-5 s of it
        *firm, last = (
            abs(a.time - b.time) for a, b in zip(tight.events, flown.events, strict=True)
        )
        assert max(firm, default=0.0) <= SWITCH_TOL and last <= 1e-5


def test_an_intruder_on_a_track_is_looked_at_again_alike():
    """A turning intruder: the law stops its regions at the track's waypoints to look again
    (``next_revision``, ``revise``), re-planning where its prediction changes."""
    rng = np.random.default_rng(2504)
    base = thesis_scenario(1)
    c = np.array(base.obstacle.center)
    cases = []
    for _ in range(8):
        track = Track(
            [-5.0, rng.uniform(3.0, 5.0), 60.0],
            [
                np.add(c, [0.0, rng.uniform(-20, 20), 0.0]),
                np.subtract(c, [rng.uniform(5, 20), 0.0, 0.0]),
                np.add(c, [-30.0, rng.uniform(-80, 80), 0.0]),
            ],
        )
        cases.append(base.replace(obstacle=Obstacle(None, motion=track)))
    _agree(cases, dt=0.05)
    flown = simulate_batch(cases, dt=0.05, trajectories=True).trajectories
    assert any(e.name.startswith("prediction changed") for t in flown for e in t.events)


@pytest.mark.parametrize("anticipate", [False, True])
@pytest.mark.parametrize(
    "model", [FirstOrderLag(0.3), SecondOrderLag(natural_frequency=4.0, damping=0.8)]
)
def test_lagging_vehicles_agree(model, anticipate):
    rng = np.random.default_rng(2502)
    vehicle = Vehicle(a_max=8 * G0, dynamics=model)
    cases = [
        dataclasses.replace(_encounter(rng, "horizontal"), vehicle=vehicle) for _ in range(12)
    ]
    _agree(cases, guidance=lambda s: ReactiveGuidance(s, anticipate=anticipate))


@pytest.mark.parametrize(
    "model",
    [
        FirstOrderLag(1e-6),
        FirstOrderLag(1e-4),
        SecondOrderLag(natural_frequency=300.0, damping=0.7),
    ],
)
def test_stiff_vehicles_fly_on_the_batch_engine_and_agree(model):
    assert model.stiff
    rng = np.random.default_rng(2504)
    vehicle = Vehicle(a_max=8 * G0, dynamics=model)
    cases = [dataclasses.replace(_encounter(rng, "horizontal"), vehicle=vehicle) for _ in range(6)]
    _agree(cases)


def test_a_stiff_lag_is_stepped_at_the_flights_accuracy_not_its_time_constant():
    # RODAS4 is L-stable: tau = 1e-6 s takes about the steps of 1e-3 s, where an explicit
    # pair would need t_final / (3.3 tau), some 10^7
    sc = _encounter(np.random.default_rng(2505), "horizontal")
    steps = {
        tau: simulate_batch(
            [dataclasses.replace(sc, vehicle=Vehicle(a_max=8 * G0, dynamics=FirstOrderLag(tau)))]
        )
        .table["steps"]
        .iloc[0]
        for tau in (1e-3, 1e-6)
    }
    assert steps[1e-6] < 1.5 * steps[1e-3] < 1e5


@pytest.mark.slow
def test_two_thousand_cases_agree():
    rng = np.random.default_rng(2503)
    cases = _experiment(rng, 1000) + [_encounter(rng, p) for p in ("horizontal", "3d") * 500]
    gaps = _agree(cases, dt=0.1)
    assert len(gaps) == 2000


def test_a_case_is_the_same_alone_or_in_a_batch():
    cases = _experiment(np.random.default_rng(7), 40)
    together = simulate_batch(cases, dt=0.1, trajectories=True)
    alone = simulate_batch(cases[17:18], dt=0.1, trajectories=True)
    assert np.array_equal(together.trajectories[17].position, alone.trajectories[0].position)
    pd.testing.assert_series_equal(
        together.table.drop(columns="case").iloc[17],
        alone.table.drop(columns="case").iloc[0],
        check_names=False,
    )


def test_the_table_is_in_input_order_with_every_metric():
    cases = [thesis_scenario(3), case_scenario(75.0, 300.0, 157.0)]
    table = simulate_batch(cases).table
    assert list(table.columns) == COLUMNS
    assert table["case"].tolist() == [0, 1]
    assert table["min_distance"].round(6).tolist() == [50.0, 157.0]
    assert {f"peak_a_lat_{k}" for k in range(5)} <= set(table.columns)


def test_an_empty_batch_is_an_empty_table_of_the_columns():
    result = simulate_batch([])
    assert len(result) == 0 and list(result.table.columns) == COLUMNS


def test_cases_outside_the_scope_fly_on_the_single_case_replay_and_say_so():
    sc = thesis_scenario(1)
    mixed = simulate_batch([sc, _popping(sc)])
    assert mixed.table["engine"].tolist() == ["batch", "single"]
    why = batch_scope(ReactiveGuidance(sc), _popping(sc), PerfectSensor(), None)
    assert why.startswith("a pop-up obstacle")
    sensor = Sensor(range=200.0, field_of_view=math.pi, rate=10.0)
    assert batch_scope(ReactiveGuidance(sc), sc, sensor, None) == ""  # a rated sensor flies


def _popping(sc):
    """``sc`` with its obstacle appearing only at t = 1 s (outside the batch's scope)."""
    o = sc.obstacle
    return dataclasses.replace(sc, obstacle=Obstacle(o.center, o.radius, pop_up_time=1.0))


def test_engine_batch_refuses_a_case_outside_its_scope_naming_it():
    with pytest.raises(InvalidParameterError, match=r"scenarios\[1\].*pop-up"):
        simulate_batch([thesis_scenario(1), _popping(thesis_scenario(1))], engine="batch")


def test_bad_input_is_refused_before_any_work():
    with pytest.raises(InvalidParameterError, match=r"scenarios\[1\]"):
        simulate_batch([thesis_scenario(1), "not a scenario"])
    with pytest.raises(InvalidParameterError, match="max_cases=1"):
        simulate_batch([thesis_scenario(1)] * 2, max_cases=1)
    with pytest.raises(InvalidParameterError, match="engine"):
        simulate_batch([thesis_scenario(1)], engine="gpu")
    with pytest.raises(InvalidParameterError, match="guidance"):
        simulate_batch([thesis_scenario(1)], guidance=ReactiveGuidance(thesis_scenario(1)))
    with pytest.raises(InvalidParameterError, match="rtol"):
        simulate_batch([thesis_scenario(1)], rtol=0.0)


def test_a_moving_intruder_is_flown_by_its_own_law():
    sc = intruder_scenario("head-on", 40.0)
    assert isinstance(sc.obstacle.motion, ConstantVelocity)
    flown = simulate_batch([sc], trajectories=True).trajectories[0]
    assert type(flown.plan).__name__ == "ManeuverPlan" and flown.plan.feasible


def test_the_guide_example():
    """docs/batch.md: nine encounters, each kept at r_sphere, in one call."""
    cases = [
        Scenario([0, 0, 0], [v, 0, 0], Obstacle([500, h, 0]), 150.0, 300.0)
        for v in (40.0, 60.0, 80.0)
        for h in (-60.0, 0.0, 60.0)
    ]
    result = simulate_batch(cases, dt=0.05)
    assert result.summary().to_dict() == {"ok": 9}
    np.testing.assert_allclose(result.table["min_distance"], 150.0, atol=1e-6)
    # mirrored offsets fly mirrored maneuvers of the same duration
    d = result.table["maneuver_duration"].to_numpy().reshape(3, 3)
    np.testing.assert_allclose(d[:, 0], d[:, 2], rtol=1e-9)
    assert "BatchResult" in result._repr_html_() and "9 cases" in result._repr_html_()


def test_the_samples_are_one_long_table_in_case_and_time_order(tmp_path):
    cases = [thesis_scenario(1), thesis_scenario(3)]
    result = simulate_batch(cases, trajectories=True)
    rows = result.samples()
    for k, traj in enumerate(result.trajectories):
        mine = rows[rows["case"] == k]
        np.testing.assert_array_equal(mine["t"], traj.t)
        np.testing.assert_array_equal(mine[["north", "east", "down"]], traj.position)
    rows.to_parquet(tmp_path / "samples.parquet")
    assert len(pd.read_parquet(tmp_path / "samples.parquet")) == len(rows)
    assert simulate_batch([], trajectories=True).samples().empty
    with pytest.raises(InvalidParameterError, match="trajectories"):
        simulate_batch(cases[:1]).samples()
