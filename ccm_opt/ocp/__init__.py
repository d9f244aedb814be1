"""The optimal avoidance trajectory: the yardstick for the CCM maneuver.

- :mod:`~ccm_opt.ocp.problem`: the encounter in the local frame (detection, rejoin, a moving
  obstacle's motion); :mod:`~ccm_opt.ocp.initial_guess`: the guesses.
- :mod:`~ccm_opt.ocp.transcription`: the along-track direct transcription on Ipopt.
- :mod:`~ccm_opt.ocp.stagewise`: the same transcription stage by stage, for fatrop (the
  fast path), its functions compiled once per machine on request
  (:func:`~ccm_opt.ocp.stagewise.compile_fatrop_path`) and cached.
- :mod:`~ccm_opt.ocp.reflight`: the solution flown again under its command, by CVODES (the
  reference) or by RK4 along the track (the fast path).
- :mod:`~ccm_opt.ocp.methods`: the two as transcription objects of one interface, chosen by
  name (``solver``).
- :mod:`~ccm_opt.ocp.margin`: the clearance margin; :mod:`~ccm_opt.ocp.mesh_gap`: the gap to
  the continuous optimum and the mesh refinement.
- :mod:`~ccm_opt.ocp.point_mass`, :mod:`~ccm_opt.ocp.vehicle_model`: one mesh solved, its
  margin at its fixed point, flown again (:mod:`~ccm_opt.ocp.optimal_path`) and checked.
- :mod:`~ccm_opt.ocp.driver`: :func:`optimal_avoidance`, the small driver from a scenario to an
  :class:`OptimalAvoidance` (:mod:`~ccm_opt.ocp.optimum`).
"""

from .driver import OptimalAvoidance, optimal_avoidance

__all__ = ["OptimalAvoidance", "optimal_avoidance"]
