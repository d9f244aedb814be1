"""The parametric uncorrelated encounter model: placement, seeding, weights, frames, input."""

import dataclasses
import itertools
import math

import numpy as np
import pandas as pd
import pytest
from scipy import special, stats
from scipy.stats import qmc

from ccm_opt import G0, Obstacle, simulate
from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.well_clear import NMAC_THRESHOLDS
from ccm_opt.sim.obstacles import ConstantVelocity, Track
from ccm_opt.studies.safety.encounter_model import (
    CONTINUOUS_PARAMETERS,
    ENCOUNTER_STATUSES,
    EncounterModel,
    EncounterSample,
    Proposal,
    air_frame_obstacle,
    encounter_scenarios,
)

H, V = NMAC_THRESHOLDS.horizontal, NMAC_THRESHOLDS.vertical
STRAIGHT = dict(turn_probability=0.0, vertical_change_probability=0.0)
LEVEL = dict(own_vertical_rate=0.0, intruder_vertical_rate=0.0, **STRAIGHT)


def _relative(scenario, t):
    """Intruder minus own straight (unmitigated) position at the times t, shape (n, 3)."""
    own = np.asarray(scenario.start) + np.asarray(scenario.velocity) * np.asarray(t)[:, None]
    return scenario.obstacle.position(np.asarray(t)) - own


def _brute_cpa(scenario, t_end, axes=2):
    """Time and value of the least distance (horizontal: axes=2; 3D: axes=3), by a grid zoomed
    in 12 times."""
    lo, hi = 0.0, t_end
    for _ in range(12):
        t = np.linspace(lo, hi, 201)
        r = _relative(scenario, t)[:, :axes]
        k = int(np.argmin(np.sum(r**2, axis=1)))
        step = t[1] - t[0]
        lo, hi = max(0.0, t[k] - 2 * step), t[k] + 2 * step
    t_best = t[k]
    return t_best, float(np.linalg.norm(_relative(scenario, [t_best])[0, :axes]))


# -- placement ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "model",
    [
        EncounterModel(**LEVEL),
        EncounterModel(**STRAIGHT, wind=(6.0, -4.0, 0.5)),
    ],
    ids=["level", "climbing-in-wind"],
)
def test_placement_matches_brute_force(model):
    sample = model.sample(200, seed=7)
    table = sample.parameters
    scenarios = model.scenarios(sample)
    assert sample.valid.sum() > 150  # most encounters are valid with the defaults
    for k, scenario in enumerate(scenarios):
        row = table.iloc[k]
        if scenario is None:
            assert row["status"] != "ok"
            continue
        t_cpa, hmd, vmd = row["t_cpa"], row["hmd"], row["vmd"]
        t_best, hmd_best = _brute_cpa(scenario, 3 * t_cpa)
        assert hmd_best == pytest.approx(abs(hmd), abs=1e-6)
        # the horizontal distance is flat at its minimum: its time is found to ~1e-6 s
        assert t_best == pytest.approx(t_cpa, abs=1e-4)
        r = _relative(scenario, [t_cpa])[0]
        assert -r[2] == pytest.approx(vmd, abs=1e-6)
        assert math.hypot(r[0], r[1]) == pytest.approx(abs(hmd), abs=1e-6)
        # the side: positive hmd to the right of the relative velocity u - v
        w = np.asarray(scenario.obstacle.velocity(0.0)) - np.asarray(scenario.velocity)
        right = np.array([-w[1], w[0]]) / math.hypot(w[0], w[1])
        assert r[:2] @ right == pytest.approx(hmd, abs=1e-6)
        # the 3D closest approach: t_cpa + w_d vmd / |w|^2, at |r_cpa|^2 - (r_cpa . w)^2 / |w|^2
        t3, d3 = _brute_cpa(scenario, 3 * t_cpa, axes=3)
        ww = w @ w
        assert t3 == pytest.approx(t_cpa + w[2] * vmd / ww, abs=1e-4)
        assert d3 == pytest.approx(math.sqrt(r @ r - (r @ w) ** 2 / ww), abs=1e-6)


def test_level_encounters_reach_the_3d_closest_approach_at_t_cpa():
    model = EncounterModel(**LEVEL)
    sample = model.sample(64, seed=2)
    for k, scenario in enumerate(model.scenarios(sample)):
        if scenario is None:
            continue
        row = sample.parameters.iloc[k]
        t_best, d_best = _brute_cpa(scenario, 3 * row["t_cpa"], axes=3)
        assert d_best == pytest.approx(math.hypot(row["hmd"], row["vmd"]), abs=1e-6)
        assert t_best == pytest.approx(row["t_cpa"], abs=1e-4)
        assert scenario.plane == "horizontal"


def test_starting_within_detection_is_a_status_not_an_error():
    model = EncounterModel(t_cpa=2.0)  # the intruder is close at the start
    sample = model.sample(16, seed=0)
    assert set(sample.status) == {"starts_within_detection"}
    assert model.scenarios(sample) == [None] * 16


def test_no_airspeed_and_no_closure_are_statuses():
    still = EncounterModel(own_speed=10.0, own_course=0.0, own_vertical_rate=0.0, wind=(10, 0, 0))
    assert set(still.sample(4, seed=0).status) == {"no_airspeed"}
    parallel = EncounterModel(own_speed=20.0, intruder_speed=20.0, relative_course=0.0)
    sample = parallel.sample(4, seed=0)
    assert set(sample.status) == {"no_closure"}
    assert encounter_scenarios(parallel, sample) == [None] * 4
    huge = EncounterModel(intruder_speed=1e49, t_cpa=100.0)
    assert set(huge.sample(4, seed=0).status) == {"out_of_range"}
    assert set(ENCOUNTER_STATUSES) >= {"ok", "no_airspeed", "no_closure", "out_of_range"}


def test_maneuvering_intruder_follows_its_arc_and_new_vertical_rate():
    model = EncounterModel(
        turn_probability=1.0,
        turn_rate=0.1,
        turn_start=5.0,
        turn_duration=10.0,
        vertical_change_probability=1.0,
        vertical_rate_change=2.0,
        vertical_change_start=8.0,
        t_cpa=60.0,
    )
    sample = model.sample(8, seed=4)
    for k, scenario in enumerate(model.scenarios(sample)):
        if scenario is None:
            continue
        row = sample.parameters.iloc[k]
        track = scenario.obstacle.motion
        assert isinstance(track, Track)
        u0 = track.velocity(0.0)
        c0 = np.asarray(scenario.obstacle.center)
        # straight until the turn: the CPA placement of the straight flight
        t = np.linspace(0.0, 5.0, 11)
        np.testing.assert_allclose(track.position(t), c0 + u0 * t[:, None], atol=1e-9)
        # the turn's waypoints lie on a circle of radius U / omega about its centre
        speed = math.hypot(u0[0], u0[1])
        heading = math.atan2(u0[1], u0[0])
        start = c0[:2] + u0[:2] * 5.0
        centre = start + speed / 0.1 * np.array([-math.sin(heading), math.cos(heading)])
        waypoints = np.asarray(track.waypoints)
        on_turn = (np.asarray(track.times) >= 5.0) & (np.asarray(track.times) <= 15.0)
        radii = np.linalg.norm(waypoints[on_turn, :2] - centre, axis=1)
        np.testing.assert_allclose(radii, speed / 0.1, rtol=1e-12)
        # after it: the heading turned by omega T, the speed kept, the climb rate changed
        after = track.velocity(20.0)
        assert math.atan2(after[1], after[0]) == pytest.approx(
            math.remainder(heading + 1.0, 2 * math.pi), abs=1e-12
        )
        assert math.hypot(after[0], after[1]) == pytest.approx(speed, rel=1e-12)
        assert -after[2] == pytest.approx(row["intruder_vertical_rate"] + 2.0, abs=1e-12)
        assert -track.velocity(7.0)[2] == pytest.approx(row["intruder_vertical_rate"], abs=1e-12)


# -- seeding and the normal map -------------------------------------------------------------


@pytest.mark.parametrize("method", ["random", "sobol"])
def test_same_seed_same_rows(method):
    model = EncounterModel()
    a = model.sample(32, seed=5, method=method)
    b = model.sample(32, seed=5, method=method)
    pd.testing.assert_frame_equal(a.parameters, b.parameters)
    c = model.sample(32, seed=6, method=method)
    assert not np.allclose(a.parameters["hmd"], c.parameters["hmd"])


def test_sobol_and_random_differ_and_sobol_warns_off_powers_of_two():
    model = EncounterModel()
    a = model.sample(32, seed=5, method="random")
    b = model.sample(32, seed=5, method="sobol")
    assert not np.allclose(a.parameters["hmd"], b.parameters["hmd"])
    with pytest.warns(UserWarning, match="power of 2"):
        model.sample(30, seed=5, method="sobol")


def test_sobol_points_are_the_normals_through_phi():
    model = EncounterModel()
    d = len(model.parameters)
    sample = model.sample(64, seed=9, method="sobol")
    points = qmc.Sobol(d, scramble=True, rng=9).random(64)
    np.testing.assert_allclose(special.ndtr(sample.unit_normal), points, atol=1e-12)


@pytest.mark.parametrize("method", ["random", "sobol"])
@pytest.mark.parametrize("proposal", [None, Proposal(hmd=stats.norm(0, 200))])
def test_from_unit_normal_gives_the_sample_again(method, proposal):
    model = EncounterModel()
    sample = model.sample(64, seed=3, method=method, proposal=proposal)
    again = model.from_unit_normal(sample.unit_normal, proposal=proposal)
    pd.testing.assert_frame_equal(again.parameters, sample.parameters)
    np.testing.assert_array_equal(again.weights, sample.weights)
    assert again.method == "unit_normal"


def test_the_normal_map_gives_each_marginal():
    model = EncounterModel()
    sample = model.sample(4096, seed=1, method="sobol")
    for name in ("own_speed", "hmd", "t_cpa", "turn_rate"):
        result = stats.kstest(sample.parameters[name], getattr(model, name).cdf)
        assert result.statistic < 0.01  # Sobol: far below the random 1.36 / sqrt(n) = 0.021
    assert sample.parameters["turn"].mean() == pytest.approx(0.2, abs=0.01)
    # the upper tail keeps its precision: u = 9 maps to the 1 - Phi(-9) quantile
    u = np.zeros((1, len(model.parameters)))
    u[0, model.parameters.index("t_cpa")] = 9.0
    t = model.from_unit_normal(u).parameters["t_cpa"].iloc[0]
    assert 60.0 - t == pytest.approx(20.0 * special.ndtr(-9.0), rel=1e-9)


def test_fixed_parameters_take_no_dimension():
    model = EncounterModel(**LEVEL, hmd=0.0)
    assert "hmd" not in model.parameters and "turn" not in model.parameters
    table = model.sample(8, seed=0).parameters
    assert (table["hmd"] == 0.0).all() and not table["turn"].any()
    # 13 continuous parameters and 2 flags, less 3 fixed and the 2 flags of probability 0
    assert len(model.parameters) == 10


# -- weights --------------------------------------------------------------------------------

# truncated to the nominal supports (+-3 H, +-3 V): every weight positive
NEAR = Proposal(
    hmd=stats.truncnorm(-3 * H / 150, 3 * H / 150, scale=150.0),
    vmd=stats.truncnorm(-3 * V / 30, 3 * V / 30, scale=30.0),
)


def _weighted(sample, values):
    """Weighted mean of values and its standard error."""
    x = sample.weights * values
    return x.mean(), x.std(ddof=1) / math.sqrt(len(x))


def test_weights_restore_the_nominal_model():
    model = EncounterModel()
    sample = model.sample(8192, seed=11, proposal=NEAR)
    w = sample.weights
    assert (w > 0).all()  # the proposal's support covers the nominal one
    mean, se = _weighted(sample, np.ones(len(w)))
    assert abs(mean - 1.0) < 4 * se
    # an NMAC at CPA: P(|hmd| < H) P(|vmd| < V) = 1/3 * 1/3 under the uniform nominal marginals
    table = sample.parameters
    nmac = (table["hmd"].abs() < H) & (table["vmd"].abs() < V)
    mean, se = _weighted(sample, nmac.to_numpy(float))
    assert abs(mean - 1 / 9) < 4 * se
    assert nmac.mean() > 0.4  # the proposal concentrates the samples there
    # E[hmd^2] of the uniform on +-3H: (3H)^2 / 3
    mean, se = _weighted(sample, table["hmd"].to_numpy() ** 2)
    assert abs(mean - 3 * H**2) < 4 * se


def test_weighted_histogram_matches_the_nominal_marginal():
    model = EncounterModel()
    sample = model.sample(8192, seed=12, proposal=NEAR)
    edges = np.linspace(-3 * H, 3 * H, 9)
    hmd = sample.parameters["hmd"].to_numpy()
    for lo, hi in itertools.pairwise(edges):
        inside = ((hmd >= lo) & (hmd < hi)).astype(float)
        mean, se = _weighted(sample, inside)
        assert abs(mean - 1 / 8) < 4 * se


def test_proposal_outside_the_nominal_support_weighs_zero():
    model = EncounterModel()
    sample = model.sample(2048, seed=1, proposal=Proposal(hmd=stats.norm(0, 300)))
    outside = sample.parameters["hmd"].abs() > 3 * H
    assert outside.any()
    assert (sample.weights[outside.to_numpy()] == 0).all()
    assert (sample.weights[~outside.to_numpy()] > 0).all()


# -- frames ---------------------------------------------------------------------------------


def test_wind_keeps_the_relative_motion_of_an_intruder():
    calm = EncounterModel(turn_probability=0.5, vertical_change_probability=0.5)
    windy = dataclasses.replace(calm, wind=(8.0, -5.0, 0.0))
    a, b = calm.sample(32, seed=3), windy.sample(32, seed=3)
    pd.testing.assert_frame_equal(a.parameters, b.parameters)
    kinds = set()
    for k, (sa, sb) in enumerate(zip(calm.scenarios(a), windy.scenarios(b), strict=True)):
        if sa is None:
            assert sb is None
            continue
        row = a.parameters.iloc[k]
        np.testing.assert_allclose(
            np.subtract(sb.velocity, sa.velocity), [-8.0, 5.0, 0.0], atol=1e-12
        )
        # straight flight and a change of vertical rate: the same relative motion throughout;
        # a turn is flown in the air mass, so the same up to its start
        end = row["turn_start"] if row["turn"] else 150.0
        t = np.linspace(0.0, end, 301)
        np.testing.assert_allclose(_relative(sb, t), _relative(sa, t), atol=1e-9)
        kinds.add((bool(row["turn"]), bool(row["vertical_change"])))
    assert len(kinds) == 4  # every kind of intruder was among them


def test_a_ground_fixed_obstacle_drifts_against_the_wind():
    wind = (4.0, -3.0, 0.5)
    mast = air_frame_obstacle(Obstacle([300.0, 20.0, -50.0], 5.0), wind)
    assert mast.motion == ConstantVelocity((-4.0, 3.0, -0.5))
    assert mast.center == (300.0, 20.0, -50.0) and mast.radius == 5.0
    moving = air_frame_obstacle(Obstacle([0, 0, 0], velocity=[10, 0, 0]), wind)
    assert moving.motion == ConstantVelocity((6.0, 3.0, -0.5))
    track = Track([0.0, 10.0], [[0, 0, 0], [100, 0, 0]])
    seen = air_frame_obstacle(Obstacle(None, motion=track), wind)
    np.testing.assert_allclose(
        seen.position([10.0, 20.0]), [[60.0, 30.0, -5.0], [120.0, 60.0, -10.0]], atol=1e-12
    )


# -- flown ----------------------------------------------------------------------------------


def test_sampled_scenarios_fly_as_encounters():
    model = EncounterModel(
        a_max=3 * G0,
        own_speed=stats.uniform(20, 5),
        intruder_speed=stats.uniform(10, 10),
        hmd=stats.uniform(-50, 100),
        vmd=stats.uniform(-10, 20),
        own_vertical_rate=0.0,
        intruder_vertical_rate=0.0,
        turn_probability=0.5,
        turn_start=stats.uniform(0, 10),
        vertical_change_probability=0.3,
        vertical_change_start=stats.uniform(0, 10),
    )
    scenarios = model.scenarios(model.sample(8, seed=0))
    flown = [s for s in scenarios if s is not None][:4]
    kinds = {type(s.obstacle.motion) for s in flown}
    assert kinds == {Track, ConstantVelocity}
    for scenario in flown:
        traj = simulate(scenario)
        assert traj.status == "ok"
        assert traj.events[0].name == "detection"  # a threat the law had to avoid
        assert traj.metrics().min_distance >= scenario.r_sphere * (1 - 1e-6)


# -- results and bad input ------------------------------------------------------------------


def test_sample_is_a_frozen_result_with_a_table():
    sample = EncounterModel().sample(4, seed=0, proposal=NEAR)
    assert isinstance(sample, EncounterSample) and len(sample) == 4
    table = sample.to_dataframe()
    assert list(table.columns[: len(CONTINUOUS_PARAMETERS) + 2]) == [
        *CONTINUOUS_PARAMETERS[:9],
        "turn",
        "turn_rate",
        "turn_start",
        "vertical_change",
        "vertical_rate_change",
        "vertical_change_start",
    ]
    np.testing.assert_array_equal(table["weight"], sample.weights)
    assert "EncounterSample" in sample._repr_html_() and "hmd, vmd" in sample._repr_html_()
    assert "t_cpa" in EncounterModel()._repr_html_()
    with pytest.raises(AttributeError):
        sample.weights = None
    with pytest.raises(ValueError):
        sample.weights[0] = 2.0


@pytest.mark.parametrize(
    ("changes", "name"),
    [
        ({"own_speed": stats.norm(25, 5)}, "own_speed"),
        ({"own_speed": -1.0}, "own_speed"),
        ({"intruder_speed": float("nan")}, "intruder_speed"),
        ({"t_cpa": 0.0}, "t_cpa"),
        ({"turn_start": stats.uniform(-5, 10)}, "turn_start"),
        ({"hmd": "wide"}, "hmd"),
        ({"hmd": True}, "hmd"),
        ({"turn_probability": 1.5}, "turn_probability"),
        ({"vertical_change_probability": -0.1}, "vertical_change_probability"),
        ({"turn_duration": 0.0}, "turn_duration"),
        ({"wind": (float("inf"), 0, 0)}, "wind"),
        ({"r_sphere": 10.0}, "r_sphere"),
        ({"detection_distance": 100.0}, "detection_distance"),
        ({"obstacle_radius": -1.0}, "obstacle_radius"),
        ({"a_max": 0.0}, "a_max"),
        ({"detection_distance": 1e60}, "detection_distance"),
    ],
)
def test_bad_model(changes, name):
    with pytest.raises(InvalidParameterError) as err:
        EncounterModel(**changes)
    assert err.value.parameter == name


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n": 0, "seed": 0}, "n"),
        ({"n": 2.0, "seed": 0}, "n"),
        ({"n": 4, "seed": -1}, "seed"),
        ({"n": 4, "seed": 0, "method": "lhs"}, "method"),
        ({"n": 4, "seed": 0, "proposal": {"hmd": stats.norm()}}, "proposal"),
        ({"n": 4, "seed": 0, "proposal": Proposal(hmd=stats.uniform(-10, 20))}, "proposal.hmd"),
    ],
)
def test_bad_sample(kwargs, name):
    with pytest.raises(InvalidParameterError) as err:
        EncounterModel().sample(**kwargs)
    assert err.value.parameter == name


def test_bad_proposal_and_normals():
    with pytest.raises(TypeError, match="airspeed"):
        Proposal(airspeed=stats.norm(30, 5))
    with pytest.raises(InvalidParameterError, match="frozen"):
        Proposal(hmd=0.0)
    with pytest.raises(InvalidParameterError):
        Proposal()
    with pytest.raises(InvalidParameterError, match="fixed"):
        EncounterModel(hmd=0.0).sample(4, seed=0, proposal=Proposal(hmd=stats.norm(0, 9)))
    model = EncounterModel()
    d = len(model.parameters)
    with pytest.raises(InvalidParameterError, match="shape"):
        model.from_unit_normal(np.zeros((3, d + 1)))
    with pytest.raises(InvalidParameterError, match="finite"):
        model.from_unit_normal(np.full((1, d), np.nan))
    with pytest.raises(InvalidParameterError):
        model.scenarios(pd.DataFrame())
    with pytest.raises(InvalidParameterError):
        encounter_scenarios("model", model.sample(1, seed=0))
    with pytest.raises(InvalidParameterError):
        air_frame_obstacle(Obstacle([0, 0, 0]), [1, 2])
