"""Study figures (matplotlib): the radius optimization, the joint problem, CCM against the
optimal trajectory, sweeps; and the figure set written by ``ccm-opt figures``.

The replay of one scenario (Figs. 11-27) is drawn by :mod:`ccm_opt.plots.replay_figures`; the
figure set holds it for Tables 1-3 (Table 3, Figs. 22-27, in both 3D forms). This module draws the
studies built on it, every figure computed from the public API when it is called:

* the avoidance-zone optimization of Sec. 6.4.3.1: trajectories for several detection
  distances in 2D and 3D (Figs. 29-30), the trajectory between the smallest and largest
  admissible zones (Fig. 31), lateral accelerations (Fig. 32) and the speed study
  (Figs. 33-34); Tables 5 and 7 with their bounds, active constraints and multipliers;
* the joint speed-radius problem of Sec. 6.4.2: the cost over (V, R_sphere), direct
  experimentation against Ipopt, the energy/time Pareto front;
* the CCM maneuver against the optimal avoidance trajectory, and sweep heat maps;
* a flight through a field of obstacles (Sec. 7.1's pop-up obstacles and detection), with
  the perfect sensor and with a short-range sensor of narrow field of view
  (:func:`cluttered_field`, :func:`~ccm_opt.plots.field_figures.plot_field`);
* the clearance a lagging vehicle loses (Sec. 7.1's vehicle that "cannot change direction in
  a sharp way"), against its first-order prediction and with the anticipating law
  (:func:`~ccm_opt.plots.dynamics_figures.plot_lag_study`);
* the planning margin with which a lagging vehicle keeps the sphere, found by shooting
  (:func:`~ccm_opt.plots.dynamics_figures.plot_sphere_keeping`), and the avoidance plane chosen
  on what a vehicle under gravity flies
  (:func:`~ccm_opt.plots.dynamics_figures.plot_flown_direction`).

The conventions are those of :mod:`ccm_opt.plots.replay_figures`: accelerations in g, angles in
degrees, lengths in m; the regions keep :data:`~ccm_opt.plots.replay_figures.REGION_COLORS`
everywhere (a switch marker has the color of the region it enters, an acceleration of region 2 the
color of region 2); the admissible range of radii is :data:`LIMIT_COLOR`, infeasible cases
:data:`INFEASIBLE_COLOR`, and each avoidance variant keeps its :data:`VARIANT_COLORS`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from .._validation import check_output_folder, real_number
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..optimize.joint import pareto_front
from ..sim.dynamic_models import FirstOrderLag, GravityPointMass, JerkLimited, SecondOrderLag
from ..sim.obstacles import Obstacle
from ..sim.replay import simulate
from ..sim.scenario import Scenario
from ..sim.sensors import Sensor
from ..sim.vehicles import Vehicle
from ..studies.comparisons import fly_ccm_and_optimal, fly_maneuver_variants
from ..studies.encounters import compare_intruder_laws, detection_range_study, intruder_scenario
from ..studies.experiment import direct_experimentation
from ..studies.flown_plane import flown_direction_curves
from ..studies.lags import fly_sphere_keeping, lag_study
from ..studies.sweeps import sweep
from ..studies.thesis import (
    fly_study_cases,
    joint_landscape,
    optimality_gap,
    radius_curves,
    radius_optima,
    scenario,
    speed_optima,
    study_scenario,
)
from .dynamics_figures import plot_flown_direction, plot_lag_study, plot_sphere_keeping
from .encounter_figures import plot_detection_range, plot_intruder_encounter
from .field_figures import plot_field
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
from .replay_figures import plot_replay
from .study_figures import (
    plot_avoidance_zone_limits,
    plot_detection_distance_accelerations,
    plot_detection_distance_study,
    plot_maneuver_variants,
    plot_speed_study,
)

__all__ = ["FIGURES", "cluttered_field", "replay_table3", "write_figures"]


def _replay(number: int):
    return plot_replay(simulate(scenario(number)))


def replay_table3(form: str = "geometric"):
    """Table 3's replay as Figs. 22-27: the path in space, heading, elevation, velocities.

    The panels of Figs. 22-27 (Sec. 5.2): the path with the avoidance sphere (Fig. 22), the
    lateral acceleration, heading (Fig. 23) and elevation (Fig. 24), and the downrange,
    crossrange and vertical velocities (Figs. 25-27).

    Parameters
    ----------
    form : {"geometric", "thesis"}, default "geometric"
        The 3D form flown (:func:`~ccm_opt.sim.replay.simulate`): the velocity turned about
        the normal of the avoidance plane, or the thesis's coupled heading and elevation rates
        (Eqs. 5.1-5.5), which its Figs. 22-27 show: the coupling it points out in Fig. 24, the
        avoidance sphere crossed, the vehicle settled on the commanded direction off the line.

    Returns
    -------
    matplotlib.figure.Figure
        :func:`~ccm_opt.plots.replay_figures.plot_replay` of the replay.

    Examples
    --------
    >>> import matplotlib
    >>> matplotlib.use("Agg")
    >>> from ccm_opt.plots.figure_set import replay_table3
    >>> fig = replay_table3("thesis")
    >>> len(fig.axes), fig.axes[1].get_title()
    (7, 'thesis form')
    """
    return plot_replay(simulate(scenario(3), form=form))


def _ccm_vs_optimal_table5():
    s = study_scenario(75.0, 300.0).replace(name="Table 5, dd 300 m")
    return plot_ccm_vs_optimal(s, flown=fly_ccm_and_optimal(s))


_STUDY_DDS = (300.0, 500.0, 1000.0)  # Figs. 29-32, at Table 4's 75 m/s
_STUDY_SPEEDS = (20.0, 40.0, 60.0, 70.0)  # Figs. 33-34, at Table 6's dd 200 m


def _detection_distance_study(view="2d"):
    flown = fly_study_cases([75.0] * len(_STUDY_DDS), _STUDY_DDS)
    return plot_detection_distance_study(_STUDY_DDS, view=view, trajectories=flown)


def _avoidance_zone_limits():
    return plot_avoidance_zone_limits(trajectories=fly_study_cases([75.0], [300.0]))


def _detection_distance_accelerations():
    flown = fly_study_cases([75.0] * len(_STUDY_DDS), _STUDY_DDS)
    return plot_detection_distance_accelerations(_STUDY_DDS, trajectories=flown)


def _speed_study():
    flown = fly_study_cases(_STUDY_SPEEDS, [200.0] * len(_STUDY_SPEEDS))
    return plot_speed_study(_STUDY_SPEEDS, trajectories=flown)


def _sharp_vs_curvature():
    flown = fly_maneuver_variants(scenario(1))
    return plot_maneuver_variants(scenario(1), trajectories=flown)


def _experiment_vs_ipopt():
    res = direct_experimentation(
        [30.0, 50.0, 70.0], np.arange(50.0, 200.0, 2.0), 200.0, 50.0, 5 * G0
    )
    speeds = sorted(res.cases["speed"].unique())
    optima = speed_optima(speeds, res.detection_distance, res.obstacle_radius, res.a_max)
    return plot_experiment_vs_ipopt(res, optima=optima)


def _pareto():
    return plot_pareto_front(pareto_front(200.0, 50.0, 5 * G0, 20.0, 200.0))


def _gap():
    return plot_optimality_gap(optimality_gap(5))


def _intruder_encounter():
    s = intruder_scenario("crossing", 25.0)
    _, flights = compare_intruder_laws(s)
    labels = {
        "ccm": "CCM around the predicted passage point",
        "cone": "collision-cone law",
        "optimal": "optimal avoidance (physical obstacle only)",
    }
    return plot_intruder_encounter(
        {labels[k]: p for k, p in flights.items()},
        title="Crossing intruder, 25 m/s, r_sphere 150 m",
    )


def _detection_range():
    table = detection_range_study([0.0, 15.0, 30.0, 45.0])
    return plot_detection_range(table, static_range=float(table["static_need"].iloc[0]))


def cluttered_field(a_max: float = 3 * G0) -> Scenario:
    """The field of the figures ``cluttered_field`` and ``late_detection``: eight obstacles.

    Flying East at 30 m/s (``r_sphere`` 50 m, ``dd`` 150 m, physical radii 10 m): a static
    obstacle on the line (0), two whose spheres overlap across it (1 and 2,
    centres 60 m apart: avoided as one enclosing sphere of radius 80 m), one off the line
    (3), an intruder crossing from the South at 12 m/s (4), one coming head-on at 8 m/s
    (5), one that pops up at t = 54 s when the vehicle is already within ``dd`` (6), and one
    60 m off the line at the end (7).

    Parameters
    ----------
    a_max : float, default 3 g
        The vehicle's largest lateral acceleration [m/s^2] (the figures' 3 g: the pair's
        80 m enclosing sphere then needs a detection range of 106 m, Eq. 6.10, so a
        110 m sensor still flies it and a shorter one avoids the pair's nearer obstacle
        alone, or re-sizes).

    Returns
    -------
    Scenario

    Raises
    ------
    InvalidParameterError
        For a non-positive ``a_max`` (:class:`~ccm_opt.sim.vehicles.Vehicle`).

    Examples
    --------
    >>> from ccm_opt.plots.figure_set import cluttered_field
    >>> s = cluttered_field()
    >>> s.obstacle_count, s.obstacle is None
    (8, True)
    """
    r = 10.0
    obstacles = [
        Obstacle([10.0, 350.0, 0.0], r),
        Obstacle([-30.0, 700.0, 0.0], r),
        Obstacle([30.0, 700.0, 0.0], r),
        Obstacle([-130.0, 520.0, 0.0], r),
        Obstacle([-400.0, 1000.0, 0.0], r, velocity=[12.0, 0.0, 0.0]),
        Obstacle([25.0, 1750.0, 0.0], r, velocity=[0.0, -8.0, 0.0]),
        Obstacle([-15.0, 1650.0, 0.0], r, pop_up_time=54.0),
        Obstacle([-60.0, 1950.0, 0.0], r),
    ]
    return Scenario(
        [0.0, 0.0, 0.0],
        [0.0, 30.0, 0.0],
        obstacles=obstacles,
        r_sphere=50.0,
        detection_distance=150.0,
        vehicle=Vehicle(a_max=a_max),
        name="cluttered field",
    )


def _cluttered_field():
    return plot_field(simulate(cluttered_field()))


def _late_detection():
    sensor = Sensor(range=110.0, field_of_view=90.0, rate=5.0)
    return plot_field(simulate(cluttered_field(), sensor=sensor))


_LAG_TAUS = (0.005, 0.01, 0.02, 0.05, 0.1, 0.2)


def _lag_clearance():
    cases = [
        scenario(1),
        Scenario(
            [0.0, 0.0, 0.0],
            [30.0, 0.0, 0.0],
            Obstacle([400.0, 0.0, 0.0]),
            50.0,
            150.0,
            name="far detection, V 30 m/s, dd 150 m",
        ),
    ]
    return plot_lag_study(lag_study(cases, _LAG_TAUS))


def _sphere_keeping():
    models = {
        "first-order lag, tau 0.05 s": FirstOrderLag(0.05),
        "second-order, wn 20 rad/s, zeta 0.7": SecondOrderLag(20.0, 0.7),
        "jerk-limited, 200 m/s^3, tau 0.05 s": JerkLimited(200.0, 0.05),
    }
    s = scenario(1).replace(name="Table 1")
    vehicles = {k: dataclasses.replace(s.vehicle, dynamics=m) for k, m in models.items()}
    return plot_sphere_keeping(s, flights=fly_sphere_keeping(s, vehicles))


def _flown_direction():
    gravity = Vehicle(dynamics=GravityPointMass(30.0, drag_coefficient=1e-3))
    s = Scenario(
        [0.0, 0.0, 0.0],
        [30.0, 0.0, 0.0],
        Obstacle([300.0, 12.0, -6.0]),
        50.0,
        150.0,
        plane="3d",
        name="obstacle 12 m right, 6 m up",
        vehicle=gravity,
    )
    return plot_flown_direction(curves=flown_direction_curves(s, "lateral_energy"))


def _heatmap():
    res = sweep(np.arange(20.0, 201.0, 5.0), np.arange(100.0, 1001.0, 25.0), 50.0, 5 * G0)
    fig = plot_sweep_heatmap(res, "r_sphere", label="optimal r_sphere [m]")
    fig.axes[0].set_title(
        "Optimal avoidance radius over speed and detection distance "
        "(r_obstacle 50 m, a_max 5 g); grey: no solution"
    )
    return fig


FIGURES = {
    "replay_table1": (lambda: _replay(1), "Table 1 replay, Figs. 11-15"),
    "replay_table2": (lambda: _replay(2), "Table 2 replay, Figs. 16-20"),
    "replay_table3": (replay_table3, "Table 3 replay, geometric 3D form, Figs. 22-27"),
    "replay_table3_thesis": (
        lambda: replay_table3("thesis"),
        "Table 3 replay, thesis 3D form (Eqs. 5.1-5.5), Figs. 22-27",
    ),
    "sharp_vs_curvature": (_sharp_vs_curvature, "sharp turn against curvature maneuver"),
    "radius_table5": (
        lambda: plot_radius_optimization(curves=radius_curves(5)),
        "Tables 4-5 as curves",
    ),
    "radius_table7": (
        lambda: plot_radius_optimization(curves=radius_curves(7)),
        "Tables 6-7 as curves",
    ),
    "detection_distance_2d": (_detection_distance_study, "Fig. 29"),
    "detection_distance_3d": (lambda: _detection_distance_study("3d"), "Fig. 30"),
    "avoidance_zone_limits": (_avoidance_zone_limits, "Fig. 31"),
    "detection_distance_accelerations": (_detection_distance_accelerations, "Fig. 32"),
    "speed_study": (_speed_study, "Figs. 33-34"),
    "cost_curves": (
        lambda: plot_cost_curves(optima=radius_optima()),
        "thesis cost and energy against the radius",
    ),
    "joint_landscape": (
        lambda: plot_joint_landscape(landscape=joint_landscape()),
        "joint speed-radius problem",
    ),
    "experiment_vs_ipopt": (_experiment_vs_ipopt, "direct experimentation against Ipopt"),
    "pareto_front": (_pareto, "energy/time Pareto front"),
    "ccm_vs_optimal": (_ccm_vs_optimal_table5, "CCM against the optimal trajectory"),
    "optimality_gap": (_gap, "CCM energy over the optimum on Table 5's grid"),
    "sweep_heatmap": (_heatmap, "optimal radius over a (V, dd) sweep"),
    "intruder_encounter": (_intruder_encounter, "a crossing intruder: CCM, cone law, optimum"),
    "detection_range": (_detection_range, "detection range an intruder needs, closing speed"),
    "cluttered_field": (_cluttered_field, "a field of eight obstacles, the perfect sensor"),
    "late_detection": (
        _late_detection,
        "the same field seen late: sensor range 110 m, field of view 90 deg, 5 Hz",
    ),
    "lag_clearance": (
        _lag_clearance,
        "clearance lost to a first-order lag: replays, V tau sin(chi1), anticipation",
    ),
    "sphere_keeping": (
        _sphere_keeping,
        "the planning margin that keeps the sphere, by shooting: lags on Table 1",
    ),
    "flown_direction": (
        _flown_direction,
        "the avoidance plane on what a vehicle under gravity flies: lateral energy, clearance",
    ),
}
"""Name -> (builder returning a Figure, what it shows) of the figure set."""

_FORMATS = ("png", "pdf", "svg")


def _metadata(fmt: str) -> dict:
    """Reproducible files: no creation date and no version stamp."""
    if fmt == "pdf":
        return {"CreationDate": None, "Producer": None, "Creator": "ccm_opt"}
    if fmt == "svg":
        return {"Date": None, "Creator": "ccm_opt"}
    return {"Software": "ccm_opt"}


def write_figures(out, formats=("png",), names=None, dpi: int = 100) -> list[Path]:
    """Compute the figure set and write it to a directory (``ccm-opt figures``).

    Parameters
    ----------
    out : str or path-like
        Directory (created if needed).
    formats : sequence of {"png", "pdf", "svg"}, default ("png",)
        File formats; each figure is written once per format.
    names : sequence of str, optional
        Which figures of :data:`FIGURES` (default all).
    dpi : int, default 100
        Resolution of the raster formats.

    Returns
    -------
    list of pathlib.Path
        The files written, ``<out>/<name>.<format>``, in the order of :data:`FIGURES`.

    Raises
    ------
    InvalidParameterError
        For an unknown format or figure name, a non-positive dpi, or a folder that cannot be
        created or written (before any work).

    Examples
    --------
    >>> import tempfile
    >>> from ccm_opt.plots.figure_set import write_figures
    >>> paths = write_figures(tempfile.mkdtemp(), formats=("png", "pdf"),
    ...                       names=["radius_table7"])
    >>> [p.name for p in paths]
    ['radius_table7.png', 'radius_table7.pdf']
    """
    import matplotlib.pyplot as plt

    formats = [formats] if isinstance(formats, str) else list(formats)
    if not formats:
        raise InvalidParameterError("formats", formats, "needs at least one format")
    for fmt in formats:
        if fmt not in _FORMATS:
            raise InvalidParameterError("formats", fmt, f"must be among {list(_FORMATS)}")
    chosen = list(FIGURES) if names is None else list(names)
    for name in chosen:
        if name not in FIGURES:
            raise InvalidParameterError("names", name, f"is not a figure; {list(FIGURES)}")
    real_number("dpi", dpi, positive=True)
    folder = check_output_folder("out", out)
    written = []
    for name in [n for n in FIGURES if n in chosen]:
        fig = FIGURES[name][0]()
        try:
            for fmt in formats:
                path = folder / f"{name}.{fmt}"
                fig.savefig(path, dpi=dpi, metadata=_metadata(fmt))
                written.append(path)
        finally:
            plt.close(fig)
    return written
