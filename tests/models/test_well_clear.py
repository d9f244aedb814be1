"""DO-365 well-clear and NMAC: closed forms against brute-force time-stepping of the straight
relative motion ``s(t) = r - v t`` (dense sampling, refined around the sampled minimum, and
finite differences), hand cases, symmetry, and the inputs refused."""

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ccm_opt import InvalidParameterError
from ccm_opt.models.cone import collision_cone
from ccm_opt.models.well_clear import (
    DO365_PHASE1,
    FOOT,
    NMAC_THRESHOLDS,
    NMACThresholds,
    WellClearThresholds,
    horizontal_approach,
    loss_of_well_clear,
    modified_tau,
    nmac,
    vertical_approach,
)

D = DO365_PHASE1.dmod  # 4000 ft = DTHR = HMD*


def random_cases(n, seed, horizontal=20_000.0, speed=400.0):
    """``n`` relative states: positions within ``horizontal`` m (1 km vertically), speeds
    up to ``speed`` m/s (30 m/s vertically)."""
    rng = np.random.default_rng(seed)
    r = np.column_stack(
        [rng.uniform(-horizontal, horizontal, (n, 2)), rng.uniform(-1000.0, 1000.0, n)]
    )
    v = np.column_stack([rng.uniform(-speed, speed, (n, 2)), rng.uniform(-30.0, 30.0, n)])
    return r, v


def encounter_cases(n, seed, hmd_max, t_cpa=(-30.0, 120.0), speed=(20.0, 400.0), vertical=300.0):
    """``n`` relative states built from their closest approach: a miss distance up to
    ``hmd_max``, a time to CPA in ``t_cpa`` (negative: past), a closing speed in ``speed``,
    a vertical separation within ``vertical`` m and rate within 20 m/s."""
    rng = np.random.default_rng(seed)
    heading = rng.uniform(-np.pi, np.pi, n)
    vh = rng.uniform(*speed, n)[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
    across = np.column_stack([-np.sin(heading), np.cos(heading)])
    rh = rng.uniform(*t_cpa, n)[:, None] * vh + rng.uniform(0.0, hmd_max, n)[:, None] * across
    r = np.column_stack([rh, rng.uniform(-vertical, vertical, n)])
    return r, np.column_stack([vh, rng.uniform(-20.0, 20.0, n)])


def horizontal_separation(r, v, t):
    """|s_h(t)| at the times ``t`` (any shape), by stepping the straight motion."""
    s = r[:2] - np.multiply.outer(t, v[:2])
    return np.hypot(s[..., 0], s[..., 1])


def batch_separation(r, v, t):
    """|s_h(t)| of each case of a batch ``(n, 3)`` at one time ``t``."""
    s = r[:, :2] - t * v[:, :2]
    return np.hypot(s[:, 0], s[:, 1])


def sampled_minimum(f, t0, t1, points=2001, rounds=6):
    """The least value of a unimodal ``f`` on [t0, t1] and where, by dense sampling refined
    around the sampled minimum (each round narrows the window to two grid steps)."""
    lo, hi = t0, t1
    for _ in range(rounds):
        t = np.linspace(lo, hi, points)
        k = int(np.argmin(f(t)))
        step = (hi - lo) / (points - 1)
        lo, hi = max(t0, t[k] - step), min(t1, t[k] + step)
    t = np.linspace(lo, hi, points)
    k = int(np.argmin(f(t)))
    return float(f(t)[k]), float(t[k])


def first_time(condition, t0, t1, points=20001, rounds=32):
    """The first time in [t0, t1] a monotone-on-entry ``condition(t)`` holds, by stepping a
    grid and bisecting the step where it turns true; inf if it never holds on the grid."""
    t = np.linspace(t0, t1, points)
    hits = np.flatnonzero(condition(t))
    if hits.size == 0:
        return math.inf
    k = hits[0]
    if k == 0:
        return float(t0)
    lo, hi = t[k - 1], t[k]
    for _ in range(rounds):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if condition(np.array([mid]))[0] else (mid, hi)
    return float(hi)


# --------------------------------------------------------------------------- horizontal
R, V = random_cases(300, seed=1)


@pytest.mark.parametrize("lookahead", [60.0, 180.0, math.inf])
def test_hmd_is_the_least_separation_over_the_lookahead(lookahead):
    hmd = horizontal_approach(R, V, lookahead)[3]
    t_cpa = horizontal_approach(R, V, lookahead)[2]
    worst = 0.0
    assert np.min(np.hypot(V[:, 0], V[:, 1])) > 1.0  # so t* <= |r_h| / |v_h| < |r_h| s
    for k in range(len(R)):
        end = lookahead if math.isfinite(lookahead) else 2 * np.linalg.norm(R[k])
        least, when = sampled_minimum(lambda t, k=k: horizontal_separation(R[k], V[k], t), 0, end)
        worst = max(worst, abs(least - hmd[k]) / max(1.0, least))
        assert hmd[k] <= least + 1e-9 * max(1.0, least)  # the closed form is the minimum
        if np.hypot(*V[k, :2]) > 1.0 and least > 1.0:
            assert t_cpa[k] == pytest.approx(when, abs=1e-6 * max(1.0, end))
    assert worst < 1e-9, worst


def test_time_to_cpa_and_hmd_are_the_cone_tests_when_closing():
    dist, _, t_cpa, hmd = horizontal_approach(R, V)
    miss, t_closest, _, _ = collision_cone(R[:, :2], V[:, :2], 1.0)
    closing = t_closest > 0
    assert closing.sum() > 100 and (~closing).sum() > 100
    np.testing.assert_allclose(t_cpa[closing], t_closest[closing], rtol=1e-12)
    np.testing.assert_allclose(hmd[closing], miss[closing], rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(t_cpa[~closing], 0.0)  # diverging: the CPA is now
    np.testing.assert_allclose(hmd[~closing], dist[~closing], rtol=1e-12)


def test_closure_rate_is_minus_the_sampled_range_rate():
    closure = horizontal_approach(R, V)[1]
    h = 1e-3
    rate = (batch_separation(R, V, h) - batch_separation(R, V, -h)) / (2 * h)
    np.testing.assert_allclose(closure, -rate, rtol=1e-6, atol=1e-6)


# --------------------------------------------------------------------------- modified tau
@pytest.mark.parametrize("dmod", [0.0, 500.0, D])
def test_modified_tau_is_twice_the_tangent_time_of_the_squared_range(dmod):
    # q(t) = |s_h(t)|**2 sampled at -h, 0, h; its tangent at 0 reaches DMOD**2 at tau_mod / 2
    tau = modified_tau(R, V, dmod)
    h = 1e-2
    q = [batch_separation(R, V, t) ** 2 for t in (-h, 0.0, h)]
    slope = (q[2] - q[0]) / (2 * h)
    outside, closing = q[1] > dmod**2, slope < 0
    expected = np.where(
        outside, np.where(closing, 2 * (dmod**2 - q[1]) / np.where(closing, slope, 1), np.inf), 0
    )
    assert (outside & closing).sum() > 100
    np.testing.assert_allclose(tau, expected, rtol=1e-7)


def test_modified_tau_reaches_zero_where_the_range_reaches_dmod():
    # time-step the straight motion: tau_mod(s(t)) first vanishes at the entry into DMOD
    r, v = encounter_cases(200, seed=2, hmd_max=D, t_cpa=(10.0, 90.0))
    _, _, _, hmd = horizontal_approach(r, v)
    closing = (np.sum(r[:, :2] * v[:, :2], axis=1) > 0) & (hmd < 0.8 * D)
    closing &= np.hypot(r[:, 0], r[:, 1]) > D
    worst, cases = 0.0, 0
    for rk, vk in zip(r[closing], v[closing], strict=True):
        end = 2 * np.linalg.norm(rk[:2]) / np.linalg.norm(vk[:2])

        def tau_zero(t, rk=rk, vk=vk):
            return modified_tau(rk - np.multiply.outer(t, vk), vk) == 0.0

        def inside(t, rk=rk, vk=vk):
            return horizontal_separation(rk, vk, t) <= D

        t_tau, t_range = first_time(tau_zero, 0.0, end), first_time(inside, 0.0, end)
        worst = max(worst, abs(t_tau - t_range))
        cases += 1
    assert cases > 60
    assert worst < 1e-8, worst


def test_modified_tau_head_on_without_dmod_is_the_time_to_collision():
    r, v = np.array([10_000.0, 0.0, 0.0]), np.array([250.0, 0.0, 0.0])
    least, when = sampled_minimum(lambda t: horizontal_separation(r, v, t), 0.0, 100.0)
    assert least < 1e-6
    assert modified_tau(r, v, 0.0) == pytest.approx(when, abs=1e-6)
    assert modified_tau(r, v, 0.0) == 40.0


# --------------------------------------------------------------------------- vertical
def test_time_to_coaltitude_is_the_sampled_crossing():
    dh, rate, t_coa = vertical_approach(R, V)
    np.testing.assert_allclose(dh, np.abs(R[:, 2]), rtol=0)
    h = 1e-3
    step = [np.abs(R[:, 2] - V[:, 2] * t) for t in (-h, h)]
    np.testing.assert_allclose(rate, -(step[1] - step[0]) / (2 * h), rtol=1e-6, atol=1e-9)
    for k in range(len(R)):
        end = 2e4  # |r_d| <= 1000 m over |v_d| >= 0.05 m/s

        def crossed(t, k=k):
            return np.sign(R[k, 2] - V[k, 2] * t) != np.sign(R[k, 2])

        sampled = first_time(crossed, 0.0, end) if abs(V[k, 2]) > 0.05 else math.inf
        if math.isinf(sampled):
            assert math.isinf(t_coa[k]) or t_coa[k] > end
        else:
            assert t_coa[k] == pytest.approx(sampled, rel=1e-9, abs=1e-9)


# --------------------------------------------------------------------------- loss of well-clear
def brute_force_loss(r, v, t: WellClearThresholds):
    """DO-365's test from sampled quantities: the range now, tau_mod from the sampled squared
    range's tangent, HMD from the sampled minimum, dh now."""
    now = horizontal_separation(r, v, 0.0)
    h = 1e-2
    slope = (horizontal_separation(r, v, h) ** 2 - horizontal_separation(r, v, -h) ** 2) / (2 * h)
    if now <= t.dmod:
        tau = 0.0
    elif slope < 0:
        tau = 2 * (t.dmod**2 - now**2) / slope
    else:
        tau = math.inf
    hmd, _ = sampled_minimum(lambda s: horizontal_separation(r, v, s), 0.0, 1e5)
    horizontal = now <= t.dthr or (0 <= tau <= t.taumod and hmd <= t.hmd_star)
    return horizontal and abs(r[2]) <= t.zthr, horizontal, abs(r[2]) <= t.zthr


@pytest.mark.parametrize(
    "thresholds", [DO365_PHASE1, WellClearThresholds(600.0, 900.0, 20.0, 300.0, 80.0)]
)
def test_loss_of_well_clear_agrees_with_the_brute_force_test(thresholds):
    r, v = encounter_cases(
        500,
        seed=3,
        hmd_max=2 * thresholds.hmd_star,
        t_cpa=(-10.0, 60.0),
        vertical=2 * thresholds.zthr,
    )
    ours = np.column_stack(loss_of_well_clear(r, v, **dataclasses.asdict(thresholds)))
    brute = np.array([brute_force_loss(rk, vk, thresholds) for rk, vk in zip(r, v, strict=True)])
    np.testing.assert_array_equal(ours, brute.astype(float))
    # the cases cover every branch: losses, horizontal-only, vertical-only, clear
    assert ours[:, 0].sum() > 20
    assert (ours[:, 1] > ours[:, 0]).sum() > 20 and (ours[:, 2] > ours[:, 0]).sum() > 20


def test_the_first_loss_along_the_motion_is_the_root_of_the_tau_quadratic():
    # DTHR = DMOD = HMD* = D, co-altitude: a closing pair outside D first loses well-clear
    # where |s|**2 + TAUMOD s . ds/dt = D**2, the smaller root of
    # |v|**2 t**2 + (TAUMOD |v|**2 - 2 r . v) t + |r|**2 - TAUMOD r . v - D**2
    r, v = encounter_cases(120, seed=4, hmd_max=1.5 * D, t_cpa=(0.0, 120.0))
    r[:, 2] = v[:, 2] = 0.0
    worst, cases = 0.0, 0
    for rk, vk in zip(r, v, strict=True):
        a = vk @ vk
        b = DO365_PHASE1.taumod * a - 2 * rk @ vk
        c = rk @ rk - DO365_PHASE1.taumod * (rk @ vk) - D**2
        disc = b * b - 4 * a * c
        if rk @ rk <= D**2 or rk @ vk <= 0 or disc < 0:
            continue
        root = (-b - math.sqrt(disc)) / (2 * a)
        end = 3 * np.linalg.norm(rk) / np.sqrt(a)

        def lost(t, rk=rk, vk=vk):
            return loss_of_well_clear(rk - np.multiply.outer(t, vk), vk)[0] == 1.0

        if horizontal_approach(rk, vk)[3] > D:  # the miss too wide: never lost
            assert math.isinf(first_time(lost, 0.0, end))
        elif root <= 0:  # tau_mod <= TAUMOD already: lost now
            assert first_time(lost, 0.0, end) == 0.0
        else:
            worst = max(worst, abs(first_time(lost, 0.0, end) - root))
            cases += 1
    assert cases > 20
    assert worst < 1e-8, worst


# --------------------------------------------------------------------------- hand cases
def test_head_on():
    r, v = [10_000.0, 0.0, 0.0], [250.0, 0.0, 0.0]  # 500 kn closing
    assert horizontal_approach(r, v) == (10_000.0, 250.0, 40.0, 0.0)
    assert modified_tau(r, v) == pytest.approx((1e8 - D**2) / 2.5e6, rel=1e-14)
    assert loss_of_well_clear(r, v) == (0.0, 0.0, 1.0)  # tau_mod 34.4 s: lost at 35 s
    assert loss_of_well_clear(r, v, taumod=40.0) == (1.0, 1.0, 1.0)


def test_overtaking():
    r, v = [2000.0, 50.0, 0.0], [20.0, 0.0, 0.0]  # 20 m/s faster, 50 m aside
    dist, closure, t_cpa, hmd = horizontal_approach(r, v)
    assert closure == pytest.approx(2000.0 * 20.0 / dist)
    assert (t_cpa, hmd) == (pytest.approx(100.0), pytest.approx(50.0))
    tau = modified_tau(r, v)
    assert tau == pytest.approx((2000.0**2 + 50.0**2 - D**2) / 40_000.0)
    assert loss_of_well_clear(r, v)[0] == (1.0 if tau <= 35.0 else 0.0) == 0.0


def test_diverging():
    r, v = [2000.0, 0.0, 0.0], [-50.0, 0.0, 0.0]
    assert horizontal_approach(r, v) == (2000.0, -50.0, 0.0, 2000.0)
    assert modified_tau(r, v) == math.inf
    assert loss_of_well_clear(r, v) == (0.0, 0.0, 1.0)  # outside DTHR: clear
    assert loss_of_well_clear([1000.0, 0.0, 0.0], v) == (1.0, 1.0, 1.0)  # within DTHR


def test_co_altitude_and_vertical_limits():
    assert vertical_approach([0.0, 0.0, 0.0], [0.0, 0.0, 3.0]) == (0.0, -3.0, 0.0)
    assert vertical_approach([0.0, 0.0, 50.0], [0.0, 0.0, 0.0]) == (50.0, 0.0, math.inf)
    zthr = DO365_PHASE1.zthr
    assert loss_of_well_clear([500.0, 0.0, zthr], [0.0, 0.0, 0.0])[2] == 1.0  # <= ZTHR
    assert loss_of_well_clear([500.0, 0.0, zthr + 1e-6], [0.0, 0.0, 0.0])[2] == 0.0
    # with a TCOA, a converging pair 300 m apart 10 s from co-altitude is a vertical loss
    assert loss_of_well_clear([500.0, 0.0, 300.0], [0.0, 0.0, 30.0], tcoa=10.0)[2] == 1.0
    assert loss_of_well_clear([500.0, 0.0, 300.0], [0.0, 0.0, 29.0], tcoa=10.0)[2] == 0.0


def test_within_dmod():
    r, v = [800.0, 300.0, 0.0], [10.0, -40.0, 0.0]
    assert modified_tau(r, v) == 0.0
    assert modified_tau(r, v, 500.0) == math.inf  # outside a smaller DMOD, parting
    assert loss_of_well_clear(r, v, dthr=0.0) == (1.0, 1.0, 1.0)  # by tau_mod = 0 alone


def test_nmac():
    h, z = NMAC_THRESHOLDS.horizontal, NMAC_THRESHOLDS.vertical
    assert (h, z) == (500 * FOOT, 100 * FOOT)
    assert nmac([h - 1e-9, 0.0, z - 1e-9]) == 1.0
    assert nmac([h, 0.0, 0.0]) == 0.0 and nmac([0.0, 0.0, z]) == 0.0  # strict
    rng = np.random.default_rng(5)
    r = rng.uniform(-300.0, 300.0, (2000, 3)) * [1.0, 1.0, 0.2]
    expected = (np.hypot(r[:, 0], r[:, 1]) < h) & (np.abs(r[:, 2]) < z)
    np.testing.assert_array_equal(nmac(r), expected.astype(float))
    assert nmac(r, horizontal=50.0, vertical=10.0).sum() < expected.sum()


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.floats(-1e4, 1e4), min_size=3, max_size=3),
    st.lists(st.floats(-400.0, 400.0), min_size=3, max_size=3),
)
def test_every_metric_is_symmetric_in_the_two_aircraft(r, v):
    r, v = np.array(r), np.array(v)
    mirror = -r, -v
    for func in (horizontal_approach, vertical_approach, loss_of_well_clear):
        assert func(r, v) == func(*mirror)
    assert modified_tau(r, v) == modified_tau(*mirror)
    assert nmac(r) == nmac(-r)


def test_the_formulas_are_symbolic_with_finite_derivatives():
    r, v = ca.SX.sym("r", 3), ca.SX.sym("v", 3)
    tau = modified_tau.casadi(r, v, D)
    grad = ca.Function("g", [r, v], [ca.jacobian(tau, ca.vertcat(r, v))])
    for point in ([5000.0, 100.0, 0.0], [500.0, 0.0, 0.0], [5000.0, 0.0, 0.0]):
        for vel in ([100.0, 0.0, 0.0], [-100.0, 0.0, 0.0], [0.0, 0.0, 0.0]):
            assert np.all(np.isfinite(np.asarray(grad(point, vel))))
    out = loss_of_well_clear.named(r, v, *dataclasses.astuple(DO365_PHASE1))
    assert set(out) == {"violation", "horizontal_violation", "vertical_violation"}


def test_thresholds_in_si_from_feet():
    assert DO365_PHASE1 == WellClearThresholds(
        dthr=1219.2, dmod=1219.2, taumod=35.0, hmd_star=1219.2, zthr=137.16, tcoa=0.0
    )
    assert dataclasses.asdict(DO365_PHASE1) == loss_of_well_clear.defaults
    assert modified_tau.defaults == {"dmod": DO365_PHASE1.dmod}
    assert nmac.defaults == dataclasses.asdict(NMAC_THRESHOLDS)
    with pytest.raises(dataclasses.FrozenInstanceError):
        DO365_PHASE1.dthr = 0.0


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("call", "name", "value"),
    [
        (lambda: loss_of_well_clear([1.0, 0, 0], [1.0, 0, 0], dthr=-1.0), "dthr", -1.0),
        (lambda: loss_of_well_clear([1.0, 0, 0], [1.0, 0, 0], taumod=math.nan), "taumod", None),
        (lambda: loss_of_well_clear([1.0, 0, 0], [1.0, 0, 0], zthr=[1.0, -2.0]), "zthr", -2.0),
        (lambda: modified_tau([1.0, 0, 0], [1.0, 0, 0], math.inf), "dmod", math.inf),
        (lambda: horizontal_approach([1.0, 0, 0], [1.0, 0, 0], 0.0), "lookahead_time", 0.0),
        (lambda: nmac([1.0, 0, 0], vertical=-3.0), "vertical", -3.0),
        (lambda: WellClearThresholds(1.0, 1.0, -35.0, 1.0, 1.0), "taumod", -35.0),
        (lambda: WellClearThresholds(1.0, 1.0, 35.0, 1.0, math.inf), "zthr", math.inf),
        (lambda: WellClearThresholds.from_ft(4000, "4000", 35, 4000, 450), "dmod_ft", "4000"),
        (lambda: NMACThresholds(-1.0, 30.0), "horizontal", -1.0),
        (lambda: NMACThresholds(150.0, True), "vertical", True),
    ],
)
def test_bad_thresholds_are_refused_naming_them(call, name, value):
    with pytest.raises(InvalidParameterError) as err:
        call()
    assert err.value.parameter == name
    if value is not None:
        assert err.value.value == value
