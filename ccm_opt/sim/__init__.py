"""The world and its replay: vehicles, obstacles, scenarios, guidance laws, the simulator.

- :mod:`~ccm_opt.sim.vehicles`: :class:`Vehicle` (limits) and the dynamics models
  (:class:`VehicleDynamics`, :class:`PointMass`, :class:`AnglePointMass`).
- :mod:`~ccm_opt.sim.dynamic_models`: vehicles that do not fly the command exactly
  (:class:`FirstOrderLag`, :class:`SecondOrderLag`, :class:`JerkLimited`,
  :class:`CoordinatedTurn`), and :class:`GravityPointMass` (gravity and speed dynamics).
- :mod:`~ccm_opt.sim.obstacles`: :class:`Obstacle` and its motion models
  (:class:`ObstacleMotion`, :class:`Static`, :class:`ConstantVelocity`, :class:`Track`).
- :mod:`~ccm_opt.sim.sensors`: the :class:`SensorModel` protocol, :class:`PerfectSensor`
  (the thesis's, the default) and :class:`Sensor` (range, field of view, rate, noise).
- :mod:`~ccm_opt.sim.scenario`: :class:`Scenario` (one obstacle or a field; validated, TOML)
  and :func:`resolve_radius`.
- :mod:`~ccm_opt.sim.guidance`: the :class:`Guidance` protocol and its laws (one obstacle,
  or a field: :class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance`).
- :mod:`~ccm_opt.sim.replay`: :func:`simulate`, the integrator-based replay, and
  :func:`simulate_batch`, the lockstep engine that flies many encounters at once.
- :mod:`~ccm_opt.sim.keeping`: :func:`keep_sphere`, the planning margin with which a vehicle
  with dynamics keeps the sphere (shooting on the replay).
- :mod:`~ccm_opt.sim.trajectory`: :class:`Trajectory` and :class:`TrajectoryMetrics`.
"""

from .dynamic_models import (
    CoordinatedTurn,
    FirstOrderLag,
    GravityPointMass,
    JerkLimited,
    SecondOrderLag,
)
from .guidance import Guidance, GuidanceBase, ReactiveGuidance, ThesisGuidance
from .keeping import SphereKeeping, keep_sphere
from .obstacles import ConstantVelocity, Obstacle, ObstacleMotion, Static, Track
from .replay import BatchResult, ReplaySettings, simulate, simulate_batch
from .scenario import Scenario, load_scenario, resolve_radius, save_scenario
from .sensors import PerfectSensor, Sensor, SensorModel
from .trajectory import Trajectory, TrajectoryMetrics
from .vehicles import AnglePointMass, DynamicsBase, PointMass, Vehicle, VehicleDynamics

__all__ = [
    "AnglePointMass",
    "BatchResult",
    "ConstantVelocity",
    "CoordinatedTurn",
    "DynamicsBase",
    "FirstOrderLag",
    "GravityPointMass",
    "Guidance",
    "GuidanceBase",
    "JerkLimited",
    "Obstacle",
    "ObstacleMotion",
    "PerfectSensor",
    "PointMass",
    "ReactiveGuidance",
    "ReplaySettings",
    "Scenario",
    "SecondOrderLag",
    "Sensor",
    "SensorModel",
    "SphereKeeping",
    "Static",
    "ThesisGuidance",
    "Track",
    "Trajectory",
    "TrajectoryMetrics",
    "Vehicle",
    "VehicleDynamics",
    "keep_sphere",
    "load_scenario",
    "resolve_radius",
    "save_scenario",
    "simulate",
    "simulate_batch",
]
