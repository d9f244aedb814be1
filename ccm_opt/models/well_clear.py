"""Separation standards of detect and avoid: DO-365 well-clear and the near mid-air collision.

Two aircraft are *well clear* of each other, in RTCA DO-365's definition (the one NASA's
DAIDALUS implements), while distance and time variables of their relative state stay outside
thresholds: the horizontal range, the modified tau ``tau_mod`` (a time to a protected range
``DMOD``), the horizontal miss distance ``HMD`` at the closest point of approach (CPA) of the
straight relative motion, and the vertical separation. A *near mid-air collision* (NMAC) is
a separation below 500 ft horizontally and 100 ft vertically at once. Each quantity is one
CasADi expression of the relative state (a :class:`~ccm_opt._casadi.SymbolicFunction`,
callable on numpy arrays, which broadcast), with its thresholds as inputs whose defaults are
the standard's, held in SI units by :data:`DO365_PHASE1` and :data:`NMAC_THRESHOLDS`.

Conventions: those of :data:`~ccm_opt.models.cone.collision_cone`, in NED and SI units.
``relative_position = r = p_intruder - p_own`` and ``relative_velocity = v = v_own -
v_intruder``, so that the separation evolves as ``s(t) = r - v t`` (its rate is ``-v``).
"Horizontal" is the north-east plane (the first two components), "vertical" the down axis.
Every quantity is symmetric in the two aircraft: ``(r, v)`` and ``(-r, -v)`` give the same.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca

from .._casadi import doctests, symbolic
from .._validation import positive_array, real_number

__all__ = [
    "DO365_PHASE1",
    "FOOT",
    "NMAC_THRESHOLDS",
    "NMACThresholds",
    "WellClearThresholds",
    "horizontal_approach",
    "loss_of_well_clear",
    "modified_tau",
    "nmac",
    "vertical_approach",
]

FOOT = 0.3048
"""One international foot [m]: the standards' thresholds are given in feet."""

_POSITION = ("relative_position", 3)
_VELOCITY = ("relative_velocity", 3)


def _threshold(name: str, value) -> None:
    positive_array(name, value, allow_zero=True)


def _lookahead(name: str, value) -> None:
    positive_array(name, value, allow_inf=True)


@dataclasses.dataclass(frozen=True)
class WellClearThresholds:
    """The thresholds of the DO-365 well-clear volume, in SI units (checked when made).

    Parameters
    ----------
    dthr : float
        DTHR, the horizontal distance threshold [m]: closer than it is a horizontal loss.
    dmod : float
        DMOD, the distance the modified tau counts down to [m].
    taumod : float
        TAUMOD, the modified-tau threshold [s].
    hmd_star : float
        HMD*, the threshold of the horizontal miss distance at CPA [m].
    zthr : float
        ZTHR, the vertical separation threshold [m].
    tcoa : float, default 0
        TCOA, the time-to-co-altitude threshold [s]; 0 in DO-365, where the vertical test is
        the separation alone.

    Raises
    ------
    InvalidParameterError
        For a threshold that is negative, not finite or not a real number.

    Examples
    --------
    >>> from ccm_opt.models.well_clear import DO365_PHASE1, WellClearThresholds
    >>> round(DO365_PHASE1.dthr, 1), DO365_PHASE1.taumod, round(DO365_PHASE1.zthr, 2)
    (1219.2, 35.0, 137.16)
    >>> small = WellClearThresholds.from_ft(2000, 2000, 20, 2000, 250)
    >>> round(small.hmd_star, 1)
    609.6
    """

    dthr: float
    """DTHR, the horizontal distance threshold [m]."""
    dmod: float
    """DMOD, the distance the modified tau counts down to [m]."""
    taumod: float
    """TAUMOD, the modified-tau threshold [s]."""
    hmd_star: float
    """HMD*, the threshold of the horizontal miss distance at CPA [m]."""
    zthr: float
    """ZTHR, the vertical separation threshold [m]."""
    tcoa: float = 0.0
    """TCOA, the time-to-co-altitude threshold [s]."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = real_number(f.name, getattr(self, f.name), nonneg=True)
            object.__setattr__(self, f.name, value)

    @classmethod
    def from_ft(
        cls,
        dthr_ft: float,
        dmod_ft: float,
        taumod: float,
        hmd_star_ft: float,
        zthr_ft: float,
        tcoa: float = 0.0,
    ) -> WellClearThresholds:
        """The thresholds from distances in feet (as the standards give them), times in s.

        Parameters
        ----------
        dthr_ft, dmod_ft, hmd_star_ft, zthr_ft : float
            DTHR, DMOD, HMD* and ZTHR [ft].
        taumod, tcoa : float
            TAUMOD and TCOA [s].

        Returns
        -------
        WellClearThresholds
            In metres and seconds.

        Examples
        --------
        >>> WellClearThresholds.from_ft(4000, 4000, 35, 4000, 450) == DO365_PHASE1
        True
        """
        lengths = {"dthr_ft": dthr_ft, "dmod_ft": dmod_ft}
        lengths |= {"hmd_star_ft": hmd_star_ft, "zthr_ft": zthr_ft}
        m = {k: real_number(k, v, nonneg=True) * FOOT for k, v in lengths.items()}
        return cls(m["dthr_ft"], m["dmod_ft"], taumod, m["hmd_star_ft"], m["zthr_ft"], tcoa)


DO365_PHASE1 = WellClearThresholds.from_ft(
    dthr_ft=4000.0, dmod_ft=4000.0, taumod=35.0, hmd_star_ft=4000.0, zthr_ft=450.0, tcoa=0.0
)
"""DO-365 (Phase 1) well-clear: DTHR = DMOD = HMD* = 4000 ft, TAUMOD = 35 s, ZTHR = 450 ft,
TCOA = 0, in metres and seconds."""


@dataclasses.dataclass(frozen=True)
class NMACThresholds:
    """The near mid-air collision volume, a cylinder about the aircraft, in SI units.

    Parameters
    ----------
    horizontal : float
        Its radius [m]: an NMAC needs a horizontal separation below it.
    vertical : float
        Its half-height [m]: an NMAC needs a vertical separation below it too.

    Raises
    ------
    InvalidParameterError
        For a threshold that is negative, not finite or not a real number.

    Examples
    --------
    >>> from ccm_opt.models.well_clear import NMAC_THRESHOLDS
    >>> round(NMAC_THRESHOLDS.horizontal, 1), round(NMAC_THRESHOLDS.vertical, 2)
    (152.4, 30.48)
    """

    horizontal: float
    """The cylinder's radius [m]."""
    vertical: float
    """The cylinder's half-height [m]."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = real_number(f.name, getattr(self, f.name), nonneg=True)
            object.__setattr__(self, f.name, value)


NMAC_THRESHOLDS = NMACThresholds(horizontal=500.0 * FOOT, vertical=100.0 * FOOT)
"""The NMAC of DO-365 (and of the encounter models): 500 ft horizontally, 100 ft vertically,
in metres."""

_WELL_CLEAR = dataclasses.asdict(DO365_PHASE1)
_NMAC = dataclasses.asdict(NMAC_THRESHOLDS)


def _guard(value, positive):
    """``value`` where ``positive`` holds, else 1: a denominator with no 0/0 in either
    branch (the derivatives stay finite, see :data:`~ccm_opt.models.cone.collision_cone`)."""
    return ca.if_else(positive, value, 1)


def _horizontal(r, v):
    rh, vh = r[:2], v[:2]
    return rh, vh, ca.dot(rh, rh), ca.dot(rh, vh), ca.dot(vh, vh)


@symbolic(
    [_POSITION, _VELOCITY, "lookahead_time"],
    ["horizontal_range", "closure_rate", "time_to_cpa", "hmd"],
    defaults={"lookahead_time": math.inf},
    checks={"lookahead_time": _lookahead},
)
def horizontal_approach(r, v, lookahead):
    """The horizontal range, its closure rate, and the closest approach ahead (HMD).

    Parameters
    ----------
    relative_position : array_like, shape (..., 3)
        ``r = p_intruder - p_own``, NED [m].
    relative_velocity : array_like, shape (..., 3)
        ``v = v_own - v_intruder``, NED [m/s]; the separation evolves as ``r - v t``.
    lookahead_time : float or array_like, default inf
        T, the end of the window the closest approach is sought in [s] (positive).

    Returns
    -------
    horizontal_range : float or ndarray
        ``|r_h|``, the distance in the north-east plane [m].
    closure_rate : float or ndarray
        ``-d|r_h|/dt = (r_h . v_h) / |r_h|`` [m/s]: positive while the aircraft close, 0 at
        ``r_h = 0``.
    time_to_cpa : float or ndarray
        The time of the horizontal closest approach within ``[0, T]`` [s]:
        ``(r_h . v_h) / |v_h|**2`` clipped to ``[0, T]``; 0 when the aircraft diverge or
        keep their horizontal separation.
    hmd : float or ndarray
        The horizontal miss distance, ``|r_h - v_h t_cpa|`` at that time [m]: the least
        horizontal separation over ``[0, T]``; the current range when diverging.

    Notes
    -----
    The horizontal separation ``s_h(t) = r_h - v_h t`` has
    ``|s_h(t)|**2 = |r_h|**2 - 2 (r_h . v_h) t + |v_h|**2 t**2``, a convex parabola with its
    vertex at ``t* = (r_h . v_h) / |v_h|**2`` (DO-365's and DAIDALUS's time to horizontal
    CPA). Over a window ``[0, T]`` a convex function is least at the vertex clipped to the
    window, so ``t_cpa = min(max(t*, 0), T)`` and ``HMD = |s_h(t_cpa)|``, computed as the norm
    of that vector (not by ``|r_h|**2 - (r_h . v_h)**2 / |v_h|**2``, which cancels for a
    small miss). Diverging (``r_h . v_h <= 0``), ``t_cpa = 0`` and ``HMD = |r_h|``: the
    closest approach is now. With ``v_h = 0`` the separation is constant, ``t* = 0`` by a
    guarded denominator, not a branch holding ``0/0``. The closure rate is ``-d|s_h|/dt``
    at ``t = 0``; the unclipped ``t*`` is ``collision_cone``'s ``time_to_closest`` of the
    horizontal projection.

    Examples
    --------
    >>> from ccm_opt.models.well_clear import horizontal_approach
    >>> out = horizontal_approach.named([3000.0, 400.0, 0.0], [100.0, 0.0, 0.0])
    >>> {k: round(float(x), 4) for k, x in out.items()}
    {'horizontal_range': 3026.5492, 'closure_rate': 99.1228, 'time_to_cpa': 30.0, 'hmd': 400.0}
    >>> round(horizontal_approach([3000.0, 400.0, 0.0], [100.0, 0.0, 0.0], 10.0)[3], 4)
    2039.6078
    """
    rh, vh, rr, rv, vv = _horizontal(r, v)
    dist = ca.sqrt(rr)
    closure = rv / _guard(dist, dist > 0)  # rv = 0 where dist = 0
    t_free = rv / _guard(vv, vv > 0)  # rv = 0 where vv = 0
    t_cpa = ca.fmin(ca.fmax(t_free, 0), lookahead)
    return dist, closure, t_cpa, ca.norm_2(rh - vh * t_cpa)


@symbolic(
    [_POSITION, _VELOCITY, "dmod"],
    ["tau_mod"],
    defaults={"dmod": _WELL_CLEAR["dmod"]},
    checks={"dmod": _threshold},
)
def modified_tau(r, v, dmod):
    """The modified tau of DO-365 (and of TCAS II): a time to the protected range DMOD.

    Parameters
    ----------
    relative_position : array_like, shape (..., 3)
        ``r = p_intruder - p_own``, NED [m].
    relative_velocity : array_like, shape (..., 3)
        ``v = v_own - v_intruder``, NED [m/s].
    dmod : float or array_like, default ``DO365_PHASE1.dmod`` (4000 ft)
        DMOD [m].

    Returns
    -------
    float or ndarray
        ``tau_mod`` [s]: ``-(|s_h|**2 - DMOD**2) / (s_h . ds_h/dt)`` outside DMOD while the
        aircraft close, 0 within DMOD, +inf outside DMOD while they do not close.

    Notes
    -----
    The published definition, with ``s_h`` the horizontal separation and ``r = |s_h|``:
    ``tau_mod = -(r**2 - DMOD**2) / (r dr/dt)`` for ``r > DMOD``, and 0 for
    ``r <= DMOD``. Since ``r dr/dt = s_h . ds_h/dt`` and here ``ds_h/dt = -v_h``,
    ``tau_mod = (|r_h|**2 - DMOD**2) / (r_h . v_h)``. Outside DMOD it is positive exactly
    while the aircraft close (``r_h . v_h > 0``); while they do not, the standard leaves it
    undefined (DAIDALUS returns the sentinel -1, which fails its ``0 <= tau_mod`` test)
    and here it is +inf, which fails every ``tau_mod <= TAUMOD`` alike and is the limit as
    the closure rate falls to 0. Within DMOD it is 0 whatever the rate (the volume's core).

    What it measures: the squared range ``q(t) = |s_h(t)|**2`` has ``q'(0) = -2 r_h . v_h``,
    so its tangent line at ``t = 0`` reaches ``DMOD**2`` at ``t = tau_mod / 2``. For a
    head-on approach at closure rate ``c`` with ``DMOD = 0`` it is the classical
    ``tau = r / c``, the time to collision; DMOD makes a slow approach from nearby count as
    urgent. Its zero crossing along the straight relative motion is the entry into the DMOD
    circle. The tests check both against time-stepped trajectories.

    Examples
    --------
    >>> from ccm_opt.models.well_clear import modified_tau
    >>> round(modified_tau([5000.0, 0.0, 0.0], [100.0, 0.0, 0.0], 1000.0), 6)  # 48 s
    48.0
    >>> modified_tau([500.0, 0.0, 0.0], [-100.0, 0.0, 0.0], 1000.0)  # within DMOD
    0.0
    >>> modified_tau([5000.0, 0.0, 0.0], [-100.0, 0.0, 0.0], 1000.0)  # diverging
    inf
    """
    _, _, rr, rv, _ = _horizontal(r, v)
    outside = rr > dmod**2
    closing = rv > 0
    tau = (rr - dmod**2) / _guard(rv, closing)
    return ca.if_else(outside, ca.if_else(closing, tau, ca.inf), 0)


@symbolic(
    [_POSITION, _VELOCITY],
    ["vertical_separation", "vertical_closure_rate", "time_to_coaltitude"],
)
def vertical_approach(r, v):
    """The vertical separation, its closure rate and the time to co-altitude.

    Parameters
    ----------
    relative_position : array_like, shape (..., 3)
        ``r = p_intruder - p_own``, NED [m].
    relative_velocity : array_like, shape (..., 3)
        ``v = v_own - v_intruder``, NED [m/s].

    Returns
    -------
    vertical_separation : float or ndarray
        ``|dh| = |r_d|``, the altitude difference [m].
    vertical_closure_rate : float or ndarray
        ``-d|dh|/dt`` [m/s]: positive while the altitudes converge; ``-|v_d|`` at ``dh = 0``,
        from where they part.
    time_to_coaltitude : float or ndarray
        ``t_coa = r_d / v_d`` while the altitudes converge [s], 0 at co-altitude, +inf while
        they part or keep their difference.

    Notes
    -----
    The down component of the separation is ``s_d(t) = r_d - v_d t``; it crosses 0 at
    ``t = r_d / v_d``, ahead (positive) exactly when ``r_d v_d > 0``: the time to
    co-altitude of DO-365 and DAIDALUS (``-s_z / v_z`` in their sign convention). DAIDALUS
    returns a negative time for parting altitudes and -inf for a level pair; here both are
    +inf, which fails the vertical test ``0 <= t_coa <= TCOA`` alike and keeps the value a
    time ahead. ``|s_d|`` has the derivative ``-sign(r_d) v_d`` for ``r_d != 0``, and at
    ``r_d = 0`` the right derivative ``|v_d|`` (the altitudes part): the closure rate is
    its negative.

    Examples
    --------
    >>> from ccm_opt.models.well_clear import vertical_approach
    >>> vertical_approach([0.0, 0.0, -300.0], [0.0, 0.0, -5.0])  # intruder 300 m above
    (300.0, 5.0, 60.0)
    >>> vertical_approach([0.0, 0.0, -300.0], [0.0, 0.0, 5.0])
    (300.0, -5.0, inf)
    """
    rd, vd = r[2], v[2]
    dh = ca.fabs(rd)
    rate = ca.if_else(rd != 0, ca.sign(rd) * vd, -ca.fabs(vd))
    converging = rd * vd > 0
    t_coa = ca.if_else(rd == 0, 0, ca.if_else(converging, rd / _guard(vd, converging), ca.inf))
    return dh, rate, t_coa


_THRESHOLD_NAMES = ["dthr", "dmod", "taumod", "hmd_star", "zthr", "tcoa"]


@symbolic(
    [_POSITION, _VELOCITY, *_THRESHOLD_NAMES],
    ["violation", "horizontal_violation", "vertical_violation"],
    defaults=_WELL_CLEAR,
    checks=dict.fromkeys(_THRESHOLD_NAMES, _threshold),
)
def loss_of_well_clear(r, v, dthr, dmod, taumod, hmd_star, zthr, tcoa):
    """Loss of DO-365 well-clear: the horizontal and the vertical test together.

    Parameters
    ----------
    relative_position : array_like, shape (..., 3)
        ``r = p_intruder - p_own``, NED [m].
    relative_velocity : array_like, shape (..., 3)
        ``v = v_own - v_intruder``, NED [m/s].
    dthr : float or array_like, default 4000 ft
        DTHR, the horizontal distance threshold [m].
    dmod : float or array_like, default 4000 ft
        DMOD of :data:`modified_tau` [m].
    taumod : float or array_like, default 35 s
        TAUMOD, the modified-tau threshold [s].
    hmd_star : float or array_like, default 4000 ft
        HMD*, the horizontal-miss-distance threshold [m].
    zthr : float or array_like, default 450 ft
        ZTHR, the vertical threshold [m].
    tcoa : float or array_like, default 0
        TCOA, the time-to-co-altitude threshold [s].

    Returns
    -------
    violation : float or ndarray
        1.0 where well-clear is lost (both tests hold), else 0.0.
    horizontal_violation : float or ndarray
        1.0 where the horizontal test holds: ``|r_h| <= DTHR``, or ``0 <= tau_mod <=
        TAUMOD`` with ``HMD <= HMD*``.
    vertical_violation : float or ndarray
        1.0 where the vertical test holds: ``|dh| <= ZTHR``, or ``0 <= t_coa <= TCOA``.

    Notes
    -----
    DO-365 (Appendix G; DAIDALUS's ``WCV_TAUMOD`` with its ``TCOA`` vertical test) defines a
    loss of well-clear as the conjunction of

    - horizontal: ``|s_h| <= DTHR``, or (``0 <= tau_mod <= TAUMOD`` and ``HMD <= HMD*``),
      with ``tau_mod`` of :data:`modified_tau` (DMOD) and ``HMD`` of
      :data:`horizontal_approach` over an unbounded look-ahead;
    - vertical: ``|dh| <= ZTHR``, or ``0 <= t_coa <= TCOA`` (:data:`vertical_approach`).

    The values chosen where the standard leaves ``tau_mod`` and ``t_coa`` undefined (+inf
    for parting aircraft) fail their tests, as the standard intends: a diverging pair outside
    DTHR and DMOD is well clear horizontally. Outside DMOD ``tau_mod`` is finite only while
    the aircraft close, so the horizontal CPA is ahead and the HMD (its time clipped at 0)
    is the standard's; within DMOD (``tau_mod = 0``) a diverging pair's HMD is its current
    range, at most DMOD, so with DMOD <= HMD* (as in DO-365) the test holds there. In
    DO-365 Phase 1 DTHR = DMOD = HMD* = 4000 ft and TCOA = 0, which makes the vertical test
    ``|dh| <= 450 ft``. The result is a function of the current state alone (DAIDALUS's
    "violation now"); a prediction is this indicator along the straight relative motion,
    as the tests time-step it.

    Examples
    --------
    >>> from ccm_opt.models.well_clear import loss_of_well_clear
    >>> head_on = [[9000.0, 0.0, 0.0], [2000.0, 0.0, -100.0]]  # 9 km and 2 km ahead
    >>> loss_of_well_clear(head_on, [200.0, 0.0, 0.0])[0].tolist()  # tau_mod 44 s, 6 s
    [0.0, 1.0]
    >>> loss_of_well_clear([3000.0, 0.0, 0.0], [200.0, 0.0, 0.0], taumod=5.0)
    (0.0, 0.0, 1.0)
    """
    _, _, rr, _, _ = _horizontal(r, v)
    hmd = horizontal_approach.named(r, v, ca.inf)["hmd"]
    tau = modified_tau.casadi(r, v, dmod)
    horizontal = ca.logic_or(
        rr <= dthr**2, ca.logic_and(ca.logic_and(tau >= 0, tau <= taumod), hmd <= hmd_star)
    )
    vert = vertical_approach.named(r, v)
    t_coa = vert["time_to_coaltitude"]
    vertical = ca.logic_or(
        vert["vertical_separation"] <= zthr, ca.logic_and(t_coa >= 0, t_coa <= tcoa)
    )
    return ca.logic_and(horizontal, vertical), horizontal, vertical


@symbolic(
    [_POSITION, "horizontal", "vertical"],
    ["nmac"],
    defaults=_NMAC,
    checks={"horizontal": _threshold, "vertical": _threshold},
)
def nmac(r, horizontal, vertical):
    """The near mid-air collision: inside a cylinder of 500 ft radius and 100 ft half-height.

    Parameters
    ----------
    relative_position : array_like, shape (..., 3)
        ``r = p_intruder - p_own``, NED [m].
    horizontal : float or array_like, default 500 ft
        The cylinder's radius [m] (:data:`NMAC_THRESHOLDS`).
    vertical : float or array_like, default 100 ft
        Its half-height [m].

    Returns
    -------
    float or ndarray
        1.0 where ``|r_h| < horizontal`` and ``|r_d| < vertical``, else 0.0.

    Notes
    -----
    The definition of DO-365 and of the encounter models: the horizontal separation below
    500 ft and the vertical below 100 ft at the same time (strict inequalities). An encounter
    is an NMAC when this holds at any instant; for straight relative motion the horizontal
    and vertical intervals in which each holds are found from :data:`horizontal_approach` and
    :data:`vertical_approach`, and in a flight by sampling this indicator.

    Examples
    --------
    >>> from ccm_opt.models.well_clear import nmac
    >>> nmac([[100.0, 0.0, 20.0], [100.0, 0.0, 40.0], [200.0, 0.0, 0.0]]).tolist()
    [1.0, 0.0, 0.0]
    """
    rh = r[:2]
    return ca.logic_and(ca.dot(rh, rh) < horizontal**2, ca.fabs(r[2]) < vertical)


__test__ = doctests(globals())
