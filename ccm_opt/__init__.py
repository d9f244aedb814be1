"""ccm_opt: the collision cone method (CCM) of reactive obstacle avoidance.

Every formula of the thesis exists once, as a CasADi expression; the optimiser, the tables
and the plots evaluate or differentiate that one expression::

    thesis.py (reference tables)
         |
    kinematics.py, geometry.py  --->  optimize.py  --->  RadiusSolution / DataFrame
    (CasADi SX functions)             (NLPs on Ipopt,    (value, multipliers,
                                       single and batch)  KKT certificate)

Quick start::

    >>> import ccm_opt
    >>> sol = ccm_opt.optimize_radius(75.0, 300.0, 50.0, 5 * ccm_opt.G0)
    >>> round(sol.r_sphere, 1), round(sol.a_region2_g, 2)
    (157.0, 3.65)
"""

from . import geometry, guidance, kinematics, objectives, scenario, thesis
from .errors import CCMError, InvalidParameterError
from .geometry import G0
from .guidance import Event, ManeuverPlan, ReactiveGuidance
from .joint import (
    JointMultipliers,
    SpeedRadiusSolution,
    optimize_speed_and_radius,
    pareto_front,
)
from .objectives import OBJECTIVES
from .optimize import (
    KKTCertificate,
    Multipliers,
    RadiusSolution,
    optimize_radius,
    optimize_radius_batch,
)
from .scenario import Obstacle, Scenario, Vehicle, load_scenario, save_scenario
from .simulate import Trajectory, TrajectoryMetrics, simulate
from .thesis import reproduce_table

__all__ = [
    "G0",
    "OBJECTIVES",
    "CCMError",
    "Event",
    "InvalidParameterError",
    "JointMultipliers",
    "KKTCertificate",
    "ManeuverPlan",
    "Multipliers",
    "Obstacle",
    "RadiusSolution",
    "ReactiveGuidance",
    "Scenario",
    "SpeedRadiusSolution",
    "Trajectory",
    "TrajectoryMetrics",
    "Vehicle",
    "geometry",
    "guidance",
    "kinematics",
    "load_scenario",
    "objectives",
    "optimize_radius",
    "optimize_radius_batch",
    "optimize_speed_and_radius",
    "pareto_front",
    "reproduce_table",
    "save_scenario",
    "scenario",
    "simulate",
    "thesis",
]

__version__ = "0.1.0"
