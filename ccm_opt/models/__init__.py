"""The formulas: every equation of the thesis once, as a CasADi expression.

- :mod:`~ccm_opt.models.kinematics`: the 3-DOF point mass in NED (Eqs. 3.1-3.8, 4.9-4.14).
- :mod:`~ccm_opt.models.geometry`: the three-arc maneuver, the sharp turn and the cone test
  (Eqs. 4.1, 4.8, 4.17-4.19), accelerations (3.6) and costs (6.8, 6.14).
- :mod:`~ccm_opt.models.cone`: the collision cone in relative velocity (closest approach,
  the cone test against a moving obstacle).
- :mod:`~ccm_opt.models.intruder_geometry`: the three arcs around an intruder's predicted point,
  their costs and their certified clearance.
- :mod:`~ccm_opt.models.objectives`: the objectives of the radius problem.
- :mod:`~ccm_opt.models.lag`: the clearance a lagging vehicle loses (first order in tau).
- :mod:`~ccm_opt.models.frames`: flight and avoidance frames, the thesis's 3D rates (Ch. 5).
- :mod:`~ccm_opt.models.hermite`: cubics on one interval (the optimal trajectory's path, whose
  second derivative is linear, and the cubic Hermite interpolant of two samples).
- :mod:`~ccm_opt.models.enclosing`: the smallest sphere enclosing several avoidance spheres,
  and the groups of overlapping ones (numpy: a combinatorial construction, not a formula).
- :mod:`~ccm_opt.models.well_clear`: the detect-and-avoid separation standards of the
  relative state: DO-365 well-clear (modified tau, HMD, vertical tests) and the NMAC.
- :mod:`~ccm_opt.models.geodesy`: WGS-84 geodetic coordinates to a local NED frame and back,
  through ECEF.

Nothing here solves or simulates; every layer below evaluates or differentiates these.
"""

from . import (
    cone,
    enclosing,
    frames,
    geodesy,
    geometry,
    hermite,
    intruder_geometry,
    kinematics,
    lag,
    objectives,
    well_clear,
)

__all__ = [
    "cone",
    "enclosing",
    "frames",
    "geodesy",
    "geometry",
    "hermite",
    "intruder_geometry",
    "kinematics",
    "lag",
    "objectives",
    "well_clear",
]
