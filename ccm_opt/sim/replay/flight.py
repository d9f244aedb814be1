"""The replay's driver: :func:`simulate` flies a scenario region after region.

It checks the inputs once (:func:`_prepare`), builds the law that ``form`` names unless one is
given (:func:`_guidance`), flies (:func:`_fly`) and returns the
:class:`~ccm_opt.sim.trajectory.Trajectory`, which judges its own status. How long a replay
flies by default is :func:`default_t_final`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._casadi import interruptible
from ..._validation import check_choice, implements, real_number
from ...errors import InvalidParameterError
from ...models.kinematics import turn_rate_vector
from ..guidance.base import TRANSITIONS, Event, Guidance, closest_approach_time, detection_time
from ..guidance.clutter_law import ClutterGuidance
from ..guidance.intruder import IntruderGuidance
from ..guidance.planar import MANEUVERS, ReactiveGuidance
from ..guidance.thesis_form import ThesisGuidance
from ..obstacles import is_moving
from ..scenario import Scenario, resolve_radius
from ..sensors import PerfectSensor, SensorModel
from ..trajectory import FORMS, Trajectory
from .events import _look_again, _next_revision
from .messages import _solver_messages, _solver_text
from .segment import _LADDER, _clock, _Context, _Run, _Stalled
from .sensing import _Detection, _detection
from .settings import CALL_BUDGET, MAX_SAMPLES, ReplaySettings

__all__ = ["default_t_final", "simulate"]

_KNOBS = {"dt": 0.01, "method": "cvodes", "event_tol": 1e-10, "max_samples": MAX_SAMPLES}


def default_t_final(scenario: Scenario) -> float:
    """Default end time of a replay: ``2 t_cpa + 2 dd / V`` [s].

    Parameters
    ----------
    scenario : Scenario
        The encounter.

    Returns
    -------
    float
        ``2 t_cpa + 2 dd / V`` [s]: ``t_cpa`` is the time to the closest point of approach on
        the commanded path (0 if it is behind, or if it moves with the vehicle and the
        separation never changes); the rejoin lies ``d <= dd`` beyond it, so the
        default covers the maneuver and some cruise after it. Against a moving obstacle
        (:func:`~ccm_opt.sim.obstacles.is_moving`) ``t_cpa`` is that of the relative
        motion, and the default is at least ``t_det + (pi + 2) dd / (V - |u|)`` (``V - |u|``
        at least ``V / 10``): the virtual obstacle of the plan lies up to
        ``dd / (1 - |u| / V)`` ahead. For several obstacles, the largest of the defaults of
        each alone plus ``2 dd / V`` (the return to the commanded line after the last).

    Examples
    --------
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> from ccm_opt.sim.replay import default_t_final
    >>> round(default_t_final(thesis_scenario(3)), 6)
    20.0
    """
    if scenario.obstacle is None:  # a field: the latest encounter, and a return after it
        singles = [scenario.replace(obstacle=ob) for ob in scenario.obstacles]
        after = 2 * scenario.detection_distance / scenario.speed
        return max(map(default_t_final, singles)) + after
    t_close = closest_approach_time(scenario)
    if not math.isfinite(t_close):  # moving with the vehicle: every instant is the closest
        t_close = 0.0
    static = 2 * max(t_close, 0.0) + 2 * scenario.detection_distance / scenario.speed
    if not is_moving(scenario.obstacle):
        return static
    # against an intruder the virtual obstacle lies up to dd / (1 - |u| / V) from detection
    # and the maneuver flies at most about pi times that
    t_det = detection_time(scenario)
    if not math.isfinite(t_det):
        return static
    u = float(np.linalg.norm(scenario.obstacle.velocity(t_det)))
    gap = max(scenario.speed - u, 0.1 * scenario.speed)
    return max(static, t_det + (math.pi + 2) * scenario.detection_distance / gap)


def simulate(
    scenario: Scenario,
    maneuver: str = "curvature",
    t_final: float | None = None,
    dt: float = 0.01,
    *,
    form: str = "geometric",
    guidance_rate: float | None = None,
    method: str = "cvodes",
    event_tol: float = 1e-10,
    elevation_band: float = math.radians(1.0),
    settle_tol: float = 1e-6,
    guidance: Guidance | None = None,
    max_samples: int = MAX_SAMPLES,
    transition: str = "heading",
    sensor: SensorModel | None = None,
    settings: ReplaySettings | None = None,
    **integrator_options,
) -> Trajectory:
    """Replay the reactive avoidance maneuver with a ``casadi.integrator`` (Secs. 4.3, 5.2).

    Parameters
    ----------
    scenario : Scenario
        The encounter.
    maneuver : {"curvature", "sharp"}, default "curvature"
        The three-arc maneuver of Ch. 4, or the sharp turn of Eq. 4.1 (geometric form only).
    t_final : float, optional
        End time [s]. Default: twice the time to the closest point of approach on the
        commanded path plus ``2 dd / V``, which covers the maneuver and some cruise after it
        (:func:`default_t_final`), or a law's own ``horizon()`` where it is longer (the
        cone law's return to its line takes minutes at a low turn rate).
    dt : float, default 0.01
        Output step [s]. Switches are located independently of it.
    form : {"geometric", "thesis"}, default "geometric"
        ``"geometric"``: the velocity turns about the normal of the avoidance plane (the
        scenario's plane, or for ``plane="3d"`` the plane of its ``avoidance``) at V / radius;
        no direction of flight is singular. Against a moving obstacle (a
        :class:`~ccm_opt.sim.obstacles.ConstantVelocity` or
        :class:`~ccm_opt.sim.obstacles.Track` that moves) this form flies
        :class:`~ccm_opt.sim.guidance.intruder.IntruderGuidance`: detection on the
        obstacle's motion, the cone test in relative velocity, three arcs around a virtual
        obstacle at its predicted position at passage (``Cannot_Keep_Sphere`` when no
        maneuver within ``a_max`` keeps the sphere clear). ``"thesis"``: the coupled heading
        and elevation rates of Eqs. 5.1-5.5 (:class:`~ccm_opt.ThesisGuidance`), faithfully,
        including where they misbehave; its trouble is in ``status`` and the metrics.
    guidance_rate : float, optional
        Rate of a discrete guidance loop [Hz]: the switching conditions are tested only every
        ``1 / guidance_rate`` seconds and the commanded turn is held in between (the output
        step then divides that period). Default: continuous guidance, switches located as
        events.
    method : {"cvodes", "idas", "rk", "collocation"}, default "cvodes"
        The ``casadi.integrator`` plugin.
    event_tol : float, default 1e-10
        Tolerance on the time of each switch [s].
    elevation_band : float, default radians(1)
        Thesis form: half-width of its error band around +-90 deg elevation [rad].
    settle_tol : float, default 1e-6
        Thesis form: tolerance on heading and elevation for "settled" [rad].
    guidance : Guidance, optional
        A guidance law to fly instead of the one ``form`` and ``maneuver`` name (any
        implementation of :class:`~ccm_opt.sim.guidance.base.Guidance`, built for this
        scenario with its radius resolved); ``form`` then only labels the result.
    max_samples : int, default :data:`MAX_SAMPLES`
        Most output samples (``t_final / dt + 1``) the replay may make, and most updates of a
        rated sensor (``t_final * sensor.rate + 1``), checked before any work.
    transition : {"heading", "distance"}, default "heading"
        How region 3 ends, one of Sec. 5.1's two transition rules
        (:data:`~ccm_opt.sim.guidance.base.TRANSITIONS`): ``"heading"``, the commanded heading
        (and elevation) regained, as the thesis does in 3D; ``"distance"``, the vehicle a
        detection distance away from the obstacle again (a switch located as an event, like
        every other), where it takes the commanded direction from where it is
        (:func:`~ccm_opt.sim.guidance.base.settle_velocity`; the turn is the event's
        ``heading_jump``). The rules end the planar and geometric 3D maneuvers at the same
        point (:func:`~ccm_opt.sim.guidance.base.distance_transition`); the thesis form
        settles off the commanded line (status ``Not_Rejoined``). With ``guidance`` given,
        the law's own ``transition`` attribute is recorded, if it has one.
    sensor : SensorModel, optional
        What detects the obstacle (:mod:`~ccm_opt.sim.sensors`). Default
        :class:`~ccm_opt.sim.sensors.PerfectSensor`, the thesis's: detection exactly at
        ``dd``, continuously (the law's own detection test). A
        :class:`~ccm_opt.sim.sensors.Sensor` detects at its first update at which the
        obstacle is within its range and field of view, closing; the law plans from the
        state there, at the actual distance. A keyword rather than a scenario field: like
        ``guidance_rate`` it describes the vehicle's equipment, not the encounter, and one
        scenario is flown under several sensors. Not with ``form="thesis"``.
    settings : ReplaySettings, optional
        The integration knobs as one object (:class:`ReplaySettings`); when given, ``dt``,
        ``method``, ``event_tol``, ``max_samples`` and the plugin's options must keep their
        defaults here (the settings hold them).
    **integrator_options
        Options of the plugin (e.g. ``abstol``, ``reltol``), merged over
        :data:`DEFAULT_INTEGRATOR_OPTIONS`; list values are fine. A keyword that is neither a
        parameter above nor an option of the plugin raises :class:`TypeError`.

    Returns
    -------
    Trajectory
        Samples, switches, the plan flown and, via ``metrics()``, its figures of merit; its
        ``status`` is a code of :data:`~ccm_opt.sim.trajectory.STATUSES` judged on what was
        flown, its ``detail`` the text.

    Raises
    ------
    InvalidParameterError
        For a bad scenario, maneuver, form (the thesis form against a moving obstacle),
        transition, time, rate, method or integrator option value, settings given beside the
        knobs they hold, or
        ``t_final / dt`` beyond ``max_samples`` (before any work).
    TypeError
        For a keyword that is neither a parameter nor an option of the integrator plugin.
    KeyboardInterrupt
        For Ctrl-C, also when it lands inside the integrator (never a result).

    Notes
    -----
    The driver is small (the shape of ``scipy.integrate.solve_ivp``): it checks the inputs
    (:func:`_prepare`), then flies region after region (:func:`_fly`), each region flown by
    the detection strategy (:mod:`~ccm_opt.sim.replay.sensing`) and ended by the law's
    ``switch`` (its own signal) or ``sense`` (a detection), or stopped for the law to look
    again (``next_revision``, ``revise``); the law is read only through the
    :class:`~ccm_opt.sim.guidance.base.Guidance` contract. The trajectory judges itself
    (:meth:`~ccm_opt.sim.trajectory.Trajectory.judged`).

    The status is judged on the samples flown, for any guidance law and rate: the closest
    sample against ``r_sphere`` (``Sphere_Violated``), the path against the obstacle's own
    radius (``Collision``), the last sample against the commanded line (``Not_Rejoined``,
    :data:`~ccm_opt.sim.trajectory.SETTLE_TOL`), and a flight that came within ``dd`` without
    a detection (``Detection_Missed``: a discrete guidance loop that never sampled it).

    The replay cannot stall. Each integrator call advances time by at least one output step,
    and an output step is never finer than ``max(event_tol, 1e-12 t_final)`` (a short region
    is sampled finer than ``dt``, but not below the switch tolerance, nor where time would
    stop advancing in floating point). A replay that needs more than :data:`CALL_BUDGET` calls
    beyond two per full output grid ends with ``"Guidance_Stalled"``. A path tangent to the
    avoidance zone is a decided case (:data:`~ccm_opt.sim.guidance.base.TANGENT_TOL`).

    Examples
    --------
    >>> from ccm_opt.studies.thesis import scenario as thesis_scenario
    >>> from ccm_opt.sim.replay import simulate
    >>> traj = simulate(thesis_scenario(1))
    >>> [e.name for e in traj.events]
    ['detection', 'tangent point', 'leave avoidance circle', 'commanded heading regained']
    >>> round(traj.metrics().min_distance, 6), traj.geometry_error() < 1e-4
    (50.0, True)
    >>> thesis = simulate(thesis_scenario(3), form="thesis")
    >>> thesis.metrics().maneuver_complete, round(thesis.metrics().clearance, 2)
    (True, -6.1)
    >>> thesis.status
    'Sphere_Violated'
    """
    knobs = dict(dt=dt, method=method, event_tol=event_tol, max_samples=max_samples)
    with interruptible() as stop, _solver_messages() as said:  # Ctrl-C in the set-up too
        return _replay(
            _prepare(
                scenario,
                maneuver,
                t_final,
                form,
                guidance_rate,
                elevation_band,
                settle_tol,
                guidance,
                transition,
                sensor,
                settings,
                knobs,
                integrator_options,
            ),
            maneuver,
            stop,
            said,
        )


def _replay(flight: _Flight, maneuver: str, stop, said) -> Trajectory:
    """Fly a checked flight inside ``simulate``'s interruptible block (``stop``, ``said``)."""
    guidance, ctx = flight.guidance, flight.ctx
    x = guidance.initial_state()
    budget = CALL_BUDGET + 2 * math.ceil(flight.t_final / ctx.dt / _LADDER[-1])
    if guidance.watches and flight.sensor.rate is not None:
        budget += 2 * math.ceil(flight.t_final * flight.sensor.rate)
    run, events, trouble = _Run(len(x), budget), [], []
    guidance.use_sensor(flight.sensor)
    detection = _detection(guidance, flight.scenario, flight.sensor)
    try:
        _fly(run, guidance, detection, ctx, x, flight.t_final, events)
    except RuntimeError as err:
        stop.check()  # an interrupt that made the integrator fail is an interrupt
        t = run.now
        text = str(err).splitlines()[-1][:160] + _solver_text(said)
        trouble.append(("Integrator_Failed", f"integrator failed at t={t:g}: {text}"))
    except _Stalled as err:
        t = run.now
        trouble.append(
            (
                "Guidance_Stalled",
                f"{err.args[0]} integrator calls (the budget) without "
                f"reaching t_final={flight.t_final:g} s; stopped after t={t:g} s",
            )
        )
    if not run.t:  # failed before its first sample: the flight is its start
        run.add(run.now, x, int(guidance.region))
    traj = _trajectory(run, flight, maneuver, tuple(events))
    return traj.judged(guidance, bool(trouble), flight.t_final, trouble)


@dataclass(frozen=True)
class _Flight:
    """What a replay flies, checked: the resolved scenario, its law and sensor, the end."""

    scenario: Scenario
    guidance: Guidance
    sensor: SensorModel
    settings: ReplaySettings
    t_final: float
    rate: float | None
    form: str
    transition: str
    ctx: _Context


def _prepare(
    scenario,
    maneuver,
    t_final,
    form,
    guidance_rate,
    elevation_band,
    settle_tol,
    guidance,
    transition,
    sensor,
    settings,
    knobs,
    integrator_options,
    memo=None,
) -> _Flight:
    """Every input checked, before any work; the law built unless given.

    ``memo``, a dict the caller keeps over the cases of one batch flown with the same
    arguments but the scenario, the law and the settings: the checks that read none of the
    three are made once per settings object given, the options' key computed once per settings
    object and stiffness (the same objects, the same answers), every other check per case.
    """
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    common = None if memo is None else memo.get(id(settings))
    if common is None or common[0] is not settings:
        checked = _common(
            maneuver,
            t_final,
            form,
            guidance_rate,
            elevation_band,
            settle_tol,
            transition,
            settings,
            knobs,
            integrator_options,
        )
        common = (settings, *checked)
        if memo is not None:
            memo[id(settings)] = common
    settings, t_final, rate, elevation_band, settle_tol = common[1:]
    if form == "thesis" and guidance is None and scenario.obstacle is None:
        raise InvalidParameterError(
            "form",
            form,
            "the thesis form (Eqs. 5.1-5.5) flies one obstacle; a field of "
            f"{scenario.obstacle_count} is flown in the geometric form",
        )
    if form == "thesis" and guidance is None and is_moving(scenario.obstacle):
        raise InvalidParameterError(
            "form",
            form,
            "the thesis form (Eqs. 5.1-5.5) is for a static obstacle; fly a "
            'moving one in the "geometric" form',
        )
    if sensor is None:
        sensor = PerfectSensor()
    elif not implements(sensor, SensorModel):
        raise InvalidParameterError("sensor", sensor, "must implement the SensorModel protocol")
    elif form == "thesis" and guidance is None and not sensor.ideal:
        raise InvalidParameterError(
            "sensor", sensor, "the thesis form (Eqs. 5.1-5.5) flies the perfect sensor only"
        )
    if t_final is not None:
        settings.check_samples(t_final, rate, default=False, sensor=sensor)
    scenario = resolve_radius(scenario)
    if guidance is None:
        guidance = _guidance(scenario, maneuver, form, elevation_band, settle_tol, transition)
    elif not implements(guidance, Guidance):
        raise InvalidParameterError("guidance", guidance, "must implement the Guidance protocol")
    if t_final is None:
        t_final = max(default_t_final(scenario), float(guidance.horizon()))
        settings.check_samples(t_final, rate, default=True, sensor=sensor)
    if guidance.watches and rate is not None:
        raise InvalidParameterError(
            "guidance_rate",
            rate,
            "a law that watches the sensor (several obstacles) is "
            "continuous; give the sensor a rate instead (Sensor(rate=...))",
        )
    every, dt = 0, settings.dt
    if rate is not None:
        every = max(1, round(1.0 / (rate * dt)))
        dt = 1.0 / (rate * every)
    stiff = bool(guidance.dynamics.stiff)
    options = settings.options(stiff)
    key = None if memo is None else memo.get((id(settings), stiff))
    if key is None or key[0] is not settings:
        key = (settings, settings.options_key(stiff))
        if memo is not None:
            memo[(id(settings), stiff)] = key
    ctx = _Context(
        guidance,
        settings.method,
        key[1],
        dt,
        every,
        settings.event_tol,
        options,
    )
    return _Flight(
        scenario, guidance, sensor, settings, t_final, rate, form, guidance.transition, ctx
    )


def _common(
    maneuver,
    t_final,
    form,
    guidance_rate,
    elevation_band,
    settle_tol,
    transition,
    settings,
    knobs,
    integrator_options,
) -> tuple:
    """The checks of :func:`_prepare` that read neither the scenario nor the law, in its
    order: ``(settings, t_final, rate, elevation_band, settle_tol)`` checked."""
    check_choice("maneuver", maneuver, MANEUVERS)
    check_choice("form", form, FORMS)
    check_choice("transition", transition, TRANSITIONS)
    if form == "thesis" and maneuver != "curvature":
        raise InvalidParameterError(
            "maneuver", maneuver, 'the thesis form (Ch. 5) flies the "curvature" maneuver only'
        )
    if settings is None:
        settings = ReplaySettings(**knobs, **integrator_options)
    elif not isinstance(settings, ReplaySettings):
        raise InvalidParameterError("settings", settings, "must be a ReplaySettings")
    elif given := [k for k, v in knobs.items() if v != _KNOBS[k]] + sorted(integrator_options):
        raise InvalidParameterError(
            "settings", settings, f"holds the knobs given beside it too: {given}"
        )
    dt = settings.dt
    t_final = real_number("t_final", t_final, positive=True, allow_none=True)
    rate = real_number("guidance_rate", guidance_rate, positive=True, allow_none=True)
    if rate is not None and 1.0 / (rate * dt) > MAX_SAMPLES:
        raise InvalidParameterError(
            "guidance_rate",
            guidance_rate,
            f"has a period 1 / guidance_rate of "
            f"{1.0 / rate:.4g} s, more than MAX_SAMPLES={MAX_SAMPLES:,} output steps of "
            f"dt={dt:g} s",
        )
    elevation_band = real_number("elevation_band", elevation_band)
    settle_tol = real_number("settle_tol", settle_tol, positive=True)
    return settings, t_final, rate, elevation_band, settle_tol


def _fly(run: _Run, guidance, detection: _Detection, ctx: _Context, x, t_final, events) -> None:
    """Fly region after region from ``(0, x)`` to ``t_final``: the samples into ``run`` (and
    ``run.now``, the start of the region flown, for a failure's message), the events into
    ``events``."""
    t, include = 0.0, True
    seen = detection.start(x)
    if seen:  # detected at the start
        run.add(t, x, 0)
        event, x = guidance.sense(t, x, seen)
        events.append(event)
    while True:
        law = guidance.law()
        t_stop = _next_revision(guidance, t, t_final, ctx)
        end = detection.fly(run, law, t, x, t_stop, ctx, include)
        if end is None and t_stop < t_final:  # the law looks at its obstacles again
            t, x, include = _look_again(run, guidance, t_stop, events)
            run.now = t
            continue
        if end is None:
            return
        t, x_end, seen = end
        run.now = t
        if seen is not None and not len(seen):  # nothing new seen (a pop-up, rounding)
            x, include = x_end, False
            continue
        event, x = guidance.switch(t, x_end) if seen is None else guidance.sense(t, x_end, seen)
        events.append(event)
        changed = event.region_to != event.region_from or event.heading_jump != 0.0
        fresh = seen is not None and detection.fresh
        include = fresh or changed or guidance.law().turn_rate != law.turn_rate


def _trajectory(run: _Run, flight: _Flight, maneuver: str, events: tuple[Event, ...]):
    """The flown samples as a :class:`~ccm_opt.sim.trajectory.Trajectory` (not yet judged)."""
    guidance, scenario = flight.guidance, flight.scenario
    tt = np.concatenate(run.t)
    xx = np.concatenate(run.x, axis=1).T
    region = np.concatenate(run.region)
    clocked = np.column_stack([xx, tt]) if _clock(guidance) else xx
    velocity, turn = guidance.flown(clocked, region)
    acc = guidance.dynamics.acceleration(xx.T)
    if acc is not None:  # a vehicle that does not fly the command exactly
        # the turn-rate vector its actual lateral acceleration gives: a = omega x v
        acc = np.asarray(acc, dtype=float).T
        speed2 = np.einsum("ij,ij->i", velocity, velocity)
        turn = turn_rate_vector(velocity, acc, speed2)
    # the commanded lateral acceleration: |omega| V at the commanded speed (Eqs. 3.6, 4.7)
    # max |omega| as sqrt(max |omega|^2): the same number (sqrt is monotonic), one sqrt
    peak = math.sqrt(float(np.add.reduce(turn * turn, axis=1).max())) * scenario.speed
    return Trajectory(
        scenario=scenario,
        maneuver=maneuver,
        t=tt,
        position=np.ascontiguousarray(xx[:, 0:3]),
        velocity=np.ascontiguousarray(velocity),
        region=region,
        turn_rate=turn,
        events=events,
        plan=guidance.plan,
        clearance_radius=scenario.r_sphere,
        radius_source=scenario.radius_source,
        a_lat_peak=peak,
        exceeds_a_max=bool(peak > scenario.vehicle.a_max * (1 + 1e-9)),
        status="ok",
        method=flight.settings.method,
        integrator_options=dict(flight.ctx.plain),
        guidance_rate=flight.rate,
        form=flight.form,
        integrator_calls=run.calls,
        transition=flight.transition,
        sensor=flight.sensor,
        maneuvers=tuple(guidance.maneuvers),
        encounters=guidance.encounters(),
    )


def _guidance(scenario, maneuver, form, elevation_band, settle_tol, transition) -> Guidance:
    """The law that ``form`` names: the thesis's 3D equations, or the geometric form."""
    if scenario.obstacle is None:  # several obstacles
        return ClutterGuidance(scenario, maneuver, transition=transition)
    if form == "thesis":
        return ThesisGuidance(scenario, elevation_band, settle_tol, transition)
    if is_moving(scenario.obstacle):
        return IntruderGuidance(scenario, maneuver, transition=transition)
    return ReactiveGuidance(scenario, maneuver, transition=transition)
