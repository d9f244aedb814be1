"""The optimal avoidance trajectory: the yardstick for the CCM maneuver.

- :mod:`~ccm_opt.ocp.transcription`: the along-track direct transcription on Ipopt.
- :mod:`~ccm_opt.ocp.stagewise`: the same transcription stage by stage, for fatrop (the
  fast path), its functions compiled once per machine on request
  (:func:`~ccm_opt.ocp.stagewise.compile_fatrop_path`) and cached.
- :mod:`~ccm_opt.ocp.reflight`: the solution flown again under its command, by CVODES (the
  reference) or by RK4 along the track (the fast path).
- :mod:`~ccm_opt.ocp.driver`: :func:`optimal_avoidance`, from a scenario to an
  :class:`OptimalAvoidance`, checked by a re-flight.
"""

from .driver import OptimalAvoidance, optimal_avoidance

__all__ = ["OptimalAvoidance", "optimal_avoidance"]
