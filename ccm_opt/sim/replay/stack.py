"""The stacked flight: the regions of many cases flown together, each switching on its own.

One :class:`_Stack` holds the cases of one shape (the integrated state's size, the
command's and the signals' parameters, the pair) as arrays, one row per case, each case
stepped by the stepper of its own law's parts (vehicle model, command, signals, clock):
the integrated state, the region's parameters, the current time and step, and where the
case is on its region's output grid. Each iteration
takes one Runge-Kutta step of every case still flying (:mod:`~ccm_opt.sim.replay.lockstep`),
grouped by the signal of the case's region, as long as its error control allows but not past
the end of the case's call (a pair without a continuous extension: not past its next
sample); the output samples the step passed are the extension's, their signals are tested
one after the other, and a sign change since the sample before is a switch, placed by a
cubic Hermite root and Newton steps on fresh steps from that sample, for all such cases at
once.
The laws are then asked, all the cases of one class of law together (``switch_many``), the
next regions begin together, and a case at its end leaves the stack. The sampling and the
switch rule are the single-case replay's (:func:`~ccm_opt.sim.replay.events._fly_region`),
so a law flown by either engine gives the same samples to the integrators' tolerances.

A rated sensor (:class:`~ccm_opt.sim.sensors.Sensor`) flies its cruise as the single-case
replay's :func:`~ccm_opt.sim.replay.sensing._sense_cruise` does: a region without a signal,
on the sensor's own grid (:func:`~ccm_opt.sim.replay.sensing._sensor_grid`, whose samples
``k every`` from ``t = 0`` are its updates), the sensor asked at each update the steps pass,
case by case and in time order (:func:`~ccm_opt.sim.replay.sensing._cruise_sees`, drawing
from the case's own ``sensor.generator()``), so that a case draws the same numbers alone or
in any batch. The first update that sees is the detection; a continuous sensor, asked at
every sample, is placed between the sample before and that one by bisection on fresh steps
from the sample before, to the same tolerance. The law then senses (``sense``) and the
regions after it are its own.
"""

from __future__ import annotations

import math

import numpy as np

from .events import _MIN_PROGRESS, _MIN_STEPS, _hermite_root, _next_revision
from .flight import _Flight, _trajectory
from .lockstep import _error_norm, _next_step, _stepper_for, dense_states
from .segment import _LADDER, _clock, _Run, _signal_layout, _signal_q
from .sensing import _bisect_tol, _cruise_sees, _sensor_grid

__all__: list[str] = []

COMPILE_MIN = 64  # cases of one stack from which its steppers are compiled (once per machine)
MAX_STEPS = 200_000  # Runge-Kutta steps one case may take before it is Guidance_Stalled
_H_MIN = 1e-13  # relative to max(1, t_final): a step below it is an integration failure
_NEWTON = 8  # Newton steps on a switch, as the single-case replay's refinement


def _call_size(t0, t_start, t_stop, h, pred, has_signal) -> int:
    """The output steps of the next call from ``t0``: the single-case replay's horizon,
    rounded up the same ladder (:func:`~ccm_opt.sim.replay.events._fly_region`)."""
    remaining = t_stop - t0
    horizon = remaining
    if math.isfinite(pred) and has_signal:
        elapsed = t0 - t_start
        ahead = 1.05 * pred + 2 * h - elapsed
        if elapsed > 2 * pred:
            ahead = max(ahead, 0.25 * elapsed)
        horizon = min(remaining, max(ahead, 2 * h))
    need = max(1, math.ceil(horizon / h - 1e-9))
    return next((k for k in _LADDER if k >= need), _LADDER[-1])


class _Stack:
    """The cases of one shape of state and parameters, flown in lockstep (module notes)."""

    def __init__(self, flights: list[_Flight], rtol: float, atol: float) -> None:
        g0 = flights[0].guidance
        n = len(flights)
        self.flights, self.rtol, self.atol = flights, rtol, atol
        self.guidance = [f.guidance for f in flights]
        self.nv = len(g0.initial_state())  # the vehicle's state (the samples' rows)
        self.nx = g0.dynamics.state_size + _clock(g0)
        self.clock = bool(_clock(g0))
        npar, nq = g0.command.input_sizes[1], _signal_layout(g0.signals).size
        z = np.zeros
        self.X, self.P, self.Q = z((n, self.nx)), z((n, npar)), z((n, nq))
        self.base = z((n, 3))
        self.Xp = z((n, self.nx))  # the state at the last sample
        (
            self.T,
            self.H,
            self.Tc,
            self.HG,
            self.Tstop,
            self.eps,
            self.Tstart,
            self.pred,
            self.dir,
            self.Gp,
            self.Dp,
            self.Tp,
        ) = (z(n) for _ in range(12))
        self.K, self.NN, self.nint, self.steps = (z(n, dtype=np.int64) for _ in range(4))
        self.key = np.full(n, -1)
        self.region = z(n, dtype=np.int64)
        self.active = np.ones(n, dtype=bool)
        self.keys: list[tuple] = []  # (law parts, signal, lead) of each key index
        self._index: dict[tuple, int] = {}
        self._counts: dict[tuple, int] = {}  # the cases of each law's parts
        for g in self.guidance:
            self._counts[_parts(g)] = self._counts.get(_parts(g), 0) + 1
        self.steppers: list = []
        self.laws: list = [None] * n
        self.events: list[list] = [[] for _ in range(n)]
        self.trouble: list[list] = [[] for _ in range(n)]
        self.chunks: list[tuple] = []  # samples: (case ids, times, states (k, nv), regions)
        self._probe: list[int] = []  # cases whose region began: their signal at the start
        # a rated sensor (module notes): its random draws, whether the region is its cruise,
        # which samples are its updates, and the absolute index of the call's first sample
        self.draws = [None if f.sensor.ideal else f.sensor.generator() for f in flights]
        self.sensing = np.zeros(n, dtype=bool)
        self.every, self.J0 = z(n, dtype=np.int64), z(n, dtype=np.int64)

    # ------------------------------------------------------------------ samples, regions
    def _add(self, i: int, t: float, x, region: int) -> None:
        self.chunks.append(
            (np.array([i]), np.array([t]), np.asarray(x, float)[None, : self.nv], [region])
        )

    def _key(self, i: int, signal, lead: bool) -> int:
        """The index of the stepper of case ``i``'s law parts for a region's signal and lead
        (built, and compiled for a law's parts flown by enough cases, at its first use)."""
        parts = _parts(self.guidance[i])
        k = (parts, signal, bool(lead) and signal is not None)
        index = self._index.get(k)
        if index is None:
            index = self._index[k] = len(self.keys)
            self.keys.append(k)
            stepper = _stepper_for(self.guidance[i], *k[1:])
            if self._counts[parts] >= COMPILE_MIN:  # worth a compile (some 0.1-1 s, once)
                stepper.compile()
            self.steppers.append(stepper)
            # one pair for the stack's state: its samples, the signal's column
            self.dense, self.gcol, self.width = stepper.dense, stepper.gcol, stepper.gcol + 2
            self.signaled = np.array([key[1] is not None for key in self.keys], dtype=bool)
        return index

    def start(self) -> None:
        """Every case at ``t = 0``: detected at the start (the perfect sensor's own test;
        the laws of the cases detected there decide together), then its first region."""
        xs, detected = [], []
        for i, (g, flight) in enumerate(zip(self.guidance, self.flights, strict=True)):
            g.use_sensor(flight.sensor)
            xs.append(g.initial_state())
            if flight.sensor.ideal and g.detects(xs[i]):  # a rated sensor: in its cruise
                detected.append(i)
                self._add(i, 0.0, xs[i], 0)
        decided = self._decisions(
            detected, [0.0] * len(detected), [xs[i] for i in detected], seen=[0]
        )
        for i, (event, x) in zip(detected, decided, strict=True):
            self.events[i].append(event)
            xs[i] = x
        self._begin_many(range(len(xs)), [0.0] * len(xs), xs, [True] * len(xs))

    def _decisions(self, idx, times, states, seen=None) -> list:
        """The switches (``seen`` None) or detections of the laws of cases ``idx`` at
        ``(times, states)``, each class of law deciding for all its cases at once
        (:meth:`~ccm_opt.sim.guidance.base.Guidance.switch_many`, ``sense_many``)."""
        out: list = [None] * len(idx)
        classes: dict[type, list[int]] = {}
        for j, i in enumerate(idx):
            classes.setdefault(type(self.guidance[i]), []).append(j)
        for cls, js in classes.items():
            laws = [self.guidance[idx[j]] for j in js]
            ts = [times[j] for j in js]
            xs = [states[j] for j in js]
            done = (
                cls.switch_many(laws, ts, xs)
                if seen is None
                else cls.sense_many(laws, ts, xs, seen)
            )
            for j, decision in zip(js, done, strict=True):
                out[j] = decision
        return out

    def _begin(self, i: int, t: float, x, include: bool) -> None:
        """Begin the current region of case ``i`` at ``(t, x)`` (absolute vehicle state)."""
        self._begin_many([i], [t], [x], [include])

    def _begin_many(self, idx, times, xs, includes) -> None:
        """Begin the current regions of cases ``idx`` at ``(times, xs)`` (absolute vehicle
        states); ``includes``: whether each region's start is a sample."""
        idx = np.asarray(idx, dtype=np.int64)
        t = np.asarray(times, dtype=float)
        x = np.array([np.asarray(v, dtype=float)[: self.nv] for v in xs])
        n = len(idx)
        stops, hs, preds = (np.empty(n) for _ in range(3))
        regions, dirs, keys = (np.empty(n, dtype=np.int64) for _ in range(3))
        sensing = np.zeros(n, dtype=bool)
        for j, i in enumerate(idx):
            g, ctx = self.guidance[i], self.flights[i].ctx
            law = self.laws[i] = g.law()
            stops[j] = t_stop = _next_revision(g, t[j], self.flights[i].t_final, ctx)
            # the signals first: a law may place its command's positions at their origin
            # (Guidance.command_parameters), as the single-case replay asks them
            self.Q[i] = _signal_q(g, x[j, 0:3], law.lead)
            self.P[i] = g.command_parameters()
            # a rated sensor's cruise (sensing._Rated): no signal, the sensor's own grid
            sensing[j] = self.draws[i] is not None and g.plan is None and law.region == 0
            signal = None if sensing[j] else law.signal
            keys[j] = self._key(i, signal, law.lead != 0.0)
            regions[j], dirs[j] = law.region, law.direction
            h, pred = ctx.dt, law.predicted_duration
            if sensing[j]:
                self.every[i], h = _sensor_grid(self.flights[i].sensor, ctx.dt)
                self.J0[i], pred = round(t[j] / h), math.inf
            elif 0.0 < pred < _MIN_STEPS * h:
                h = max(
                    pred / _MIN_STEPS,
                    min(ctx.dt, max(ctx.event_tol, _MIN_PROGRESS * abs(t_stop))),
                )
            hs[j], preds[j] = h, pred
        state = x.copy()
        state[:, 0:3] = 0.0
        if self.clock:
            state = np.column_stack([state, t])
        self.X[idx], self.Xp[idx], self.base[idx] = state, state, x[:, 0:3]
        self.region[idx], self.dir[idx], self.key[idx] = regions, dirs, keys
        self.sensing[idx] = sensing
        self.HG[idx] = self.H[idx] = hs
        self.T[idx] = self.Tc[idx] = self.Tstart[idx] = self.Tp[idx] = t
        self.Tstop[idx], self.pred[idx] = stops, preds
        self.eps[idx] = 1e-12 * np.maximum(1.0, np.abs(stops))
        self.K[idx] = self.nint[idx] = 0
        included = np.asarray(includes, dtype=bool)
        if included.any():
            self.chunks.append((idx[included], t[included], x[included], regions[included]))
        for j, i in enumerate(idx):
            # the sensor asked at the start of its cruise (an update there), before all else
            if sensing[j] and included[j] and self.J0[i] % max(1, self.every[i]) == 0:
                if self._sees(i, t[j : j + 1], x[j : j + 1])[0]:
                    self._switched(i, float(t[j]), x[j], seen=[0], sampled=True)
                    continue
            if stops[j] - t[j] <= self.eps[i]:
                self._ended(i, float(t[j]), x[j])
                continue
            signaled = self.laws[i].signal is not None and not sensing[j]
            self.NN[i] = _call_size(t[j], t[j], stops[j], hs[j], preds[j], signaled)
            self.active[i] = True
            if signaled:
                self._probe.append(i)

    def _ended(self, i: int, t: float, x) -> None:
        """Case ``i``'s region reached its stop without a switch: look again, or finish."""
        g, flight = self.guidance[i], self.flights[i]
        x = np.array(x[: self.nv], dtype=float)  # the vehicle's state (no clock)
        if t < flight.t_final:  # the law looks at its obstacle again
            revised = g.revise(t, x.copy())
            include = revised is not None
            if include:
                event, x = revised
                self.events[i].append(event)
            self._begin(i, t, x, include)
            return
        self.active[i] = False

    def _switched(self, i: int, t: float, x, seen=None, sampled=False) -> None:
        """Case ``i``'s signal ended its region at ``(t, x)`` (the law's switch), or its
        sensor saw the obstacles ``seen`` there (the law's sense): then the next region (its
        start sampled when the event changed the flight). ``sampled``: ``(t, x)`` is a
        sample already taken."""
        self._switched_many([i], [t], [x], seen, sampled)

    def _switched_many(self, idx, times, xs, seen=None, sampled=False) -> None:
        """:meth:`_switched` of cases ``idx`` at once: their laws decide together."""
        before = [self.laws[i] for i in idx]
        if not sampled:
            for i, t, x, law in zip(idx, times, xs, before, strict=True):
                self._add(i, t, x, law.region)
        states = [np.array(x[: self.nv], dtype=float) for x in xs]
        decided = self._decisions(idx, times, states, seen)
        after, includes = [], []
        for i, law, (event, x) in zip(idx, before, decided, strict=True):
            self.events[i].append(event)
            changed = event.region_to != event.region_from or event.heading_jump != 0.0
            after.append(x)
            includes.append(changed or self.guidance[i].law().turn_rate != law.turn_rate)
        self._begin_many(idx, times, after, includes)

    def _sees(self, i: int, times, xs) -> np.ndarray:
        """Case ``i``'s sensor asked at ``times`` (in order), absolute states ``xs`` (rows)."""
        flight = self.flights[i]
        return _cruise_sees(
            flight.guidance, flight.scenario, flight.sensor, self.draws[i], times, xs.T
        )

    def _fail(self, idx, code: str, text: str) -> None:
        for i in idx:
            self.trouble[i].append((code, text.format(t=self.T[i])))
            self.active[i] = False

    # ------------------------------------------------------------------ integration
    def _probe_starts(self) -> None:
        """The signal and its rate at the start of every region begun since the last call."""
        if not self._probe:
            return
        idx = np.array(self._probe)
        self._probe = []
        idx = idx[self.active[idx]]
        for k in np.unique(self.key[idx]):
            sel = idx[self.key[idx] == k]
            gd = self.steppers[k].probe(self.X[sel], self.P[sel], self.Q[sel])
            self.Gp[sel], self.Dp[sel] = gd[:, 0], gd[:, 1]

    def _steps(self, idx, x, h) -> np.ndarray:
        """One step of each case ``idx`` from rows ``x`` over ``h``, grouped by signal."""
        out = np.full((len(idx), self.width), np.nan)
        keys = self.key[idx]
        groups = [keys[0]] if (keys == keys[0]).all() else np.unique(keys)
        for k in groups:
            sel = keys == k
            cases = idx[sel]
            res = self.steppers[k].step(x[sel], self.P[cases], h[sel], self.Q[cases])
            out[sel, : res.shape[1]] = res
        return out

    def _sample_time(self, idx, j) -> np.ndarray:
        """The time of output sample ``j`` of each case's call (its region's stop at the end)."""
        grid = self.Tc[idx] + self.HG[idx] * j
        return np.where(grid > self.Tstop[idx] - self.eps[idx], self.Tstop[idx], grid)

    def fly(self) -> None:
        """Fly every case to its end."""
        nx = self.nx
        self._probe_starts()
        while self.active.any():
            idx = np.flatnonzero(self.active)
            t = self.T[idx]
            # a step lands on the call's end (or, without a continuous extension, on the next
            # sample); the samples inside it are the extension's
            limit = self._sample_time(idx, self.NN[idx] if self.dense else self.K[idx] + 1)
            h = np.minimum(self.H[idx], limit - t)
            out = self._steps(idx, self.X[idx], h)
            x1 = out[:, :nx]
            finite = np.isfinite(x1).all(axis=1)
            err = _error_norm(out[:, nx : 2 * nx], self.X[idx], x1, self.rtol, self.atol)
            ok = finite & (err <= 1.0)
            err = np.where(finite, err, np.inf)
            h_next = _next_step(h, err, self.steppers[0].exponent)
            short = h < self.H[idx]  # cut short to land on the call's end
            self.H[idx] = np.where(ok & short, np.maximum(self.H[idx], h_next), h_next)
            self.steps[idx] += 1
            landed = ok & (h == limit - t)
            moved = idx[ok]
            x0 = self.X[moved]
            self.X[moved] = x1[ok]
            self.T[moved] = np.where(landed[ok], limit[ok], t[ok] + h[ok])
            self.nint[moved] += 1
            tiny = ~ok & (self.H[idx] < _H_MIN * np.maximum(1.0, self.Tstop[idx]))
            if tiny.any():
                self._fail(
                    idx[tiny],
                    "Integrator_Failed",
                    "integrator failed at t={t:g}: the Runge-Kutta step fell below its least size",
                )
            over = self.steps[idx] > MAX_STEPS
            if over.any():
                self._fail(
                    idx[over & self.active[idx]],
                    "Guidance_Stalled",
                    f"{MAX_STEPS} Runge-Kutta steps (the budget) without reaching t_final; "
                    "stopped after t={t:g} s",
                )
            keep = self.active[moved]
            if keep.any():
                self._samples(moved[keep], x0[keep], t[ok][keep], out[ok][keep])
            self._probe_starts()
        self._probe_starts()

    def _samples(self, idx, x0, t0, out) -> None:
        """The output samples cases ``idx`` passed in their last step (from ``(t0, x0)``, its
        rows ``out``), their signals tested for a sign change, sample after sample."""
        nx, nv = self.nx, self.nv
        t1, x1 = self.T[idx], self.X[idx]
        # the samples j = K+1, ... at or before t1, one row each (a sample exists after the
        # last one taken while that one was not the region's stop)
        first = self.K[idx] + 1
        reach = np.floor((t1 - self.Tc[idx]) / self.HG[idx]).astype(np.int64) + 1
        upto = np.clip(np.minimum(reach, self.NN[idx]), first - 1, None)
        count = upto - first + 1
        rep = np.repeat(np.arange(len(idx)), count)
        start = np.cumsum(count) - count
        j = first[rep] + np.arange(rep.size) - start[rep]
        cases = idx[rep]
        ts = self._sample_time(cases, j)
        before = self.Tc[cases] + self.HG[cases] * (j - 1)
        exists = (ts <= t1[rep]) & ((j == first[rep]) | (before <= (self.Tstop - self.eps)[cases]))
        rep, j, cases, ts = rep[exists], j[exists], cases[exists], ts[exists]
        if not rep.size:
            return
        span = (t1 - t0)[rep]
        theta = np.where(ts == t1[rep], 1.0, (ts - t0[rep]) / span)
        xs = (
            dense_states(x0[rep], x1[rep], out[rep, 2 * nx : 5 * nx], theta)
            if self.dense
            else x1[rep]
        )
        # the signal and its rate there: the step's own at its end, probed inside it
        has = self.signaled[self.key[cases]]
        g = np.where(has, out[rep, self.gcol], np.nan)
        d = np.where(has, out[rep, self.gcol + 1], np.nan)
        inside = has & (theta < 1.0)
        if inside.any():
            for k in np.unique(self.key[cases[inside]]):
                sel = inside & (self.key[cases] == k)
                c = cases[sel]
                gd = self.steppers[k].probe(xs[sel], self.P[c], self.Q[c])
                g[sel], d[sel] = gd[:, 0], gd[:, 1]
        # a sign change since the sample before (the first one's: the last one taken)
        new = np.ones(rep.size, dtype=bool)
        new[1:] = rep[1:] != rep[:-1]
        g_before = np.empty_like(g)
        g_before[1:] = g[:-1]
        g_before[new] = self.Gp[cases[new]]
        sign = self.dir[cases]
        cross = has & (sign * g_before < 0) & (sign * g >= 0)
        crossed = np.zeros(len(idx), dtype=bool)
        at = np.full(len(idx), rep.size)  # each case's first crossing (none: past its rows)
        if cross.any():
            where = np.flatnonzero(cross)
            owners, firsts = np.unique(rep[where], return_index=True)
            at[owners], crossed[owners] = where[firsts], True
        # a rated sensor's updates among the samples (none at the region's stop), asked case
        # by case in time order; the first that sees ends the cruise, as a crossing would
        seen, when = self._detections(idx, rep, j, cases, xs)
        saw = seen < rep.size
        at = np.minimum(at, seen)
        taken = np.arange(rep.size) < at[rep]
        took = np.zeros(len(idx), dtype=bool)
        if taken.any():
            xa = xs[taken, :nv].copy()
            xa[:, 0:3] += self.base[cases[taken]]
            self.chunks.append((cases[taken], ts[taken], xa, self.region[cases[taken]]))
            # each case's last sample taken becomes the one before the next
            tk = np.flatnonzero(taken)
            last = tk[np.append(rep[tk][1:] != rep[tk][:-1], True)]
            c = cases[last]
            self.Xp[c], self.Tp[c], self.Gp[c], self.Dp[c] = xs[last], ts[last], g[last], d[last]
            self.nint[c] = 0
            self.K[c] = j[last]
            took[rep[last]] = True
        if crossed.any():
            q = at[crossed]
            c = idx[crossed]
            self.T[c] = ts[q]  # the switch lies between the sample before and this one
            self._switch(c, g[q], d[q])
        if saw.any():
            self._place(idx[saw], when[seen[saw]], xs[seen[saw]])
        done = took & ~crossed & ~saw
        end = done & (self.Tp[idx] >= self.Tstop[idx] - self.eps[idx])
        for i in idx[end]:  # the region's stop (where the step landed)
            xa = self.X[i].copy()
            xa[0:3] += self.base[i]
            self._ended(i, float(self.T[i]), xa)
        for i in idx[done & ~end & (self.K[idx] == self.NN[idx])]:
            self._next_call(i)  # the next call of the single-case replay

    def _next_call(self, i: int) -> None:
        """Case ``i`` begins its region's next call: the grid's origin moves to its end."""
        ctx = self.flights[i].ctx
        self.Tc[i] = self.Tc[i] + self.HG[i] * self.NN[i]
        self.J0[i] += self.NN[i]
        self.K[i] = 0
        if self.HG[i] < ctx.dt and self.Tc[i] - self.Tstart[i] > 2 * self.pred[i]:
            self.HG[i] = ctx.dt  # not where predicted: normal steps
        law = self.laws[i]
        self.NN[i] = _call_size(
            self.Tc[i],
            self.Tstart[i],
            self.Tstop[i],
            self.HG[i],
            self.pred[i],
            law.signal is not None,
        )

    def _detections(self, idx, rep, j, cases, xs) -> tuple[np.ndarray, np.ndarray]:
        """The row of each case's first sample (of ``rep``'s rows) at which its rated sensor
        sees the obstacle in its cruise (``rep.size`` where none does), and the time of each
        row as the single-case replay writes it, ``h k`` for sample ``k`` from ``t = 0``
        (an update ``k / rate`` is then the same number on both engines)."""
        seen = np.full(len(idx), rep.size)
        when = self.HG[cases] * (self.J0[cases] + j)
        ask = self.sensing[cases]
        if not ask.any():
            return seen, when
        every = self.every[cases]
        grid = self.Tc[cases] + self.HG[cases] * j
        ask &= (every == 0) | ((self.J0[cases] + j) % np.maximum(every, 1) == 0)
        ask &= grid <= (self.Tstop - self.eps)[cases]  # the stop is no update (one grid)
        rows = np.flatnonzero(ask)
        if not rows.size:
            return seen, when
        absolute = xs[rows, : self.nx].copy()
        absolute[:, 0:3] += self.base[cases[rows]]
        owners, starts = np.unique(rep[rows], return_index=True)
        ends = np.append(starts[1:], rows.size)
        for r, a, b in zip(owners, starts, ends, strict=True):
            hit = self._sees(int(idx[r]), when[rows[a:b]], absolute[a:b])
            if hit.any():
                seen[r] = rows[a + int(np.argmax(hit))]
        return seen, when

    def _place(self, idx, t1, x1) -> None:
        """Cases ``idx`` saw the obstacle at sample ``(t1, x1)`` (relative states): a sensor
        with a rate there, a continuous one at the first instant after the sample before
        (``Xp``, ``Tp``) that sees, by bisection on fresh steps from it (the single-case
        replay's rule, :func:`~ccm_opt.sim.replay.sensing._bisect`); then each law senses."""
        x1 = np.array(x1[:, : self.nx], dtype=float)
        t1 = np.array(t1, dtype=float)
        cont = np.flatnonzero(self.every[idx] == 0)
        if cont.size:
            c = idx[cont]
            x0, t0 = self.Xp[c], self.Tp[c]
            lo, hi = np.zeros(c.size), t1[cont] - t0
            tol = np.array(
                [
                    _bisect_tol(self.flights[i].ctx, a + b)
                    for i, a, b in zip(c, t0, hi, strict=True)
                ]
            )
            parts = np.maximum(1, self.nint[c])  # as many steps as the interval took
            x_hi = x1[cont]
            live = hi - lo > tol
            while True:
                mid = 0.5 * (lo + hi)
                live &= (lo < mid) & (mid < hi)
                if not live.any():
                    break
                m = np.flatnonzero(live)
                xm = self._integrate(c[m], x0[m], mid[m], parts[m])[0]
                absolute = xm.copy()
                absolute[:, 0:3] += self.base[c[m]]
                for n, k in enumerate(m):
                    if self._sees(int(c[k]), np.atleast_1d(t0[k] + mid[k]), absolute[n, None])[0]:
                        hi[k], x_hi[k] = mid[k], xm[n]
                    else:
                        lo[k] = mid[k]
                live &= hi - lo > tol
            t1[cont], x1[cont] = t0 + hi, x_hi
        for i, t, x in zip(idx, t1, x1, strict=True):
            xa = x.copy()
            xa[0:3] += self.base[i]
            # a sample with a rate is taken here (as the switch's point is), not before
            self._switched(int(i), float(t), xa, seen=[0])

    def _switch(self, idx, g1, d1) -> None:
        """Place the switches of cases ``idx`` (a sign change since the last sample) and
        apply them: Hermite root, then Newton on fresh steps from the last sample."""
        x0, t0 = self.Xp[idx], self.Tp[idx]
        span = self.T[idx] - t0
        g0, d0 = self.Gp[idx], self.Dp[idx]
        # on Python floats (a root costs some 10 us; on numpy's scalars, 50 us)
        rows = zip(g0.tolist(), g1.tolist(), d0.tolist(), d1.tolist(), span.tolist(), strict=True)
        tau = np.array([_hermite_root(*row) for row in rows]) * span
        parts = np.maximum(1, self.nint[idx])  # as many steps as the interval took
        x, g, gd = self._integrate(idx, x0, tau, parts)
        done = np.zeros(len(idx), dtype=bool)
        event_tol = np.array([self.flights[i].ctx.event_tol for i in idx])
        for _ in range(_NEWTON):
            with np.errstate(divide="ignore", invalid="ignore"):
                step = np.where(gd != 0.0, g / gd, 0.0)
            done |= (np.abs(step) <= event_tol) | ~((tau - step > 0.0) & (tau - step <= 2 * span))
            if done.all():
                break
            tau = np.where(done, tau, tau - step)
            redo = ~done
            x[redo], g[redo], gd[redo] = self._integrate(
                idx[redo], x0[redo], tau[redo], parts[redo]
            )
        xa = x.copy()
        xa[:, 0:3] += self.base[idx]
        self._switched_many(list(idx), (t0 + tau).tolist(), list(xa))

    def _integrate(self, idx, x0, tau, parts):
        """States of cases ``idx`` a time ``tau`` after ``x0``, in ``parts`` equal steps,
        with the signal and its rate there."""
        x = np.array(x0, dtype=float)
        out = np.empty((len(idx), self.width))
        h = tau / parts
        for s in range(int(parts.max())):
            sel = parts > s
            res = self._steps(idx[sel], x[sel], h[sel])
            x[sel] = res[:, : self.nx]
            out[sel] = res
        return x, out[:, self.gcol].copy(), out[:, self.gcol + 1].copy()

    # ------------------------------------------------------------------ results
    def results(self, maneuver: str):
        """Each case's judged trajectory and its step count, in the stack's order."""
        ids = np.concatenate([c[0] for c in self.chunks])
        tt = np.concatenate([c[1] for c in self.chunks])
        xx = np.concatenate([c[2] for c in self.chunks])
        rr = np.concatenate([np.asarray(c[3], dtype=np.int64) for c in self.chunks])
        order = np.argsort(ids, kind="stable")
        ids, tt, xx, rr = ids[order], tt[order], xx[order], rr[order]
        edges = np.searchsorted(ids, np.arange(len(self.flights) + 1))
        for i, flight in enumerate(self.flights):
            lo, hi = edges[i], edges[i + 1]
            run = _Run(self.nv, 0)
            run.t, run.x, run.region = [tt[lo:hi]], [xx[lo:hi].T], [rr[lo:hi]]
            run.calls = int(self.steps[i])
            traj = _trajectory(run, flight, maneuver, tuple(self.events[i]))
            trouble = self.trouble[i]
            yield (
                i,
                traj.judged(flight.guidance, bool(trouble), flight.t_final, trouble),
                run.calls,
            )


def _parts(g) -> tuple:
    """The parts of a law a stepper is built from: vehicle model, command, signals, clock."""
    return (g.dynamics, g.command, g.signals, bool(g.clock))


def _shape(g) -> tuple:
    """What the cases of one stack share: the integrated state's size (the clock's too), the
    command's and the signals' parameters, and the pair (a stiff model's is RODAS4)."""
    return (
        g.dynamics.state_size,
        bool(g.clock),
        g.command.input_sizes[1],
        _signal_layout(g.signals).size,
        bool(g.dynamics.stiff),
    )


def _fly_lockstep(flights: list[_Flight], maneuver: str, rtol: float, atol: float):
    """Fly checked flights in lockstep, one stack per shape of state and parameters (laws of
    several vehicle models of one shape, lags of several time constants say, share a stack,
    each flown by its own steppers); yields ``(k, trajectory, steps)`` for the ``k``-th
    flight."""
    groups: dict[tuple, list[int]] = {}
    for k, f in enumerate(flights):
        groups.setdefault(_shape(f.guidance), []).append(k)
    for members in groups.values():
        stack = _Stack([flights[k] for k in members], rtol, atol)
        stack.start()
        stack.fly()
        for i, traj, steps in stack.results(maneuver):
            yield members[i], traj, steps
