"""The collision cone in relative velocity: closest approach of two straight-line motions.

Chakravarthy and Ghose (1998) put the test of the collision cone method in the relative
frame: seen from the vehicle, the protected sphere of radius ``R`` around the obstacle
subtends a cone with the apex at the vehicle, and a collision is coming when the vehicle's
velocity *relative to the obstacle* lies inside it. For an obstacle at rest the relative
velocity is the vehicle's own and the cone is the one of the thesis (Fig. 7, half-angle
Eq. 4.1); the same test, with the obstacle's velocity subtracted, decides for an intruder.

Conventions: ``relative_position = r = p_obstacle - p_vehicle`` (the line of sight from the
vehicle, as :data:`~ccm_opt.models.geometry.cone_angles` takes it) and
``relative_velocity = v = v_vehicle - v_obstacle`` (the vehicle's velocity relative to the
obstacle, the vector that lies in the cone), so that the separation evolves as
``r(t) = r - v t``. For a static obstacle: ``collision_cone(center - position, velocity, R)``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .._casadi import SymbolicFunction, doctests, symbolic

__all__ = ["collision_cone"]

_VECTORS = ("relative_position", "relative_velocity")
_OUTPUTS = ["miss_distance", "time_to_closest", "range_rate", "inside"]


class _PlanarOrSpatial(SymbolicFunction):
    """A symbolic function of 3-vectors that takes 2-vectors too, through a planar twin.

    Both are built by the same builder (the formula exists once), one with 3-vector inputs
    (:attr:`casadi`, :attr:`spatial`) and one with 2-vector inputs (:attr:`planar`); a call
    or :meth:`named` goes to the one whose size the first vector argument has.
    """

    def __init__(self, spatial: SymbolicFunction, planar: SymbolicFunction) -> None:
        self.spatial, self.planar = spatial, planar
        self.name = spatial.name
        self.input_names, self.input_sizes = spatial.input_names, spatial.input_sizes
        self.output_names, self.output_shapes = spatial.output_names, spatial.output_shapes
        self.defaults = spatial.defaults
        self.__doc__ = spatial.__doc__

    @property
    def casadi(self) -> ca.Function:
        """The CasADi ``Function`` of 3-vectors (``.planar.casadi`` takes 2-vectors)."""
        return self.spatial.casadi

    def _for(self, args, kwargs) -> SymbolicFunction:
        first = args[0] if args else kwargs.get(_VECTORS[0])
        if isinstance(first, ca.SX | ca.MX | ca.DM):
            size = first.size1() if first.size2() == 1 else first.numel()
        else:
            size = np.shape(first)[-1] if np.ndim(first) else None
        return self.planar if size == 2 else self.spatial

    def __call__(self, *args, **kwargs):
        """Evaluate numerically (2D inputs of shape ``(..., 2)`` or 3D ``(..., 3)``)."""
        return self._for(args, kwargs)(*args, **kwargs)

    def named(self, *args) -> dict:
        """The outputs by name, symbolic or numeric, in 2D or 3D."""
        return self._for(args, {}).named(*args)


def _spatial_and_planar(build):
    """``@symbolic`` twice over one builder: 3-vector and 2-vector inputs."""
    outputs = _OUTPUTS
    spatial = symbolic([(n, 3) for n in _VECTORS] + ["radius"], outputs)(build)
    planar = symbolic([(n, 2) for n in _VECTORS] + ["radius"], outputs)(build)
    planar.name = f"{build.__name__}_2d"
    return _PlanarOrSpatial(spatial, planar)


@_spatial_and_planar
def collision_cone(r, v, radius):
    """The collision-cone test in relative velocity (Chakravarthy and Ghose 1998; Eq. 4.1).

    Parameters
    ----------
    relative_position : array_like, shape (..., 3) or (..., 2)
        ``r = p_obstacle - p_vehicle``, the line of sight from the vehicle to the obstacle's
        centre [m].
    relative_velocity : array_like, shape (..., 3) or (..., 2), the same as relative_position
        ``v = v_vehicle - v_obstacle``, the vehicle's velocity relative to the obstacle
        [m/s]; for a static obstacle, the vehicle's velocity.
    radius : float or array_like
        Radius R of the protected sphere (the avoidance zone, ``r_sphere``) [m].

    Returns
    -------
    miss_distance : float or ndarray
        Distance between the centres at the closest approach of the straight-line relative
        motion, ``|r - v t_cpa|`` [m] (the distance from the centre to the relative path).
    time_to_closest : float or ndarray
        ``t_cpa = (r . v) / |v|**2`` [s]; negative when the closest approach is past (the
        vehicle recedes), 0 for ``v = 0``.
    range_rate : float or ndarray
        ``d|r|/dt = -(r . v) / |r|`` [m/s]; negative while closing (Eq. 4.16's
        ``t_closing <= 0``).
    inside : float or ndarray
        1.0 when the relative velocity lies inside the collision cone, closing
        (``r . v > 0``) with ``miss_distance < R``, else 0.0 (``.astype(bool)`` for masks).

    Notes
    -----
    The separation ``r(t) = r - v t`` has ``|r(t)|**2 = |r|**2 - 2 (r . v) t + |v|**2 t**2``,
    a parabola in ``t`` with its minimum at ``t_cpa = (r . v) / |v|**2``, where
    ``|r(t_cpa)|**2 = |r|**2 - (r . v)**2 / |v|**2`` (the miss distance squared). It is
    computed as the norm of the vector ``r - v t_cpa`` rather than by that difference, which
    cancels when the miss is small against the range. The path enters the sphere ahead iff
    the approach is still to come (``t_cpa > 0``, i.e. closing) and ``miss < R``.
    Equivalently, for ``|r| > R``: the angle ``beta`` between ``v`` and ``r`` is below the
    cone's half-angle ``asin(R / |r|)``, because ``miss = |r| sin(beta)`` while closing
    (``beta < 90 deg``); at detection, ``|r| = dd``, this half-angle is the thesis's
    ``alpha`` of Eq. 4.1. The range rate is the derivative of ``|r(t)|`` at ``t = 0``.

    Static special case: with the obstacle at rest, ``r = center - position`` and ``v`` the
    vehicle's velocity; ``miss_distance`` and ``time_to_closest`` are then those of
    :data:`~ccm_opt.models.geometry.cone_angles` (``|r x v| / |v|`` and
    ``(r . v) / |v|**2``), and ``inside`` is the off-path test the replay decides detection
    with (:func:`~ccm_opt.sim.guidance.base.collision_course`, which also counts a path
    within ``TANGENT_TOL`` of tangency as clear).

    Degenerate cases, without NaN: for ``v = 0`` the separation is constant, there is no
    closest approach ahead, and the function gives ``t_cpa = 0``, ``miss = |r|``,
    ``inside = 0``. The divisions use a guarded denominator (``|v|**2``, or 1 where it is
    0, where the numerator ``r . v`` is 0 as well), not a branch holding ``0/0``, so CasADi's
    derivatives are finite there too. No choice is continuous at ``v = 0`` (as
    ``v -> 0`` along a direction ``e``, ``t_cpa`` grows like ``1/|v|`` and the miss tends to
    ``|r x e|``): the value there is a convention, and a solver should keep ``|v|`` away from
    0. At ``r = 0`` (the vehicle at the centre, the line of sight undefined) the range rate is
    0 by the same guard. The miss distance is a norm, not differentiable where it is zero (a
    head-on course, or ``r = 0``): a constraint meant for Ipopt is best written on its
    square.

    2D and 3D: the formula uses dot products only, so one builder makes two CasADi
    functions, of 3-vectors (``collision_cone.casadi``) and of 2-vectors
    (``collision_cone.planar``); a call goes to the one matching the last dimension of
    ``relative_position``. A planar case gives the same numbers as its 3D embedding with
    ``z = 0``.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.models.cone import collision_cone
    >>> cone = collision_cone.named([300.0, 40.0, 0.0], [30.0, 0.0, 0.0], 50.0)
    >>> {k: round(float(x), 4) for k, x in cone.items()}
    {'miss_distance': 40.0, 'time_to_closest': 10.0, 'range_rate': -29.7368, 'inside': 1.0}
    >>> head_on = collision_cone([1000.0, 0.0], [75.0, 0.0] - np.array([-25.0, 0.0]), 50.0)
    >>> [round(float(x), 4) for x in head_on]
    [0.0, 10.0, -100.0, 1.0]
    """
    rv = ca.dot(r, v)
    vv = ca.dot(v, v)
    t_cpa = rv / ca.if_else(vv > 0, vv, 1)  # rv = 0 where vv = 0: t_cpa = 0, no 0/0
    miss = ca.norm_2(r - v * t_cpa)
    dist = ca.norm_2(r)
    range_rate = -rv / ca.if_else(dist > 0, dist, 1)  # rv = 0 where dist = 0
    inside = ca.logic_and(rv > 0, miss < radius)
    return miss, t_cpa, range_rate, inside


__test__ = doctests(globals())
