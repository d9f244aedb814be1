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

from . import (
    avoidance,
    compare3d,
    experiment,
    geometry,
    guidance,
    guidance3d,
    kinematics,
    objectives,
    scenario,
    thesis,
    trajectory,
)
from .compare3d import compare_directions, compare_forms, direction_scenario
from .errors import CCMError, InvalidParameterError
from .experiment import ExperimentResult, direct_experimentation
from .geometry import G0
from .guidance import Event, ManeuverPlan, ReactiveGuidance
from .guidance3d import ThesisGuidance
from .joint import (
    JointMultipliers,
    SpeedRadiusSolution,
    optimize_speed_and_radius,
    pareto_front,
)
from .objectives import OBJECTIVES
from .optimal import OptimalAvoidance, compare_with_optimal, optimal_avoidance
from .optimize import (
    KKTCertificate,
    Multipliers,
    RadiusSolution,
    optimize_radius,
    optimize_radius_batch,
)
from .scenario import Obstacle, Scenario, Vehicle, load_scenario, save_scenario
from .simulate import Trajectory, TrajectoryMetrics, simulate
from .sweep import SweepIncompleteError, SweepResult, load_sweep, sweep
from .thesis import reproduce_table

__all__ = [
    "G0",
    "OBJECTIVES",
    "CCMError",
    "Event",
    "ExperimentResult",
    "InvalidParameterError",
    "JointMultipliers",
    "KKTCertificate",
    "ManeuverPlan",
    "Multipliers",
    "Obstacle",
    "OptimalAvoidance",
    "RadiusSolution",
    "ReactiveGuidance",
    "Scenario",
    "SpeedRadiusSolution",
    "SweepIncompleteError",
    "SweepResult",
    "ThesisGuidance",
    "Trajectory",
    "TrajectoryMetrics",
    "Vehicle",
    "avoidance",
    "compare3d",
    "compare_directions",
    "compare_forms",
    "compare_with_optimal",
    "direct_experimentation",
    "direction_scenario",
    "experiment",
    "geometry",
    "guidance",
    "guidance3d",
    "kinematics",
    "load_scenario",
    "load_sweep",
    "objectives",
    "optimal_avoidance",
    "optimize_radius",
    "optimize_radius_batch",
    "optimize_speed_and_radius",
    "pareto_front",
    "reproduce_table",
    "save_scenario",
    "scenario",
    "simulate",
    "sweep",
    "thesis",
    "trajectory",
]

__version__ = "0.1.0"
