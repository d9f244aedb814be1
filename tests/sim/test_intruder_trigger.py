"""The intruder law's time-based trigger (sim/guidance/intruder.py, ``trigger="tau"``).

The event function against DO-365's modified tau (``models/well_clear.modified_tau``, an
independent formulation), the trigger's time against the root of ``tau_mod(t) = T`` found by
bracketing on the straight relative motion, the range trigger unchanged, a fast head-on
intruder that the range trigger meets too late and the tau trigger in time, the batch engine
against the single-case replay, and bad input refused before any work.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from ccm_opt import G0, InvalidParameterError, Obstacle, Scenario, Vehicle, simulate
from ccm_opt.models.well_clear import modified_tau
from ccm_opt.sim.guidance.intruder import (
    IntruderGuidance,
    intruder_signals,
    tau_trigger_signal,
)
from ccm_opt.sim.guidance.planar import ReactiveGuidance
from ccm_opt.sim.guidance.signals import SIGNALS
from ccm_opt.sim.obstacles import Track
from ccm_opt.sim.replay import simulate_batch
from ccm_opt.sim.sensors import Sensor

POSITION_TOL, SWITCH_TOL = 1e-6, 1e-7
V = 30.0


def encounter(u, r0, dd=60.0, r_sphere=50.0, a_max=5 * G0, speed=V, radius=5.0):
    """The vehicle at the origin flying north at ``speed``; the intruder at ``r0`` moving at
    ``u`` (constant velocity)."""
    return Scenario(
        start=[0.0, 0.0, 0.0],
        velocity=[speed, 0.0, 0.0],
        r_sphere=r_sphere,
        detection_distance=dd,
        obstacle=Obstacle(list(r0), radius, velocity=list(u)),
        vehicle=Vehicle(a_max=a_max),
    )


def tau_of(r, w, dmod) -> np.ndarray:
    """The modified tau of the whole relative position (3D), written from its definition
    ``-(rho**2 - D**2) / (rho rho')``, ``rho rho' = -r.w`` (r intruder - own, w = v - u), at
    the rows of ``r``."""
    rr, rw = np.einsum("ij,ij->i", r, r), r @ w
    with np.errstate(divide="ignore"):
        tau = np.where(rw > 0, (rr - dmod**2) / np.where(rw > 0, rw, 1.0), np.inf)
    return np.where(rr <= dmod**2, 0.0, tau)


def reference_trigger_time(scenario, tau, dmod, tau_fn=tau_of) -> float:
    """The first ``t`` with ``tau_mod(t) = tau`` on the straight relative motion: bracketed on
    a grid of 1 ms, then Brent's method to 1e-13 s."""
    r0 = np.asarray(scenario.obstacle.position(0.0), dtype=float)
    w = np.asarray(scenario.velocity) - scenario.obstacle.velocity(0.0)

    def f(t):
        return np.ravel(tau_fn(r0 - np.outer(np.atleast_1d(t), w), w, dmod)) - tau

    grid = np.arange(0.0, 200.0, 1e-3)
    values = f(grid)
    k = int(np.flatnonzero((values[:-1] > 0) & (values[1:] <= 0))[0])
    return brentq(
        lambda t: f(t)[0], grid[k], grid[k + 1], xtol=1e-13, rtol=4 * np.finfo(float).eps
    )


def horizontal_tau(r, w, dmod) -> np.ndarray:
    """DO-365's modified tau (horizontal), the published function, at the rows of ``r``."""
    return np.ravel(modified_tau(np.asarray(r), np.asarray(w), dmod))


# ------------------------------------------------------------------- the event function
def test_the_signal_is_negative_exactly_where_the_modified_tau_is_below_the_threshold():
    rng = np.random.default_rng(7301)
    r = np.column_stack([rng.uniform(-3000, 3000, (4000, 2)), np.zeros(4000)])
    v = np.column_stack([rng.uniform(-150, 150, (4000, 2)), np.zeros(4000)])
    tau, dmod = rng.uniform(1.0, 40.0, 4000), rng.choice([0.0, 150.0, 600.0], 4000)
    g = np.ravel(tau_trigger_signal(r, v, tau, dmod))
    tm = np.ravel(modified_tau(r, v, dmod))
    rho = np.linalg.norm(r, axis=1)
    outside = rho > dmod * (1 + 1e-9)
    decided = outside & (np.abs(tm - tau) > 1e-6 * tau)  # off the threshold, to rounding
    assert decided.sum() > 3000
    assert np.array_equal(g[decided] < 0, tm[decided] < tau[decided])
    # diverging outside DMOD: tau_mod is +inf, the signal positive (no alert)
    diverging = outside & (np.einsum("ij,ij->i", r, v) <= 0)
    assert diverging.sum() > 1000 and np.all(g[diverging] > 0)
    # within DMOD while closing, tau_mod is 0: the signal alerts too
    inside = (rho < dmod) & (np.einsum("ij,ij->i", r, v) > 0)
    assert inside.sum() > 10 and np.all(g[inside] < 0)


def test_the_signal_is_the_range_tau_seconds_ahead_for_no_dmod():
    # rho + T rho': 3000 m closing at 100 m/s, T = 20 s: 1000 m; smooth through rho' = 0
    assert float(tau_trigger_signal([3000.0, 0, 0], [100.0, 0, 0], 20.0, 0.0)) == pytest.approx(
        1000.0, rel=1e-15
    )
    for vx in (-1e-9, 0.0, 1e-9):  # abeam: rho' passes 0, tau_mod jumps to inf, g does not
        g = float(tau_trigger_signal([0.0, 400.0, 0], [vx, 0.0, 0], 20.0, 0.0))
        assert g == pytest.approx(400.0, abs=1e-6)


# ------------------------------------------------------------------- the trigger's time
CASES = {
    # u (intruder velocity), r0 (intruder at t = 0), tau, dmod, the reference's tau_mod
    "head-on": ([-25.0, 0.0, 0.0], [2000.0, 0.0, 0.0], 12.0, 0.0, horizontal_tau),
    "crossing, missing by 26 m": ([0.0, -25.0, 0.0], [1000.0, 800.0, 0.0], 15.0, 0.0, None),
    "oblique with DMOD": ([-20.0, 15.0, 0.0], [1700.0, -600.0, 0.0], 10.0, 150.0, None),
    "descending, in 3D": ([-20.0, 0.0, 4.0], [1500.0, 30.0, -200.0], 9.0, 100.0, tau_of),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_trigger_fires_where_the_modified_tau_reaches_its_threshold(case):
    u, r0, tau, dmod, fn = CASES[case]
    s = encounter(u, r0)
    t_ref = reference_trigger_time(s, tau, dmod, fn or horizontal_tau)
    law = IntruderGuidance(s, trigger="tau", tau_trigger=tau, dmod=dmod)
    traj = simulate(s, guidance=law, t_final=t_ref + 0.5, dt=0.05)
    first = traj.events[0]
    assert first.name in ("detection", "detection (path clear)")
    assert abs(first.time - t_ref) <= 1e-9, (first.time, t_ref)
    assert law.plan.detection_time == first.time
    # planned from where it fired: far beyond dd
    assert law.plan.detection_distance > 5 * s.detection_distance


def test_the_sensor_range_bounds_the_tau_trigger():
    # head-on at 55 m/s closing, no miss: tau is 20 s at 1100 m; a sensor that sees from
    # 800 m fires the trigger on entering its range, at (2000 - 800) / 55 s
    s = encounter([-25.0, 0.0, 0.0], [2000.0, 0.0, 0.0])
    law = IntruderGuidance(s, trigger="tau", tau_trigger=20.0, sensor_range=800.0)
    traj = simulate(s, guidance=law, t_final=25.0, dt=0.05)
    assert abs(traj.events[0].time - 1200.0 / 55.0) <= 1e-9
    # seen from 1500 m: the threshold decides, 20 s before the collision
    law = IntruderGuidance(s, trigger="tau", tau_trigger=20.0, sensor_range=1500.0)
    traj = simulate(s, guidance=law, t_final=25.0, dt=0.05)
    assert abs(traj.events[0].time - (2000.0 / 55.0 - 20.0)) <= 1e-9


def test_a_start_already_below_the_threshold_is_a_detection_at_the_start():
    s = encounter([-25.0, 0.0, 0.0], [500.0, 0.0, 0.0])  # tau 9.1 s, below 12 s
    law = IntruderGuidance(s, trigger="tau", tau_trigger=12.0)
    assert law.detects(law.initial_state())
    traj = simulate(s, guidance=law, t_final=2.0, dt=0.05)
    assert traj.events[0].time == 0.0 and traj.events[0].name == "detection"
    assert not IntruderGuidance(s).detects(law.initial_state())  # 500 m, beyond dd


def test_the_range_trigger_fires_first_where_it_comes_first():
    # a slow intruder: tau 5 s comes at 5 * 35 = 175 m, dd = 300 m first
    s = encounter([-5.0, 0.0, 0.0], [1000.0, 10.0, 0.0], dd=300.0)
    by_range = simulate(s, guidance=IntruderGuidance(s), dt=0.05)
    by_tau = simulate(s, guidance=IntruderGuidance(s, trigger="tau", tau_trigger=5.0), dt=0.05)
    assert [e.name for e in by_tau.events] == [e.name for e in by_range.events]
    for a, b in zip(by_range.events, by_tau.events, strict=True):
        assert abs(a.time - b.time) <= 1e-9
    assert np.max(np.abs(by_range.position - by_tau.position)) <= 1e-6


# ------------------------------------------------------------------- the range default
def test_the_range_trigger_is_the_default_and_its_signals_are_todays():
    s = encounter([-25.0, 0.0, 0.0], [2000.0, 0.0, 0.0])
    law = IntruderGuidance(s)
    assert law.trigger == "range" and law.tau_trigger is None
    assert law.signals is intruder_signals(0)
    assert law.signals.output_names == list(SIGNALS)
    assert law.law().signal == "detection"
    assert law.signal_parameters().size == 14
    tau = IntruderGuidance(s, trigger="tau", tau_trigger=12.0)
    assert tau.law().signal == "trigger" and tau.signal_parameters().size == 17


def test_the_tau_signal_holds_the_range_signal_unchanged():
    """The outputs the range trigger reads are the same expressions, to the bit."""
    rng = np.random.default_rng(7302)
    x = np.column_stack([rng.uniform(-500, 500, (50, 3)), rng.uniform(-40, 40, (50, 3))])
    x = np.column_stack([x, rng.uniform(0, 30, 50)])
    q = np.column_stack([rng.uniform(-900, 900, (50, 6)), rng.uniform(50, 300, 50)])
    q = np.column_stack([q, rng.uniform(-9, 9, (50, 6)), rng.uniform(1, 5, 50)])
    plain = intruder_signals(0).named(x, q)
    tau = intruder_signals(0, "tau").named(
        x, np.column_stack([q, np.tile([9.0, 0, 1e9], (50, 1))])
    )
    for name in SIGNALS:
        assert np.array_equal(np.asarray(plain[name]), np.asarray(tau[name])), name


# ------------------------------------------------------------------- the fast intruder
def fast_head_on():
    """Head-on at 300 m/s closing (170 + 130 m/s), missing by 20 m; r_sphere 600 m above
    V**2 / a_max = 590 m; dd 1100 m sized for a static obstacle: the least that keeps
    r_sphere from one at rest is sqrt(r_sphere**2 + 2 r_sphere V**2 / a_max) = 1033 m."""
    return encounter(
        [-130.0, 0.0, 0.0], [9000.0, 20.0, 0.0], dd=1100.0, r_sphere=600.0, a_max=49.0, speed=170.0
    )


def test_a_fast_head_on_intruder_is_met_too_late_by_range_and_in_time_by_tau():
    s = fast_head_on()
    rs = s.r_sphere
    static_dd = math.sqrt(rs**2 + 2 * rs * 170.0**2 / 49.0)
    assert static_dd < s.detection_distance  # enough for an obstacle at rest
    by_range = simulate(s, guidance=IntruderGuidance(s), dt=0.05)
    assert by_range.status == "Cannot_Keep_Sphere"
    assert by_range.metrics().min_distance < 0.5 * rs  # about 273 m
    law = IntruderGuidance(s, trigger="tau", tau_trigger=10.0)
    by_tau = simulate(s, guidance=law, dt=0.05)
    assert by_tau.status == "ok"
    assert by_tau.metrics().min_distance >= rs * (1 - 1e-6)
    assert law.plan.feasible and law.plan.detection_distance > 2.5 * s.detection_distance


# ------------------------------------------------------------------- both engines
def _common(single, batch):
    """Switch times and positions at the common output samples away from the switches."""
    assert batch.status == single.status, (single.detail, batch.detail)
    assert [e.name for e in batch.events] == [e.name for e in single.events]
    switch = max(abs(a.time - b.time) for a, b in zip(single.events, batch.events, strict=True))
    events = np.array([e.time for e in single.events])
    window = max(1e-6, 2 * switch)
    off_s = np.min(np.abs(single.t[:, None] - events), axis=1) > window
    off_b = np.min(np.abs(batch.t[:, None] - events), axis=1) > window
    ts, tb = single.t[off_s], batch.t[off_b]
    assert len(ts) == len(tb) and np.all(np.abs(ts - tb) <= SWITCH_TOL + 1e-12)
    pos_b = batch.position[off_b] + batch.velocity[off_b] * (ts - tb)[:, None]
    return switch, float(np.max(np.abs(single.position[off_s] - pos_b)))


def trigger_cases():
    rng = np.random.default_rng(7303)
    cases = []
    for _ in range(5):
        angle = rng.uniform(0.6, math.pi)
        u = rng.uniform(15.0, 28.0) * np.array([math.cos(angle), math.sin(angle), 0.0])
        w = np.array([V, 0.0, 0.0]) - u
        normal = np.array([-w[1], w[0], 0.0]) / np.linalg.norm(w)
        r0 = rng.uniform(0.0, 30.0) * normal + w * rng.uniform(35.0, 50.0)
        cases.append(encounter(u, r0, dd=100.0))
    # clear at the alert (19.5 s), then it turns onto the path at 22 s, 450 m away, beyond
    # dd: the law, watching within the sensor's range, re-plans there
    turning = Track([0.0, 22.0, 32.0], [[1500.0, 200.0, 0.0], [1060.0, 200.0, 0.0], [960.0, 0, 0]])
    base = encounter([0.0, 0.0, 0.0], [1500.0, 200.0, 0.0], dd=100.0)
    cases.append(base.replace(obstacle=Obstacle(None, 5.0, motion=turning)))
    return cases


def test_the_batch_engine_flies_the_tau_trigger_as_the_single_case_replay():
    cases = trigger_cases()

    def law(s):
        return IntruderGuidance(s, trigger="tau", tau_trigger=12.0, dmod=40.0)

    result = simulate_batch(cases, dt=0.1, guidance=law, trajectories=True)
    assert (result.table["engine"] == "batch").all()
    for s, flown in zip(cases, result.trajectories, strict=True):
        alone = law(s)
        single = simulate(s, dt=0.1, guidance=alone)
        assert single.events[0].name.startswith("detection")
        assert alone.plan.detection_distance > s.detection_distance  # the tau trigger's
        switch, position = _common(single, flown)
        assert switch <= SWITCH_TOL and position <= POSITION_TOL, (switch, position)
    names = [e.name for e in flown.events]
    assert names[:2] == ["detection (path clear)", "prediction changed: re-planned"]


# ------------------------------------------------------------------- bad input
BAD = [
    (dict(trigger="time"), "trigger"),
    (dict(trigger=None), "trigger"),
    (dict(trigger="tau"), "tau_trigger"),
    (dict(trigger="tau", tau_trigger=0.0), "tau_trigger"),
    (dict(trigger="tau", tau_trigger=-3.0), "tau_trigger"),
    (dict(trigger="tau", tau_trigger=math.inf), "tau_trigger"),
    (dict(trigger="tau", tau_trigger=math.nan), "tau_trigger"),
    (dict(trigger="tau", tau_trigger="20"), "tau_trigger"),
    (dict(trigger="tau", tau_trigger=True), "tau_trigger"),
    (dict(trigger="tau", tau_trigger=20.0, dmod=-1.0), "dmod"),
    (dict(trigger="tau", tau_trigger=20.0, dmod=math.inf), "dmod"),
    (dict(trigger="tau", tau_trigger=20.0, sensor_range=50.0), "sensor_range"),
    (dict(trigger="tau", tau_trigger=20.0, sensor_range=-1.0), "sensor_range"),
    (dict(tau_trigger=20.0), "tau_trigger"),
    (dict(dmod=100.0), "dmod"),
    (dict(sensor_range=1e4), "sensor_range"),
]


@pytest.mark.parametrize(("kw", "name"), BAD, ids=[f"{n}:{kw}" for kw, n in BAD])
def test_bad_input_is_refused_before_any_work(kw, name, monkeypatch):
    s = encounter([-25.0, 0.0, 0.0], [2000.0, 0.0, 0.0])

    def no_work(*args, **kwargs):
        raise AssertionError("the law began its work")

    monkeypatch.setattr(ReactiveGuidance, "__init__", no_work)
    with pytest.raises(InvalidParameterError) as err:
        IntruderGuidance(s, **kw)
    assert err.value.parameter == name


def test_the_tau_trigger_refuses_a_sensor_whose_test_would_detect():
    s = encounter([-25.0, 0.0, 0.0], [2000.0, 0.0, 0.0])
    law = IntruderGuidance(s, trigger="tau", tau_trigger=12.0)
    with pytest.raises(InvalidParameterError) as err:
        simulate(s, guidance=law, sensor=Sensor(range=1500.0, field_of_view=360.0, rate=None))
    assert err.value.parameter == "sensor"
