"""Encounter metrics, mitigated and unmitigated: the straight flight against the closed form of
straight relative motion, the refined least separation against other samplings and dense brute
force, NMAC and DO-365 well-clear against brute-force time stepping of the standard's own
definitions (written out here in numpy), an induced NMAC, a failed flight, and bad input."""

import math

import numpy as np
import pytest

from ccm_opt import InvalidParameterError, Obstacle, Scenario
from ccm_opt.models.well_clear import (
    DO365_PHASE1,
    NMAC_THRESHOLDS,
    NMACThresholds,
    WellClearThresholds,
)
from ccm_opt.sim.guidance import ReactiveGuidance
from ccm_opt.sim.obstacles import Track
from ccm_opt.sim.replay import simulate
from ccm_opt.studies.encounters import intruder_scenario
from ccm_opt.studies.safety import measurement as em
from ccm_opt.studies.safety.measurement import (
    EncounterAssessment,
    EncounterMetrics,
    StraightFlight,
    assess_encounters,
    encounter_metrics,
    unmitigated_flight,
)

OWN = np.array([75.0, 0.0, 0.0])  # north at 75 m/s, from the origin
SMALL = WellClearThresholds(
    dthr=300.0, dmod=250.0, taumod=6.0, hmd_star=280.0, zthr=60.0, tcoa=3.0
)
"""Well-clear thresholds scaled to the small encounters here (a TCOA, so its test counts)."""


def across(miss, w):
    """The part of ``miss`` perpendicular to the relative velocity ``w``: the miss vector."""
    m = np.asarray(miss, dtype=float)
    return m - (m @ w) / (w @ w) * w


def encounter(miss, t_cpa, intruder_velocity, *, start=(0.0, 0.0, 0.0), own=OWN):
    """A constant-velocity intruder whose straight relative motion has closest approach
    ``across(miss, w)`` (``r(t_cpa)``) at ``t_cpa``; r_sphere 50 m, dd 100 m."""
    u = np.asarray(intruder_velocity, dtype=float)
    w = own - u  # r(t) = r0 - w t
    c0 = np.asarray(start) + across(miss, w) + w * t_cpa
    plane = "horizontal" if own[2] == 0 else "3d"
    return Scenario(start, tuple(own), Obstacle(c0, 10.0, velocity=u), 50.0, 100.0, plane=plane)


def closed_form(scenario, t_final):
    """The least distance of ``r0 - w t`` over [0, t_final] and its time (no sampling)."""
    r0 = np.subtract(scenario.obstacle.center, scenario.start)
    w = np.asarray(scenario.velocity) - scenario.obstacle.velocity(0.0)
    t = min(max(float(r0 @ w / (w @ w)), 0.0), t_final)
    return float(np.linalg.norm(r0 - w * t)), t


def relative_motion(scenario, t):
    """``r(t)`` and ``v(t)`` of the straight flight, stepped from the models directly."""
    own = np.asarray(scenario.start) + np.multiply.outer(t, scenario.velocity)
    r = scenario.obstacle.position(t) - own
    v = np.asarray(scenario.velocity) - scenario.obstacle.velocity(t)
    return r, v


def lost_well_clear(r, v, th):
    """DO-365's loss of well-clear, row-wise, written from the standard: horizontally
    ``range <= DTHR`` or ``0 <= tau_mod <= TAUMOD`` and ``HMD <= HMD*``; vertically
    ``|dh| <= ZTHR`` or ``0 <= t_coa <= TCOA``."""
    sh, vh = r[:, :2], v[:, :2]
    rng = np.hypot(sh[:, 0], sh[:, 1])
    rv = np.einsum("ij,ij->i", sh, vh)
    vv = np.einsum("ij,ij->i", vh, vh)
    with np.errstate(divide="ignore", invalid="ignore"):
        tau = np.where(rng > th.dmod, np.where(rv > 0, (rng**2 - th.dmod**2) / rv, np.inf), 0)
        t_cpa = np.where(vv > 0, np.maximum(rv / vv, 0.0), 0.0)
        dz, vz = r[:, 2], v[:, 2]
        t_coa = np.where(dz == 0, 0.0, np.where(dz * vz > 0, dz / vz, np.inf))
    hmd = np.linalg.norm(sh - vh * t_cpa[:, None], axis=1)
    horizontal = (rng <= th.dthr) | ((tau >= 0) & (tau <= th.taumod) & (hmd <= th.hmd_star))
    vertical = (np.abs(dz) <= th.zthr) | ((t_coa >= 0) & (t_coa <= th.tcoa))
    return horizontal & vertical


def refined_minimum(f, t0, t1, points=2001, rounds=8):
    """The least value of ``f`` on [t0, t1] by dense sampling, refined around the sampled
    minimum (each round narrows the window to two grid steps); and where."""
    lo, hi = t0, t1
    for _ in range(rounds):
        t = np.linspace(lo, hi, points)
        k = int(np.argmin(f(t)))
        step = (hi - lo) / (points - 1)
        lo, hi = max(t0, t[k] - step), min(t1, t[k] + step)
    t = np.linspace(lo, hi, points)
    k = int(np.argmin(f(t)))
    return float(f(t)[k]), float(t[k])


# encounters: (miss at CPA, time of CPA, intruder velocity); level, climbing, crossing
CASES = [
    ((0.0, 80.0, 0.0), 12.0, (-25.0, 0.0, 0.0)),
    ((0.0, -40.0, 20.0), 9.3, (0.0, 30.0, -2.0)),
    ((30.0, 30.0, -45.0), 14.7, (20.0, -40.0, 3.0)),
    ((0.0, 0.0, 0.0), 8.0, (-60.0, 10.0, 0.0)),
    ((0.0, 150.0, 35.0), 11.1, (40.0, 0.0, 0.0)),
]


@pytest.mark.parametrize(("miss", "t_cpa", "u"), CASES)
def test_the_straight_flight_meets_the_closed_form_of_straight_relative_motion(miss, t_cpa, u):
    s = encounter(miss, t_cpa, u)
    flight = unmitigated_flight(s, t_final=30.0, dt=0.07)
    assert isinstance(flight, StraightFlight)
    assert flight.t[0] == 0.0 and flight.t[-1] == 30.0 and np.all(np.diff(flight.t) > 0)
    np.testing.assert_allclose(flight.position, np.outer(flight.t, OWN), rtol=0, atol=1e-12)
    m = encounter_metrics(s, flight)
    least, when = closed_form(s, 30.0)
    w = OWN - np.asarray(u)
    assert least == pytest.approx(float(np.linalg.norm(across(miss, w))), abs=1e-9)  # as built
    assert m.min_distance == pytest.approx(least, abs=1e-9)
    assert m.min_distance_time == pytest.approx(when, abs=1e-9)
    assert (m.status, m.failed, m.maneuver_time) == ("ok", False, m.maneuver_time)
    assert math.isnan(m.maneuver_time) and m.t_end == 30.0
    assert m.sphere_violated == (least < 50.0)
    assert m.sphere_violation_depth == pytest.approx(max(50.0 - least, 0.0), abs=1e-9)


@pytest.mark.parametrize(("miss", "t_cpa", "u"), CASES)
def test_the_refined_least_distance_does_not_depend_on_the_sampling(miss, t_cpa, u):
    s = encounter(miss, t_cpa, u)
    a = encounter_metrics(s, unmitigated_flight(s, t_final=25.0, dt=0.01))
    b = encounter_metrics(s, unmitigated_flight(s, t_final=25.0, dt=0.613))
    assert abs(a.min_distance - b.min_distance) <= 1e-9
    assert abs(a.min_distance_time - b.min_distance_time) <= 1e-7
    # the NMAC's entry is a closed form too, and well-clear's is bisected to the step's 2**-60
    assert a.nmac == b.nmac
    assert a.nmac_horizontal_separation == pytest.approx(b.nmac_horizontal_separation, abs=1e-9)
    if a.nmac:
        assert abs(a.nmac_time - b.nmac_time) <= 1e-9
    fine, coarse = (
        encounter_metrics(s, unmitigated_flight(s, t_final=25.0, dt=step), well_clear=SMALL)
        for step in (0.01, 0.613)
    )
    assert fine.loss_of_well_clear == coarse.loss_of_well_clear
    if fine.loss_of_well_clear:
        assert abs(fine.loss_of_well_clear_time - coarse.loss_of_well_clear_time) <= 1e-9
        assert abs(fine.loss_of_well_clear_duration - coarse.loss_of_well_clear_duration) <= 1e-9
    # against dense brute force of the relative motion, not the samples
    dense, when = refined_minimum(
        lambda t: np.linalg.norm(relative_motion(s, t)[0], axis=1), 0.0, 25.0
    )
    assert abs(b.min_distance - dense) <= 1e-9
    if dense > 1.0:  # a sharp minimum's time is defined; a graze's only to the distance
        assert abs(b.min_distance_time - when) <= 1e-6


def test_a_turning_intruders_straight_flight_is_measured_at_its_waypoints_too():
    track = Track(
        [0.0, 6.0, 9.5, 30.0], [[900, -300, 0], [700, -100, 0], [690, 60, 5], [0, 200, 5]]
    )
    s = Scenario((0, 0, 0), tuple(OWN), Obstacle(None, 10.0, motion=track), 50.0, 100.0)
    flight = unmitigated_flight(s, t_final=25.0, dt=0.37)
    assert {6.0, 9.5} <= set(flight.t.tolist())
    m = encounter_metrics(s, flight)
    fine = encounter_metrics(s, unmitigated_flight(s, t_final=25.0, dt=0.004))
    assert abs(m.min_distance - fine.min_distance) <= 1e-9

    def distance(t):
        return np.linalg.norm(relative_motion(s, t)[0], axis=1)

    grid = np.linspace(0.0, 25.0, 250_001)
    k = int(np.argmin(distance(grid)))
    dense, _ = refined_minimum(distance, grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)])
    assert abs(m.min_distance - dense) <= 1e-9


def random_encounters(n, seed):
    """Constant-velocity encounters around the NMAC cylinder and the SMALL well-clear."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        heading = rng.uniform(-math.pi, math.pi)
        speed = rng.uniform(0.0, 60.0)
        u = (speed * math.cos(heading), speed * math.sin(heading), rng.uniform(-6.0, 6.0))
        miss = (0.0, rng.uniform(-250.0, 250.0), rng.uniform(-70.0, 70.0))
        out.append(encounter(miss, rng.uniform(8.0, 20.0), u))
    return out


STEP = 1e-3  # the brute force's time step [s]


@pytest.mark.parametrize("s", random_encounters(12, 7))
def test_nmac_of_the_straight_flight_is_the_brute_force_one(s):
    m = encounter_metrics(s, unmitigated_flight(s, t_final=30.0, dt=0.25))
    t = np.arange(0.0, 30.0 + STEP / 2, STEP)
    r, v = relative_motion(s, t)
    h, z = np.hypot(r[:, 0], r[:, 1]), np.abs(r[:, 2])
    H, Z = NMAC_THRESHOLDS.horizontal, NMAC_THRESHOLDS.vertical
    rate = float(np.max(np.linalg.norm(v, axis=1))) * STEP  # the most a step moves
    inside = (h < H) & (z < Z)
    best_h = np.min(np.where(z < Z, h, np.inf))
    best_v = np.min(np.where(h < H, z, np.inf))
    if np.isfinite(best_h):  # exact, so at most what the brute force samples, and close
        assert best_h - rate <= m.nmac_horizontal_separation <= best_h + 1e-9
    if np.isfinite(best_v):
        assert best_v - rate <= m.nmac_vertical_separation <= best_v + 1e-9
    if abs(m.nmac_horizontal_separation - H) > rate:  # not a graze of the cylinder
        assert m.nmac == bool(inside.any())
    if inside.any() and m.nmac:
        assert t[np.argmax(inside)] - STEP <= m.nmac_time <= t[np.argmax(inside)] + 1e-9
    assert m.nmac == (m.nmac_horizontal_separation < H) == (m.nmac_vertical_separation < Z)


def test_the_random_encounters_meet_the_cylinder_and_well_clear_both_ways():
    # the brute-force comparisons are not vacuous: some cases are NMACs, some not
    found = [
        encounter_metrics(s, unmitigated_flight(s, 30.0, 0.25)) for s in random_encounters(12, 7)
    ]
    flags = {m.nmac for m in found}
    assert flags == {True, False}
    lost = [
        encounter_metrics(s, unmitigated_flight(s, 30.0, 0.25), well_clear=SMALL)
        for s in random_encounters(12, 7)
    ]
    assert {m.loss_of_well_clear for m in lost} == {True, False}


@pytest.mark.parametrize("s", random_encounters(12, 7))
def test_loss_of_well_clear_of_the_straight_flight_is_the_brute_force_one(s):
    m = encounter_metrics(s, unmitigated_flight(s, t_final=30.0, dt=0.25), well_clear=SMALL)
    t = np.arange(0.0, 30.0 + STEP / 2, STEP)
    lost = lost_well_clear(*relative_motion(s, t), SMALL)
    assert m.loss_of_well_clear == bool(lost.any())
    if not lost.any():
        assert math.isnan(m.loss_of_well_clear_time) and m.loss_of_well_clear_duration == 0.0
        return
    first = t[np.argmax(lost)]
    assert first - STEP <= m.loss_of_well_clear_time <= first + 1e-9
    changes = int(np.count_nonzero(lost[1:] != lost[:-1]))
    assert abs(m.loss_of_well_clear_duration - STEP * lost[1:].sum()) <= STEP * (changes + 1)


def test_the_well_clear_of_a_head_on_pass_is_the_hand_computed_one():
    # 100 m to the side, closing at 100 m/s, 750 m apart: tau_mod (DMOD 200 m) reaches 2 s at
    # 300 m ahead (x**2 - 200 x - 30000 = 0), range leaves 200 m at 173.2 m behind
    s = intruder_scenario("head-on", 25.0, miss=100.0)
    small = WellClearThresholds(dthr=200, dmod=200, taumod=2, hmd_star=200, zthr=50)
    m = encounter_metrics(s, unmitigated_flight(s, dt=0.1), well_clear=small)
    assert m.loss_of_well_clear_time == pytest.approx(4.5, abs=1e-9)
    exit_time = 7.5 + math.sqrt(200.0**2 - 100.0**2) / 100.0
    assert m.loss_of_well_clear_duration == pytest.approx(exit_time - 4.5, abs=1e-9)
    wide = WellClearThresholds(dthr=200, dmod=200, taumod=2, hmd_star=90, zthr=50)
    m = encounter_metrics(s, unmitigated_flight(s, dt=0.1), well_clear=wide)
    entry = 7.5 - math.sqrt(200.0**2 - 100.0**2) / 100.0  # HMD 100 m > HMD*: the range only
    assert m.loss_of_well_clear_time == pytest.approx(entry, abs=1e-9)


@pytest.mark.parametrize("case", [("head-on", 25.0), ("crossing", 25.0), ("oblique", 40.0)])
def test_the_flown_laws_metrics_meet_the_replays_own_refinement(case):
    s = intruder_scenario(*case, r_sphere=200.0, detection_distance=800.0)
    traj = simulate(s)
    m = encounter_metrics(s, traj)
    row = traj.obstacle_metrics().iloc[0]  # the replay's Hermite search between samples
    assert m.min_distance == pytest.approx(row.min_distance, rel=1e-12, abs=1e-9)
    assert m.min_distance <= traj.metrics().min_distance  # never above the least sample
    assert m.maneuver_time == traj.events[0].time and traj.events[0].name == "detection"
    assert not m.sphere_violated and not m.nmac and m.status == traj.status == "ok"
    # level flight: the horizontal separation at the cylinder's height is the 3-D one
    assert m.nmac_horizontal_separation == pytest.approx(m.min_distance, abs=1e-9)
    assert m.nmac_vertical_separation == math.inf


def test_a_law_misled_by_a_phantom_induces_an_nmac():
    # the straight flight misses the intruder by 250 m; the law, told of a phantom on the
    # path, keeps 150 m from the phantom on the intruder's side: 100 m from the intruder
    real = Scenario((0, 0, 0), (75, 0, 0), Obstacle((900, 250, 0), 20.0), 150.0, 600.0)
    phantom = Obstacle((900, 0, 0), 20.0)
    result = assess_encounters(
        [real], guidance=lambda s: ReactiveGuidance(s.replace(obstacle=phantom))
    )
    row = result.table.iloc[0]
    assert row.unmitigated_min_distance == pytest.approx(250.0, abs=1e-9)
    assert row.min_distance == pytest.approx(100.0, abs=1e-6)
    assert bool(row.nmac) and not bool(row.unmitigated_nmac) and bool(row.induced_nmac)
    assert row.status == "Sphere_Violated" and not bool(row.failed)
    counts = result.summary()
    assert (counts["induced_nmac"], counts["resolved_nmac"], counts["nmac"]) == (1, 0, 1)


def test_a_failed_flight_is_a_row_with_its_status_counted(monkeypatch):
    from ccm_opt.sim import replay

    cases = [intruder_scenario("head-on", 25.0), intruder_scenario("crossing", 25.0)]
    monkeypatch.setattr(replay.flight, "CALL_BUDGET", -(10**9))  # no integrator call allowed
    result = assess_encounters(cases, engine="single")
    assert len(result) == 2 and result.table["case"].tolist() == [0, 1]
    assert result.table["status"].tolist() == ["Guidance_Stalled"] * 2
    assert result.table["failed"].tolist() == [True, True]
    assert result.summary()["failed"] == 2
    # the baseline is still flown in full; a failed flight resolves nothing
    assert result.table["unmitigated_nmac"].all() and not result.table["resolved_nmac"].any()
    assert (result.table["unmitigated_t_end"] > 60.0).all()


def test_the_assessment_table_reads_both_flights_of_each_encounter_in_order():
    cases = [
        intruder_scenario("head-on", 25.0, miss=400.0),
        intruder_scenario("crossing", 25.0, r_sphere=200.0, detection_distance=800.0),
    ]
    result = assess_encounters(cases, nmac=NMAC_THRESHOLDS, well_clear=DO365_PHASE1)
    assert isinstance(result, EncounterAssessment)
    table = result.to_dataframe()
    assert table["name"].tolist() == [c.name for c in cases]
    for k, sc in enumerate(cases):  # a row is encounter_metrics of the two flights
        straight = unmitigated_flight(sc, t_final=table["t_end"].iloc[k])
        expected = encounter_metrics(sc, straight)
        for name, value in expected.to_dict().items():
            if name == "failed":  # a straight flight never fails: no column
                continue
            assert table[f"unmitigated_{name}"].iloc[k] == value or (
                isinstance(value, float) and math.isnan(value)
            )
    assert table["status"].tolist() == ["No_Maneuver", "ok"]
    assert "EncounterAssessment" in result._repr_html_()
    table.loc[0, "nmac"] = True  # a copy
    assert not result.table["nmac"].iloc[0]


def test_an_optimal_radius_is_the_one_sized_for_the_encounter():
    from ccm_opt import G0, Vehicle, resolve_radius

    s = Scenario(
        (0, 0, 0),
        (75, 0, 0),
        Obstacle((1100, 30, 0), 50.0),
        "optimal",
        300.0,
        vehicle=Vehicle(a_max=5 * G0),
    )
    sized = resolve_radius(s).r_sphere
    flight = unmitigated_flight(s, dt=0.1)
    assert flight.scenario.r_sphere == sized
    m = encounter_metrics(s, flight)
    assert m.r_sphere == sized and m.min_distance == pytest.approx(30.0, abs=1e-9)
    assert m.sphere_violation_depth == pytest.approx(sized - 30.0, abs=1e-9)


def test_encounter_metrics_is_a_frozen_record_with_a_dict_and_html():
    s = intruder_scenario("head-on", 25.0, miss=100.0)
    m = encounter_metrics(s, unmitigated_flight(s, dt=0.1))
    assert isinstance(m, EncounterMetrics)
    with pytest.raises(AttributeError):
        m.nmac = False
    assert m.to_dict()["min_distance"] == m.min_distance
    assert "min_distance" in m._repr_html_()
    assert list(unmitigated_flight(s, t_final=1.0, dt=0.5).to_dataframe().columns)[:2] == [
        "t",
        "north",
    ]


def test_bad_input_is_refused_before_any_work(monkeypatch):
    s = intruder_scenario("head-on", 25.0)
    flight = unmitigated_flight(s, t_final=5.0)
    other = unmitigated_flight(intruder_scenario("crossing", 25.0), t_final=5.0)
    with pytest.raises(InvalidParameterError, match=r"^scenario='head-on': must be a Scenario"):
        encounter_metrics("head-on", flight)
    with pytest.raises(
        InvalidParameterError, match=r"^trajectory=.*not a flight of this scenario"
    ):
        encounter_metrics(s, other)
    with pytest.raises(InvalidParameterError, match=r"^trajectory=.*must be a Trajectory"):
        encounter_metrics(s, {"t": flight.t})
    with pytest.raises(InvalidParameterError, match=r"^nmac=.*must be NMACThresholds"):
        encounter_metrics(s, flight, nmac=(152.4, 30.48))
    with pytest.raises(InvalidParameterError, match=r"^well_clear=.*must be WellClearThresholds"):
        encounter_metrics(s, flight, well_clear=NMAC_THRESHOLDS)
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(InvalidParameterError, match=r"^horizontal="):
            NMACThresholds(horizontal=bad, vertical=30.0)
        with pytest.raises(InvalidParameterError, match=r"^zthr="):
            WellClearThresholds(1000.0, 1000.0, 35.0, 1000.0, bad)
    for name, value in (("dt", 0.0), ("dt", -0.1), ("t_final", math.inf), ("t_final", -3.0)):
        with pytest.raises(InvalidParameterError, match=rf"^{name}="):
            unmitigated_flight(s, **{name: value})
    with pytest.raises(InvalidParameterError, match=r"^dt=.*samples"):
        unmitigated_flight(s, t_final=1e6, dt=1e-6)
    field = Scenario(
        (0, 0, 0),
        (30, 0, 0),
        obstacles=[Obstacle([300, 10, 0]), Obstacle([700, -20, 0])],
        r_sphere=50.0,
        detection_distance=150.0,
    )
    with pytest.raises(InvalidParameterError, match=r"^scenario=.*field of 2 obstacles"):
        unmitigated_flight(field)
    monkeypatch.setattr(em, "simulate_batch", lambda *a, **k: pytest.fail("flown"))
    with pytest.raises(InvalidParameterError, match=r"^scenarios\[1\]='x': must be a Scenario"):
        assess_encounters([s, "x"])
    with pytest.raises(InvalidParameterError, match=r"^scenarios\[0\]=.*field of 2"):
        assess_encounters([field])
    with pytest.raises(InvalidParameterError, match=r"^scenarios=3: must be a sequence"):
        assess_encounters(3)
    for name, value in (("engine", "fast"), ("maneuver", "loop"), ("dt", 0.0)):
        with pytest.raises(InvalidParameterError, match=rf"^{name}="):
            assess_encounters([s], **{name: value})
    with pytest.raises(InvalidParameterError, match=r"^nmac="):
        assess_encounters([s], nmac=None)
