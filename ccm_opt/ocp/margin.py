"""The clearance margin: how much farther than the obstacle radius the clearance samples keep,
so that the continuous path between them stays clear (:func:`clearance_margin`), and the
tolerance of its fixed point (:data:`MARGIN_RTOL`, :data:`MARGIN_SOLVES`)."""

from __future__ import annotations

import math

import numpy as np

from .._validation import real_number
from ..models.kinematics import path_curvature

__all__ = ["MARGIN_RTOL", "MARGIN_SOLVES", "clearance_margin"]

MARGIN_RTOL = 1e-2
"""How closely the clearance margin imposed must match the margin the solution needs
(:func:`clearance_margin` of the solution's slope and curvature), relative: the solve is
consistent when ``needed <= imposed <= needed * (1 + MARGIN_RTOL)``. The margin is a few
centimetres, so the band is a fraction of a millimetre, and the energy it can move is far
below the solver's tolerance."""

MARGIN_SOLVES = 5
"""Most solves :func:`optimal_avoidance` makes to bring the clearance margin to its fixed
point (two suffice in practice: the margin depends on the solution only through its largest
slope and curvature)."""


def _planar_pad(a) -> np.ndarray:
    """(dims, m) cross-track values as (m, 2): a planar path's second component is 0."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    return np.vstack([a, np.zeros((2 - a.shape[0], a.shape[1]))]).T


def _max_curvature(q, u) -> float:
    """Largest curvature of a path with slopes ``q`` and ``y'' = u`` (both (dims, m)) [1/m]."""
    squared = path_curvature.named(_planar_pad(q), _planar_pad(u))["curvature_squared"]
    return float(np.sqrt(np.max(np.maximum(squared, 0.0))))


def clearance_margin(
    spacing: float,
    slope: float,
    curvature: float,
    radius: float,
    obstacle_speed_ratio: float = 0.0,
    turn_ratio: float = 0.0,
) -> float:
    """The margin that keeps a path sampled every ``spacing`` clear of a sphere between samples.

    The clearance of the optimal trajectory (beyond the thesis: the obstacle constraint of
    the energy problem, Eq. 6.8, imposed on the path itself rather than through an avoidance
    sphere) is imposed at sample points ``spacing`` apart along the track; this is how much
    farther than ``radius`` the samples must keep from the center so that the continuous path
    between them stays outside ``radius``.

    Parameters
    ----------
    spacing : float
        Along-track distance between adjacent clearance samples, ``dx`` [m] (> 0).
    slope : float
        Largest ``|y'|`` of the path (the cross-track slope; its norm in 3D), >= 0.
    curvature : float
        Largest path curvature ``kappa`` [1/m], >= 0.
    radius : float
        The radius to stay outside, ``R`` [m], >= 0.
    obstacle_speed_ratio : float, default 0
        For a moving obstacle: its largest speed over the maneuver over the vehicle's,
        ``|u|max / V`` (>= 0); 0 for an obstacle at rest.
    turn_ratio : float, default 0
        For an obstacle that turns (a :class:`~ccm_opt.sim.obstacles.Track`): the sum over
        its turns within the maneuver of ``|du| / V``, the change of its velocity over the
        vehicle's speed (>= 0).

    Returns
    -------
    float
        For an obstacle at rest,
        the smallest margin ``m`` [m] with ``m >= (1 / (R + m - ds / 2) + kappa) ds**2 / 8``,
        where ``ds = dx sqrt(1 + slope**2)`` bounds the arc length between two samples:
        ``m = (kappa e - a + sqrt((a + kappa e)**2 + 4 e)) / 2`` with ``e = ds**2 / 8`` and
        ``a = R - ds / 2``. For ``R = 0`` (a point obstacle) it is 0: every path keeps
        ``d >= 0``. For a moving obstacle, the smallest ``m`` with
        ``m >= (beta**2 / (R + m - beta ds / 2) + kappa) ds**2 / 8 + J ds / 4``, where
        ``beta = 1 + obstacle_speed_ratio`` and ``J = turn_ratio`` (Notes); it is the static
        margin when both are 0.

    Raises
    ------
    InvalidParameterError
        For a ``spacing`` that is not > 0, or a ``slope``, ``curvature``, ``radius``,
        ``obstacle_speed_ratio`` or ``turn_ratio`` that is not a finite number >= 0.

    Notes
    -----
    Let ``d(s) = |r(s) - c|`` be the distance to the center along the path, with arc length
    ``s``, unit tangent ``t = r'``, ``r'' = kappa n``. Then ``d' = t.(r - c) / d`` and

    ::

        d'' = (1 - d'**2) / d + kappa n.(r - c) / d  <=  1 / d + kappa,

    since ``|d'| <= 1`` and ``|n.(r - c)| <= d``. Take two adjacent samples at ``s = a`` and
    ``b = a + ds``, both at ``d >= rho = R + m``. ``d`` is 1-Lipschitz in ``s``, so
    ``d >= rho - ds / 2`` between them and ``d'' <= K = 1 / (rho - ds / 2) + kappa`` there.
    ``h = d - l + K (s - a)(b - s) / 2``, with ``l`` the chord of ``d`` between the samples, has
    ``h'' = d'' - K <= 0`` and ``h(a) = h(b) = 0``; concave, it is >= 0, so

    ::

        d(s) >= l(s) - K (s - a)(b - s) / 2  >=  rho - K ds**2 / 8.

    The path stays outside ``R`` when ``m >= K ds**2 / 8``; with ``K`` depending on ``m``,
    this is ``m**2 + (a - kappa e) m - e (1 + kappa a) >= 0``, whose larger root is the value
    returned (it exceeds ``-a``, so ``rho - ds / 2 > 0``). The bound is nearly tight for a
    straight line passing the sphere (``kappa = 0``), whose dip between two samples at
    ``rho`` is ``rho - sqrt(rho**2 - ds**2 / 4) ~ ds**2 / (8 rho)``: the ``1 / d`` term, the
    sphere's own curvature, dominates the path's ``kappa`` (at most ``a_max / V**2``).

    A moving obstacle (beyond the thesis, Sec. 7.1): the vehicle reaches arc length ``s`` at
    ``t = s / V``, when the centre is at ``c(s / V)``. With ``w = r - c``, on a stretch where
    the obstacle's velocity ``u`` is constant, ``w' = t - u / V`` (so ``|w'| <= beta =
    1 + |u| / V``) and ``w'' = kappa n``, and

    ::

        d'' = (|w'|**2 - d'**2) / d + kappa n.w / d  <=  beta**2 / d + kappa.

    ``d`` is ``beta``-Lipschitz, so ``d >= rho - beta ds / 2`` between the samples and
    ``K = beta**2 / (rho - beta ds / 2) + kappa`` bounds ``d''`` there. At a turn of the
    obstacle, at ``s_j``, ``w'`` jumps by ``-du / V`` and ``d'`` by at most ``|du| / V``:
    ``d''`` gains a point mass of at most ``J_j = |du_j| / V``. The comparison function
    becomes ``h = d - l + K (s - a)(b - s) / 2 + sum_j J_j G_j(s)`` with the tent
    ``G_j(s) = (s - a)(b - s_j) / ds`` left of ``s_j`` and ``(b - s)(s_j - a) / ds`` right of
    it (``G_j'' = -delta(s - s_j)``, ``G_j <= ds / 4``); ``h'' <= 0``, ``h(a) = h(b) = 0``, so
    ``h >= 0`` and ``d >= rho - K ds**2 / 8 - J ds / 4`` with ``J = sum_j J_j`` (counting
    every turn of the maneuver in every interval, which is conservative). With ``e =
    ds**2 / 8``, ``j = J ds / 4`` and ``A = R - beta ds / 2`` the condition is
    ``m**2 + (A - j - kappa e) m - (j A + e (beta**2 + kappa A)) >= 0``, whose larger root is
    returned; ``beta = 1``, ``J = 0`` is the static quadratic above.

    Examples
    --------
    >>> from ccm_opt.ocp.driver import clearance_margin
    >>> m = clearance_margin(2.0, 0.0, 0.0, 50.0)  # a straight line past a 50 m sphere
    >>> rho = 50.0 + m  # the dip of the chord between samples 2 m apart, both at rho
    >>> bool(rho - (rho**2 - 1.0) ** 0.5 <= m < 0.0105)
    True
    """
    spacing = real_number("spacing", spacing, positive=True)
    slope, curvature, radius, ratio, turn = (
        real_number(name, value, nonneg=True)
        for name, value in (
            ("slope", slope),
            ("curvature", curvature),
            ("radius", radius),
            ("obstacle_speed_ratio", obstacle_speed_ratio),
            ("turn_ratio", turn_ratio),
        )
    )
    if radius == 0.0:
        return 0.0
    ds = spacing * math.sqrt(1.0 + slope**2)
    if ratio == 0.0 and turn == 0.0:  # at rest: the static bound, as it always was
        e, a = ds**2 / 8.0, radius - ds / 2.0
        b, c = a - curvature * e, e * (1.0 + curvature * a)  # m**2 + b m - c = 0
        root = math.sqrt((a + curvature * e) ** 2 + 4.0 * e)  # sqrt(b**2 + 4 c)
    else:
        beta, j = 1.0 + ratio, turn * ds / 4.0
        e, a = ds**2 / 8.0, radius - beta * ds / 2.0
        b, c = a - j - curvature * e, j * a + e * (beta**2 + curvature * a)
        root = math.sqrt(b**2 + 4.0 * c)
    # the larger root, in the form without cancellation when R >> ds
    return 2.0 * c / (b + root) if b > 0 else 0.5 * (root - b)


def _margin_needed(spacing, q, kappa, radius, ratios=(0.0, 0.0)) -> float:
    """:func:`clearance_margin` of a path with slopes ``q`` (dims, m) and curvature <= kappa;
    ``ratios``: the moving obstacle's ``obstacle_speed_ratio`` and ``turn_ratio``."""
    slope = float(np.sqrt(np.max(np.sum(np.asarray(q) ** 2, axis=0))))
    return clearance_margin(spacing, slope, kappa, radius, *ratios)
