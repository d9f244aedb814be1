"""The optimal avoidance trajectory: the yardstick for the CCM maneuver (beyond the thesis).

The small driver :func:`optimal_avoidance` checks its arguments, flies the CCM replay, and
hands each mesh to the point mass's solve (:mod:`~ccm_opt.ocp.point_mass`, over a
transcription method of :mod:`~ccm_opt.ocp.methods` chosen by ``solver``) or the vehicle
model's (:mod:`~ccm_opt.ocp.vehicle_model`), the estimate of the gap
(:mod:`~ccm_opt.ocp.mesh_gap`) choosing the meshes.

For the vehicle and obstacle of a :class:`~ccm_opt.Scenario`, :func:`optimal_avoidance`
finds the path of least energy (Eq. 6.8, ``integral of a_lat**2 dt``) that leaves the commanded
line at the CCM's detection point and returns to it, with the commanded direction, where the
CCM maneuver rejoins it, keeping ``|a_lat| <= a_max`` and clear of the *physical* obstacle (not
of the avoidance sphere). It is a direct transcription in the along-track coordinate
(:mod:`~ccm_opt.ocp.transcription`), solved by Ipopt from a smooth bump around the obstacle
(or, on request, from the CCM replay's path). The result holds a :class:`~ccm_opt.FlightPath`,
so the simulator's metrics and plots apply; its three regions are the three arcs of the
CCM's analogue: the lateral acceleration's sign. A moving obstacle (constant velocity or a
track) is avoided where it is at each instant: the transcription carries the time, and the
clearance is imposed against the obstacle's position then (:func:`optimal_avoidance`, Notes).

The clearance is imposed at sample points against the obstacle radius plus a margin for the
dip of the path between two samples (:func:`clearance_margin`). The margin is sized on the
solution, not on the guess: the problem is solved again with the margin the last solution
needs until the two agree (:data:`MARGIN_RTOL`), so the answer does not depend on the
initial guess.

:func:`compare_with_optimal` puts CCM with the thesis's radius, CCM with the energy-optimal
radius and the optimal trajectory side by side.

Ipopt's word is not taken for the answer: a converged solve is checked on its own path (the
clearance on dense samples and when re-flown, the acceleration limit, the rejoin, the time
bound; :data:`VERIFY_RTOL`), and a path that fails a check is reported as
``"Constraints_Violated"``, with the numbers in ``detail``.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pandas as pd
from tqdm import tqdm  # the text bar: no widget library needed in notebooks

from .._casadi import nlp_options
from .._validation import check_choice, real_number, whole_number
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..optimize.radius import optimize_radius
from ..sim.obstacles import is_moving
from ..sim.replay import simulate
from ..sim.scenario import Scenario, resolve_radius
from ..sim.trajectory import Trajectory
from ..sim.vehicles import AnglePointMass, PointMass
from .margin import MARGIN_RTOL, MARGIN_SOLVES, clearance_margin
from .mesh_gap import GAP_RTOL, MAX_REFINEMENTS, _estimated, extrapolated_optimum
from .methods import TRANSCRIPTIONS
from .optimum import STATUSES, VERIFY_RTOL, OptimalAvoidance
from .point_mass import _point_mass_avoidance
from .problem import (
    ENCOUNTER_RTOL,
    _closest,
    _field,
    _first_within,
    _relative_pieces,
    _same_encounter,
)
from .reflight import _resimulate, _resimulate_fast
from .transcription import IPOPT_DEFAULTS
from .vehicle_model import _vehicle_avoidance, _vehicle_checks

__all__ = [
    "ENCOUNTER_RTOL",
    "GAP_RTOL",
    "MARGIN_RTOL",
    "MARGIN_SOLVES",
    "MAX_REFINEMENTS",
    "STATUSES",
    "VERIFY_RTOL",
    "OptimalAvoidance",
    "clearance_margin",
    "compare_with_optimal",
    "extrapolated_optimum",
    "optimal_avoidance",
]

# read from here by earlier code and tests: the encounter's closed forms and the re-flights
_ENCOUNTER_FORMS = (_closest, _first_within, _relative_pieces, _resimulate, _resimulate_fast)

SPACES = ("plane", "3d")
SOLVERS = tuple(TRANSCRIPTIONS)
WARM_STARTS = ("ccm", "cold")

_KEYWORDS = (
    "scenario",
    "n_intervals",
    "warm_start",
    "space",
    "max_duration",
    "clearance_samples",
    "ccm",
    "progress",
    "solver",
    "gap_rtol",
)
_COMPARE_OPTIONS = (
    "n_intervals",
    "warm_start",
    "space",
    "max_duration",
    "clearance_samples",
    "progress",
    "solver",
    "gap_rtol",
)


def optimal_avoidance(
    scenario: Scenario,
    n_intervals: int = 40,
    warm_start: str = "cold",
    space: str = "plane",
    max_duration: float | None = None,
    clearance_samples: int = 16,
    ccm: Trajectory | None = None,
    progress: bool = False,
    solver: str = "ipopt",
    gap_rtol: float = GAP_RTOL,
    **ipopt_options,
) -> OptimalAvoidance:
    """Least-energy avoidance path for a scenario's vehicle and obstacle (beyond the thesis).

    Parameters
    ----------
    scenario : Scenario
        The encounter; its vehicle's ``a_max`` bounds the lateral acceleration (an unlimited
        vehicle leaves it unbounded).
    n_intervals : int, default 40
        Mesh intervals along the track (for a vehicle model, in time) of the first solve. The
        result is on this mesh unless its estimated gap to the continuous optimum exceeds
        ``gap_rtol``, when the mesh is doubled (Notes).
    warm_start : {"cold", "ccm"}, default "cold"
        Initial guess: a smooth bump that knows only the obstacle, or the CCM replay's path.
        Both reach the same optimum (the margin is sized on the solution); the bump is the
        default because it gets there in fewer iterations: on Table 5's grid 6-14 against
        15-19, in about half the time or less, the CCM path being a poor guess for a maneuver
        that spends a tenth of its energy.
    space : {"plane", "3d"}, default "plane"
        Search in the CCM's plane of maneuver, or in 3D (both cross-track directions free).
    max_duration : float, optional
        Upper bound on the maneuver time [s] (the time is otherwise free).
    clearance_samples : int, default 16
        Points per interval where the clearance is imposed. The clearance margin, the main
        error of the transcription, shrinks with the square of the sample spacing: 16 an
        interval at 40 intervals gives the energy of 8 at 80, in about the time of 8 at 40.
    ccm : Trajectory, optional
        A CCM replay of this encounter (default: ``simulate(scenario)``): it fixes the
        detection and rejoin points, and is the guess of ``warm_start="ccm"``. Its
        scenario must have the same start, velocity, obstacle, detection distance and vehicle
        (to :data:`ENCOUNTER_RTOL`); its radius, objective, plane and turn may differ, since
        they choose the CCM maneuver, whose detection and rejoin points the optimum keeps.
    progress : bool, default False
        Show a tqdm bar on standard error counting Ipopt's iterations (over every solve of
        the call: the problem is solved again until the clearance margin is consistent with
        the solution).
    solver : {"ipopt", "fatrop"}, default "ipopt"
        ``"ipopt"``: today's transcription and re-flight, every number as it always was.
        ``"fatrop"``: the fast path, the same problem ordered stage by stage
        (:mod:`~ccm_opt.ocp.stagewise`) and solved by the structure-exploiting fatrop, its
        functions compiled when :func:`~ccm_opt.ocp.stagewise.compile_fatrop_path` has compiled
        them once on this machine (otherwise evaluated by CasADi's virtual machine), re-solves of
        the margin fixed point started from the last solution, and the re-flight by RK4
        along the track, its steps ending on the mesh's nodes, in one CasADi call (it agrees
        with the CVODES re-flight to about 1e-7 m); on Table 5's grid its energy agrees with
        Ipopt's to 1e-8 (relative). The ideal point mass only; it takes no solver options.
    gap_rtol : float, default :data:`GAP_RTOL` (5e-4)
        The estimated gap to the continuous optimum, relative, the result must meet: while
        it is larger, the mesh is doubled, at most :data:`MAX_REFINEMENTS` times (``inf``:
        the estimate alone, never a refinement).
    **ipopt_options
        Passed to Ipopt, vetted before any work.

    Returns
    -------
    OptimalAvoidance
        The trajectory, energy, clearance checks, Ipopt's statistics and multipliers, the
        estimated continuous optimum and the gap to it (``estimated_optimum``,
        ``estimated_gap``); its ``status`` is a code of :data:`STATUSES`.

    Raises
    ------
    InvalidParameterError
        For a bad argument (a ``gap_rtol`` that is not > 0), a ``ccm`` that is not a CCM
        replay of this encounter, an Ipopt
        option value Ipopt rejects, or a scenario whose CCM replay has no complete maneuver
        (no obstacle on the way: nothing to avoid); for a vehicle model (Notes), a moving
        obstacle (``scenario.obstacle``) or a model not commanded by an acceleration
        (``vehicle.dynamics``).
    TypeError
        For a keyword that is neither a parameter nor an Ipopt option, before any work.

    Notes
    -----
    The start and end points, both on the commanded line, are those of the CCM replay:
    detection at distance dd, rejoin where the CCM's third arc ends (2 d along the track).
    The clearance is imposed at ``clearance_samples`` points an interval against the obstacle
    radius plus a margin m, the largest dip of the path below its samples
    (:func:`clearance_margin`: ``m ~ (1 / R + kappa) ds**2 / 8`` for obstacle radius R,
    sample spacing ds along the path and largest curvature kappa), so the continuous path
    clears the obstacle too, which the dense samples and the re-simulation check. The margin
    depends on the solution (its largest slope and curvature), so it is found as a fixed
    point: a first margin from the guess; after each solve, the margin the solution needs;
    solved again, from the last solution, with that margin (raised by half of
    :data:`MARGIN_RTOL`) until ``needed <= imposed <= needed (1 + MARGIN_RTOL)``. The answer
    is thus that of one problem, whatever the guess: both warm starts agree to 1e-5
    (relative) on every row of Table 5's grid, and at V = 75 m/s, dd = 400 m so do CCM
    guesses flown at radii of 100, 209.39 and 300 m. At most :data:`MARGIN_SOLVES` solves are
    made; a margin still inconsistent after them is reported as
    ``status="Margin_Not_Converged"``. On Table 5's grid at 40 intervals of 8 samples the
    margin is 6-107 mm (it grows with the square of the sample spacing, ``2 dd / 320``), and
    more ``clearance_samples`` shrink it quadratically (the default 16: a quarter). On the
    same mesh, the clearance sampled without a margin is a relaxation (a lower bound on the
    energy, its path possibly inside the obstacle between samples) and with the margin a
    restriction (an upper bound, its path certified clear): at dd = 400 m, 387.70 against
    387.97 m^2/s^3 with 8 samples an interval, 387.77 with 16 and 387.71 with 32.

    The gap to the continuous optimum is estimated a posteriori, by Richardson extrapolation
    (:func:`extrapolated_optimum`): after the solve on ``n`` intervals, the same problem is
    solved on a companion mesh of ``n // 2`` intervals (of ``2 n`` below 8), started from the
    first solution resampled on its nodes, and, the error being of second order in the
    interval (the clearance margin, ``O(ds**2)``, dominates it),
    ``E* = E_n + (E_n - E_c) / (r**2 - 1)`` with ``r = n / n_c``; ``estimated_gap`` is
    ``E_n / E* - 1``. While it exceeds ``gap_rtol`` the mesh is doubled, each new mesh
    started from the last solution, and the estimate is taken from the last two meshes;
    ``meshes`` lists every mesh solved with its energy, and ``iterations`` and
    ``solve_time`` count every solve. A gap still above ``gap_rtol`` after
    :data:`MAX_REFINEMENTS` doublings, or a companion mesh without a path (no estimate:
    NaN), is said in ``detail``; neither changes ``feasible``, which judges the path
    returned. Checked against optima computed independently (tests): on Table 5's
    dd = 300 and 400 m the default result is within 1.0e-4 and 1.8e-4 of the optimum that
    meshes of up to 320 intervals converge to (905.03 and 387.70 m^2/s^3), and the estimate
    within 1e-5 of it; for ``FirstOrderLag(0.1)`` on dd = 300 m, 913.49 against 913.44 (40
    and 80 intervals extrapolated), the estimate from 20 intervals, not yet asymptotic for a
    lag, erring on the safe side (4.3e-4 against 5e-5). Against a moving obstacle the error
    falls at about first order (a crossing intruder at 25 m/s: 146.017, 145.902 and 145.814
    m^2/s^3 at 20, 40 and 320 intervals), and the estimate takes ``p = 1``.

    A moving obstacle (:class:`~ccm_opt.sim.obstacles.ConstantVelocity` or
    :class:`~ccm_opt.sim.obstacles.Track`; beyond the thesis, Sec. 7.1) is taken from the
    scenario alone, not from the CCM replay (whose law reads the obstacle where it is at
    detection): detection is the earliest ``t >= 0`` with ``|start + v t - c(t)| = dd``,
    closed form on each straight piece of the relative motion (the smaller root of a
    quadratic); the maneuver is ``L = 2 V (t_c - t_det)`` long, symmetric about the straight
    flight's closest approach ``t_c`` (today's ``2 d`` for an obstacle at rest), lengthened
    (once per turn of a track) until that flight, continued from the rejoin point on
    schedule, keeps out of the avoidance sphere. The clearance is imposed against the
    obstacle where it is when the vehicle reaches each sample (the time is a state of the
    transcription, :mod:`~ccm_opt.ocp.transcription`), with the margin of
    :func:`clearance_margin` for a moving centre, and checked on the path's dense samples,
    re-flown, and on the straight flight after the rejoin (which the solution reaches later
    than on schedule: a miss there is ``"Constraints_Violated"``). The plane of the search is
    the scenario's; the cold guess dodges away from where the straight flight passes the
    obstacle (against its drift when it would pass through the centre: behind a crossing
    intruder). Limits: the speed is fixed and the heading within ``atan(MAX_SLOPE)`` = 70 deg
    of the commanded direction, so the vehicle cannot wait or turn back; an intruder that
    only such a path escapes (overtaking the vehicle from behind at close range, a fast one
    that sweeps the line) leaves Ipopt without a path: its status, with ``detail`` naming the
    limit. A zero velocity is an obstacle at rest: today's problem, exactly.

    A vehicle whose dynamics are not the ideal point mass (``scenario.vehicle.dynamics``: a
    lag, a bank-to-turn model, :class:`~ccm_opt.sim.dynamic_models.GravityPointMass`) is planned
    for with its own model (:mod:`~ccm_opt.ocp.time_domain`: a time-domain collocation whose state
    is the model's and whose control is the command), between the detection and rejoin
    points of the ideal point mass's CCM replay (the same track length, so that the two
    optima compare), ending there on the line, in the commanded direction, its own states
    at rest; the cost is the flown ``integral |a_lat|**2 dt``, what the replay measures. The
    ``"cold"`` start is then the point mass's optimum, ``"ccm"`` the vehicle's CCM replay
    (``ccm``); the result's ``vehicle`` holds the model's states and the command, and the
    checks add the re-flown states at the nodes (within :data:`VERIFY_RTOL` of the track
    length of the transcribed ones). An obstacle that moves is refused for such a vehicle.

    ``feasible`` is judged on the path, not on Ipopt's status alone: a converged path must
    clear the obstacle on its dense samples and when re-flown, keep ``|a_lat| <= a_max``,
    end on the rejoin point with the commanded direction and meet ``max_duration``, each to
    :data:`VERIFY_RTOL`; otherwise ``status="Constraints_Violated"`` and ``detail`` says
    which check failed, by how much (the path is kept, for inspection).

    Examples
    --------
    >>> from ccm_opt import thesis
    >>> from ccm_opt.ocp.driver import optimal_avoidance
    >>> best = optimal_avoidance(thesis.scenario(1))
    >>> best.feasible, best.energy < best.ccm.metrics().energy
    (True, True)
    """
    scenario, t_max, options, gap_rtol = _arguments(
        "optimal_avoidance",
        scenario,
        n_intervals,
        warm_start,
        space,
        max_duration,
        clearance_samples,
        ccm,
        progress,
        ipopt_options,
        solver,
        gap_rtol,
    )
    vehicle = not isinstance(scenario.vehicle.dynamics, PointMass | AnglePointMass)
    if vehicle:
        _vehicle_checks(scenario)
    ccm = simulate(scenario) if ccm is None else ccm
    # one bar for the whole call: every mesh's iterations, the companion's too
    bar = tqdm(unit="it", desc="optimal_avoidance (Ipopt iterations)") if progress else None
    if vehicle:

        def solve(n, previous, full=True):
            path = None if previous is None else previous[0].trajectory
            return _vehicle_avoidance(
                scenario,
                n,
                warm_start,
                space,
                t_max,
                clearance_samples,
                ccm,
                bar,
                options,
                guess_path=path,
                full=full,
            ), None
    else:

        def solve(n, previous, full=True):
            return _point_mass_avoidance(
                scenario,
                n,
                warm_start,
                space,
                t_max,
                clearance_samples,
                ccm,
                bar,
                options,
                TRANSCRIPTIONS[solver],
                None if previous is None else previous[1],
                full,
            )

    # energies below the solver's tolerance on the scaled cost (V**3 / L times 1e-8) are a
    # straight flight's zero, whose gap is 0
    floor = IPOPT_DEFAULTS["tol"] * scenario.speed**3 / scenario.detection_distance
    # the order of the error in the interval: measured 2 at rest, about 1 against a moving
    # obstacle (Notes), where the second-order estimate would fall short of the gap
    order = 1.0 if is_moving(scenario.obstacle) else 2.0
    with contextlib.nullcontext() if bar is None else bar:
        return _estimated(solve, n_intervals, gap_rtol, floor, order)


def _arguments(
    function,
    scenario,
    n_intervals,
    warm_start,
    space,
    max_duration,
    clearance_samples,
    ccm,
    progress,
    ipopt_options,
    solver="ipopt",
    gap_rtol=GAP_RTOL,
) -> tuple:
    """Every check of :func:`optimal_avoidance`'s arguments, before any work: the scenario
    (radius resolved), ``max_duration`` as a float or inf, the Ipopt options' key and
    ``gap_rtol`` as a float."""
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    scenario.single_obstacle(f"{function}()")
    whole_number("n_intervals", n_intervals, minimum=4)
    whole_number("clearance_samples", clearance_samples, minimum=1)
    check_choice("warm_start", warm_start, WARM_STARTS)
    check_choice("space", space, SPACES)
    t_max = real_number("max_duration", max_duration, positive=True, allow_none=True)
    gap_rtol = real_number("gap_rtol", gap_rtol, positive=True, allow_inf=True)
    if not isinstance(progress, bool | np.bool_):
        raise InvalidParameterError("progress", progress, "must be True or False")
    check_choice("solver", solver, SOLVERS)
    method = TRANSCRIPTIONS[solver]
    if not method.takes_options and ipopt_options:
        raise TypeError(
            f"{function}() got unexpected keyword arguments "
            f"{sorted(ipopt_options)} (solver={solver!r} takes no solver options)"
        )
    if method.point_mass_only and not isinstance(
        scenario.vehicle.dynamics, PointMass | AnglePointMass
    ):
        raise InvalidParameterError(
            "solver", solver, "a vehicle model's transcription is solved by Ipopt only"
        )
    key = nlp_options(
        "ipopt", IPOPT_DEFAULTS, ipopt_options, function=function, keywords=_KEYWORDS
    )
    scenario = resolve_radius(scenario)
    if ccm is not None:
        if not isinstance(ccm, Trajectory):
            raise InvalidParameterError(
                "ccm", ccm, "must be a CCM replay (a Trajectory from ccm_opt.simulate)"
            )
        differs = _same_encounter(scenario, ccm.scenario)
        if differs is not None:
            ours, theirs = (_field(x, differs) for x in (scenario, ccm.scenario))
            raise InvalidParameterError(
                "ccm",
                ccm.scenario.name or "Trajectory",
                f"was flown in another encounter: its scenario's {differs} is {theirs!r}, "
                f"this scenario's is {ours!r} (they must agree to {ENCOUNTER_RTOL:g})",
            )
    return scenario, math.inf if t_max is None else t_max, dict(key), gap_rtol


def compare_with_optimal(scenario: Scenario, **options) -> pd.DataFrame:
    """CCM with the thesis's radius, CCM with the energy-optimal radius, and the optimum.

    Parameters
    ----------
    scenario : Scenario
        The encounter; its vehicle's limits size both CCM radii with
        :func:`ccm_opt.optimize_radius` (objectives ``"thesis"`` and ``"energy"``). Against a
        moving obstacle the radii are sized as for the obstacle at rest, and the CCM against
        an intruder (:class:`~ccm_opt.IntruderGuidance`) keeps that sphere from the obstacle
        as it moves.
    **options
        Passed to :func:`optimal_avoidance` (``n_intervals``, ``warm_start``, ``space``,
        ``max_duration``, ``clearance_samples``, ``progress`` and Ipopt options), all checked
        before any flight.

    Returns
    -------
    pandas.DataFrame
        Rows ``ccm_thesis``, ``ccm_energy``, ``optimal``; columns ``r_sphere`` [m],
        ``energy`` [m^2/s^3], ``energy_ratio`` (energy over the optimum's), ``peak_a_lat_g``
        [g], ``min_distance`` [m] (smallest distance to the obstacle center, as
        ``metrics().min_distance``), ``clearance`` [m] (as ``metrics().clearance``: how far the
        path stays outside the radius it must keep out of, ``r_sphere`` for the CCM rows and
        the physical obstacle radius for the optimum, which has no avoidance sphere),
        ``duration`` [s], ``path_length`` [m] and ``note`` (how the radius was chosen, the
        optimum's status and detail, or why a variant could not be flown: an energy-optimal
        radius on the obstacle bound is the obstacle's own surface).

    Raises
    ------
    InvalidParameterError
        As :func:`optimal_avoidance`, and when the vehicle's limits leave no CCM radius.
    TypeError
        For a keyword that :func:`optimal_avoidance` does not take and that is not an Ipopt
        option, before any flight.

    Examples
    --------
    >>> from ccm_opt import Obstacle, Scenario, Vehicle
    >>> from ccm_opt.ocp.driver import compare_with_optimal
    >>> import ccm_opt
    >>> s = Scenario([0, 0, 0], [75, 0, 0], Obstacle([1100, 0, 0], 50.0), 157.0, 300.0,
    ...              vehicle=Vehicle(a_max=5 * ccm_opt.G0))
    >>> table = compare_with_optimal(s)
    >>> bool(table.loc["optimal", "energy"] <= table["energy"].min())
    True
    >>> bool(0.0 <= table.loc["optimal", "clearance"] < 0.05)  # grazes the obstacle
    True
    """
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    own = {k: options[k] for k in _COMPARE_OPTIONS if k in options}
    ipopt = {k: v for k, v in options.items() if k not in own}
    if "ccm" in ipopt:
        raise TypeError("compare_with_optimal() flies its own CCM replays: it takes no 'ccm'")
    defaults = {
        "n_intervals": 40,
        "warm_start": "cold",
        "space": "plane",
        "max_duration": None,
        "clearance_samples": 16,
        "progress": False,
    }
    _arguments(
        "compare_with_optimal", scenario, **{**defaults, **own}, ccm=None, ipopt_options=ipopt
    )
    if not math.isfinite(scenario.vehicle.a_max):
        raise InvalidParameterError(
            "vehicle.a_max", scenario.vehicle.a_max, "sizing the CCM radii needs a finite limit"
        )
    if scenario.obstacle.radius <= 0:
        raise InvalidParameterError(
            "obstacle.radius", scenario.obstacle.radius, "sizing the CCM radii needs a radius > 0"
        )
    rows, flights = {}, {}
    moving = is_moving(scenario.obstacle)
    for label, objective in (("ccm_thesis", "thesis"), ("ccm_energy", "energy")):
        spec = "optimal"
        if moving:  # the sphere sized as for the obstacle at rest, kept from it as it moves
            spec = optimize_radius(
                scenario.speed,
                scenario.detection_distance,
                scenario.obstacle.radius,
                scenario.vehicle.a_max,
                objective=objective,
            )
        try:
            flights[label] = simulate(scenario.replace(r_sphere=spec, objective=objective))
        except InvalidParameterError as err:  # e.g. the radius is the obstacle's own surface
            rows[label] = {"note": f"not flown: {err}"}
    if not flights:
        raise InvalidParameterError(
            "scenario",
            scenario.name or scenario,
            "the vehicle's limits leave no CCM radius to fly",
        )
    best = optimal_avoidance(scenario, ccm=next(iter(flights.values())), **options)
    for label, traj in flights.items():
        m = traj.metrics()
        rows[label] = {
            "r_sphere": traj.r_sphere,
            "energy": m.energy,
            "peak_a_lat_g": m.peak_a_lat_max / G0,
            "min_distance": m.min_distance,
            "clearance": m.clearance,
            "duration": m.maneuver_duration,
            "path_length": m.path_length,
            "note": traj.radius_source,
        }
    optimal = best.trajectory.metrics() if best.trajectory is not None else None
    note = f"{best.status}: {best.detail}" if best.detail else best.status
    rows["optimal"] = {
        "r_sphere": math.nan,
        "energy": best.energy,
        "peak_a_lat_g": best.peak_a_lat / G0,
        "min_distance": optimal.min_distance if optimal else math.nan,
        "clearance": optimal.clearance if optimal else math.nan,
        "duration": best.duration,
        "path_length": best.path_length,
        "note": note,
    }
    order = ["ccm_thesis", "ccm_energy", "optimal"]
    table = pd.DataFrame([rows[k] for k in order], index=order)
    table.insert(2, "energy_ratio", table["energy"] / best.energy)
    return table
