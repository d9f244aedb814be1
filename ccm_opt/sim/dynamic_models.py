"""Vehicles that do not fly the commanded acceleration exactly: lags, a jerk limit, bank-to-turn.

The ideal :class:`~ccm_opt.sim.vehicles.PointMass` turns the moment the guidance commands a
turn. A real vehicle answers through its autopilot and airframe. The models here take the same
command as the point mass (a NED acceleration, ``command_size`` 3, the ``omega x v`` of
:data:`~ccm_opt.sim.guidance.planar.turn_command`) and fly only its *lateral* part, the part
perpendicular to the velocity, through a response of their own. The speed stays constant, as
it does in the thesis's maneuvers (Eqs. 3.6, 4.7).

================  ==========================  ============================================
model             state                       response of the lateral acceleration
================  ==========================  ============================================
FirstOrderLag     ``[p, v, a]`` (9)           first-order lag, time constant ``tau``
SecondOrderLag    ``[p, v, a, b]`` (12)       second order, ``natural_frequency``, ``damping``
                                              (``b = a_dot / natural_frequency``)
JerkLimited       ``[p, v, a]`` (9)           first-order lag, its rate clipped at
                                              ``jerk_max``
CoordinatedTurn   ``[p, v, phi]`` (7)         bank angle ``phi``: roll lag, roll-rate and
                                              load-factor limits; ``g tan(phi)``
================  ==========================  ============================================

The flight frame
----------------
The lagged acceleration ``a`` of the first three models is a NED vector that the autopilot
holds in the vehicle's frame: it turns with the velocity. The velocity turns at the rate
``w = v x v_dot / |v|**2`` (the smallest rotation that carries the velocity along), so the
state's derivative is the response plus that rotation of the state,
``a_dot = f(a_c_lat, a) + w x a``. In the frame carried with the velocity the components then
obey exactly the scalar response (the rotation terms cancel: ``(w x a) . e + a . (w x e) = 0``
for each carried axis ``e``), which is what a step test measures and what the closed forms in
each model's Notes describe; ``a`` stays perpendicular to the velocity when it starts so. A
lag written in fixed NED components instead would let the velocity turn away from the held
acceleration and lose part of it to the projection, by ``O((|w| tau)**2)``.

Every model keeps the speed exactly: ``v_dot`` is the part of the flown acceleration
perpendicular to ``v``, ``v_dot = a - (a . v) v / |v|**2``, so ``d|v|**2/dt = 0`` along the
flow, whatever the integrator's steps.

Stiffness
---------
A fast response makes the replay's ODE stiff: its Jacobian has an eigenvalue of size
``1 / fastest_time_constant`` while the flight changes on the scale of seconds. CVODES's
Adams method with functional iteration, the point mass's, converges only on steps ``h`` with
``h |lambda|`` below about one, so it crawls at ``h ~ tau`` (``FirstOrderLag(1e-4)``: seconds
per replay) and for ``tau <= 1e-5`` runs out of steps (``CV_TOO_MUCH_WORK``). Each model
therefore declares its :attr:`fastest_time_constant` and whether it is :attr:`stiff` (that
constant below :data:`~ccm_opt.sim.vehicles.STIFF_TIME_CONSTANT`); the replay integrates a
stiff model with BDF and Newton iteration (:data:`~ccm_opt.sim.replay.DEFAULT_INTEGRATOR_OPTIONS`),
whose steps follow the flight, not the lag.

Each model is a frozen dataclass of floats (hashable: the replay caches its integrators by the
model) with the attributes and methods of :class:`~ccm_opt.sim.vehicles.VehicleDynamics`, and
:meth:`acceleration`, the acceleration the vehicle actually flies at a state, which the replay
reads to report the turn that was flown rather than the one commanded.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from .._casadi import SymbolicFunction
from .._validation import real_number, vector3
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..models.kinematics import turn_rate_vector
from .vehicles import STIFF_TIME_CONSTANT, DynamicsBase

__all__ = ["CoordinatedTurn", "FirstOrderLag", "GravityPointMass", "JerkLimited", "SecondOrderLag"]


def _perpendicular(u, v):
    """The part of ``u`` perpendicular to ``v``: ``u - (u . v) v / |v|**2``."""
    return u - (ca.dot(u, v) / ca.dot(v, v)) * v


def _frame_rate(v, v_dot):
    """The rotation rate of the velocity's direction, ``v x v_dot / |v|**2`` [rad/s]."""
    return turn_rate_vector.casadi(v, v_dot, ca.dot(v, v))


def _steady(position, velocity, size: int) -> np.ndarray:
    """The state of steady flight: position, velocity (not zero), every other state zero."""
    pos = vector3("position", position)
    vel = vector3("velocity", velocity)
    if not np.linalg.norm(vel) > 0:
        raise InvalidParameterError("velocity", velocity, "must not be zero")
    return np.concatenate([pos, vel, np.zeros(size - 6)])


@functools.lru_cache(maxsize=64)
def _acceleration_function(model) -> SymbolicFunction:
    """The function of a model's flown acceleration, built once per model (evaluated over
    many states at once without converting them to CasADi matrices)."""
    return SymbolicFunction(
        f"{model.name}_acceleration",
        [("x", model.state_size)],
        [("a", (3, 1))],
        lambda x: [model._flown(x)],
    )


class _LateralResponse(DynamicsBase):
    """What the four models share: the position and velocity states, the checks, the
    flown acceleration evaluated from its one CasADi expression."""

    name: ClassVar[str]
    state_size: ClassVar[int]
    command_size: ClassVar[int] = 3

    def _start(self, position, velocity) -> np.ndarray:
        return _steady(position, velocity, self.state_size)

    @property
    def stiff(self) -> bool:
        """Whether the replay integrates this model as stiff (BDF with Newton iteration):
        ``fastest_time_constant < STIFF_TIME_CONSTANT`` (module notes)."""
        return self.fastest_time_constant < STIFF_TIME_CONSTANT

    def initial_state(self, position, velocity) -> np.ndarray:
        """Steady flight: the position and velocity, every other state zero.

        Parameters
        ----------
        position, velocity : array_like (3,)
            NED position [m] and velocity [m/s] (not zero).

        Returns
        -------
        ndarray (state_size,)
        """
        return self._start(position, velocity)

    def _flown(self, x):
        """The flown acceleration of a state (CasADi): the lagged one, off the velocity."""
        return _perpendicular(x[6:9], x[3:6])

    def velocity(self, states) -> np.ndarray:
        """The NED velocity of states given as columns: ``states[3:6]``.

        Parameters
        ----------
        states : array_like, shape (state_size,) or (state_size, N)
            States as columns.

        Returns
        -------
        ndarray, shape (3,) or (3, N)
            Velocity [m/s].
        """
        return np.asarray(states, dtype=float)[3:6]

    def acceleration(self, states) -> np.ndarray:
        """The NED acceleration the vehicle flies at states given as columns.

        Parameters
        ----------
        states : array_like, shape (state_size,) or (state_size, N)
            States as columns.

        Returns
        -------
        ndarray, shape (3,) or (3, N)
            ``v_dot`` [m/s^2]: the flown lateral acceleration (the model's Notes), independent
            of the command.

        Raises
        ------
        InvalidParameterError
            For states whose first axis is not ``state_size`` long.
        """
        x = np.asarray(states, dtype=float)
        if x.ndim not in (1, 2) or x.shape[0] != self.state_size:
            raise InvalidParameterError(
                "states", x.shape, f"must be {self.state_size} states as columns"
            )
        cols = x.reshape(self.state_size, -1)
        n = cols.shape[1]
        if n == 0:
            return np.zeros((3, 0))
        flat = np.ascontiguousarray(cols.T).ravel()
        out = _acceleration_function(self).evaluate(flat, n=n)[0].reshape(n, 3).T + 0.0
        return out[:, 0] if x.ndim == 1 else out


@dataclass(frozen=True)
class FirstOrderLag(_LateralResponse):
    """A vehicle whose lateral acceleration follows the command through a first-order lag.

    State ``[p (3), v (3), a (3)]``: NED position, velocity and the lateral acceleration the
    vehicle flies; command the NED acceleration. With ``a_c_lat`` the command's part
    perpendicular to ``v`` and ``w = v x v_dot / |v|**2`` the velocity's turn rate
    (module notes)::

        p_dot = v
        v_dot = a - (a . v) v / |v|**2
        a_dot = (a_c_lat - a) / tau + w x a

    Parameters
    ----------
    tau : float
        Time constant [s], positive and finite.

    Attributes
    ----------
    name : str
        ``"first_order_lag"``.
    state_size : int
        9.
    command_size : int
        3 (the acceleration).

    Raises
    ------
    InvalidParameterError
        For a ``tau`` that is not a positive, finite number.

    Notes
    -----
    Step response: from steady flight (``a = 0``) under a commanded lateral acceleration of
    constant magnitude ``a_c`` in the flight frame (the ``omega x v`` of a fixed turn-rate
    vector ``omega`` normal to ``v``), the flown lateral acceleration is along the command
    with magnitude

    .. math:: a(t) = a_c \\left(1 - e^{-t/\\tau}\\right).

    A small lag is a delay: ``H(s) = 1 / (1 + tau s) = exp(-tau s) + O(tau**2 s**2)``, so to
    first order in ``tau`` the vehicle flies the command ``tau`` seconds late; a replay's
    positions differ from the ideal point mass's (Eqs. 3.1-3.3) by ``O(tau)``.

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt.sim.dynamic_models import FirstOrderLag
    >>> lag = FirstOrderLag(0.5)
    >>> x0 = lag.initial_state([0, 0, 0], [30, 0, 0])
    >>> x, u = ca.SX.sym("x", 9), ca.SX.sym("u", 3)
    >>> f = ca.Function("f", [x, u], [lag.rhs(x, u)])
    >>> (f(x0, [7, 18, 0]).full().ravel() + 0.0).tolist()  # the 7 along v is not flown
    [30.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 36.0, 0.0]
    """

    tau: float

    name: ClassVar[str] = "first_order_lag"
    state_size: ClassVar[int] = 9

    def __post_init__(self) -> None:
        object.__setattr__(self, "tau", real_number("tau", self.tau, positive=True))

    @property
    def lead(self) -> float:
        """The effective delay [s]: ``tau`` (``1 / (1 + tau s) = exp(-tau s) + O(tau**2)``),
        what a law that anticipates the vehicle leads by."""
        return self.tau

    @property
    def fastest_time_constant(self) -> float:
        """``tau`` [s]: the lag's one eigenvalue is ``-1 / tau``."""
        return self.tau

    def rhs(self, state, command):
        """``[v, a_perp, (a_c_lat - a) / tau + w x a]`` as a CasADi expression.

        Parameters
        ----------
        state : casadi.SX (9,)
            ``[p, v, a]``.
        command : casadi.SX (3,)
            Commanded NED acceleration [m/s^2].

        Returns
        -------
        casadi.SX (9,)
            The state's rate.
        """
        v, a = state[3:6], state[6:9]
        v_dot = _perpendicular(a, v)
        a_dot = (_perpendicular(command, v) - a) / self.tau + ca.cross(_frame_rate(v, v_dot), a)
        return ca.vertcat(v, v_dot, a_dot)


@dataclass(frozen=True)
class SecondOrderLag(_LateralResponse):
    """A vehicle whose lateral acceleration follows the command as a second-order system.

    State ``[p (3), v (3), a (3), b (3)]``, ``b`` the rate of ``a`` in the flight frame divided
    by ``wn`` (an acceleration [m/s^2]); command the NED acceleration. With ``a_c_lat``, ``w``
    as in :class:`FirstOrderLag`, ``wn`` the natural frequency and ``zeta`` the damping::

        p_dot = v
        v_dot = a - (a . v) v / |v|**2
        a_dot = wn b + w x a
        b_dot = wn (a_c_lat - a) - 2 zeta wn b + w x b

    so that in the flight frame ``a_ddot = wn**2 (a_c_lat - a) - 2 zeta wn a_dot``.

    Parameters
    ----------
    natural_frequency : float
        ``wn`` [rad/s], positive and finite.
    damping : float
        ``zeta``, positive and finite (1 critically damped).

    Attributes
    ----------
    name : str
        ``"second_order_lag"``.
    state_size : int
        12.
    command_size : int
        3 (the acceleration).

    Raises
    ------
    InvalidParameterError
        For a ``natural_frequency`` or ``damping`` that is not a positive, finite number.

    Notes
    -----
    Step response from steady flight to a commanded lateral acceleration ``a_c`` (constant in
    the flight frame), with ``a(0) = a_dot(0) = 0``:

    - underdamped, ``zeta < 1``, ``wd = wn sqrt(1 - zeta**2)``:
      ``a(t) = a_c [1 - exp(-zeta wn t) (cos(wd t) + zeta / sqrt(1 - zeta**2) sin(wd t))]``;
    - critically damped, ``zeta = 1``: ``a(t) = a_c [1 - exp(-wn t) (1 + wn t)]``;
    - overdamped, ``zeta > 1``, ``s1,2 = -wn (zeta -+ sqrt(zeta**2 - 1))``:
      ``a(t) = a_c [1 + (s2 exp(s1 t) - s1 exp(s2 t)) / (s1 - s2)]``.

    For slow commands it is a delay: ``H(s) = wn**2 / (s**2 + 2 zeta wn s + wn**2)
    = exp(-(2 zeta / wn) s) + O(s**2 / wn**2)``, a lag of ``2 zeta / wn`` seconds.

    Why ``b = a_dot / wn`` and not ``a_dot``: once the transient has died, ``b`` follows
    ``(a_c_lat - a) / (2 zeta)`` and is of the size of the accelerations, whatever ``wn``. A
    state ``a_dot`` would follow ``wn (a_c_lat - a) / (2 zeta)``, which multiplies the rounding
    of ``a`` (1e-15 of it) by ``wn``: beyond the replay's absolute tolerance 1e-10 for ``wn``
    above about 1e5 rad/s, where no step passes CVODES's error test (``CV_TOO_MUCH_WORK`` at
    ``wn = 1e6``).

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt.sim.dynamic_models import SecondOrderLag
    >>> lag = SecondOrderLag(natural_frequency=4.0, damping=0.7)
    >>> x0 = lag.initial_state([0, 0, 0], [30, 0, 0])
    >>> x, u = ca.SX.sym("x", 12), ca.SX.sym("u", 3)
    >>> f = ca.Function("f", [x, u], [lag.rhs(x, u)])
    >>> (f(x0, [0, 18, 0]).full().ravel()[9:] + 0.0).tolist()  # b_dot = wn * 18
    [0.0, 72.0, 0.0]
    """

    natural_frequency: float
    damping: float

    name: ClassVar[str] = "second_order_lag"
    state_size: ClassVar[int] = 12

    def __post_init__(self) -> None:
        wn = real_number("natural_frequency", self.natural_frequency, positive=True)
        zeta = real_number("damping", self.damping, positive=True)
        object.__setattr__(self, "natural_frequency", wn)
        object.__setattr__(self, "damping", zeta)

    @property
    def lead(self) -> float:
        """The effective delay [s]: ``2 damping / natural_frequency``, the first-order term
        of ``wn**2 / (s**2 + 2 zeta wn s + wn**2) = exp(-2 zeta s / wn) + O(s**2)``."""
        return 2.0 * self.damping / self.natural_frequency

    @property
    def fastest_time_constant(self) -> float:
        """``1 / max |s|`` [s] over the roots of ``s**2 + 2 zeta wn s + wn**2``: ``1 / wn``
        when ``zeta <= 1`` (complex or double roots of modulus ``wn``), else
        ``1 / (wn (zeta + sqrt(zeta**2 - 1)))``, the faster real root."""
        zeta = self.damping
        fastest = 1.0 if zeta <= 1.0 else zeta + math.sqrt(zeta * zeta - 1.0)
        return 1.0 / (self.natural_frequency * fastest)

    def rhs(self, state, command):
        """The second-order response of the class notes, as a CasADi expression.

        Parameters
        ----------
        state : casadi.SX (12,)
            ``[p, v, a, b]``.
        command : casadi.SX (3,)
            Commanded NED acceleration [m/s^2].

        Returns
        -------
        casadi.SX (12,)
            The state's rate.
        """
        v, a, b = state[3:6], state[6:9], state[9:12]
        wn, zeta = self.natural_frequency, self.damping
        v_dot = _perpendicular(a, v)
        w = _frame_rate(v, v_dot)
        b_dot = wn * (_perpendicular(command, v) - a) - 2 * zeta * wn * b + ca.cross(w, b)
        return ca.vertcat(v, v_dot, wn * b + ca.cross(w, a), b_dot)


@dataclass(frozen=True)
class JerkLimited(_LateralResponse):
    """A first-order lag of the lateral acceleration whose rate is limited in norm.

    State ``[p (3), v (3), a (3)]``; command the NED acceleration. The lag's rate
    ``r = (a_c_lat - a) / tau`` is clipped in norm to ``jerk_max``, as a vector (its direction
    kept)::

        p_dot = v
        v_dot = a - (a . v) v / |v|**2
        a_dot = r / max(1, |r| / jerk_max) + w x a

    with ``w`` the velocity's turn rate (module notes). The clip is written
    ``r jerk_max / sqrt(max(|r|**2, jerk_max**2))``: continuous, with a derivative defined
    everywhere (also at ``r = 0``, the steady state), so a stiff integrator's Newton steps
    stay finite; its derivative jumps where ``|r| = jerk_max``, which CVODES steps over.

    Parameters
    ----------
    jerk_max : float
        Largest rate of the lateral acceleration in the flight frame [m/s^3], positive and
        finite.
    tau : float
        Time constant of the lag below the limit [s], positive and finite.

    Attributes
    ----------
    name : str
        ``"jerk_limited"``.
    state_size : int
        9.
    command_size : int
        3 (the acceleration).
    smooth : bool
        False: the response is clipped, so it has no derivatives where a limit binds; the
        optimal trajectory (:func:`~ccm_opt.optimal_avoidance`) is not computed for it.

    Raises
    ------
    InvalidParameterError
        For a ``jerk_max`` or ``tau`` that is not a positive, finite number.

    Notes
    -----
    The limit acts on the rate seen in the flight frame (what the autopilot changes), not on
    the NED derivative of ``a``, which also carries its turn with the velocity.

    Step response from steady flight to ``a_c`` (constant in the flight frame): a ramp at
    ``jerk_max`` until the gap to the command is ``jerk_max tau``, then the exponential of
    the lag,

    .. math::

        a(t) = j_{max} t, \\quad t \\le t_1 = (a_c - j_{max}\\tau) / j_{max}; \\qquad
        a(t) = a_c - j_{max}\\tau\\, e^{-(t - t_1)/\\tau}, \\quad t > t_1,

    and the plain lag of :class:`FirstOrderLag` when ``a_c <= jerk_max tau``. Small changes
    of the command are the first-order lag, a delay ``tau`` to first order in ``tau``.

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt.sim.dynamic_models import JerkLimited
    >>> lag = JerkLimited(jerk_max=30.0, tau=0.2)
    >>> x0 = lag.initial_state([0, 0, 0], [30, 0, 0])
    >>> x, u = ca.SX.sym("x", 9), ca.SX.sym("u", 3)
    >>> f = ca.Function("f", [x, u], [lag.rhs(x, u)])
    >>> (f(x0, [0, 18, 0]).full().ravel()[6:] + 0.0).tolist()  # 18 / 0.2 clipped to 30
    [0.0, 30.0, 0.0]
    """

    jerk_max: float
    tau: float

    name: ClassVar[str] = "jerk_limited"
    smooth: ClassVar[bool] = False  # its response is clipped: not differentiable
    state_size: ClassVar[int] = 9

    def __post_init__(self) -> None:
        jerk = real_number("jerk_max", self.jerk_max, positive=True)
        tau = real_number("tau", self.tau, positive=True)
        object.__setattr__(self, "jerk_max", jerk)
        object.__setattr__(self, "tau", tau)

    @property
    def lead(self) -> float:
        """The effective delay [s] while the jerk limit is idle: ``tau`` (a ramp at the limit
        delays a step of ``delta a`` by about ``delta a / (2 jerk_max)`` more)."""
        return self.tau

    @property
    def fastest_time_constant(self) -> float:
        """``tau`` [s]: below the limit the response is the lag's, eigenvalue ``-1 / tau``; at
        the limit the rate is ``jerk_max`` along ``r``, whose derivative is smaller."""
        return self.tau

    def rhs(self, state, command):
        """The clipped lag of the class notes, as a CasADi expression.

        Parameters
        ----------
        state : casadi.SX (9,)
            ``[p, v, a]``.
        command : casadi.SX (3,)
            Commanded NED acceleration [m/s^2].

        Returns
        -------
        casadi.SX (9,)
            The state's rate.
        """
        v, a = state[3:6], state[6:9]
        jerk = self.jerk_max
        v_dot = _perpendicular(a, v)
        r = (_perpendicular(command, v) - a) / self.tau
        clipped = r * (jerk / ca.sqrt(ca.fmax(ca.dot(r, r), jerk**2)))
        return ca.vertcat(v, v_dot, clipped + ca.cross(_frame_rate(v, v_dot), a))


@dataclass(frozen=True)
class CoordinatedTurn(_LateralResponse):
    """A fixed-wing vehicle that turns by banking: a coordinated turn in the horizontal plane.

    State ``[p (3), v (3), phi]``, ``phi`` the bank angle [rad] (positive to the right);
    command the NED acceleration. Its part along the horizontal right of the velocity,
    ``right = down x v / |down x v|`` with ``down = (0, 0, 1)``, sets the commanded bank; the
    vehicle rolls towards it through a lag, at a limited rate, and turns at the lateral
    acceleration its lift gives in level flight::

        phi_c = clip(atan2(a_c . right, g), -phi_max, phi_max),  phi_max = acos(1 / n_max)
        phi_dot = clip((phi_c - phi) / T, -p_max, p_max)
        p_dot = v
        v_dot = g tan(phi) right

    (``n_max`` the load-factor limit, ``T`` the roll time constant, ``p_max`` the roll-rate
    limit). The command's vertical part and its part along ``v`` are not flown: the turn is
    horizontal, the speed and the vertical velocity constant.

    Parameters
    ----------
    roll_rate_max : float
        ``p_max`` [rad/s], positive (inf: no roll-rate limit).
    load_factor_max : float, default inf
        ``n_max``, at least 1 (inf: banks up to, not including, 90 deg). The steady lateral
        acceleration is at most ``g sqrt(n_max**2 - 1)``.
    roll_time_constant : float, default 0.2
        ``T`` [s], positive and finite.
    g : float, default G0
        Gravity [m/s^2], positive and finite.

    Attributes
    ----------
    name : str
        ``"coordinated_turn"``.
    state_size : int
        7.
    command_size : int
        3 (the acceleration).
    smooth : bool
        False: the response is clipped, so it has no derivatives where a limit binds; the
        optimal trajectory (:func:`~ccm_opt.optimal_avoidance`) is not computed for it.

    Raises
    ------
    InvalidParameterError
        For a non-positive or NaN ``roll_rate_max``, ``roll_time_constant`` or ``g``, a
        ``load_factor_max`` below 1, or a value that is not a real number.

    Notes
    -----
    The load factor of a level coordinated turn is ``n = 1 / cos(phi)`` and its lateral
    acceleration ``g tan(phi)``, so ``n <= n_max`` is ``|phi| <= acos(1 / n_max)``.

    Step response from level flight (``phi = 0``) to a constant commanded lateral acceleration
    ``a_c`` along ``right`` (the ``omega x v`` of a turn-rate vector about down): with
    ``phi_c = min(atan(a_c / g), phi_max)``, the bank ramps at the roll-rate limit while the
    lag asks for more, then closes exponentially,

    .. math::

        \\phi(t) = p_{max} t, \\quad t \\le t_1 = (\\phi_c - p_{max} T) / p_{max}; \\qquad
        \\phi(t) = \\phi_c - p_{max} T\\, e^{-(t - t_1)/T}, \\quad t > t_1

    (``phi(t) = phi_c (1 - exp(-t / T))`` when ``phi_c <= p_max T``), and the flown lateral
    acceleration is ``g tan(phi(t))``. For small banks ``g tan(phi) ~ g phi`` follows the
    command through the first-order lag ``T``: a delay of ``T`` to first order.

    Two limits the thesis's point mass does not have:

    - *The load factor limits lift, not the lateral acceleration.* With ``load_factor_max =
      n`` the steepest bank gives ``g tan(phi_max) = g sqrt(n**2 - 1)``
      (:attr:`lateral_acceleration_max`): ``n = 5`` turns at ``g sqrt(24) = 4.90 g``, not 5 g.
      The radius the tables size for ``a_max = 5 g`` asks for 5 g at its bound, so this
      vehicle saturates its bank, flies a wider arc than planned and cuts into the sphere.
      The vehicle that flies a lateral ``a_max`` has ``load_factor_max = sqrt(1 + (a_max /
      g)**2)`` (5.10 for 5 g).
    - *The turn is horizontal.* Only the command's part along the horizontal right of the
      velocity is flown, so an avoidance in the vertical plane (Table 2) is not flown at all:
      the vehicle holds its straight line into the obstacle, and the replay's status says
      what that does to the flight (``Sphere_Violated`` or ``Collision``).

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt.sim.dynamic_models import CoordinatedTurn
    >>> turn = CoordinatedTurn(roll_rate_max=1.0)
    >>> x0 = turn.initial_state([0, 0, 0], [30, 0, 0])
    >>> x, u = ca.SX.sym("x", 7), ca.SX.sym("u", 3)
    >>> f = ca.Function("f", [x, u], [turn.rhs(x, u)])
    >>> round(float(f(x0, [0, 9.80665, 0])[6]), 6)  # (pi/4) / 0.2, clipped at 1 rad/s
    1.0
    >>> x1 = x0.copy()
    >>> x1[6] = 0.5
    >>> [round(float(a), 6) + 0.0 for a in turn.acceleration(x1)]  # g tan(0.5), to the east
    [0.0, 5.357397, 0.0]
    """

    roll_rate_max: float
    load_factor_max: float = math.inf
    roll_time_constant: float = 0.2
    g: float = G0

    name: ClassVar[str] = "coordinated_turn"
    smooth: ClassVar[bool] = False  # its response is clipped: not differentiable
    state_size: ClassVar[int] = 7

    def __post_init__(self) -> None:
        p_max = real_number("roll_rate_max", self.roll_rate_max, positive=True, allow_inf=True)
        n_max = real_number("load_factor_max", self.load_factor_max, allow_inf=True)
        if not n_max >= 1:
            raise InvalidParameterError("load_factor_max", self.load_factor_max, "must be >= 1")
        tc = real_number("roll_time_constant", self.roll_time_constant, positive=True)
        g = real_number("g", self.g, positive=True)
        object.__setattr__(self, "roll_rate_max", p_max)
        object.__setattr__(self, "load_factor_max", n_max)
        object.__setattr__(self, "roll_time_constant", tc)
        object.__setattr__(self, "g", g)

    @property
    def lead(self) -> float:
        """The effective delay [s] while the roll-rate limit is idle: the roll time constant
        (a roll at the limit delays a change of bank ``delta phi`` by about
        ``delta phi / (2 roll_rate_max)`` more)."""
        return self.roll_time_constant

    @property
    def fastest_time_constant(self) -> float:
        """The roll time constant [s]: the roll lag's eigenvalue is ``-1 / T`` (the turn, ``g
        tan(phi) / V``, is slow)."""
        return self.roll_time_constant

    @property
    def bank_max(self) -> float:
        """The largest bank angle, ``acos(1 / load_factor_max)`` [rad] (pi/2 for inf)."""
        return math.acos(1.0 / self.load_factor_max)

    horizontal_turns_only = True  # not a field: the model's kind, read by the laws' review

    @property
    def lateral_acceleration_max(self) -> float:
        """The largest steady lateral acceleration, ``g tan(bank_max) = g sqrt(n_max**2 - 1)``
        [m/s^2] (inf for an unlimited load factor): 4.90 g for ``load_factor_max = 5``."""
        n = self.load_factor_max
        return math.inf if math.isinf(n) else self.g * math.sqrt(n * n - 1.0)

    def rhs(self, state, command):
        """The bank-to-turn dynamics of the class notes, as a CasADi expression.

        Parameters
        ----------
        state : casadi.SX (7,)
            ``[p, v, phi]``.
        command : casadi.SX (3,)
            Commanded NED acceleration [m/s^2].

        Returns
        -------
        casadi.SX (7,)
            The state's rate.
        """
        v, phi = state[3:6], state[6]
        right = _right(v)
        lim = self.bank_max
        phi_c = ca.fmin(ca.fmax(ca.atan2(ca.dot(command, right), self.g), -lim), lim)
        rate = (phi_c - phi) / self.roll_time_constant
        rate = ca.fmin(ca.fmax(rate, -self.roll_rate_max), self.roll_rate_max)
        return ca.vertcat(v, self.g * ca.tan(phi) * right, rate)

    def initial_state(self, position, velocity) -> np.ndarray:
        """Level, wings-level flight: ``[position, velocity, 0]``.

        Parameters
        ----------
        position, velocity : array_like (3,)
            NED position [m] and velocity [m/s] (with a horizontal part: the turn is about
            down).

        Returns
        -------
        ndarray (7,)

        Raises
        ------
        InvalidParameterError
            For a velocity without a horizontal part.
        """
        x = self._start(position, velocity)
        if not math.hypot(x[3], x[4]) > 0:
            raise InvalidParameterError(
                "velocity", velocity, "must have a horizontal part (a turn about down)"
            )
        return x

    def _flown(self, x):
        return self.g * ca.tan(x[6]) * _right(x[3:6])


def _right(v):
    """The horizontal right of the velocity, ``down x v / |down x v|`` (NED)."""
    return ca.vertcat(-v[1], v[0], 0) / ca.sqrt(v[0] ** 2 + v[1] ** 2)


@dataclass(frozen=True)
class GravityPointMass(DynamicsBase):
    """The point mass with gravity and speed dynamics: a climb trades speed for height.

    State ``[p (3), v (3)]``, as the ideal point mass; command the NED acceleration, of which
    the part perpendicular to the velocity is flown (the autopilot holds the load factor that
    cancels gravity's normal component, as in level flight). Along the velocity the vehicle
    feels gravity's component and the thrust minus the drag:

    ``dV/dt = -g sin(gamma) + c (V_trim**2 - V**2)``

    with ``sin(gamma) = -v_down / V`` (the flight-path angle, climbing positive), a constant
    thrust that balances the drag ``c V**2`` at ``V_trim`` in level flight, and ``c`` the drag
    per unit mass and squared speed [1/m]. With ``c = 0`` the thrust balances the drag at any
    speed and the vehicle keeps its total energy: ``V**2 / 2 + g h`` is constant (``h =
    -down``), so a climb of ``dh`` costs ``g dh`` of kinetic energy.

    Parameters
    ----------
    trim_speed : float
        ``V_trim`` [m/s], > 0: the speed of steady level flight.
    drag_coefficient : float, default 0
        ``c`` [1/m], >= 0.
    g : float, default :data:`~ccm_opt.models.geometry.G0`
        Gravity [m/s^2], > 0.

    Raises
    ------
    InvalidParameterError
        Naming the parameter, for a value out of its range.

    Notes
    -----
    In a steady climb at ``gamma`` the speed settles at ``sqrt(V_trim**2 - g sin(gamma) /
    c)`` (when positive); the thesis's maneuvers are flown at the speed they start with, so in
    the vertical plane the lateral command ``omega x v`` of the law turns the vehicle on a
    radius that shrinks as it slows (``|v| / |omega|``). The replay measures the potential
    and kinetic energy this trades (``TrajectoryMetrics.potential_energy_peak`` and
    ``kinetic_energy_lost``).

    *Gravity's normal component is cancelled for free.* The flown normal acceleration is the
    command's, ``perp(a_c)``; the lift that also holds ``g cos(gamma)`` up against gravity is
    not counted. The load the vehicle pulls is ``|perp(a_c) - perp(g)|``, ``g`` pointing down:
    a "5 g" pull-up from level flight is 6 g of lift and a 5 g push-over 4 g, while the
    replay's ``a_lat_peak`` and its ``A_Max_Exceeded`` check see 5 g; the energy metrics
    (``|a_lat|**2``, Eq. 6.8) likewise leave out the 1 g that holds level flight. In the
    horizontal plane the lift is ``sqrt(a_c**2 + g**2)`` (5.10 g for a 5 g turn). A vehicle
    whose limit is on lift is given ``a_max`` less what it spends on gravity (4 g for a 5 g
    airframe pulling up from level flight).

    Its one time constant is the drag's on the speed, ``1 / (2 c V_trim)``
    (``d(dV/dt)/dV = -2 c V``); gravity's exchange with the speed is slow (``V / g``).

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt.sim.dynamic_models import GravityPointMass
    >>> x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 3)
    >>> f = ca.Function("f", [x, u], [GravityPointMass(30.0).rhs(x, u)])
    >>> climbing = [0, 0, 0, 30 * 0.8, 0, -30 * 0.6]   # 36.9 deg up, at 30 m/s
    >>> [round(float(a), 4) for a in f(climbing, [0, 0, 0]).full().ravel()[3:]]
    [-4.7072, 0.0, 3.5304]
    """

    trim_speed: float
    drag_coefficient: float = 0.0
    g: float = G0

    name: ClassVar[str] = "gravity_point_mass"
    state_size: ClassVar[int] = 6
    command_size: ClassVar[int] = 3

    def __post_init__(self) -> None:
        trim = real_number("trim_speed", self.trim_speed, positive=True)
        c = real_number("drag_coefficient", self.drag_coefficient, nonneg=True)
        g = real_number("g", self.g, positive=True)
        object.__setattr__(self, "trim_speed", trim)
        object.__setattr__(self, "drag_coefficient", c)
        object.__setattr__(self, "g", g)

    @property
    def fastest_time_constant(self) -> float:
        """The drag's time constant on the speed, ``1 / (2 c V_trim)`` [s] (inf without
        drag; class notes)."""
        c = self.drag_coefficient
        return math.inf if c == 0 else 1.0 / (2.0 * c * self.trim_speed)

    @property
    def stiff(self) -> bool:
        """Whether the replay integrates it as stiff: ``fastest_time_constant <
        STIFF_TIME_CONSTANT`` (a drag of tens per metre; never in practice)."""
        return self.fastest_time_constant < STIFF_TIME_CONSTANT

    def rhs(self, state, command):
        """``[v, perp(command) + (g v_down / V + c (V_trim**2 - V**2)) v / V]`` (CasADi).

        Parameters
        ----------
        state : casadi.SX (6,)
            ``[p, v]``.
        command : casadi.SX (3,)
            The commanded NED acceleration; its part along ``v`` is not flown.

        Returns
        -------
        casadi.SX (6,)
            The state's rate.
        """
        v = state[3:6]
        speed = ca.norm_2(v)
        along = self.g * v[2] / speed + self.drag_coefficient * (self.trim_speed**2 - speed**2)
        return ca.vertcat(v, _perpendicular(command, v) + along * v / speed)

    def initial_state(self, position, velocity) -> np.ndarray:
        """``[position, velocity]``.

        Parameters
        ----------
        position, velocity : array_like (3,)
            NED position [m] and velocity [m/s] (not zero).

        Returns
        -------
        ndarray (6,)
        """
        return _steady(position, velocity, 6)

    def velocity(self, states) -> np.ndarray:
        """The velocity states, ``states[3:6]``, of states given as columns.

        Parameters
        ----------
        states : array_like, shape (6,) or (6, N)
            States as columns.

        Returns
        -------
        ndarray, shape (3,) or (3, N)
        """
        return np.asarray(states, dtype=float)[3:6]
