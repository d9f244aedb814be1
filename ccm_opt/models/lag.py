"""What a lagging vehicle does to the three-arc maneuver: the clearance it loses (Sec. 7.1).

The thesis's point mass "carries out all the commanded maneuvers"; its Sec. 7.1 notes that
"every vehicle cannot change direction in a sharp way or in short time". A vehicle whose
lateral acceleration follows the command through a first-order lag of time constant ``tau``
(:class:`~ccm_opt.sim.dynamic_models.FirstOrderLag`) flies the reactive law's regions late, and
cuts into the avoidance sphere. :data:`lag_clearance_loss` is how deep, to first order in
``tau``.
"""

from __future__ import annotations

import casadi as ca

from .._casadi import doctests, symbolic
from .geometry import r2, tangent_angles

__all__ = ["lag_clearance_loss"]

_OFFSET = {"offset": 0.0}


@symbolic(
    ["speed", "tau", "detection_distance", "r_sphere", "offset"],
    ["clearance_loss", "coefficient"],
    defaults=_OFFSET,
)
def lag_clearance_loss(v, tau, dd, rs, h):
    """The clearance a first-order lag costs the curvature maneuver, for small ``tau``.

    Parameters
    ----------
    speed : float or array_like
        V [m/s].
    tau : float or array_like
        Time constant of the lag on the lateral acceleration [s].
    detection_distance : float or array_like
        Distance to the obstacle's centre at detection [m].
    r_sphere : float or array_like
        Avoidance-zone radius [m].
    offset : float or array_like, default 0
        Lateral offset of the obstacle from the path, against the turn [m].

    Returns
    -------
    clearance_loss : float or ndarray
        ``V tau sin(chi1)`` [m]: how far inside ``r_sphere`` the flown path comes, to first
        order in ``tau``; ``chi1`` is region 1's turn (Eqs. 4.17-4.18, with R2 of Eq. 4.8).
    coefficient : float or ndarray
        ``sin(chi1)``: the loss in units of ``V tau`` (at most 1).

    Notes
    -----
    A first-order lag ``H(s) = 1 / (1 + tau s)`` is, to first order in ``tau``, the delay
    ``exp(-tau s)``; at constant speed the curvature lags as the lateral acceleration does,
    so in arclength the flown curvature is the commanded one delayed by ``d = V tau``.

    *Region 1.* From straight flight, a delayed curvature profile ``kappa(s - d)`` gives a
    heading ``psi(s - d)`` and, by integration, the commanded path translated by ``d`` along
    the commanded direction ``t``. The arc of radius R2 about ``C1`` is externally tangent to
    the avoidance circle (centre ``O``, ``|O - C1| = R2 + R_sphere``) at the tangent point;
    translated by ``d t`` its closest approach to ``O`` is

    ``|C1 + d t - O| - R2 = R_sphere + d t . (C1 - O) / |C1 - O| + O(d**2)``.

    At the tangent point the velocity, at heading ``chi1`` from ``t``, is perpendicular to
    ``O - C1``, so ``t . (O - C1) / |O - C1| = sin(chi1)``: the approach is
    ``R_sphere - d sin(chi1)``. The law switches on the flown state, so region 1 ends there
    (the range rate through 0).

    *Region 2* commands the radius ``R_sphere`` towards the obstacle from that point. Its
    delayed start turns the velocity away by ``d / R2`` over ``d``, which moves the centre of
    the flown circle by ``d (1 + R_sphere / R2)`` along the velocity and by
    ``d sin(chi1)`` away from the obstacle (``D(phi) = R_sphere - d sin(chi1) cos(phi) +
    d (1 + R_sphere / R2) sin(phi)`` along it, at the angle ``phi`` it has turned): the
    distance grows from the start, so the start is the closest point. Region 3 turns away.
    The loss is therefore ``d sin(chi1) = V tau sin(chi1)``, and relative to the sphere
    ``(tau V / R_sphere) sin(chi1)``.

    On the path (``h = 0``) ``sin(chi1) = dd / (R2 + R_sphere) = 2 dd R_sphere / (dd**2 +
    R_sphere**2)``: largest, 1, when the detection distance is the sphere's radius, and
    falling as ``2 R_sphere / dd`` for a far detection. The tests check the formula against
    replays of :class:`~ccm_opt.sim.dynamic_models.FirstOrderLag` (on and off the path, the error
    is second order in ``tau``).

    Examples
    --------
    >>> from ccm_opt.models.lag import lag_clearance_loss
    >>> loss, k = lag_clearance_loss(42.43, 0.01, 75.0, 50.0)   # Table 1: sin(chi1) = 12/13
    >>> round(float(k), 6), round(float(loss), 4)
    (0.923077, 0.3917)
    """
    chi1, _ = tangent_angles.casadi(r2.casadi(dd, rs, h), rs, h)
    k = ca.sin(chi1)
    return v * tau * k, k


__test__ = doctests(globals())
