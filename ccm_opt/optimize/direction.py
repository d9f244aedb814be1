"""The avoidance direction in 3D, chosen by Ipopt: the plane angle of least cost (Ch. 5).

In 3D the thesis turns in a plane of its choosing, and leaves the choice as further work:
the direction "can be optimized in terms of potential or kinetic energy separately". The
plane of the maneuver contains the velocity and the avoidance direction

    n(theta) = cos(theta) up + sin(theta) right

(:mod:`~ccm_opt.models.frames`: 0 climbs, pi/2 turns right, pi dives). The plane cuts the
avoidance sphere in a circle of radius ``r_eff = sqrt(R**2 - p**2)`` (``p`` the obstacle's
offset out of the plane), and the three arcs are those of Eq. 4.8 with the offset ``h`` in
the plane, so every measure of the maneuver is a smooth function of ``theta``. Ipopt
minimises the chosen one over ``theta``, started from the best of a grid of angles, with the
certificate ``f'(theta) = 0, f''(theta) >= 0``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .._casadi import default_options
from .._validation import check_choice
from ..errors import InvalidParameterError
from ..models import geometry
from ..models.frames import avoidance_direction

__all__ = ["MEASURES", "DirectionSolution", "optimal_direction"]

MEASURES = ("lateral_energy", "potential_energy", "duration")
"""What the direction minimises: the energy integral of the lateral acceleration (Eq. 6.8),
the potential energy held at the maneuver's widest point, ``G0 (r_eff - h) n . up`` (negative
diving: potential turned into kinetic energy), or the maneuver's duration."""

IPOPT_DEFAULTS = {"tol": 1e-12}
"""Ipopt options of the direction NLP (silence comes from the registry,
:data:`~ccm_opt._casadi.NLP_SOLVERS`)."""

_GRID = 72  # starting angles
_EDGE = 1e-6  # relative margin kept from the planes that do not cut the sphere


@dataclass(frozen=True)
class DirectionSolution:
    """The plane angle of least cost, and the thesis's fixed choices beside it.

    Attributes
    ----------
    angle : float
        The optimal plane angle ``theta`` [rad], in ``(-pi, pi]`` (0 up, pi/2 right).
    direction : ndarray (3,)
        ``n(theta)``, NED.
    measure : str
        One of :data:`MEASURES`.
    value : float
        The measure there.
    choices : dict of str to float
        The measure climbing (``"up"``, 0), turning ``"right"`` (pi/2), ``"down"`` (pi) and
        ``"left"`` (-pi/2); NaN where that plane does not cut the sphere.
    stationarity : float
        ``|f'(theta)|`` relative to the measure's range over the grid.
    curvature : float
        ``f''(theta)`` (non-negative at a minimum).
    status : str
        Ipopt's return status.
    """

    angle: float
    direction: np.ndarray
    measure: str
    value: float
    choices: dict
    stationarity: float
    curvature: float
    status: str

    def __repr__(self) -> str:
        return (
            f"DirectionSolution(angle={math.degrees(self.angle):.4g} deg, "
            f"{self.measure}={self.value:.6g}, status={self.status!r})"
        )


def optimal_direction(
    speed: float,
    detection_distance: float,
    r_sphere: float,
    along: float,
    offset,
    measure: str = "lateral_energy",
    velocity=(1.0, 0.0, 0.0),
) -> DirectionSolution:
    """The avoidance plane angle that minimises a measure of the three-arc maneuver (Ipopt).

    Parameters
    ----------
    speed : float
        V [m/s].
    detection_distance : float
        Distance from the vehicle to the obstacle's centre at detection [m].
    r_sphere : float
        Avoidance-zone radius [m].
    along : float
        The obstacle's distance along the velocity at detection [m] (> 0).
    offset : array_like (3,)
        The obstacle's offset perpendicular to the velocity at detection, NED [m]
        (``|offset| < r_sphere``: on a collision course).
    measure : str, default "lateral_energy"
        One of :data:`MEASURES`.
    velocity : array_like (3,), default north
        The direction of flight, NED (its frame sets "up" and "right").

    Returns
    -------
    DirectionSolution

    Raises
    ------
    InvalidParameterError
        For a measure not in :data:`MEASURES`, non-positive lengths or speed, an offset not
        perpendicular to the velocity, or an obstacle that the straight flight does not
        threaten.

    Notes
    -----
    With ``q`` the offset, ``b = t x n`` the plane's normal: the offset out of the plane is
    ``p = q . b``, the one in it (against the turn) ``h = -q . n``, and the plane meets the
    maneuver of Eq. 4.8 at ``(dd_eff, r_eff, h) = (sqrt(dd**2 - p**2), sqrt(R**2 - p**2),
    h)``. Only planes with ``|p| < R`` cut the sphere (and need a maneuver), and the offset
    geometry needs ``|h| < r_eff``; both are constraints of the NLP.

    For an obstacle on the path (``q = 0``) every plane is the same maneuver: the lateral
    energy and the duration do not depend on ``theta``, and the potential energy is least
    diving. Off the path, turning away from the offset (``n = -q / |q|``) cuts the sphere in
    its largest circle with the largest ``h``: the tests compare the optimum with a grid of
    3,601 angles.

    Examples
    --------
    >>> from ccm_opt.optimize.direction import optimal_direction
    >>> sol = optimal_direction(30.0, 150.0, 50.0, 149.0, [0.0, 17.0, 0.0])  # east of the path
    >>> round(abs(sol.angle), 4), sol.status  # turn left, away from it: -pi/2
    (1.5708, 'Solve_Succeeded')
    """
    check_choice("measure", measure, MEASURES)
    v, dd, rs, d = (float(x) for x in (speed, detection_distance, r_sphere, along))
    for name, x in (("speed", v), ("detection_distance", dd), ("r_sphere", rs), ("along", d)):
        if not (math.isfinite(x) and x > 0):
            raise InvalidParameterError(name, x, "must be positive and finite")
    vel = np.asarray(velocity, dtype=float)
    t = vel / np.linalg.norm(vel)
    q = np.asarray(offset, dtype=float)
    if abs(float(q @ t)) > 1e-9 * max(1.0, float(np.linalg.norm(q))):
        raise InvalidParameterError("offset", offset, "must be perpendicular to the velocity")
    if float(np.linalg.norm(q)) >= rs:
        raise InvalidParameterError("offset", offset, f"clears the sphere of {rs:g} m")
    up = avoidance_direction(vel, 0.0, [0.0, 0.0, 0.0], t * d)
    right = avoidance_direction(vel, math.pi / 2, [0.0, 0.0, 0.0], t * d)
    solver, parts = _problem(measure)
    params = np.concatenate([[v, dd, rs], t, q, up, right])

    def value(angle) -> float:  # NaN where the plane does not cut the sphere
        f, g = (x.full().ravel() for x in parts(angle, params)[:2])
        return math.nan if np.any(g > 0) else float(f[0])

    grid = np.linspace(-math.pi, math.pi, _GRID, endpoint=False)
    values = np.array([value(a) for a in grid])
    start = float(grid[int(np.nanargmin(values))])
    sol = solver(x0=start, p=params, lbx=start - math.pi, ubx=start + math.pi, ubg=0.0)
    angle = float(sol["x"])
    angle = math.atan2(math.sin(angle), math.cos(angle))
    _, _, grad, hess = (float(x.full().ravel()[0]) for x in parts(angle, params))
    spread = float(np.nanmax(values) - np.nanmin(values))
    fixed = (("up", 0.0), ("right", math.pi / 2), ("down", math.pi), ("left", -math.pi / 2))
    return DirectionSolution(
        angle=angle,
        direction=math.cos(angle) * up + math.sin(angle) * right,
        measure=measure,
        value=value(angle),
        choices={name: value(a) for name, a in fixed},
        stationarity=abs(grad) / max(spread, 1e-300),
        curvature=hess,
        status=solver.stats()["return_status"],
    )


@functools.lru_cache(maxsize=len(MEASURES))
def _problem(measure: str):
    """The NLP over ``theta`` and the function ``(theta, p) -> (f, g, f', f'')``, built once per
    measure; ``p = [V, dd, R, t (3), q (3), up (3), right (3)]``."""
    theta, p = ca.SX.sym("theta"), ca.SX.sym("p", 15)
    v, dd, rs = p[0], p[1], p[2]
    t, q, up, right = p[3:6], p[6:9], p[9:12], p[12:15]
    n = ca.cos(theta) * up + ca.sin(theta) * right
    out_of_plane = ca.dot(q, ca.cross(t, n))
    h = -ca.dot(q, n)
    r_eff = ca.sqrt(rs**2 - out_of_plane**2)
    dd_eff = geometry.effective_detection_distance.casadi(dd, out_of_plane)
    if measure == "lateral_energy":
        f = geometry.energy_integral.casadi(v, dd_eff, r_eff, h)
    elif measure == "duration":
        f = geometry.maneuver.named(v, dd_eff, r_eff, h)["total_duration"]
    else:  # the widest point's height above the line, times g (n . up with up = -down)
        f = geometry.G0 * (r_eff - h) * (-n[2])
    g = (
        ca.vertcat(
            out_of_plane**2 - (1 - _EDGE) * rs**2, h**2 - (1 - _EDGE) * (rs**2 - out_of_plane**2)
        )
        / rs**2
    )
    solver = ca.nlpsol(
        f"direction_{measure}",
        "ipopt",
        {"x": theta, "p": p, "f": f, "g": g},
        default_options("ipopt", IPOPT_DEFAULTS),
    )
    grad = ca.gradient(f, theta)
    parts = ca.Function("parts", [theta, p], [f, g, grad, ca.jacobian(grad, theta)])
    return solver, parts
