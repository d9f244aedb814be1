"""The optimal avoidance trajectory: the yardstick for the CCM maneuver (beyond the thesis).

For the vehicle and obstacle of a :class:`~ccm_opt.Scenario`, :func:`optimal_avoidance`
finds the path of least energy (Eq. 6.8, ``integral of a_lat**2 dt``) that leaves the commanded
line at the CCM's detection point and returns to it, with the commanded direction, where the
CCM maneuver rejoins it, keeping ``|a_lat| <= a_max`` and clear of the *physical* obstacle (not
of the avoidance sphere). It is a direct transcription in the along-track coordinate
(:mod:`~ccm_opt.ocp.transcription`), solved by Ipopt from a smooth bump around the obstacle
(or, on request, from the CCM replay's path). The result holds a :class:`~ccm_opt.FlightPath`,
so the simulator's metrics and plots apply; its three regions are the three arcs of the
CCM's analogue: the lateral acceleration's sign. A moving obstacle (constant velocity or a
track) is avoided where it is at each instant: the transcription carries the time, and the
clearance is imposed against the obstacle's position then (:func:`optimal_avoidance`, Notes).

The clearance is imposed at sample points against the obstacle radius plus a margin for the
dip of the path between two samples (:func:`clearance_margin`). The margin is sized on the
solution, not on the guess: the problem is solved again with the margin the last solution
needs until the two agree (:data:`MARGIN_RTOL`), so the answer does not depend on the
initial guess.

:func:`compare_with_optimal` puts CCM with the thesis's radius, CCM with the energy-optimal
radius and the optimal trajectory side by side.

Ipopt's word is not taken for the answer: a converged solve is checked on its own path (the
clearance on dense samples and when re-flown, the acceleration limit, the rejoin, the time
bound; :data:`VERIFY_RTOL`), and a path that fails a check is reported as
``"Constraints_Violated"``, with the numbers in ``detail``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import math
import time
import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pandas as pd
from tqdm import tqdm  # the text bar: no widget library needed in notebooks

from .._casadi import nlp_options
from .._validation import check_choice, real_number, whole_number
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..models.hermite import interval_slope
from ..models.kinematics import path_curvature
from ..optimize.radius import optimize_radius
from ..optimize.results import IPOPT_STATUSES
from ..sim.guidance import plane_frame
from ..sim.obstacles import ConstantVelocity, Static, Track, is_moving
from ..sim.replay import simulate
from ..sim.scenario import Scenario, resolve_radius
from ..sim.trajectory import FlightPath, Trajectory
from ..sim.vehicles import AnglePointMass, PointMass
from .reflight import _resimulate, _resimulate_fast
from .stagewise import solve_stagewise
from .time_domain import (
    VehicleOptimum,
    _vehicle_flight_path,
    _vehicle_guess,
    solve_vehicle,
)
from .transcription import IPOPT_DEFAULTS, MAX_SLOPE, path_samples, region_events, solve_local

__all__ = [
    "ENCOUNTER_RTOL",
    "GAP_RTOL",
    "MARGIN_RTOL",
    "MARGIN_SOLVES",
    "MAX_REFINEMENTS",
    "STATUSES",
    "VERIFY_RTOL",
    "OptimalAvoidance",
    "clearance_margin",
    "compare_with_optimal",
    "extrapolated_optimum",
    "optimal_avoidance",
]

SPACES = ("plane", "3d")
SOLVERS = ("ipopt", "fatrop")
WARM_STARTS = ("ccm", "cold")

STATUSES = (*IPOPT_STATUSES, "Constraints_Violated", "Margin_Not_Converged")
"""Every ``status`` of :class:`OptimalAvoidance`: Ipopt's return status;
``"Constraints_Violated"`` when Ipopt converged to a path that fails a check of
:data:`VERIFY_RTOL`; ``"Margin_Not_Converged"`` when :data:`MARGIN_SOLVES` solves left the
clearance margin imposed and the margin the solution needs apart by more than
:data:`MARGIN_RTOL` (the numbers are in ``detail``)."""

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

GAP_RTOL = 5e-4
"""Default ``gap_rtol`` of :func:`optimal_avoidance`: the estimated gap to the continuous
optimum, relative, that the result must meet before the mesh is no longer refined."""

MAX_REFINEMENTS = 2
"""Most doublings of the mesh :func:`optimal_avoidance` makes to bring the estimated gap
below ``gap_rtol`` (from 40 intervals: 80, then 160)."""

VERIFY_RTOL = 1e-6
"""Tolerance of the checks on a converged path, relative: lengths (the clearance of the
obstacle on the dense samples and re-flown, the rejoin point) to the track length, the peak
acceleration to ``a_max`` and the duration to ``max_duration``; the rejoin heading to 1e-6
rad."""

ENCOUNTER_RTOL = 1e-9
"""How closely a given CCM replay's scenario must match the encounter (start, velocity,
obstacle, detection distance, vehicle), relative to the detection distance for lengths and to
the speed for velocities."""

_CURVATURE_SAMPLES = 32  # per interval, where the solution's slope and curvature are read
_KEYWORDS = ("scenario", "n_intervals", "warm_start", "space", "max_duration",
             "clearance_samples", "ccm", "progress", "solver", "gap_rtol")  # fmt: skip
_COMPARE_OPTIONS = ("n_intervals", "warm_start", "space", "max_duration", "clearance_samples",
                    "progress", "solver", "gap_rtol")  # fmt: skip


@dataclass(frozen=True, eq=False, repr=False)
class OptimalAvoidance:
    """The optimal avoidance trajectory and how it was found.

    Attributes
    ----------
    trajectory : FlightPath or None
        The flight (cruise, the optimal maneuver in regions 1-3 split where the lateral
        acceleration changes sign, cruise after the rejoin), its clearance measured against the
        physical obstacle; None when Ipopt found no path.
    feasible : bool
        Whether Ipopt converged to a path, that path passes every check of
        :data:`VERIFY_RTOL` (clearance, acceleration limit, rejoin, time bound) and its
        clearance margin is consistent (:data:`MARGIN_RTOL`).
    status : str
        A short code of :data:`STATUSES`: Ipopt's return status, ``"Constraints_Violated"``
        for a converged path that fails a check, or ``"Margin_Not_Converged"``.
    detail : str
        The failed checks with their numbers; ``""`` when there is nothing to add.
    energy : float
        ``integral of a_lat**2 dt`` over the maneuver [m^2/s^3] (Eq. 6.8).
    duration, path_length : float
        Maneuver time [s] and length [m].
    peak_a_lat : float
        Largest lateral acceleration [m/s^2].
    min_distance : float
        Smallest distance to the obstacle center along the transcribed path, sampled densely
        between the collocation points [m] (as ``TrajectoryMetrics.min_distance``).
    resimulated_min_distance : float
        The same along the path re-flown under the optimal control (the lateral
        acceleration as a function of the along-track position) [m]: by a
        ``casadi.integrator`` (CVODES) for Ipopt's path, by RK4 along the track for fatrop's
        (:mod:`~ccm_opt.ocp.reflight`).
    rejoin_error : float
        Distance of the re-flown end point from the rejoin point [m].
    rejoin_heading_error : float
        Angle between the re-flown end velocity and the commanded direction [rad].
    ccm : Trajectory
        The CCM replay that fixed the detection and rejoin points (and the guess of
        ``warm_start="ccm"``); for a moving obstacle the replay flown beside it, the
        detection and rejoin being the scenario's own (:func:`optimal_avoidance`, Notes).
    n_intervals : int
        Mesh intervals of the result (the first mesh, or its last refinement).
    warm_start : str
        ``"ccm"`` or ``"cold"``.
    iterations : int
        Ipopt iterations, over every solve (every mesh, the companion's too).
    solve_time : float
        Wall time of the Ipopt calls [s].
    margin : float
        The clearance margin of the last solve [m]: the clearance samples keep
        ``obstacle radius + margin`` from the obstacle center (:func:`clearance_margin`).
    margin_needed : float
        The margin the solution needs, :func:`clearance_margin` of its largest slope and
        curvature [m]; within :data:`MARGIN_RTOL` below ``margin`` when the solve is
        consistent (NaN when Ipopt found no path).
    solves : int
        Ipopt solves made to bring the margin to its fixed point on the result's mesh (at most
        :data:`MARGIN_SOLVES`).
    stats : dict
        Ipopt's statistics (scalars).
    multipliers : dict of ndarray
        Multipliers of the dynamics, the a_lat limit (nodes and midpoints), the clearance
        samples and the duration bound; for a vehicle model (``vehicle``), of its
        dynamics, the flown a_lat limit, the command limit, the clearance samples and the
        end conditions.
    vehicle : VehicleOptimum or None
        For a vehicle whose dynamics are not the ideal point mass, the optimum planned for
        its model (:mod:`~ccm_opt.ocp.time_domain`): the model's states at the mesh nodes, the
        command, the states re-flown; None for the ideal point mass.
    estimated_optimum : float
        The continuous optimum estimated from the result's mesh and a companion mesh by
        Richardson extrapolation [m^2/s^3] (:func:`optimal_avoidance`, Notes); NaN when no
        estimate could be made.
    estimated_gap : float
        ``energy / estimated_optimum - 1``: how far above the continuous optimum the
        result's energy is estimated to be (NaN without an estimate).
    meshes : tuple of (int, float)
        Every mesh solved, ``(n_intervals, energy)``, in the order solved: the first, its
        companion, then each refinement.

    Notes
    -----
    ``clearance`` (a property) is ``min_distance`` minus the physical obstacle radius, as
    ``TrajectoryMetrics.clearance`` of the optimal path. The former names ``min_clearance``
    and ``resimulated_clearance`` (distances to the center) remain as deprecated aliases of
    ``min_distance`` and ``resimulated_min_distance``.
    """

    trajectory: FlightPath | None
    feasible: bool
    status: str
    detail: str
    energy: float
    duration: float
    path_length: float
    peak_a_lat: float
    min_distance: float
    resimulated_min_distance: float
    rejoin_error: float
    rejoin_heading_error: float
    ccm: Trajectory
    n_intervals: int
    warm_start: str
    iterations: int
    solve_time: float
    margin: float
    margin_needed: float
    solves: int
    stats: dict
    multipliers: dict
    vehicle: VehicleOptimum | None = None
    estimated_optimum: float = math.nan
    estimated_gap: float = math.nan
    meshes: tuple = ()

    @property
    def clearance(self) -> float:
        """``min_distance`` minus the physical obstacle radius [m]: negative inside it."""
        return self.min_distance - self.ccm.scenario.obstacle.radius

    @property
    def min_clearance(self) -> float:
        """Deprecated alias of :attr:`min_distance` (a distance to the center, not a
        clearance; see :attr:`clearance`)."""
        warnings.warn("OptimalAvoidance.min_clearance is deprecated: it is min_distance "
                      "(to the obstacle center); clearance is min_distance - obstacle radius",
                      DeprecationWarning, stacklevel=2)  # fmt: skip
        return self.min_distance

    @property
    def resimulated_clearance(self) -> float:
        """Deprecated alias of :attr:`resimulated_min_distance`."""
        warnings.warn("OptimalAvoidance.resimulated_clearance is deprecated: it is "
                      "resimulated_min_distance (to the obstacle center)",
                      DeprecationWarning, stacklevel=2)  # fmt: skip
        return self.resimulated_min_distance

    def __repr__(self) -> str:
        mesh = f"n_intervals={self.n_intervals}, estimated_gap={self.estimated_gap:.2g}"
        return (
            f"OptimalAvoidance(status={self.status!r}, feasible={self.feasible}, "
            f"energy={self.energy:.6g} m^2/s^3, duration={self.duration:.6g} s, "
            f"peak_a_lat={self.peak_a_lat:.6g} m/s^2, {mesh})"
        )

    def to_series(self) -> pd.Series:
        """The scalar results as a labeled Series."""
        keys = ["feasible", "status", "detail", "energy", "duration", "path_length",
                "peak_a_lat", "min_distance", "clearance", "resimulated_min_distance",
                "rejoin_error", "rejoin_heading_error", "n_intervals", "warm_start",
                "iterations", "solve_time", "margin", "margin_needed", "solves",
                "estimated_optimum", "estimated_gap"]  # fmt: skip
        return pd.Series({k: getattr(self, k) for k in keys}, name="optimal")


def _frame(plan) -> np.ndarray:
    """Rows: commanded direction, avoidance direction, plane normal (the CCM plan's frame)."""
    return np.vstack([plan.tangent, plan.avoid_direction, plan.normal])


def _ccm_guess(ccm: Trajectory, frame, origin, x_nodes, dims):
    """The CCM path between detection and rejoin, in the local frame, at the mesh nodes."""
    inside = (ccm.region >= 1) & (ccm.region <= 3)
    loc = (ccm.position[inside] - origin) @ frame.T
    vel = ccm.velocity[inside] @ frame.T
    x, keep = np.unique(loc[:, 0], return_index=True)
    y = np.vstack([np.interp(x_nodes, x, loc[keep, 1 + i]) for i in range(dims)])
    q = np.vstack([np.interp(x_nodes, x, vel[keep, 1 + i] / vel[keep, 0]) for i in range(dims)])
    u = np.gradient(q, x_nodes, axis=1)
    return y, q, u


def _cold_guess(obstacle, r_obs, x_nodes, dims):
    """A smooth bump clearing the obstacle on the avoidance side, knowing nothing of CCM."""
    length = x_nodes[-1]
    height = r_obs - min(obstacle[1], 0.0) + 0.1 * r_obs
    shape = np.sin(np.pi * x_nodes / length) ** 2
    slope = np.pi / length * np.sin(2 * np.pi * x_nodes / length)
    curve = 2 * (np.pi / length) ** 2 * np.cos(2 * np.pi * x_nodes / length)
    y, q, u = (np.zeros((dims, x_nodes.size)) for _ in range(3))
    y[0], q[0], u[0] = height * shape, height * slope, height * curve
    return y, q, u


def _resampled(sol, x_nodes):
    """Another mesh's local solution (``x``, ``y``, ``q``, ``u``) at the nodes ``x_nodes``: the
    guess of a companion mesh (:func:`optimal_avoidance`, Notes), read on its exact cubics."""
    xs, ys, qs, us = path_samples(sol, per_interval=8)
    return tuple(np.vstack([np.interp(x_nodes, xs, row) for row in a]) for a in (ys, qs, us))


def extrapolated_optimum(fine: tuple, coarse: tuple, order: float = 2.0) -> float:
    """Richardson's estimate of the continuous optimum from the optima on two meshes.

    Parameters
    ----------
    fine, coarse : (int, float)
        ``(n_intervals, energy)`` of the finer and the coarser mesh (``n_fine > n_coarse``).
    order : float, default 2
        The order ``p`` of the error in the interval (Notes).

    Returns
    -------
    float
        ``E* = E_f + (E_f - E_c) / (r**p - 1)`` with ``r = n_f / n_c``.

    Raises
    ------
    InvalidParameterError
        For meshes that are not ``n_fine > n_coarse >= 1``, or an ``order`` that is not > 0.

    Notes
    -----
    On a mesh of ``n`` intervals the optimum is ``E(n) = E* + C n**-p + o(n**-p)``, and two
    meshes eliminate ``C``. The order is 2 here: the error is dominated by the clearance
    margin (:func:`clearance_margin`, ``m ~ ds**2 / 8 (1 / R + kappa)``, the sample spacing
    ``ds`` proportional to ``1 / n``), which costs energy in proportion to ``m`` (the
    clearance multiplier times ``m``); the cubic's own error and the quadrature's are of
    higher order. Measured on Table 5's dd = 400 m (8 samples an interval): 388.826, 387.974,
    387.766, 387.715 m^2/s^3 at 20, 40, 80, 160 intervals, the successive differences falling
    by 4.1 and 4.1, as ``p = 2`` has it.

    Examples
    --------
    >>> from ccm_opt.ocp.driver import extrapolated_optimum
    >>> round(extrapolated_optimum((40, 1.0 + 1 / 40**2), (20, 1.0 + 1 / 20**2)), 12)
    1.0
    """
    (n_f, e_f), (n_c, e_c) = fine, coarse
    n_f, n_c = (whole_number(name, v, minimum=1) for name, v in
                (("fine", n_f), ("coarse", n_c)))  # fmt: skip
    if not n_f > n_c:
        raise InvalidParameterError("fine", fine, f"must have more intervals than {coarse}")
    order = real_number("order", order, positive=True)
    return float(e_f + (e_f - e_c) / ((n_f / n_c) ** order - 1.0))


class _MeshEnergy(NamedTuple):
    """What a companion mesh of :func:`optimal_avoidance` reports: its energy (NaN when the
    solver found no path), the solver's status, its iterations and time."""

    energy: float
    status: str
    iterations: int
    solve_time: float


def _estimated(solve, n_intervals: int, gap_rtol: float, floor: float = 0.0,
               order: float = 2.0) -> OptimalAvoidance:  # fmt: skip
    """The result on ``n_intervals``, with the estimate of its gap to the continuous optimum
    from a companion mesh, refined while the gap exceeds ``gap_rtol`` (:func:`optimal_avoidance`,
    Notes). ``solve(n, previous, full)`` solves one mesh from another's ``(result,
    solution)``; ``full=False`` reads its energy alone. Energies up to ``floor`` are zero (a
    straight flight): their gap is 0. ``order``: of the error in the interval, for
    :func:`extrapolated_optimum`."""

    def gap(energy, estimate):
        return _gap(energy, estimate, floor)

    best, n = solve(n_intervals, None), n_intervals
    meshes, spent, notes, estimate = [(n, best[0].energy)], [best[0]], [], math.nan
    if math.isfinite(best[0].energy):
        coarse = n // 2 if n // 2 >= 4 else None  # the smallest meshes: a finer companion
        other = solve(coarse, best, full=False) if coarse else solve(2 * n, best)
        spent.append(other[0])
        meshes.append((coarse or 2 * n, other[0].energy))
        if not math.isfinite(other[0].energy):
            notes.append(f"the companion mesh of {coarse or 2 * n} intervals found no path "
                         f"({other[0].status}): no estimate of the gap")  # fmt: skip
        elif coarse:
            estimate = extrapolated_optimum((n, best[0].energy), (coarse, other[0].energy), order)
        else:
            estimate = extrapolated_optimum((2 * n, other[0].energy), (n, best[0].energy), order)
            best, n = other, 2 * n
        for _ in range(MAX_REFINEMENTS):
            if not abs(gap(best[0].energy, estimate)) > gap_rtol:  # NaN: no estimate
                break
            finer = solve(2 * n, best)
            spent.append(finer[0])
            meshes.append((2 * n, finer[0].energy))
            if not math.isfinite(finer[0].energy):
                notes.append(f"the refined mesh of {2 * n} intervals found no path "
                             f"({finer[0].status})")  # fmt: skip
                break
            estimate = extrapolated_optimum((2 * n, finer[0].energy), (n, best[0].energy), order)
            best, n = finer, 2 * n
    result = best[0]
    estimate = max(estimate, 0.0) if math.isfinite(estimate) else estimate  # energy >= 0
    last = gap(result.energy, estimate)
    if abs(last) > gap_rtol:
        notes.append(f"the estimated gap to the continuous optimum, {last:.3g}, exceeds "
                     f"gap_rtol {gap_rtol:g} after {MAX_REFINEMENTS} refinements")  # fmt: skip
    detail = "; ".join(text for text in (result.detail, *notes) if text)
    return dataclasses.replace(
        result, detail=detail, estimated_optimum=estimate, estimated_gap=last,
        meshes=tuple(meshes), iterations=sum(r.iterations for r in spent),
        solve_time=sum(r.solve_time for r in spent),
    )  # fmt: skip


def _gap(energy: float, estimate: float, floor: float = 0.0) -> float:
    """``energy / estimate - 1``; NaN without an estimate; 0 when both are at most ``floor``
    (a straight flight), inf for an energy above an estimate at or below it."""
    if not (math.isfinite(energy) and math.isfinite(estimate)):
        return math.nan
    if max(abs(energy), abs(estimate)) <= floor:
        return 0.0
    if estimate <= floor:
        return math.inf
    return energy / estimate - 1.0


def _planar_pad(a) -> np.ndarray:
    """(dims, m) cross-track values as (m, 2): a planar path's second component is 0."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    return np.vstack([a, np.zeros((2 - a.shape[0], a.shape[1]))]).T


def _max_curvature(q, u) -> float:
    """Largest curvature of a path with slopes ``q`` and ``y'' = u`` (both (dims, m)) [1/m]."""
    squared = path_curvature.named(_planar_pad(q), _planar_pad(u))["curvature_squared"]
    return float(np.sqrt(np.max(np.maximum(squared, 0.0))))


def clearance_margin(
    spacing: float, slope: float, curvature: float, radius: float,
    obstacle_speed_ratio: float = 0.0, turn_ratio: float = 0.0,
) -> float:  # fmt: skip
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
        real_number(name, value, nonneg=True) for name, value in
        (("slope", slope), ("curvature", curvature), ("radius", radius),
         ("obstacle_speed_ratio", obstacle_speed_ratio), ("turn_ratio", turn_ratio))
    )  # fmt: skip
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


def _reflight(solver: str):
    """The re-flight of ``solver``'s path (:mod:`~ccm_opt.ocp.reflight`): CVODES as always for
    Ipopt (today's numbers), RK4 along the track (:func:`_resimulate_fast`) for the fast
    path."""
    return _resimulate if solver == "ipopt" else _resimulate_fast


def _flight_path(sol, ccm: Trajectory, frame, origin, speed, t_det, t_rej, a_max):
    """A FlightPath: the CCM replay's cruise before and after, the optimal path between."""
    dense = _dense_path(sol)
    xs, norm = dense[0][0], dense[1]["arc_rate"]
    # time along the path; the trapezoid's small error is removed by scaling it to the
    # transcription's own (Simpson) duration
    ds = np.diff(xs) * 0.5 * (norm[1:] + norm[:-1])
    t_loc = np.concatenate([[0.0], np.cumsum(ds)])
    t_loc *= sol["duration"] / t_loc[-1]
    before, after = ccm.t <= t_det, ccm.t >= t_rej
    shift = (t_det + t_loc[-1]) - t_rej
    cruise = ((ccm.t[before], ccm.position[before], ccm.velocity[before]),
              (ccm.t[after] + shift, ccm.position[after], ccm.velocity[after]))  # fmt: skip
    return _assemble(sol, ccm.scenario, frame, origin, speed, t_det, a_max, t_loc, cruise,
                     dense)  # fmt: skip


def _straight_flight_path(sol, scenario, frame, origin, speed, t_det, a_max, tail):
    """A FlightPath for a moving obstacle: straight cruise from the start to detection, the
    optimal path (its clock integrated accurately: the obstacle's position depends on it),
    straight cruise on the commanded line for ``tail`` seconds after the rejoin."""
    t_loc = _path_clock(sol, per_interval=20) / speed
    v = np.asarray(scenario.velocity, dtype=float)
    t0 = np.linspace(0.0, t_det, 50) if t_det > 0 else np.zeros(0)
    rejoin, t_rej = origin + sol["x"][-1] * frame[0], t_det + t_loc[-1]
    t1 = np.linspace(0.0, tail, 200)
    cruise = ((t0, np.asarray(scenario.start) + np.outer(t0, v), np.tile(v, (t0.size, 1))),
              (t_rej + t1, rejoin + np.outer(t1, v), np.tile(v, (t1.size, 1))))  # fmt: skip
    return _assemble(sol, scenario, frame, origin, speed, t_det, a_max, t_loc, cruise)


def _path_clock(sol, per_interval: int) -> np.ndarray:
    """Arc length [m] from detection at the samples of :func:`path_samples`: Gauss-Legendre
    (5 points) on each step of the exact cubic's arc rate, to rounding."""
    x, q, u = sol["x"], sol["q"], sol["u"]
    h = x[1] - x[0]
    nodes, weights = np.polynomial.legendre.leggauss(5)
    edges = np.linspace(0.0, h, per_interval + 1)
    a, b = edges[:-1, None], edges[1:, None]
    z = 0.5 * (a + b) + 0.5 * (b - a) * nodes  # (per_interval, 5)
    du = (u[:, 1:] - u[:, :-1])[:, :, None, None]
    slope = interval_slope(q[:, :-1, None, None], u[:, :-1, None, None], du, h, z)
    rate = np.sqrt(1.0 + np.sum(slope**2, axis=0))  # (n, per_interval, 5)
    steps = 0.5 * (b - a)[:, 0] * (rate @ weights)
    return np.concatenate([[0.0], np.cumsum(steps.ravel())])


class _NoBar(contextlib.nullcontext):
    """The progress bar when none is asked for (a disabled tqdm bar costs 0.1 ms to make)."""

    def update(self, n: int = 1) -> None:
        """Nothing to show."""


def _dense_path(sol) -> tuple[tuple, dict]:
    """The samples of the transcribed path a FlightPath is made of (:func:`path_samples`, 20
    per interval) and their :data:`path_curvature` outputs."""
    samples = path_samples(sol, per_interval=20)
    return samples, path_curvature.named(_planar_pad(samples[2]), _planar_pad(samples[3]))


def _assemble(sol, scenario, frame, origin, speed, t_det, a_max, t_loc, cruise, dense=None):
    """The FlightPath of the optimal path (local clock ``t_loc``) between two cruises, each
    ``(t, position, velocity)``; ``dense`` is :func:`_dense_path` when already computed."""
    (xs, ys, qs, us), c = dense or _dense_path(sol)
    dims = ys.shape[0]
    pad = np.zeros((2 - dims, xs.size))
    curv, norm = c["curvature"].T, c["arc_rate"]  # local frame; |r'(x)|
    t_hat = np.vstack([np.ones_like(xs), qs, pad]) / norm
    pos = origin + (np.vstack([xs, ys, pad])).T @ frame
    vel = speed * t_hat.T @ frame
    acc = speed**2 * curv.T @ frame
    omega = np.cross(vel, acc) / speed**2
    # regions 1-3: where the acceleration towards the avoidance side changes sign, the
    # optimal path's analogue of the CCM's three arcs
    region = np.full(xs.size, 2)
    flips = np.flatnonzero(np.diff(np.sign(us[0])) != 0)
    if flips.size >= 2:
        region[: flips[0] + 1], region[flips[-1] + 1 :] = 1, 3
    (tb, pb, vb), (ta, pa, va) = cruise
    t = np.concatenate([tb, t_det + t_loc, ta])
    position = np.vstack([pb, pos, pa])
    velocity = np.vstack([vb, vel, va])
    regions = np.concatenate([np.zeros(tb.size, int), region, np.full(ta.size, 4)])
    turn = np.vstack([np.zeros((tb.size, 3)), omega, np.zeros((ta.size, 3))])
    events = region_events(t, regions)
    peak = float(np.max(np.linalg.norm(acc, axis=1)))
    return FlightPath(
        scenario=scenario, t=t, position=position, velocity=velocity, region=regions,
        turn_rate=turn, events=tuple(events), clearance_radius=scenario.obstacle.radius,
        a_lat_peak=peak, exceeds_a_max=bool(peak > a_max * (1 + 1e-6)), status="ok",
    )  # fmt: skip


def _same_encounter(scenario: Scenario, other: Scenario) -> str | None:
    """The first field of the encounter in which ``other`` differs from ``scenario`` (None
    when they agree to :data:`ENCOUNTER_RTOL`): start, velocity, obstacle, detection
    distance, vehicle. The radius, objective, plane and turn of a CCM replay may differ: they
    choose the maneuver, not the encounter."""
    length = ENCOUNTER_RTOL * scenario.detection_distance
    speed = ENCOUNTER_RTOL * scenario.speed
    a_max = scenario.vehicle.a_max

    def close(a, b, tol) -> bool:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        with np.errstate(invalid="ignore"):  # inf - inf: equal infinities pass by a == b
            return bool(np.all((a == b) | (np.abs(a - b) <= tol)))

    a, b = scenario, other
    checks = {
        "start": close(a.start, b.start, length),
        "velocity": close(a.velocity, b.velocity, speed),
        "obstacle.center": close(a.obstacle.center, b.obstacle.center, length),
        "obstacle.radius": close(a.obstacle.radius, b.obstacle.radius, length),
        "obstacle.motion": a.obstacle.motion == b.obstacle.motion,
        "detection_distance": close(a.detection_distance, b.detection_distance, length),
        "vehicle.a_max": close(a.vehicle.a_max, b.vehicle.a_max, ENCOUNTER_RTOL * a_max),
        "vehicle.speed_min": close(a.vehicle.speed_min, b.vehicle.speed_min, speed),
        "vehicle.speed_max": close(a.vehicle.speed_max, b.vehicle.speed_max, speed),
        "vehicle.dynamics": a.vehicle.dynamics == b.vehicle.dynamics,
    }
    return next((name for name, ok in checks.items() if not ok), None)


def _arguments(function, scenario, n_intervals, warm_start, space, max_duration,
               clearance_samples, ccm, progress, ipopt_options,
               solver="ipopt", gap_rtol=GAP_RTOL) -> tuple:  # fmt: skip
    """Every check of :func:`optimal_avoidance`'s arguments, before any work: the scenario
    (radius resolved), ``max_duration`` as a float or inf, the Ipopt options' key and
    ``gap_rtol`` as a float."""
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    scenario.single_obstacle(f"{function}()")
    whole_number("n_intervals", n_intervals, minimum=4)
    whole_number("clearance_samples", clearance_samples, minimum=1)
    check_choice("warm_start", warm_start, WARM_STARTS)
    check_choice("space", space, SPACES)
    t_max = real_number("max_duration", max_duration, positive=True, allow_none=True)
    gap_rtol = real_number("gap_rtol", gap_rtol, positive=True, allow_inf=True)
    if not isinstance(progress, bool | np.bool_):
        raise InvalidParameterError("progress", progress, "must be True or False")
    check_choice("solver", solver, SOLVERS)
    if solver != "ipopt" and ipopt_options:
        raise TypeError(
            f"{function}() got unexpected keyword arguments "
            f"{sorted(ipopt_options)} (solver={solver!r} takes no solver options)"
        )
    if solver != "ipopt" and not isinstance(scenario.vehicle.dynamics, PointMass | AnglePointMass):
        raise InvalidParameterError("solver", solver, "a vehicle model's transcription is "
                                    "solved by Ipopt only")  # fmt: skip
    key = nlp_options("ipopt", IPOPT_DEFAULTS, ipopt_options, function=function,
                      keywords=_KEYWORDS)  # fmt: skip
    scenario = resolve_radius(scenario)
    if ccm is not None:
        if not isinstance(ccm, Trajectory):
            raise InvalidParameterError(
                "ccm", ccm, "must be a CCM replay (a Trajectory from ccm_opt.simulate)"
            )
        differs = _same_encounter(scenario, ccm.scenario)
        if differs is not None:
            ours, theirs = (_field(x, differs) for x in (scenario, ccm.scenario))
            raise InvalidParameterError(
                "ccm", ccm.scenario.name or "Trajectory",
                f"was flown in another encounter: its scenario's {differs} is {theirs!r}, "
                f"this scenario's is {ours!r} (they must agree to {ENCOUNTER_RTOL:g})",
            )  # fmt: skip
    return scenario, math.inf if t_max is None else t_max, dict(key), gap_rtol


def _field(scenario: Scenario, dotted: str):
    value = scenario
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def _verify(sol, traj, resim, center, r_obs, a_max, t_max, length) -> str:
    """The checks a converged path must pass (:data:`VERIFY_RTOL`); "" when it passes them,
    else the failed checks with their numbers."""
    tol = VERIFY_RTOL * length
    inside = (traj.region >= 1) & (traj.region <= 3)
    dist = float(np.min(np.linalg.norm(traj.position[inside] - center, axis=1)))
    resim_dist, rejoin, heading = resim
    failed = []
    if not dist >= r_obs - tol:
        failed.append(f"passes {dist:.6g} m from the obstacle center, inside its radius "
                      f"{r_obs:.6g} m")  # fmt: skip
    if not resim_dist >= r_obs - tol:
        failed.append(f"re-flown, passes {resim_dist:.6g} m from the obstacle center, inside "
                      f"its radius {r_obs:.6g} m")  # fmt: skip
    if not traj.a_lat_peak <= a_max * (1 + VERIFY_RTOL):
        failed.append(f"peak a_lat {traj.a_lat_peak:.6g} m/s^2 > a_max {a_max:.6g} m/s^2")
    if not rejoin <= tol:
        failed.append(f"re-flown, ends {rejoin:.3g} m from the rejoin point")
    if not heading <= 1e-6:
        failed.append(f"re-flown, ends {heading:.3g} rad off the commanded direction")
    if not sol["duration"] <= t_max * (1 + VERIFY_RTOL):
        failed.append(f"duration {sol['duration']:.6g} s > max_duration {t_max:.6g} s")
    return "; ".join(failed)


def _turn_times(obstacle) -> tuple[float, ...]:
    """Times at which the obstacle's velocity changes [s] (a track's inner waypoints)."""
    motion = obstacle.motion
    if isinstance(motion, Static | ConstantVelocity):
        return ()
    if isinstance(motion, Track):
        return tuple(motion.times[1:-1])
    raise InvalidParameterError(
        "obstacle.motion", motion, "the optimal trajectory knows the Static, ConstantVelocity "
        "and Track motions (a centre piecewise affine in time)"
    )  # fmt: skip


def _relative_pieces(obstacle, p0, v, t0, t1) -> list:
    """The obstacle relative to a vehicle at ``p0 + v t``, over ``[t0, t1]``, in straight
    pieces ``(a, b, P, W)``: ``c(t) - p0 - v t = P + W (t - a)`` for ``a <= t <= b``."""
    cuts = [t for t in _turn_times(obstacle) if t0 < t < t1]
    edges = [t0, *cuts, t1]
    out = []
    for a, b in itertools.pairwise(edges):
        rel = obstacle.position(a) - (np.asarray(p0) + np.asarray(v) * a)
        out.append((a, b, rel, obstacle.velocity(a) - np.asarray(v)))
    return out


def _closest(pieces) -> tuple[float, float]:
    """Least distance and its (earliest) time over straight relative pieces (closed form)."""
    best = (math.inf, math.nan)
    for a, b, rel, w in pieces:
        ww = float(w @ w)
        s = 0.0 if ww == 0.0 else min(max(-float(rel @ w) / ww, 0.0), b - a)
        d = float(np.linalg.norm(rel + w * s))
        if d < best[0]:
            best = (d, a + s)
    return best


def _first_within(pieces, distance) -> float:
    """Earliest time the relative distance is at most ``distance`` (NaN if never): on each
    piece the smallest root of ``|P + W s|**2 = distance**2`` in ``[0, b - a]``."""
    for a, b, rel, w in pieces:
        c = float(rel @ rel) - distance**2
        if c <= 0.0:
            return a
        ww, pw = float(w @ w), float(rel @ w)
        disc = pw**2 - ww * c
        if ww > 0.0 and pw < 0.0 and disc >= 0.0:
            s = c / (-pw + math.sqrt(disc))  # the smaller root, without cancellation
            if s <= b - a:
                return a + s
    return math.nan


def _moving_encounter(scenario: Scenario, max_slope: float) -> dict:
    """Detection, rejoin, frame and the obstacle's motion in the local frame, for a moving
    obstacle, from the scenario alone (:func:`optimal_avoidance`, Notes)."""
    obstacle, start = scenario.obstacle, np.asarray(scenario.start, dtype=float)
    v, speed = np.asarray(scenario.velocity, dtype=float), scenario.speed
    pieces = _relative_pieces(obstacle, start, v, 0.0, math.inf)
    t_det = _first_within(pieces, scenario.detection_distance)
    nothing = "its straight flight never comes within the detection distance: nothing to avoid"
    if math.isfinite(t_det):
        miss, t_cpa = _closest(_relative_pieces(obstacle, start, v, t_det, math.inf))
        nothing = (
            f"its straight flight passes {miss:.6g} m from the moving obstacle, outside "
            f"the avoidance sphere {scenario.r_sphere:.6g} m: nothing to avoid"
        )
    if not math.isfinite(t_det) or miss >= scenario.r_sphere:
        raise InvalidParameterError("scenario", scenario.name or scenario, nothing)
    origin = start + v * t_det
    tangent, side = plane_frame(scenario)
    rel_cpa = obstacle.position(t_cpa) - (start + v * t_cpa)
    lateral, drift = float(rel_cpa @ side), float(obstacle.velocity(t_cpa) @ side)
    if abs(lateral) > 1e-9 * scenario.detection_distance:
        n = -math.copysign(1.0, lateral) * side  # away from where it passes
    elif abs(drift) > 1e-9 * speed:
        n = -math.copysign(1.0, drift) * side  # against its drift: behind a crossing one
    else:
        n = -side if scenario.turn in ("left", "down") else side
    frame = np.vstack([tangent, n, np.cross(tangent, n)])
    # the symmetric maneuver about the straight flight's closest approach, lengthened until
    # that flight, continued from the rejoin point on schedule, keeps out of the sphere
    length = 2.0 * speed * (t_cpa - t_det)
    for _ in range(len(_turn_times(obstacle)) + 1):
        later = _relative_pieces(obstacle, start, v, t_det + length / speed, math.inf)
        d_later, t_later = _closest(later)
        if d_later >= scenario.r_sphere:
            break
        length = 2.0 * speed * (t_later - t_det)
    horizon = length * math.sqrt(1.0 + max_slope**2) / speed  # the longest maneuver allowed
    turns, jumps = [], []
    times = (-math.inf, *_turn_times(obstacle), math.inf)
    for k in range(1, len(times) - 1):
        if t_det < times[k] < t_det + horizon:
            before = times[k] - 0.5 * (times[k] - times[k - 1]) if k > 1 else times[k] - 1.0
            turns.append(times[k] - t_det)  # the velocity is right-continuous at a turn
            jumps.append(frame @ (obstacle.velocity(times[k]) - obstacle.velocity(before)))
    speeds = np.linalg.norm(obstacle.velocity(np.array([t_det, *(t + t_det for t in turns)])),
                            axis=1)  # fmt: skip
    return {
        "t_det": t_det, "origin": origin, "frame": frame, "length": length,
        "obstacle": frame @ (obstacle.position(t_det) - origin),
        "at_cpa": frame @ (obstacle.position(t_cpa) - origin),
        "motion": (frame @ obstacle.velocity(t_det), list(zip(turns, jumps, strict=True))),
        "ratios": (float(speeds.max()) / speed,
                   float(sum(np.linalg.norm(j) for j in jumps)) / speed),
    }  # fmt: skip


def _vehicle_checks(scenario) -> None:
    """What :func:`optimal_avoidance` refuses of a vehicle model, before any work."""
    model = scenario.vehicle.dynamics
    if model.command_size != 3:
        raise InvalidParameterError("vehicle.dynamics", model, "the vehicle transcription "
                                    "commands a NED acceleration (command_size 3)")  # fmt: skip
    if not getattr(model, "smooth", True):  # Ipopt needs derivatives of the dynamics
        raise InvalidParameterError(
            "vehicle.dynamics", model, "clips its response (a rate or bank limit), which the "
            "transcription cannot differentiate; its optimum is not computed"
        )  # fmt: skip
    if is_moving(scenario.obstacle):
        raise InvalidParameterError(
            "scenario.obstacle", scenario.obstacle.motion, "the optimum for a vehicle model "
            "avoids an obstacle at rest (a moving one: the ideal point mass only)"
        )  # fmt: skip


def _vehicle_avoidance(scenario, n_intervals, warm_start, space, t_max, clearance_samples,
                       ccm, progress, options, guess_path=None,
                       full=True) -> OptimalAvoidance:  # fmt: skip
    """One mesh of :func:`optimal_avoidance` for a vehicle whose dynamics are not the ideal
    point mass: the time-domain transcription of its model (:mod:`~ccm_opt.ocp.time_domain`),
    the margin brought to its fixed point and the solution checked re-flown, as for the point
    mass (``progress``: the call's tqdm bar, or None). ``guess_path``: another mesh's
    optimal flight, the guess when given (no inner solve
    of the point mass); the result is without the estimate of the gap. With ``full=False``
    (a companion mesh) a :class:`_MeshEnergy`, the command not flown again."""
    model = scenario.vehicle.dynamics
    # the encounter of the ideal point mass: the same detection point, and the rejoin point
    # where its CCM maneuver (flown exactly) regains the line, so that the optimum for the
    # vehicle and the point mass's solve for the same end point
    ideal = scenario.replace(
        vehicle=dataclasses.replace(scenario.vehicle, dynamics=PointMass()), radius_solution=None
    )  # the radius kept, as sized for the vehicle
    exact = simulate(ideal)
    t_det, t_rej = exact.event_time(1), exact.event_time(4)
    if exact.plan is None or not exact.plan.needed or not math.isfinite(t_rej):
        raise InvalidParameterError(
            "scenario", scenario.name or scenario, "its CCM replay has no complete maneuver"
        )
    speed, r_obs, a_max = scenario.speed, scenario.obstacle.radius, scenario.vehicle.a_max
    frame, origin = _frame(exact.plan), np.asarray(exact.plan.detection_point, dtype=float)
    end = exact.position[np.searchsorted(exact.t, t_rej)]
    length = float((end - origin) @ frame[0])
    center = np.asarray(scenario.obstacle.center, dtype=float)
    x0 = model.initial_state(origin, speed * frame[0])
    dims, n, n_sub = (1 if space == "plane" else 2), n_intervals, clearance_samples
    ref = ccm  # warm_start="ccm": the CCM replay of this vehicle, from detection to its rejoin
    if guess_path is not None:  # another mesh's optimum for this vehicle
        ref = guess_path
    elif warm_start == "cold":  # the ideal point mass's optimum, which knows nothing of CCM
        pm, _ = _point_mass_avoidance(ideal, n, "cold", space, t_max, n_sub, exact, None,
                                      options, "ipopt")  # fmt: skip
        ref = ccm if pm.trajectory is None else pm.trajectory
    inside = (ref.region >= 1) & (ref.region <= 3)
    t0 = ref.t[inside][0]
    guess = _vehicle_guess(model, x0, ref.t[inside] - t0, ref.position[inside],
                           ref.velocity[inside],
                           np.cross(ref.turn_rate[inside], ref.velocity[inside]), n)  # fmt: skip
    kappa = a_max / speed**2 if math.isfinite(a_max) else 1.0 / r_obs if r_obs > 0 else 0.0
    margin = clearance_margin(speed * guess["t"][-1] / ((n - 2) * n_sub), 0.0, kappa, r_obs)
    need, solve_time, iterations, solves, consistent = math.nan, 0.0, 0, 0, False
    with contextlib.nullcontext():
        while True:
            t_start = time.perf_counter()
            sol = solve_vehicle(model, x0, frame, length, center, r_obs + margin, a_max, dims,
                                guess, n, n_sub, t_max, options,
                                progress=progress)  # fmt: skip
            solve_time += time.perf_counter() - t_start
            iterations, solves = iterations + sol["iterations"], solves + 1
            if not sol["success"]:
                need = math.nan
                break
            # bounds that the free end intervals do not move from solve to solve: every
            # interval is at most duration / (n - 2) long, and the curvature at most the
            # limit's (the flown |a_lat| <= a_max), unless the path reads more
            spacing = sol["speed_max"] * sol["duration"] / (n - 2) / n_sub
            need = clearance_margin(spacing, 0.0, max(sol["curvature_max"], kappa), r_obs)
            consistent = need <= margin <= need * (1.0 + MARGIN_RTOL)
            if consistent or solves == MARGIN_SOLVES:
                break
            margin, guess = need * (1.0 + 0.5 * MARGIN_RTOL), sol["guess"]
    if not full:
        return _MeshEnergy(sol["energy"] if sol["success"] else math.nan, sol["status"],
                           iterations, solve_time)  # fmt: skip
    common = dict(ccm=ccm, n_intervals=n, warm_start=warm_start, iterations=iterations,
                  solve_time=solve_time, margin=margin, margin_needed=need, solves=solves,
                  stats=sol["stats"], multipliers={k[4:]: v for k, v in sol.items()
                                                   if k.startswith("lam_")})  # fmt: skip
    if not sol["success"]:
        nan = math.nan
        return OptimalAvoidance(trajectory=None, feasible=False, status=sol["status"],
                                detail="", energy=nan, duration=nan, path_length=nan,
                                peak_a_lat=nan, min_distance=nan,
                                resimulated_min_distance=nan, rejoin_error=nan,
                                rejoin_heading_error=nan, **common)  # fmt: skip
    traj, nodes, flown, resim_energy = _vehicle_flight_path(
        model, scenario, ccm, frame, x0, t_det, sol["command"], sol["t"], a_max,
        command_before=sol["command_before"],
    )  # fmt: skip
    inside = (traj.region >= 1) & (traj.region <= 3)
    distance = float(np.min(np.linalg.norm(sol["dense"] - center, axis=1)))
    resim_distance = float(np.min(np.linalg.norm(traj.position[inside] - center, axis=1)))
    target = origin + length * frame[0]
    v_end = flown[-1, 3:6]
    rejoin = float(np.linalg.norm(flown[-1, 0:3] - target))
    heading = float(math.atan2(np.linalg.norm(np.cross(v_end, frame[0])), v_end @ frame[0]))
    state_error = float(np.max(np.linalg.norm(nodes[:, 0:3] - sol["states"][:, 0:3], axis=1)))
    tol = VERIFY_RTOL * length
    checks = [
        (distance >= r_obs - tol, f"passes {distance:.6g} m from the obstacle center, inside "
         f"its radius {r_obs:.6g} m"),
        (resim_distance >= r_obs - tol, f"re-flown, passes {resim_distance:.6g} m from the "
         f"obstacle center, inside its radius {r_obs:.6g} m"),
        (traj.a_lat_peak <= a_max * (1 + VERIFY_RTOL), f"peak flown a_lat "
         f"{traj.a_lat_peak:.6g} m/s^2 > a_max {a_max:.6g} m/s^2"),
        (rejoin <= tol, f"re-flown, ends {rejoin:.3g} m from the rejoin point"),
        (heading <= 1e-6, f"re-flown, ends {heading:.3g} rad off the commanded direction"),
        (state_error <= tol, f"re-flown, the states at the nodes are {state_error:.3g} m "
         "from the transcription's"),
        (sol["duration"] <= t_max * (1 + VERIFY_RTOL), f"duration {sol['duration']:.6g} s > "
         f"max_duration {t_max:.6g} s"),
    ]  # fmt: skip
    failed = "; ".join(text for ok, text in checks if not ok)
    status = "Constraints_Violated" if failed else sol["status"]
    if not consistent:
        note = (f"after {solves} solves the clearance margin imposed, {margin:.6g} m, and the "
                f"margin the solution needs, {need:.6g} m, differ by more than MARGIN_RTOL "
                f"{MARGIN_RTOL:g}")  # fmt: skip
        status = status if failed else "Margin_Not_Converged"
        failed = f"{failed}; {note}" if failed else note
    optimum = VehicleOptimum(model=model, t=sol["t"], states=sol["states"],
                             command=sol["command"], resimulated_states=nodes,
                             state_error=state_error, resimulated_energy=resim_energy,
                             regularization=sol["regularization"],
                             command_before=sol["command_before"])  # fmt: skip
    t_flown = np.append(0.0, sol["t"][:-1, None] + np.diff(sol["t"])[:, None]
                        * np.arange(1, 17) / 16).ravel()  # fmt: skip
    path_length = float(np.trapezoid(np.linalg.norm(flown[:, 3:6], axis=1), t_flown))
    return OptimalAvoidance(
        trajectory=traj, feasible=not failed, status=status, detail=failed,
        energy=sol["energy"], duration=sol["duration"], path_length=path_length,
        peak_a_lat=traj.a_lat_peak, min_distance=distance,
        resimulated_min_distance=resim_distance, rejoin_error=rejoin,
        rejoin_heading_error=heading, vehicle=optimum, **common,
    )  # fmt: skip


def optimal_avoidance(
    scenario: Scenario,
    n_intervals: int = 40,
    warm_start: str = "cold",
    space: str = "plane",
    max_duration: float | None = None,
    clearance_samples: int = 16,
    ccm: Trajectory | None = None,
    progress: bool = False,
    solver: str = "ipopt",
    gap_rtol: float = GAP_RTOL,
    **ipopt_options,
) -> OptimalAvoidance:
    """Least-energy avoidance path for a scenario's vehicle and obstacle (beyond the thesis).

    Parameters
    ----------
    scenario : Scenario
        The encounter; its vehicle's ``a_max`` bounds the lateral acceleration (an unlimited
        vehicle leaves it unbounded).
    n_intervals : int, default 40
        Mesh intervals along the track (for a vehicle model, in time) of the first solve. The
        result is on this mesh unless its estimated gap to the continuous optimum exceeds
        ``gap_rtol``, when the mesh is doubled (Notes).
    warm_start : {"cold", "ccm"}, default "cold"
        Initial guess: a smooth bump that knows only the obstacle, or the CCM replay's path.
        Both reach the same optimum (the margin is sized on the solution); the bump is the
        default because it gets there in fewer iterations: on Table 5's grid 6-14 against
        15-19, in about half the time or less, the CCM path being a poor guess for a maneuver
        that spends a tenth of its energy.
    space : {"plane", "3d"}, default "plane"
        Search in the CCM's plane of maneuver, or in 3D (both cross-track directions free).
    max_duration : float, optional
        Upper bound on the maneuver time [s] (the time is otherwise free).
    clearance_samples : int, default 16
        Points per interval where the clearance is imposed. The clearance margin, the main
        error of the transcription, shrinks with the square of the sample spacing: 16 an
        interval at 40 intervals gives the energy of 8 at 80, in about the time of 8 at 40.
    ccm : Trajectory, optional
        A CCM replay of this encounter (default: ``simulate(scenario)``): it fixes the
        detection and rejoin points, and is the guess of ``warm_start="ccm"``. Its
        scenario must have the same start, velocity, obstacle, detection distance and vehicle
        (to :data:`ENCOUNTER_RTOL`); its radius, objective, plane and turn may differ, since
        they choose the CCM maneuver, whose detection and rejoin points the optimum keeps.
    progress : bool, default False
        Show a tqdm bar on standard error counting Ipopt's iterations (over every solve of
        the call: the problem is solved again until the clearance margin is consistent with
        the solution).
    solver : {"ipopt", "fatrop"}, default "ipopt"
        ``"ipopt"``: today's transcription and re-flight, every number as it always was.
        ``"fatrop"``: the fast path, the same problem ordered stage by stage
        (:mod:`~ccm_opt.ocp.stagewise`) and solved by the structure-exploiting fatrop, its
        functions compiled when :func:`~ccm_opt.ocp.stagewise.compile_fatrop_path` has compiled
        them once on this machine (otherwise evaluated by CasADi's virtual machine), re-solves of
        the margin fixed point started from the last solution, and the re-flight by RK4
        along the track, its steps ending on the mesh's nodes, in one CasADi call (it agrees
        with the CVODES re-flight to about 1e-7 m); on Table 5's grid its energy agrees with
        Ipopt's to 1e-8 (relative). The ideal point mass only; it takes no solver options.
    gap_rtol : float, default :data:`GAP_RTOL` (5e-4)
        The estimated gap to the continuous optimum, relative, the result must meet: while
        it is larger, the mesh is doubled, at most :data:`MAX_REFINEMENTS` times (``inf``:
        the estimate alone, never a refinement).
    **ipopt_options
        Passed to Ipopt, vetted before any work.

    Returns
    -------
    OptimalAvoidance
        The trajectory, energy, clearance checks, Ipopt's statistics and multipliers, the
        estimated continuous optimum and the gap to it (``estimated_optimum``,
        ``estimated_gap``); its ``status`` is a code of :data:`STATUSES`.

    Raises
    ------
    InvalidParameterError
        For a bad argument (a ``gap_rtol`` that is not > 0), a ``ccm`` that is not a CCM
        replay of this encounter, an Ipopt
        option value Ipopt rejects, or a scenario whose CCM replay has no complete maneuver
        (no obstacle on the way: nothing to avoid); for a vehicle model (Notes), a moving
        obstacle (``scenario.obstacle``) or a model not commanded by an acceleration
        (``vehicle.dynamics``).
    TypeError
        For a keyword that is neither a parameter nor an Ipopt option, before any work.

    Notes
    -----
    The start and end points, both on the commanded line, are those of the CCM replay:
    detection at distance dd, rejoin where the CCM's third arc ends (2 d along the track).
    The clearance is imposed at ``clearance_samples`` points an interval against the obstacle
    radius plus a margin m, the largest dip of the path below its samples
    (:func:`clearance_margin`: ``m ~ (1 / R + kappa) ds**2 / 8`` for obstacle radius R,
    sample spacing ds along the path and largest curvature kappa), so the continuous path
    clears the obstacle too, which the dense samples and the re-simulation check. The margin
    depends on the solution (its largest slope and curvature), so it is found as a fixed
    point: a first margin from the guess; after each solve, the margin the solution needs;
    solved again, from the last solution, with that margin (raised by half of
    :data:`MARGIN_RTOL`) until ``needed <= imposed <= needed (1 + MARGIN_RTOL)``. The answer
    is thus that of one problem, whatever the guess: both warm starts agree to 1e-5
    (relative) on every row of Table 5's grid, and at V = 75 m/s, dd = 400 m so do CCM
    guesses flown at radii of 100, 209.39 and 300 m. At most :data:`MARGIN_SOLVES` solves are
    made; a margin still inconsistent after them is reported as
    ``status="Margin_Not_Converged"``. On Table 5's grid at 40 intervals of 8 samples the
    margin is 6-107 mm (it grows with the square of the sample spacing, ``2 dd / 320``), and
    more ``clearance_samples`` shrink it quadratically (the default 16: a quarter). On the
    same mesh, the clearance sampled without a margin is a relaxation (a lower bound on the
    energy, its path possibly inside the obstacle between samples) and with the margin a
    restriction (an upper bound, its path certified clear): at dd = 400 m, 387.70 against
    387.97 m^2/s^3 with 8 samples an interval, 387.77 with 16 and 387.71 with 32.

    The gap to the continuous optimum is estimated a posteriori, by Richardson extrapolation
    (:func:`extrapolated_optimum`): after the solve on ``n`` intervals, the same problem is
    solved on a companion mesh of ``n // 2`` intervals (of ``2 n`` below 8), started from the
    first solution resampled on its nodes, and, the error being of second order in the
    interval (the clearance margin, ``O(ds**2)``, dominates it),
    ``E* = E_n + (E_n - E_c) / (r**2 - 1)`` with ``r = n / n_c``; ``estimated_gap`` is
    ``E_n / E* - 1``. While it exceeds ``gap_rtol`` the mesh is doubled, each new mesh
    started from the last solution, and the estimate is taken from the last two meshes;
    ``meshes`` lists every mesh solved with its energy, and ``iterations`` and
    ``solve_time`` count every solve. A gap still above ``gap_rtol`` after
    :data:`MAX_REFINEMENTS` doublings, or a companion mesh without a path (no estimate:
    NaN), is said in ``detail``; neither changes ``feasible``, which judges the path
    returned. Checked against optima computed independently (tests): on Table 5's
    dd = 300 and 400 m the default result is within 1.0e-4 and 1.8e-4 of the optimum that
    meshes of up to 320 intervals converge to (905.03 and 387.70 m^2/s^3), and the estimate
    within 1e-5 of it; for ``FirstOrderLag(0.1)`` on dd = 300 m, 913.49 against 913.44 (40
    and 80 intervals extrapolated), the estimate from 20 intervals, not yet asymptotic for a
    lag, erring on the safe side (4.3e-4 against 5e-5). Against a moving obstacle the error
    falls at about first order (a crossing intruder at 25 m/s: 146.017, 145.902 and 145.814
    m^2/s^3 at 20, 40 and 320 intervals), and the estimate takes ``p = 1``.

    A moving obstacle (:class:`~ccm_opt.sim.obstacles.ConstantVelocity` or
    :class:`~ccm_opt.sim.obstacles.Track`; beyond the thesis, Sec. 7.1) is taken from the
    scenario alone, not from the CCM replay (whose law reads the obstacle where it is at
    detection): detection is the earliest ``t >= 0`` with ``|start + v t - c(t)| = dd``,
    closed form on each straight piece of the relative motion (the smaller root of a
    quadratic); the maneuver is ``L = 2 V (t_c - t_det)`` long, symmetric about the straight
    flight's closest approach ``t_c`` (today's ``2 d`` for an obstacle at rest), lengthened
    (once per turn of a track) until that flight, continued from the rejoin point on
    schedule, keeps out of the avoidance sphere. The clearance is imposed against the
    obstacle where it is when the vehicle reaches each sample (the time is a state of the
    transcription, :mod:`~ccm_opt.ocp.transcription`), with the margin of
    :func:`clearance_margin` for a moving centre, and checked on the path's dense samples,
    re-flown, and on the straight flight after the rejoin (which the solution reaches later
    than on schedule: a miss there is ``"Constraints_Violated"``). The plane of the search is
    the scenario's; the cold guess dodges away from where the straight flight passes the
    obstacle (against its drift when it would pass through the centre: behind a crossing
    intruder). Limits: the speed is fixed and the heading within ``atan(MAX_SLOPE)`` = 70 deg
    of the commanded direction, so the vehicle cannot wait or turn back; an intruder that
    only such a path escapes (overtaking the vehicle from behind at close range, a fast one
    that sweeps the line) leaves Ipopt without a path: its status, with ``detail`` naming the
    limit. A zero velocity is an obstacle at rest: today's problem, exactly.

    A vehicle whose dynamics are not the ideal point mass (``scenario.vehicle.dynamics``: a
    lag, a bank-to-turn model, :class:`~ccm_opt.sim.dynamic_models.GravityPointMass`) is planned
    for with its own model (:mod:`~ccm_opt.ocp.time_domain`: a time-domain collocation whose state
    is the model's and whose control is the command), between the detection and rejoin
    points of the ideal point mass's CCM replay (the same track length, so that the two
    optima compare), ending there on the line, in the commanded direction, its own states
    at rest; the cost is the flown ``integral |a_lat|**2 dt``, what the replay measures. The
    ``"cold"`` start is then the point mass's optimum, ``"ccm"`` the vehicle's CCM replay
    (``ccm``); the result's ``vehicle`` holds the model's states and the command, and the
    checks add the re-flown states at the nodes (within :data:`VERIFY_RTOL` of the track
    length of the transcribed ones). An obstacle that moves is refused for such a vehicle.

    ``feasible`` is judged on the path, not on Ipopt's status alone: a converged path must
    clear the obstacle on its dense samples and when re-flown, keep ``|a_lat| <= a_max``,
    end on the rejoin point with the commanded direction and meet ``max_duration``, each to
    :data:`VERIFY_RTOL`; otherwise ``status="Constraints_Violated"`` and ``detail`` says
    which check failed, by how much (the path is kept, for inspection).

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.ocp.driver import optimal_avoidance
    >>> best = optimal_avoidance(thesis.scenario(1))
    >>> best.feasible, best.energy < best.ccm.metrics().energy
    (True, True)
    """
    scenario, t_max, options, gap_rtol = _arguments(
        "optimal_avoidance", scenario, n_intervals, warm_start, space, max_duration,
        clearance_samples, ccm, progress, ipopt_options, solver, gap_rtol,
    )  # fmt: skip
    vehicle = not isinstance(scenario.vehicle.dynamics, PointMass | AnglePointMass)
    if vehicle:
        _vehicle_checks(scenario)
    ccm = simulate(scenario) if ccm is None else ccm
    # one bar for the whole call: every mesh's iterations, the companion's too
    bar = tqdm(unit="it", desc="optimal_avoidance (Ipopt iterations)") if progress else None
    if vehicle:

        def solve(n, previous, full=True):
            path = None if previous is None else previous[0].trajectory
            return _vehicle_avoidance(scenario, n, warm_start, space, t_max,
                                      clearance_samples, ccm, bar, options,
                                      guess_path=path, full=full), None  # fmt: skip
    else:

        def solve(n, previous, full=True):
            return _point_mass_avoidance(scenario, n, warm_start, space, t_max,
                                         clearance_samples, ccm, bar, options, solver,
                                         None if previous is None else previous[1],
                                         full)  # fmt: skip

    # energies below the solver's tolerance on the scaled cost (V**3 / L times 1e-8) are a
    # straight flight's zero, whose gap is 0
    floor = IPOPT_DEFAULTS["tol"] * scenario.speed**3 / scenario.detection_distance
    # the order of the error in the interval: measured 2 at rest, about 1 against a moving
    # obstacle (Notes), where the second-order estimate would fall short of the gap
    order = 1.0 if is_moving(scenario.obstacle) else 2.0
    with contextlib.nullcontext() if bar is None else bar:
        return _estimated(solve, n_intervals, gap_rtol, floor, order)


def _point_mass_avoidance(scenario, n_intervals, warm_start, space, t_max, clearance_samples,
                          ccm, progress, options, solver, previous=None,
                          full=True) -> tuple:  # fmt: skip
    """One mesh of :func:`optimal_avoidance` for the ideal point mass: the transcription
    (:mod:`~ccm_opt.ocp.transcription`, or :mod:`~ccm_opt.ocp.stagewise` for fatrop) with
    its margin brought to the fixed point, flown again and checked (``progress``: the
    call's tqdm bar, or None). ``previous``: the local
    solution of another mesh, the guess (resampled on this mesh's nodes) when given. Returns
    the result, without the estimate of the gap, and the local solution; with ``full=False``
    (a companion mesh, whose energy alone is read) a :class:`_MeshEnergy`, the path neither
    flown again nor checked."""
    speed, r_obs = scenario.speed, scenario.obstacle.radius
    a_max = scenario.vehicle.a_max
    dims = 1 if space == "plane" else 2
    _turn_times(scenario.obstacle)  # refuses a motion the transcription cannot follow
    moving = is_moving(scenario.obstacle)  # a zero velocity is at rest: the static problem
    if moving:
        enc = _moving_encounter(scenario, MAX_SLOPE)
        t_det, frame, origin = enc["t_det"], enc["frame"], enc["origin"]
        length, obstacle, motion, ratios = (enc["length"], enc["obstacle"], enc["motion"],
                                            enc["ratios"])  # fmt: skip
        t_rej = math.nan
    else:
        t_det, t_rej = ccm.event_time(1), ccm.event_time(4)
        if ccm.plan is None or not ccm.plan.needed or not math.isfinite(t_rej):
            raise InvalidParameterError(
                "scenario", scenario.name or scenario, "its CCM replay has no complete maneuver"
            )
        frame, origin = _frame(ccm.plan), np.asarray(ccm.plan.detection_point, dtype=float)
        end = ccm.position[np.searchsorted(ccm.t, t_rej)]
        length = float((end - origin) @ frame[0])
        center = np.asarray(scenario.obstacle.center, dtype=float)
        obstacle, motion, ratios = frame @ (center - origin), None, (0.0, 0.0)
    x_nodes = np.linspace(0.0, length, n_intervals + 1)
    if warm_start == "ccm":
        if moving and not np.any((ccm.region >= 1) & (ccm.region <= 3)):
            raise InvalidParameterError(
                "warm_start", warm_start, "the CCM replay flies no maneuver to start from"
            )
        guess = _ccm_guess(ccm, frame, origin, x_nodes, dims)
    else:  # for a moving obstacle, around where the straight flight passes it
        guess = _cold_guess(enc["at_cpa"] if moving else obstacle, r_obs, x_nodes, dims)
    if previous is not None:  # another mesh's solution: a far better guess than either
        guess = _resampled(previous, x_nodes)
    spacing = length / n_intervals / clearance_samples
    kappa = _max_curvature(guess[1], guess[2])
    if math.isfinite(a_max):
        kappa = min(kappa, a_max / speed**2)
    # a first margin from the guess; the fixed point below makes the answer independent of it
    margin, need = _margin_needed(spacing, guess[1], kappa, r_obs, ratios), math.nan
    if previous is not None:  # what another mesh's solution needs at this spacing: mostly
        _, _, qs, us = path_samples(previous, per_interval=_CURVATURE_SAMPLES)  # one solve
        margin = _margin_needed(spacing, qs, _max_curvature(qs, us), r_obs, ratios)
        margin *= 1.0 + 0.5 * MARGIN_RTOL
    solve_time, iterations, solves, consistent = 0.0, 0, 0, False
    bar = _NoBar() if progress is None else progress  # the call's one bar, or none
    with contextlib.nullcontext():
        while True:
            t0 = time.perf_counter()
            if solver == "ipopt":
                sol = solve_local(speed, a_max, obstacle, r_obs + margin, length, dims, guess,
                                  n_intervals, clearance_samples, t_max, options,
                                  progress=progress, motion=motion)  # fmt: skip
            else:  # from the last solution's multipliers too, when re-solving
                sol = solve_stagewise(speed, a_max, obstacle, r_obs + margin, length, dims,
                                      guess, n_intervals, clearance_samples, t_max,
                                      motion=motion, warm=sol if solves else None)  # fmt: skip
                bar.update(sol["iterations"])
            solve_time += time.perf_counter() - t0
            iterations, solves = iterations + sol["iterations"], solves + 1
            if not sol["success"]:
                need = math.nan
                break
            _, _, qs, us = path_samples(sol, per_interval=_CURVATURE_SAMPLES)
            need = _margin_needed(spacing, qs, _max_curvature(qs, us), r_obs, ratios)
            consistent = need <= margin <= need * (1.0 + MARGIN_RTOL)
            if consistent or solves == MARGIN_SOLVES:
                break
            # the middle of the band: the next solution's need moves by far less than that
            margin, guess = need * (1.0 + 0.5 * MARGIN_RTOL), (sol["y"], sol["q"], sol["u"])
    if not full:
        return _MeshEnergy(sol["energy"] if sol["success"] else math.nan, sol["status"],
                           iterations, solve_time), sol  # fmt: skip
    multipliers = {k[4:]: v for k, v in sol.items() if k.startswith("lam_")}
    common = dict(ccm=ccm, n_intervals=n_intervals, warm_start=warm_start,
                  iterations=iterations, solve_time=solve_time, margin=margin,
                  margin_needed=need, solves=solves, stats=sol["stats"],
                  multipliers=multipliers)  # fmt: skip
    if not sol["success"]:
        nan = math.nan
        detail = ""
        if moving:
            detail = (
                f"no path found within headings of {math.degrees(math.atan(MAX_SLOPE)):.0f}"
                " deg of the commanded direction (the along-track transcription's "
                "limit), at constant speed, from detection to the rejoin point"
            )
        return OptimalAvoidance(trajectory=None, feasible=False, status=sol["status"],
                                detail=detail, energy=nan, duration=nan, path_length=nan,
                                peak_a_lat=nan, min_distance=nan,
                                resimulated_min_distance=nan, rejoin_error=nan,
                                rejoin_heading_error=nan, **common), None  # fmt: skip
    obstacle_now = scenario.obstacle
    if moving:
        after = _relative_pieces(obstacle_now, origin + length * frame[0]
                                 - np.asarray(scenario.velocity) * (t_det + sol["duration"]),
                                 scenario.velocity, t_det + sol["duration"], math.inf)  # fmt: skip
        continued, t_close = _closest(after)
        tail = max(sol["duration"], 2.0 * (t_close - t_det - sol["duration"]))
        traj = _straight_flight_path(sol, scenario, frame, origin, speed, t_det, a_max, tail)
        inside = (traj.region >= 1) & (traj.region <= 3)
        center = obstacle_now.position(traj.t[inside])
        resim = _reflight(solver)(sol, frame, origin, speed,
                                  lambda t: obstacle_now.position(t_det + t), t_det)  # fmt: skip
    else:
        traj = _flight_path(sol, ccm, frame, origin, speed, t_det, t_rej, a_max)
        inside = (traj.region >= 1) & (traj.region <= 3)
        resim = _reflight(solver)(sol, frame, origin, speed, center, t_det)
    distance = float(np.min(np.linalg.norm(traj.position[inside] - center, axis=1)))
    failed = _verify(sol, traj, resim, center, r_obs, a_max, t_max, length)
    if moving and not continued >= r_obs * (1 - VERIFY_RTOL):
        note = (
            f"after the rejoin, flying on along the commanded line passes "
            f"{continued:.6g} m from the obstacle center, inside its radius {r_obs:.6g} m"
        )
        failed = f"{failed}; {note}" if failed else note
    status = "Constraints_Violated" if failed else sol["status"]
    if not consistent:  # a failed check keeps its status; the margin joins the detail
        note = (f"after {solves} solves the clearance margin imposed, {margin:.6g} m, and the "
                f"margin the solution needs, {need:.6g} m, differ by more than MARGIN_RTOL "
                f"{MARGIN_RTOL:g}")  # fmt: skip
        status = status if failed else "Margin_Not_Converged"
        failed = f"{failed}; {note}" if failed else note
    return OptimalAvoidance(
        trajectory=traj, feasible=not failed, status=status, detail=failed,
        energy=sol["energy"], duration=sol["duration"], path_length=speed * sol["duration"],
        peak_a_lat=traj.a_lat_peak, min_distance=distance, resimulated_min_distance=resim[0],
        rejoin_error=resim[1], rejoin_heading_error=resim[2], **common,
    ), sol  # fmt: skip


def compare_with_optimal(scenario: Scenario, **options) -> pd.DataFrame:
    """CCM with the thesis's radius, CCM with the energy-optimal radius, and the optimum.

    Parameters
    ----------
    scenario : Scenario
        The encounter; its vehicle's limits size both CCM radii with
        :func:`ccm_opt.optimize_radius` (objectives ``"thesis"`` and ``"energy"``). Against a
        moving obstacle the radii are sized as for the obstacle at rest, and the CCM against
        an intruder (:class:`~ccm_opt.IntruderGuidance`) keeps that sphere from the obstacle
        as it moves.
    **options
        Passed to :func:`optimal_avoidance` (``n_intervals``, ``warm_start``, ``space``,
        ``max_duration``, ``clearance_samples``, ``progress`` and Ipopt options), all checked
        before any flight.

    Returns
    -------
    pandas.DataFrame
        Rows ``ccm_thesis``, ``ccm_energy``, ``optimal``; columns ``r_sphere`` [m],
        ``energy`` [m^2/s^3], ``energy_ratio`` (energy over the optimum's), ``peak_a_lat_g``
        [g], ``min_distance`` [m] (smallest distance to the obstacle center, as
        ``metrics().min_distance``), ``clearance`` [m] (as ``metrics().clearance``: how far the
        path stays outside the radius it must keep out of, ``r_sphere`` for the CCM rows and
        the physical obstacle radius for the optimum, which has no avoidance sphere),
        ``duration`` [s], ``path_length`` [m] and ``note`` (how the radius was chosen, the
        optimum's status and detail, or why a variant could not be flown: an energy-optimal
        radius on the obstacle bound is the obstacle's own surface).

    Raises
    ------
    InvalidParameterError
        As :func:`optimal_avoidance`, and when the vehicle's limits leave no CCM radius.
    TypeError
        For a keyword that :func:`optimal_avoidance` does not take and that is not an Ipopt
        option, before any flight.

    Examples
    --------
    >>> from ccm_opt import Obstacle, Scenario, Vehicle
    >>> from ccm_opt.ocp.driver import compare_with_optimal
    >>> import ccm_opt
    >>> s = Scenario([0, 0, 0], [75, 0, 0], Obstacle([1100, 0, 0], 50.0), 157.0, 300.0,
    ...              vehicle=Vehicle(a_max=5 * ccm_opt.G0))
    >>> table = compare_with_optimal(s)
    >>> bool(table.loc["optimal", "energy"] <= table["energy"].min())
    True
    >>> bool(0.0 <= table.loc["optimal", "clearance"] < 0.05)  # grazes the obstacle
    True
    """
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    own = {k: options[k] for k in _COMPARE_OPTIONS if k in options}
    ipopt = {k: v for k, v in options.items() if k not in own}
    if "ccm" in ipopt:
        raise TypeError("compare_with_optimal() flies its own CCM replays: it takes no 'ccm'")
    defaults = {"n_intervals": 40, "warm_start": "cold", "space": "plane", "max_duration": None,
                "clearance_samples": 16, "progress": False}  # fmt: skip
    _arguments("compare_with_optimal", scenario, **{**defaults, **own}, ccm=None,
               ipopt_options=ipopt)  # fmt: skip
    if not math.isfinite(scenario.vehicle.a_max):
        raise InvalidParameterError("vehicle.a_max", scenario.vehicle.a_max,
                                    "sizing the CCM radii needs a finite limit")  # fmt: skip
    if scenario.obstacle.radius <= 0:
        raise InvalidParameterError("obstacle.radius", scenario.obstacle.radius,
                                    "sizing the CCM radii needs a radius > 0")  # fmt: skip
    rows, flights = {}, {}
    moving = is_moving(scenario.obstacle)
    for label, objective in (("ccm_thesis", "thesis"), ("ccm_energy", "energy")):
        spec = "optimal"
        if moving:  # the sphere sized as for the obstacle at rest, kept from it as it moves
            spec = optimize_radius(scenario.speed, scenario.detection_distance,
                                   scenario.obstacle.radius, scenario.vehicle.a_max,
                                   objective=objective)  # fmt: skip
        try:
            flights[label] = simulate(scenario.replace(r_sphere=spec, objective=objective))
        except InvalidParameterError as err:  # e.g. the radius is the obstacle's own surface
            rows[label] = {"note": f"not flown: {err}"}
    if not flights:
        raise InvalidParameterError("scenario", scenario.name or scenario,
                                    "the vehicle's limits leave no CCM radius to fly")  # fmt: skip
    best = optimal_avoidance(scenario, ccm=next(iter(flights.values())), **options)
    for label, traj in flights.items():
        m = traj.metrics()
        rows[label] = {"r_sphere": traj.r_sphere, "energy": m.energy,
                       "peak_a_lat_g": m.peak_a_lat_max / G0, "min_distance": m.min_distance,
                       "clearance": m.clearance, "duration": m.maneuver_duration,
                       "path_length": m.path_length, "note": traj.radius_source}  # fmt: skip
    optimal = best.trajectory.metrics() if best.trajectory is not None else None
    note = f"{best.status}: {best.detail}" if best.detail else best.status
    rows["optimal"] = {"r_sphere": math.nan, "energy": best.energy,
                       "peak_a_lat_g": best.peak_a_lat / G0,
                       "min_distance": optimal.min_distance if optimal else math.nan,
                       "clearance": optimal.clearance if optimal else math.nan,
                       "duration": best.duration, "path_length": best.path_length,
                       "note": note}  # fmt: skip
    order = ["ccm_thesis", "ccm_energy", "optimal"]
    table = pd.DataFrame([rows[k] for k in order], index=order)
    table.insert(2, "energy_ratio", table["energy"] / best.energy)
    return table
