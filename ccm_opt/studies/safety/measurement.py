"""The metrics of one encounter, mitigated (the law flown) and unmitigated (straight flight).

Detect-and-avoid safety is read per encounter: was there a near mid-air collision (NMAC), was
DO-365 well-clear lost, how close did the intruder come, and did the flight keep its
avoidance sphere. :func:`encounter_metrics` measures one flight of an encounter (a
:class:`~ccm_opt.sim.trajectory.Trajectory` the replay flew, or the straight
:class:`StraightFlight` of :func:`unmitigated_flight`, the "unequipped" baseline of the same
encounter) with the formulas of :mod:`ccm_opt.models.well_clear`, the intruder where its
motion model puts it at each sample. :func:`assess_encounters` flies many encounters with
:func:`~ccm_opt.sim.replay.simulate_batch` and tabulates both flights of each, with the NMAC
the law induced, and the flights that failed counted, never dropped.

Conventions of :mod:`ccm_opt.models.well_clear`: ``r = p_intruder - p_own`` and
``v = v_own - v_intruder`` (NED, SI units), so that the separation evolves as ``r - v t``.
"""

from __future__ import annotations

import dataclasses
import html
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..._validation import check_choice, check_instance, real_number
from ...errors import InvalidParameterError
from ...models.hermite import hermite_interpolant
from ...models.well_clear import (
    DO365_PHASE1,
    NMAC_THRESHOLDS,
    NMACThresholds,
    WellClearThresholds,
    loss_of_well_clear,
)
from ...models.well_clear import nmac as nmac_indicator
from ...sim.guidance.planar import MANEUVERS
from ...sim.obstacles import next_prediction_change
from ...sim.replay import MAX_SAMPLES, default_t_final, simulate_batch
from ...sim.replay.batch import ENGINES
from ...sim.scenario import Scenario, resolve_radius
from ...sim.trajectory import CONTACT_TOL, FlightPath

__all__ = [
    "FAILED_STATUSES",
    "EncounterAssessment",
    "EncounterMetrics",
    "StraightFlight",
    "assess_encounters",
    "encounter_metrics",
    "nmac_margin",
    "unmitigated_flight",
]

FAILED_STATUSES = ("Integrator_Failed", "Guidance_Stalled")
"""The statuses of a flight that failed: the replay stopped before ``t_final`` and its samples
end there (:data:`~ccm_opt.sim.trajectory.STATUSES`)."""

_STRAIGHT_TOL = 1e-9
"""Relative tolerance of "straight": a step whose relative velocity at both ends is its chord's
velocity to this fraction of the speeds is measured by the closed form alone."""

_ZOOMS, _GRID = 8, 33  # a curving step's least distance: 8 zooms of a 33-point grid
_BISECTIONS = 60  # a loss of well-clear's entry or exit: the step halved 60 times


@dataclass(frozen=True, eq=False, repr=False)
class StraightFlight:
    """The own vehicle's straight flight at its initial velocity: no law, the baseline.

    Attributes
    ----------
    scenario : Scenario
        The encounter (its radius resolved, :func:`~ccm_opt.sim.scenario.resolve_radius`).
    t : ndarray (N,)
        Sample times [s], increasing from 0 to ``t_final``.
    position, velocity : ndarray (N, 3)
        NED position ``start + velocity t`` [m] and the constant velocity [m/s].
    status : str, default "ok"
        A straight flight always completes.
    events : tuple, default ()
        No guidance, no switch.
    """

    scenario: Scenario
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    status: str = "ok"
    events: tuple = ()

    def __repr__(self) -> str:
        return (
            f"<StraightFlight {len(self.t)} samples, t = 0 .. {self.t[-1]:.6g} s, "
            f"V {self.scenario.speed:.6g} m/s>"
        )

    def to_dataframe(self) -> pd.DataFrame:
        """The samples: ``t, north, east, down, v_north, v_east, v_down``."""
        names = ("north", "east", "down")
        data = {"t": self.t}
        data |= {n: self.position[:, k] for k, n in enumerate(names)}
        data |= {f"v_{n}": self.velocity[:, k] for k, n in enumerate(names)}
        return pd.DataFrame(data)


def _single(name: str, scenario) -> Scenario:
    """``scenario`` if it is a Scenario of one obstacle, else raise naming ``name``."""
    check_instance(name, scenario, Scenario, "a Scenario")
    if scenario.obstacle is None:
        raise InvalidParameterError(
            name,
            scenario,
            f"is a field of {scenario.obstacle_count} obstacles: the "
            "encounter metrics measure one intruder",
        )
    return scenario


def unmitigated_flight(
    scenario: Scenario, t_final: float | None = None, dt: float = 0.01
) -> StraightFlight:
    """The straight flight of an encounter at its initial velocity: the unequipped baseline.

    Parameters
    ----------
    scenario : Scenario
        The encounter (one obstacle, static or moving).
    t_final : float, optional
        End time [s]; default :func:`~ccm_opt.sim.replay.default_t_final`, which covers the
        closest approach of the commanded line.
    dt : float, default 0.01
        Sample step [s].

    Returns
    -------
    StraightFlight
        Samples at ``0, dt, 2 dt, ...``, at ``t_final`` and at every time in between at which
        the intruder's straight prediction can change (a
        :class:`~ccm_opt.sim.obstacles.Track`'s waypoint times,
        :func:`~ccm_opt.sim.obstacles.next_prediction_change`), so that the relative motion
        is straight between samples for the built-in motion models.

    Raises
    ------
    InvalidParameterError
        For a scenario that is not a Scenario or holds several obstacles, a ``t_final`` or
        ``dt`` not finite and positive, or more samples than
        :data:`~ccm_opt.sim.replay.MAX_SAMPLES`.

    Notes
    -----
    ``p(t) = p_0 + v_0 t``, ``v(t) = v_0``: the commanded line flown with no avoidance, the
    flight an unequipped aircraft makes in the same encounter.

    Examples
    --------
    >>> from ccm_opt.studies.encounters import intruder_scenario
    >>> from ccm_opt.studies.safety.measurement import unmitigated_flight
    >>> flight = unmitigated_flight(intruder_scenario("head-on", 25.0), t_final=10.0, dt=0.5)
    >>> len(flight.t), flight.position[-1].tolist()
    (21, [750.0, 0.0, 0.0])
    """
    scenario = _single("scenario", scenario)
    dt = real_number("dt", dt, positive=True)
    t_final = real_number("t_final", t_final, positive=True, allow_none=True)
    scenario = resolve_radius(scenario)
    if t_final is None:
        t_final = default_t_final(scenario)
    count = math.floor(t_final / dt) + 2
    if count > MAX_SAMPLES:
        raise InvalidParameterError(
            "dt",
            dt,
            f"gives {count:,} samples up to t_final={t_final:g} s, more than {MAX_SAMPLES:,}",
        )
    grid = np.arange(count - 1) * dt
    changes, now = [], 0.0
    motion = scenario.obstacle.motion
    while len(changes) < MAX_SAMPLES:
        now = next_prediction_change(motion, now, t_final)
        if now >= t_final:
            break
        changes.append(now)
    t = np.unique(np.concatenate([grid[grid < t_final], changes, [t_final]]))
    v0 = np.asarray(scenario.velocity, dtype=float)
    position = np.asarray(scenario.start, dtype=float) + np.multiply.outer(t, v0)
    velocity = np.broadcast_to(v0, position.shape).copy()
    return StraightFlight(scenario, t, position, velocity)


@dataclass(frozen=True)
class EncounterMetrics:
    """The safety metrics of one flight of an encounter.

    Attributes
    ----------
    status : str
        The flight's status (:data:`~ccm_opt.sim.trajectory.STATUSES`; ``"ok"`` for a
        straight flight).
    failed : bool
        Whether the flight failed (:data:`FAILED_STATUSES`): its samples, and so every metric
        here, end where the replay stopped.
    nmac : bool
        Whether the separation came within the NMAC cylinder (horizontally below its radius
        and vertically below its half-height at once), between samples too.
    nmac_time : float
        The first instant of the NMAC [s] (NaN without one).
    nmac_horizontal_separation : float
        The least horizontal separation while vertically within the cylinder's half-height
        [m] (inf when never): below the radius exactly when there is an NMAC.
    nmac_vertical_separation : float
        The least vertical separation while horizontally within the cylinder's radius [m]
        (inf when never): below the half-height exactly when there is an NMAC.
    loss_of_well_clear : bool
        Whether DO-365 well-clear was lost at any sample
        (:data:`~ccm_opt.models.well_clear.loss_of_well_clear`).
    loss_of_well_clear_time : float
        Its first time [s], located between samples (NaN without a loss).
    loss_of_well_clear_duration : float
        The total time it was lost [s] (0 without a loss).
    min_distance : float
        The least 3-D distance to the intruder's centre, between samples too [m].
    min_distance_time : float
        When [s].
    r_sphere : float
        The avoidance sphere's radius [m].
    sphere_violated : bool
        Whether ``min_distance`` is below ``r_sphere`` by more than
        :data:`~ccm_opt.sim.trajectory.CONTACT_TOL` of it (the replay's own test).
    sphere_violation_depth : float
        ``max(r_sphere - min_distance, 0)`` [m].
    maneuver_time : float
        The time of the first guidance event that starts a maneuver (a switch out of cruise,
        region 0, into another region) [s]; NaN when none (a straight flight, a path found
        clear).
    t_end : float
        The last sample's time [s].
    """

    status: str
    failed: bool
    nmac: bool
    nmac_time: float
    nmac_horizontal_separation: float
    nmac_vertical_separation: float
    loss_of_well_clear: bool
    loss_of_well_clear_time: float
    loss_of_well_clear_duration: float
    min_distance: float
    min_distance_time: float
    r_sphere: float
    sphere_violated: bool
    sphere_violation_depth: float
    maneuver_time: float
    t_end: float

    def to_dict(self) -> dict:
        """The metrics by name."""
        return dataclasses.asdict(self)

    def _repr_html_(self) -> str:
        rows = "".join(
            f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
            f"<td style='text-align:left'>{html.escape(str(v))}</td></tr>"
            for k, v in self.to_dict().items()
        )
        return f"<b>EncounterMetrics</b><table>{rows}</table>"


def _same_encounter(scenario: Scenario, trajectory) -> None:
    """Raise unless ``trajectory`` is a flight of ``scenario``'s encounter."""
    if not isinstance(trajectory, FlightPath | StraightFlight):
        raise InvalidParameterError(
            "trajectory",
            trajectory,
            "must be a Trajectory (simulate) or a StraightFlight (unmitigated_flight)",
        )
    flown = trajectory.scenario
    same = (
        flown.start == scenario.start
        and flown.velocity == scenario.velocity
        and flown.obstacle == scenario.obstacle
    )
    if not same:
        raise InvalidParameterError(
            "trajectory",
            trajectory,
            "is not a flight of this scenario (its start, velocity or obstacle differ)",
        )
    if len(trajectory.t) == 0:
        raise InvalidParameterError("trajectory", trajectory, "has no samples")


def _relative(obstacle, t, position, velocity) -> tuple[np.ndarray, np.ndarray]:
    """``r = c(t) - p`` and ``v = v_own - u(t)`` at the samples."""
    return obstacle.position(t) - position, velocity - obstacle.velocity(t)


def _relative_track(obstacle, flight):
    """A flight's sample times ``t``, :func:`_relative` at them, and which steps curve
    (:func:`_curving`)."""
    t = np.asarray(flight.t, dtype=float)
    r, v = _relative(obstacle, t, flight.position, flight.velocity)
    curving = _curving(t, r, v) if len(t) > 1 else np.zeros(0, dtype=bool)
    return t, r, v, curving


def _segment_least(r0: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The least ``|r0 + u d|`` over ``u`` in [0, 1], row-wise, and its ``u``."""
    dd = np.einsum("ij,ij->i", d, d)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = -np.einsum("ij,ij->i", r0, d) / dd
    u = np.clip(np.where(dd > 0, u, 0.0), 0.0, 1.0)
    gap = r0 + u[:, None] * d
    return np.sqrt(np.einsum("ij,ij->i", gap, gap)), u


def _curving(t, r, v) -> np.ndarray:
    """Whether each step's relative motion departs from its chord (ends' velocities differ
    from the chord's by more than :data:`_STRAIGHT_TOL` of the speeds)."""
    h = np.diff(t)
    with np.errstate(invalid="ignore", divide="ignore"):
        chord = -np.diff(r, axis=0) / h[:, None]  # r' = -v on a straight step
    scale = np.linalg.norm(v[:-1], axis=1) + np.linalg.norm(v[1:], axis=1) + 1e-300
    off = np.maximum(np.linalg.norm(v[:-1] - chord, axis=1), np.linalg.norm(v[1:] - chord, axis=1))
    return (h > 0) & ~(off <= _STRAIGHT_TOL * scale)


def _own_state(flight, k: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The own position and velocity at ``t_k + s h_k`` by cubic Hermite of the samples."""
    t, p, v = flight.t, flight.position, flight.velocity
    h = (t[k + 1] - t[k])[..., None]
    p0, p1, v0, v1 = p[k], p[k + 1], v[k], v[k + 1]
    sc = s[..., None]
    pos = hermite_interpolant(p0, v0, p1, v1, h, sc)
    # the interpolant's derivative in time
    dh00, dh10 = 6 * sc**2 - 6 * sc, 3 * sc**2 - 4 * sc + 1
    dh11 = 3 * sc**2 - 2 * sc
    with np.errstate(invalid="ignore", divide="ignore"):
        vel = dh00 * (p0 - p1) / h + dh10 * v0 + dh11 * v1
    return pos, np.where(h > 0, vel, v0)


def _distance(gap: np.ndarray) -> np.ndarray:
    """``|gap|`` over the last axis."""
    return np.sqrt(np.einsum("...i,...i->...", gap, gap))


def _zoomed_least(flight, obstacle, steps: np.ndarray, measure=_distance):
    """The least ``measure`` of the relative position on curving steps, the own path
    interpolated by cubic Hermite and the intruder where its model puts it, by zooming on a
    grid; and where."""
    t = flight.t
    lo, hi = np.zeros(len(steps)), np.ones(len(steps))
    rows = np.arange(len(steps))
    least, when = np.full(len(steps), math.inf), t[steps].astype(float)
    h = t[steps + 1] - t[steps]
    for _ in range(_ZOOMS):
        s = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, _GRID)
        times = t[steps][:, None] + s * h[:, None]
        pos, _ = _own_state(flight, np.broadcast_to(steps[:, None], s.shape), s)
        value = measure(obstacle.position(times) - pos)
        i = np.argmin(value, axis=1)
        better = value[rows, i] < least
        least = np.where(better, value[rows, i], least)
        when = np.where(better, times[rows, i], when)
        width = (hi - lo) / (_GRID - 1)
        lo, hi = np.maximum(0.0, s[rows, i] - width), np.minimum(1.0, s[rows, i] + width)
    return least, when


def _candidates(chord, curving, j: int, n: int) -> np.ndarray:
    """The curving steps to measure on the path: the one of least chord value and the two
    beside the least sample ``j``."""
    near = {int(np.argmin(np.where(curving, chord, math.inf))), j - 1, j}
    return np.array(sorted(k for k in near if 0 <= k < n - 1 and curving[k]), dtype=int)


def _least_distance(flight, obstacle, r, curving) -> tuple[float, float]:
    """The least 3-D distance to the intruder's centre and its time, between samples too."""
    t = flight.t
    dist = _distance(r)
    j = int(np.argmin(dist))
    least, when = float(dist[j]), float(t[j])
    if len(t) < 2:
        return least, when
    chord, u = _segment_least(r[:-1], np.diff(r, axis=0))
    straight = ~curving
    if np.any(straight):
        k = int(np.flatnonzero(straight)[np.argmin(chord[straight])])
        if chord[k] < least:
            least, when = float(chord[k]), float(t[k] + u[k] * (t[k + 1] - t[k]))
    # a curving step's chord cuts inside its arc: measured on the interpolated path instead
    steps = _candidates(chord, curving, j, len(t))
    if steps.size:
        d, tk = _zoomed_least(flight, obstacle, steps)
        i = int(np.argmin(d))
        if d[i] < least:
            least, when = float(d[i]), float(tk[i])
    return least, when


def _below(z0: np.ndarray, dz: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
    """The open interval of ``u`` where ``|z0 + u dz| < bound`` (empty as ``lo >= hi``)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        a, b = (-bound - z0) / dz, (bound - z0) / dz
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    inside = np.abs(z0) < bound
    lo = np.where(dz != 0, lo, np.where(inside, -math.inf, math.inf))
    hi = np.where(dz != 0, hi, np.where(inside, math.inf, -math.inf))
    return lo, hi


def _within(rh: np.ndarray, dh: np.ndarray, bound: float) -> tuple[np.ndarray, np.ndarray]:
    """The open interval of ``u`` where ``|rh + u dh| < bound`` (empty as ``lo >= hi``)."""
    a = np.einsum("ij,ij->i", dh, dh)
    b = np.einsum("ij,ij->i", rh, dh)
    c = np.einsum("ij,ij->i", rh, rh) - bound**2
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    q = -(b + np.where(b >= 0, root, -root))  # the roots q / a and c / q, without cancelling
    with np.errstate(invalid="ignore", divide="ignore"):
        u1, u2 = q / a, c / q
    u1, u2 = np.where(q != 0, u1, 0.0), np.where(q != 0, u2, 0.0)
    lo, hi = np.minimum(u1, u2), np.maximum(u1, u2)
    some = (a > 0) & (disc > 0)
    lo = np.where(some, lo, np.where((a == 0) & (c < 0), -math.inf, math.inf))
    hi = np.where(some, hi, np.where((a == 0) & (c < 0), math.inf, -math.inf))
    return lo, hi


def _meets(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether the open interval ``(lo, hi)`` meets [0, 1]."""
    return (lo < hi) & (lo < 1.0) & (hi > 0.0)


def _nmac(flight, obstacle, r, curving, thresholds: NMACThresholds):
    """NMAC, its first time, and the least horizontal and vertical separations at it."""
    t = flight.t
    horizontal, vertical = thresholds.horizontal, thresholds.vertical
    at_samples = np.asarray(nmac_indicator(r, horizontal, vertical), dtype=float).reshape(-1)
    sep_h, sep_v = np.hypot(r[:, 0], r[:, 1]), np.abs(r[:, 2])
    # at the samples: the separation on each axis where the other is within its bound
    cond_h = np.where(sep_v < vertical, sep_h, math.inf)
    cond_v = np.where(sep_h < horizontal, sep_v, math.inf)
    best_h, best_v = float(cond_h.min()), float(cond_v.min())
    first, when_h = math.inf, math.nan
    if np.any(at_samples > 0):
        first = float(t[np.argmax(at_samples > 0)])
    if len(t) > 1:
        r0, d = r[:-1], np.diff(r, axis=0)
        vlo, vhi = _below(r0[:, 2], d[:, 2], vertical)
        hlo, hhi = _within(r0[:, :2], d[:, :2], horizontal)
        lo, hi = np.maximum(vlo, hlo), np.minimum(vhi, hhi)
        both = _meets(lo, hi)
        if np.any(both):
            k = int(np.argmax(both))
            first = min(first, float(t[k] + max(lo[k], 0.0) * (t[k + 1] - t[k])))
        step_h = np.full(len(d), math.inf)
        vert = _meets(vlo, vhi)  # the horizontal separation least where vertically within
        if np.any(vert):
            a, b = np.clip(vlo[vert], 0, 1), np.clip(vhi[vert], 0, 1)
            rh, dh = r0[vert, :2], d[vert, :2]
            dd = np.einsum("ij,ij->i", dh, dh)
            with np.errstate(invalid="ignore", divide="ignore"):
                u = -np.einsum("ij,ij->i", rh, dh) / dd
            u = np.clip(np.where(dd > 0, u, a), a, b)  # the parabola's vertex, clipped
            step_h[vert] = np.hypot(*(rh + u[:, None] * dh).T)
        step_v = np.full(len(d), math.inf)
        hor = _meets(hlo, hhi)  # the vertical separation least where horizontally within
        if np.any(hor):
            a, b = np.clip(hlo[hor], 0, 1), np.clip(hhi[hor], 0, 1)
            za, zb = r0[hor, 2] + a * d[hor, 2], r0[hor, 2] + b * d[hor, 2]
            step_v[hor] = np.where(za * zb <= 0, 0.0, np.minimum(abs(za), abs(zb)))
        straight = ~curving
        if np.any(straight):
            best_h = min(best_h, float(step_h[straight].min()))
            best_v = min(best_v, float(step_v[straight].min()))
        # the curving steps where the chord's least is: measured on the interpolated path
        steps = _candidates(step_h, curving, int(np.argmin(cond_h)), len(t))
        if steps.size:
            value, when = _zoomed_least(
                flight,
                obstacle,
                steps,
                lambda g: np.where(
                    np.abs(g[..., 2]) < vertical, np.hypot(g[..., 0], g[..., 1]), math.inf
                ),
            )
            i = int(np.argmin(value))
            if value[i] < best_h:
                best_h, when_h = float(value[i]), float(when[i])
        steps = _candidates(step_v, curving, int(np.argmin(cond_v)), len(t))
        if steps.size:
            value, _ = _zoomed_least(
                flight,
                obstacle,
                steps,
                lambda g: np.where(
                    np.hypot(g[..., 0], g[..., 1]) < horizontal, np.abs(g[..., 2]), math.inf
                ),
            )
            best_v = min(best_v, float(value.min()))
    found = bool(best_h < horizontal)
    if found and not math.isfinite(first):  # on a curving step the chord missed it
        first = when_h
    return found, (first if found else math.nan), best_h, best_v


def _cylinder_measure(g: np.ndarray, thresholds: NMACThresholds) -> np.ndarray:
    """``max(|g_h| / H, |g_z| / V)`` over the last axis: below 1 inside the NMAC cylinder."""
    horizontal = np.hypot(g[..., 0], g[..., 1]) / thresholds.horizontal
    return np.maximum(horizontal, np.abs(g[..., 2]) / thresholds.vertical)


def _straight_cylinder_least(r0: np.ndarray, d: np.ndarray, thresholds) -> np.ndarray:
    """The least :func:`_cylinder_measure` of ``r0 + u d`` over ``u`` in [0, 1], row-wise:
    exact, at an end, at the least of either term, or where the two terms cross."""
    big_h, big_v = thresholds.horizontal, thresholds.vertical
    rh, dh, z0, dz = r0[:, :2], d[:, :2], r0[:, 2], d[:, 2]
    dd = np.einsum("ij,ij->i", dh, dh)
    with np.errstate(invalid="ignore", divide="ignore"):
        u_h = np.where(dd > 0, -np.einsum("ij,ij->i", rh, dh) / dd, 0.0)
        u_z = np.where(dz != 0, -z0 / dz, 0.0)
        # the crossing |rh + u dh|^2 / H^2 = (z0 + u dz)^2 / V^2: a u^2 + 2 b u + c = 0
        a = dd / big_h**2 - dz**2 / big_v**2
        b = np.einsum("ij,ij->i", rh, dh) / big_h**2 - z0 * dz / big_v**2
        c = np.einsum("ij,ij->i", rh, rh) / big_h**2 - z0**2 / big_v**2
        root = np.sqrt(np.maximum(b * b - a * c, 0.0))
        crossing = b * b - a * c >= 0
        linear = np.where(b != 0, -c / (2 * b), 0.0)
        u_1 = np.where(a != 0, (-b + root) / a, linear)
        u_2 = np.where(a != 0, (-b - root) / a, linear)
    trial = np.stack([np.zeros_like(z0), np.ones_like(z0), u_h, u_z, u_1, u_2])
    trial[4:] = np.where(crossing, trial[4:], 0.0)
    trial = np.clip(np.where(np.isnan(trial), 0.0, trial), 0.0, 1.0)  # inf clips to an end
    return _cylinder_measure(r0 + trial[..., None] * d, thresholds).min(axis=0)


def nmac_margin(scenario, trajectory, *, nmac: NMACThresholds = NMAC_THRESHOLDS) -> float:
    """How far a flight stays from the NMAC cylinder, in units of the cylinder: below 0 in it.

    Parameters
    ----------
    scenario : Scenario
        The encounter (one obstacle), as :func:`encounter_metrics` takes it.
    trajectory : Trajectory or StraightFlight
        A flight of it.
    nmac : NMACThresholds, default NMAC_THRESHOLDS
        The cylinder's radius ``H`` and half-height ``V`` [m].

    Returns
    -------
    float
        ``m = min_t max(|r_h(t)| / H, |r_z(t)| / V) - 1``: negative exactly when the flight
        has an NMAC (``encounter_metrics(...).nmac``), and otherwise how many cylinder sizes
        it kept, the larger of the horizontal and vertical ones. A continuous score for the
        rare-event estimators, whose event is ``m <= 0``
        (:func:`~ccm_opt.studies.safety.encounter_scores.encounter_score`).

    Raises
    ------
    InvalidParameterError
        As :func:`encounter_metrics`.

    Notes
    -----
    ``r(t)`` is the intruder's position less the own one, ``r_h`` its horizontal part. The
    NMAC is ``|r_h| < H`` and ``|r_z| < V`` at once, that is ``g(t) = max(|r_h| / H,
    |r_z| / V) < 1``, so ``m < 0`` is the NMAC itself. ``g`` is taken at the samples, and
    between them:

    - on a straight step (``r = r_0 + u d``, ``u`` in [0, 1]) exactly: both terms are convex
      in ``u``, so the least of their maximum is at an end, at the least of one term where it
      is the larger, or where the two are equal, the roots of
      ``|r_h0 + u d_h|^2 / H^2 = (z_0 + u d_z)^2 / V^2``; every such ``u`` is tried;
    - on a curving step (the law's turn) on the interpolated path, zooming on a grid, as
      :func:`encounter_metrics` measures the least distance.

    Examples
    --------
    >>> from ccm_opt.studies.encounters import intruder_scenario
    >>> from ccm_opt.studies.safety.measurement import nmac_margin, unmitigated_flight
    >>> s = intruder_scenario("head-on", 25.0, miss=304.8)   # 1000 ft abeam, level
    >>> round(nmac_margin(s, unmitigated_flight(s, dt=0.1)), 9)   # two NMAC radii: 1 kept
    1.0
    """
    scenario = _single("scenario", scenario)
    check_instance("nmac", nmac, NMACThresholds, "an NMACThresholds")
    _same_encounter(scenario, trajectory)
    obstacle = scenario.obstacle
    t, r, _, curving = _relative_track(obstacle, trajectory)
    at = _cylinder_measure(r, nmac)
    best, j = float(at.min()), int(np.argmin(at))
    if len(t) > 1:
        step = _straight_cylinder_least(r[:-1], np.diff(r, axis=0), nmac)
        if np.any(~curving):
            best = min(best, float(step[~curving].min()))
        steps = _candidates(step, curving, j, len(t))
        if steps.size:
            value, _ = _zoomed_least(
                trajectory, obstacle, steps, lambda g: _cylinder_measure(g, nmac)
            )
            best = min(best, float(value.min()))
    return best - 1.0


def _well_clear(flight, obstacle, r, v, thresholds: WellClearThresholds):
    """Loss of well-clear at the samples, its first time and its duration, the entries and
    exits located between samples by bisection."""
    t = flight.t
    args = dataclasses.astuple(thresholds)

    def lost(rr, vv):
        return np.asarray(loss_of_well_clear(rr, vv, *args)[0], dtype=float).reshape(-1) > 0

    at = lost(r, v)
    if not np.any(at):
        return False, math.nan, 0.0
    if len(t) < 2:
        return True, float(t[0]), 0.0
    k = np.flatnonzero(at[:-1] != at[1:])
    h = t[k + 1] - t[k]
    crossing = t[k].astype(float)
    timed = h > 0
    if np.any(timed):
        steps = k[timed]
        lo, hi = np.zeros(steps.size), np.ones(steps.size)
        start = at[steps]
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            pos, vel = _own_state(flight, steps, mid)
            times = t[steps] + mid * h[timed]
            now = lost(*_relative(obstacle, times, pos, vel))
            same = now == start
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        crossing[timed] = t[steps] + 0.5 * (lo + hi) * h[timed]
    entering = ~at[k]
    # the lost intervals: from the start (or an entry) to an exit (or the end)
    starts = ([float(t[0])] if at[0] else []) + crossing[entering].tolist()
    ends = crossing[~entering].tolist() + ([float(t[-1])] if at[-1] else [])
    duration = float(sum(b - a for a, b in zip(starts, ends, strict=True)))
    return True, starts[0], duration


def _maneuver_time(events) -> float:
    """The first switch out of cruise into another region (NaN when none)."""
    return next(
        (float(e.time) for e in events if e.region_from == 0 and e.region_to != 0), math.nan
    )


def _check_thresholds(nmac, well_clear) -> None:
    check_instance("nmac", nmac, NMACThresholds, "NMACThresholds (e.g. NMAC_THRESHOLDS)")
    check_instance(
        "well_clear", well_clear, WellClearThresholds, "WellClearThresholds (e.g. DO365_PHASE1)"
    )


def encounter_metrics(
    scenario: Scenario,
    trajectory,
    *,
    nmac: NMACThresholds = NMAC_THRESHOLDS,
    well_clear: WellClearThresholds = DO365_PHASE1,
) -> EncounterMetrics:
    """NMAC, loss of well-clear, closest approach and sphere of one flight of an encounter.

    Parameters
    ----------
    scenario : Scenario
        The encounter (one obstacle, static or moving: the intruder).
    trajectory : Trajectory or StraightFlight
        A flight of it: the law flown (:func:`~ccm_opt.sim.replay.simulate`) or the
        unmitigated straight flight (:func:`unmitigated_flight`).
    nmac : NMACThresholds, default NMAC_THRESHOLDS
        The NMAC cylinder (500 ft, 100 ft), in metres.
    well_clear : WellClearThresholds, default DO365_PHASE1
        The well-clear thresholds, in metres and seconds.

    Returns
    -------
    EncounterMetrics

    Raises
    ------
    InvalidParameterError
        For a scenario that is not a Scenario of one obstacle, a trajectory that is not a
        flight of it (another start, velocity or obstacle) or has no samples, or thresholds
        that are not :class:`~ccm_opt.models.well_clear.NMACThresholds` and
        :class:`~ccm_opt.models.well_clear.WellClearThresholds` (which refuse negative or
        non-finite values when made).

    Notes
    -----
    At each sample ``r = c(t) - p`` and ``v = p' - c'(t)``, the intruder's centre ``c`` and
    velocity from the scenario's obstacle motion.

    *Between samples.* On a step from ``t_k`` to ``t_{k+1} = t_k + h`` along which the
    relative motion is straight, ``s(tau) = r_k - w tau`` with ``w = (r_k - r_{k+1}) / h``
    (the relative velocity). ``|s|**2 = |r_k|**2 - 2 (r_k . w) tau + |w|**2 tau**2`` is a
    convex parabola, least at ``tau* = (r_k . w) / |w|**2`` (the unbounded time of closest
    approach); clipped to ``[0, h]`` it gives the least separation on the step,
    ``|r_k - w clip(tau*, 0, h)|``, exact, whatever the sampling: a closest approach
    between two samples is not missed. A step is straight when the relative velocities at
    both its ends equal ``w`` (to a relative 1e-9: the straight flight against a static,
    constant-velocity or :class:`~ccm_opt.sim.obstacles.Track` intruder between its
    waypoints). The least distance is the least over every straight step and, on the curving
    steps beside the least sample and the one of least chord, the least of the own path
    interpolated by cubic Hermite (error ``O(h**4)``) against the intruder where its model
    puts it, by eight zooms of a 33-point grid: a chord cuts inside an arc by
    ``h**2 |a| / 8`` and would report a sphere entered that the flight kept.

    *NMAC* (:data:`~ccm_opt.models.well_clear.nmac`): ``|s_h| < H`` and ``|s_d| < Z`` at
    once. On each step's chord ``s = r_k + u d`` (``u`` in [0, 1]) the vertical condition
    holds on an open interval of ``u`` (``|z_k + u d_z| < Z``, linear), the horizontal one on
    another (``|d_h|**2 u**2 + 2 (r_h . d_h) u + |r_h|**2 - H**2 < 0``, between the roots of
    a quadratic); an NMAC is the two meeting within [0, 1], its first time the start of their
    meeting. The reported separations are the least of ``|s_h|`` over the vertical interval
    (the parabola's vertex clipped to it) and of ``|s_d|`` over the horizontal one, each below
    its threshold exactly when there is an NMAC. Exact on straight steps; on a curving one the
    chord is within ``h**2 |a| / 8`` of the path.

    *Loss of well-clear* (:data:`~ccm_opt.models.well_clear.loss_of_well_clear`, DO-365:
    horizontally ``|s_h| <= DTHR`` or ``0 <= tau_mod <= TAUMOD`` with ``HMD <= HMD*``,
    vertically ``|s_d| <= ZTHR`` or ``0 <= t_coa <= TCOA``, both at once) is evaluated at the
    samples; where it changes between two samples the change is located by bisecting the
    step 60 times, the relative state there from the Hermite own path and the intruder's
    model (exact for straight motion). Its duration is the total time of the lost intervals;
    a loss that starts and ends between two samples is not seen (the step bounds it).

    Examples
    --------
    >>> from ccm_opt.models.well_clear import WellClearThresholds
    >>> from ccm_opt.studies.encounters import intruder_scenario
    >>> from ccm_opt.studies.safety.measurement import (
    ...     encounter_metrics, unmitigated_flight)
    >>> s = intruder_scenario("head-on", 25.0, miss=100.0)
    >>> m = encounter_metrics(s, unmitigated_flight(s, dt=0.1))
    >>> m.nmac, round(m.min_distance, 9), round(m.min_distance_time, 9), m.sphere_violated
    (True, 100.0, 7.5, True)
    >>> small = WellClearThresholds(dthr=200, dmod=200, taumod=2, hmd_star=200, zthr=50)
    >>> m = encounter_metrics(s, unmitigated_flight(s, dt=0.1), well_clear=small)
    >>> round(m.loss_of_well_clear_time, 6), round(m.loss_of_well_clear_duration, 6)
    (4.5, 4.732051)
    """
    scenario = _single("scenario", scenario)
    _check_thresholds(nmac, well_clear)
    _same_encounter(scenario, trajectory)
    obstacle = scenario.obstacle
    t, r, v, curving = _relative_track(obstacle, trajectory)
    least, when = _least_distance(trajectory, obstacle, r, curving)
    found, t_nmac, sep_h, sep_v = _nmac(trajectory, obstacle, r, curving, nmac)
    lost, t_lost, duration = _well_clear(trajectory, obstacle, r, v, well_clear)
    r_sphere = float(resolve_radius(trajectory.scenario).r_sphere)  # as flown
    status = str(trajectory.status)
    return EncounterMetrics(
        status=status,
        failed=status in FAILED_STATUSES,
        nmac=found,
        nmac_time=t_nmac,
        nmac_horizontal_separation=sep_h,
        nmac_vertical_separation=sep_v,
        loss_of_well_clear=lost,
        loss_of_well_clear_time=t_lost,
        loss_of_well_clear_duration=duration,
        min_distance=least,
        min_distance_time=when,
        r_sphere=r_sphere,
        sphere_violated=bool(least < r_sphere * (1.0 - CONTACT_TOL)),
        sphere_violation_depth=max(r_sphere - least, 0.0),
        maneuver_time=_maneuver_time(trajectory.events),
        t_end=float(t[-1]),
    )


_COUNTED = (
    "failed",
    "nmac",
    "unmitigated_nmac",
    "induced_nmac",
    "resolved_nmac",
    "loss_of_well_clear",
    "unmitigated_loss_of_well_clear",
    "sphere_violated",
    "unmitigated_sphere_violated",
)


@dataclass(frozen=True)
class EncounterAssessment:
    """Encounters flown with the law and without it: one row each, in input order.

    Attributes
    ----------
    table : pandas.DataFrame
        Columns ``case`` (the input position), ``name`` (the scenario's), ``engine`` (of
        :func:`~ccm_opt.sim.replay.simulate_batch`), ``status`` and ``detail`` (the
        mitigated flight's), ``failed``, every field of :class:`EncounterMetrics` but
        ``status`` and ``failed`` for the mitigated flight, the same prefixed
        ``unmitigated_`` for the straight flight, ``induced_nmac`` (an NMAC mitigated that
        was none unmitigated) and ``resolved_nmac`` (an NMAC unmitigated that the complete
        mitigated flight, not failed, avoided).
    nmac : NMACThresholds
        The NMAC thresholds used.
    well_clear : WellClearThresholds
        The well-clear thresholds used.
    """

    table: pd.DataFrame
    nmac: NMACThresholds
    well_clear: WellClearThresholds

    def __len__(self) -> int:
        return len(self.table)

    def to_dataframe(self) -> pd.DataFrame:
        """The table (a copy)."""
        return self.table.copy()

    def summary(self) -> pd.Series:
        """Counts: ``encounters``, and the encounters ``failed``, with an NMAC mitigated,
        unmitigated, induced and resolved, with well-clear lost each way, with the sphere
        violated each way."""
        counts = {"encounters": len(self.table)}
        counts |= {name: int(self.table[name].sum()) for name in _COUNTED}
        return pd.Series(counts, name="count")

    def _repr_html_(self) -> str:
        counts = ", ".join(f"{k}: {v}" for k, v in self.summary().items())
        head = f"<p><b>EncounterAssessment</b>: {html.escape(counts)}</p>"
        return head + self.table.head(10)._repr_html_()


def assess_encounters(
    scenarios,
    *,
    maneuver: str = "curvature",
    nmac: NMACThresholds = NMAC_THRESHOLDS,
    well_clear: WellClearThresholds = DO365_PHASE1,
    engine: str = "auto",
    t_final: float | None = None,
    dt: float = 0.01,
    transition: str = "heading",
    guidance=None,
) -> EncounterAssessment:
    """Fly encounters with the law and straight, and measure both flights of each.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The encounters (one obstacle each).
    maneuver : {"curvature", "sharp"}, default "curvature"
        The law's maneuver.
    nmac : NMACThresholds, default NMAC_THRESHOLDS
        The NMAC cylinder [m].
    well_clear : WellClearThresholds, default DO365_PHASE1
        The well-clear thresholds [m, s].
    engine : {"auto", "batch", "single"}, default "auto"
        The engine of :func:`~ccm_opt.sim.replay.simulate_batch`.
    t_final : float, optional
        End time of both flights [s]. Default: the law's flight ends where the replay's
        default puts it, and the straight flight at the same time (at
        :func:`~ccm_opt.sim.replay.default_t_final` when the law's flight failed).
    dt : float, default 0.01
        Sample step of both flights [s].
    transition : {"heading", "distance"}, default "heading"
        How region 3 ends.
    guidance : callable, optional
        ``guidance(scenario) -> Guidance``, as :func:`~ccm_opt.sim.replay.simulate_batch`
        takes it; default the law it builds.

    Returns
    -------
    EncounterAssessment
        One row per encounter, in input order; a flight that failed is a row with its status
        and ``failed`` True (its metrics cover the samples flown).

    Raises
    ------
    InvalidParameterError
        Before any flight: an entry that is not a Scenario of one obstacle (naming its
        position, ``scenarios[k]``), thresholds of the wrong type, an unknown maneuver or
        engine, a ``t_final`` or ``dt`` not finite and positive, and as
        :func:`~ccm_opt.sim.replay.simulate_batch` refuses its inputs.

    Notes
    -----
    Each encounter is measured twice by :func:`encounter_metrics`: on the flight of the law
    (``simulate_batch(..., trajectories=True)``) and on :func:`unmitigated_flight`, the own
    vehicle flying its commanded line as if unequipped. ``induced_nmac = nmac and not
    unmitigated_nmac``: the collisions the law makes (the numerator of the induced part of a
    risk ratio); ``resolved_nmac = unmitigated_nmac and not nmac and not failed`` (a flight
    that stopped early has not shown that it keeps clear).

    Examples
    --------
    >>> from ccm_opt.studies.encounters import intruder_scenario
    >>> from ccm_opt.studies.safety.measurement import assess_encounters
    >>> wide = {"r_sphere": 200.0, "detection_distance": 800.0}  # beyond the NMAC's 152 m
    >>> cases = [intruder_scenario("head-on", 25.0, **wide), intruder_scenario("crossing", 25.0)]
    >>> result = assess_encounters(cases)
    >>> result.table[["status", "nmac", "unmitigated_nmac", "induced_nmac"]].values.tolist()
    [['ok', False, True, False], ['ok', True, True, False]]
    >>> result.summary()[["encounters", "failed", "resolved_nmac"]].tolist()
    [2, 0, 1]
    """
    try:
        cases = list(scenarios)
    except TypeError:
        raise InvalidParameterError(
            "scenarios", scenarios, "must be a sequence of Scenario"
        ) from None
    for k, sc in enumerate(cases):
        _single(f"scenarios[{k}]", sc)
    _check_thresholds(nmac, well_clear)
    check_choice("maneuver", maneuver, MANEUVERS)
    check_choice("engine", engine, ENGINES)
    t_final = real_number("t_final", t_final, positive=True, allow_none=True)
    dt = real_number("dt", dt, positive=True)
    flown = simulate_batch(
        cases,
        maneuver,
        t_final,
        dt,
        transition=transition,
        guidance=guidance,
        engine=engine,
        trajectories=True,
        metrics=False,
    )
    rows = []
    for k, (sc, traj) in enumerate(zip(cases, flown.trajectories, strict=True)):
        mitigated = encounter_metrics(sc, traj, nmac=nmac, well_clear=well_clear)
        end = t_final
        if end is None:
            end = default_t_final(traj.scenario) if mitigated.failed else float(traj.t[-1])
        straight = unmitigated_flight(traj.scenario, end, dt)
        baseline = encounter_metrics(sc, straight, nmac=nmac, well_clear=well_clear)
        row = {
            "case": k,
            "name": sc.name,
            "engine": flown.table["engine"].iloc[k],
            "status": mitigated.status,
            "detail": traj.detail,
            "failed": mitigated.failed,
        }
        measured = mitigated.to_dict()
        for name in ("status", "failed"):
            del measured[name]
        row |= measured
        row |= {f"unmitigated_{n}": x for n, x in baseline.to_dict().items() if n != "failed"}
        row["induced_nmac"] = mitigated.nmac and not baseline.nmac
        # a failed flight resolves nothing it did not fly
        row["resolved_nmac"] = baseline.nmac and not mitigated.nmac and not mitigated.failed
        rows.append(row)
    columns = _columns()
    table = pd.DataFrame(rows, columns=columns) if rows else pd.DataFrame(columns=columns)
    return EncounterAssessment(table, nmac, well_clear)


def _columns() -> list[str]:
    """The columns of :attr:`EncounterAssessment.table`, in order."""
    fields = [f.name for f in dataclasses.fields(EncounterMetrics)]
    measured = [n for n in fields if n not in ("status", "failed")]
    unmitigated = [f"unmitigated_{n}" for n in fields if n != "failed"]
    head = ["case", "name", "engine", "status", "detail", "failed"]
    return [*head, *measured, *unmitigated, "induced_nmac", "resolved_nmac"]
