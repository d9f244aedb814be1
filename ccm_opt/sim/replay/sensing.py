"""Sensing: how the replay learns of a detection, one strategy behind one method.

The replay flies region after region; where a detection can end a region, it asks its
detection strategy to fly it (:meth:`_Detection.fly`), which returns the region's end and
what was seen there:

- :class:`_OwnSignal`, the perfect sensor of one obstacle: the law's own detection signal
  (within ``dd``) ends cruise as any other switching signal ends its region;
- :class:`_PopUp`, the perfect sensor and a pop-up obstacle: the cruise is flown blind up to
  the pop-up, the sensor's test is asked there once, then the law's signal as above;
- :class:`_Rated`, a sensor with its own model (a range, a field of view, a rate, noise):
  asked in cruise at its updates, or at every output sample and placed by bisection;
- :class:`_Watched`, a law that watches several obstacles (``guidance.watches``): the sensor
  is asked about every watched obstacle in every region (:class:`_Watcher`).
"""

from __future__ import annotations

import math

import numpy as np

from ..obstacles import is_moving
from ..sensors import PerfectSensor
from .events import _fly_region
from .segment import _LADDER, _clock, _Context, _segment, _shift, _signal_q

__all__: list[str] = []


def _sensor_grid(sensor, dt: float) -> tuple[int, float]:
    """The sensed cruise's output grid: ``(every, h)``, the sensor asked at every
    ``every``-th sample of step ``h`` (``every = 0``: a continuous sensor, asked at every
    sample of step ``dt``).

    With a rate the output step divides the update period: ``every = max(1, round(1 /
    (rate dt)))`` and ``h = 1 / (rate every)``, so that update ``k / rate`` is sample
    ``k every``, from ``t = 0``.
    """
    if sensor.rate is None:
        return 0, dt
    every = max(1, round(1.0 / (sensor.rate * dt)))
    return every, 1.0 / (sensor.rate * every)


def _cruise_sees(guidance, scenario, sensor, draws, times, states) -> np.ndarray:
    """The sensor's answer about the one obstacle at absolute states ``states`` (rows of the
    integrated state, one column per instant of ``times``), asked in time order.

    A noisy sensor draws its numbers here, row after row; an obstacle is not seen before
    its ``pop_up_time`` (the answer is masked, the numbers are drawn all the same, so the
    draws after the pop-up are those of the same replay without it).
    """
    nv = guidance.dynamics.state_size
    obstacle = scenario.obstacle
    pos = np.asarray(states[0:3]).T
    vel = guidance.dynamics.velocity(states[:nv]).T
    centers, u = obstacle.position(times), obstacle.velocity(times)
    rel = np.reshape(centers, (-1, 3)) - pos
    w = vel - np.reshape(u, (-1, 3))
    seen = np.asarray(sensor.detects(draws, rel, w, vel, scenario.detection_distance), dtype=bool)
    return seen & (np.asarray(times) >= (obstacle.pop_up_time or 0.0))


def _bisect_tol(ctx: _Context, t: float) -> float:
    """How close the bisection of a continuous sensor's detection comes [s]: ``1e-3
    event_tol``, or the rounding of the time ``t`` there."""
    return max(1e-3 * ctx.event_tol, 4 * np.spacing(max(1.0, t)))


def _sense_cruise(run, t0, x0, t_end, ctx: _Context, scenario, sensor, draws, include_start=True):
    """Cruise until the sensor detects the obstacle; return ``(t, x)`` of the detection, or None.

    With a rate the sensor is asked at its updates ``k / rate`` only (the output step divides
    the update period here), once each, in time order: a detection at an update is exact. A
    continuous sensor is asked at every output sample, and the detection is placed between the
    last sample that does not see the obstacle and the first that does by bisection on fresh
    integrator calls, to ``1e-3 event_tol`` (or rounding). A pop-up obstacle is not seen
    before its ``pop_up_time``: the sensor is still asked (a noisy one draws its numbers, so
    the draws after the pop-up are those of the same replay without it), its answer is masked.
    """
    guidance = ctx.guidance
    base = np.array(x0[0:3], dtype=float)
    qs = _signal_q(guidance, base)
    omega = np.asarray(guidance.command_parameters(), dtype=float)
    state = np.array(x0, dtype=float)
    state[0:3] = 0.0
    if _clock(guidance):
        state = np.append(state, t0)
    nx = len(state)
    every, h = _sensor_grid(sensor, ctx.dt)
    j = round(t0 / h)  # the cruise starts at t = 0: output sample j is at j h
    eps = 1e-12 * max(1.0, abs(t_end))

    def sees(times, states):
        """The sensor's answer at samples ``states`` (nx, N), positions relative to base."""
        return _cruise_sees(guidance, scenario, sensor, draws, times, _shift(states, base))

    if include_start and (every == 0 or j % every == 0):
        if sees(np.atleast_1d(t0), state[:, None])[0]:
            run.add(t0, _shift(state, base), 0)
            return t0, _shift(state, base)[: run.nx]
    first = include_start
    while True:
        t_j = j * h
        remaining = t_end - t_j
        if remaining <= eps:
            if first:
                run.add(t_j, _shift(state, base), 0)
            return None
        need = max(1, math.ceil(remaining / h - 1e-9))
        n = next((k for k in _LADDER if k >= min(need, 256)), _LADDER[-1])
        out = run.integrate(_segment(ctx, n, None), state, omega, h, qs)
        times = h * np.arange(j, j + n + 1)
        last = int(np.searchsorted(times, t_end - eps, side="right")) - 1
        cols = np.arange(1, last + 1)
        if every:
            cols = cols[(j + cols) % every == 0]
        hit = None
        if len(cols):
            seen = sees(times[cols], out[:nx, cols])
            if np.any(seen):
                hit = int(cols[np.argmax(seen)])
        lo = 0 if first else 1
        if hit is not None:
            run.add(times[lo:hit], _shift(out[:nx, lo:hit], base), 0)
            t_hit, x_hit = times[hit], out[:nx, hit]
            if not every:
                t_hit, x_hit = _bisect(run, ctx, out[:nx, hit - 1], x_hit, times[hit - 1], h, sees)
            x_hit = _shift(x_hit, base)
            run.add(t_hit, x_hit, 0)
            return t_hit, x_hit[: run.nx]
        run.add(times[lo : last + 1], _shift(out[:nx, lo : last + 1], base), 0)
        if last < n or times[n] >= t_end - eps:
            if times[last] < t_end - eps:  # the partial step up to t_end: no update on it
                tail = run.integrate(
                    _segment(ctx, 1, None), out[:nx, last], omega, t_end - times[last], qs
                )
                run.add(t_end, _shift(tail[:nx, 1], base), 0)
            return None
        state, j, first = out[:nx, n].copy(), j + n, False


class _Watcher:
    """The sensor, asked about the obstacles a law that ``watches`` still waits for.

    A law with ``watches = True`` (:class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance`)
    leaves every detection to the sensor, in every region: the perfect sensor (within
    ``dd``, closing) or a :class:`~ccm_opt.sim.sensors.Sensor`, each obstacle seen from its
    ``pop_up_time`` on. :meth:`scan` looks for the first detection on an output grid.

    A continuous sensor is asked at the grid's samples and the detection placed between the
    last that does not see and the first that does: by regula falsi on the distance to the
    detection sphere for the perfect sensor (a smooth crossing), by bisection otherwise, to
    ``1e-3 event_tol``. A sensor with a rate is asked at its updates ``k / rate`` only, each
    once and in time order, about every obstacle of the field in index order (so that its
    random draws do not depend on what was detected): the state at an update is integrated
    from the grid sample before it, and the updates of a grid are asked together, the
    generator rewound to just after the first that detects.
    """

    def __init__(self, guidance, scenario, sensor, draws) -> None:
        self.guidance, self.sensor, self.draws = guidance, sensor, draws
        self.obstacles = scenario.obstacles
        self.dd = scenario.detection_distance
        self.rate = sensor.rate
        self.pop_up = np.array([ob.pop_up_time or 0.0 for ob in self.obstacles])
        self.next = 0  # the next update to ask (a rated sensor)
        # obstacles at rest need no motion model per sample
        self.moving = [k for k, ob in enumerate(self.obstacles) if is_moving(ob)]
        self.centers = np.array([ob.center for ob in self.obstacles], dtype=float)

    def _seen(self, times, states, generator) -> np.ndarray:
        """(N, M): which states (absolute, columns) see which obstacles (every obstacle asked,
        update-major), masked by what is watched and popped up."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        pos, vel = states[0:3].T, states[3:6].T
        m = len(self.obstacles)
        centers = np.broadcast_to(self.centers, (len(times), m, 3)).copy()
        u = np.zeros((len(times), m, 3))
        for k in self.moving:
            centers[:, k] = self.obstacles[k].position(times)
            u[:, k] = self.obstacles[k].velocity(times)
        rel = centers - pos[:, None]
        w = vel[:, None] - u
        v = np.repeat(vel, m, axis=0)
        hit = self.sensor.detects(generator, rel.reshape(-1, 3), w.reshape(-1, 3), v, self.dd)
        hit = np.asarray(hit, dtype=bool).reshape(len(times), m)
        watched = np.zeros(m, dtype=bool)
        watched[self.guidance.watched()] = True
        return hit & watched & (times[:, None] >= self.pop_up)

    def now(self, time, state) -> list[int]:
        """The watched obstacles seen at ``(time, state)`` (a rated sensor's update there)."""
        if self.rate is not None:
            k = round(time * self.rate)
            if abs(k / self.rate - time) > 1e-12 * max(1.0, time) or k < self.next:
                return []
            self.next = k + 1
        seen = self._seen([time], np.asarray(state, dtype=float)[:, None], self.draws)
        return [int(k) for k in np.flatnonzero(seen[0])]

    def scan(self, run, out, times, stop, t_cap, base, ctx: _Context):
        """The first detection on columns ``1..stop`` of an output grid (states relative to
        ``base``), before ``t_cap``: ``(column, time, relative state, seen)`` or None.

        ``column`` is the first grid column after the detection."""
        nx = ctx.guidance.dynamics.state_size + _clock(ctx.guidance)
        t_hi = times[stop] if t_cap is None else min(t_cap, times[stop])
        if self.rate is None:
            cols = np.arange(1, stop + 1)
            cols = cols[times[cols] <= t_hi]
            if not len(cols):
                return None
            seen = self._seen(times[cols], _shift(out[:nx, cols], base), self.draws).any(axis=1)
            if not np.any(seen):
                return None
            k = int(cols[np.argmax(seen)])
            t_s, x_s = self._place(
                run, ctx, out[:nx, k - 1], out[:nx, k], times[k - 1], times[k] - times[k - 1], base
            )
            return (
                k,
                t_s,
                x_s,
                [
                    int(j)
                    for j in np.flatnonzero(
                        self._seen([t_s], _shift(x_s[:, None], base), self.draws)[0]
                    )
                ],
            )
        eps = 1e-12 * max(1.0, abs(t_hi))
        last = math.floor(t_hi * self.rate + 1e-9)
        if last / self.rate > t_hi + eps:
            last -= 1
        ks = np.arange(max(self.next, math.ceil(times[0] * self.rate - 1e-9)), last + 1)
        if not len(ks):
            return None
        t_up = ks / self.rate
        omega = np.asarray(ctx.guidance.command_parameters(), dtype=float)
        qs = _signal_q(ctx.guidance, base)
        one = _segment(ctx, 1, None)
        cols, states = [], []
        for t_k in t_up:
            j = int(np.searchsorted(times, t_k + eps, side="right")) - 1
            if abs(times[j] - t_k) <= eps:
                cols.append(j + 1)
                states.append(out[:nx, j])
            else:
                cols.append(j + 1)
                states.append(run.integrate(one, out[:nx, j], omega, t_k - times[j], qs)[:nx, 1])
        states = np.array(states).T
        saved = self.draws.bit_generator.state
        seen = self._seen(t_up, _shift(states, base), self.draws)
        hits = np.flatnonzero(seen.any(axis=1))
        if not len(hits):
            self.next = int(ks[-1]) + 1
            return None
        u = int(hits[0])
        self.draws.bit_generator.state = saved  # draw again up to the detecting update only
        self._seen(t_up[: u + 1], _shift(states[:, : u + 1], base), self.draws)
        self.next = int(ks[u]) + 1
        return cols[u], float(t_up[u]), states[:, u], [int(j) for j in np.flatnonzero(seen[u])]

    def _place(self, run, ctx, x_lo, x_hi, t_lo, span, base):
        """The first time in ``(t_lo, t_lo + span]`` a continuous sensor sees (see above).

        ``x_lo`` and ``x_hi`` are the grid's states at the two ends (relative to ``base``):
        ``x_hi`` is the sample that sees. The search starts from that sample itself, never
        from the state integrated again to the same instant, which can differ from it in the
        last bits and so fail to see an obstacle that the grid saw exactly at ``dd``."""
        omega = np.asarray(ctx.guidance.command_parameters(), dtype=float)
        qs = _signal_q(ctx.guidance, np.zeros(3))
        one = _segment(ctx, 1, None)

        def state(tau):
            return run.integrate(one, x_lo, omega, tau, qs)[: len(x_lo), 1]

        def sees(tt, xs):
            return self._seen(tt, _shift(xs, base), self.draws).any(axis=1)

        if not self.sensor.ideal:
            return _bisect(run, ctx, x_lo, x_hi, t_lo, span, sees)
        x_seen = x_hi
        new = np.flatnonzero(self._seen([t_lo + span], _shift(x_hi[:, None], base), self.draws)[0])

        def gap(tau, x):  # distance to the first seen obstacle's detection sphere
            ob = self.obstacles[int(new[0])]
            return float(np.linalg.norm(ob.position(t_lo + tau) - (x[0:3] + base))) - self.dd

        f_lo, f_hi = gap(0.0, x_lo), gap(span, x_hi)
        if not f_lo > 0.0 >= f_hi:  # not a crossing of the sphere (a pop-up, or closing)
            return _bisect(run, ctx, x_lo, x_hi, t_lo, span, sees)
        lo, hi, side = 0.0, span, 0
        tol = _bisect_tol(ctx, t_lo + span)
        for _ in range(60):  # Illinois regula falsi: the stale end's value halved
            mid = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
            if not lo < mid < hi:
                mid = 0.5 * (lo + hi)
            x_mid = state(mid)
            f_mid = gap(mid, x_mid)
            if f_mid > 0.0:
                lo, f_lo = mid, f_mid
                if side == +1:
                    f_hi *= 0.5
                side = +1
            else:
                hi, f_hi, x_hi = mid, f_mid, x_mid
                if side == -1:
                    f_lo *= 0.5
                side = -1
            if hi - lo <= tol or f_mid == 0.0:
                break
        if not sees(np.atleast_1d(t_lo + hi), x_hi[:, None])[0]:  # closing, to rounding
            return _bisect(run, ctx, x_lo, x_seen, t_lo, span, sees)
        return t_lo + hi, x_hi


def _perfect_sees(guidance, scenario, t, x) -> bool:
    """The perfect sensor's answer at ``(t, x)``: within dd of the obstacle there, closing."""
    obstacle = scenario.obstacle
    vel = guidance.dynamics.velocity(np.asarray(x, dtype=float))
    rel = obstacle.position(t) - np.asarray(x[0:3], dtype=float)
    w = vel - obstacle.velocity(t)
    dd = scenario.detection_distance
    return bool(PerfectSensor().detects(None, rel[None], w[None], vel[None], dd)[0])


def _bisect(run, ctx: _Context, x_lo, x_hi, t_lo, span, sees):
    """The first time after ``t_lo`` (unseen, state ``x_lo``) and within ``span`` (seen,
    state ``x_hi``) the sensor sees: the state returned is one that saw."""
    omega = np.asarray(ctx.guidance.command_parameters(), dtype=float)
    qs = _signal_q(ctx.guidance, np.zeros(3))
    one = _segment(ctx, 1, None)
    lo, hi = 0.0, span
    tol = _bisect_tol(ctx, t_lo + span)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:
            break
        x_mid = run.integrate(one, x_lo, omega, mid, qs)[: len(x_lo), 1]
        if sees(np.atleast_1d(t_lo + mid), x_mid[:, None])[0]:
            hi, x_hi = mid, x_mid
        else:
            lo = mid
    return t_lo + hi, x_hi


# --------------------------------------------------------------------------- strategies
class _Detection:
    """How detections reach the replay: :meth:`start` asks at ``t = 0``, :meth:`fly` flies
    one region from ``(t, x)`` up to ``t_stop`` and returns its end ``(t, x, seen)`` or None.

    ``seen`` is None when the law's own signal ended the region (the replay calls the law's
    ``switch``), else the obstacles detected there (``sense``; an empty list: a state placed
    where nothing new is seen, flown on). ``fresh`` is True when the state after a detection
    starts new samples whatever the event (the pop-up's first look).
    """

    fresh = False

    def __init__(self, guidance, scenario, sensor, draws) -> None:
        self.guidance, self.scenario, self.sensor, self.draws = guidance, scenario, sensor, draws

    def start(self, x) -> list[int] | None:
        """The obstacles seen at ``t = 0`` from state ``x`` (None or empty: none)."""
        return None

    def fly(self, run, law, t, x, t_stop, ctx: _Context, include: bool):
        """Fly the region of ``law`` from ``(t, x)``; its end ``(t, x, seen)`` or None."""
        return _fly_region(run, law, t, x, t_stop, ctx, include)


class _OwnSignal(_Detection):
    """The perfect sensor of one obstacle: the law's own detection test (within ``dd``) at
    the start, then its detection signal ends cruise like any other region."""

    def start(self, x) -> list[int] | None:
        return [0] if self.guidance.detects(x) else None


class _PopUp(_Detection):
    """The perfect sensor and a pop-up obstacle: the cruise is flown blind up to the pop-up
    (the sensed cruise, whose answers are masked before ``pop_up_time``), the sensor's own
    test is asked there once at the obstacle's position then (the law's ``detects`` is asked
    at ``t = 0`` only), then the law's distance-to-dd event as usual. A detection is thus
    exactly at ``pop_up_time`` or exactly where the obstacle first comes within ``dd`` after
    it, and a replay whose vehicle is outside ``dd`` at the pop-up is today's from there on."""

    fresh = True

    def __init__(self, guidance, scenario, sensor, draws) -> None:
        super().__init__(guidance, scenario, sensor, draws)
        self.blind = True

    def fly(self, run, law, t, x, t_stop, ctx: _Context, include: bool):
        if not self.blind:
            return super().fly(run, law, t, x, t_stop, ctx, include)
        self.blind = False
        t = min(self.scenario.obstacle.pop_up_time, t_stop)
        _sense_cruise(run, 0.0, x, t, ctx, self.scenario, self.sensor, self.draws, include)
        x = run.x[-1][:, -1].copy()
        seen = t < t_stop and _perfect_sees(self.guidance, self.scenario, t, x)
        return t, x, [0] if seen else []


class _Rated(_Detection):
    """A sensor of its own (range, field of view, rate, noise) and one obstacle: asked in
    cruise (:func:`_sense_cruise`); after detection the law's signals end the regions."""

    def fly(self, run, law, t, x, t_stop, ctx: _Context, include: bool):
        if self.guidance.plan is not None or law.region != 0:
            return super().fly(run, law, t, x, t_stop, ctx, include)
        end = _sense_cruise(
            run, t, x, t_stop, ctx, self.scenario, self.sensor, self.draws, include
        )
        return None if end is None else (end[0], end[1], [0])


class _Watched(_Detection):
    """A law that watches several obstacles (``guidance.watches``): the sensor is asked about
    the watched ones in every region (:class:`_Watcher`), and a detection ends the region."""

    def __init__(self, guidance, scenario, sensor, draws) -> None:
        super().__init__(guidance, scenario, sensor, draws)
        self.watcher = _Watcher(guidance, scenario, sensor, draws)

    def start(self, x) -> list[int] | None:
        return self.watcher.now(0.0, x)  # a rated sensor's first update is at t = 0

    def fly(self, run, law, t, x, t_stop, ctx: _Context, include: bool):
        return _fly_region(run, law, t, x, t_stop, ctx, include, watch=self.watcher)


def _detection(guidance, scenario, sensor) -> _Detection:
    """The strategy for this law, scenario and sensor (module notes)."""
    if guidance.watches:
        return _Watched(guidance, scenario, sensor, sensor.generator())
    if not sensor.ideal:
        return _Rated(guidance, scenario, sensor, sensor.generator())
    if scenario.obstacle.pop_up_time:
        return _PopUp(guidance, scenario, sensor, sensor.generator())
    return _OwnSignal(guidance, scenario, sensor, None)  # no generator to build
