"""The avoidance-radius problem (thesis Sec. 6.4.1): three methods, KKT certificates, batches.

Expected values come from closed forms written here (bounds of Eq. 6.13, the costs of
Eqs. 6.8 and 6.14 in terms of Eq. 4.8, the stationary point of the thesis cost found with a
root finder on a derivative taken by hand) and from scipy's bounded scalar minimizer.
"""

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq, minimize_scalar

import ccm_opt
from ccm_opt import G0, InvalidParameterError, optimize_radius, optimize_radius_batch
from ccm_opt._casadi import nlp_options
from ccm_opt.models.geometry import energy_integral, pointwise_cost
from ccm_opt.optimize import radius as opt

SETTINGS = settings(max_examples=60, deadline=None)

# Ipopt's answer is polished onto the bound or the stationary point to rounding (1e-13 m in
# practice); 1e-6 m is the agreement the package promises between its methods.
ATOL_R = 1e-6
# The certificate's residuals are relative (see KKTCertificate): 1e-6 is Ipopt's "acceptable"
# level, a hundred times looser than the tol=1e-8 it is run with (1e-15 reached in practice).
KKT_TOL = 1e-6


# ---------------------------------------------------------------------------------------------
# closed forms, written independently of the package


def bounds(v, dd, ro, a_max):
    """Eq. 6.13: R_min = max(r_obstacle, V^2/a_max); R_max solves V^2/R2 = a_max with Eq. 4.8."""
    k = v**2 / a_max
    return max(ro, k), -k + math.sqrt(k**2 + dd**2)


def r2_of(dd, rs):
    return (dd**2 - rs**2) / (2 * rs)


def thesis_cost(v, dd, rs):
    return (v**2 / rs) ** 2 + (v**2 / r2_of(dd, rs)) ** 2


def energy_cost(v, dd, rs):
    return 2 * v**3 * 2 * math.atan(rs / dd) * (1 / r2_of(dd, rs) + 1 / rs)


COSTS = {"thesis": thesis_cost, "energy": energy_cost}
GEOMETRY_COSTS = {"thesis": pointwise_cost, "energy": energy_integral}


def stationary_ratio():
    """R_sphere* / dd of the thesis cost: with x = R_sphere/dd the cost is V^4/dd^2 times
    g(x) = 1/x^2 + 4 x^2/(1 - x^2)^2; find the root of g'(x), differentiated by hand."""

    def dg(x):
        return -2 / x**3 + 8 * x / (1 - x**2) ** 2 + 16 * x**3 / (1 - x**2) ** 3

    return brentq(dg, 0.1, 0.9, xtol=1e-15)


C_STAR = stationary_ratio()


def fd_derivative(cost, v, dd, rs):
    """Central difference of a cost in R_sphere. Step 1e-5 R: truncation (h/R)^2 ~ 1e-10,
    rounding eps R/h ~ 1e-11, both relative to dcost/dR * R ~ cost."""
    h = 1e-5 * rs
    return (cost(v, dd, rs + h) - cost(v, dd, rs - h)) / (2 * h)


def multipliers(sol):
    return dataclasses.asdict(sol.multipliers)


# ---------------------------------------------------------------------------------------------
# (a) random cases: three methods, the certificate and scipy agree


@st.composite
def cases(draw):
    v = draw(st.floats(10.0, 150.0))
    dd = draw(st.floats(100.0, 1500.0))
    ro = draw(st.floats(5.0, min(200.0, dd), exclude_max=True))
    a_max = draw(st.floats(1.0, 10.0)) * G0
    return v, dd, ro, a_max


def test_stationary_ratio_matches_the_notes():
    # NOTES: c ~ 0.52346, Table 7's 104.7 m at dd = 200 m
    assert C_STAR == pytest.approx(0.523464, abs=5e-7)
    assert round(C_STAR * 200, 1) == 104.7


@pytest.mark.parametrize("objective", ["thesis", "energy"])
@SETTINGS
@given(case=cases())
def test_methods_agree_on_random_cases(objective, case):
    v, dd, _, _ = case
    r_min, r_max = bounds(*case)
    kkt = optimize_radius(*case, objective=objective, method="kkt")
    cf = optimize_radius(*case, objective=objective, method="closed_form")
    grid = optimize_radius(*case, objective=objective, method="grid", grid_step=1.0)
    for sol in (kkt, cf, grid):
        assert sol.r_min == pytest.approx(r_min, rel=1e-13)
        assert sol.r_max == pytest.approx(r_max, rel=1e-12)

    if r_min > r_max:
        event("infeasible")
        for sol in (kkt, cf, grid):
            assert not sol.feasible
            assert not sol.success
            assert sol.active == "infeasible"
            assert sol.status == "Infeasible_Limits" and "needs r_sphere" in sol.detail
            assert math.isnan(sol.r_sphere)
        return

    event(f"feasible, {kkt.active}")
    assert kkt.success, kkt.status
    assert cf.success, cf.status
    assert kkt.r_sphere == pytest.approx(cf.r_sphere, abs=ATOL_R)
    assert kkt.active == cf.active
    for sol in (kkt, cf):
        assert r_min <= sol.r_sphere <= r_max
        assert sol.kkt.max_residual <= KKT_TOL, sol.kkt
        assert sol.kkt.satisfied(KKT_TOL)
        assert all(m >= 0 for m in multipliers(sol).values()), sol.multipliers

    # the thesis's direct experimentation on whole metres
    first, last = math.ceil(r_min), math.floor(r_max)
    if first > last:
        assert not grid.feasible
        assert grid.status == "Infeasible_Grid"
    else:
        assert grid.success
        assert grid.r_sphere.is_integer()
        assert first <= grid.r_sphere <= last
        assert abs(grid.r_sphere - kkt.r_sphere) <= 1.0
        # every grid point is admissible, so it cannot beat the optimum (beyond rounding)
        assert grid.cost >= kkt.cost * (1 - 1e-12)

    # an outside check: scipy's bounded Brent on the geometry's cost over [R_min, R_max]
    cost = GEOMETRY_COSTS[objective]
    res = minimize_scalar(
        lambda r: cost(v, dd, r), bounds=(r_min, r_max), method="bounded", options={"xatol": 1e-7}
    )
    assert res.success
    assert res.x == pytest.approx(kkt.r_sphere, abs=1e-3)


@SETTINGS
@given(case=cases())
def test_energy_objective_always_takes_the_lower_bound(case):
    r_min, r_max = bounds(*case)
    sols = [optimize_radius(*case, objective="energy", method=m) for m in ("kkt", "closed_form")]
    for sol in sols:
        if r_min > r_max:
            assert sol.active == "infeasible"
        else:
            assert sol.active == "lower"
            assert sol.r_sphere == pytest.approx(r_min, abs=ATOL_R)
            assert sol.multipliers.lower > 0


@SETTINGS
@given(case=cases())
def test_thesis_optimum_is_the_clipped_stationary_point(case):
    r_min, r_max = bounds(*case)
    sol = optimize_radius(*case, method="closed_form")
    if r_min <= r_max:
        expected = min(max(C_STAR * case[1], r_min), r_max)
        assert sol.r_sphere == pytest.approx(expected, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# (b) batches


def random_batch(n, seed):
    """``n`` cases drawn over the ranges of the random tests (obstacles below 100 m, so that
    about four in five are feasible)."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(10, 150, n)
    dd = rng.uniform(100, 1500, n)
    ro = rng.uniform(5, 99, n)
    a_max = rng.uniform(1, 10, n) * G0
    return v, dd, ro, a_max


@pytest.fixture(scope="module")
def big_batch():
    """More feasible cases than one Ipopt chunk (4096): only feasible cases go to Ipopt."""
    return random_batch(6000, 20240607)


@pytest.fixture(scope="module")
def big_batch_kkt(big_batch):
    return optimize_radius_batch(*big_batch, threads=1)


def test_batch_larger_than_a_chunk_matches_closed_form(big_batch, big_batch_kkt):
    ok = big_batch_kkt["feasible"].to_numpy()
    assert ok.sum() > opt._MAX_CHUNK["ipopt"]
    cf = optimize_radius_batch(*big_batch, method="closed_form")
    pd.testing.assert_series_equal(big_batch_kkt["feasible"], cf["feasible"])
    pd.testing.assert_series_equal(big_batch_kkt["active"], cf["active"])
    np.testing.assert_allclose(
        big_batch_kkt["r_sphere"][ok], cf["r_sphere"][ok], rtol=0, atol=ATOL_R
    )
    assert (big_batch_kkt["kkt_stationarity"][ok] <= KKT_TOL).all()
    assert big_batch_kkt["status"][ok].isin(["Solve_Succeeded"]).all()


def test_batch_equals_per_case_solves(big_batch, big_batch_kkt):
    v, dd, ro, a_max = big_batch
    feasible = np.flatnonzero(big_batch_kkt["feasible"].to_numpy())
    nf = feasible.size
    # the ends of the batch and of the Ipopt chunks (cut in halves of the feasible cases, see
    # optimize._solve_kkt), the first infeasible cases, and a random sample
    edges = feasible[[0, 1, nf // 2 - 1, nf // 2, nf // 2 + 1, nf - 2, nf - 1]]
    infeasible = np.flatnonzero(~big_batch_kkt["feasible"].to_numpy())[:3]
    rng = np.random.default_rng(7)
    picks = {
        *edges.tolist(),
        *infeasible.tolist(),
        *rng.choice(v.size, 60, replace=False).tolist(),
    }
    for i in sorted(picks):
        one = optimize_radius(v[i], dd[i], ro[i], a_max[i])
        row = big_batch_kkt.iloc[i]
        assert one.feasible == row["feasible"]
        assert one.active == row["active"]
        assert one.status == row["status"] and one.detail == row["detail"]
        if one.feasible:
            assert one.r_sphere == pytest.approx(row["r_sphere"], abs=ATOL_R)
            assert one.cost == pytest.approx(row["cost"], rel=1e-9)


@pytest.mark.parametrize("n", [1000, 6000])
def test_batch_threads_give_identical_results(n, big_batch_kkt):
    # optimize_radius_batch documents "Results do not depend on it": bit for bit, every column.
    # 1000 cases are one chunk on one thread but two on two threads; 6000 are two on either.
    cases = random_batch(n, 20240607)
    one = big_batch_kkt if n == 6000 else optimize_radius_batch(*cases, threads=1)
    two = optimize_radius_batch(*cases, threads=2)
    assert list(two.columns) == list(one.columns)
    differ = [c for c in two.columns if not two[c].equals(one[c])]
    dr = np.nanmax(np.abs(two["r_sphere"] - one["r_sphere"]))
    assert differ == [], f"threads=1 and threads=2 differ in {differ} (max |dr| = {dr:.1e} m)"


def test_batch_broadcasts_in_c_order():
    v = np.array([[20.0], [50.0], [75.0]])
    dd = np.array([200.0, 300.0, 600.0, 1000.0])
    df = optimize_radius_batch(v, dd, 50.0, 5 * G0, method="closed_form")
    assert len(df) == 12
    np.testing.assert_array_equal(df["speed"], np.broadcast_to(v, (3, 4)).ravel())
    np.testing.assert_array_equal(df["detection_distance"], np.broadcast_to(dd, (3, 4)).ravel())
    for _, row in df.iterrows():
        r_min, r_max = bounds(row["speed"], row["detection_distance"], 50.0, 5 * G0)
        expected = min(max(C_STAR * row["detection_distance"], r_min), r_max)
        assert row["r_sphere"] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("method", ["kkt", "closed_form", "grid"])
def test_batch_of_one_and_scalar_inputs(method):
    df = optimize_radius_batch(75.0, 300.0, 50.0, 5 * G0, method=method)
    one = optimize_radius(75.0, 300.0, 50.0, 5 * G0, method=method)
    assert len(df) == 1
    assert df["r_sphere"].iloc[0] == one.r_sphere


# ---------------------------------------------------------------------------------------------
# (c) every active set


A5 = 5 * G0


@pytest.mark.parametrize("method", ["kkt", "closed_form"])
def test_interior(method):
    sol = optimize_radius(75.0, 300.0, 50.0, A5, method=method)
    assert sol.active == "interior"
    assert sol.r_sphere == pytest.approx(C_STAR * 300.0, abs=ATOL_R)
    assert all(m == 0 for m in multipliers(sol).values())
    # stationarity of the unconstrained cost
    assert fd_derivative(thesis_cost, 75.0, 300.0, sol.r_sphere) == pytest.approx(
        0.0, abs=1e-6 * thesis_cost(75.0, 300.0, sol.r_sphere) / sol.r_sphere
    )
    assert sol.kkt.max_residual <= KKT_TOL


LOWER_CASES = {
    # Table 5's dd = 200 m row: R_min = V^2/a_max (the region-2 limit, Eq. 6.9)
    "region2": ((75.0, 200.0, 50.0, A5), "a_region2"),
    # a slow vehicle and a big obstacle: R_min = r_obstacle (Eq. 6.11)
    "obstacle": ((20.0, 200.0, 120.0, A5), "obstacle"),
}


@pytest.mark.parametrize("objective", ["thesis", "energy"])
@pytest.mark.parametrize("method", ["kkt", "closed_form"])
@pytest.mark.parametrize("which", sorted(LOWER_CASES))
def test_lower(which, method, objective):
    case, active_constraint = LOWER_CASES[which]
    v, dd, _, _ = case
    r_min, r_max = bounds(*case)
    assert r_min <= r_max
    if objective == "thesis":
        assert C_STAR * dd < r_min  # why the bound is active
    sol = optimize_radius(*case, objective=objective, method=method)
    assert sol.active == "lower"
    assert sol.r_sphere == pytest.approx(r_min, abs=ATOL_R)
    mult = multipliers(sol)
    # lambda_1 of Eq. 6.14 is the slope of the cost at the bound
    slope = fd_derivative(COSTS[objective], v, dd, r_min)
    assert slope > 0
    assert mult["lower"] == pytest.approx(slope, rel=1e-7)
    assert mult["upper"] == 0
    # ...carried by the constraint that sets R_min: dc/dR is -V^2/R^2 for 6.9, -1 for 6.11
    dc = {"a_region2": -(v**2) / r_min**2, "obstacle": -1.0}[active_constraint]
    assert mult[active_constraint] == pytest.approx(slope / -dc, rel=1e-7)
    assert mult[active_constraint] > 0
    for name in ("a_region2", "a_region13", "obstacle", "detection"):
        if name != active_constraint:
            assert mult[name] == 0, name
    assert sol.kkt.max_residual <= KKT_TOL


def test_upper_bound_cannot_bind_with_one_acceleration_limit():
    """No admissible parameters make the upper bound active, for either objective.

    R_max / dd = sqrt(kappa^2 + 1) - kappa with kappa = V^2 / (a_max dd). The thesis cost's
    stationary point c dd lies above R_max iff kappa > (1 - c^2) / (2 c) = 0.6934, but
    R_min <= R_max needs V^2 / a_max <= R_max, i.e. kappa <= 1/sqrt(3) = 0.5774. So a
    feasible case always has c dd < R_max, and the energy objective always sits on R_min:
    the upper bound (and the multipliers of 6.10 and of R <= dd) are never active.
    """
    kappa_upper = (1 - C_STAR**2) / (2 * C_STAR)
    kappa_feasible = 1 / math.sqrt(3)
    assert kappa_upper > kappa_feasible
    # at the edge of feasibility R_max = R_min = dd / sqrt(3), still above c dd
    assert math.sqrt(kappa_feasible**2 + 1) - kappa_feasible == pytest.approx(kappa_feasible)
    assert C_STAR < kappa_feasible


@SETTINGS
@given(case=cases())
def test_no_random_case_is_upper(case):
    for objective in ("thesis", "energy"):
        sol = optimize_radius(*case, objective=objective, method="closed_form")
        assert sol.active != "upper"
        assert sol.multipliers.upper == 0 or math.isnan(sol.multipliers.upper)


@pytest.mark.parametrize("solver", ["kkt", "closed_form"])
def test_upper_branch_of_the_solvers(solver):
    """The upper-bound logic of the solvers, reached through their internals with an upper
    bound below the stationary point (0.45 dd < 0.5235 dd); see the test above for why the
    public API cannot get there."""
    v, dd = np.array([75.0, 40.0]), np.array([300.0, 800.0])
    lo, hi = 0.2 * dd, 0.45 * dd
    w = np.zeros(2)  # no price on time
    if solver == "kkt":
        key = nlp_options("ipopt", opt.IPOPT_DEFAULTS, {})  # with the registry's silence
        rs, lam_lo, lam_hi, status, _ = opt._solve_kkt(v, dd, w, lo, hi, "thesis", key, 1)
        assert list(status) == ["Solve_Succeeded"] * 2
    else:
        rs, lam_lo, lam_hi = opt._solve_closed_form(v, dd, w, lo, hi, "thesis")
    np.testing.assert_allclose(rs, hi, rtol=0, atol=ATOL_R)
    np.testing.assert_array_equal(lam_lo, [0.0, 0.0])
    for k in range(2):
        slope = fd_derivative(thesis_cost, v[k], dd[k], hi[k])
        assert slope < 0
        assert lam_hi[k] == pytest.approx(-slope, rel=1e-7)


@pytest.mark.parametrize("method", ["kkt", "closed_form", "grid"])
@pytest.mark.parametrize(
    ("case", "low", "high"),
    [
        # Table 5's dd = 100 m row: both acceleration limits collide
        ((75.0, 100.0, 50.0, A5), "region-2 acceleration limit (6.9)", "(6.10)"),
        # the obstacle itself is too big for the region-1/3 limit
        ((20.0, 100.0, 99.0, A5), "obstacle radius (6.11)", "(6.10)"),
    ],
)
def test_infeasible(method, case, low, high):
    r_min, r_max = bounds(*case)
    assert r_min > r_max
    sol = optimize_radius(*case, method=method)
    assert not sol.feasible
    assert not sol.success
    assert sol.active == "infeasible"
    assert sol.status == "Infeasible_Limits"
    assert low in sol.detail
    assert high in sol.detail
    for value in (sol.r_sphere, sol.r2, sol.cost, sol.a_region2, sol.a_region13):
        assert math.isnan(value)
    assert all(math.isnan(m) for m in multipliers(sol).values())
    assert math.isnan(sol.kkt.max_residual)
    assert not sol.kkt.satisfied()
    # the bounds are still reported, to show by how much they collide
    assert sol.r_min == pytest.approx(r_min, rel=1e-13)
    assert sol.r_max == pytest.approx(r_max, rel=1e-12)


def test_grid_finer_step_and_no_grid_point():
    # [R_min, R_max] = [114.72, 115.85] contains 115 only; with 0.1 m steps the grid gets
    # within 0.1 m of the bound
    sol = optimize_radius(75.0, 200.0, 50.0, A5, method="grid", grid_step=0.1)
    r_min, _ = bounds(75.0, 200.0, 50.0, A5)
    assert r_min <= sol.r_sphere < r_min + 0.1
    # a 10 m grid has no point in [114.72, 115.85]
    sol = optimize_radius(75.0, 200.0, 50.0, A5, method="grid", grid_step=10.0)
    assert not sol.feasible
    assert sol.status == "Infeasible_Grid" and "10 m" in sol.detail


# ---------------------------------------------------------------------------------------------
# (d) the result object


@pytest.fixture(scope="module")
def solution():
    return optimize_radius(75.0, 300.0, 50.0, A5)


def test_solution_is_frozen(solution):
    with pytest.raises(dataclasses.FrozenInstanceError):
        solution.r_sphere = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        solution.multipliers.lower = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        solution.kkt.stationarity = 1.0


def test_to_dict_and_dataframe_have_the_batch_columns(solution):
    batch = optimize_radius_batch(75.0, 300.0, 50.0, A5)
    d = solution.to_dict()
    assert list(d) == list(batch.columns)
    frame = solution.to_dataframe()
    assert list(frame.columns) == list(batch.columns)
    assert len(frame) == 1
    for col in batch.columns:
        if col == "iterations":
            continue
        mine, theirs = frame[col].iloc[0], batch[col].iloc[0]
        if isinstance(theirs, str):
            assert mine == theirs, col
        else:
            assert mine == pytest.approx(theirs, rel=1e-12, abs=1e-12, nan_ok=True), col


def test_solution_fields_and_units(solution):
    v, dd = 75.0, 300.0
    rs = solution.r_sphere
    assert solution.r2 == pytest.approx(r2_of(dd, rs), rel=1e-13)
    assert solution.a_region2 == pytest.approx(v**2 / rs, rel=1e-13)
    assert solution.a_region13 == pytest.approx(v**2 / r2_of(dd, rs), rel=1e-13)
    assert solution.a_region2_g == pytest.approx(v**2 / rs / G0, rel=1e-13)
    assert solution.a_region13_g == pytest.approx(v**2 / r2_of(dd, rs) / G0, rel=1e-13)
    assert solution.cost == pytest.approx(thesis_cost(v, dd, rs), rel=1e-13)
    assert solution.cost_g2 == pytest.approx(thesis_cost(v, dd, rs) / G0**2, rel=1e-13)
    assert solution.success
    assert solution.objective == "thesis"
    assert solution.method == "kkt"
    assert solution.iterations > 0
    assert isinstance(solution.iterations, int)
    assert isinstance(solution.feasible, bool)
    assert "<table" in solution._repr_html_()


def test_energy_cost_has_no_g2():
    sol = optimize_radius(75.0, 300.0, 50.0, A5, objective="energy")
    assert math.isnan(sol.cost_g2)
    assert sol.cost == pytest.approx(energy_cost(75.0, 300.0, sol.r_sphere), rel=1e-12)


STATUS = {"closed_form": "Solved_Closed_Form", "grid": "Solved_Grid"}


@pytest.mark.parametrize(("method", "status"), list(STATUS.items()))
def test_other_methods_status(method, status):
    sol = optimize_radius(75.0, 300.0, 50.0, A5, method=method)
    assert sol.status == status and sol.detail == ""
    assert sol.success
    assert sol.iterations == 0


def test_grid_reports_no_multipliers():
    sol = optimize_radius(75.0, 300.0, 50.0, A5, method="grid")
    assert all(math.isnan(m) for m in multipliers(sol).values())
    assert not sol.kkt.satisfied()


def test_certificate_helpers():
    cert = ccm_opt.KKTCertificate(1e-9, 0.0, 2e-7, 0.0)
    assert cert.max_residual == 2e-7
    assert cert.satisfied()
    assert not cert.satisfied(1e-7)
    assert not ccm_opt.KKTCertificate(math.nan, 0.0, 0.0, 0.0).satisfied()


# ---------------------------------------------------------------------------------------------
# (e) bad input


def single(**kw):
    args = {"speed": 75.0, "detection_distance": 300.0, "obstacle_radius": 50.0, "a_max": A5}
    args.update(kw)
    return lambda: optimize_radius(**args)


def batch(**kw):
    args = {"speed": 75.0, "detection_distance": 300.0, "obstacle_radius": 50.0, "a_max": A5}
    args.update(kw)
    return lambda: optimize_radius_batch(**args)


BAD = {
    "negative speed": (single(speed=-75.0), "speed"),
    "zero speed": (single(speed=0.0), "speed"),
    "NaN speed": (single(speed=math.nan), "speed"),
    "inf speed": (single(speed=math.inf), "speed"),
    "text speed": (single(speed="fast"), "speed"),
    "zero dd": (single(detection_distance=0.0), "detection_distance"),
    "negative dd": (single(detection_distance=-300.0), "detection_distance"),
    "NaN dd": (single(detection_distance=math.nan), "detection_distance"),
    "inf dd": (single(detection_distance=math.inf), "detection_distance"),
    "negative obstacle": (single(obstacle_radius=-50.0), "obstacle_radius"),
    "NaN obstacle": (single(obstacle_radius=math.nan), "obstacle_radius"),
    "inf obstacle": (single(obstacle_radius=math.inf), "obstacle_radius"),
    "zero a_max": (single(a_max=0.0), "a_max"),
    "negative a_max": (single(a_max=-A5), "a_max"),
    "NaN a_max": (single(a_max=math.nan), "a_max"),
    "inf a_max": (single(a_max=math.inf), "a_max"),
    "dd equal to obstacle": (single(detection_distance=50.0), "detection_distance"),
    "dd below obstacle": (single(detection_distance=40.0), "detection_distance"),
    "unknown objective": (single(objective="time"), "objective"),
    "unknown method": (single(method="newton"), "method"),
    "bad Ipopt value": (single(max_iter=-3), "ipopt_options"),
    "Ipopt option, closed form": (single(method="closed_form", tol=1e-10), "ipopt_options"),
    "Ipopt option, grid": (single(method="grid", max_iter=5), "ipopt_options"),
    "grid_step with kkt": (single(grid_step=0.5), "grid_step"),
    "zero grid_step": (single(method="grid", grid_step=0.0), "grid_step"),
    "array to optimize_radius": (single(speed=np.array([75.0, 80.0])), "speed"),
    "list to optimize_radius": (single(detection_distance=[300.0, 400.0]), "detection_distance"),
    "batch shape mismatch": (
        batch(speed=[75.0, 80.0, 85.0], detection_distance=[300.0, 400.0]),
        "shapes",
    ),
    "batch NaN in an array": (batch(a_max=[A5, math.nan]), "a_max"),
    "batch dd below obstacle": (batch(detection_distance=[300.0, 30.0]), "detection_distance"),
    "batch empty": (batch(speed=np.zeros(0)), "speed"),
    "threads=0": (batch(threads=0), "threads"),
    "threads=-1": (batch(threads=-1), "threads"),
    "threads=1.5": (batch(threads=1.5), "threads"),
    "threads=True": (batch(threads=True), "threads"),
    "time_weight without energy_time": (single(time_weight=1.0), "time_weight"),
    "energy_time without time_weight": (single(objective="energy_time"), "time_weight"),
    "negative time_weight": (single(objective="energy_time", time_weight=-1.0), "time_weight"),
}


@pytest.mark.parametrize("name", list(BAD))
def test_bad_input_raises(name):
    call, parameter = BAD[name]
    with pytest.raises(InvalidParameterError) as info:
        call()
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, ccm_opt.CCMError)
    assert info.value.parameter == parameter
    assert str(info.value).startswith(f"{parameter}=")


def test_bad_ipopt_option_message_names_the_option():
    # an option Ipopt does not have is an unknown keyword: TypeError, as Python has it
    with pytest.raises(TypeError, match="foo"):
        optimize_radius(75.0, 300.0, 50.0, A5, foo=1)
    with pytest.raises(TypeError, match="foo"):
        optimize_radius_batch(75.0, 300.0, 50.0, A5, foo=1)
    with pytest.raises(InvalidParameterError, match="max_iter"):
        optimize_radius(75.0, 300.0, 50.0, A5, max_iter=-3)


def test_valid_ipopt_options_are_accepted():
    sol = optimize_radius(75.0, 300.0, 50.0, A5, tol=1e-10, max_iter=50)
    assert sol.success
    assert sol.r_sphere == pytest.approx(C_STAR * 300.0, abs=ATOL_R)


# ---------------------------------------------------------------------------------------------
# (f) an Ipopt failure is a status, not a success


def test_ipopt_failure_is_reported():
    sol = optimize_radius(75.0, 300.0, 50.0, A5, max_iter=1)
    assert sol.status == "Maximum_Iterations_Exceeded"
    assert sol.feasible  # the limits admit a radius; the solver did not finish
    assert not sol.success


def test_ipopt_failure_in_a_batch_is_reported_per_case():
    df = optimize_radius_batch(75.0, [100.0, 300.0, 600.0], 50.0, A5, max_iter=1, threads=1)
    assert df["status"].iloc[0] == "Infeasible_Limits"
    assert df["status"].iloc[1:].tolist() == ["Maximum_Iterations_Exceeded"] * 2
    assert df["detail"].tolist()[1:] == ["", ""]
