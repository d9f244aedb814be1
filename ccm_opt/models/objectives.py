"""Objectives of the avoidance optimization (thesis Sec. 6.4), each one CasADi function.

Every objective takes ``(speed, detection_distance, r_sphere, time_weight)`` so the radius and
the speed-radius problems treat them alike; only ``"energy_time"`` uses ``time_weight``.

* ``"thesis"``: the pointwise cost of Eq. 6.14, ``(V**2/R_sphere)**2 + (V**2/R2)**2``, which
  the thesis's Tables 5 and 7 minimize;
* ``"energy"``: the energy integral of Eq. 6.8, ``integral of a_lat**2 dt`` over the three arcs;
* ``"energy_time"``: the energy integral plus ``time_weight`` times the maneuver's duration, a
  price on time that makes the joint speed-radius problem well posed (beyond the thesis).
"""

from __future__ import annotations

import numpy as np

from .._casadi import SymbolicFunction, doctests, symbolic
from . import geometry

__all__ = [
    "CLOSED_FORM_RATIO",
    "OBJECTIVES",
    "energy",
    "energy_time",
    "measured_cost",
    "thesis_cost",
]

_INPUTS = ["speed", "detection_distance", "r_sphere", "time_weight"]
_NO_WEIGHT = {"time_weight": 0.0}


@symbolic(_INPUTS, ["cost"], defaults=_NO_WEIGHT)
def thesis_cost(v, dd, rs, w):
    """The thesis's pointwise cost (objective part of Eq. 6.14) [m^2/s^4].

    Parameters
    ----------
    speed, detection_distance, r_sphere : float or array_like
        V [m/s], dd [m], R_sphere [m].
    time_weight : float or array_like, default 0
        Unused; present so every objective has the same inputs.

    Returns
    -------
    float or ndarray
        ``(V**2 / R_sphere)**2 + (V**2 / R2)**2`` (:func:`ccm_opt.models.geometry.pointwise_cost`).

    Examples
    --------
    >>> from ccm_opt.models.objectives import thesis_cost
    >>> from ccm_opt import G0
    >>> round(thesis_cost(75.0, 300.0, 157.0) / G0**2, 2)
    20.94
    """
    del w
    return geometry.pointwise_cost.casadi(v, dd, rs, 0)


@symbolic(_INPUTS, ["cost"], defaults=_NO_WEIGHT)
def energy(v, dd, rs, w):
    """Energy integral of the lateral acceleration over the maneuver (Eq. 6.8) [m^2/s^3].

    Parameters
    ----------
    speed, detection_distance, r_sphere : float or array_like
        V [m/s], dd [m], R_sphere [m].
    time_weight : float or array_like, default 0
        Unused.

    Returns
    -------
    float or ndarray
        ``2 V**3 chi1 (1/R2 + 1/R_sphere)`` (:func:`ccm_opt.models.geometry.energy_integral`).

    Examples
    --------
    >>> from ccm_opt.models.objectives import energy
    >>> round(energy(30.0, 75.0, 50.0), 3)
    3302.223
    """
    del w
    return geometry.energy_integral.casadi(v, dd, rs, 0)


@symbolic(_INPUTS, ["cost"])
def energy_time(v, dd, rs, w):
    """Energy integral plus a price on the maneuver's duration (Eq. 6.8 + w T) [m^2/s^3].

    Parameters
    ----------
    speed, detection_distance, r_sphere : float or array_like
        V [m/s], dd [m], R_sphere [m].
    time_weight : float or array_like
        Price w of one second of maneuver [m^2/s^4].

    Returns
    -------
    float or ndarray
        ``J + w T`` with ``J`` the energy integral and ``T`` the duration of the three arcs.

    Notes
    -----
    At fixed speed both terms grow with R_sphere, so the radius problem still picks
    ``R_min``; with the speed free, ``J ~ V**3`` and ``T ~ 1/V`` balance at a unique speed.

    Examples
    --------
    >>> from ccm_opt.models.objectives import energy_time
    >>> round(energy_time(30.0, 75.0, 50.0, 0.0), 3)
    3302.223
    """
    duration = geometry.maneuver.named(v, dd, rs, 0)["total_duration"]
    return geometry.energy_integral.casadi(v, dd, rs, 0) + w * duration


OBJECTIVES: dict[str, SymbolicFunction] = {
    "thesis": thesis_cost,
    "energy": energy,
    "energy_time": energy_time,
}
"""Objective name -> cost function ``(speed, detection_distance, r_sphere, time_weight)``."""


def measured_cost(objective: str, a_region2, a_region13, energy, duration, time_weight=0.0):
    """An objective evaluated on a maneuver's measured figures instead of its geometry.

    Parameters
    ----------
    objective : {"thesis", "energy", "energy_time"}
        The objective (:data:`OBJECTIVES`).
    a_region2, a_region13 : float or ndarray
        Peak lateral accelerations in region 2 and in regions 1 and 3 [m/s^2].
    energy : float or ndarray
        Energy integral of ``a_lat**2`` over the maneuver [m^2/s^3].
    duration : float or ndarray
        Duration of the maneuver [s].
    time_weight : float, default 0
        Price on time [m^2/s^4] (``"energy_time"`` only).

    Returns
    -------
    float or ndarray
        ``a_region2**2 + a_region13**2`` (Eq. 6.14's L, as :data:`thesis_cost` with the
        accelerations of Eq. 3.6), ``energy`` (Eq. 6.8, as :data:`energy`), or
        ``energy + time_weight * duration`` (as :data:`energy_time`).

    Examples
    --------
    >>> from ccm_opt.models.objectives import measured_cost
    >>> measured_cost("thesis", 3.0, 4.0, 100.0, 2.0)
    25.0
    >>> measured_cost("energy_time", 3.0, 4.0, 100.0, 2.0, 5.0)
    110.0
    """
    if objective == "thesis":
        return a_region2**2 + a_region13**2
    if objective == "energy":
        return energy
    return energy + time_weight * duration


def _thesis_stationary_ratio() -> float:
    """``R_sphere* / dd`` of the unconstrained thesis cost: ``sqrt(u)`` with
    ``5 u**3 + u**2 + 3 u - 1 = 0`` (d/dR of Eq. 6.14's cost set to zero, with Eq. 4.8)."""
    roots = np.roots([5.0, 1.0, 3.0, -1.0])
    u = roots[(np.abs(roots.imag) < 1e-12) & (roots.real > 0)].real
    return float(np.sqrt(u[0]))


CLOSED_FORM_RATIO = {"thesis": _thesis_stationary_ratio(), "energy": 0.0, "energy_time": 0.0}
"""Unconstrained minimizer of each objective over R_sphere at fixed speed, as R_sphere / dd.

The thesis cost has one stationary point, 0.523464 dd, whatever the speed. The energy integral
and the maneuver duration both grow with R_sphere (towards ``4 V**3 / dd`` and ``2 dd / V`` as
R_sphere -> 0), so the energy objectives' minimizer is 0: the lower bound is always active."""

__test__ = doctests(globals())
