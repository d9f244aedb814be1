"""The lag, jerk-limited and bank-to-turn vehicle models (ccm_opt.sim.dynamic_models).

Each model is flown by ``casadi.integrator`` under the command the planar law gives,
``omega x v`` with a fixed turn-rate vector about down, from steady straight flight; the flown
lateral acceleration is compared with the closed-form step response written here, the speed
with its constant, the bank with its limits. Then each model flies the thesis's replay, and a
vanishing lag converges to the ideal point mass.
"""

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

import ccm_opt
from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.geometry import G0
from ccm_opt.sim.dynamic_models import CoordinatedTurn, FirstOrderLag, JerkLimited, SecondOrderLag
from ccm_opt.sim.replay import default_t_final
from ccm_opt.sim.vehicles import VehicleDynamics

V = 30.0  # speed [m/s]
W = 0.3  # turn rate [rad/s] about down: a commanded lateral acceleration of V W = 9 m/s^2
A_C = V * W
TOL = 1e-10  # integrator tolerances (abstol and reltol)
DOWN = np.array([0.0, 0.0, 1.0])


def fly(model, omega, velocity=(V, 0.0, 0.0), t_end=6.0, n=600, along=0.0, tol=TOL):
    """Integrate the model under ``omega x v`` (+ ``along`` m/s^2 along v) from steady flight.

    Returns the times (n + 1) and the states as columns (state_size, n + 1).
    """
    x = ca.SX.sym("x", model.state_size)
    v = x[3:6]
    command = ca.cross(ca.DM(omega), v) + along * v / ca.norm_2(v)
    t = np.linspace(0.0, t_end, n + 1)
    integ = ca.integrator(
        "fly",
        "cvodes",
        {"x": x, "ode": model.rhs(x, command)},
        0.0,
        list(t[1:]),
        {"abstol": tol, "reltol": tol},
    )
    x0 = model.initial_state([0.0, 0.0, -100.0], velocity)
    return t, np.column_stack([x0, integ(x0=x0)["xf"].full()])


def lateral(model, states):
    """The flown acceleration's component along the commanded direction down x v_hat, and the
    norm of the rest."""
    a, v = model.acceleration(states), model.velocity(states)
    direction = np.cross(DOWN, (v / np.linalg.norm(v, axis=0)).T).T
    along = np.einsum("ij,ij->j", a, direction)
    return along, np.linalg.norm(a - along * direction, axis=0)


# ------------------------------------------------------------------ closed-form step responses
def first_order(t, tau, target=A_C):
    return target * (1.0 - np.exp(-t / tau))


def second_order(t, wn, zeta, target=A_C):
    if zeta < 1:
        wd = wn * math.sqrt(1 - zeta**2)
        shape = np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
        return target * (1.0 - np.exp(-zeta * wn * t) * shape)
    if zeta == 1:
        return target * (1.0 - np.exp(-wn * t) * (1.0 + wn * t))
    root = math.sqrt(zeta**2 - 1)
    s1, s2 = -wn * (zeta - root), -wn * (zeta + root)
    return target * (1.0 + (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s1 - s2))


def ramp_then_lag(t, target, rate, tc):
    """A first-order lag (time constant tc) towards ``target`` whose rate is clipped at
    ``rate``: a ramp until the gap is ``rate tc``, then the exponential."""
    t1 = (target - rate * tc) / rate
    if t1 <= 0:
        return first_order(t, tc, target)
    return np.where(t <= t1, rate * t, target - rate * tc * np.exp(-(t - t1) / tc))


def bank_to_turn(t, rate, tc, n_max=math.inf):
    phi_c = min(math.atan(A_C / G0), math.acos(1 / n_max))
    return G0 * np.tan(ramp_then_lag(t, phi_c, rate, tc))


STEPS = [
    ("first order tau 0.2", FirstOrderLag(0.2), lambda t: first_order(t, 0.2)),
    ("first order tau 0.05", FirstOrderLag(0.05), lambda t: first_order(t, 0.05)),
    ("second order underdamped", SecondOrderLag(4.0, 0.5), lambda t: second_order(t, 4.0, 0.5)),
    ("second order critical", SecondOrderLag(4.0, 1.0), lambda t: second_order(t, 4.0, 1.0)),
    ("second order overdamped", SecondOrderLag(4.0, 2.0), lambda t: second_order(t, 4.0, 2.0)),
    ("jerk limit active", JerkLimited(20.0, 0.2), lambda t: ramp_then_lag(t, A_C, 20.0, 0.2)),
    ("jerk limit idle", JerkLimited(100.0, 0.2), lambda t: ramp_then_lag(t, A_C, 100.0, 0.2)),
    ("roll rate limited", CoordinatedTurn(1.0), lambda t: bank_to_turn(t, 1.0, 0.2)),
    ("roll lag only", CoordinatedTurn(10.0), lambda t: bank_to_turn(t, 10.0, 0.2)),
    ("bank limited", CoordinatedTurn(1.0, 1.2), lambda t: bank_to_turn(t, 1.0, 0.2, 1.2)),
    ("slow roll lag", CoordinatedTurn(1.0, 3.0, 0.5), lambda t: bank_to_turn(t, 1.0, 0.5, 3.0)),
]


@pytest.mark.parametrize(("model", "closed"), [s[1:] for s in STEPS], ids=[s[0] for s in STEPS])
def test_step_response_is_the_closed_form(model, closed):
    t, xs = fly(model, W * DOWN)
    along, rest = lateral(model, xs)
    np.testing.assert_allclose(along, closed(t), rtol=0, atol=1e-6 * A_C)
    assert np.max(rest) < 1e-9 * A_C  # all of it along the command, none along v or vertical


@pytest.mark.parametrize("model", [s[1] for s in STEPS], ids=[s[0] for s in STEPS])
@pytest.mark.parametrize("sign", [+1, -1], ids=["right", "left"])
def test_steady_state_is_the_command(model, sign):
    omega = sign * W * DOWN
    _, xs = fly(model, omega, t_end=30.0, n=10)  # 30 s: the slowest pole is 1.07 /s
    a, v = model.acceleration(xs[:, -1]), model.velocity(xs[:, -1])
    wanted = np.cross(omega, v)
    if isinstance(model, CoordinatedTurn) and math.isfinite(model.load_factor_max):
        # the bank limit caps it at g sqrt(n_max^2 - 1) = g tan(acos(1 / n_max))
        cap = G0 * math.sqrt(model.load_factor_max**2 - 1)
        wanted = wanted / np.linalg.norm(wanted) * min(cap, A_C)
    np.testing.assert_allclose(a, wanted, rtol=0, atol=1e-6 * A_C)


SPEED = [
    FirstOrderLag(0.2),
    SecondOrderLag(4.0, 0.3),
    JerkLimited(20.0, 0.1),
    CoordinatedTurn(1.0, 4.0),
]


@pytest.mark.parametrize("model", SPEED, ids=[m.name for m in SPEED])
def test_speed_is_conserved_and_only_the_lateral_part_flown(model):
    # a climbing flight, a turn-rate vector off every axis, and a command along v (not flown)
    velocity = np.array([24.0, 12.0, -6.0])
    speed = float(np.linalg.norm(velocity))
    _, xs = fly(model, [0.2, -0.4, 0.6], velocity=velocity, along=5.0, tol=1e-12)
    flown_speed = np.linalg.norm(model.velocity(xs), axis=0)
    assert np.max(np.abs(flown_speed / speed - 1)) < 1e-9
    a, v = model.acceleration(xs), model.velocity(xs)
    assert np.max(np.abs(np.einsum("ij,ij->j", a, v)) / speed) < 1e-9
    assert np.max(np.linalg.norm(a, axis=0)) > 1.0  # it turned
    if isinstance(model, CoordinatedTurn):  # a horizontal turn: the vertical velocity is kept
        np.testing.assert_allclose(v[2], velocity[2], rtol=0, atol=1e-9)


@pytest.mark.parametrize("sign", [+1, -1], ids=["right", "left"])
@pytest.mark.parametrize(
    ("rate", "n_max"),
    [(1.0, 1.2), (0.5, 2.0), (1.0, 1.05), (3.0, 1.05)],
    ids=["n1.2", "n2", "n1.05", "n1.05-lag-bound"],
)
def test_coordinated_turn_keeps_its_bank_and_roll_rate_limits(sign, rate, n_max):
    model = CoordinatedTurn(rate, n_max)
    # a hard turn (3 g commanded) that asks for more bank and roll rate than allowed
    t, xs = fly(model, sign * 1.0 * DOWN, t_end=6.0, n=1200)
    phi = xs[6]
    bank_max = math.acos(1 / n_max)
    assert model.bank_max == pytest.approx(bank_max, rel=1e-15)
    assert np.max(np.abs(phi)) <= bank_max * (1 + 1e-9)
    assert np.max(np.abs(phi)) == pytest.approx(bank_max, rel=1e-6)  # and it gets there
    assert np.all(sign * phi >= -1e-12)  # banks towards the command only
    slope = np.abs(np.diff(phi) / np.diff(t))
    assert np.max(slope) <= rate * (1 + 1e-6)
    if bank_max > rate * model.roll_time_constant:  # the lag asks for more: a ramp at the limit
        assert np.max(slope) == pytest.approx(rate, rel=1e-6)
    else:  # the lag alone, never faster than its start bank_max / T
        assert np.max(slope) <= bank_max / model.roll_time_constant


def test_jerk_limit_bounds_the_rate_seen_in_the_flight_frame():
    model = JerkLimited(15.0, 0.05)
    t, xs = fly(model, W * DOWN, t_end=1.5, n=1500)
    along, _ = lateral(model, xs)
    slope = np.diff(along) / np.diff(t)
    assert np.max(np.abs(slope)) <= 15.0 * (1 + 1e-6)
    assert np.max(slope) == pytest.approx(15.0, rel=1e-6)


# ------------------------------------------------------------------ the seam
MODELS = [
    FirstOrderLag(0.1),
    SecondOrderLag(10.0, 0.7),
    JerkLimited(200.0, 0.1),
    CoordinatedTurn(2.0),
]
SIZES = {"first_order_lag": 9, "second_order_lag": 12, "jerk_limited": 9, "coordinated_turn": 7}


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_models_implement_the_seam(model):
    assert isinstance(model, VehicleDynamics)
    assert model.command_size == 3
    assert model.state_size == SIZES[model.name]
    again = type(model)(*(float(getattr(model, f.name)) for f in dataclasses.fields(model)))
    assert again == model and hash(again) == hash(model) and again is not model
    assert {model: 1}[again] == 1
    assert model.name == type(model).name  # a class constant: nothing variable in it
    x0 = model.initial_state([1.0, 2.0, 3.0], [30.0, 40.0, 0.0])
    assert x0.shape == (model.state_size,)
    np.testing.assert_array_equal(x0[:6], [1, 2, 3, 30, 40, 0])
    np.testing.assert_array_equal(x0[6:], 0.0)  # steady flight: the lagged states at rest
    np.testing.assert_array_equal(model.velocity(x0), [30, 40, 0])
    np.testing.assert_array_equal(model.acceleration(x0), 0.0)
    columns = np.column_stack([x0, x0, x0])
    assert model.velocity(columns).shape == (3, 3)
    assert model.acceleration(columns).shape == (3, 3)
    # the straight command leaves steady flight steady
    x, u = ca.SX.sym("x", model.state_size), ca.SX.sym("u", 3)
    rate = ca.Function("rate", [x, u], [model.rhs(x, u)])(x0, [0, 0, 0]).full().ravel()
    np.testing.assert_array_equal(rate, np.r_[30.0, 40.0, 0.0, np.zeros(model.state_size - 3)])


def test_models_differ_by_their_parameters():
    assert FirstOrderLag(0.1) != FirstOrderLag(0.2)
    assert FirstOrderLag(1) == FirstOrderLag(1.0)
    assert isinstance(FirstOrderLag(1).tau, float)
    assert JerkLimited(10.0, 0.1) != JerkLimited(20.0, 0.1)
    assert CoordinatedTurn(1.0) == CoordinatedTurn(1.0, math.inf, 0.2, G0)
    assert CoordinatedTurn(1.0).bank_max == pytest.approx(math.pi / 2, rel=1e-15)


BAD = [
    (FirstOrderLag, {"tau": 0.0}, "tau"),
    (FirstOrderLag, {"tau": -0.1}, "tau"),
    (FirstOrderLag, {"tau": math.nan}, "tau"),
    (FirstOrderLag, {"tau": math.inf}, "tau"),
    (FirstOrderLag, {"tau": "0.1"}, "tau"),
    (FirstOrderLag, {"tau": True}, "tau"),
    (SecondOrderLag, {"natural_frequency": 0.0, "damping": 0.7}, "natural_frequency"),
    (SecondOrderLag, {"natural_frequency": math.nan, "damping": 0.7}, "natural_frequency"),
    (SecondOrderLag, {"natural_frequency": 5.0, "damping": 0.0}, "damping"),
    (SecondOrderLag, {"natural_frequency": 5.0, "damping": -0.5}, "damping"),
    (SecondOrderLag, {"natural_frequency": 5.0, "damping": None}, "damping"),
    (JerkLimited, {"jerk_max": 0.0, "tau": 0.1}, "jerk_max"),
    (JerkLimited, {"jerk_max": math.inf, "tau": 0.1}, "jerk_max"),
    (JerkLimited, {"jerk_max": 10.0, "tau": 0.0}, "tau"),
    (JerkLimited, {"jerk_max": 10.0, "tau": math.nan}, "tau"),
    (CoordinatedTurn, {"roll_rate_max": 0.0}, "roll_rate_max"),
    (CoordinatedTurn, {"roll_rate_max": -1.0}, "roll_rate_max"),
    (CoordinatedTurn, {"roll_rate_max": math.nan}, "roll_rate_max"),
    (CoordinatedTurn, {"roll_rate_max": "fast"}, "roll_rate_max"),
    (CoordinatedTurn, {"roll_rate_max": 1.0, "load_factor_max": 0.99}, "load_factor_max"),
    (CoordinatedTurn, {"roll_rate_max": 1.0, "load_factor_max": math.nan}, "load_factor_max"),
    (CoordinatedTurn, {"roll_rate_max": 1.0, "roll_time_constant": 0.0}, "roll_time_constant"),
    (CoordinatedTurn, {"roll_rate_max": 1.0, "roll_time_constant": -1}, "roll_time_constant"),
    (CoordinatedTurn, {"roll_rate_max": 1.0, "g": 0.0}, "g"),
]


@pytest.mark.parametrize(
    ("cls", "kwargs", "name"), BAD, ids=[f"{c.__name__}-{n}={k[n]!r}" for c, k, n in BAD]
)
def test_bad_parameters_are_refused_by_name(cls, kwargs, name):
    with pytest.raises(InvalidParameterError) as err:
        cls(**kwargs)
    assert err.value.parameter == name


def test_edge_values_are_accepted():
    assert CoordinatedTurn(math.inf).roll_rate_max == math.inf
    assert CoordinatedTurn(1.0, 1).bank_max == 0.0  # n_max = 1: no bank, no turn
    assert SecondOrderLag(1, 3).damping == 3.0


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_bad_states_are_refused(model):
    with pytest.raises(InvalidParameterError) as err:
        model.initial_state([0, 0, 0], [0, 0, 0])
    assert err.value.parameter == "velocity"
    with pytest.raises(InvalidParameterError) as err:
        model.initial_state([0, 0], [30, 0, 0])
    assert err.value.parameter == "position"
    with pytest.raises(InvalidParameterError) as err:
        model.acceleration(np.zeros(model.state_size + 1))
    assert err.value.parameter == "states"


def test_coordinated_turn_needs_a_horizontal_velocity():
    with pytest.raises(InvalidParameterError) as err:
        CoordinatedTurn(1.0).initial_state([0, 0, 0], [0, 0, -30])
    assert err.value.parameter == "velocity"


# ------------------------------------------------------------------ the replay
ALLOWED = {"ok", "Sphere_Violated", "Not_Rejoined", "Collision"}


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_replay_flies_each_model(model):
    scenario = ccm_opt.thesis.scenario(1)
    traj = ccm_opt.simulate(scenario, guidance=ccm_opt.ReactiveGuidance(scenario, dynamics=model))
    assert traj.status in ALLOWED, traj.detail
    assert [e.name for e in traj.events][:1] == ["detection"]
    assert len(traj.events) == 4  # three regions flown, then the rejoin
    assert traj.t[-1] == pytest.approx(default_t_final(scenario), rel=1e-12)
    speed = np.linalg.norm(traj.velocity, axis=1)
    np.testing.assert_allclose(speed, scenario.speed, rtol=1e-7)
    # the law does not anticipate the lag: the turn starts late and cuts into the sphere
    assert traj.metrics().clearance < 0


def _positions(traj, t):
    """Positions at times t: the cubic through the samples with their velocities."""
    tt, first = np.unique(traj.t, return_index=True)
    return CubicHermiteSpline(tt, traj.position[first], traj.velocity[first])(t)


def test_a_vanishing_lag_converges_to_the_ideal_point_mass():
    scenario = ccm_opt.thesis.scenario(1)
    ideal = ccm_opt.simulate(scenario)
    assert ideal.status == "ok"
    t = np.linspace(0.0, ideal.t[-1], 4001)
    reference = _positions(ideal, t)
    errors = []
    for tau in (1e-4, 1e-3, 1e-2):
        guidance = ccm_opt.ReactiveGuidance(scenario, dynamics=FirstOrderLag(tau))
        traj = ccm_opt.simulate(scenario, guidance=guidance)
        assert traj.t[-1] == pytest.approx(ideal.t[-1], rel=1e-12)
        errors.append(np.max(np.linalg.norm(_positions(traj, t) - reference, axis=1)))
    # O(tau): each tenfold smaller lag gives a tenfold smaller error
    assert errors[0] < 0.1
    for big, small in zip(errors[1:], errors[:-1], strict=True):
        assert big / small == pytest.approx(10.0, rel=0.1)


# ------------------------------------------------------------------ stiffness
def _rhs_jacobian(model, x0):
    """The Jacobian of the model's right-hand side at ``x0`` under no command."""
    x = ca.SX.sym("x", model.state_size)
    jac = ca.Function("rhs_jacobian", [x], [ca.jacobian(model.rhs(x, ca.DM.zeros(3)), x)])
    return jac(x0).full()


@pytest.mark.parametrize(
    ("model", "expected"),
    [
        (FirstOrderLag(0.3), 0.3),
        (SecondOrderLag(4.0, 0.5), 0.25),
        (SecondOrderLag(4.0, 1.0), 0.25),
        (SecondOrderLag(4.0, 2.0), 1.0 / (4.0 * (2.0 + math.sqrt(3.0)))),
        (JerkLimited(30.0, 0.2), 0.2),
        (CoordinatedTurn(1.0, roll_time_constant=0.1), 0.1),
        (ccm_opt.GravityPointMass(30.0, 0.01), 1.0 / (2 * 0.01 * 30.0)),
    ],
    ids=lambda p: getattr(p, "name", ""),
)
def test_the_declared_time_constant_is_the_jacobians(model, expected):
    assert model.fastest_time_constant == pytest.approx(expected, rel=1e-12)
    x0 = model.initial_state([0.0, 0.0, -100.0], [V, 0.0, 0.0])  # steady at trim speed
    eig = np.linalg.eigvals(_rhs_jacobian(model, x0))
    assert np.max(np.abs(eig)) * model.fastest_time_constant == pytest.approx(1.0, rel=1e-9)


def test_the_point_masses_are_not_stiff_and_keep_adams():
    from ccm_opt.sim.replay import DEFAULT_INTEGRATOR_OPTIONS
    from ccm_opt.sim.vehicles import AnglePointMass, PointMass

    for model in (PointMass(), AnglePointMass(), ccm_opt.GravityPointMass(V)):
        assert model.fastest_time_constant == math.inf and model.stiff is False
    traj = ccm_opt.simulate(ccm_opt.thesis.scenario(1))
    assert traj.integrator_options == DEFAULT_INTEGRATOR_OPTIONS["cvodes"]
    assert traj.integrator_options["linear_multistep_method"] == "adams"
    assert traj.integrator_options["nonlinear_solver_iteration"] == "functional"


@pytest.mark.parametrize(
    ("model", "stiff"),
    [
        (FirstOrderLag(0.05), False),
        (FirstOrderLag(0.01), True),
        (SecondOrderLag(20.0, 0.7), False),
        (SecondOrderLag(100.0, 0.7), True),
        (JerkLimited(200.0, 0.05), False),
        (CoordinatedTurn(3.0), False),
        (CoordinatedTurn(3.0, roll_time_constant=1e-3), True),
    ],
    ids=repr,
)
def test_the_replay_picks_bdf_for_a_stiff_model_only(model, stiff):
    from ccm_opt.sim.vehicles import STIFF_TIME_CONSTANT

    assert model.stiff is stiff
    assert stiff == (model.fastest_time_constant < STIFF_TIME_CONSTANT)
    s = ccm_opt.thesis.scenario(1)
    traj = ccm_opt.simulate(s, guidance=ccm_opt.ReactiveGuidance(s, dynamics=model))
    options = traj.integrator_options
    assert options["linear_multistep_method"] == ("bdf" if stiff else "adams")
    assert options["nonlinear_solver_iteration"] == ("newton" if stiff else "functional")
    assert options["abstol"] == options["reltol"] == 1e-10  # the same accuracy either way
    given = ccm_opt.simulate(
        s, guidance=ccm_opt.ReactiveGuidance(s, dynamics=model), linear_multistep_method="adams"
    )
    assert given.integrator_options["linear_multistep_method"] == "adams"  # the user's win


STIFF = [FirstOrderLag(1e-6), SecondOrderLag(1e6, 0.7), JerkLimited(1e9, 1e-6)]


@pytest.mark.parametrize("model", STIFF, ids=repr)
def test_a_microsecond_lag_flies_as_the_point_mass_does(model):
    # Adams with functional iteration ran out of steps on each (CV_TOO_MUCH_WORK)
    s = ccm_opt.thesis.scenario(1)
    ideal = ccm_opt.simulate(s)
    traj = ccm_opt.simulate(s, guidance=ccm_opt.ReactiveGuidance(s, dynamics=model))
    assert traj.status not in ("Integrator_Failed", "Guidance_Stalled"), traj.detail
    assert len(traj.events) == len(ideal.events) == 4
    assert traj.integrator_calls <= ideal.integrator_calls + 2
    # the loss is V lead sin(chi1) <= V lead to first order (ccm_opt.models.lag)
    loss = ideal.metrics().min_distance - traj.metrics().min_distance
    assert -1e-7 < loss <= s.speed * model.lead * (1 + 1e-3) + 1e-7


def test_lags_down_to_a_microsecond_converge_at_order_tau():
    scenario = ccm_opt.thesis.scenario(1)
    ideal = ccm_opt.simulate(scenario)
    t = np.linspace(0.0, ideal.t[-1], 4001)
    reference = _positions(ideal, t)
    errors = []
    for tau in (1e-6, 1e-5, 1e-4):
        guidance = ccm_opt.ReactiveGuidance(scenario, dynamics=FirstOrderLag(tau))
        traj = ccm_opt.simulate(scenario, guidance=guidance)
        errors.append(np.max(np.linalg.norm(_positions(traj, t) - reference, axis=1)))
    for big, small in zip(errors[1:], errors[:-1], strict=True):
        assert big / small == pytest.approx(10.0, rel=0.1)


def test_bdf_and_adams_fly_a_stiff_lag_alike():
    s = ccm_opt.thesis.scenario(1)
    law = ccm_opt.ReactiveGuidance(s, dynamics=FirstOrderLag(0.01))
    bdf = ccm_opt.simulate(s, guidance=law)
    law = ccm_opt.ReactiveGuidance(s, dynamics=FirstOrderLag(0.01))
    adams = ccm_opt.simulate(
        s, guidance=law, linear_multistep_method="adams", nonlinear_solver_iteration="functional"
    )
    assert bdf.integrator_options["linear_multistep_method"] == "bdf"
    assert [e.name for e in bdf.events] == [e.name for e in adams.events]
    for a, b in zip(bdf.events, adams.events, strict=True):
        assert a.time == pytest.approx(b.time, abs=1e-7)
    assert bdf.metrics().min_distance == pytest.approx(adams.metrics().min_distance, abs=1e-6)
    np.testing.assert_allclose(bdf.position[-1], adams.position[-1], atol=1e-5)


def test_an_integrator_failure_is_in_the_detail_and_never_on_stderr(capfd):
    import sys

    s = ccm_opt.thesis.scenario(1)
    law = ccm_opt.ReactiveGuidance(s, dynamics=FirstOrderLag(1e-6))
    stream = sys.stderr
    # the point mass's Adams forced onto a microsecond lag: CVODES runs out of steps
    traj = ccm_opt.simulate(
        s, guidance=law, linear_multistep_method="adams", nonlinear_solver_iteration="functional"
    )
    assert traj.status == "Integrator_Failed"
    assert "CV_TOO_MUCH_WORK" in traj.detail
    assert "mxstep steps taken before reaching tout" in traj.detail  # SUNDIALS's message
    assert "Input 0 (x0)" in traj.detail  # and CasADi's dump of the failed call
    assert sys.stderr is stream
    assert capfd.readouterr().err == ""


def test_a_bank_to_turn_vehicle_flies_g_sqrt_n2_minus_1_at_most():
    turn = CoordinatedTurn(math.inf, load_factor_max=5.0)
    assert turn.lateral_acceleration_max == pytest.approx(G0 * math.sqrt(24.0), rel=1e-15)
    assert turn.lateral_acceleration_max < 5 * G0  # 4.90 g: the tables' 5 g is not flown
    omega = [0.0, 0.0, 5 * G0 / V]  # a 5 g command
    _, x = fly(turn, omega, t_end=6.0, n=60)
    along, _ = lateral(turn, x)
    assert along[-1] == pytest.approx(G0 * math.sqrt(24.0), rel=1e-7)  # TOL, over 30 T
    enough = CoordinatedTurn(math.inf, load_factor_max=math.sqrt(26.0))
    _, x = fly(enough, omega, t_end=6.0, n=60)
    assert lateral(enough, x)[0][-1] == pytest.approx(5 * G0, rel=1e-7)


def test_a_bank_to_turn_vehicle_does_not_fly_a_vertical_avoidance():
    s = ccm_opt.thesis.scenario(2)  # Table 2: the vertical plane
    traj = ccm_opt.simulate(s, guidance=ccm_opt.ReactiveGuidance(s, dynamics=CoordinatedTurn(3.0)))
    assert s.plane == "vertical"
    assert traj.status in ("Collision", "Sphere_Violated")
    # it holds its line: the turn is about down, and the command has no horizontal part
    rel = traj.position - np.asarray(s.start)
    along = np.asarray(s.velocity) / s.speed
    assert np.max(np.linalg.norm(rel - np.outer(rel @ along, along), axis=1)) < 1e-6


def test_the_replays_status_says_what_a_bank_to_turn_vehicle_cannot_fly():
    # Table 1's plan turns at 57.6 m/s^2 against the 48.04 m/s^2 (g sqrt(24)) a load factor
    # of 5 banks to; Table 2's maneuver is in the vertical plane, which banking does not fly
    bank = CoordinatedTurn(1.0, load_factor_max=5.0)
    assert bank.lateral_acceleration_max == pytest.approx(G0 * math.sqrt(24.0), rel=1e-15)
    level = ccm_opt.thesis.scenario(1)
    level = level.replace(vehicle=ccm_opt.Vehicle(dynamics=bank))
    traj = ccm_opt.simulate(level)
    assert "beyond the 48.0426 m/s^2 the vehicle's model can fly (CoordinatedTurn)" in traj.detail
    climb = ccm_opt.thesis.scenario(2)
    climb = climb.replace(vehicle=ccm_opt.Vehicle(dynamics=bank))
    traj = ccm_opt.simulate(climb)
    assert "turns only in the horizontal plane" in traj.detail
    # a point mass flies both: nothing of the kind is said
    assert "vehicle's model" not in ccm_opt.simulate(ccm_opt.thesis.scenario(2)).detail
