"""Every matplotlib figure of ccm_opt, and the figure set of ``ccm-opt figures``.

- :mod:`~ccm_opt.plots.replay_figures`: a replayed flight (Figs. 11-27).
- :mod:`~ccm_opt.plots.study_figures`: the maneuver studies of Sec. 6.4.3.1 (Figs. 29-34).
- :mod:`~ccm_opt.plots.optimization_figures`: radius, joint problem, Pareto front, CCM against the
  optimum, sweeps.
- :mod:`~ccm_opt.plots.encounter_figures`: flights past a moving obstacle, the detection range an
  intruder needs.
- :mod:`~ccm_opt.plots.field_figures`: a flight through a field of obstacles, and a study over
  random fields.
- :mod:`~ccm_opt.plots.dynamics_figures`: the maneuver flown by vehicles that lag, the clearance
  they lose, the planning margin that keeps the sphere, and the plane chosen on the flight.
- :mod:`~ccm_opt.plots.safety_figures`: a risk-sized radius: the probability against the
  parameter with its band, the target, the choice and the thesis's KKT radius; an encounter
  sample's miss distances, drawn and reweighted; risk ratios with their intervals; the worst
  encounters flown.
- :mod:`~ccm_opt.plots.figure_set`: :data:`FIGURES` and :func:`write_figures`.
- :mod:`~ccm_opt.plots.style`: the colors and frames every figure shares.

matplotlib is imported when a figure is drawn, not when this package is imported.
"""

from .dynamics_figures import (
    plot_flown_direction,
    plot_lag_study,
    plot_lagged_replay,
    plot_sphere_keeping,
)
from .encounter_figures import plot_detection_range, plot_intruder_encounter
from .field_figures import field_footprints, plot_field, plot_field_study
from .figure_set import FIGURES, write_figures
from .optimization_figures import (
    plot_ccm_vs_optimal,
    plot_cost_curves,
    plot_experiment_vs_ipopt,
    plot_joint_landscape,
    plot_optimality_gap,
    plot_pareto_front,
    plot_radius_optimization,
    plot_sweep_heatmap,
)
from .replay_figures import (
    plane_coordinates,
    plot_replay,
    plot_time_histories,
    plot_time_histories_3d,
    plot_trajectory,
    plot_trajectory_3d,
)
from .safety_figures import (
    encounter_geometry_figure,
    risk_curve_figure,
    risk_ratio_figure,
    worst_encounters_figure,
)
from .study_figures import (
    plot_avoidance_zone_limits,
    plot_detection_distance_accelerations,
    plot_detection_distance_study,
    plot_maneuver_variants,
    plot_speed_study,
)
from .style import INFEASIBLE_COLOR, LIMIT_COLOR, REGION_COLORS, VARIANT_COLORS

__all__ = [
    "FIGURES",
    "INFEASIBLE_COLOR",
    "LIMIT_COLOR",
    "REGION_COLORS",
    "VARIANT_COLORS",
    "encounter_geometry_figure",
    "field_footprints",
    "plane_coordinates",
    "plot_avoidance_zone_limits",
    "plot_ccm_vs_optimal",
    "plot_cost_curves",
    "plot_detection_distance_accelerations",
    "plot_detection_distance_study",
    "plot_detection_range",
    "plot_experiment_vs_ipopt",
    "plot_field",
    "plot_field_study",
    "plot_flown_direction",
    "plot_intruder_encounter",
    "plot_joint_landscape",
    "plot_lag_study",
    "plot_lagged_replay",
    "plot_maneuver_variants",
    "plot_optimality_gap",
    "plot_pareto_front",
    "plot_radius_optimization",
    "plot_replay",
    "plot_speed_study",
    "plot_sphere_keeping",
    "plot_sweep_heatmap",
    "plot_time_histories",
    "plot_time_histories_3d",
    "plot_trajectory",
    "plot_trajectory_3d",
    "risk_curve_figure",
    "risk_ratio_figure",
    "worst_encounters_figure",
    "write_figures",
]
