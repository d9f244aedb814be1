"""Safety assessment under uncertainty: how safe a law is over the encounters it will meet.

The detect-and-avoid community's questions, asked of ccm_opt's laws:

- :mod:`~ccm_opt.studies.safety.encounter_model`: a parametric uncorrelated encounter model
  (seeded random or Sobol' samples, proposals with weights, encounters as Scenarios);
- :mod:`~ccm_opt.studies.safety.encounter_files`: encounters read from MIT Lincoln
  Laboratory waypoint CSVs and DAIDALUS ``.daa`` files, paired at a chosen HMD, VMD and CPA;
- :mod:`~ccm_opt.studies.safety.measurement`: NMAC, DO-365 well-clear, the sphere and
  the first maneuver per encounter, mitigated and unmitigated;
- :mod:`~ccm_opt.studies.safety.estimators`: probabilities and paired risk ratios with their
  confidence intervals, weighted where the sampling was;
- :mod:`~ccm_opt.studies.safety.rare_events`: rare-event probabilities by plain Monte Carlo,
  importance sampling and the multilevel cross-entropy method;
- :mod:`~ccm_opt.studies.safety.encounter_scores`: the score those estimators search, made of
  flights of an encounter model's encounters (an NMAC margin, or the sphere's);
- :mod:`~ccm_opt.studies.safety.assessment`: :func:`assess`, the whole assessment in one
  call (sample, fly with and without the law, estimate), checkpointed and resumable; models
  in TOML files (:mod:`~ccm_opt.studies.safety.model_file`);
- :mod:`~ccm_opt.studies.safety.risk_sizing`: the smallest radius or detection distance whose
  upper confidence bound on a risk meets a target, on common random numbers;
- :mod:`~ccm_opt.studies.safety.sensitivity`: Sobol' indices (SALib) of encounter outcomes
  over the model's parameters.
"""

from .assessment import SafetyAssessment, assess
from .encounter_files import (
    DAA_UNITS,
    DaaScenario,
    PairedEncounter,
    WaypointFile,
    WaypointTrajectory,
    pair_encounter,
    read_daa,
    read_waypoints,
)
from .encounter_model import (
    EncounterModel,
    EncounterSample,
    Proposal,
    air_frame_obstacle,
    encounter_scenarios,
)
from .encounter_scores import (
    FAILED_SCORE,
    SCORE_EVENTS,
    UNFLOWN_SCORE,
    EncounterScore,
    encounter_score,
)
from .estimators import Estimate, RiskRatio, estimate_probability, proportion_interval, risk_ratio
from .measurement import (
    EncounterAssessment,
    EncounterMetrics,
    StraightFlight,
    assess_encounters,
    encounter_metrics,
    nmac_margin,
    unmitigated_flight,
)
from .model_file import read_model, read_proposal, write_model
from .rare_events import RareEventResult, cross_entropy, importance_sampling, monte_carlo
from .risk_sizing import RiskSizing, size_for_risk
from .sensitivity import (
    SobolIndices,
    encounter_sensitivity,
    sobol_indices,
    unmitigated_miss_distance,
    unmitigated_violation,
)

__all__ = [
    "DAA_UNITS",
    "FAILED_SCORE",
    "SCORE_EVENTS",
    "UNFLOWN_SCORE",
    "DaaScenario",
    "EncounterAssessment",
    "EncounterMetrics",
    "EncounterModel",
    "EncounterSample",
    "EncounterScore",
    "Estimate",
    "PairedEncounter",
    "Proposal",
    "RareEventResult",
    "RiskRatio",
    "RiskSizing",
    "SafetyAssessment",
    "SobolIndices",
    "StraightFlight",
    "WaypointFile",
    "WaypointTrajectory",
    "air_frame_obstacle",
    "assess",
    "assess_encounters",
    "cross_entropy",
    "encounter_metrics",
    "encounter_scenarios",
    "encounter_score",
    "encounter_sensitivity",
    "estimate_probability",
    "importance_sampling",
    "monte_carlo",
    "nmac_margin",
    "pair_encounter",
    "proportion_interval",
    "read_daa",
    "read_model",
    "read_proposal",
    "read_waypoints",
    "risk_ratio",
    "size_for_risk",
    "sobol_indices",
    "unmitigated_flight",
    "unmitigated_miss_distance",
    "unmitigated_violation",
    "write_model",
]
