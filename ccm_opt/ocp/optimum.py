"""The result of :func:`~ccm_opt.ocp.driver.optimal_avoidance`: the path and how it was found."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import pandas as pd

from ..optimize.results import IPOPT_STATUSES
from ..sim.trajectory import FlightPath, Trajectory
from .time_domain import VehicleOptimum

__all__ = ["STATUSES", "VERIFY_RTOL", "OptimalAvoidance"]

STATUSES = (*IPOPT_STATUSES, "Constraints_Violated", "Margin_Not_Converged")
"""Every ``status`` of :class:`OptimalAvoidance`: Ipopt's return status;
``"Constraints_Violated"`` when Ipopt converged to a path that fails a check of
:data:`VERIFY_RTOL`; ``"Margin_Not_Converged"`` when :data:`MARGIN_SOLVES` solves left the
clearance margin imposed and the margin the solution needs apart by more than
:data:`MARGIN_RTOL` (the numbers are in ``detail``)."""

VERIFY_RTOL = 1e-6
"""Tolerance of the checks on a converged path, relative: lengths (the clearance of the
obstacle on the dense samples and re-flown, the rejoin point) to the track length, the peak
acceleration to ``a_max`` and the duration to ``max_duration``; the rejoin heading to 1e-6
rad."""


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
        warnings.warn(
            "OptimalAvoidance.min_clearance is deprecated: it is min_distance "
            "(to the obstacle center); clearance is min_distance - obstacle radius",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.min_distance

    @property
    def resimulated_clearance(self) -> float:
        """Deprecated alias of :attr:`resimulated_min_distance`."""
        warnings.warn(
            "OptimalAvoidance.resimulated_clearance is deprecated: it is "
            "resimulated_min_distance (to the obstacle center)",
            DeprecationWarning,
            stacklevel=2,
        )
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
        keys = [
            "feasible",
            "status",
            "detail",
            "energy",
            "duration",
            "path_length",
            "peak_a_lat",
            "min_distance",
            "clearance",
            "resimulated_min_distance",
            "rejoin_error",
            "rejoin_heading_error",
            "n_intervals",
            "warm_start",
            "iterations",
            "solve_time",
            "margin",
            "margin_needed",
            "solves",
            "estimated_optimum",
            "estimated_gap",
        ]
        return pd.Series({k: getattr(self, k) for k in keys}, name="optimal")
