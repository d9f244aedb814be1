"""Planned paths of the clutter law: the arcs and legs of a maneuver, and the way back.

:class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance` checks each maneuver it could fly
against every obstacle it knows before it flies one. A maneuver is a few circular arcs and
straight legs (:class:`_Piece`): those of a single-obstacle plan (:func:`_plan_pieces`, the
three arcs of Eq. 4.8 or the sharp turn) and those of the return to the commanded line
(:func:`return_path`, :func:`_return_pieces`). The distance from a fixed point to a piece is
exact (the clearance of a static obstacle); a moving one is checked on samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._casadi import doctests
from .planar import planned_path

__all__ = ["return_path"]


def _rotate_in_plane(t, n, angle) -> np.ndarray:
    """The unit vector at ``angle`` from ``t`` towards ``n`` [rad]."""
    return math.cos(angle) * t + math.sin(angle) * n


def return_path(offset, heading, radius) -> tuple[list[tuple[int, float, float]], float]:
    """The two arcs (and, far off, a straight leg) back to the commanded line (planar).

    Parameters
    ----------
    offset : float
        Distance of the vehicle from the commanded line, ``y >= 0`` [m], measured towards a
        side ``n``.
    heading : float
        Angle of the velocity from the commanded direction, positive towards ``n`` (away
        from the line) [rad], in ``(-pi, pi]``.
    radius : float
        Radius of both arcs ``rho`` [m].

    Returns
    -------
    pieces : list of (sign, angle, length)
        Each piece: ``sign`` +1 or -1 for an arc turning the heading up or down (0 for a
        straight leg), the heading at its end [rad] and its length [m].
    psi1 : float
        The heading between the arcs [rad].

    Notes
    -----
    On an arc of radius ``rho`` turning at ``d psi / ds = sigma / rho`` the offset changes
    by ``dy = sin(psi) ds``, so from ``psi_a`` to ``psi_b``
    ``y_b = y_a - (rho / sigma) (cos psi_b - cos psi_a)``. Two arcs, the first turning
    ``sigma`` to ``psi1``, the second ``-sigma`` back to the commanded heading 0, end on the
    line (``y = 0``) when

    ``cos psi1 = (1 + cos psi0) / 2 + sigma y0 / (2 rho)``,

    and the arcs turn the right way when ``sigma psi1 >= 0`` and ``sigma (psi1 - psi0) >= 0``.
    Of the valid ``sigma`` the one that turns less is flown. A valid solution with
    ``|psi1| <= pi / 2`` always exists near the line; farther off (``y0 > rho (1 + cos
    psi0)``) the vehicle turns to ``psi1 = -pi / 2``, flies straight towards the line until
    ``y = rho``, and turns back on the second arc (a Dubins CSC path).

    Examples
    --------
    >>> from ccm_opt.sim.guidance.paths import return_path
    >>> pieces, psi1 = return_path(20.0, 0.0, 50.0)   # cos psi1 = 1 - 20 / 100
    >>> round(psi1, 6), [p[0] for p in pieces]
    (-0.643501, [-1, 1])
    """
    y0, psi0, rho = float(offset), float(heading), float(radius)
    best = None
    for sigma in (-1, +1):
        c = 0.5 * (1.0 + math.cos(psi0)) + sigma * y0 / (2.0 * rho)
        if not -1.0 <= c <= 1.0:
            continue
        psi1 = sigma * math.acos(c)
        if abs(psi1) > math.pi / 2 + 1e-12 or sigma * (psi1 - psi0) < -1e-12:
            continue
        turn = abs(psi1 - psi0) + abs(psi1)
        if best is None or turn < best[0]:
            best = (turn, sigma, psi1)
    if best is not None:
        _, sigma, psi1 = best
        pieces = [
            (sigma, psi1, rho * abs(psi1 - psi0)),
            (-sigma, 0.0, rho * abs(psi1)),
        ]
        return pieces, psi1
    psi1 = -math.pi / 2
    first = 1 if psi0 < psi1 else -1
    y1 = y0 - (rho / first) * (math.cos(psi1) - math.cos(psi0))
    straight = max(y1 - rho, 0.0)
    pieces = [
        (first, psi1, rho * abs(psi1 - psi0)),
        (0, psi1, straight),
        (1, 0.0, rho * math.pi / 2),
    ]
    return pieces, psi1


@dataclass(frozen=True)
class _Piece:
    """A straight leg or a circular arc of a planned path, flown from ``t0`` to ``t1``.

    An arc is ``C + rho (cos(theta) e1 + sin(theta) e2)`` for ``theta`` in ``[0, span]``
    (``e2 = w x e1``, ``w`` the unit axis it turns about); a leg runs from ``start`` to
    ``end`` (``center`` None).
    """

    t0: float
    t1: float
    start: np.ndarray
    end: np.ndarray
    center: np.ndarray | None = None
    radius: float = math.inf
    axis: np.ndarray | None = None
    span: float = 0.0

    def distance(self, point) -> float:
        """Least distance from a fixed point to the piece [m] (exact)."""
        p = np.asarray(point, dtype=float)
        if self.center is None:
            seg = self.end - self.start
            length2 = float(seg @ seg)
            u = 0.0 if length2 == 0.0 else min(max(float((p - self.start) @ seg) / length2, 0), 1)
            return float(np.linalg.norm(self.start + u * seg - p))
        q = p - self.center
        out = float(q @ self.axis)
        qp = q - out * self.axis
        e1 = (self.start - self.center) / self.radius
        e2 = np.cross(self.axis, e1)
        phi = math.atan2(float(qp @ e2), float(qp @ e1)) % (2 * math.pi)
        if phi <= self.span:
            inside = abs(float(np.linalg.norm(qp)) - self.radius)
        else:
            ends = (self.start - self.center, self.end - self.center)
            inside = min(float(np.linalg.norm(qp - e)) for e in ends)
        return math.hypot(inside, out)

    def sample(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """``count + 1`` times and points along the piece, ends included."""
        u = np.linspace(0.0, 1.0, count + 1)
        times = self.t0 + u * (self.t1 - self.t0)
        if self.center is None:
            return times, self.start + np.outer(u, self.end - self.start)
        e1 = (self.start - self.center) / self.radius
        e2 = np.cross(self.axis, e1)
        th = u * self.span
        pts = self.center + self.radius * (np.outer(np.cos(th), e1) + np.outer(np.sin(th), e2))
        return times, pts


def _arc(t0, t1, start, end, center, radius, axis) -> _Piece:
    """The arc about ``center`` from ``start`` to ``end``, turning about ``axis``."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    e1 = (start - center) / radius
    q = end - center
    span = math.atan2(float(q @ np.cross(axis, e1)), float(q @ e1)) % (2 * math.pi)
    if span > 2 * math.pi - 1e-9:  # the end is the start, to rounding
        span = 0.0
    return _Piece(t0, t1, start, end, center, radius, axis, span)


def _plan_pieces(sub, plan, maneuver, time) -> list[_Piece]:
    """The pieces of a single-obstacle plan from ``time`` to its rejoin."""
    bounds = plan.detection_time + np.concatenate([[0.0], np.cumsum(plan.duration)])
    points = planned_path(sub.scenario, plan, bounds, maneuver)[0]
    pieces = []
    for k, law in enumerate(plan.laws):
        t0, t1 = float(bounds[k]), float(bounds[k + 1])
        if t1 <= time:
            continue
        start = points[k]
        if t0 < time:
            start = planned_path(sub.scenario, plan, [time], maneuver)[0][0]
            t0 = time
        omega = np.asarray(law.turn_rate, dtype=float)
        if not math.isfinite(law.radius) or not np.any(omega):
            pieces.append(_Piece(t0, t1, start, points[k + 1]))
        else:
            center = np.asarray(plan.centers[k], dtype=float)
            pieces.append(_arc(t0, t1, start, points[k + 1], center, law.radius, omega))
    return pieces


def _return_pieces(pos, tangent, side, heading, legs, radius, time, speed) -> list[_Piece]:
    """The pieces of a :func:`return_path` from ``pos`` at ``time``."""
    normal = np.cross(tangent, side)  # a positive turn about it takes tangent towards side
    pieces, psi, t = [], float(heading), float(time)
    start = np.asarray(pos, dtype=float)
    for sign, end_heading, length in legs:
        t1 = t + length / speed
        d = _rotate_in_plane(tangent, side, psi)
        if sign == 0 or length == 0.0:
            end = start + length * d
            pieces.append(_Piece(t, t1, start, end))
        else:
            axis = sign * normal
            center = start - radius * np.cross(d, axis)
            e1 = (start - center) / radius
            span = length / radius
            end = center + radius * (math.cos(span) * e1 + math.sin(span) * np.cross(axis, e1))
            pieces.append(_Piece(t, t1, start, end, center, radius, axis, span))
            psi = end_heading
        start, t = end, t1
    return pieces


__test__ = doctests(globals())
