"""The avoidance radius for a vehicle that lags: the lag's loss as a constraint (Ipopt)."""

import decimal
import math

import numpy as np
import pytest

import ccm_opt
from ccm_opt import G0, FirstOrderLag, InvalidParameterError, Obstacle, ReactiveGuidance, Scenario
from ccm_opt.models.geometry import r2
from ccm_opt.models.lag import lag_clearance_loss
from ccm_opt.optimize.vehicle_radius import VEHICLE_CONSTRAINTS, optimize_radius_for_vehicle

CASES = [(30.0, 150.0, 40.0), (75.0, 300.0, 50.0), (30.0, 150.0, 10.0), (50.0, 400.0, 120.0)]


@pytest.mark.parametrize("objective", ["thesis", "energy"])
@pytest.mark.parametrize("case", CASES)
def test_no_lag_is_the_thesis_problem(case, objective):
    mine = optimize_radius_for_vehicle(*case, 5 * G0, 0.0, objective)
    today = ccm_opt.optimize_radius(*case, 5 * G0, objective=objective)
    assert mine.feasible == today.feasible
    assert mine.r_sphere == pytest.approx(today.r_sphere, rel=1e-9)


def brute_force(v, dd, ro, am, lead, objective):
    """The least cost on a 400,001-point grid of the feasible radii."""
    rs = np.linspace(1e-6, dd, 400_001)
    loss = np.ravel(lag_clearance_loss(v, lead, dd, rs)[0])
    with np.errstate(divide="ignore"):  # R2 = 0 at R = dd: an infinite acceleration
        ok = (v**2 / rs <= am) & (v**2 / np.ravel(r2(dd, rs)) <= am) & (rs - loss >= ro)
    cost = np.ravel(ccm_opt.OBJECTIVES[objective](v, dd, rs, 0.0))
    k = np.flatnonzero(ok)[np.argmin(cost[ok])]
    return rs[k], rs[1] - rs[0]


@pytest.mark.parametrize("objective", ["thesis", "energy"])
@pytest.mark.parametrize("case", CASES)
def test_with_a_lag_against_brute_force_and_its_certificate(case, objective):
    sol = optimize_radius_for_vehicle(*case, 5 * G0, 0.2, objective)
    assert sol.feasible and sol.status == "Solve_Succeeded"
    best, step = brute_force(*case, 5 * G0, 0.2, objective)
    assert sol.r_sphere == pytest.approx(best, abs=2 * step)
    assert sol.kept >= case[2] * (1 - 1e-9)
    assert sol.stationarity < 1e-8
    assert set(sol.multipliers) == set(VEHICLE_CONSTRAINTS)
    assert all(m >= 0 for m in sol.multipliers.values())


def test_the_lag_constraint_binds_with_its_price():
    # the energy objective wants the smallest radius: the lagged obstacle constraint sets it
    v, dd, ro, am, lead = 30.0, 150.0, 40.0, 5 * G0, 0.2
    sol = optimize_radius_for_vehicle(v, dd, ro, am, lead, "energy")
    assert sol.kept == pytest.approx(ro, rel=1e-9) and sol.multipliers["obstacle_lagged"] > 0
    # the price is the cost's sensitivity to the radius that must be kept (envelope theorem)
    up = optimize_radius_for_vehicle(v, dd, ro + 1e-3, am, lead, "energy")
    assert (up.cost - sol.cost) / 1e-3 == pytest.approx(
        sol.multipliers["obstacle_lagged"], rel=1e-3
    )


def test_the_lagging_vehicle_flown_at_that_radius_keeps_the_obstacle_to_second_order():
    v, dd, ro, am, tau = 30.0, 150.0, 40.0, 5 * G0, 0.02
    sol = optimize_radius_for_vehicle(v, dd, ro, am, tau, "energy")
    s = Scenario([0, 0, 0], [v, 0, 0], Obstacle([400, 0, 0], ro), sol.r_sphere, dd)
    flown = ccm_opt.simulate(s, guidance=ReactiveGuidance(s, dynamics=FirstOrderLag(tau)))
    first_order = v * tau  # what an unsized radius would lose, at most
    assert abs(flown.metrics().separation) < 0.05 * first_order


def test_infeasible_limits_are_a_result():
    sol = optimize_radius_for_vehicle(75.0, 100.0, 50.0, 5 * G0, 0.1)
    assert not sol.feasible and sol.status == "Infeasible_Limits" and math.isnan(sol.r_sphere)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((0.0, 150.0, 40.0, 49.0, 0.1), "speed"),
        ((30.0, 150.0, 40.0, 49.0, -0.1), "lead"),
        ((30.0, 30.0, 40.0, 49.0, 0.1), "detection_distance"),
        ((30.0, 150.0, 40.0, 0.0, 0.1), "a_max"),
    ],
)
def test_bad_input_is_refused_naming_it(args, name):
    with pytest.raises(InvalidParameterError) as err:
        optimize_radius_for_vehicle(*args)
    assert err.value.parameter == name
    with pytest.raises(InvalidParameterError):
        optimize_radius_for_vehicle(30.0, 150.0, 40.0, 49.0, 0.1, objective="time")


def test_an_optimal_sphere_for_a_lagging_vehicle_is_sized_with_the_lag():
    lag = FirstOrderLag(0.02)
    vehicle = ccm_opt.Vehicle(a_max=5 * G0, dynamics=lag)
    s = Scenario(
        [0, 0, 0],
        [30, 0, 0],
        Obstacle([400, 0, 0], 40.0),
        "optimal",
        150.0,
        vehicle=vehicle,
        objective="energy",
    )
    sized = ccm_opt.resolve_radius(s)
    expected = optimize_radius_for_vehicle(30.0, 150.0, 40.0, 5 * G0, lag.lead, "energy")
    assert sized.r_sphere == pytest.approx(expected.r_sphere, rel=1e-12)
    assert sized.r_sphere > 40.0  # larger than the obstacle: the lag's loss is paid for
    solution = sized.radius_solution  # the batch's answer, with the lead it was sized for
    assert isinstance(solution, ccm_opt.RadiusSolution) and solution.lead == lag.lead
    assert solution.kept == pytest.approx(expected.kept, rel=1e-12)
    assert solution.multipliers.obstacle == pytest.approx(
        expected.multipliers["obstacle_lagged"], rel=1e-6
    )
    with pytest.raises(InvalidParameterError, match="radius_solution"):  # not for the ideal
        Scenario(
            [0, 0, 0],
            [30, 0, 0],
            Obstacle([400, 0, 0], 40.0),
            solution,
            150.0,
            vehicle=ccm_opt.Vehicle(a_max=5 * G0),
            objective="energy",
        )
    flown = ccm_opt.simulate(s)  # the scenario's vehicle flies its own lag
    assert flown.metrics().separation > -0.05 * 30.0 * 0.02


# --------------------------------------------------------------------------------------------
# optimize_radius(..., lead=...): the lagged obstacle constraint as a lower bound on R_sphere

A5 = 5 * G0
LEADS = [0.02, 0.05, 0.2]
# (V, dd, r_obstacle): the lagged bound active for the energy cost, and for the thesis cost
# where r_obstacle is near 0.52 dd (its stationary point); one with the region-2 limit active
LAG_CASES = [*CASES, (30.0, 150.0, 75.0), (60.0, 500.0, 255.0), (70.0, 300.0, 20.0)]


def kept_closed_form(v, dd, lead, rs):
    """R - V lead sin(chi1), sin(chi1) = 2 dd R / (dd**2 + R**2) on the path."""
    return rs - v * lead * 2 * dd * rs / (dd**2 + rs**2)


def lagged_bound_by_bisection(v, dd, ro, lead):
    """f^{-1}(r_obstacle) by 200 bisections in 60-digit arithmetic on [ro, ro + V lead]."""
    with decimal.localcontext() as ctx:
        ctx.prec = 60
        v, dd, ro, lead = (decimal.Decimal(float(x)) for x in (v, dd, ro, lead))
        lo, hi = ro, ro + v * lead
        for _ in range(200):
            mid = (lo + hi) / 2
            if mid - v * lead * 2 * dd * mid / (dd**2 + mid**2) < ro:
                lo = mid
            else:
                hi = mid
        return float((lo + hi) / 2)


def random_lag_cases(n, seed):
    rng = np.random.default_rng(seed)
    v = rng.uniform(20, 100, n)
    dd = rng.uniform(150, 1000, n)
    ro = rng.uniform(0, 1, n) ** 2 * 0.9 * dd
    lead = rng.uniform(0.02, 0.2, n)
    return v, dd, ro, lead


def test_the_lagged_bound_is_the_root_to_rounding():
    v, dd, ro, lead = random_lag_cases(200, 1)
    ro[:3] = 0.0  # a point obstacle: the bound is 0
    lead[3:6] = (0.999, 0.9, 0.5) * dd[3:6] / (2 * v[3:6])  # 2 V lead near dd
    big = 1e45  # the region-2 bound V**2 / a_max far below: r_min is the obstacle's bound
    df = ccm_opt.optimize_radius_batch(v, dd, ro, big, lead=lead, method="closed_form")
    ref = np.array([lagged_bound_by_bisection(*c) for c in zip(v, dd, ro, lead, strict=True)])
    r_min = df["r_min"].to_numpy().copy()
    assert np.array_equal(r_min[:3], v[:3] ** 2 / big)  # the lagged bound of 0 is 0
    r_min[:3], ref[:3] = 0.0, 0.0
    kappa = 2 * v * lead / dd  # the root's condition number is 1 / (1 - kappa)
    err = np.abs(r_min - ref) / np.maximum(ref, 1e-300)
    assert np.all(err <= 4 * np.finfo(float).eps / (1 - kappa)), err.max()
    assert np.all(r_min[3:] > ro[3:]) and np.all(r_min <= ro + v * lead)


@pytest.mark.parametrize("objective", ["thesis", "energy"])
@pytest.mark.parametrize("lead", LEADS)
@pytest.mark.parametrize("case", LAG_CASES)
def test_lead_agrees_with_the_vehicle_problem(case, lead, objective):
    mine = ccm_opt.optimize_radius(*case, A5, objective=objective, lead=lead)
    ref = optimize_radius_for_vehicle(*case, A5, lead, objective)
    assert mine.feasible == ref.feasible
    assert mine.r_sphere == pytest.approx(ref.r_sphere, rel=1e-9)
    assert mine.kept == pytest.approx(ref.kept, rel=1e-9)
    assert mine.kept == pytest.approx(
        kept_closed_form(case[0], case[1], lead, mine.r_sphere), rel=1e-13
    )
    assert mine.kept >= case[2] * (1 - 1e-14) and mine.lead == lead
    assert mine.multipliers.obstacle == pytest.approx(
        ref.multipliers["obstacle_lagged"], rel=1e-6, abs=1e-9
    )
    assert mine.kkt.satisfied(1e-10)


def test_the_lag_binds_in_both_objectives_of_the_cases():
    # the comparison above covers the lagged bound active, interior and region-2 answers
    actives = {
        (
            ccm_opt.optimize_radius(*c, A5, objective=o, lead=0.2).active,
            ccm_opt.optimize_radius(*c, A5, objective=o, lead=0.2).multipliers.obstacle > 0,
        )
        for c in LAG_CASES
        for o in ("thesis", "energy")
    }
    assert {("lower", True), ("interior", False), ("lower", False)} <= actives


@pytest.mark.parametrize(
    ("case", "objective"),
    [
        ((30.0, 150.0, 40.0), "energy"),
        ((30.0, 150.0, 80.0), "thesis"),
        ((60.0, 500.0, 265.0), "thesis"),
        ((75.0, 300.0, 120.0), "energy"),
    ],
)
def test_the_obstacle_multiplier_is_the_envelope_derivative(case, objective):
    v, dd, ro = case
    sol = ccm_opt.optimize_radius(v, dd, ro, A5, objective=objective, lead=0.1)
    assert sol.active == "lower" and sol.multipliers.obstacle > 0
    h = 1e-4 * ro
    up, down = (
        ccm_opt.optimize_radius(v, dd, r, A5, objective=objective, lead=0.1).cost
        for r in (ro + h, ro - h)
    )
    assert (up - down) / (2 * h) == pytest.approx(sol.multipliers.obstacle, rel=1e-6)
    # and lambda_1 / f'(R), f'(R) = 1 - c (dd**2 - R**2) / (dd**2 + R**2)**2, c = 2 V lead dd
    rs = sol.r_sphere
    slope = 1 - 2 * v * 0.1 * dd * (dd**2 - rs**2) / (dd**2 + rs**2) ** 2
    assert sol.multipliers.obstacle == pytest.approx(sol.multipliers.lower / slope, rel=1e-12)


@pytest.mark.parametrize("method", ["kkt", "closed_form", "grid"])
def test_lead_zero_is_todays_batch_bit_for_bit(method):
    v, dd, ro, _ = random_lag_cases(400, 2)
    am = np.random.default_rng(3).uniform(2, 8, 400) * G0
    today = ccm_opt.optimize_radius_batch(v, dd, ro, am, method=method)
    zero = ccm_opt.optimize_radius_batch(v, dd, ro, am, method=method, lead=0.0)
    assert list(today.columns) == [c for c in zero.columns if c not in ("lead", "kept")]
    assert not today["feasible"].all() and today["feasible"].any()
    pd = pytest.importorskip("pandas")
    pd.testing.assert_frame_equal(today, zero[today.columns], check_exact=True)
    assert (zero["lead"] == 0).all()
    assert np.array_equal(zero["kept"], zero["r_sphere"], equal_nan=True)
    one = ccm_opt.optimize_radius(v[0], dd[0], ro[0], am[0], method=method).to_dict()
    zero_one = ccm_opt.optimize_radius(v[0], dd[0], ro[0], am[0], method=method, lead=0.0)
    assert one.keys() == zero_one.to_dict().keys()
    for key, value in zero_one.to_dict().items():
        assert value == one[key] or (value != value and one[key] != one[key]), key


def test_the_batch_agrees_with_single_calls_with_a_lead():
    v, dd, ro, lead = random_lag_cases(60, 4)
    am = np.random.default_rng(5).uniform(2, 8, 60) * G0
    df = ccm_opt.optimize_radius_batch(v, dd, ro, am, lead=lead, objective="energy")
    assert df["feasible"].sum() >= 20 and (df["active"] == "lower").any()
    for i in range(60):
        one = ccm_opt.optimize_radius(v[i], dd[i], ro[i], am[i], lead=lead[i], objective="energy")
        row = df.iloc[i]
        assert one.feasible == row["feasible"] and one.status == row["status"]
        if one.feasible:
            assert one.r_sphere == pytest.approx(row["r_sphere"], rel=1e-9)
            assert one.kept == pytest.approx(row["kept"], rel=1e-9)
            assert one.multipliers.obstacle == pytest.approx(row["mu_obstacle"], rel=1e-9)


def test_every_method_solves_the_lagged_bounds():
    case, lead = (30.0, 150.0, 40.0), 0.2
    kkt = ccm_opt.optimize_radius(*case, A5, objective="energy", lead=lead)
    closed = ccm_opt.optimize_radius(
        *case, A5, objective="energy", lead=lead, method="closed_form"
    )
    grid = ccm_opt.optimize_radius(*case, A5, objective="energy", lead=lead, method="grid")
    assert closed.r_sphere == kkt.r_sphere == kkt.r_min  # the energy cost's optimum is R_min
    assert grid.r_sphere == math.ceil(kkt.r_min) and grid.kept > case[2]


def test_a_lag_that_is_not_small_is_infeasible_not_an_error():
    v, dd = 30.0, 150.0
    df = ccm_opt.optimize_radius_batch(v, dd, 100.0, A5, lead=[dd / (2 * v), 0.999 * dd / (2 * v)])
    assert not df["feasible"].any()
    assert df["status"].tolist() == ["Infeasible_Limits"] * 2
    expected = "the lag's loss V lead = 75 m is not small against dd / 2 = 75 m"
    assert df["detail"].iloc[0] == expected
    # just below the limit the loss is valid, and the lagged bound collides with R_max
    assert "lagged obstacle constraint" in df["detail"].iloc[1]
    sol = ccm_opt.optimize_radius(v, dd, 40.0, A5, lead=3.0)
    assert sol.status == "Infeasible_Limits" and "V lead = 90 m" in sol.detail
    assert math.isnan(sol.r_sphere) and math.isnan(sol.kept) and sol.active == "infeasible"


@pytest.mark.parametrize("lead", [-0.1, math.nan, math.inf, "0.1", True, [0.1, 0.2]])
def test_a_bad_lead_is_refused_naming_it(lead):
    with pytest.raises(InvalidParameterError) as err:
        ccm_opt.optimize_radius(30.0, 150.0, 40.0, A5, lead=lead)
    assert err.value.parameter == "lead"
    if np.ndim(lead) == 0:
        with pytest.raises(InvalidParameterError) as err:
            ccm_opt.optimize_radius_batch(30.0, 150.0, 40.0, A5, lead=[0.1, lead])
        assert err.value.parameter == "lead"


def test_lead_broadcasts_and_adds_two_columns():
    df = ccm_opt.optimize_radius_batch([30.0, 40.0], 150.0, 40.0, A5, lead=[[0.0], [0.1]])
    assert df["lead"].tolist() == [0.0, 0.0, 0.1, 0.1]
    today = list(ccm_opt.optimize_radius_batch(30.0, 150.0, 40.0, A5).columns)
    cols = list(df.columns)
    assert [c for c in cols if c not in ("lead", "kept")] == today
    assert cols.index("lead") == cols.index("time_weight") + 1
    assert cols.index("kept") == cols.index("r_sphere") + 1
    with pytest.raises(InvalidParameterError) as err:
        ccm_opt.optimize_radius_batch([30.0, 40.0], 150.0, 40.0, A5, lead=[0.1, 0.2, 0.3])
    assert err.value.parameter == "shapes"


def test_to_dict_omits_a_zero_lead_and_round_trips_a_lagged_solution():
    import tomllib

    import tomli_w

    plain = ccm_opt.optimize_radius(30.0, 150.0, 40.0, A5, objective="energy")
    assert "lead" not in plain.to_dict() and "kept" not in plain.to_dict()
    assert plain.kept == plain.r_sphere and plain.lead == 0.0
    assert ccm_opt.RadiusSolution.from_dict(plain.to_dict()) == plain
    sol = ccm_opt.optimize_radius(30.0, 150.0, 40.0, A5, objective="energy", lead=0.2)
    d = sol.to_dict()
    batch = ccm_opt.optimize_radius_batch(30.0, 150.0, 40.0, A5, objective="energy", lead=0.2)
    assert list(d) == list(batch.columns)
    assert ccm_opt.RadiusSolution.from_dict(d) == sol
    assert ccm_opt.RadiusSolution.from_dict(batch.iloc[0].to_dict()) == sol
    back = tomllib.loads(tomli_w.dumps({"radius_solution": d}))["radius_solution"]
    assert ccm_opt.RadiusSolution.from_dict(back) == sol
    with pytest.raises(InvalidParameterError) as err:
        ccm_opt.RadiusSolution.from_dict({k: v for k, v in d.items() if k != "kept"})
    assert err.value.parameter == "kept"


def test_a_vehicle_sizes_with_its_own_lead():
    lagging = ccm_opt.Vehicle(a_max=A5, dynamics=FirstOrderLag(0.05))
    by_vehicle = ccm_opt.optimize_radius(30.0, 150.0, 40.0, A5, "energy", vehicle=lagging)
    by_lead = ccm_opt.optimize_radius(30.0, 150.0, 40.0, A5, "energy", lead=0.05)
    assert by_vehicle == by_lead
    ideal = ccm_opt.optimize_radius(
        30.0, 150.0, 40.0, A5, "energy", vehicle=ccm_opt.Vehicle(a_max=A5)
    )
    assert ideal == ccm_opt.optimize_radius(30.0, 150.0, 40.0, A5, "energy")
    batch = ccm_opt.optimize_radius_batch(
        30.0, [150.0, 300.0], 40.0, A5, "energy", vehicle=lagging
    )
    np.testing.assert_array_equal(batch["lead"], 0.05)
    assert batch["r_sphere"].iloc[0] == by_lead.r_sphere
    with pytest.raises(InvalidParameterError, match="lead"):
        ccm_opt.optimize_radius(30.0, 150.0, 40.0, A5, lead=0.1, vehicle=lagging)
    with pytest.raises(InvalidParameterError, match="vehicle"):
        ccm_opt.optimize_radius(30.0, 150.0, 40.0, A5, vehicle="fast")


def test_a_vehicle_whose_own_a_max_conflicts_is_refused_by_name():
    lagging = ccm_opt.Vehicle(a_max=1 * G0, dynamics=FirstOrderLag(0.05))
    with pytest.raises(InvalidParameterError) as err:  # it was sized for 5 g, silently
        ccm_opt.optimize_radius(30.0, 150.0, 40.0, A5, "energy", vehicle=lagging)
    assert err.value.parameter == "vehicle"
    assert "a_max=9.80665 m/s^2" in str(err.value) and "49.03" in str(err.value)
    with pytest.raises(InvalidParameterError, match="vehicle"):
        ccm_opt.optimize_radius_batch(
            30.0, 150.0, 40.0, [A5, 1 * G0], "energy", vehicle=ccm_opt.Vehicle(a_max=A5)
        )
    # a vehicle without a limit of its own takes the argument's; the same limit is no conflict
    free = ccm_opt.Vehicle(dynamics=FirstOrderLag(0.05))
    by_lead = ccm_opt.optimize_radius(20.0, 150.0, 40.0, 1 * G0, "energy", lead=0.05)
    assert by_lead.feasible and by_lead.r_min == pytest.approx(20.0**2 / G0, rel=1e-12)
    assert ccm_opt.optimize_radius(20.0, 150.0, 40.0, 1 * G0, "energy", vehicle=free) == by_lead
    assert ccm_opt.optimize_radius(20.0, 150.0, 40.0, 1 * G0, "energy", vehicle=lagging) == by_lead
