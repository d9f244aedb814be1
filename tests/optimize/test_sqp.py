"""SQP beside Ipopt (thesis Sec. 6.3): the radius and joint problems on CasADi's ``sqpmethod``.

Expected values are closed forms written here (the bounds of Eq. 6.13; the thesis cost's
stationary ratio from a root finder on a derivative taken by hand), the thesis's own "No
Solution" rows of Tables 5 and 7, and Ipopt's answers: two independent methods (interior
point, SQP with an active-set QP) that must agree.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import ccm_opt
from ccm_opt import G0, InvalidParameterError, optimize_radius, optimize_radius_batch
from ccm_opt._casadi import NLP_SOLVERS, nlp_options
from ccm_opt.models.objectives import OBJECTIVES
from ccm_opt.optimize import joint
from ccm_opt.optimize import radius as opt
from ccm_opt.optimize.results import SQPMETHOD_STATUSES, STATUSES, SUCCESS
from ccm_opt.studies.solvers import compare_solvers
from ccm_opt.studies.thesis import TABLE4, TABLE5, TABLE6, TABLE7

A5 = 5 * G0
# Both solvers' points are polished to rounding; 1e-9 relative is far inside the 1e-6 m the
# package promises between its methods and far outside rounding (1e-16).
RTOL = 1e-9
KKT_TOL = 1e-6  # the certificate's relative residuals, as in test_optimize.py
SQP_TOL = 1e-6  # the radius problem's tol_du = tol_pr for sqpmethod (and Ipopt's tol)

T5 = (75.0, np.array(TABLE4["detection_distance"], float), 50.0, A5)
T7 = (np.array(TABLE6["speed"], float), 200.0, 50.0, A5)
TABLES = {5: T5, 7: T7}


def g(x):
    """The thesis cost over V^4/dd^2 at x = R/dd: 1/x^2 + (2x/(1-x^2))^2 (Eqs. 4.8, 6.14)."""
    return x**-2 + 4 * x**2 / (1 - x**2) ** 2


def dg(x):
    """g'(x), by hand: -2/x^3 + 8x(1+x^2)/(1-x^2)^3."""
    return -2 / x**3 + 8 * x * (1 + x**2) / (1 - x**2) ** 3


X_STAR = brentq(dg, 0.1, 0.9)  # the stationary ratio, 0.5234643...


def bounds(v, dd, ro, a_max):
    """Eq. 6.13, element-wise."""
    k = np.asarray(v, float) ** 2 / a_max
    return np.maximum(ro, k), -k + np.sqrt(k**2 + np.asarray(dd, float) ** 2)


# ---------------------------------------------------------------------------------------------
# the radius problem: SQP = Ipopt = closed form on Tables 5 and 7


@pytest.mark.parametrize("objective", ["thesis", "energy"])
@pytest.mark.parametrize("table", [5, 7])
def test_sqp_radius_equals_ipopt_and_the_closed_form(table, objective):
    args = TABLES[table]
    ipopt = optimize_radius_batch(*args, objective=objective)
    sqp = optimize_radius_batch(*args, objective=objective, solver="sqpmethod")
    v, dd = np.broadcast_arrays(args[0], args[1])
    lo, hi = bounds(v, dd, 50.0, A5)
    ratio = X_STAR if objective == "thesis" else 0.0  # the energy integral grows with R
    expected = np.where(lo <= hi, np.clip(ratio * dd, lo, hi), np.nan)
    np.testing.assert_allclose(sqp["r_sphere"], expected, rtol=RTOL)
    np.testing.assert_allclose(sqp["r_sphere"], ipopt["r_sphere"], rtol=RTOL)
    assert (sqp["status"].astype(str)[sqp["feasible"]] == "Solve_Succeeded").all()
    assert sqp["active"].tolist() == ipopt["active"].tolist()


@pytest.mark.parametrize("table", [5, 7])
def test_sqp_multipliers_and_certificate_equal_ipopts(table):
    ipopt = optimize_radius_batch(*TABLES[table])
    sqp = optimize_radius_batch(*TABLES[table], solver="sqpmethod")
    ok = sqp["feasible"].to_numpy()
    cols = [c for c in sqp if c.startswith(("mu_", "lambda_"))]
    a, b = ipopt.loc[ok, cols].to_numpy(), sqp.loc[ok, cols].to_numpy()
    assert (b >= 0).all()  # the same sign convention: every multiplier non-negative
    np.testing.assert_allclose(b, a, rtol=RTOL, atol=RTOL * np.abs(a).max())
    kkt = sqp.loc[ok, [c for c in sqp if c.startswith("kkt_")]].to_numpy()
    assert (kkt <= KKT_TOL).all()
    # Table 5's dd = 200 m sits on R_min (the region-2 limit): a positive multiplier there
    if table == 5:
        row = sqp[sqp["detection_distance"] == 200.0].iloc[0]
        assert row["active"] == "lower" and row["mu_a_region2"] > 0


@pytest.mark.parametrize("table", [5, 7])
def test_infeasible_rows_are_reported_the_same(table):
    printed = TABLE5 if table == 5 else TABLE7
    ipopt = optimize_radius_batch(*TABLES[table])
    sqp = optimize_radius_batch(*TABLES[table], solver="sqpmethod")
    none = [printed[k] is None for k in printed]  # the thesis's "No Solution" rows
    assert (~sqp["feasible"]).tolist() == none
    assert sqp["status"].astype(str).tolist() == ipopt["status"].astype(str).tolist()
    assert sqp["detail"].tolist() == ipopt["detail"].tolist()
    assert sqp.loc[none, "iterations"].eq(0).all()


def test_sqps_own_point_meets_its_stopping_test_before_the_polish():
    """The polish must not be what makes SQP right: its raw point is already within tol_du."""
    v, dd = np.full(9, 75.0), np.arange(200.0, 1001.0, 100.0)
    w = np.zeros(9)
    lo, hi = bounds(v, dd, 50.0, A5)
    ref = v**4 / dd**2 * g(0.5)
    key = nlp_options("sqpmethod", opt.NLP_DEFAULTS["sqpmethod"], {})
    x0 = np.clip(0.3 * dd, lo, hi)
    x, status, iters = opt._nlp_chunk(v, dd, w, lo, hi, ref, x0, "thesis", key, 0, "sqpmethod")
    assert set(status) == {"Solve_Succeeded"} and iters[0] <= 10
    interior = (lo < X_STAR * dd) & (X_STAR * dd < hi)
    # the scaled problem's gradient, d(cost/ref)/d(R/dd) = g'(x)/g(1/2), within tol_du
    grad = dg(x[interior] / dd[interior]) / g(0.5)
    assert np.max(np.abs(grad)) <= SQP_TOL
    # an active-set QP ends on the bound itself, not O(mu) inside it as a barrier method does
    np.testing.assert_allclose(x[~interior], lo[~interior], rtol=1e-14)


def test_sqp_batch_over_several_chunks_matches_the_closed_form():
    rng = np.random.default_rng(12)
    n = 3 * opt._MAX_CHUNK["sqpmethod"] + 7
    v, dd = rng.uniform(20.0, 150.0, n), rng.uniform(200.0, 3000.0, n)
    df = optimize_radius_batch(v, dd, 50.0, A5, solver="sqpmethod", threads=2)
    lo, hi = bounds(v, dd, 50.0, A5)
    ok = lo <= hi
    assert ok.sum() > 2 * opt._MAX_CHUNK["sqpmethod"]
    np.testing.assert_allclose(df["r_sphere"][ok], np.clip(X_STAR * dd, lo, hi)[ok], rtol=RTOL)
    assert df.loc[ok, "status"].astype(str).eq("Solve_Succeeded").all()


def test_a_bound_active_in_every_case_of_a_chunk():
    # the energy optimum is R_min in every case, so every bound of each chunk's QP enters the
    # active set, one per QP iteration (the QP's iteration limit is sized on the chunk)
    v, dd = np.full(600, 75.0), np.linspace(200.0, 5000.0, 600)
    df = optimize_radius_batch(v, dd, 50.0, A5, objective="energy", solver="sqpmethod")
    np.testing.assert_allclose(df["r_sphere"], bounds(v, dd, 50.0, A5)[0], rtol=RTOL)
    assert df["active"].eq("lower").all()


def test_another_qp_solver_gives_the_same_radius():
    base = optimize_radius(75.0, 300.0, 50.0, A5)
    sol = optimize_radius(75.0, 300.0, 50.0, A5, solver="sqpmethod", qpsol="qpoases")
    assert sol.success and sol.r_sphere == pytest.approx(base.r_sphere, rel=RTOL)


# ---------------------------------------------------------------------------------------------
# statuses, the registry and refusals


def test_sqp_statuses_are_documented_codes():
    assert set(SQPMETHOD_STATUSES) <= set(STATUSES)
    assert "Solve_Succeeded" in SUCCESS


def test_sqp_failure_is_a_status_not_a_success():
    sol = optimize_radius(75.0, 300.0, 50.0, A5, solver="sqpmethod", max_iter=0)
    assert sol.status == "Maximum_Iterations_Exceeded" and sol.status in STATUSES
    assert sol.feasible and not sol.success


def test_sqp_failure_in_a_batch_is_reported_per_case():
    df = optimize_radius_batch(
        75.0, [100.0, 300.0, 600.0], 50.0, A5, solver="sqpmethod", max_iter=0, threads=1
    )
    assert (
        df["status"].astype(str).tolist()
        == ["Infeasible_Limits"] + ["Maximum_Iterations_Exceeded"] * 2
    )


@pytest.mark.parametrize("solver", ["snopt", "SQP", 3, None])
@pytest.mark.parametrize(
    "call",
    [
        lambda s: optimize_radius(75.0, 300.0, 50.0, A5, solver=s),
        lambda s: optimize_radius_batch(75.0, [300.0, 400.0], 50.0, A5, solver=s),
        lambda s: ccm_opt.optimize_speed_and_radius(300.0, 50.0, A5, 20.0, 100.0, solver=s),
        lambda s: ccm_opt.pareto_front(300.0, 50.0, A5, 20.0, 100.0, solver=s),
    ],
)
def test_a_bad_solver_name_is_refused(call, solver):
    with pytest.raises(InvalidParameterError) as err:
        call(solver)
    assert err.value.parameter == "solver"


@pytest.mark.parametrize("method", ["closed_form", "grid"])
def test_sqp_applies_to_the_nlp_method_only(method):
    with pytest.raises(InvalidParameterError) as err:
        optimize_radius(75.0, 300.0, 50.0, A5, method=method, solver="sqpmethod")
    assert err.value.parameter == "solver"


@pytest.mark.parametrize(
    "call",
    [
        lambda **o: optimize_radius(75.0, 300.0, 50.0, A5, solver="sqpmethod", **o),
        lambda **o: optimize_radius_batch(75.0, 300.0, 50.0, A5, solver="sqpmethod", **o),
        lambda **o: ccm_opt.optimize_speed_and_radius(
            300.0, 50.0, A5, 20.0, 100.0, solver="sqpmethod", **o
        ),
    ],
)
@pytest.mark.parametrize("option", ["tol_duu", "print_level", "mu_init"])
def test_an_option_sqpmethod_does_not_have_is_a_type_error(call, option):
    # Ipopt's own options (print_level, mu_init) are not sqpmethod's either
    with pytest.raises(TypeError, match=rf"'{option}'.*sqpmethod option"):
        call(**{option: 1e-6})


def test_sqpmethod_options_are_vetted():
    assert dict(nlp_options("sqpmethod", {}, {"tol_du": 1e-9}))["tol_du"] == 1e-9
    with pytest.raises(TypeError, match="tol_duu"):
        nlp_options("sqpmethod", {}, {"tol_duu": 1e-9})
    with pytest.raises(InvalidParameterError) as err:  # a value it rejects
        nlp_options("sqpmethod", {}, {"max_iter": "many"})
    assert err.value.parameter == "sqpmethod_options" and "max_iter" in err.value.reason
    with pytest.raises(InvalidParameterError) as err:  # an unknown QP option is a bad value
        nlp_options("sqpmethod", {}, {"qpsol_options": {"no_such": 1}})
    assert "qpsol_options" in err.value.reason and "no_such" in err.value.reason
    with pytest.raises(InvalidParameterError, match="qpsol"):
        nlp_options("sqpmethod", {}, {"qpsol": "no_such_qp"})


def test_valid_sqpmethod_options_reach_the_solver():
    loose = optimize_radius(75.0, 300.0, 50.0, A5, solver="sqpmethod", max_iter=1)
    assert loose.iterations == 1 and loose.status == "Maximum_Iterations_Exceeded"
    sol = optimize_radius(75.0, 300.0, 50.0, A5, solver="sqpmethod", tol_du=1e-12)
    assert sol.success and sol.r_sphere == pytest.approx(X_STAR * 300.0, rel=RTOL)


def test_the_registry_names_the_two_solvers():
    assert set(NLP_SOLVERS) == {"ipopt", "sqpmethod"}
    assert NLP_SOLVERS["sqpmethod"].defaults["qpsol"] == "qrqp"


def test_sqp_prints_nothing(capfd):
    optimize_radius(80.0, 350.0, 50.0, A5, solver="sqpmethod", tol_du=1e-7)
    ccm_opt.optimize_speed_and_radius(
        350.0, 50.0, A5, 20.0, 100.0, solver="sqpmethod", tol_du=1e-9
    )
    out, err = capfd.readouterr()
    assert out == "" and "QRQP" not in err


# ---------------------------------------------------------------------------------------------
# the joint problem


JOINT = [
    ((200.0, 50.0, A5, 20.0, 200.0), "thesis", None),
    ((300.0, 50.0, A5, 20.0, 100.0), "energy", None),
    ((300.0, 50.0, A5, 20.0, 100.0), "energy_time", 1e4),
    ((400.0, 50.0, A5, 30.0, 150.0), "energy_time", 3e5),
    ((1000.0, 50.0, A5, 30.0, 80.0), "energy_time", 1e5),
]


@pytest.mark.parametrize(("args", "objective", "weight"), JOINT)
def test_sqp_joint_optimum_equals_ipopts(args, objective, weight):
    a = ccm_opt.optimize_speed_and_radius(*args, objective=objective, time_weight=weight)
    b = ccm_opt.optimize_speed_and_radius(
        *args, objective=objective, time_weight=weight, solver="sqpmethod"
    )
    assert b.success and b.status == "Solve_Succeeded"
    assert b.speed == pytest.approx(a.speed, rel=RTOL)
    assert b.r_sphere == pytest.approx(a.r_sphere, rel=RTOL)
    assert b.active == a.active and b.unique and a.unique
    ma, mb = (np.array(dataclasses.astuple(s.multipliers)) for s in (a, b))
    np.testing.assert_allclose(mb, ma, rtol=RTOL, atol=RTOL * np.abs(ma).max())
    assert b.kkt.satisfied(KKT_TOL)


@pytest.mark.parametrize(
    ("objective", "args", "weight"),
    [
        ("energy_time", (400.0, 50.0, A5, 30.0, 150.0), 3e5),
        ("energy", (300.0, 50.0, A5, 20.0, 100.0), 0.0),
    ],
)
def test_raw_multipliers_share_casadis_sign_convention(objective, args, weight):
    """lam_g >= 0 at an active upper limit and lam_x < 0 at a lower bound, for both solvers,
    read before any polish (which could otherwise hide a sign error)."""
    dd, ro, am, vs, vm = args
    lo, hi = bounds(vs, dd, ro, am)
    ref = float(OBJECTIVES[objective](vm, dd, 0.5 * dd, weight))
    raw = {}
    for solver in ("ipopt", "sqpmethod"):
        key = nlp_options(solver, joint.NLP_DEFAULTS[solver], {})
        res = joint._solver(objective, key, solver)(
            x0=[vs / vm, 0.5 * (lo + hi) / dd],
            p=[vm, dd, am, weight, ref],
            lbx=[vs / vm, ro / dd],
            ubx=[1.0, 1.0],
            lbg=-np.inf,
            ubg=0.0,
        )
        raw[solver] = np.concatenate([np.asarray(res[k]).ravel() for k in ("lam_x", "lam_g")])
    a, b = raw["ipopt"], raw["sqpmethod"]
    # Ipopt's multipliers of inactive constraints are O(mu) = 1e-11, SQP's exactly 0
    np.testing.assert_allclose(b, a, atol=1e-8 * np.abs(a).max())
    big = np.abs(a) > 1e-6 * np.abs(a).max()
    assert np.array_equal(np.sign(a[big]), np.sign(b[big]))


def test_sqp_pareto_front_equals_ipopts():
    args = (300.0, 50.0, A5, 20.0, 100.0)
    a = ccm_opt.pareto_front(*args, n_points=4)
    b = ccm_opt.pareto_front(*args, n_points=4, solver="sqpmethod")
    for col in ("speed", "r_sphere", "energy", "duration"):
        np.testing.assert_allclose(b[col], a[col], rtol=RTOL)
    assert b["status"].astype(str).eq("Solve_Succeeded").all()


def test_joint_infeasible_is_reported_the_same():
    a = ccm_opt.optimize_speed_and_radius(100.0, 50.0, A5, 75.0, 80.0)
    b = ccm_opt.optimize_speed_and_radius(100.0, 50.0, A5, 75.0, 80.0, solver="sqpmethod")
    assert a.status == b.status == "Infeasible_Limits" and a.detail == b.detail


# ---------------------------------------------------------------------------------------------
# the comparison study


@pytest.mark.parametrize("table", [5, 7])
def test_compare_solvers_table(table):
    df = compare_solvers(table, repeats=1)
    key, printed = ("detection_distance", TABLE5) if table == 5 else ("speed", TABLE7)
    assert df[key].tolist() == [float(k) for k in printed]
    none = np.array([printed[k] is None for k in printed])
    assert df["r_sphere_ipopt"].isna().to_numpy().tolist() == none.tolist()
    ok = ~none
    # the radii against the closed form written here
    v, dd = np.broadcast_arrays(*TABLES[table][:2])
    lo, hi = bounds(v, dd, 50.0, A5)
    for s in ("ipopt", "sqpmethod"):
        np.testing.assert_allclose(
            df.loc[ok, f"r_sphere_{s}"], np.clip(X_STAR * dd, lo, hi)[ok], rtol=RTOL
        )
        assert (df.loc[ok, f"iterations_{s}"] > 0).all()
        assert (df.loc[none, f"iterations_{s}"] == 0).all()
        assert df.loc[ok, f"status_{s}"].astype(str).eq("Solve_Succeeded").all()
        assert df.loc[none, f"status_{s}"].astype(str).eq("Infeasible_Limits").all()
        assert (df.loc[ok, f"kkt_{s}"] <= KKT_TOL).all()
        assert (df[f"seconds_{s}"] > 0).all()
    assert (df.loc[ok, "difference"].abs() <= RTOL * df.loc[ok, "r_sphere_ipopt"]).all()
    assert (df.loc[ok, "multiplier_difference"] <= RTOL).all()
    np.testing.assert_allclose(df["time_ratio"], df["seconds_sqpmethod"] / df["seconds_ipopt"])


@pytest.mark.parametrize(("table", "repeats"), [(6, 1), (True, 1), ("5", 1), (5, 0)])
def test_compare_solvers_refuses_bad_input(table, repeats):
    with pytest.raises(InvalidParameterError):
        compare_solvers(table, repeats=repeats)


def test_x_star_is_the_thesis_ratio():
    # the thesis's 0.523464 dd (Sec. 6.4.1), as the package documents it
    assert math.isclose(X_STAR, 0.523464, abs_tol=5e-7)
