"""The replay under hostile input: what a discrete guidance loop really flew, tangent obstacles,
steps that would not advance time, huge grids, Ctrl-C inside the integrator, misspelled
keywords, bad numbers, and short representations."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import casadi as ca
import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ccm_opt
from ccm_opt import G0, Obstacle, Scenario, Vehicle, thesis
from ccm_opt._casadi import symbolic
from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.kinematics import velocity_ned
from ccm_opt.sim import replay
from ccm_opt.sim.guidance import GuidanceBase, plane_frame
from ccm_opt.sim.guidance.base import TANGENT_TOL, Region, RegionLaw
from ccm_opt.sim.replay import MAX_SAMPLES, simulate
from ccm_opt.sim.trajectory import STATUSES
from ccm_opt.sim.vehicles import PointMass
from ccm_opt.studies.comparisons import compare_forms
from ccm_opt.studies.experiment import CASE_STATUSES, direct_experimentation, simulate_cases

ROOT = Path(__file__).resolve().parents[2]
# the README's encounter: 75 m/s, dd 300 m, obstacle of radius 50 m on the path, 1100 m ahead
README = Scenario([0, 0, 0], [75, 0, 0], Obstacle([1100, 0, 0], 50.0), 157.0, 300.0)


def cross_track(traj, k=-1) -> float:
    """Distance of sample k from the commanded line, by hand."""
    s = traj.scenario
    t = np.asarray(s.velocity) / s.speed
    rel = traj.position[k] - np.asarray(s.start)
    return float(np.linalg.norm(rel - (rel @ t) * t))


def closest(traj) -> float:
    return float(np.min(np.linalg.norm(traj.position - traj.scenario.obstacle.center, axis=1)))


# --------------------------------------------------------------------------- item 3
@pytest.mark.parametrize("rate", [10.0, 1.0])
def test_a_slow_guidance_loop_that_misses_the_line_is_not_settled(rate):
    traj = simulate(README, guidance_rate=rate)
    offset = cross_track(traj)
    assert offset > 1.0  # metres off the line at the end: the loop switched late
    assert traj.events[-1].region_to == 4  # ... although the law thinks it rejoined
    m = traj.metrics()
    assert m.maneuver_complete and not m.settled
    assert m.final_offset == pytest.approx(offset, rel=1e-12)
    assert closest(traj) > README.r_sphere  # the sphere is kept: the trouble is the rejoin
    assert traj.status == "Not_Rejoined" and "off the commanded line" in traj.detail


def test_a_guidance_loop_too_slow_to_detect_flies_into_the_obstacle():
    traj = simulate(README, guidance_rate=0.1)
    assert traj.plan is None and traj.events == ()
    assert closest(traj) < README.obstacle.radius  # straight through it
    assert traj.status == "Collision"
    assert "never detected" in traj.detail and "0.1 Hz" in traj.detail
    assert traj.metrics().collision and traj.metrics().sphere_crossed


def test_a_late_detection_that_cuts_the_sphere_is_a_sphere_violation():
    traj = simulate(thesis.scenario(1), guidance_rate=1.0)
    assert closest(traj) < 50.0 * (1 - 1e-3)
    assert traj.status == "Sphere_Violated" and "avoidance sphere crossed" in traj.detail


def test_continuous_guidance_is_ok_and_settled():
    traj = simulate(README)
    assert traj.status == "ok" and traj.detail == ""
    assert cross_track(traj) < 1e-6 * README.detection_distance
    assert traj.metrics().settled


def test_every_status_is_a_documented_code():
    runs = [simulate(README, guidance_rate=r) for r in (None, 10.0, 0.1)]
    runs.append(simulate(thesis.scenario(1), t_final=5.0))
    runs.append(simulate(thesis.scenario(3), form="thesis"))
    assert {t.status for t in runs} <= set(STATUSES)
    assert all(":" not in t.status and len(t.status) < 25 for t in runs)


# --------------------------------------------------------------------------- item 5
def _tangent_scenario(plane, heading, elevation, speed, r_sphere, ratio, gap, side, eps, start):
    gamma = 0.0 if plane == "horizontal" else elevation
    velocity = velocity_ned(speed, heading, gamma)
    probe = Scenario(start, velocity, Obstacle(np.add(start, 1e4)), 1.0, 2.0, plane=plane)
    tangent, right = plane_frame(probe)
    dd = ratio * r_sphere
    center = np.add(start, (dd + gap) * tangent + side * r_sphere * (1 + eps) * right)
    return Scenario(start, velocity, Obstacle(center), r_sphere, dd, plane=plane)


epsilons = st.one_of(
    st.just(0.0),
    st.tuples(st.floats(-16.0, -6.0), st.sampled_from([-1.0, 1.0])).map(
        lambda a: a[1] * 10 ** a[0]
    ),
)
tangent_scenarios = st.builds(
    _tangent_scenario,
    plane=st.sampled_from(["horizontal", "vertical"]),
    heading=st.floats(-math.pi, math.pi),
    elevation=st.floats(-1.2, 1.2),
    speed=st.floats(5.0, 250.0),
    r_sphere=st.floats(5.0, 400.0),
    ratio=st.floats(1.15, 5.0),
    gap=st.floats(0.0, 300.0),
    side=st.sampled_from([-1.0, 1.0]),
    eps=epsilons,
    start=st.tuples(*[st.floats(-5e3, 5e3)] * 3),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario=tangent_scenarios, sharp=st.booleans())
def test_near_tangent_obstacles_always_return_and_keep_the_sphere(scenario, sharp):
    traj = simulate(scenario, "sharp" if sharp else "curvature")
    assert traj.integrator_calls <= 300  # a regular replay makes a few dozen
    assert traj.status not in ("Guidance_Stalled", "Integrator_Failed"), traj.detail
    assert traj.t[-1] == pytest.approx(replay.default_t_final(scenario), rel=1e-12)
    # the sphere is kept to the metrics' tolerance, measured by hand on the samples
    assert closest(traj) >= scenario.r_sphere * (1 - 1e-6)


@pytest.mark.parametrize("eps", [0.0, 1e-16, -1e-16, 3.56e-16, -1e-12, -1e-8, -0.9 * TANGENT_TOL])
@pytest.mark.parametrize("maneuver", ["curvature", "sharp"])
def test_a_tangent_path_is_decided_and_flown_straight(eps, maneuver):
    traj = simulate(
        _tangent_scenario(
            "horizontal", 0.3, 0.0, 8.12, 107.9, 3.18, 50.0, 1.0, eps, (100.0, -40.0, 0.0)
        ),
        maneuver,
    )
    assert [e.name for e in traj.events] == ["detection (path clear)"]
    assert traj.status == "No_Maneuver" and np.all(traj.region == 0)
    # The detail names a tangent path when the law's miss distance is below r_sphere. For
    # |eps| <= 3.56e-16 that miss is r_sphere to a few ulps, on the side the machine's rounding
    # of the frame and of the flight puts it (eps = -1e-16 and eps = 0 alike): the detail is
    # checked against the computed miss on every row, and "tangent" is required where eps
    # puts the path thousands of ulps inside the sphere, on every machine.
    miss = traj.plan.miss_distance
    assert ("tangent" in traj.detail) == (miss < 107.9), (miss, traj.detail)
    if eps <= -1e-12:
        assert "tangent" in traj.detail
    assert traj.integrator_calls < 20
    assert cross_track(traj) < 1e-9 * 107.9  # straight on the line


@symbolic([("state", 6), ("parameters", 4)], ["close", "never"])
def two_signals(x, q):
    """Distance to a point minus a threshold (falls through 0), and one that never does."""
    d = ca.norm_2(x[0:3] - q[0:3])
    return d - q[3], d + q[3]


class _TinyRegionLaw(GuidanceBase):
    """Cruise until 75 m from the obstacle, then a region predicted to last 1e-17 s whose
    signal never crosses: without a minimum step the replay stops advancing time there."""

    def __init__(self, scenario):
        self.scenario = scenario
        self.dynamics = PointMass()
        self.command = zero_command
        self.signals = two_signals
        self.region = Region.CRUISE
        self.plan = None

    def initial_state(self):
        return np.r_[self.scenario.start, self.scenario.velocity]

    def law(self):
        first = self.region == Region.CRUISE
        return RegionLaw(
            int(self.region),
            (0.0, 0.0, 0.0),
            math.inf,
            "close" if first else "never",
            -1,
            0.0,
            3.0 if first else 1e-17,
            "near" if first else "",
        )

    def command_parameters(self):
        return np.zeros(3)

    def signal_parameters(self, origin=None):
        base = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
        return np.r_[np.asarray(self.scenario.obstacle.center) - base, 75.0]

    def detects(self, state):
        return False

    def switch(self, time, state):
        self.region = Region.REGION1
        return ccm_opt.Event(float(time), "near", 0, 1), np.asarray(state, dtype=float)

    def flown(self, states, regions):
        states = np.asarray(states)
        return states[:, 3:6], np.zeros((len(states), 3))

    def status(self, t_final, failed):
        return []

    def review(self, trajectory):
        return []


@symbolic([("state", 6), ("parameters", 3)], [("acceleration", (3, 1))])
def zero_command(x, omega):
    """No acceleration."""
    return ca.cross(omega, x[3:6])


def test_a_region_predicted_shorter_than_rounding_still_advances_time():
    s = thesis.scenario(1)
    law = _TinyRegionLaw(s)
    traj = simulate(s, t_final=12.0, guidance=law)
    assert [e.name for e in traj.events] == ["near"]
    assert traj.events[0].time == pytest.approx((150 * math.sqrt(2) - 75) / (30 * math.sqrt(2)))
    assert traj.t[-1] == 12.0 and np.all(np.diff(traj.t) >= 0)
    assert traj.integrator_calls < 60


def test_the_call_budget_ends_a_replay_with_a_status(monkeypatch):
    monkeypatch.setattr(replay.flight, "CALL_BUDGET", 3)
    traj = simulate(thesis.scenario(1))
    assert traj.status == "Guidance_Stalled" and "integrator calls" in traj.detail
    assert traj.integrator_calls == 3 + 2  # the budget: 3 + two per full grid of 1792 steps
    assert traj.t[-1] < replay.default_t_final(thesis.scenario(1))


# --------------------------------------------------------------------------- item 6
def test_too_many_samples_are_refused_before_any_work():
    with pytest.raises(InvalidParameterError) as err:
        simulate(thesis.scenario(1), t_final=1e9)
    assert err.value.parameter == "t_final"
    assert "1e+11 output samples" in str(err.value) and f"{MAX_SAMPLES:,}" in str(err.value)
    with pytest.raises(InvalidParameterError, match="max_samples=1,000"):
        simulate(thesis.scenario(1), t_final=100.0, max_samples=1000)
    assert simulate(thesis.scenario(1), t_final=15.0, max_samples=1600).status == "ok"


def test_the_default_t_final_of_an_absurd_speed_is_refused():
    slow = thesis.scenario(1, velocity=(1e-12, 1e-12, 0.0))
    with pytest.raises(InvalidParameterError) as err:
        simulate(slow)
    assert err.value.parameter == "t_final" and "the default" in str(err.value)


def test_the_cli_refuses_a_huge_t_final(capsys):
    from ccm_opt.cli import main

    assert main(["simulate", "--scenario", "thesis-1", "--t-final", "1e9"]) != 0
    assert "--t-final=1000000000.0: needs 1e+11 output samples" in capsys.readouterr().err


def test_too_many_experiment_cases_are_refused_before_any_work():
    radii = np.arange(50.0, 200.0, 1e-3)  # 150 000 radii
    with pytest.raises(InvalidParameterError) as err:
        direct_experimentation([75.0], radii, 300.0, 50.0, 5 * G0)
    assert err.value.parameter == "radii" and "max_cases=100,000" in str(err.value)
    with pytest.raises(InvalidParameterError, match="max_cases=2"):
        simulate_cases(75.0, 300.0, [150.0, 160.0, 170.0], 50.0, 5 * G0, max_cases=2)


def test_an_unknown_keyword_of_the_experiment_is_a_type_error():
    with pytest.raises(TypeError, match=r"direct_experimentation\(\).*'grid_step'.*speeds"):
        direct_experimentation([75.0], [150.0], 300.0, 50.0, 5 * G0, grid_step=1e-6)
    with pytest.raises(TypeError, match=r"simulate_cases\(\).*'dt'"):
        simulate_cases(75.0, 300.0, 150.0, 50.0, 5 * G0, dt=0.1)


# --------------------------------------------------------------------------- item 2
_CHILD = """
import sys
{setup}
print("ready", flush=True)
while True:
    {run}
"""


def _interrupt(setup: str, run: str) -> subprocess.CompletedProcess:
    code = textwrap.dedent(_CHILD).format(setup=setup, run=run)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen(
        [sys.executable, "-c", code],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        assert child.stdout.readline().strip() == "ready"
        for _ in range(8):  # several Ctrl-C, each landing wherever the child is
            try:
                child.wait(timeout=0.15)
                break
            except subprocess.TimeoutExpired:
                child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
    finally:
        child.kill()
    return subprocess.CompletedProcess(child.args, child.returncode, out, err)


@pytest.mark.parametrize(
    ("setup", "run"),
    [
        (  # a case whose integrator runs at a tight tolerance: the SIGINT lands in CVODES
            "from ccm_opt import simulate, thesis",
            "t = simulate(thesis.scenario(1), dt=0.05, reltol=1e-13, abstol=1e-13)\n"
            "    print('RESULT', t.status, t.detail, flush=True) if t.status != 'ok' else None",
        ),
        (
            "from ccm_opt.studies.experiment import simulate_cases",
            "r = simulate_cases(75.0, 300.0, [150.0, 157.0], 50.0, 1e6, reltol=1e-13, "
            "abstol=1e-13)\n"
            "    print('RESULT', list(r['status']), flush=True) if "
            "set(r['status']) != {'Simulated'} else None",
        ),
    ],
)
def test_ctrl_c_in_the_integrator_is_an_interrupt_never_a_result(setup, run):
    done = _interrupt(setup, run)
    assert "RESULT" not in done.stdout, done.stdout
    assert done.returncode in (-signal.SIGINT, 1)
    assert done.stderr.strip().splitlines()[-1].startswith("KeyboardInterrupt"), done.stderr


def test_an_interrupt_is_never_an_experiment_row(monkeypatch):
    import ccm_opt.studies.experiment as experiment

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(experiment, "simulate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        experiment._simulate_arrays(
            *[np.array([x]) for x in (75.0, 300.0, 150.0, 50.0, 49.0)], "thesis", 0.0, 1e-6, {}
        )


# --------------------------------------------------------------------------- item 12
def test_list_valued_integrator_options_are_cached_not_refused():
    flags = {"flags": ["-O3"]}
    traj = simulate(thesis.scenario(1), jit_options=flags)
    assert traj.status == "ok" and traj.integrator_options["jit_options"] == flags
    rows = simulate_cases(75.0, 300.0, 157.0, 50.0, 5 * G0, jit_options=flags)
    assert rows["status"].tolist() == ["Simulated"]


# --------------------------------------------------------------------------- items 10/11
@pytest.mark.parametrize(
    ("call", "parameter"),
    [
        (lambda: simulate(thesis.scenario(1), guidance_rate="10"), "guidance_rate"),
        (lambda: simulate(thesis.scenario(1), dt="0.1"), "dt"),
        (lambda: simulate(thesis.scenario(1), t_final=True), "t_final"),
        (lambda: simulate(thesis.scenario(1), event_tol=None), "event_tol"),
        (lambda: simulate(thesis.scenario(1), elevation_band="1"), "elevation_band"),
        (lambda: simulate(thesis.scenario(1), settle_tol=True), "settle_tol"),
        (lambda: simulate(thesis.scenario(1), max_samples=1.5e6), "max_samples"),
        (lambda: simulate(thesis.scenario(1), max_samples=True), "max_samples"),
        (lambda: Vehicle(a_max="5"), "a_max"),
        (lambda: Vehicle(speed_min=True), "speed_min"),
        (lambda: Obstacle(["1", "2", "3"]), "obstacle.center"),
        (lambda: Obstacle((1.0, 2.0, 3.0), radius=True), "obstacle.radius"),
        (lambda: thesis.scenario(1, velocity=["75", "0", "0"]), "velocity"),
        (lambda: simulate_cases(True, 300.0, 150.0, 50.0, 49.0), "speed"),
        (lambda: simulate_cases(75.0, 300.0, 150.0, 50.0, 49.0, limit_tol="0"), "limit_tol"),
        (
            lambda: direct_experimentation([75.0], [150.0], 300.0, 50.0, 49.0, max_cases=2.0),
            "max_cases",
        ),
        (
            lambda: direct_experimentation([75.0], [150.0], 300.0, 50.0, 49.0, progress="yes"),
            "progress",
        ),
    ],
)
def test_every_number_is_validated(call, parameter):
    with pytest.raises(InvalidParameterError) as err:
        call()
    assert err.value.parameter == parameter


def test_numpy_numbers_are_numbers():
    traj = simulate(
        thesis.scenario(1),
        np.str_("curvature"),
        np.int64(15),
        np.float64(0.05),
        max_samples=np.int64(10**6),
    )
    assert traj.status == "ok" and traj.t[-1] == 15.0


# --------------------------------------------------------------------------- item 16
def test_a_trajectory_shows_a_short_summary():
    traj = simulate(thesis.scenario(1))
    text = repr(traj)
    assert len(text) < 800 and "array" not in text and text.count("\n") <= 8
    for part in ("status   ok", "1361", "4 events", "thesis-1", "min distance 50 m"):
        assert part in text
    assert "<table>" in traj._repr_html_() and "thesis-1" in traj._repr_html_()
    bad = simulate(README, guidance_rate=10.0)
    assert "Not_Rejoined (ends" in repr(bad)


def test_tables_carry_a_status_code_and_a_detail():
    rows = simulate_cases(75.0, 300.0, [100.0, 157.0, 300.0], 50.0, 5 * G0)
    assert isinstance(rows["status"].dtype, pd.CategoricalDtype)
    assert list(rows["status"].cat.categories) == list(CASE_STATUSES)
    assert rows["status"].tolist() == ["Infeasible_Limits", "Simulated", "Not_Flown"]
    assert rows["detail"].tolist()[1] == ""
    assert "region-2 acceleration limit" in rows["detail"][0] and "dd" in rows["detail"][2]
    table = compare_forms(thesis.scenario(3))
    assert table["status"].tolist() == ["ok", "Sphere_Violated"]
    assert table.loc["geometric", "detail"] == "" and "plane" in table.loc["thesis", "detail"]
