"""The transcription methods: one problem, two solvers behind one interface, chosen by name.

As rockit's transcription methods, a :class:`Transcription` solves one :class:`LocalProblem`
(the along-track transcription of :mod:`~ccm_opt.ocp.transcription`) from a guess, and flies
its solution again (:mod:`~ccm_opt.ocp.reflight`):

- :class:`IpoptTranscription`: the transcription as one NLP for Ipopt
  (:func:`~ccm_opt.ocp.transcription.solve_local`), re-flown by CVODES (the reference);
- :class:`FatropTranscription`: the same problem stage by stage for fatrop
  (:func:`~ccm_opt.ocp.stagewise.solve_stagewise`), a re-solve started from the last
  solution's multipliers, re-flown by RK4 along the track (the fast path).

:data:`TRANSCRIPTIONS` holds them by the name ``optimal_avoidance``'s ``solver`` takes.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol

import numpy as np

from . import reflight
from .stagewise import solve_stagewise
from .transcription import LocalSolution, solve_local

__all__ = [
    "TRANSCRIPTIONS",
    "FatropTranscription",
    "IpoptTranscription",
    "LocalProblem",
    "Transcription",
]


@dataclasses.dataclass(frozen=True, eq=False)
class LocalProblem:
    """One solve's problem in the local frame.

    The parameters of :func:`~ccm_opt.ocp.transcription.solve_local`.

    Attributes
    ----------
    speed : float
        V [m/s].
    a_max : float
        The lateral-acceleration limit [m/s^2] (inf: none).
    obstacle : np.ndarray
        Obstacle center in the local frame [m] (3,), at detection for a moving one.
    obstacle_radius : float
        The radius the clearance samples keep from the center [m]: the obstacle's radius plus the
        clearance margin.
    length : float
        Along-track distance from detection to rejoin, L [m].
    dims : int
        Cross-track components: 1 (in the plane of maneuver) or 2 (3D).
    n_intervals : int
        Mesh intervals.
    clearance_samples : int
        Clearance samples per interval.
    t_max : float
        Upper bound on the maneuver time [s] (inf: none).
    motion : tuple | None
        A moving obstacle's motion in the local frame (``solve_local``'s ``motion``); None at rest.
    """

    speed: float
    a_max: float
    obstacle: np.ndarray
    obstacle_radius: float
    length: float
    dims: int
    n_intervals: int
    clearance_samples: int
    t_max: float
    motion: tuple | None = None


class Transcription(Protocol):
    """What the driver reads of a transcription method."""

    name: str
    """The name ``optimal_avoidance``'s ``solver`` gives it."""
    takes_options: bool
    """Whether it takes solver options (the keyword arguments of ``optimal_avoidance``)."""
    point_mass_only: bool
    """Whether it solves the ideal point mass only (a vehicle model is Ipopt's)."""

    def solve(
        self,
        problem: LocalProblem,
        guess: tuple,
        options: dict,
        progress=None,
        warm: LocalSolution | None = None,
    ) -> LocalSolution:
        """Solve ``problem`` from ``guess`` (``(y, q, u)`` at the nodes), ``warm`` the last
        solution of the same shape (None for the first solve), advancing the tqdm bar
        ``progress`` (or None) by the solver's iterations."""
        ...

    def reflight(self, sol: LocalSolution, frame, origin, speed, center, t0) -> tuple:
        """The solution flown again under its command: the least distance to ``center`` (a
        point, or a function of the time after detection), the end point's distance from
        the rejoin point and the end heading's angle to the commanded direction."""
        ...


class IpoptTranscription:
    """The transcription as one NLP, solved by Ipopt and re-flown by CVODES (the reference).

    Every number as it always was.
    """

    name = "ipopt"
    takes_options = True
    point_mass_only = False

    def solve(
        self,
        problem: LocalProblem,
        guess: tuple,
        options: dict,
        progress=None,
        warm: LocalSolution | None = None,
    ) -> LocalSolution:
        """:func:`~ccm_opt.ocp.transcription.solve_local` of ``problem`` (``warm`` unused: each
        solve starts from ``guess``); Ipopt's iterations advance ``progress`` one by one."""
        p = problem
        return solve_local(
            p.speed,
            p.a_max,
            p.obstacle,
            p.obstacle_radius,
            p.length,
            p.dims,
            guess,
            p.n_intervals,
            p.clearance_samples,
            p.t_max,
            options,
            progress=progress,
            motion=p.motion,
        )

    def reflight(self, sol: LocalSolution, frame, origin, speed, center, t0) -> tuple:
        """:func:`~ccm_opt.ocp.reflight._resimulate` (CVODES, tolerance 1e-11)."""
        return reflight._resimulate(sol, frame, origin, speed, center, t0)


class FatropTranscription:
    """The transcription stage by stage, solved by fatrop and re-flown by RK4 (the fast path).

    The ideal point mass only, without solver options; the re-flight runs along the track.
    """

    name = "fatrop"
    takes_options = False
    point_mass_only = True

    def solve(
        self,
        problem: LocalProblem,
        guess: tuple,
        options: dict,
        progress=None,
        warm: LocalSolution | None = None,
    ) -> LocalSolution:
        """:func:`~ccm_opt.ocp.stagewise.solve_stagewise` of ``problem``, from ``warm``'s
        multipliers when given; its iterations advance ``progress`` after the solve."""
        p = problem
        sol = solve_stagewise(
            p.speed,
            p.a_max,
            p.obstacle,
            p.obstacle_radius,
            p.length,
            p.dims,
            guess,
            p.n_intervals,
            p.clearance_samples,
            p.t_max,
            motion=p.motion,
            warm=warm,
        )
        if progress is not None:
            progress.update(sol.iterations)
        return sol

    def reflight(self, sol: LocalSolution, frame, origin, speed, center, t0) -> tuple:
        """:func:`~ccm_opt.ocp.reflight._resimulate_fast` (RK4 along the track)."""
        return reflight._resimulate_fast(sol, frame, origin, speed, center, t0)


TRANSCRIPTIONS: dict[str, Transcription] = {
    "ipopt": IpoptTranscription(),
    "fatrop": FatropTranscription(),
}
"""The transcription methods by the name ``optimal_avoidance``'s ``solver`` takes (Ipopt the
default)."""
