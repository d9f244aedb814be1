"""NLPs on top of the models: the avoidance radius and the joint speed-radius problem.

- :mod:`~ccm_opt.optimize.radius`: :func:`optimize_radius` and :func:`optimize_radius_batch`
  (Ipopt, closed form or grid; Eqs. 6.9-6.21).
- :mod:`~ccm_opt.optimize.joint`: :func:`optimize_speed_and_radius` and
  :func:`pareto_front` (Sec. 6.4.2).
- :mod:`~ccm_opt.optimize.intruder_radius`: :func:`optimize_encounter` and
  :func:`optimize_encounter_batch` (the radius problem against an intruder).
- :mod:`~ccm_opt.optimize.vehicle_radius`: :func:`optimize_radius_for_vehicle`, the radius for a
  vehicle that lags (the lag's clearance loss as a constraint, with its multiplier).
- :mod:`~ccm_opt.optimize.direction`: :func:`optimal_direction`, the 3D avoidance plane of
  least lateral energy, potential energy or duration.
- :mod:`~ccm_opt.optimize.results`: :class:`RadiusSolution`, :class:`Multipliers` and
  :class:`KKTCertificate`.
"""

from .direction import DirectionSolution, optimal_direction
from .intruder_radius import EncounterSolution, optimize_encounter, optimize_encounter_batch
from .joint import JointMultipliers, SpeedRadiusSolution, optimize_speed_and_radius, pareto_front
from .radius import METHODS, optimize_radius, optimize_radius_batch
from .results import KKTCertificate, Multipliers, RadiusSolution
from .vehicle_radius import VehicleRadiusSolution, optimize_radius_for_vehicle

__all__ = [
    "METHODS",
    "DirectionSolution",
    "EncounterSolution",
    "JointMultipliers",
    "KKTCertificate",
    "Multipliers",
    "RadiusSolution",
    "SpeedRadiusSolution",
    "VehicleRadiusSolution",
    "optimal_direction",
    "optimize_encounter",
    "optimize_encounter_batch",
    "optimize_radius",
    "optimize_radius_batch",
    "optimize_radius_for_vehicle",
    "optimize_speed_and_radius",
    "pareto_front",
]
