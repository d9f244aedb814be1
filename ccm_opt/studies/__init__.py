"""What researchers run: the thesis's tables, direct experimentation, comparisons, sweeps.

- :mod:`~ccm_opt.studies.thesis`: Tables 1-7 as data and presets, :func:`reproduce_table`,
  :func:`compare_objectives`, :func:`optimality_gap`.
- :mod:`~ccm_opt.studies.experiment`: :func:`direct_experimentation`, every case simulated.
- :mod:`~ccm_opt.studies.comparisons`: the thesis's 3D form against the geometric one, and
  the CCM against the optimal trajectory.
- :mod:`~ccm_opt.studies.flown_plane`: :func:`flown_direction`, the 3D plane angle chosen on
  what a vehicle with dynamics (gravity, a lag) flies, beside the ideal geometry's choice.
- :mod:`~ccm_opt.studies.encounters`: :func:`intruder_scenario`, encounters by class.
- :mod:`~ccm_opt.studies.fields`: :func:`random_field`, seeded obstacle fields (static,
  moving, mixed, pop-ups), flown and measured (:func:`fly_field`, :func:`field_study`).
- :mod:`~ccm_opt.studies.solvers`: :func:`compare_solvers`, Ipopt against SQP on Tables 5, 7.
- :mod:`~ccm_opt.studies.sweeps`: :func:`sweep` over any grid, checkpointed, in parallel;
  :func:`sweep_fields` over random fields, a seed per case.
- :mod:`~ccm_opt.studies.safety`: the safety assessment: encounter models and files, NMAC and
  well-clear per encounter, probabilities and risk ratios with confidence, rare events.
"""

from . import (
    comparisons,
    encounters,
    experiment,
    fields,
    flown_plane,
    safety,
    solvers,
    sweeps,
    thesis,
)

__all__ = [
    "comparisons",
    "encounters",
    "experiment",
    "fields",
    "flown_plane",
    "safety",
    "solvers",
    "sweeps",
    "thesis",
]
