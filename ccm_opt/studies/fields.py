"""Random obstacle fields: a corridor of clutter drawn from a seed, flown and measured.

Sec. 7.1 of the thesis asks how the collision cone method fares in a cluttered world. A
*field* is a :class:`~ccm_opt.sim.scenario.Scenario` with several obstacles scattered over a
corridor ahead of the vehicle at a given density (obstacles per km^2), static, moving or
both, some of them popping up late (:func:`random_field`). :func:`fly_field` flies one
(:func:`ccm_opt.simulate`, :class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance`) and
reduces the flight to one row of outcomes; :func:`field_study` flies every combination of
densities, kinds, sensors and seeds in a plain loop. The checkpointed, parallel form of that
loop is the ``field`` mode of the sweeps
(:func:`~ccm_opt.studies.sweeps.run.sweep_fields`), whose per-case seed is
:func:`case_seed`.

A field is a function of its seed: the same seed (and options) gives an equal
:class:`~ccm_opt.sim.scenario.Scenario` on every machine and in every process.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .._validation import check_choice, check_instance, real_array, real_number, whole_number
from ..errors import InvalidParameterError
from ..models.geometry import G0
from ..sim.obstacles import Obstacle
from ..sim.replay import simulate
from ..sim.scenario import Scenario
from ..sim.sensors import Sensor
from ..sim.trajectory import CONTACT_TOL
from ..sim.vehicles import Vehicle

__all__ = [
    "FIELD_COLUMNS",
    "FIELD_KINDS",
    "FIELD_PLANES",
    "MAX_FIELD_OBSTACLES",
    "SENSOR_FIELD_OF_VIEW",
    "SENSOR_RATE",
    "case_seed",
    "check_field_size",
    "field_sensor",
    "field_study",
    "fly_field",
    "random_field",
]

FIELD_KINDS = ("static", "moving", "mixed")
"""What the obstacles of a field do: all at rest, all on straight courses at constant
velocity, or each moving with probability 1/2."""

FIELD_PLANES = ("horizontal", "vertical")
"""The planes a field is drawn in (the clutter law flies these two)."""

MAX_FIELD_OBSTACLES = 1000
"""Most obstacles :func:`random_field` draws: the expected count ``density * length * width /
1e6`` is checked against it before any draw, and so is the count drawn. A replay through a
field keeps every obstacle's distance at every output sample (a few thousand samples times
the obstacles, three times over for their centres), and a thousand spheres of the default
50 m radius already cover the default corridor six times over."""

SENSOR_FIELD_OF_VIEW = 120.0
"""Field of view [deg] of the sensor of a given range in :func:`field_study` and the field
sweep (:func:`field_sensor`)."""

SENSOR_RATE = 10.0
"""Update rate [Hz] of that sensor."""

FIELD_COLUMNS = (
    "status",
    "detail",
    "succeeded",
    "n_obstacles",
    "n_detected",
    "n_maneuvers",
    "n_resized",
    "energy",
    "time_lost",
    "min_clearance",
    "min_separation",
    "first_detection_range",
    "integrator_calls",
)
"""The keys of a :func:`fly_field` row, in order."""

_FAILING = ("Integrator_Failed", "Guidance_Stalled")  # a replay cut short is no success


def _seed_sequence(seed) -> np.random.SeedSequence:
    """``seed`` as a SeedSequence: an int >= 0, or a SeedSequence (used as it is)."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, bool | np.bool_) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InvalidParameterError(
            "seed", seed, "must be a non-negative integer or a numpy.random.SeedSequence"
        )
    return np.random.SeedSequence(int(seed))


def _stream(root: np.random.SeedSequence, j: int) -> np.random.Generator:
    """The generator of child ``j`` of ``root``, as ``root.spawn`` would make it, without
    changing ``root`` (a SeedSequence counts its spawned children)."""
    child = np.random.SeedSequence(
        root.entropy, spawn_key=(*root.spawn_key, j), pool_size=root.pool_size
    )
    return np.random.default_rng(child)


def _seed_label(seed) -> str:
    if not isinstance(seed, np.random.SeedSequence):
        return str(int(seed))
    entropy = seed.entropy
    parts = [str(x) for x in (entropy if isinstance(entropy, list | tuple) else [entropy])]
    label = "-".join(parts)
    if seed.spawn_key:
        label += "+" + "+".join(str(k) for k in seed.spawn_key)
    return label


def _speeds(value, speed: float) -> tuple[float, float]:
    pair = real_array("intruder_speed", value, "a pair of numbers (lo, hi) [m/s]")
    if pair.shape != (2,) or not np.all(np.isfinite(pair)):
        raise InvalidParameterError(
            "intruder_speed", value, "must be a pair of finite numbers (lo, hi) [m/s]"
        )
    lo, hi = float(pair[0]), float(pair[1])
    if not 0.0 <= lo <= hi < speed:
        raise InvalidParameterError(
            "intruder_speed", value, f"must satisfy 0 <= lo <= hi < speed={speed:g} m/s"
        )
    return lo, hi


def random_field(
    density,
    *,
    kind: str = "static",
    length: float = 2000.0,
    width: float = 600.0,
    speed: float = 30.0,
    r_sphere: float = 50.0,
    detection_distance: float = 150.0,
    obstacle_radius: float = 10.0,
    a_max: float = 5 * G0,
    intruder_speed=(5.0, 15.0),
    pop_up_fraction: float = 0.0,
    seed=0,
    plane: str = "horizontal",
) -> Scenario:
    """A random field of obstacles over the corridor ahead, drawn from a seed (Sec. 7.1).

    Parameters
    ----------
    density : float
        Obstacles per km^2 of the corridor, >= 0.
    kind : {"static", "moving", "mixed"}, default "static"
        :data:`FIELD_KINDS`: every obstacle at rest, every one at a constant velocity, or
        each moving with probability 1/2.
    length, width : float, default 2000, 600
        The corridor [m]: ``length`` along the commanded line from the start, ``width``
        across it, centred on it. ``length`` must exceed ``2 detection_distance``.
    speed : float, default 30
        The vehicle's speed V [m/s]; it starts at the origin flying north (level).
    r_sphere : float, default 50
        Avoidance radius [m], above ``obstacle_radius``.
    detection_distance : float, default 150
        Detection distance dd [m], above ``r_sphere``.
    obstacle_radius : float, default 10
        Physical radius of every obstacle [m], >= 0.
    a_max : float, default 5 g
        The vehicle's acceleration limit [m/s^2], > 0 (``inf``: none).
    intruder_speed : (float, float), default (5, 15)
        The range ``(lo, hi)`` the speed of a moving obstacle is drawn from, uniformly [m/s];
        ``0 <= lo <= hi < speed``, so that the vehicle meets every one.
    pop_up_fraction : float, default 0
        The fraction of the obstacles, in [0, 1], that pop up: unseen until a
        ``pop_up_time`` drawn uniformly in ``[0, length / speed]`` [s]. ``round(f n)``
        obstacles (half up), chosen at random.
    seed : int or numpy.random.SeedSequence, default 0
        The seed; the field is a function of it (and of the options). A SeedSequence is used
        as it is, never spawned from (:func:`case_seed`).
    plane : {"horizontal", "vertical"}, default "horizontal"
        The corridor's plane: north-east (the clutter law turns right and left), or
        north-down, the vehicle still flying level north (it climbs and dives).

    Returns
    -------
    Scenario
        Start at the origin, velocity ``(speed, 0, 0)``, the obstacles in the order drawn,
        ``vehicle=Vehicle(a_max=a_max)``, named ``"field-<kind>-d<density>-s<seed>"`` (a
        SeedSequence's entropy joined by ``-``: ``s0-3`` for ``case_seed(0, 3)``). One
        obstacle is the single-obstacle form.

    Raises
    ------
    InvalidParameterError
        Before any draw: a negative or non-finite density, an unknown kind or plane,
        non-positive lengths or speed, ``length <= 2 dd``, ``r_sphere <= obstacle_radius``,
        ``dd <= r_sphere``, a bad ``intruder_speed`` or ``pop_up_fraction``, a seed that is
        neither a non-negative integer nor a SeedSequence, and a density whose expected
        count (or count drawn) exceeds :data:`MAX_FIELD_OBSTACLES`.

    Notes
    -----
    The count is ``n = max(1, N)``, ``N ~ Poisson(density * length * width / 1e6)``, drawn
    from ``numpy.random.default_rng(seed)``. The obstacles' points, their motions and the
    pop-ups come from three further streams, the children ``0, 1, 2`` of the seed's
    SeedSequence (as ``spawn`` makes them), so that:

    * the k-th obstacle of a field does not depend on ``n``: with one seed, a denser field
      holds the sparser field's obstacles and more (nested fields);
    * the kinds share their draws: the static, moving and mixed fields of one seed share the
      count, the points of the static obstacles, and the moving obstacles' courses.

    Each obstacle draws a point ``p = (x, y)`` uniformly with ``x`` in ``[2 dd, length]``
    along the commanded line and ``|y| <= width / 2`` across it (east, or down in the
    vertical plane), and a motion: a flag (moving with probability 1/2, for ``"mixed"``), a
    direction ``a`` uniform in ``[-pi, pi)`` in the plane and a speed ``U`` uniform in
    ``intruder_speed``. A static obstacle sits at ``p``. A moving one flies the constant
    velocity ``u = U (cos a t + sin a s)`` (``t`` north, ``s`` the corridor's side) and is
    *at* ``p`` at ``t_p = x / V``, when the commanded flight is abeam of ``p``: its crossing
    of the corridor is ahead of the vehicle, and an obstacle drawn near the line is on a
    collision course. Its centre at ``t = 0`` is ``p - u t_p``. A draw whose sphere would
    contain the start (``|c(0)| <= r_sphere``) is drawn again, point and motion; a static
    draw never is (``x >= 2 dd > r_sphere``), a moving one can be only when
    ``x (1 - U / V) <= r_sphere``.

    Examples
    --------
    >>> from ccm_opt.studies.fields import random_field
    >>> field = random_field(5.0, seed=3)
    >>> field.name, field.obstacle_count == len(field.obstacles)
    ('field-static-d5-s3', True)
    >>> random_field(5.0, seed=3) == field
    True
    >>> all(300.0 <= ob.center[0] <= 2000.0 for ob in field.obstacles)
    True
    """
    density = real_number("density", density, nonneg=True)
    check_choice("kind", kind, FIELD_KINDS)
    check_choice("plane", plane, FIELD_PLANES)
    length = real_number("length", length, positive=True)
    width = real_number("width", width, positive=True)
    speed = real_number("speed", speed, positive=True)
    r_sphere = real_number("r_sphere", r_sphere, positive=True)
    dd = real_number("detection_distance", detection_distance, positive=True)
    radius = real_number("obstacle_radius", obstacle_radius, nonneg=True)
    a_max = real_number("a_max", a_max, positive=True, allow_inf=True)
    lo, hi = _speeds(intruder_speed, speed)
    fraction = real_number("pop_up_fraction", pop_up_fraction, nonneg=True)
    if fraction > 1.0:
        raise InvalidParameterError("pop_up_fraction", pop_up_fraction, "must be in [0, 1]")
    if r_sphere <= radius:
        raise InvalidParameterError(
            "r_sphere", r_sphere, f"must exceed obstacle_radius={radius:g}"
        )
    if dd <= r_sphere:
        raise InvalidParameterError("detection_distance", dd, f"must exceed r_sphere={r_sphere:g}")
    if length <= 2.0 * dd:
        raise InvalidParameterError(
            "length",
            length,
            f"must exceed 2 detection_distance={2.0 * dd:g} (centres lie between 2 dd and length)",
        )
    root = _seed_sequence(seed)

    expected = check_field_size(density, length, width)
    n = max(1, int(np.random.default_rng(root).poisson(expected)))
    if n > MAX_FIELD_OBSTACLES:
        raise InvalidParameterError(
            "density",
            density,
            f"drew {n:,} obstacles, above the limit MAX_FIELD_OBSTACLES="
            f"{MAX_FIELD_OBSTACLES:,}: lower the density or the corridor",
        )
    points, motions, pops = (_stream(root, j) for j in range(3))
    tangent = np.array([1.0, 0.0, 0.0])
    side = np.array([0.0, 1.0, 0.0]) if plane == "horizontal" else np.array([0.0, 0.0, 1.0])
    obstacles = []
    for _ in range(n):
        while True:
            x = points.uniform(2.0 * dd, length)
            y = points.uniform(-0.5 * width, 0.5 * width)
            flag, angle, u = (
                motions.random(),
                motions.uniform(-math.pi, math.pi),
                motions.uniform(lo, hi),
            )
            moving = kind == "moving" or (kind == "mixed" and flag < 0.5)
            point = x * tangent + y * side
            velocity = u * (math.cos(angle) * tangent + math.sin(angle) * side)
            center = point - velocity * (x / speed) if moving else point
            if float(np.linalg.norm(center)) > r_sphere:
                break
        obstacles.append((center, velocity if moving else None))
    pop_times = [None] * n
    count = math.floor(fraction * n + 0.5)
    if count:
        chosen = pops.choice(n, size=count, replace=False)
        for k, when in zip(chosen, pops.uniform(0.0, length / speed, size=count), strict=True):
            pop_times[int(k)] = float(when)
    field = [
        Obstacle(
            [float(c) for c in center],
            radius,
            velocity=None if velocity is None else [float(v) for v in velocity],
            pop_up_time=pop_times[k],
        )
        for k, (center, velocity) in enumerate(obstacles)
    ]
    return Scenario(
        (0.0, 0.0, 0.0),
        (speed, 0.0, 0.0),
        obstacles=field,
        r_sphere=r_sphere,
        detection_distance=dd,
        plane=plane,
        vehicle=Vehicle(a_max=a_max),
        name=f"field-{kind}-d{density:g}-s{_seed_label(seed)}",
    )


def check_field_size(density, length: float = 2000.0, width: float = 600.0) -> float:
    """The expected obstacle count of a field, refused above :data:`MAX_FIELD_OBSTACLES`.

    Parameters
    ----------
    density : float
        Obstacles per km^2, finite and >= 0.
    length, width : float, default 2000, 600
        The corridor [m], > 0.

    Returns
    -------
    float
        ``density * length * width / 1e6``, the mean of the Poisson count.

    Raises
    ------
    InvalidParameterError
        Naming ``density``, when the expected count exceeds :data:`MAX_FIELD_OBSTACLES`
        (before any draw or allocation), or the parameter that is not a finite number in
        its range.

    Examples
    --------
    >>> from ccm_opt.studies.fields import check_field_size
    >>> check_field_size(5.0)
    6.0
    """
    density = real_number("density", density, nonneg=True)
    length = real_number("length", length, positive=True)
    width = real_number("width", width, positive=True)
    expected = density * length * width / 1e6
    if expected > MAX_FIELD_OBSTACLES:
        raise InvalidParameterError(
            "density",
            density,
            f"expects {expected:.4g} obstacles in the {length:g} m x "
            f"{width:g} m corridor, above the limit MAX_FIELD_OBSTACLES={MAX_FIELD_OBSTACLES:,}",
        )
    return expected


def case_seed(base_seed, case) -> np.random.SeedSequence:
    """The seed of one case of a field sweep: ``SeedSequence([base_seed, case])``.

    Parameters
    ----------
    base_seed : int
        The sweep's seed, >= 0.
    case : int
        The replicate, >= 0: in the field sweep the seed index (its ``seed`` axis), so that
        every density and every sensor range of one replicate draw from the same stream.

    Returns
    -------
    numpy.random.SeedSequence
        A function of the two integers only: the same in every call, process and executor
        (no global state, no spawning counters), so a sweep's table is the same serial, in
        parallel and resumed. Distinct pairs give independent streams.

    Raises
    ------
    InvalidParameterError
        For an argument that is not an integer >= 0.

    Notes
    -----
    With the seed index as ``case`` the cases of one replicate are paired: all sensor
    ranges fly the same field, and the fields of the densities are nested
    (:func:`random_field`), so that differences between sensors and densities are not
    blurred by different draws (common random numbers).

    Examples
    --------
    >>> from ccm_opt.studies.fields import case_seed
    >>> seed = case_seed(0, 3)
    >>> seed.entropy, seed.generate_state(2).tolist() == case_seed(0, 3).generate_state(2).tolist()
    ([0, 3], True)
    """
    base = whole_number("base_seed", base_seed, minimum=0)
    index = whole_number("case", case, minimum=0)
    return np.random.SeedSequence([base, index])


def field_sensor(
    sensor_range, field_of_view: float = SENSOR_FIELD_OF_VIEW, rate: float = SENSOR_RATE
):
    """The sensor of a field study for a range: None (the perfect sensor) or a :class:`Sensor`.

    Parameters
    ----------
    sensor_range : float or None
        The sensor's range [m]; None or 0 for the perfect sensor (detection exactly at the
        scenario's detection distance, continuously).
    field_of_view : float, default :data:`SENSOR_FIELD_OF_VIEW`
        Its field of view [deg].
    rate : float, default :data:`SENSOR_RATE`
        Its update rate [Hz].

    Returns
    -------
    Sensor or None
        ``Sensor(range=sensor_range, field_of_view=field_of_view, rate=rate)``, or None.

    Raises
    ------
    InvalidParameterError
        For a negative, non-finite or non-numeric range, or a bad field of view or rate
        (:class:`~ccm_opt.sim.sensors.Sensor`).

    Examples
    --------
    >>> from ccm_opt.studies.fields import field_sensor
    >>> field_sensor(None) is None, field_sensor(0.0) is None
    (True, True)
    >>> field_sensor(150.0).field_of_view
    120.0
    """
    if sensor_range is None:
        return None
    value = real_number("sensor_range", sensor_range, nonneg=True)
    if value == 0.0:
        return None
    return Sensor(range=value, field_of_view=field_of_view, rate=rate)


def fly_field(scenario: Scenario, sensor=None, **simulate_kw) -> dict:
    """Fly a field and reduce the flight to one row of outcomes.

    Parameters
    ----------
    scenario : Scenario
        The field (any scenario: one obstacle or several).
    sensor : SensorModel, optional
        What detects the obstacles (default the perfect sensor).
    **simulate_kw
        Passed to :func:`ccm_opt.simulate` (``dt``, ``t_final``, integrator options, ...).

    Returns
    -------
    dict
        The keys of :data:`FIELD_COLUMNS`:

        - ``status``, ``detail``: the trajectory's status code and its text;
        - ``succeeded``: no collision, no avoidance sphere crossed (any obstacle's
          ``min_distance`` below its avoidance ``radius`` by more than
          :data:`~ccm_opt.sim.trajectory.CONTACT_TOL` of it, whatever the status's
          precedence), no threat that no radius avoids (an ``"escape"`` maneuver, an
          infeasible plan, status ``Avoidance_Infeasible``), no integrator failure or stall,
          and the flight settled on the commanded line if it maneuvered;
        - ``n_obstacles``, ``n_detected``: obstacles in the field and obstacles detected;
        - ``n_maneuvers``: maneuvers other than returns to the line (for a single-obstacle
          scenario, 1 if it maneuvered); ``n_resized``: those flown on a re-sized radius;
        - ``energy`` [m^2/s^3]: ``integral of a_lat**2 dt`` (Eq. 6.8);
        - ``time_lost`` [s]: how far the vehicle ends behind the commanded flight,
          ``t_N - (p_N - p_0) . t / V`` at the last sample (``t`` the commanded direction);
          0 without a maneuver. For a flight that ends settled it is the metrics'
          ``time_lost`` (the maneuvers' duration minus the straight flight over the same
          progress); it stays defined for one that does not;
        - ``min_clearance`` [m]: the least ``obstacle_metrics()`` clearance (distance to a
          centre minus the avoidance radius in force there); ``min_separation`` [m]: the
          least distance to an obstacle's surface;
        - ``first_detection_range`` [m]: the range of the earliest detection, NaN without;
        - ``integrator_calls``: the replay's cost.

    Raises
    ------
    InvalidParameterError, TypeError
        As :func:`ccm_opt.simulate`.

    Examples
    --------
    >>> from ccm_opt import Obstacle, Scenario
    >>> from ccm_opt.studies.fields import fly_field
    >>> field = Scenario([0, 0, 0], [30, 0, 0], obstacles=[Obstacle([400, 10, 0]),
    ...                  Obstacle([900, -15, 0])], r_sphere=50.0, detection_distance=150.0)
    >>> row = fly_field(field)
    >>> row["status"], row["succeeded"], row["n_maneuvers"], round(row["min_clearance"], 6) + 0
    ('ok', True, 2, 0.0)
    """
    check_instance("scenario", scenario, Scenario, "a Scenario")
    traj = simulate(scenario, sensor=sensor, **simulate_kw)
    metrics = traj.metrics()
    table = traj.obstacle_metrics()
    avoided = [m for m in traj.maneuvers if m.kind != "return"]
    if traj.maneuvers or traj.encounters:  # the clutter law
        n_maneuvers = len(avoided)
        infeasible = any(m.kind == "escape" or not m.feasible for m in avoided)
    else:  # a single-obstacle law: its plan
        plan = traj.plan
        n_maneuvers = int(plan is not None and plan.needed)
        infeasible = bool(n_maneuvers and not plan.feasible)
    infeasible = infeasible or traj.status == "Avoidance_Infeasible"
    crossed = bool(np.any(table["min_distance"] < table["radius"] * (1.0 - CONTACT_TOL)))
    settled_or_straight = metrics.settled or n_maneuvers == 0
    succeeded = not (metrics.collision or crossed or infeasible or traj.status in _FAILING)
    detected = table[table["detected"]]
    first = (
        float(detected["detection_range"].loc[detected["detection_time"].idxmin()])
        if len(detected)
        else math.nan
    )
    return {
        "status": traj.status,
        "detail": traj.detail,
        "succeeded": bool(succeeded and settled_or_straight),
        "n_obstacles": int(scenario.obstacle_count),
        "n_detected": len(detected),
        "n_maneuvers": int(n_maneuvers),
        "n_resized": int(sum(bool(m.resized) for m in avoided)),
        "energy": float(metrics.energy),
        "time_lost": _time_behind(traj) if n_maneuvers else 0.0,
        "min_clearance": float(table["clearance"].min()),
        "min_separation": float(metrics.separation),
        "first_detection_range": first,
        "integrator_calls": int(traj.integrator_calls),
    }


def _time_behind(traj) -> float:
    """``t_N - (p_N - p_0) . t / V``: the lag behind the commanded flight at the end [s]."""
    s = traj.scenario
    tangent = np.asarray(s.velocity) / s.speed
    along = float((traj.position[-1] - np.asarray(s.start)) @ tangent)
    return float(traj.t[-1] - traj.t[0]) - along / s.speed


def field_study(
    densities, *, kinds=("static",), sensor_ranges=(None,), seeds=range(10), **field_kw
) -> pd.DataFrame:
    """Fly every combination of densities, kinds, sensor ranges and seeds; one row each.

    Parameters
    ----------
    densities : float or sequence of float
        Obstacles per km^2 (:func:`random_field`).
    kinds : sequence of str, default ("static",)
        Of :data:`FIELD_KINDS`.
    sensor_ranges : sequence of float or None, default (None,)
        None (or 0) for the perfect sensor, else a range [m] of
        ``Sensor(range, field_of_view=120, rate=10)`` (:func:`field_sensor`).
    seeds : iterable of int, default range(10)
        The seeds of :func:`random_field`; every sensor range flies the same field.
    **field_kw
        The other options of :func:`random_field` (``length``, ``a_max``, ...).

    Returns
    -------
    pandas.DataFrame
        One row per combination, in the order density, kind, sensor range, seed (the last
        fastest): ``density``, ``kind``, ``sensor_range`` (0.0 for the perfect sensor),
        ``seed``, ``name`` (the field's), then the columns of :func:`fly_field`.

    Raises
    ------
    InvalidParameterError
        For a bad density, kind, sensor range, seed or field option, before any flight.
    TypeError
        For an unknown field option.

    Examples
    --------
    >>> from ccm_opt.studies.fields import field_study
    >>> table = field_study([1.0, 3.0], seeds=[0, 1], length=800.0, width=300.0)
    >>> len(table), list(table.columns[:5])
    (4, ['density', 'kind', 'sensor_range', 'seed', 'name'])
    """
    densities = [float(d) for d in np.atleast_1d(real_array("densities", densities))]
    kinds = [kinds] if isinstance(kinds, str) else list(kinds)
    sensors = [(0.0 if r is None else float(r), field_sensor(r)) for r in sensor_ranges]
    seeds = list(seeds)
    fields = {}
    for density in densities:  # every field built before any flight: bad input first
        for kind in kinds:
            for seed in seeds:
                fields[density, kind, seed] = random_field(
                    density, kind=kind, seed=seed, **field_kw
                )
    rows = []
    for density in densities:
        for kind in kinds:
            for sensor_range, sensor in sensors:
                for seed in seeds:
                    field = fields[density, kind, seed]
                    head = {
                        "density": density,
                        "kind": kind,
                        "sensor_range": sensor_range,
                        "seed": seed,
                        "name": field.name,
                    }
                    rows.append({**head, **fly_field(field, sensor)})
    return pd.DataFrame(rows)
