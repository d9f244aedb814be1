"""Guidance laws: one declared interface (:class:`Guidance`), several laws.

- :mod:`~ccm_opt.sim.guidance.base`: the :class:`Guidance` protocol, the whole contract the replay
  reads, its defaults in :class:`GuidanceBase`, and what every law shares (:class:`Event`,
  :class:`RegionLaw`, :class:`ManeuverPlan`, :class:`Region`, the transition rules of Sec. 5.1,
  :data:`TRANSITIONS`).
- :mod:`~ccm_opt.sim.guidance.planar`: :class:`ReactiveGuidance`, the CCM of Ch. 4 in a
  plane, which is also the geometric form of the 3D maneuver (an avoidance plane).
- :mod:`~ccm_opt.sim.guidance.thesis_form`: :class:`ThesisGuidance`, the thesis's 3D
  equations (Eqs. 5.1-5.5).
- :mod:`~ccm_opt.sim.guidance.intruder`: :class:`IntruderGuidance`, the three-arc CCM
  against a moving obstacle (:func:`plan_intruder`), triggered by range or by DO-365's
  modified tau (:data:`TRIGGERS`, :func:`tau_trigger_signal`).
- :mod:`~ccm_opt.sim.guidance.cone_law`: :class:`ConeGuidance`, the classical collision-cone
  law (the relative velocity held on the cone's edge), the comparison for intruders.
- :mod:`~ccm_opt.sim.guidance.clutter_law`: :class:`ClutterGuidance`, the CCM over a field of
  obstacles seen by a sensor (threat order, enclosing spheres, re-planning, late detection);
  :mod:`~ccm_opt.sim.guidance.paths`: the arcs and legs of the maneuvers it checks, and the
  return to the commanded line.
- :mod:`~ccm_opt.sim.guidance.signals`: the planar law's switching signals.
"""

from .base import TRANSITIONS, Event, Guidance, GuidanceBase, ManeuverPlan, Region, RegionLaw
from .clutter_law import ClutterGuidance, ClutterManeuver, ObstacleEncounter
from .cone_law import ConeGuidance
from .intruder import TRIGGERS, IntruderGuidance, plan_intruder, tau_trigger_signal
from .planar import MANEUVERS, ReactiveGuidance, plan_maneuver, plane_frame, reference_path
from .thesis_form import ThesisGuidance

__all__ = [
    "MANEUVERS",
    "TRANSITIONS",
    "TRIGGERS",
    "ClutterGuidance",
    "ClutterManeuver",
    "ConeGuidance",
    "Event",
    "Guidance",
    "GuidanceBase",
    "IntruderGuidance",
    "ManeuverPlan",
    "ObstacleEncounter",
    "ReactiveGuidance",
    "Region",
    "RegionLaw",
    "ThesisGuidance",
    "plan_intruder",
    "plan_maneuver",
    "plane_frame",
    "reference_path",
    "tau_trigger_signal",
]
