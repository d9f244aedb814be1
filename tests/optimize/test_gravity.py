"""Gravity and speed dynamics in the vertical plane: potential and kinetic energy apart."""

import math

import casadi as ca
import numpy as np
import pytest

import ccm_opt
from ccm_opt import (
    G0,
    GravityPointMass,
    InvalidParameterError,
    Obstacle,
    ReactiveGuidance,
    Scenario,
)

V = 30.0


def over_the_top():
    """Level flight, the obstacle on the path, avoided in the vertical plane (a climb)."""
    return Scenario([0, 0, 0], [V, 0, 0], Obstacle([300, 0, 0]), 50.0, 120.0, plane="vertical")


def test_the_ideal_point_mass_climbs_without_paying_for_it():
    m = ccm_opt.simulate(over_the_top()).metrics()
    height = m.potential_energy_peak / G0
    assert 0 < height < 2 * 50.0 and m.kinetic_energy_lost < 1e-6 * V**2  # its speed is held


def test_without_drag_the_climb_is_paid_in_speed_exactly():
    # V**2 / 2 + g h is constant: the kinetic energy given up is the potential energy held
    s = over_the_top()
    law = ReactiveGuidance(s, dynamics=GravityPointMass(V))
    traj = ccm_opt.simulate(s, guidance=law)
    m = traj.metrics()
    assert m.kinetic_energy_lost == pytest.approx(m.potential_energy_peak, rel=1e-6)
    energy = 0.5 * np.sum(traj.velocity**2, axis=1) - G0 * traj.position[:, 2]
    assert np.ptp(energy) < 1e-6 * V**2


def test_a_steady_climb_settles_at_its_closed_form_speed():
    # dV/dt = -g sin(gamma) + c (V_trim^2 - V^2): V -> sqrt(V_trim^2 - g sin(gamma) / c)
    model = GravityPointMass(V, drag_coefficient=2e-3)
    gamma = math.radians(10.0)
    x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 3)
    f = ca.integrator(
        "f",
        "cvodes",
        {"x": x, "p": u, "ode": model.rhs(x, u)},
        0.0,
        2000.0,
        {"abstol": 1e-12, "reltol": 1e-12},
    )
    x0 = model.initial_state([0, 0, 0], [V * math.cos(gamma), 0, -V * math.sin(gamma)])
    end = f(x0=x0, p=[0, 0, 0])["xf"].full().ravel()
    speed = np.linalg.norm(end[3:6])
    assert speed == pytest.approx(math.sqrt(V**2 - G0 * math.sin(gamma) / 2e-3), rel=1e-9)
    # the direction of flight is held: only the speed changes without a command
    assert end[5] / speed == pytest.approx(-math.sin(gamma), rel=1e-12)


def test_below_its_trim_speed_the_engine_pays_part_of_the_climb():
    # thrust balances drag at V_trim: slower, it exceeds the drag and gives speed back
    s = over_the_top()
    law = ReactiveGuidance(s, dynamics=GravityPointMass(V, drag_coefficient=1e-3))
    m = ccm_opt.simulate(s, guidance=law).metrics()
    assert 0 < m.kinetic_energy_lost < m.potential_energy_peak


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"trim_speed": 0.0}, "trim_speed"),
        ({"trim_speed": V, "drag_coefficient": -1.0}, "drag_coefficient"),
        ({"trim_speed": V, "g": 0.0}, "g"),
    ],
)
def test_bad_input_is_refused_naming_it(kwargs, name):
    with pytest.raises(InvalidParameterError) as err:
        GravityPointMass(**kwargs)
    assert err.value.parameter == name


def _rate(model, state, command):
    x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 3)
    return ca.Function("rate", [x, u], [model.rhs(x, u)])(state, command).full().ravel()


@pytest.mark.parametrize("sign", [-1.0, 1.0], ids=["pull_up", "push_over"])
def test_gravitys_normal_component_is_cancelled_for_free(sign):
    # a "5 g" command normal to level flight is flown as 5 g: the lift that also holds the
    # 1 g of gravity (6 g pulling up, 4 g pushing over) is not the model's (class notes)
    level = [0.0, 0.0, -100.0, V, 0.0, 0.0]
    command = [0.0, 0.0, sign * 5 * G0]  # NED: -5 g down is 5 g up
    v_dot = _rate(GravityPointMass(V), level, command)[3:]
    np.testing.assert_allclose(v_dot, command, rtol=0, atol=1e-12)
    lift = np.asarray(command) - np.array([0.0, 0.0, G0])  # what an airframe would pull
    assert np.linalg.norm(lift) / G0 == pytest.approx(5 - sign, rel=1e-12)


def test_its_time_constant_is_the_drags_and_it_is_never_stiff_in_practice():
    assert GravityPointMass(V).fastest_time_constant == math.inf
    assert not GravityPointMass(V).stiff
    drag = GravityPointMass(V, drag_coefficient=1e-3)
    assert drag.fastest_time_constant == pytest.approx(1 / (2 * 1e-3 * V), rel=1e-15)  # 16.7 s
    assert not drag.stiff
    assert GravityPointMass(V, drag_coefficient=10.0).stiff  # 1.7 ms: BDF would be chosen
