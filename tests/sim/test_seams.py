"""The three declared seams take a new implementation: guidance laws, vehicle dynamics,
obstacle motion. Each minimal implementation lives here, and is checked against a closed form
or against the built-in implementation, never against numbers the code under test produced.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

import ccm_opt
from ccm_opt import InvalidParameterError, Obstacle, Static, Vehicle, thesis
from ccm_opt._casadi import symbolic
from ccm_opt.sim.guidance.base import GuidanceBase, Region, RegionLaw
from ccm_opt.sim.replay import default_t_final
from ccm_opt.sim.vehicles import DynamicsBase, PointMass

V = 30 * math.sqrt(2)  # Table 1: velocity [30 30 0] m/s
T_DET = (150 * math.sqrt(2) - 75.0) / V  # obstacle on the path 150 sqrt(2) m ahead, dd 75 m
R2 = (75.0**2 - 50.0**2) / (2 * 50.0)  # Eq. 4.8 on the path: (dd^2 - r^2) / (2 r) = 31.25 m


# --------------------------------------------------------------------------- guidance laws
@symbolic([("state", 6), ("parameters", 3)], [("acceleration", (3, 1))])
def rate_command(x, omega):
    """``omega x v``: the acceleration that turns the velocity at the rate vector omega."""
    return ca.cross(omega, x[3:6])


@symbolic([("state", 6), ("parameters", 4)], ["never"])
def never_signal(x, q):
    """Distance to a point plus a positive margin: never falls through 0."""
    return ca.norm_2(x[0:3] - q[0:3]) + q[3]


class MinimalLaw(GuidanceBase):
    """A guidance law with one region that never ends: a constant turn-rate vector forever.

    ``signal=None`` names no switching signal; ``signal="never"`` names one that cannot cross,
    so the replay evaluates and tests it on every output step and still never switches.
    """

    command = rate_command
    signals = never_signal

    def __init__(self, scenario, omega=(0.0, 0.0, 0.0), signal=None) -> None:
        self.scenario = scenario
        self.dynamics = PointMass()
        self.omega = np.asarray(omega, dtype=float)
        self.signal = signal
        self.region = Region.CRUISE
        self.plan = None
        self.switches = 0

    def initial_state(self):
        return np.r_[self.scenario.start, self.scenario.velocity]

    def law(self):
        radius = math.inf if not self.omega.any() else V / np.linalg.norm(self.omega)
        return RegionLaw(
            region=int(self.region),
            turn_rate=tuple(self.omega),
            radius=radius,
            signal=self.signal,
            direction=-1,
            ell=0.0,
            predicted_duration=math.inf,
            end_event="",
        )

    def command_parameters(self):
        return self.omega.copy()

    def signal_parameters(self, origin=None):
        base = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
        return np.r_[np.asarray(self.scenario.obstacle.center) - base, 1.0]

    def detects(self, state):
        return False

    def switch(self, time, state):
        self.switches += 1
        raise AssertionError(f"the minimal law has no switch (asked at t={time})")

    def flown(self, states, regions):
        states = np.asarray(states)
        return states[:, 3:6], np.tile(self.omega, (len(states), 1))

    def status(self, t_final, failed):
        return []

    def review(self, trajectory):
        return []


@pytest.mark.parametrize("signal", [None, "never"])
def test_guidance_seam_flies_a_law_that_never_turns(signal):
    scenario = thesis.scenario(1)
    law = MinimalLaw(scenario, signal=signal)
    assert isinstance(law, ccm_opt.Guidance)
    traj = ccm_opt.simulate(scenario, guidance=law)
    assert traj.events == () and law.switches == 0
    # never detected, it flies through the (point) obstacle on its path: the status says so
    assert traj.plan is None and traj.status == "Collision"
    assert "never detected" in traj.detail
    assert traj.t[0] == 0.0 and traj.t[-1] == pytest.approx(default_t_final(scenario), abs=1e-9)
    assert np.all(np.diff(traj.t) >= 0)
    line = np.asarray(scenario.start) + np.outer(traj.t, scenario.velocity)
    assert np.max(np.linalg.norm(traj.position - line, axis=1)) < 1e-6
    np.testing.assert_allclose(traj.velocity, np.broadcast_to(scenario.velocity, (len(traj.t), 3)))
    # straight through the obstacle: the minimum distance of the line is 0, at t = 5 s
    assert traj.metrics().min_distance < V * 0.01
    assert np.all(traj.a_lat == 0.0) and traj.a_lat_peak == 0.0


@pytest.mark.parametrize("signal", [None, "never"])
@pytest.mark.parametrize("omega", [0.3, -0.5])
def test_guidance_seam_flies_a_constant_turn_as_the_exact_circle(omega, signal):
    scenario = thesis.scenario(1)
    law = MinimalLaw(scenario, omega=(0.0, 0.0, omega), signal=signal)
    assert isinstance(law, ccm_opt.Guidance)
    traj = ccm_opt.simulate(scenario, t_final=12.0, guidance=law)
    assert traj.events == ()
    start, v0 = np.asarray(scenario.start), np.asarray(scenario.velocity)
    down = np.array([0.0, 0.0, 1.0])
    # turning about the down axis at the rate omega: the circle of radius V / |omega|
    wt = omega * traj.t[:, None]
    circle = start + (np.sin(wt) * v0 + (1 - np.cos(wt)) * np.cross(down, v0)) / omega
    assert np.max(np.linalg.norm(traj.position - circle, axis=1)) < 1e-6
    center = start + np.cross(down, v0) / omega
    radius = np.linalg.norm(traj.position - center, axis=1)
    np.testing.assert_allclose(radius, V / abs(omega), rtol=0, atol=1e-6)
    np.testing.assert_allclose(traj.position[:, 2], start[2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.abs(traj.a_lat), V * abs(omega), rtol=1e-9)  # V^2 / radius
    assert abs(omega) * traj.t[-1] > 2 * math.pi * 0.55  # more than half a circle flown


def test_guidance_seam_refuses_what_is_not_a_law():
    with pytest.raises(InvalidParameterError) as err:
        ccm_opt.simulate(thesis.scenario(1), guidance=object())
    assert err.value.parameter == "guidance"


# --------------------------------------------------------------------------- vehicle dynamics
@dataclass(frozen=True)
class GainPointMass(DynamicsBase):
    """A point mass that gets ``k`` times the commanded acceleration: ``[v, k a]``."""

    k: float = 1.0
    name: str = "gain_point_mass"
    state_size: int = 6
    command_size: int = 3

    def rhs(self, state, command):
        return ca.vertcat(state[3:6], self.k * command)

    def initial_state(self, position, velocity):
        return np.concatenate([np.asarray(position, float), np.asarray(velocity, float)])

    def velocity(self, states):
        return np.asarray(states, dtype=float)[3:6]


def _fly(dynamics, **options):
    scenario = thesis.scenario(1)
    scenario = scenario.replace(vehicle=Vehicle(dynamics=dynamics))
    return ccm_opt.simulate(scenario, **options)


def test_dynamics_seam_with_unit_gain_is_the_point_mass():
    assert isinstance(GainPointMass(), ccm_opt.VehicleDynamics)
    mine, builtin = _fly(GainPointMass(1.0)), _fly(PointMass())
    assert [e.name for e in mine.events] == [e.name for e in builtin.events]
    np.testing.assert_allclose(
        [e.time for e in mine.events], [e.time for e in builtin.events], rtol=0, atol=1e-9
    )
    assert mine.t.shape == builtin.t.shape
    np.testing.assert_allclose(mine.t, builtin.t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mine.position, builtin.position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mine.velocity, builtin.velocity, rtol=0, atol=1e-9)
    assert mine.status == builtin.status == "ok"


@pytest.mark.parametrize("k", [0.8, 1.5, 2.0])
def test_dynamics_seam_gain_scales_the_turn_radius(k):
    traj = _fly(GainPointMass(k))
    assert traj.plan is not None and traj.plan.needed
    # cruise is straight whatever k is: detection at the closed-form time, the plan of Eq. 4.8
    assert traj.events[0].name == "detection"
    assert traj.events[0].time == pytest.approx(T_DET, abs=1e-8)
    assert traj.plan.radius[0] == pytest.approx(R2, rel=1e-12)
    inside = traj.region == 1
    assert inside.sum() >= 10
    t, p = traj.t[inside], traj.position[inside]
    # three samples of region 1: their circumradius is V^2 / (k a) = R2 / k
    a, b, c = p[0], p[len(p) // 2], p[-1]
    sides = [np.linalg.norm(b - c), np.linalg.norm(a - c), np.linalg.norm(a - b)]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a))
    assert np.prod(sides) / (4 * area) == pytest.approx(R2 / k, rel=1e-6)
    # and every sample: the exact circle from the detection point at the rate k V / R2
    p_det = np.asarray(thesis.scenario(1).start) + T_DET * np.asarray(thesis.scenario(1).velocity)
    v0 = np.asarray(thesis.scenario(1).velocity)
    axis = np.asarray(traj.plan.laws[0].turn_rate)
    axis = axis / np.linalg.norm(axis)
    w = k * V / R2
    wt = w * (t - T_DET)[:, None]
    circle = p_det + (np.sin(wt) * v0 + (1 - np.cos(wt)) * np.cross(axis, v0)) / w
    assert np.max(np.linalg.norm(p - circle, axis=1)) < 1e-6
    builtin = _fly(PointMass())
    gap = np.linalg.norm(traj.position[inside][-1] - builtin.position[builtin.region == 1][-1])
    assert gap > 1.0  # k != 1 flies another path


def test_dynamics_seam_refuses_what_is_not_a_model():
    with pytest.raises(InvalidParameterError) as err:
        Vehicle(dynamics=object())
    assert err.value.parameter == "dynamics"


# --------------------------------------------------------------------------- obstacle motion
@dataclass(frozen=True)
class AtRest:
    """A static obstacle written independently of :class:`ccm_opt.Static`."""

    def displacement(self, t):
        return np.zeros((*np.shape(t), 3))

    def velocity(self, t):
        return np.zeros((*np.shape(t), 3))


@dataclass(frozen=True)
class ConstantVelocity:
    """The centre moves at the constant velocity ``u``."""

    u: tuple[float, float, float]

    def displacement(self, t):
        return np.asarray(t, dtype=float)[..., None] * np.asarray(self.u, dtype=float)

    def velocity(self, t):
        return np.broadcast_to(np.asarray(self.u, dtype=float), (*np.shape(t), 3)).copy()


def _with_motion(motion):
    center = thesis.scenario(1).obstacle.center
    return thesis.scenario(1, obstacle=Obstacle(center, motion=motion))


@pytest.mark.parametrize("maneuver", ["curvature", "sharp"])
def test_motion_seam_static_model_is_static(maneuver):
    assert isinstance(AtRest(), ccm_opt.ObstacleMotion)
    mine = ccm_opt.simulate(_with_motion(AtRest()), maneuver)
    builtin = ccm_opt.simulate(_with_motion(Static()), maneuver)
    assert mine.events == builtin.events
    np.testing.assert_array_equal(mine.t, builtin.t)
    np.testing.assert_array_equal(mine.position, builtin.position)
    np.testing.assert_array_equal(mine.velocity, builtin.velocity)
    assert mine.metrics() == builtin.metrics()
    assert mine.status == builtin.status == "ok"


@pytest.mark.parametrize("u", [(-4.0, 3.0, 0.0), (2.0, -2.0, 1.0)])
def test_motion_seam_metrics_read_the_moving_position(u):
    scenario = _with_motion(ConstantVelocity(u))
    center = np.asarray(scenario.obstacle.center)
    traj = ccm_opt.simulate(scenario)
    moving = center + traj.t[:, None] * np.asarray(u)
    dist = np.linalg.norm(traj.position - moving, axis=1)
    m = traj.metrics()
    assert m.min_distance == pytest.approx(dist.min(), rel=1e-12)
    assert m.min_distance_time == traj.t[np.argmin(dist)]
    assert m.clearance == pytest.approx(dist.min() - 50.0, rel=1e-12)
    # the centre at t = 0 would give another minimum: the metrics do not read `center`
    fixed = np.linalg.norm(traj.position - center, axis=1).min()
    assert abs(fixed - dist.min()) > 1e-3


def _field_with(motion):
    """A field of two: a head-on intruder under ``motion`` and a static obstacle beyond."""
    obstacles = [
        Obstacle((900.0, 0.0, 0.0), 10.0, motion=motion),
        Obstacle((3000.0, 400.0, 0.0), 10.0),
    ]
    vehicle = Vehicle(a_max=3 * ccm_opt.G0)
    return ccm_opt.Scenario(
        (0, 0, 0),
        (30, 0, 0),
        r_sphere=50,
        detection_distance=150,
        vehicle=vehicle,
        obstacles=obstacles,
    )


def test_motion_seam_a_users_moving_model_in_a_field_is_flown_as_the_built_in_one():
    # a user's own constant velocity is sensed, measured and avoided where it is, as the
    # built-in ConstantVelocity is: not at its centre at t = 0 (which the vehicle flew
    # through, "No_Maneuver", when only the built-in models counted as moving)
    mine = ccm_opt.simulate(_field_with(ConstantVelocity((-30.0, 0.0, 0.0))))
    builtin = ccm_opt.simulate(_field_with(ccm_opt.ConstantVelocity((-30.0, 0.0, 0.0))))
    # the law looks again at a user's model every REVISION_PERIOD (it cannot know that it
    # holds a constant velocity): the integration is split there, so the flight is the same
    # to the replay's own accuracy (switches to 1e-7 s, positions to 1e-9 of the distance
    # flown), not bit for bit, and has a sample at each look
    assert mine.status == builtin.status
    assert [(e.name, e.region_from, e.region_to) for e in mine.events] == [
        (e.name, e.region_from, e.region_to) for e in builtin.events
    ]
    np.testing.assert_allclose(
        [e.time for e in mine.events], [e.time for e in builtin.events], rtol=0, atol=1e-7
    )
    np.testing.assert_allclose(mine.position[-1], builtin.position[-1], rtol=1e-9, atol=1e-6)
    table = mine.obstacle_metrics()
    assert bool(table.loc[0, "moving"]) and bool(table.loc[0, "detected"])
    assert table.loc[0, "min_distance"] == pytest.approx(
        builtin.obstacle_metrics().loc[0, "min_distance"], abs=1e-6
    )
    where = np.asarray(mine.scenario.obstacles[0].position(mine.t))
    least = np.linalg.norm(mine.position - where, axis=1).min()
    assert table.loc[0, "min_distance"] <= least


def test_motion_seam_a_users_model_at_rest_in_a_field_is_static():
    mine = ccm_opt.simulate(_field_with(AtRest()))
    builtin = ccm_opt.simulate(_field_with(Static()))
    assert mine.events == builtin.events
    np.testing.assert_array_equal(mine.position, builtin.position)
    assert not bool(mine.obstacle_metrics().loc[0, "moving"])


def test_motion_seam_refuses_what_is_not_a_model():
    with pytest.raises(InvalidParameterError) as err:
        Obstacle((150.0, 150.0, 10.0), motion=object())
    assert err.value.parameter == "obstacle.motion"


# --------------------------------------------------------------------------- a law with a clock
@symbolic([("state", 7), ("parameters", 1)], [("acceleration", (3, 1))])
def ramp_command(x, p):
    """A turn rate that grows with time: ``omega = [0, 0, p t]``, t the state's last entry."""
    return ca.cross(ca.vertcat(0.0, 0.0, p[0] * x[6]), x[3:6])


@symbolic([("state", 7), ("parameters", 1)], ["clock"])
def clock_signal(x, q):
    """Time past the switch time q: crosses 0 upward at t = q."""
    return x[6] - q[0]


class ClockLaw(MinimalLaw):
    """Turns at a rate ``k t`` until ``t = T``, then flies straight: it reads the time."""

    clock = True
    command = ramp_command
    signals = clock_signal

    def __init__(self, scenario, k, t_switch) -> None:
        super().__init__(scenario)
        self.k, self.t_switch, self.times = k, t_switch, []

    def law(self):
        turning = not self.times
        return RegionLaw(
            region=int(self.region),
            turn_rate=(0.0, 0.0, 0.0),
            radius=math.inf,
            signal="clock" if turning else None,
            direction=1,
            ell=0.0,
            predicted_duration=math.inf,
            end_event="clock",
        )

    def command_parameters(self):
        return np.array([self.k if not self.times else 0.0])

    def signal_parameters(self, origin=None):
        return np.array([self.t_switch])

    def switch(self, time, state):
        self.times.append(time)
        event = ccm_opt.Event(time, "clock", int(self.region), int(self.region))
        return event, np.asarray(state, dtype=float)

    def flown(self, states, regions):
        return np.asarray(states)[:, 3:6], np.zeros((len(states), 3))


def test_a_law_with_a_clock_reads_the_time():
    from scipy.integrate import quad

    scenario = thesis.scenario(1)
    k, t_switch = 0.02, 3.7
    law = ClockLaw(scenario, k, t_switch)
    traj = ccm_opt.simulate(scenario, t_final=6.0, guidance=law)
    assert law.times == [pytest.approx(t_switch, abs=1e-9)]  # the switch is at the clock's time
    # the heading turned by k t^2 / 2 up to the switch, then stayed (closed form)
    psi0 = math.atan2(scenario.velocity[1], scenario.velocity[0])
    heading = np.arctan2(traj.velocity[:, 1], traj.velocity[:, 0]) - psi0
    expected = 0.5 * k * np.minimum(traj.t, t_switch) ** 2
    np.testing.assert_allclose(heading, expected, rtol=0, atol=1e-8)
    # the position at the end, by quadrature of the velocity
    north = quad(
        lambda t: V * math.cos(psi0 + 0.5 * k * min(t, t_switch) ** 2),
        0,
        6.0,
        points=[t_switch],
        epsabs=1e-12,
    )[0]
    east = quad(
        lambda t: V * math.sin(psi0 + 0.5 * k * min(t, t_switch) ** 2),
        0,
        6.0,
        points=[t_switch],
        epsabs=1e-12,
    )[0]
    np.testing.assert_allclose(
        traj.position[-1, :2] - scenario.start[:2], [north, east], atol=1e-6
    )


def test_guidance_seam_a_law_missing_a_member_of_the_contract_is_refused_by_name():
    """The Protocol is the whole contract: a law with the required members but not the
    optional ones (no :class:`GuidanceBase`) is refused before any work, not probed and
    defaulted; with the base's defaults the same law flies."""
    own = {k: v for k, v in MinimalLaw.__dict__.items() if not k.startswith("__")}
    bare = type("Bare", (), {**own, "__init__": MinimalLaw.__init__})
    scenario = thesis.scenario(1)
    with pytest.raises(InvalidParameterError, match=r"guidance=.*Guidance protocol"):
        ccm_opt.simulate(scenario, t_final=1.0, guidance=bare(scenario))
    based = type("Based", (bare, GuidanceBase), {})
    flown = ccm_opt.simulate(scenario, t_final=1.0, guidance=based(scenario))
    reference = ccm_opt.simulate(scenario, t_final=1.0, guidance=MinimalLaw(scenario))
    assert np.array_equal(flown.position, reference.position)
