"""The vehicle: its flight-envelope limits and its dynamics, the model guidance commands.

Guidance commands, the vehicle responds. A dynamics model is the seam between the two: it has
a state (position first, then whatever else it carries), takes a command of the size it
declares, and gives a CasADi right-hand side ``x_dot = f(x, u)`` that the simulator integrates
(``casadi.integrator``), with the guidance's command ``u`` written as an expression of the
state and the region's parameters.

Two models exist: :class:`PointMass`, the thesis's ideal 3-DOF point mass in NED (state
``[R, V]``, command the acceleration, Eqs. 3.1-3.3), which flies every commanded maneuver
exactly; and :class:`AnglePointMass`, the same point mass in the angle state of the thesis's
3D form (``[R, phi, mu, V]``, command the elevation and heading rates, Eqs. 5.4-5.5).

Adding a model
--------------
Write a frozen dataclass that subclasses :class:`DynamicsBase` and has the required members
of :class:`VehicleDynamics` (``name``, ``state_size``, ``command_size``, ``rhs``,
``initial_state``, ``velocity``), keeping the position in the first three states, and pass
it to a guidance law that commands its kind of input (``ReactiveGuidance(scenario,
dynamics=...)`` commands an acceleration). :class:`DynamicsBase` gives the optional members
their defaults (a model that flies its command exactly); override the ones that differ. The
tests fly a minimal such model through :func:`ccm_opt.sim.replay.simulate`.

A model whose response is fast against the flight (a lag of milliseconds) makes the replay's
ODE stiff. Such a model says so with a ``stiff`` attribute (True), and the replay integrates
it with BDF and Newton iteration instead of the point mass's Adams method
(:data:`~ccm_opt.sim.replay.DEFAULT_INTEGRATOR_OPTIONS`); the batch engine steps it by RODAS4,
a linearly implicit method (:mod:`~ccm_opt.sim.replay.lockstep`). The models of
:mod:`~ccm_opt.sim.dynamic_models` declare ``stiff`` from their ``fastest_time_constant`` and
:data:`STIFF_TIME_CONSTANT`; :class:`DynamicsBase` says False.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, Protocol, runtime_checkable

import casadi as ca
import numpy as np

from .._validation import check_hashable, implements, real_number
from ..errors import InvalidParameterError
from ..models.frames import flight_angles
from ..models.geometry import G0
from ..models.kinematics import angle_state_rhs, point_mass_rhs, velocity_ned

__all__ = [
    "STIFF_TIME_CONSTANT",
    "AnglePointMass",
    "DynamicsBase",
    "PointMass",
    "Vehicle",
    "VehicleDynamics",
]

STIFF_TIME_CONSTANT = 0.02
"""Fastest time constant [s] below which a dynamics model is stiff (its ``stiff`` attribute).

CVODES's Adams method with functional iteration converges only on steps ``h`` with ``h
|lambda|`` below about one (``lambda`` the Jacobian's largest eigenvalue, ``1 /
fastest_time_constant``), while the replay's accuracy (``reltol = 1e-10``) asks for steps of
some hundredths of a second on the thesis's flights (``r_sphere / V`` of one or two seconds).
Below about 0.02 s the lag, not the flight, sets Adams's step and BDF with Newton iteration
is the faster of the two (``python -m benchmarks --only dynamics`` prints both); above it
Adams is, and the replay of those models stays as it was."""


@runtime_checkable
class VehicleDynamics(Protocol):
    """How a vehicle responds to a command: a state and a CasADi right-hand side.

    Attributes
    ----------
    name : str
        Short name (used in cache keys and reports).
    state_size : int
        Length of the state; its first three entries are the NED position [m].
    command_size : int
        Length of the command ``u`` the guidance gives.

    stiff : bool
        Whether the replay integrates the model as a stiff ODE (module notes).
    lead : float
        The model's effective delay [s], what a law that anticipates the vehicle leads by
        (0 for a model that flies its command at once).
    lateral_acceleration_max : float
        The largest lateral acceleration the model can fly [m/s^2] (inf: no limit of its
        own beyond the vehicle's ``a_max``).
    horizontal_turns_only : bool
        Whether the model turns only in the horizontal plane (a bank-to-turn aircraft).

    Notes
    -----
    The last four members and :meth:`acceleration` have defaults in :class:`DynamicsBase`,
    which a model subclasses; the replay reads every member by name, never by probing.
    """

    name: str
    state_size: int
    command_size: int
    stiff: bool
    lead: float
    lateral_acceleration_max: float
    horizontal_turns_only: bool

    def rhs(self, state: ca.SX, command: ca.SX) -> ca.SX:
        """``x_dot = f(x, u)`` as a CasADi expression of the state and the command."""

    def initial_state(self, position, velocity) -> np.ndarray:
        """The state of steady flight at ``position`` with ``velocity`` (NED)."""

    def velocity(self, states) -> np.ndarray:
        """NED velocity of states given as columns, shape ``(3,)`` or ``(3, N)``."""

    def acceleration(self, states) -> np.ndarray | None:
        """The NED acceleration the model flies at states given as columns ``(3, N)``, or
        None for a model that flies the commanded acceleration exactly."""


class DynamicsBase:
    """The defaults of :class:`VehicleDynamics`'s optional members.

    A model that flies its command exactly, at once, in any plane, and is not stiff.

    Attributes
    ----------
    stiff : bool
        False: the replay integrates the model with Adams's method.
    lead : float
        0.0 [s]: nothing to anticipate.
    lateral_acceleration_max : float
        inf [m/s^2]: no limit of the model's own.
    horizontal_turns_only : bool
        False: turns in any plane.

    Examples
    --------
    >>> from ccm_opt.sim.vehicles import DynamicsBase, PointMass
    >>> isinstance(PointMass(), DynamicsBase), PointMass().acceleration(None) is None
    (True, True)
    """

    stiff: ClassVar[bool] = False
    lead: ClassVar[float] = 0.0
    lateral_acceleration_max: ClassVar[float] = math.inf
    horizontal_turns_only: ClassVar[bool] = False

    def acceleration(self, states) -> np.ndarray | None:
        """None: the model flies the commanded acceleration exactly (the replay measures
        the turn from the law's command)."""
        return None


@dataclass(frozen=True)
class PointMass(DynamicsBase):
    """The ideal 3-DOF point mass in NED (Eqs. 3.1-3.3): the acceleration is what is commanded.

    State ``[north, east, down, v_north, v_east, v_down]``; command the NED acceleration
    [m/s^2]. The right-hand side is :data:`~ccm_opt.models.kinematics.point_mass_rhs`.

    Attributes
    ----------
    name : str
        ``"point_mass"``.
    state_size : int
        6.
    command_size : int
        3 (the acceleration).
    fastest_time_constant : float
        inf: the acceleration is the command's, no response of its own.
    stiff : bool
        False: the replay integrates it with Adams's method.

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt.sim.vehicles import PointMass
    >>> x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 3)
    >>> f = ca.Function("f", [x, u], [PointMass().rhs(x, u)])
    >>> f([0, 0, 0, 30, 0, 0], [0, 18, 0]).full().ravel().tolist()
    [30.0, 0.0, 0.0, 0.0, 18.0, 0.0]
    """

    name: ClassVar[str] = "point_mass"
    state_size: ClassVar[int] = 6
    command_size: ClassVar[int] = 3
    fastest_time_constant: ClassVar[float] = math.inf
    stiff: ClassVar[bool] = False

    def rhs(self, state, command):
        """``[V, a]``: :data:`~ccm_opt.models.kinematics.point_mass_rhs`."""
        return point_mass_rhs.casadi(state[0:3], state[3:6], command)

    def initial_state(self, position, velocity) -> np.ndarray:
        """``[position, velocity]``."""
        return np.concatenate([np.asarray(position, float), np.asarray(velocity, float)])

    def velocity(self, states) -> np.ndarray:
        """The velocity states, ``states[3:6]``."""
        return np.asarray(states, dtype=float)[3:6]


@dataclass(frozen=True)
class AnglePointMass(DynamicsBase):
    """The point mass in the angle state of the thesis's 3D form (Eqs. 5.4-5.5).

    State ``[north, east, down, phi, mu, V]`` (elevation and heading [rad], speed [m/s]);
    command the rates ``[phi_dot, mu_dot]`` [rad/s]. The position moves with the velocity
    ``C(B, NED) [V 0 0]`` of Eq. 5.5 (:data:`~ccm_opt.models.kinematics.velocity_ned`); the
    speed is constant.

    Attributes
    ----------
    name : str
        ``"angle_point_mass"``.
    state_size : int
        6.
    command_size : int
        2 (the elevation and heading rates).
    fastest_time_constant : float
        inf: the rates are the command's.
    stiff : bool
        False.

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt.sim.vehicles import AnglePointMass
    >>> x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 2)
    >>> f = ca.Function("f", [x, u], [AnglePointMass().rhs(x, u)])
    >>> (f([0, 0, 0, 0, 0, 30], [0.4, 0]).full().ravel() + 0.0).tolist()
    [30.0, 0.0, 0.0, 0.4, 0.0, 0.0]
    """

    name: ClassVar[str] = "angle_point_mass"
    state_size: ClassVar[int] = 6
    command_size: ClassVar[int] = 2
    fastest_time_constant: ClassVar[float] = math.inf
    stiff: ClassVar[bool] = False

    def rhs(self, state, command):
        """:data:`~ccm_opt.models.kinematics.angle_state_rhs` (Eqs. 5.4-5.5)."""
        return angle_state_rhs.casadi(state, command)

    def initial_state(self, position, velocity) -> np.ndarray:
        """``[position, elevation, heading, speed]`` of the velocity (Eqs. 3.4-3.5)."""
        heading, elevation = flight_angles(velocity)
        speed = float(np.linalg.norm(velocity))
        return np.r_[np.asarray(position, float), elevation, heading, speed]

    def velocity(self, states) -> np.ndarray:
        """``C(B, NED) [V 0 0]`` of each state (Eq. 5.5)."""
        x = np.asarray(states, dtype=float)
        return np.moveaxis(np.asarray(velocity_ned(x[5], x[4], x[3])), -1, 0)


@dataclass(frozen=True)
class Vehicle:
    """Flight-envelope limits of the vehicle (Sec. 6.4: Eqs. 6.9-6.13).

    Parameters
    ----------
    a_max : float, default inf
        Lateral-acceleration limit [m/s^2]. A maneuver that needs more still flies; the
        :class:`~ccm_opt.sim.trajectory.Trajectory` flags it.
    speed_min, speed_max : float, default 0 and inf
        Speed limits [m/s] (stall and maximum speed; 20 and 200 m/s in the thesis's joint
        study). A scenario whose speed is outside them cannot be flown.
    dynamics : VehicleDynamics, default PointMass()
        How the vehicle responds to the guidance's command (the module notes say how to add
        a model). The thesis's 3D form flies its own :class:`AnglePointMass`.

    Raises
    ------
    InvalidParameterError
        For a non-positive ``a_max``, negative or NaN limits, or ``speed_min > speed_max``.

    Examples
    --------
    >>> from ccm_opt.sim.vehicles import Vehicle
    >>> round(Vehicle(a_max=5 * 9.80665).a_max_g, 6)
    5.0
    """

    a_max: float = math.inf
    speed_min: float = 0.0
    speed_max: float = math.inf
    dynamics: VehicleDynamics = field(default_factory=PointMass)

    def __post_init__(self) -> None:
        a_max = real_number("a_max", self.a_max, positive=True, allow_inf=True)
        lo = real_number("speed_min", self.speed_min, nonneg=True)
        hi = real_number("speed_max", self.speed_max, positive=True, allow_inf=True)
        if lo > hi:
            raise InvalidParameterError("speed_min", lo, f"exceeds speed_max={hi}")
        if not implements(self.dynamics, VehicleDynamics):
            raise InvalidParameterError(
                "dynamics", self.dynamics, "must be a vehicle dynamics model (VehicleDynamics)"
            )
        check_hashable("dynamics", self.dynamics)  # the simulator caches its integrators by model
        object.__setattr__(self, "a_max", a_max)
        object.__setattr__(self, "speed_min", lo)
        object.__setattr__(self, "speed_max", hi)

    @property
    def a_max_g(self) -> float:
        """The acceleration limit in g."""
        return self.a_max / G0
