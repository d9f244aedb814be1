"""Integrator-based replay of the reactive avoidance maneuver (Secs. 4.3 and 5.2, Figs. 11-27).

:func:`simulate` flies a :class:`~ccm_opt.sim.scenario.Scenario` under any guidance law that
implements :class:`~ccm_opt.sim.guidance.base.Guidance`: by default
:class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance` for the planar and geometric 3D forms,
or :class:`~ccm_opt.sim.guidance.thesis_form.ThesisGuidance` for the thesis's 3D equations
(``form="thesis"``). A ``casadi.integrator`` (CVODES by default) propagates the law's vehicle
model driven by its command, ``dynamics.rhs(x, command(x, p))``, with the region's
parameters ``p``; each call returns a whole output grid, on which the signal that ends the
region (the law's ``signals`` output of that name) and its time derivative are evaluated
inside the same CasADi function. A sign change brackets the switch; a cubic Hermite root of
the signal, then Newton steps on fresh integrator calls, place it to the integrator's
tolerance, not to the output grid. The closed-form geometry only sizes the integration
horizon (how many output points to ask for); it never decides a switch.

The integrators are built once per (method, options, grid size, signal, vehicle model, law)
and cached. Positions are integrated relative to the region's start point, which keeps the
relative tolerance meaningful far from the origin. The result is a
:class:`~ccm_opt.sim.trajectory.Trajectory`, which judges its own status.

The modules, one concept each:

- :mod:`~ccm_opt.sim.replay.flight`: the driver, :func:`simulate` (and
  :func:`default_t_final`);
- :mod:`~ccm_opt.sim.replay.settings`: the integration knobs, :class:`ReplaySettings`, and
  their defaults and limits;
- :mod:`~ccm_opt.sim.replay.segment`: the cached integrator segment;
- :mod:`~ccm_opt.sim.replay.events`: a region flown to its switch, located by dense output;
- :mod:`~ccm_opt.sim.replay.sensing`: detection, one strategy behind one method;
- :mod:`~ccm_opt.sim.replay.messages`: what the integrator says, kept for the status detail.
"""

from .batch import BatchResult, batch_scope, simulate_batch
from .flight import default_t_final, simulate
from .settings import (
    CALL_BUDGET,
    DEFAULT_INTEGRATOR_OPTIONS,
    MAX_SAMPLES,
    SIMULATE_KEYWORDS,
    ReplaySettings,
)

__all__ = [
    "CALL_BUDGET",
    "DEFAULT_INTEGRATOR_OPTIONS",
    "MAX_SAMPLES",
    "SIMULATE_KEYWORDS",
    "BatchResult",
    "ReplaySettings",
    "batch_scope",
    "default_t_final",
    "simulate",
    "simulate_batch",
]
