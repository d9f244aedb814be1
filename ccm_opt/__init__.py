"""ccm_opt: the collision cone method (CCM) of reactive obstacle avoidance.

Every formula of the thesis exists once, as a CasADi expression; the optimizer, the
simulator, the tables and the plots evaluate or differentiate that one expression. The
subpackages are layers, and data moves one way, downwards::

    errors, _validation, _casadi     our exceptions, every input check, SymbolicFunction,
         |                           solvers and their options, Ctrl-C in solver calls
    models/      kinematics, geometry, cone, encounter, objectives, frames, well-clear
         |       and NMAC, geodesy  (CasADi SX), enclosing (numpy)
         |
    optimize/    radius, joint, encounter  ---> RadiusSolution, SpeedRadiusSolution,
         |                                      EncounterSolution (multipliers, KKT)
    sim/         vehicles, obstacles, sensors, scenario, guidance/ (Guidance protocol and
         |       laws: one obstacle, or a field), replay (simulate)  ---> Trajectory
    ocp/         transcription, driver (optimal_avoidance)  ---> OptimalAvoidance
         |
    studies/     thesis (tables, presets), experiment, comparisons, encounters, fields,
         |       solvers, sweeps/    ---> DataFrames, ExperimentResult, SweepResult
    export/      export_c: the law's step and the sizing as C99 (CasADi's code of the
         |       same formulas), and its software-in-the-loop check
    plots/       every figure        cli/   ccm-opt, one module per sub-command

A layer imports only from the layers above it (an import contract in ``pyproject.toml``,
checked by the tests); the names below are the public API.

Quick start::

    >>> import ccm_opt
    >>> sol = ccm_opt.optimize_radius(75.0, 300.0, 50.0, 5 * ccm_opt.G0)
    >>> round(sol.r_sphere, 1), round(sol.a_region2_g, 2)
    (157.0, 3.65)
"""

from ._casadi import SymbolicFunction
from ._version import __version__
from .errors import CCMError, InvalidParameterError, StoreLockedError, SweepIncompleteError
from .models import frames, geodesy, geometry, kinematics, objectives, well_clear
from .models.cone import collision_cone
from .models.geodesy import geodetic_to_ned, ned_to_geodetic
from .models.geometry import G0
from .models.objectives import OBJECTIVES
from .models.well_clear import DO365_PHASE1, loss_of_well_clear, nmac
from .ocp.driver import OptimalAvoidance, compare_with_optimal, optimal_avoidance
from .optimize.direction import DirectionSolution, optimal_direction
from .optimize.intruder_radius import optimize_encounter, optimize_encounter_batch
from .optimize.joint import (
    JointMultipliers,
    SpeedRadiusSolution,
    optimize_speed_and_radius,
    pareto_front,
)
from .optimize.radius import optimize_radius, optimize_radius_batch
from .optimize.results import EncounterSolution, KKTCertificate, Multipliers, RadiusSolution
from .optimize.vehicle_radius import VehicleRadiusSolution, optimize_radius_for_vehicle
from .sim import guidance, scenario, trajectory
from .sim.dynamic_models import (
    CoordinatedTurn,
    FirstOrderLag,
    GravityPointMass,
    JerkLimited,
    SecondOrderLag,
)
from .sim.guidance import (
    ClutterGuidance,
    ConeGuidance,
    Event,
    Guidance,
    GuidanceBase,
    IntruderGuidance,
    ManeuverPlan,
    ReactiveGuidance,
    ThesisGuidance,
)
from .sim.keeping import SphereKeeping, keep_sphere
from .sim.obstacles import ConstantVelocity, Obstacle, ObstacleMotion, Static, Track
from .sim.replay import BatchResult, ReplaySettings, simulate, simulate_batch
from .sim.scenario import Scenario, load_scenario, resolve_radius, save_scenario
from .sim.sensors import PerfectSensor, Sensor, SensorModel
from .sim.trajectory import Trajectory, TrajectoryMetrics
from .sim.vehicles import AnglePointMass, DynamicsBase, PointMass, Vehicle, VehicleDynamics
from .studies import encounters, experiment, thesis
from .studies.comparisons import compare_directions, compare_forms, direction_scenario
from .studies.encounters import intruder_scenario
from .studies.experiment import ExperimentResult, direct_experimentation
from .studies.fields import field_study, fly_field, random_field
from .studies.flown_plane import FlownDirection, flown_direction
from .studies.sweeps import SweepResult, load_sweep, sweep, sweep_fields
from .studies.thesis import reproduce_table

__all__ = [
    "DO365_PHASE1",
    "G0",
    "OBJECTIVES",
    "AnglePointMass",
    "BatchResult",
    "CCMError",
    "ClutterGuidance",
    "ConeGuidance",
    "ConstantVelocity",
    "CoordinatedTurn",
    "DirectionSolution",
    "DynamicsBase",
    "EncounterSolution",
    "Event",
    "ExperimentResult",
    "FirstOrderLag",
    "FlownDirection",
    "GravityPointMass",
    "Guidance",
    "GuidanceBase",
    "IntruderGuidance",
    "InvalidParameterError",
    "JerkLimited",
    "JointMultipliers",
    "KKTCertificate",
    "ManeuverPlan",
    "Multipliers",
    "Obstacle",
    "ObstacleMotion",
    "OptimalAvoidance",
    "PerfectSensor",
    "PointMass",
    "RadiusSolution",
    "ReactiveGuidance",
    "ReplaySettings",
    "Scenario",
    "SecondOrderLag",
    "Sensor",
    "SensorModel",
    "SpeedRadiusSolution",
    "SphereKeeping",
    "Static",
    "StoreLockedError",
    "SweepIncompleteError",
    "SweepResult",
    "SymbolicFunction",
    "ThesisGuidance",
    "Track",
    "Trajectory",
    "TrajectoryMetrics",
    "Vehicle",
    "VehicleDynamics",
    "VehicleRadiusSolution",
    "__version__",
    "collision_cone",
    "compare_directions",
    "compare_forms",
    "compare_with_optimal",
    "direct_experimentation",
    "direction_scenario",
    "encounters",
    "experiment",
    "field_study",
    "flown_direction",
    "fly_field",
    "frames",
    "geodesy",
    "geodetic_to_ned",
    "geometry",
    "guidance",
    "intruder_scenario",
    "keep_sphere",
    "kinematics",
    "load_scenario",
    "load_sweep",
    "loss_of_well_clear",
    "ned_to_geodetic",
    "nmac",
    "objectives",
    "optimal_avoidance",
    "optimal_direction",
    "optimize_encounter",
    "optimize_encounter_batch",
    "optimize_radius",
    "optimize_radius_batch",
    "optimize_radius_for_vehicle",
    "optimize_speed_and_radius",
    "pareto_front",
    "random_field",
    "reproduce_table",
    "resolve_radius",
    "save_scenario",
    "scenario",
    "simulate",
    "simulate_batch",
    "sweep",
    "sweep_fields",
    "thesis",
    "trajectory",
    "well_clear",
]
