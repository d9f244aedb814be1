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

from . import geometry, kinematics, objectives, thesis
from .errors import CCMError, InvalidParameterError
from .geometry import G0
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
from .thesis import reproduce_table

__all__ = [
    "G0",
    "OBJECTIVES",
    "CCMError",
    "InvalidParameterError",
    "JointMultipliers",
    "KKTCertificate",
    "Multipliers",
    "RadiusSolution",
    "SpeedRadiusSolution",
    "geometry",
    "kinematics",
    "objectives",
    "optimize_radius",
    "optimize_radius_batch",
    "optimize_speed_and_radius",
    "pareto_front",
    "reproduce_table",
    "thesis",
]

__version__ = "0.1.0"
