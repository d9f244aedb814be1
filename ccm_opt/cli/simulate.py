"""``ccm-opt simulate``: replay a scenario, print its metrics and the comparison of the forms.

The sub-command for :func:`ccm_opt.sim.replay`: a preset of Tables 1-3 or a TOML scenario, a
maneuver and a form; the events, the metrics, optional CSV and figure, and for 3D scenarios
the table of :func:`~ccm_opt.studies.comparisons.compare_forms` (with ``--directions``, of
:func:`~ccm_opt.studies.comparisons.compare_directions`).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from .._validation import check_output_path
from ..errors import InvalidParameterError
from ..sim.dynamic_models import CoordinatedTurn, FirstOrderLag, JerkLimited, SecondOrderLag
from ..sim.guidance.base import TRANSITIONS
from ..sim.guidance.cone_law import ConeGuidance
from ..sim.guidance.planar import MANEUVERS, ReactiveGuidance
from ..sim.keeping import keep_sphere
from ..sim.obstacles import is_moving
from ..sim.replay import default_t_final, simulate
from ..sim.scenario import Scenario, load_scenario
from ..sim.sensors import Sensor
from ..sim.trajectory import FORMS
from ..studies.comparisons import compare_directions, compare_forms
from ..studies.encounters import ENCOUNTER_CLASSES, intruder_scenario
from ..studies.thesis import scenario as thesis_scenario
from ._exit import EPILOG, flight_exit_code

__all__ = [
    "DYNAMICS",
    "add_simulate_command",
    "comparison_text",
    "dynamics_from_text",
    "maneuvers_text",
    "run_simulate",
    "scenario_from_name",
]


def add_simulate_command(subparsers) -> None:
    """Register ``ccm-opt simulate`` on an ``argparse`` sub-parser collection.

    ``ccm-opt simulate --scenario thesis-1|thesis-2|thesis-3|intruder-CLASS|FILE.toml
    [--guidance ccm|cone] [--maneuver curvature|sharp] [--form geometric|thesis]
    [--transition heading|distance] [--compare] [--directions] [--plot out.png]
    [--csv out.csv] [--dt DT] [--t-final T] [--guidance-rate HZ]
    [--sensor-range M [--field-of-view DEG] [--sensor-rate HZ]]``

    The exit code is 3 for a flight that did not complete (``Integrator_Failed``,
    ``Guidance_Stalled``, ``Simulation_Incomplete``), 0 for any other status: the help's
    epilog lists every code (:mod:`ccm_opt.cli._exit`).

    ``--transition`` picks Sec. 5.1's rule that ends region 3
    (:data:`~ccm_opt.sim.guidance.base.TRANSITIONS`): the commanded heading regained (the
    default), or the vehicle a detection distance away from the obstacle again; the form
    comparisons are flown with the same rule.

    For a 3D scenario (and with ``--compare`` for any), the output ends with the comparison
    of both forms (:func:`~ccm_opt.compare_forms`); ``--directions`` adds it over a
    spread of directions of flight (:func:`~ccm_opt.studies.comparisons.compare_directions`).

    Parameters
    ----------
    subparsers : argparse sub-parser collection
        From ``ArgumentParser.add_subparsers()``.

    Returns
    -------
    None

    Examples
    --------
    >>> import argparse
    >>> from ccm_opt.cli.simulate import add_simulate_command
    >>> parser = argparse.ArgumentParser()
    >>> add_simulate_command(parser.add_subparsers())
    >>> parser.parse_args(["simulate", "--scenario", "thesis-3", "--form", "thesis"]).form
    'thesis'
    >>> parser.parse_args(["simulate", "--scenario", "thesis-1"]).transition
    'heading'
    """
    p = subparsers.add_parser(
        "simulate",
        help="replay the avoidance maneuver of a scenario and print its metrics",
        description="Replay the CCM avoidance maneuver with a casadi.integrator.",
        epilog=EPILOG,
    )
    p.add_argument(
        "--scenario",
        required=True,
        help="thesis-1, thesis-2, thesis-3, an intruder class (intruder-head-on, "
        "intruder-crossing, intruder-oblique, intruder-overtaking) or a TOML file",
    )
    p.add_argument(
        "--guidance",
        choices=GUIDANCE_LAWS,
        default="ccm",
        help="the CCM (three arcs; against an intruder, around its predicted passage point) or "
        "the classical collision-cone law",
    )
    p.add_argument("--maneuver", choices=MANEUVERS, default="curvature")
    p.add_argument(
        "--form",
        choices=FORMS,
        default="geometric",
        help="geometric avoidance-plane turn, or the thesis's Eqs. 5.1-5.5",
    )
    p.add_argument(
        "--transition",
        choices=TRANSITIONS,
        default="heading",
        help="end region 3 when the commanded heading is regained (default) or a detection "
        "distance past the obstacle (Sec. 5.1)",
    )
    p.add_argument(
        "--compare",
        action="store_true",
        help="print the comparison of both forms (always for a 3D scenario)",
    )
    p.add_argument(
        "--directions",
        action="store_true",
        help="also compare both forms over a spread of directions of flight",
    )
    p.add_argument("--dt", type=float, default=0.01, help="output step [s]")
    p.add_argument("--t-final", type=float, default=None, help="end time [s]")
    p.add_argument("--guidance-rate", type=float, default=None, help="discrete loop [Hz]")
    p.add_argument(
        "--sensor-range",
        type=float,
        default=None,
        help="fly with a sensor of this range [m] instead of the perfect one",
    )
    p.add_argument(
        "--field-of-view",
        type=float,
        default=None,
        help="the sensor's field of view [deg] (with --sensor-range; default 360, all round)",
    )
    p.add_argument(
        "--sensor-rate",
        type=float,
        default=None,
        help="the sensor's update rate [Hz] (with --sensor-range; default continuous)",
    )
    p.add_argument(
        "--dynamics",
        default=None,
        help="a vehicle that lags: lag:TAU, second-order:WN,ZETA, jerk:JMAX,TAU or "
        "bank:ROLL_RATE[,N_MAX] (default the ideal point mass)",
    )
    p.add_argument(
        "--anticipate",
        action="store_true",
        help="with --dynamics: plan a lead ahead and end each region a lead early",
    )
    p.add_argument(
        "--keep-sphere",
        action="store_true",
        help="with --dynamics: plan on a sphere wider by the least margin (found by shooting "
        "on the replay) with which the vehicle keeps r_sphere (exit code 3 when a replay "
        "stopped before its closest approach)",
    )
    p.add_argument("--plot", help="save the trajectory and time histories to this image")
    p.add_argument("--csv", help="save the samples to this CSV file")
    p.set_defaults(run=run_simulate, func=run_simulate)


_THESIS_NAMES = ("thesis-1", "thesis-2", "thesis-3")
_INTRUDER_NAMES = tuple(f"intruder-{name}" for name in ENCOUNTER_CLASSES)
INTRUDER_SPEED = 25.0
"""Speed of the intruder presets [m/s] (the vehicle flies 75 m/s)."""
GUIDANCE_LAWS = ("ccm", "cone")
"""``--guidance``: the CCM (:class:`~ccm_opt.IntruderGuidance` against an intruder) or the
classical collision-cone law (:class:`~ccm_opt.ConeGuidance`)."""


def scenario_from_name(name: str) -> Scenario:
    """A scenario by name: a preset of the thesis or an intruder class, or a TOML file.

    ``thesis-1``, ``thesis-2``, ``thesis-3`` are Tables 1-3; ``intruder-<class>`` an intruder at
    25 m/s on a collision course (:func:`~ccm_opt.studies.encounters.intruder_scenario`).

    Parameters
    ----------
    name : str
        A preset name or the path of a scenario file.

    Returns
    -------
    Scenario
        The scenario.

    Examples
    --------
    >>> from ccm_opt.cli.simulate import scenario_from_name
    >>> scenario_from_name("thesis-3").plane
    '3d'
    """
    if name in _THESIS_NAMES:
        return thesis_scenario(int(name[-1]))
    if name in _INTRUDER_NAMES:
        return intruder_scenario(name.removeprefix("intruder-"), INTRUDER_SPEED)
    if not Path(name).suffix and not Path(name).exists():
        presets = ", ".join((*_THESIS_NAMES, *_INTRUDER_NAMES))
        reason = f"is neither a preset ({presets}) nor a file"
        raise InvalidParameterError("--scenario", name, reason)
    return load_scenario(name)


def _format(x) -> str:
    if isinstance(x, bool | np.bool_):
        return "yes" if x else "no"
    if isinstance(x, float) and math.isnan(x):
        return "-"
    return f"{x:.4g}"


def comparison_text(table) -> str:
    """A comparison table of the form comparisons as aligned text, statuses listed below.

    Parameters
    ----------
    table : DataFrame
        From :func:`~ccm_opt.studies.comparisons.compare_forms` or
        :func:`~ccm_opt.studies.comparisons.compare_directions`.

    Returns
    -------
    str
        The numeric columns (``-`` for NaN) and, below them, each row's status.

    Examples
    --------
    >>> from ccm_opt.studies.comparisons import compare_forms
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> from ccm_opt.cli.simulate import comparison_text
    >>> print(comparison_text(compare_forms(thesis_scenario(3))).splitlines()[0])
    ... # doctest: +NORMALIZE_WHITESPACE
    settled clearance min_distance peak_a_lat_g energy settle_time plane_deviation
    rejoin_offset rejoin_heading_error_deg
    """
    text = [c for c in ("status", "detail") if c in table.columns]
    body = table.drop(columns=text).to_string(
        formatters={c: _format for c in table.columns if c not in text}
    )
    details = list(table["detail"]) if "detail" in table.columns else [""] * len(table)
    rows = zip(table["status"].items(), details, strict=True)
    notes = [
        f"  {' / '.join(str(k) for k in np.atleast_1d(key))}: {status}"
        + (f" ({detail})" if detail else "")
        for (key, status), detail in rows
    ]
    return "\n".join([body, "status:", *notes])


DYNAMICS = {
    "lag": (FirstOrderLag, 1),
    "second-order": (SecondOrderLag, 2),
    "jerk": (JerkLimited, 2),
    "bank": (CoordinatedTurn, (1, 2)),
}
"""``--dynamics NAME:NUMBERS``: the vehicle models of :mod:`~ccm_opt.sim.dynamic_models` and how
many numbers each takes (their first parameters, in order)."""


def dynamics_from_text(text: str):
    """A vehicle model from ``--dynamics``: ``lag:0.05``, ``second-order:20,0.7``, ...

    Parameters
    ----------
    text : str
        ``NAME:NUMBERS``, ``NAME`` one of :data:`DYNAMICS`, the numbers comma-separated.

    Returns
    -------
    VehicleDynamics
        The model.

    Raises
    ------
    InvalidParameterError
        Naming ``--dynamics``, for an unknown name, a wrong count of numbers or a value the
        model refuses (naming its parameter then).

    Examples
    --------
    >>> from ccm_opt.cli.simulate import dynamics_from_text
    >>> dynamics_from_text("lag:0.05")
    FirstOrderLag(tau=0.05)
    """
    name, _, numbers = str(text).partition(":")
    if name not in DYNAMICS:
        raise InvalidParameterError("--dynamics", text, f"must start with one of {list(DYNAMICS)}")
    model, count = DYNAMICS[name]
    try:
        values = [float(x) for x in numbers.split(",")] if numbers else []
    except ValueError:
        raise InvalidParameterError("--dynamics", text, "needs numbers after the colon") from None
    counts = count if isinstance(count, tuple) else (count,)
    if len(values) not in counts:
        raise InvalidParameterError(
            "--dynamics", text, f"{name} takes {' or '.join(map(str, counts))} number(s)"
        )
    return model(*values)


def maneuvers_text(traj) -> str:
    """The maneuvers of a flight through a field, one line each.

    Parameters
    ----------
    traj : Trajectory
        A replay of :class:`~ccm_opt.ClutterGuidance` (its ``maneuvers``).

    Returns
    -------
    str
        Index, kind, time [s], threats, radius and range [m], and why.

    Examples
    --------
    >>> from ccm_opt import Obstacle, Scenario, simulate
    >>> from ccm_opt.cli.simulate import maneuvers_text
    >>> field = Scenario([0, 0, 0], [30, 0, 0], obstacles=[Obstacle([400, 10, 0]),
    ...                  Obstacle([900, -15, 0])], r_sphere=50.0, detection_distance=150.0)
    >>> print(maneuvers_text(simulate(field)).splitlines()[0])
    0  avoid   t=8.344   threats 0    radius 50    range 150   obstacle 0 detected
    """
    lines = []
    for m in traj.maneuvers:
        threats = "+".join(str(k) for k in m.threats) or "-"
        extra = " (re-sized)" if m.resized else ""
        if m.kind == "escape":
            extra = f" (infeasible: needed a range of {m.needed_range:.4g} m)"
        lines.append(
            f"{m.index:<2} {m.kind:<7} t={m.time:<7.4g} threats {threats:<4} radius "
            f"{_format(m.radius):<5} range {_format(m.range):<5} {m.reason}{extra}"
        )
    return "\n".join(lines) if lines else "none"


def _sensor(args) -> Sensor | None:
    """The sensor of ``--sensor-range`` (with its field of view and rate), or None for the
    perfect one; a sensor flag without ``--sensor-range`` would be ignored: refused."""
    if getattr(args, "sensor_range", None) is None:
        for flag in ("field_of_view", "sensor_rate"):
            value = getattr(args, flag, None)
            if value is not None:
                raise InvalidParameterError(
                    f"--{flag.replace('_', '-')}",
                    value,
                    "needs --sensor-range: without it the thesis's perfect sensor flies, and "
                    "the flag would be ignored",
                )
        return None
    fov = getattr(args, "field_of_view", None)
    return Sensor(
        args.sensor_range, 360.0 if fov is None else fov, getattr(args, "sensor_rate", None)
    )


def run_simulate(args) -> int:
    """Run ``ccm-opt simulate`` for parsed ``args``; print the metrics; return the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        As parsed by the parser of :func:`add_simulate_command`.

    Returns
    -------
    int
        0 for a flight flown to its end, whatever its status (a collision is a result);
        3 for a flight that did not complete (``Integrator_Failed``, ``Guidance_Stalled``,
        ``Simulation_Incomplete``: :data:`~ccm_opt.cli._exit.INCOMPLETE`), said on standard
        error after the output; with ``--keep-sphere``, 3 also when the replay of a margin
        stopped before its closest approach (the keeping status, one of those codes).
        Errors are raised as :class:`~ccm_opt.errors.InvalidParameterError` (exit code 2
        from ``ccm-opt``).

    Raises
    ------
    InvalidParameterError
        Before any replay: an output that cannot be written, an unknown scenario,
        ``--field-of-view`` or ``--sensor-rate`` without ``--sensor-range``,
        ``--anticipate`` or ``--keep-sphere`` without ``--dynamics``, and every value the
        library refuses (named by its flag at ``ccm-opt``'s edge).

    Examples
    --------
    >>> import argparse, contextlib, io
    >>> from ccm_opt.cli.simulate import add_simulate_command
    >>> parser = argparse.ArgumentParser()
    >>> add_simulate_command(parser.add_subparsers())
    >>> args = parser.parse_args(["simulate", "--scenario", "thesis-1"])
    >>> with contextlib.redirect_stdout(io.StringIO()):
    ...     code = args.run(args)
    >>> code
    0
    """
    if args.csv:
        check_output_path("--csv", args.csv, [".csv"])
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.figure import Figure

        kinds = Figure().canvas.get_supported_filetypes()
        check_output_path("--plot", args.plot, [f".{k}" for k in kinds])
    sensor = _sensor(args)
    scenario = scenario_from_name(args.scenario)
    form = getattr(args, "form", "geometric")
    transition = getattr(args, "transition", "heading")
    options = dict(t_final=args.t_final, dt=args.dt, guidance_rate=args.guidance_rate)
    if sensor is not None:
        options["sensor"] = sensor
    if transition != "heading":
        options["transition"] = transition
    dynamics = getattr(args, "dynamics", None)
    for flag in ("anticipate", "keep_sphere"):
        if getattr(args, flag, False) and dynamics is None:
            raise InvalidParameterError(f"--{flag.replace('_', '-')}", True, "needs --dynamics")
    if dynamics is not None:
        model = dynamics_from_text(dynamics)
        scenario.single_obstacle("--dynamics")
        if is_moving(scenario.obstacle) or form == "thesis" or args.guidance == "cone":
            raise InvalidParameterError(
                "--dynamics", dynamics, "flies the geometric CCM against a static obstacle"
            )
        if getattr(args, "keep_sphere", False):
            kept = keep_sphere(
                scenario,
                args.maneuver,
                bool(args.anticipate),
                model,
                transition,
                **{k: v for k, v in options.items() if v is not None and k != "dt"},
            )
            traj = kept.trajectory
        else:
            law = ReactiveGuidance(
                scenario,
                args.maneuver,
                dynamics=model,
                transition=transition,
                anticipate=bool(args.anticipate),
            )
            traj = simulate(scenario, args.maneuver, form=form, guidance=law, **options)
    elif getattr(args, "guidance", "ccm") == "cone":
        t_end = options["t_final"] or 2 * default_t_final(scenario)  # the return takes longer
        options = {**options, "t_final": t_end}
        traj = simulate(
            scenario, args.maneuver, form=form, guidance=ConeGuidance(scenario), **options
        )
    else:
        traj = simulate(scenario, args.maneuver, form=form, **options)
    plane = f"{scenario.plane} plane"
    if scenario.plane == "3d":
        plane += f", avoidance {scenario.avoidance!r}"
    print(f"scenario   {scenario.name or args.scenario} ({plane})")
    rule = "" if transition == "heading" else f", {transition} transition"
    print(f"maneuver   {traj.maneuver}, {form} form{rule}, r_sphere {traj.r_sphere:g} m")
    print(f"radius     {traj.radius_source}")
    print(f"status     {traj.status}")
    if traj.detail:
        print(f"detail     {traj.detail}")
    if sensor is not None:
        print(f"sensor     {sensor.describe()}")
    if dynamics is not None:
        ahead = ", anticipating" if args.anticipate else ""
        print(f"vehicle    {model}{ahead} (lead {model.lead:g} s)")
        if getattr(args, "keep_sphere", False):
            print(
                f"margin     {kept.margin:.6g} m planned beyond r_sphere ({kept.status}, "
                f"least distance {kept.min_distance:.9g} m, {kept.iterations} replays)"
            )
            if kept.detail:
                print(f"           {kept.detail}")
    print(traj.events_dataframe().to_string(index=False))
    print(traj.metrics().to_series().to_string())
    if scenario.obstacle_count > 1:
        print("\nobstacles (distances [m], times [s]; avoided_by: the maneuvers below)")
        print(
            traj.obstacle_metrics().to_string(
                formatters={
                    c: _format
                    for c in (
                        "detection_time",
                        "detection_range",
                        "min_distance",
                        "min_distance_time",
                        "radius",
                        "clearance",
                        "separation",
                    )
                }
            )
        )
        print("\nmaneuvers")
        print(maneuvers_text(traj))
    if args.csv:
        traj.to_dataframe().to_csv(args.csv, index=False)
    if args.plot:
        from ..plots.replay_figures import plot_replay

        plot_replay(traj, args.plot)
    if scenario.plane == "3d" or getattr(args, "compare", False):
        print(
            "\nform comparison (clearance = min distance - r_sphere [m], energy [m^2/s^3], "
            "times [s], distances [m])"
        )
        print(comparison_text(compare_forms(scenario, **options)))
    if getattr(args, "directions", False):
        base = scenario if scenario.plane == "3d" else None
        print("\nforms over directions of flight (Table 3's encounter, obstacle ahead)")
        rule = {} if transition == "heading" else {"transition": transition}
        print(comparison_text(compare_directions(base=base, dt=args.dt, **rule)))
    status = traj.status
    if getattr(args, "keep_sphere", False) and flight_exit_code(kept.status):
        status = kept.status  # a margin's replay stopped before its closest approach
    code = flight_exit_code(status)
    if code:
        print(
            f"ccm-opt: the flight did not complete ({status}): exit code {code}", file=sys.stderr
        )
    return code
