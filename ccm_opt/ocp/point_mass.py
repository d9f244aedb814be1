"""One mesh of the optimal avoidance for the ideal point mass: the transcription solved by a
:class:`~ccm_opt.ocp.methods.Transcription` with its clearance margin brought to the fixed
point, the path flown again and checked (:func:`~ccm_opt.optimal_avoidance`, Notes)."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..errors import InvalidParameterError
from . import margin as _margin
from .initial_guess import _ccm_guess, _cold_guess, _resampled
from .margin import MARGIN_RTOL, _margin_needed, _max_curvature
from .mesh_gap import _MeshEnergy
from .methods import LocalProblem, Transcription
from .optimal_path import _flight_path, _straight_flight_path
from .optimum import VERIFY_RTOL, OptimalAvoidance
from .problem import Encounter, _closest, _relative_pieces, encounter_of
from .transcription import MAX_SLOPE, LocalSolution, path_samples

__all__: list[str] = []

_CURVATURE_SAMPLES = 32  # per interval, where the solution's slope and curvature are read


def _point_mass_avoidance(
    scenario,
    n_intervals,
    warm_start,
    space,
    t_max,
    clearance_samples,
    ccm,
    progress,
    options,
    method: Transcription,
    previous=None,
    full=True,
) -> tuple:
    """One mesh of :func:`~ccm_opt.optimal_avoidance` for the ideal point mass: the
    transcription solved by ``method`` with its margin brought to the fixed point, flown again
    and checked (``progress``: the call's tqdm bar, or None). ``previous``: the local solution
    of another mesh, the guess (resampled on this mesh's nodes) when given. Returns the
    result, without the estimate of the gap, and the local solution; with ``full=False`` (a
    companion mesh, whose energy alone is read) a :class:`_MeshEnergy`, the path neither
    flown again nor checked."""
    r_obs, a_max = scenario.obstacle.radius, scenario.vehicle.a_max
    dims = 1 if space == "plane" else 2
    enc = encounter_of(scenario, ccm)
    guess = _first_guess(enc, ccm, warm_start, r_obs, n_intervals, dims, previous)
    spacing = enc.length / n_intervals / clearance_samples
    if previous is None:  # a first margin from the guess; the fixed point makes the answer
        kappa = _max_curvature(guess[1], guess[2])  # independent of it
        if math.isfinite(a_max):
            kappa = min(kappa, a_max / scenario.speed**2)
        margin = _margin_needed(spacing, guess[1], kappa, r_obs, enc.ratios)
    else:  # what another mesh's solution needs at this spacing: mostly one solve
        _, _, qs, us = path_samples(previous, per_interval=_CURVATURE_SAMPLES)
        margin = _margin_needed(spacing, qs, _max_curvature(qs, us), r_obs, enc.ratios)
        margin *= 1.0 + 0.5 * MARGIN_RTOL
    problem = LocalProblem(
        scenario.speed,
        a_max,
        enc.obstacle,
        r_obs + margin,
        enc.length,
        dims,
        n_intervals,
        clearance_samples,
        t_max,
        enc.motion,
    )
    sol, margin, need, solves, iterations, solve_time = _fixed_point(
        method, problem, r_obs, margin, guess, spacing, enc.ratios, options, progress
    )
    if not full:
        return _MeshEnergy(
            sol.energy if sol.success else math.nan, sol.status, iterations, solve_time
        ), sol
    common = dict(
        ccm=ccm,
        n_intervals=n_intervals,
        warm_start=warm_start,
        iterations=iterations,
        solve_time=solve_time,
        margin=margin,
        margin_needed=need,
        solves=solves,
        stats=sol.stats,
        multipliers=sol.multipliers,
    )
    if not sol.success:
        return _no_path(sol, enc, common), None
    return _judged(sol, scenario, ccm, enc, method, t_max, common), sol


def _first_guess(enc: Encounter, ccm, warm_start, r_obs, n_intervals, dims, previous):
    """The guess ``(y, q, u)`` at the mesh's nodes: another mesh's solution when given, else
    the CCM replay's path or the cold bump."""
    x_nodes = np.linspace(0.0, enc.length, n_intervals + 1)
    if warm_start == "ccm":
        if enc.moving and not np.any((ccm.region >= 1) & (ccm.region <= 3)):
            raise InvalidParameterError(
                "warm_start", warm_start, "the CCM replay flies no maneuver to start from"
            )
        guess = _ccm_guess(ccm, enc.frame, enc.origin, x_nodes, dims)
    else:  # for a moving obstacle, around where the straight flight passes it
        guess = _cold_guess(enc.at_cpa, r_obs, x_nodes, dims)
    if previous is not None:  # another mesh's solution: a far better guess than either
        guess = _resampled(previous, x_nodes)
    return guess


def _fixed_point(method, problem, r_obs, margin, guess, spacing, ratios, options, progress):
    """Solve until the margin imposed is within :data:`~ccm_opt.ocp.margin.MARGIN_RTOL` above
    the margin the solution needs, at most :data:`~ccm_opt.ocp.margin.MARGIN_SOLVES` times.
    Returns the last solution, the margin imposed and the margin needed (NaN when no path was
    found), the solves, the iterations and the solve time."""
    solve_time, iterations, solves, sol = 0.0, 0, 0, None
    while True:
        t0 = time.perf_counter()
        problem = dataclasses.replace(problem, obstacle_radius=r_obs + margin)
        # a re-solve from the last solution's multipliers too, for a method that reads them
        sol = method.solve(problem, guess, options, progress, sol if solves else None)
        solve_time += time.perf_counter() - t0
        iterations, solves = iterations + sol.iterations, solves + 1
        if not sol.success:
            return sol, margin, math.nan, solves, iterations, solve_time
        _, _, qs, us = path_samples(sol, per_interval=_CURVATURE_SAMPLES)
        need = _margin_needed(spacing, qs, _max_curvature(qs, us), r_obs, ratios)
        consistent = need <= margin <= need * (1.0 + MARGIN_RTOL)
        if consistent or solves == _margin.MARGIN_SOLVES:
            return sol, margin, need, solves, iterations, solve_time
        # the middle of the band: the next solution's need moves by far less than that
        margin, guess = need * (1.0 + 0.5 * MARGIN_RTOL), (sol.y, sol.q, sol.u)


def _no_path(sol: LocalSolution, enc: Encounter, common: dict) -> OptimalAvoidance:
    """The result of a solve that found no path."""
    nan, detail = math.nan, ""
    if enc.moving:
        detail = (
            f"no path found within headings of {math.degrees(math.atan(MAX_SLOPE)):.0f}"
            " deg of the commanded direction (the along-track transcription's "
            "limit), at constant speed, from detection to the rejoin point"
        )
    return OptimalAvoidance(
        trajectory=None,
        feasible=False,
        status=sol.status,
        detail=detail,
        energy=nan,
        duration=nan,
        path_length=nan,
        peak_a_lat=nan,
        min_distance=nan,
        resimulated_min_distance=nan,
        rejoin_error=nan,
        rejoin_heading_error=nan,
        **common,
    )


def _judged(sol, scenario, ccm, enc: Encounter, method, t_max, common) -> OptimalAvoidance:
    """The result of a converged solve: its FlightPath, flown again by ``method`` and checked
    (:func:`_verify`, the straight flight on after the rejoin, the margin's consistency)."""
    speed, r_obs, a_max = scenario.speed, scenario.obstacle.radius, scenario.vehicle.a_max
    frame, origin, t_det = enc.frame, enc.origin, enc.t_det
    obstacle_now = scenario.obstacle
    if enc.moving:
        after = _relative_pieces(
            obstacle_now,
            origin
            + enc.length * frame[0]
            - np.asarray(scenario.velocity) * (t_det + sol.duration),
            scenario.velocity,
            t_det + sol.duration,
            math.inf,
        )
        continued, t_close = _closest(after)
        tail = max(sol.duration, 2.0 * (t_close - t_det - sol.duration))
        traj = _straight_flight_path(sol, scenario, frame, origin, speed, t_det, a_max, tail)
        inside = (traj.region >= 1) & (traj.region <= 3)
        center = obstacle_now.position(traj.t[inside])
        resim = method.reflight(
            sol, frame, origin, speed, lambda t: obstacle_now.position(t_det + t), t_det
        )
    else:
        traj = _flight_path(sol, ccm, frame, origin, speed, t_det, enc.t_rej, a_max)
        inside = (traj.region >= 1) & (traj.region <= 3)
        center = np.asarray(scenario.obstacle.center, dtype=float)
        resim = method.reflight(sol, frame, origin, speed, center, t_det)
    distance = float(np.min(np.linalg.norm(traj.position[inside] - center, axis=1)))
    failed = _verify(sol, traj, resim, center, r_obs, a_max, t_max, enc.length)
    if enc.moving and not continued >= r_obs * (1 - VERIFY_RTOL):
        note = (
            f"after the rejoin, flying on along the commanded line passes "
            f"{continued:.6g} m from the obstacle center, inside its radius {r_obs:.6g} m"
        )
        failed = f"{failed}; {note}" if failed else note
    status, failed = _margin_status(sol.status, failed, common)
    return OptimalAvoidance(
        trajectory=traj,
        feasible=not failed,
        status=status,
        detail=failed,
        energy=sol.energy,
        duration=sol.duration,
        path_length=speed * sol.duration,
        peak_a_lat=traj.a_lat_peak,
        min_distance=distance,
        resimulated_min_distance=resim[0],
        rejoin_error=resim[1],
        rejoin_heading_error=resim[2],
        **common,
    )


def _margin_status(status: str, failed: str, common: dict) -> tuple[str, str]:
    """The status and detail of a converged path: ``"Constraints_Violated"`` when a check
    failed, ``"Margin_Not_Converged"`` when only the margin is inconsistent (which joins the
    detail), else the solver's status."""
    margin, need, solves = common["margin"], common["margin_needed"], common["solves"]
    status = "Constraints_Violated" if failed else status
    if not need <= margin <= need * (1.0 + MARGIN_RTOL):  # a failed check keeps its status
        note = (
            f"after {solves} solves the clearance margin imposed, {margin:.6g} m, and the "
            f"margin the solution needs, {need:.6g} m, differ by more than MARGIN_RTOL "
            f"{MARGIN_RTOL:g}"
        )
        status = status if failed else "Margin_Not_Converged"
        failed = f"{failed}; {note}" if failed else note
    return status, failed


def _verify(sol, traj, resim, center, r_obs, a_max, t_max, length) -> str:
    """The checks a converged path must pass (:data:`VERIFY_RTOL`); "" when it passes them,
    else the failed checks with their numbers."""
    tol = VERIFY_RTOL * length
    inside = (traj.region >= 1) & (traj.region <= 3)
    dist = float(np.min(np.linalg.norm(traj.position[inside] - center, axis=1)))
    resim_dist, rejoin, heading = resim
    failed = []
    if not dist >= r_obs - tol:
        failed.append(
            f"passes {dist:.6g} m from the obstacle center, inside its radius {r_obs:.6g} m"
        )
    if not resim_dist >= r_obs - tol:
        failed.append(
            f"re-flown, passes {resim_dist:.6g} m from the obstacle center, inside "
            f"its radius {r_obs:.6g} m"
        )
    if not traj.a_lat_peak <= a_max * (1 + VERIFY_RTOL):
        failed.append(f"peak a_lat {traj.a_lat_peak:.6g} m/s^2 > a_max {a_max:.6g} m/s^2")
    if not rejoin <= tol:
        failed.append(f"re-flown, ends {rejoin:.3g} m from the rejoin point")
    if not heading <= 1e-6:
        failed.append(f"re-flown, ends {heading:.3g} rad off the commanded direction")
    if not sol.duration <= t_max * (1 + VERIFY_RTOL):
        failed.append(f"duration {sol.duration:.6g} s > max_duration {t_max:.6g} s")
    return "; ".join(failed)
