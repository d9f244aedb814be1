"""The encounter sizing: the radius problem against an intruder at constant velocity.

Checked against the static radius problem (the limit U = 0), against an independent
construction of the planned path sampled densely against the moving obstacle, against the
KKT conditions, and across single and batched solves.
"""

import numpy as np
import pytest

from ccm_opt import G0, optimize_radius_batch
from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.intruder_geometry import encounter_clearance, predicted_passage
from ccm_opt.optimize import optimize_encounter, optimize_encounter_batch
from ccm_opt.studies.thesis import TABLE4, TABLE6

A_MAX = 5 * G0


def _static_cases():
    dd4 = np.array(TABLE4["detection_distance"], dtype=float)
    v6 = np.array(TABLE6["speed"], dtype=float)
    v = np.concatenate([np.full(dd4.size, TABLE4["speed"]), v6])
    dd = np.concatenate([dd4, np.full(v6.size, TABLE6["detection_distance"])])
    return v, dd


def _close(a, b, rtol=1e-9, atol=1e-12):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.all(np.abs(a - b) <= atol + rtol * np.abs(b))


@pytest.mark.parametrize(
    ("objective", "weight"),
    [
        ("thesis", None),
        ("energy", None),
        pytest.param("energy_time", 300.0, marks=pytest.mark.slow),
    ],
)
def test_static_limit_is_the_radius_problem(objective, weight):
    # Tables 5 and 7 (parameters of Tables 4 and 6), U = 0: the same radius, cost, multipliers
    v, dd = _static_cases()
    ref = optimize_radius_batch(v, dd, 50.0, A_MAX, objective=objective, time_weight=weight)
    got = optimize_encounter_batch(
        v, dd, 50.0, A_MAX, 0.0, 0.0, objective=objective, time_weight=weight, shortfall=False
    )
    assert got["feasible"].tolist() == ref["feasible"].tolist()
    ok = ref["feasible"].to_numpy()
    assert (got["status"][~ok] == "Infeasible_Limits").all()
    assert _close(got["r_sphere"][ok], ref["r_sphere"][ok])
    assert _close(got["cost"][ok], ref["cost"][ok])
    scale = ref["cost"][ok].to_numpy()
    pairs = [
        ("mu_a_region2", "mu_a_region2"),
        ("mu_a_region13", "mu_a_region13"),
        ("mu_clearance", "mu_obstacle"),
        ("mu_detection", "mu_detection"),
    ]
    for mine, theirs in pairs:
        assert _close(got[mine][ok] / scale, ref[theirs][ok] / scale, atol=1e-9), mine
    assert (got["min_distance"][ok] == got["r_sphere"][ok]).all() or _close(
        got["min_distance"][ok], got["r_sphere"][ok]
    )


def test_static_limit_with_the_obstacle_radius_binding():
    # a large obstacle: Eq. 6.11's R >= r_obstacle is the active constraint, as the clearance
    ref = optimize_radius_batch(75.0, 400.0, 150.0, A_MAX, objective="energy")
    got = optimize_encounter(75.0, 400.0, 150.0, A_MAX, 0.0, 0.0, objective="energy")
    assert ref["active"][0] == "lower" and got.active == "clearance"
    assert _close(got.r_sphere, 150.0) and _close(got.cost, ref["cost"][0])
    assert _close(got.multipliers.clearance, ref["mu_obstacle"][0])


def _path(sol, t):
    """The three arcs rebuilt from the solution's radii and predicted point (independent)."""
    s = sol.side
    cp = np.array([sol.predicted_x, s * sol.predicted_y])  # turn side up
    c1 = np.array([0.0, sol.r2])
    c3 = np.array([2 * cp[0], sol.r2])
    # tangent points: on the segments between centres
    e1 = c1 + (cp - c1) * sol.r2 / (sol.r2 + sol.r_sphere)
    e3 = c3 + (cp - c3) * sol.r2 / (sol.r2 + sol.r_sphere)
    ang = lambda c, p: np.arctan2(p[1] - c[1], p[0] - c[0])  # noqa: E731
    a1s, a2s, a3s = ang(c1, np.zeros(2)), ang(cp, e1), ang(c3, e3)
    # regions 1 and 3 turn counterclockwise (towards the turn), region 2 clockwise
    a1e = a1s + (ang(c1, e1) - a1s) % (2 * np.pi)
    a2e = a2s - (a2s - ang(cp, e3)) % (2 * np.pi)
    a3e = a3s + (ang(c3, np.array([2 * cp[0], 0.0])) - a3s) % (2 * np.pi)
    l1 = sol.r2 * abs(a1e - a1s)
    l2 = sol.r_sphere * abs(a2e - a2s)
    l3 = sol.r2 * abs(a3e - a3s)
    dist = sol.speed * t
    pts = np.empty((t.size, 2))
    for lo, length, c, rad, a0, a1 in (
        (0, l1, c1, sol.r2, a1s, a1e),
        (l1, l2, cp, sol.r_sphere, a2s, a2e),
        (l1 + l2, l3, c3, sol.r2, a3s, a3e),
    ):
        on = (dist >= lo) & (dist <= lo + length)
        a = a0 + (a1 - a0) * (dist[on] - lo) / length
        pts[on] = c + rad * np.column_stack([np.cos(a), np.sin(a)])
    end = dist > l1 + l2 + l3
    pts[end] = np.column_stack([2 * cp[0] + dist[end] - (l1 + l2 + l3), 0 * dist[end]])
    pts[:, 1] *= s
    return pts, (l1 + l2 + l3) / sol.speed


def _obstacle(sol, t):
    u = sol.intruder_speed * np.array([np.cos(sol.crossing_angle), np.sin(sol.crossing_angle)])
    return np.array([sol.detection_distance, 0.0]) + t[:, None] * u


ENCOUNTERS = [
    (75.0, 600.0, 25.0, np.pi),  # head-on
    (75.0, 500.0, 40.0, 0.0),  # overtaking a slower intruder
    (75.0, 800.0, 150.0, np.pi),  # a faster intruder, head-on
    (75.0, 500.0, 5.0, 2.0),  # crossing
    (60.0, 400.0, 20.0, -2.7),  # crossing from the left, shallow
    (75.0, 450.0, 30.0, 2.9),
]


@pytest.mark.parametrize(("v", "dd", "u", "theta"), ENCOUNTERS)
def test_feasible_plan_keeps_the_clearance(v, dd, u, theta):
    sol = optimize_encounter(v, dd, 50.0, A_MAX, u, theta)
    assert sol.feasible and sol.status == "Solve_Succeeded", sol.detail
    # the predicted point is where the obstacle is at passage
    assert _close(
        np.hypot(sol.predicted_x - dd, sol.predicted_y), u * sol.t_pass, rtol=1e-9, atol=1e-9
    )
    t_total = (
        2
        * (sol.r2 + sol.r_sphere)
        * predicted_passage.named(v, dd, u, theta, sol.side, sol.r_sphere)["chi1"]
        / v
    )
    t = np.linspace(0.0, 3 * t_total + 20 * dd / v, 400001)
    pts, total = _path(sol, t)
    assert _close(total, t_total, rtol=1e-9)
    dist = np.linalg.norm(pts - _obstacle(sol, t), axis=1)
    assert dist.min() >= 50.0 * (1 - 1e-6)
    # the plan regains the commanded path: heading and lateral position zero after the rejoin
    assert np.all(pts[t > t_total, 1] == 0.0)
    assert max(sol.a_region2, sol.a_region13) <= A_MAX * (1 + 1e-9)
    # the reported least distance is the brute force one (the dense grids differ)
    assert sol.min_distance == pytest.approx(dist.min(), rel=1e-4)
    assert sol.kkt.satisfied(1e-8)


def test_clearance_bound_is_below_the_true_distance():
    rng = np.random.default_rng(13)
    for _ in range(40):
        v, dd = rng.uniform(30, 90), rng.uniform(300, 900)
        u, theta, side = rng.uniform(0, 0.9 * v), rng.uniform(-np.pi, np.pi), rng.choice([-1, 1])
        rs = rng.uniform(v**2 / A_MAX, 0.6 * dd)
        p = predicted_passage.named(v, dd, u, theta, side, rs)
        if not (p["along"] > 0 and p["offset"] < rs and rs < p["range"]):
            continue
        bound = encounter_clearance.named(v, dd, u, theta, side, rs, 0.0)["distance_bound"]

        class Sol:  # the fields _path reads
            pass

        sol = Sol()
        sol.speed, sol.side, sol.r_sphere, sol.r2 = v, side, rs, p["r2"]
        sol.predicted_x, sol.predicted_y = p["along"], -side * p["offset"]
        sol.intruder_speed, sol.crossing_angle, sol.detection_distance = u, theta, dd
        t_total = 2 * (p["r2"] + rs) * p["chi1"] / v
        t = np.linspace(0.0, 3 * t_total + 50 * dd / v, 200001)
        pts, _ = _path(sol, t)
        true = np.linalg.norm(pts - _obstacle(sol, t), axis=1).min()
        assert bound <= true * (1 + 1e-9)


def test_multipliers_are_non_negative_and_complementary():
    rng = np.random.default_rng(7)
    n = 24
    df = optimize_encounter_batch(
        rng.uniform(40, 90, n),
        rng.uniform(400, 900, n),
        rng.uniform(0, 120, n),
        A_MAX,
        rng.uniform(0, 30, n),
        rng.uniform(-np.pi, np.pi, n),
        objective="energy",
        shortfall=False,
    )
    solved = df[df["status"] == "Solve_Succeeded"]
    assert len(solved) >= 5
    mu = solved[[c for c in df.columns if c.startswith("mu_")]].to_numpy()
    assert (mu >= 0).all()
    for col in (
        "kkt_stationarity",
        "kkt_primal_feasibility",
        "kkt_complementarity",
        "kkt_dual_feasibility",
    ):
        assert (solved[col] <= 1e-8).all(), col
    # the energy grows with R: a lower-type constraint is always active
    assert (solved["active"] != "interior").all()


@pytest.mark.parametrize(
    ("dd", "u", "theta"),
    [
        (250.0, 60.0, np.pi),
        pytest.param(400.0, 150.0, np.pi, marks=pytest.mark.slow),
        pytest.param(100.0, 20.0, 0.0, marks=pytest.mark.slow),
    ],
    ids=["head-on", "faster", "overtaking"],
)
def test_encounters_that_cannot_be_won_report_the_shortfall(dd, u, theta):
    sol = optimize_encounter(75.0, dd, 50.0, A_MAX, u, theta)
    assert not sol.feasible
    assert sol.status in ("Infeasible_Limits", "Infeasible_Encounter")
    assert np.isnan(sol.r_sphere) and np.isnan(sol.kkt.stationarity)
    need = sol.detection_distance_needed
    assert need > dd and f"{need:.6g}" in sol.detail
    # the needed distance is the edge: just beyond it the encounter is won, just short not
    assert optimize_encounter(75.0, need * 1.001, 50.0, A_MAX, u, theta).feasible
    assert not optimize_encounter(
        75.0, need * 0.995, 50.0, A_MAX, u, theta, shortfall=False
    ).feasible


def test_static_needed_distance_is_the_closed_form():
    # static, a_max-infeasible: the range needed solves R_max13(dd) = V**2/a_max (Eq. 6.13),
    # dd**2 = k**2 + 2 k**2 with k = V**2 / a_max
    sol = optimize_encounter(75.0, 150.0, 50.0, A_MAX, 0.0, 0.0)
    k = 75.0**2 / A_MAX
    assert sol.status == "Infeasible_Limits"
    assert sol.detection_distance_needed == pytest.approx(np.sqrt(3) * k, rel=2e-6)


@pytest.mark.slow
def test_infeasible_encounter_keeps_less_than_the_sphere():
    # the protected radius out of reach of a_max, a head-on intruder: radii exist, none clears
    sol = optimize_encounter(75.0, 700.0, 50.0, A_MAX, 40.0, np.pi, protected_radius=400.0)
    assert sol.status == "Infeasible_Encounter"
    assert 0 < sol.separation_kept < 400.0 - 50.0
    assert sol.detection_distance_needed > 700.0


def test_no_conflict_when_the_cone_test_says_clear():
    # a crossing intruder that leaves the path before the vehicle arrives
    sol = optimize_encounter(75.0, 600.0, 50.0, A_MAX, 25.0, np.pi / 2)
    assert sol.status == "No_Conflict" and sol.feasible and sol.cost == 0.0
    rel = np.array([75.0, -25.0])
    miss = abs(600.0 * rel[1]) / np.linalg.norm(rel)
    assert sol.min_distance == pytest.approx(miss, rel=1e-12)


def test_side_choice_is_the_lower_cost():
    sol = optimize_encounter(75.0, 500.0, 50.0, A_MAX, 5.0, 2.0)
    left = optimize_encounter(75.0, 500.0, 50.0, A_MAX, 5.0, 2.0, side=1)
    right = optimize_encounter(75.0, 500.0, 50.0, A_MAX, 5.0, 2.0, side=-1)
    assert sol.cost == min(left.cost, right.cost)
    assert sol.cost_left == left.cost and sol.cost_right == right.cost
    assert left.cost != right.cost


@pytest.mark.slow
def test_batch_equals_single_solves():
    cases = [(75.0, 600.0, 25.0, np.pi), (75.0, 500.0, 5.0, 2.0), (75.0, 250.0, 60.0, np.pi)]
    v, dd, u, th = (np.array(c) for c in zip(*cases, strict=True))
    df = optimize_encounter_batch(v, dd, 50.0, A_MAX, u, th)
    for i, case in enumerate(cases):
        one = optimize_encounter(case[0], case[1], 50.0, A_MAX, case[2], case[3]).to_dict()
        for key, value in one.items():
            if key == "iterations":  # the count of the run, which solves the batch at once
                continue
            got = df[key][i]
            if isinstance(value, float) and np.isnan(value):
                assert np.isnan(got), key
            elif isinstance(value, float):
                assert got == pytest.approx(value, rel=1e-9, abs=1e-12), key
            else:
                assert got == value, key


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"intruder_speed": np.nan}, "intruder_speed"),
        ({"intruder_speed": -1.0}, "intruder_speed"),
        ({"crossing_angle": np.inf}, "crossing_angle"),
        ({"speed": -75.0}, "speed"),
        ({"side": 0.5}, "side"),
        ({"detection_distance": 40.0}, "detection_distance"),
        ({"protected_radius": 10.0}, "protected_radius"),
    ],
)
def test_bad_input_is_refused(kwargs, name):
    args = {
        "speed": 75.0,
        "detection_distance": 600.0,
        "obstacle_radius": 50.0,
        "a_max": A_MAX,
        "intruder_speed": 25.0,
        "crossing_angle": np.pi,
        **kwargs,
    }
    with pytest.raises(InvalidParameterError) as err:
        optimize_encounter(**args)
    assert err.value.parameter == name


def test_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError, match="tol2"):
        optimize_encounter(75.0, 600.0, 50.0, A_MAX, 25.0, np.pi, tol2=1e-9)
