"""Integrator-based replay of the reactive avoidance maneuver (Secs. 4.3 and 5.2, Figs. 11-27).

:func:`simulate` flies a :class:`~ccm_opt.sim.scenario.Scenario` under any guidance law that
implements :class:`~ccm_opt.sim.guidance.base.Guidance`: by default
:class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance` for the planar and geometric 3D forms,
or :class:`~ccm_opt.sim.guidance.thesis_form.ThesisGuidance` for the thesis's 3D equations
(``form="thesis"``). A ``casadi.integrator`` (CVODES by default) propagates the law's vehicle
model driven by its command, ``dynamics.rhs(x, command(x, p))``, with the region's
parameters ``p``; each call returns a whole output grid, on which the signal that ends the
region (the law's ``signals`` output of that name) and its time derivative are evaluated
inside the same CasADi function. A sign change brackets the switch; a cubic Hermite root of
the signal, then Newton steps on fresh integrator calls, place it to the integrator's
tolerance, not to the output grid. The closed-form geometry only sizes the integration
horizon (how many output points to ask for); it never decides a switch.

The integrators are built once per (method, options, grid size, signal, vehicle model, law)
and cached. Positions are integrated relative to the region's start point, which keeps the
relative tolerance meaningful far from the origin. The result is a
:class:`~ccm_opt.sim.trajectory.Trajectory`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import re
import sys
import threading
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .._casadi import check_integrator, interruptible
from .._validation import check_choice, implements, real_number, whole_number
from ..errors import InvalidParameterError
from ..models.kinematics import turn_rate_vector
from .guidance.base import (
    TANGENT_TOL,
    TRANSITIONS,
    Event,
    Guidance,
    closest_approach_time,
    detection_time,
)
from .guidance.clutter_law import ClutterGuidance
from .guidance.intruder import IntruderGuidance
from .guidance.planar import MANEUVERS, ReactiveGuidance
from .guidance.thesis_form import ThesisGuidance
from .obstacles import is_moving
from .scenario import Scenario, resolve_radius
from .sensors import PerfectSensor, SensorModel, _closing
from .trajectory import CONTACT_TOL, FORMS, SETTLE_TOL, STATUSES, Trajectory

__all__ = [
    "CALL_BUDGET",
    "DEFAULT_INTEGRATOR_OPTIONS",
    "MAX_SAMPLES",
    "SIMULATE_KEYWORDS",
    "default_t_final",
    "simulate",
]

DEFAULT_INTEGRATOR_OPTIONS = {
    "cvodes": {
        "abstol": 1e-10,
        "reltol": 1e-10,
        "linear_multistep_method": "adams",
        "nonlinear_solver_iteration": "functional",
    },
    "idas": {"abstol": 1e-10, "reltol": 1e-10},
    "rk": {"number_of_finite_elements": 4},
    "collocation": {"number_of_finite_elements": 2, "interpolation_order": 4},
}
"""Options used for each integrator method unless overridden. The point mass is not stiff, so
CVODES runs its Adams method with functional iteration (no Jacobian). A vehicle model that
declares itself ``stiff`` (a lag faster than :data:`~ccm_opt.sim.vehicles.STIFF_TIME_CONSTANT`)
is integrated by CVODES with BDF and Newton iteration instead (``linear_multistep_method="bdf",
nonlinear_solver_iteration="newton"`` over these; IDAS is BDF already); options given to
:func:`simulate` override either. What the integrator prints when it fails (SUNDIALS's
message, CasADi's dump of the call's inputs) goes into the flight's ``detail``, not stderr."""

_STIFF_OPTIONS = {
    "cvodes": {"linear_multistep_method": "bdf", "nonlinear_solver_iteration": "newton"},
}
_SAID = threading.local()  # per thread: what CasADi writes to sys.stderr while a replay flies
_HEARING = threading.Lock()
_LISTENERS = [0, None]  # replays listening, and the stand-in for sys.stderr while any is


class _Stderr:
    """``sys.stderr`` while replays listen: a listening thread's text kept, others' passed on."""

    def __init__(self, stream) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        kept = getattr(_SAID, "text", None)
        if kept is None:
            return self.stream.write(text)
        kept.append(text)
        return len(text)

    def flush(self) -> None:
        self.stream.flush()

    def __getattr__(self, name):
        return getattr(self.stream, name)


@contextlib.contextmanager
def _solver_messages():
    """Keep what CasADi writes to ``sys.stderr`` in this thread (the list yielded).

    CasADi's Python build writes SUNDIALS's messages and, when a call fails, the dump of its
    inputs through ``sys.stderr``; the replay turns them into the status detail. What is
    left in the list at the end (a warning of a flight that did not fail) is passed on.
    """
    with _HEARING:
        if _LISTENERS[0] == 0:
            _LISTENERS[1] = _Stderr(sys.stderr)
            sys.stderr = _LISTENERS[1]
        _LISTENERS[0] += 1
    before, kept = getattr(_SAID, "text", None), []
    _SAID.text = kept
    try:
        yield kept
    finally:
        _SAID.text = before
        with _HEARING:
            _LISTENERS[0] -= 1
            stand_in = _LISTENERS[1]
            if _LISTENERS[0] == 0 and sys.stderr is stand_in:
                sys.stderr = stand_in.stream
        if kept:
            print("".join(kept), end="", file=sys.stderr)


def _solver_text(kept: list) -> str:
    """The solver's account of a failure for the detail: its lines joined, less the empty
    inputs of CasADi's dump and the object's address; '' when it said nothing."""
    lines = [ln.strip() for ln in "".join(kept).splitlines()]
    kept.clear()
    lines = [re.sub(r" \(0x[0-9a-f]+\)", "", ln) for ln in lines
             if ln and not re.fullmatch(r"Input \d+ \(\w+\): 0x\d+", ln)]  # fmt: skip
    said = "; ".join(lines)
    return f" (the solver: {said[:600]})" if said else ""


# Output-grid sizes of the cached integrators: steps of at most 25% keep the overshoot past a
# predicted switch small; longer flights take several calls of the largest.
_LADDER = tuple(sorted({k * 2**e for e in range(2, 9) for k in (4, 5, 6, 7)}))
_LOCAL = threading.local()  # per-thread CasADi buffers: a buffer is not re-entrant
_MIN_STEPS = 16  # output steps at least in a region whose end is located as an event
_MIN_PROGRESS = 1e-12  # relative to t_final: the finest output step (far above rounding)

MAX_SAMPLES = 10_000_000
"""Most output samples a replay makes unless ``simulate(..., max_samples=...)`` raises it:
``t_final / dt + 1`` is checked against it before anything is allocated (ten million samples
of position and velocity, with their derived arrays, take about 2 GB)."""

CALL_BUDGET = 1000
"""Integrator calls a replay may make beyond two per full output grid (``t_final / dt``
samples in calls of at most 1792 steps); a replay that needs more ends with the status
``"Guidance_Stalled"`` instead of looping. A regular replay makes a few dozen."""


class _Segment:
    """One cached CasADi function: integrate an output grid and evaluate one signal on it.

    The right-hand side is the guidance's vehicle model driven by its command,
    ``dynamics.rhs(x, command(x, p))``; the signal is the guidance's ``signals`` output of
    that name. A lead ``L`` (``lead=True``; the region's lead is the last signal input) ends
    the region when the signal's value ``L`` ahead, ``g + L g'``, crosses 0: that sum is then
    the signal. Its time derivative along the flow (``jtimes``) is needed only where a sign
    change brackets the switch, so a grid of more than one step evaluates the signal alone on
    every sample and :meth:`rate` gives the derivative at the bracket, from the same
    expressions (the same numbers); a one-step grid (the refinement's) carries both.
    """

    def __init__(
        self, guidance: Guidance, method: str, options: dict, n: int, signal, lead: bool
    ) -> None:
        dyn, command, signals = guidance.dynamics, guidance.command, guidance.signals
        nv, npar = dyn.state_size, command.input_sizes[1]
        nx = nv + _clock(guidance)  # a law with a clock integrates the time as a last state
        nq = signals.input_sizes[1] + 1  # the law's signal parameters, then the region's lead
        x, omega, h = ca.SX.sym("x", nx), ca.SX.sym("p", npar), ca.SX.sym("h")
        q = ca.SX.sym("q", nq)
        rhs = dyn.rhs(x[:nv], command.casadi(_law_state(x, nv, command), omega))
        if nx > nv:
            rhs = ca.vertcat(rhs, 1.0)
        dae = {"x": x, "p": ca.vertcat(omega, h), "ode": h * rhs}
        grid = [float(k) for k in range(n + 1)]
        integ = ca.integrator(f"replay_{n}", method, dae, 0.0, grid, dict(options))
        x0, om, hh, qq = (
            ca.MX.sym(nm, k) for nm, k in [("x0", nx), ("om", npar), ("h", 1), ("q", nq)]
        )
        xs = integ(x0=x0, p=ca.vertcat(om, hh))["xf"]
        rows = [xs]
        self.nx, self.n, self.rows = nx, n, nx
        self._rate = None
        if signal is not None:
            sig = signals.named(_law_state(x, nv, signals), q[: nq - 1])[signal]
            gdot = ca.jtimes(sig, x, rhs)
            if lead:
                gddot = ca.jtimes(gdot, x, rhs)
                sig, gdot = sig + q[nq - 1] * gdot, gdot + q[nq - 1] * gddot
            both = ca.Function("signal", [x, omega, q], [ca.vertcat(sig, gdot)])
            self._rate = _Buffered(both, [nx, npar, nq], 2)
            alone = both if n == 1 else ca.Function("signal", [x, omega, q], [sig])
            mapped = alone.map(f"signal_{n}", "serial", n + 1, [1, 2], [])
            rows.append(mapped(xs, om, qq))
            self.rows += alone.size1_out(0)
        fn = ca.Function(f"segment_{n}", [x0, om, hh, qq], [ca.vertcat(*rows)])
        self._call = _Buffered(fn, [nx, npar, 1, nq], self.rows * (n + 1))

    def __call__(self, x0, omega, h, q) -> np.ndarray:
        """Output grid ``(rows, n + 1)``: the state, then the signal (and for ``n = 1`` its
        rate); column 0 is ``x0``."""
        out = self._call(x0, omega, h, q)
        return out.reshape(self.n + 1, self.rows).T.copy()

    def rate(self, x, omega, q) -> tuple[float, float]:
        """The signal and its time derivative at the integrated state ``x``."""
        g, gdot = self._rate(x, omega, q)
        return float(g), float(gdot)

    def column(self, out, k: int, omega, q) -> np.ndarray:
        """Column ``k`` of an output grid with the signal's rate (the state, signal, rate)."""
        col = out[:, k]
        if self._rate is None or self.n == 1:
            return col
        return np.append(col, self.rate(col[: self.nx], omega, q)[1])


class _Buffered:
    """A CasADi function called through its buffer, on numpy arrays it owns (no conversions);
    a buffer is not re-entrant, so an instance belongs to one thread."""

    def __init__(self, fn: ca.Function, sizes: list[int], out_size: int) -> None:
        self._fn = fn  # keep alive: the buffer refers to it
        self._buf, self._eval = fn.buffer()
        self._args = [np.zeros(k) for k in sizes]
        self._out = np.zeros(out_size)
        for k, arr in enumerate(self._args):
            self._buf.set_arg(k, memoryview(arr))
        self._buf.set_res(0, memoryview(self._out))

    def __call__(self, *args) -> np.ndarray:
        for dst, src in zip(self._args, args, strict=True):
            dst[:] = src
        self._eval()
        return self._out


def _signal_q(guidance, origin, lead: float = 0.0) -> np.ndarray:
    """The signal input of a segment: the law's signal parameters (positions relative to
    ``origin``), then the region's lead [s]."""
    q = np.asarray(guidance.signal_parameters(origin), dtype=float)
    return np.append(q, float(lead))


def _law_state(x, nv: int, function):
    """The part of the integrated state a law's function reads: all of it, or, for a vehicle
    model with more states than the law's (a lag keeps its acceleration after the velocity),
    the position and velocity first and the clock, if any, after them."""
    size = function.input_sizes[0]
    if size == x.numel():
        return x
    clock = x.numel() - nv
    return ca.vertcat(x[: size - clock], x[nv:])


def _clock(guidance) -> int:
    """1 for a law whose command or signals read the time (``clock = True``), else 0.

    Such a law's ``command`` and ``signals`` take the vehicle's state with the time appended
    (size ``dynamics.state_size + 1``), and so do the samples given to ``flown`` (which may
    recompute a time-dependent command); ``initial_state``, ``switch`` and ``detects`` see
    the vehicle's state alone (``switch`` is given the time, ``detects`` is asked at t = 0).
    """
    return int(bool(getattr(guidance, "clock", False)))


def _segment(ctx: _Context, n: int, signal: str | None, lead: bool = False) -> _Segment:
    cache = getattr(_LOCAL, "segments", None)
    if cache is None:
        cache = _LOCAL.segments = {}
    g = ctx.guidance
    lead = bool(lead) and signal is not None
    key = (ctx.method, ctx.options, n, signal, lead, g.dynamics, g.command, g.signals)
    seg = cache.get(key)
    if seg is None:
        seg = cache[key] = _Segment(g, ctx.method, ctx.plain, n, signal, lead)
    return seg


@dataclass(frozen=True)
class _Context:
    guidance: Guidance
    method: str
    options: tuple
    dt: float  # output step
    every: int  # 0: continuous guidance; k: the law is sampled every k output steps
    event_tol: float
    plain: dict = field(compare=False)  # the options as given, for CasADi; `options` keys


def _shift(x, base):
    x = np.array(x, dtype=float)
    x[0:3] += base if x.ndim == 1 else base[:, None]
    return x


# --------------------------------------------------------------------------- event location
def _hermite_root(g0, g1, d0, d1, span) -> float:
    """Root in [0, 1] of the cubic Hermite interpolant of a signal over one output step."""
    a0, a1 = d0 * span, d1 * span
    lo, hi = 0.0, 1.0
    u = g0 / (g0 - g1)
    for _ in range(30):
        u2, u3 = u * u, u * u * u
        f = (2 * u3 - 3 * u2 + 1) * g0 + (u3 - 2 * u2 + u) * a0 + (-2 * u3 + 3 * u2) * g1
        f += (u3 - u2) * a1
        if f == 0.0:
            return u
        if (f > 0) == (g0 > 0):
            lo = u
        else:
            hi = u
        df = (6 * u2 - 6 * u) * (g0 - g1) + (3 * u2 - 4 * u + 1) * a0 + (3 * u2 - 2 * u) * a1
        step = u - f / df if df != 0.0 else 0.5 * (lo + hi)
        u = step if lo < step < hi else 0.5 * (lo + hi)
        if hi - lo < 1e-15:
            break
    return u


class _Stalled(Exception):
    """The replay used up its budget of integrator calls."""


class _Run:
    """Samples collected during one replay, as lists of per-chunk arrays, and its cost."""

    def __init__(self, nx: int, budget: int) -> None:
        self.nx = nx
        self.t: list[np.ndarray] = []
        self.x: list[np.ndarray] = []
        self.region: list[np.ndarray] = []
        self.calls = 0
        self.budget = budget

    def integrate(self, segment: _Segment, x0, omega, h, q) -> np.ndarray:
        """One integrator call, counted against the budget (:class:`_Stalled` beyond it)."""
        if self.calls >= self.budget:
            raise _Stalled(self.calls)
        self.calls += 1
        return segment(x0, omega, h, q)

    def add(self, t, x, region: int) -> None:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.size:
            x = np.asarray(x)
            self.t.append(t)
            self.x.append(np.reshape(x[: self.nx], (self.nx, -1)))  # a clock row is dropped
            self.region.append(np.full(t.shape, region, dtype=int))


def _fly_region(run, law, t0, x0, t_end, ctx: _Context, include_start=True, watch=None):
    """Integrate one region from ``(t0, x0)``; return ``(t, x, seen)`` of its end, or None.

    ``seen`` is None when the region's signal ended it. With ``watch`` (a continuous sensor
    watched by the law: ``watch(times, states)`` of absolute states (nx, N) tells which
    samples see a new obstacle) the region also ends at the first detection, placed by
    bisection, and ``seen`` is True.
    """
    guidance = ctx.guidance
    base = np.array(x0[0:3], dtype=float)
    # positions are integrated relative to the region's start point
    lead = getattr(law, "lead", 0.0)
    qs = _signal_q(guidance, base, lead)
    state = np.array(x0, dtype=float)
    state[0:3] = 0.0
    if _clock(guidance):
        state = np.append(state, t0)
    nx = len(state)  # the signal and its rate follow the integrated state
    omega = np.asarray(guidance.command_parameters(), dtype=float)
    h, eps = ctx.dt, 1e-12 * max(1.0, abs(t_end))
    pred = law.predicted_duration
    if not ctx.every and 0.0 < pred < _MIN_STEPS * h:
        # A region shorter than a few output steps is sampled finer, so that a signal which
        # leaves zero and comes back (region 2) is bracketed rather than stepped over; never
        # finer than the switch tolerance, and never so fine that time stops advancing.
        h = max(pred / _MIN_STEPS, min(ctx.dt, max(ctx.event_tol, _MIN_PROGRESS * abs(t_end))))
    t_start, flown, first = t0, 0, include_start
    while True:
        remaining = t_end - t0
        if remaining <= eps:
            if first:
                run.add(t0, _shift(state, base), law.region)
            return None
        horizon = remaining
        if math.isfinite(pred) and law.signal is not None:
            elapsed = t0 - t_start
            ahead = 1.05 * pred + 2 * h - elapsed
            if elapsed > 2 * pred:  # far past the prediction: steps grow with the region
                ahead = max(ahead, 0.25 * elapsed)
            horizon = min(remaining, max(ahead, 2 * h))
        need = max(1, math.ceil(horizon / h - 1e-9))
        n = next((k for k in _LADDER if k >= need), _LADDER[-1])
        seg = _segment(ctx, n, law.signal, lead != 0.0)
        out = run.integrate(seg, state, omega, h, qs)
        times = t0 + h * np.arange(n + 1)
        last = int(np.searchsorted(times, t_end - eps, side="right")) - 1
        hit = None
        if law.signal is not None and last >= 1:
            g = law.direction * out[nx, : last + 1]
            if ctx.every:  # discrete guidance loop: test the condition on its samples only
                k = np.arange(1, last + 1)
                ks = k[((flown + k) % ctx.every == 0) & (g[1:] >= 0)]
            else:
                ks = np.flatnonzero((g[1:] >= 0) & (g[:-1] < 0)) + 1
            hit = int(ks[0]) if len(ks) else None
        lo = 0 if first else 1
        if watch is not None and last >= 1:
            t_cap = None
            if hit is not None and watch.rate is not None:  # its updates before the switch
                t_cap = _refine(run, out, hit, times, omega, qs, law.signal, ctx)[0]
            sensed = watch.scan(run, out, times, hit if hit is not None else last, t_cap,
                                base, ctx)  # fmt: skip
            if sensed is not None:
                k, t_s, x_s, seen = sensed
                if hit is not None and k == hit and watch.rate is None:  # the same step
                    t_hit, x_hit = _refine(run, out, hit, times, omega, qs, law.signal, ctx)
                    if t_hit < t_s:
                        sensed = None
                if sensed is not None:
                    upto = k - 1 if t_s <= times[k - 1] else k
                    run.add(times[lo:upto], _shift(out[:nx, lo:upto], base), law.region)
                    x_s = _shift(x_s, base)
                    run.add(t_s, x_s, law.region)
                    return t_s, x_s[: run.nx], seen
        if hit is not None:
            run.add(times[lo:hit], _shift(out[:nx, lo:hit], base), law.region)
            if ctx.every:
                t_hit, x_hit = times[hit], out[:nx, hit]
            else:
                t_hit, x_hit = _refine(run, out, hit, times, omega, qs, law.signal, ctx)
            x_hit = _shift(x_hit, base)
            run.add(t_hit, x_hit, law.region)
            return t_hit, x_hit[: run.nx], None
        run.add(times[lo : last + 1], _shift(out[:nx, lo : last + 1], base), law.region)
        if last < n or times[n] >= t_end - eps:
            if times[last] < t_end - eps:
                # the partial step up to t_end is tested for the switch too
                tail = _segment(ctx, 1, law.signal, lead != 0.0)
                end = run.integrate(tail, out[:nx, last], omega, t_end - times[last], qs)
                pair = np.column_stack([seg.column(out, last, omega, qs), end[:, 1]])
                pair_t = np.array([times[last], t_end])
                if watch is not None:
                    sensed = watch.scan(run, pair, pair_t, 1, None, base, ctx)
                    if sensed is not None:
                        x_s = _shift(sensed[2], base)
                        run.add(sensed[1], x_s, law.region)
                        return sensed[1], x_s[: run.nx], sensed[3]
                g = law.direction * pair[nx] if law.signal is not None else None
                if g is not None and not ctx.every and g[0] < 0 <= g[1]:
                    t_hit, x_hit = _refine(run, pair, 1, pair_t, omega, qs, law.signal, ctx)
                    x_hit = _shift(x_hit, base)
                    run.add(t_hit, x_hit, law.region)
                    return t_hit, x_hit[: run.nx], None
                run.add(t_end, _shift(end[:nx, 1], base), law.region)
            return None
        state, t0, flown, first = out[:nx, n].copy(), times[n], flown + n, False
        # each call integrates positions relative to its own start: a long region (an
        # overtaking intruder's arcs run for tens of km) keeps the relative tolerance on
        # the call's displacement, not on the distance flown since the region began
        base = base + state[0:3]
        state[0:3] = 0.0
        qs = _signal_q(guidance, base, lead)  # signals first: a law may read the new base
        omega = np.asarray(guidance.command_parameters(), dtype=float)
        if h < ctx.dt and t0 - t_start > 2 * pred:  # not where predicted: normal steps
            h = ctx.dt


def _refine(run, out, k, times, omega, qs, signal, ctx: _Context):
    """Place the zero crossing between output columns k-1 and k to ``event_tol``."""
    nx = ctx.guidance.dynamics.state_size + _clock(ctx.guidance)
    span = times[k] - times[k - 1]
    one = _segment(ctx, 1, signal, qs[-1] != 0.0)
    g0, g1 = out[nx, k - 1], out[nx, k]
    if out.shape[0] > nx + 1:  # the grid carries the rate
        d0, d1 = out[nx + 1, k - 1], out[nx + 1, k]
    else:
        d0 = one.rate(out[:nx, k - 1], omega, qs)[1]
        d1 = one.rate(out[:nx, k], omega, qs)[1]
    tau = _hermite_root(g0, g1, d0, d1, span) * span
    res = run.integrate(one, out[:nx, k - 1], omega, tau, qs)
    for _ in range(8):
        g, gd = res[nx, 1], res[nx + 1, 1]
        step = g / gd if gd != 0.0 else 0.0
        if abs(step) <= ctx.event_tol or not 0.0 < tau - step <= 2 * span:
            break
        tau -= step
        res = run.integrate(one, out[:nx, k - 1], omega, tau, qs)
    return times[k - 1] + tau, res[:nx, 1]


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
    nv = guidance.dynamics.state_size
    obstacle, dd = scenario.obstacle, scenario.detection_distance
    pop_up = obstacle.pop_up_time or 0.0
    base = np.array(x0[0:3], dtype=float)
    qs = _signal_q(guidance, base)
    omega = np.asarray(guidance.command_parameters(), dtype=float)
    state = np.array(x0, dtype=float)
    state[0:3] = 0.0
    if _clock(guidance):
        state = np.append(state, t0)
    nx = len(state)
    rate = sensor.rate
    every = 0 if rate is None else max(1, round(1.0 / (rate * ctx.dt)))
    h = ctx.dt if rate is None else 1.0 / (rate * every)
    j = round(t0 / h)  # the cruise starts at t = 0: output sample j is at j h
    eps = 1e-12 * max(1.0, abs(t_end))

    def sees(times, states):
        """The sensor's answer at samples ``states`` (nx, N), positions relative to base."""
        pos = (states[0:3] + base[:, None]).T
        vel = guidance.dynamics.velocity(states[:nv]).T
        centers, u = obstacle.position(times), obstacle.velocity(times)
        rel = np.reshape(centers, (-1, 3)) - pos
        w = vel - np.reshape(u, (-1, 3))
        seen = np.asarray(sensor.detects(draws, rel, w, vel, dd), dtype=bool)
        return seen & (np.asarray(times) >= pop_up)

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
                t_hit, x_hit = _bisect(run, ctx, out[:nx, hit - 1], x_hit, times[hit - 1], h,
                                       sees)  # fmt: skip
            x_hit = _shift(x_hit, base)
            run.add(t_hit, x_hit, 0)
            return t_hit, x_hit[: run.nx]
        run.add(times[lo : last + 1], _shift(out[:nx, lo : last + 1], base), 0)
        if last < n or times[n] >= t_end - eps:
            if times[last] < t_end - eps:  # the partial step up to t_end: no update on it
                tail = run.integrate(_segment(ctx, 1, None), out[:nx, last], omega,
                                     t_end - times[last], qs)  # fmt: skip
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
            t_s, x_s = self._place(run, ctx, out[:nx, k - 1], out[:nx, k], times[k - 1],
                                   times[k] - times[k - 1], base)  # fmt: skip
            return k, t_s, x_s, [int(j) for j in np.flatnonzero(self._seen(
                [t_s], _shift(x_s[:, None], base), self.draws)[0])]  # fmt: skip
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
        tol = max(1e-3 * ctx.event_tol, 4 * np.spacing(max(1.0, t_lo + span)))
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
    tol = max(1e-3 * ctx.event_tol, 4 * np.spacing(max(1.0, t_lo + span)))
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


# --------------------------------------------------------------------------- driver
_METHODS = tuple(DEFAULT_INTEGRATOR_OPTIONS)


def _next_revision(guidance, t: float, t_final: float, ctx: _Context) -> float:
    """Where the replay stops a region for the law to look at its obstacle again: the law's
    ``next_revision(t, t_final)`` (a law without one never revises), on a discrete loop
    the first of its samples at or after it (a sampled law acts only there)."""
    ask = getattr(guidance, "next_revision", None)
    if ask is None:
        return t_final
    when = float(ask(t, t_final))
    if ctx.every and when < t_final:
        step = ctx.dt * ctx.every
        when = min(t_final, math.ceil(when / step - 1e-9) * step)
    return when if when > t else t_final


def _look_again(run, guidance, t: float, events: list) -> tuple[float, np.ndarray, bool]:
    """The law's ``revise`` at the last sample (at ``t``): the time and state to fly on
    from, the re-plan's event appended, and whether that state starts a new region's
    samples (only after a re-plan)."""
    x = run.x[-1][:, -1].copy()
    revised = guidance.revise(t, x)
    if revised is None:
        return t, x, False
    event, x = revised
    events.append(event)
    return t, x, True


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


SIMULATE_KEYWORDS = (
    "scenario",
    "maneuver",
    "t_final",
    "dt",
    "form",
    "guidance_rate",
    "method",
    "event_tol",
    "elevation_band",
    "settle_tol",
    "guidance",
    "max_samples",
    "transition",
    "sensor",
)
"""The parameters of :func:`simulate`; any other keyword is an option of the integrator."""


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
        transition, time, rate, method or integrator option value, or
        ``t_final / dt`` beyond ``max_samples`` (before any work).
    TypeError
        For a keyword that is neither a parameter nor an option of the integrator plugin.
    KeyboardInterrupt
        For Ctrl-C, also when it lands inside the integrator (never a result).

    Notes
    -----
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
    if not isinstance(scenario, Scenario):
        raise InvalidParameterError("scenario", scenario, "must be a Scenario")
    check_choice("maneuver", maneuver, MANEUVERS)
    check_choice("form", form, FORMS)
    check_choice("transition", transition, TRANSITIONS)
    if form == "thesis" and maneuver != "curvature":
        raise InvalidParameterError(
            "maneuver", maneuver, 'the thesis form (Ch. 5) flies the "curvature" maneuver only'
        )
    dt = real_number("dt", dt, positive=True)
    t_final = real_number("t_final", t_final, positive=True, allow_none=True)
    rate = real_number("guidance_rate", guidance_rate, positive=True, allow_none=True)
    if rate is not None and 1.0 / (rate * dt) > MAX_SAMPLES:
        raise InvalidParameterError(
            "guidance_rate", guidance_rate, f"has a period 1 / guidance_rate of "
            f"{1.0 / rate:.4g} s, more than MAX_SAMPLES={MAX_SAMPLES:,} output steps of "
            f"dt={dt:g} s"
        )  # fmt: skip
    event_tol = real_number("event_tol", event_tol, positive=True)
    elevation_band = real_number("elevation_band", elevation_band)
    settle_tol = real_number("settle_tol", settle_tol, positive=True)
    max_samples = whole_number("max_samples", max_samples)
    check_choice("method", method, _METHODS)
    options = {**DEFAULT_INTEGRATOR_OPTIONS[method], **integrator_options}
    options_key = check_integrator(
        method, options, function="simulate", keywords=SIMULATE_KEYWORDS
    )
    if form == "thesis" and guidance is None and scenario.obstacle is None:
        raise InvalidParameterError(
            "form", form, "the thesis form (Eqs. 5.1-5.5) flies one obstacle; a field of "
            f"{scenario.obstacle_count} is flown in the geometric form"
        )  # fmt: skip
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
        _check_samples(t_final, dt, rate, max_samples, default=False, sensor=sensor)
    scenario = resolve_radius(scenario)
    if guidance is None:
        guidance = _guidance(scenario, maneuver, form, elevation_band, settle_tol, transition)
    elif not implements(guidance, Guidance):
        raise InvalidParameterError("guidance", guidance, "must implement the Guidance protocol")
    else:
        transition = getattr(guidance, "transition", transition)
    if t_final is None:
        t_final = default_t_final(scenario)
        horizon = getattr(guidance, "horizon", None)  # a law that knows how long it needs
        if horizon is not None:
            t_final = max(t_final, float(horizon()))
        _check_samples(t_final, dt, rate, max_samples, default=True, sensor=sensor)
    every = 0
    if rate is not None:
        every = max(1, round(1.0 / (rate * dt)))
        dt = 1.0 / (rate * every)
    if getattr(guidance.dynamics, "stiff", False) and method in _STIFF_OPTIONS:
        # a fast lag: BDF with Newton iteration (DEFAULT_INTEGRATOR_OPTIONS); the user's win
        options = {**options, **_STIFF_OPTIONS[method], **integrator_options}
        options_key = check_integrator(
            method, options, function="simulate", keywords=SIMULATE_KEYWORDS
        )
    ctx = _Context(guidance, method, options_key, dt, every, event_tol, options)

    watching = bool(getattr(guidance, "watches", False))
    if watching and rate is not None:
        raise InvalidParameterError(
            "guidance_rate", rate, "a law that watches the sensor (several obstacles) is "
            "continuous; give the sensor a rate instead (Sensor(rate=...))"
        )  # fmt: skip
    x = guidance.initial_state()
    budget = CALL_BUDGET + 2 * math.ceil(t_final / dt / _LADDER[-1])
    if watching and sensor.rate is not None:
        budget += 2 * math.ceil(t_final * sensor.rate)
    run = _Run(len(x), budget)
    events: list[Event] = []
    trouble: list[tuple[str, str]] = []
    t = 0.0
    include = True
    sensing = not sensor.ideal
    pop_up = 0.0 if watching else scenario.obstacle.pop_up_time or 0.0
    # the perfect sensor's cruise without a pop-up asks no sensor: no generator to build
    draws = sensor.generator() if watching or sensing or pop_up else None
    if (sensing or pop_up) and isinstance(guidance, ReactiveGuidance):
        guidance.sensed = True  # a late detection inside r_sphere has no plan (Cannot_Avoid)
    with interruptible() as stop, _solver_messages() as said:
        if not watching and not sensing and not pop_up and guidance.detects(x):  # within dd
            run.add(t, x, 0)
            event, x = guidance.switch(t, x)
            events.append(event)
        try:
            if watching:
                watcher = _Watcher(guidance, scenario, sensor, draws)
                seen = watcher.now(0.0, x)
                if seen:  # seen at the start (a rated sensor's first update is at t = 0)
                    run.add(t, x, 0)
                    event, x = guidance.sense(0.0, x, seen)
                    events.append(event)
            while watching:
                law = guidance.law()
                t_stop = _next_revision(guidance, t, t_final, ctx)
                end = _fly_region(run, law, t, x, t_stop, ctx, include, watch=watcher)
                if end is None and t_stop < t_final:  # the law looks at its obstacles again
                    t, x, include = _look_again(run, guidance, t_stop, events)
                    continue
                if end is None:
                    break
                t, x_end, seen = end
                if seen is None:
                    event, x = guidance.switch(t, x_end)
                elif len(seen):
                    event, x = guidance.sense(t, x_end, seen)
                else:  # placed onto a state that sees nothing new (rounding): fly on
                    x, include = x_end, False
                    continue
                events.append(event)
                include = (event.region_to != event.region_from or event.heading_jump != 0.0
                           or guidance.law().turn_rate != law.turn_rate)  # fmt: skip
            if not watching and not sensing and pop_up:
                # The perfect sensor's cruise is split at the pop-up: flown blind up to it
                # (the sensed cruise, whose answers are masked before pop_up_time), then
                # tested there once with the sensor's own test at the obstacle's position
                # then (the law's `detects` is asked at t = 0 only), then the law's
                # distance-to-dd event as usual. A detection is thus exactly at pop_up_time
                # or exactly where the obstacle first comes within dd after it, and a replay
                # whose vehicle is outside dd at the pop-up is today's from there on.
                t = min(pop_up, t_final)
                _sense_cruise(run, 0.0, x, t, ctx, scenario, sensor, draws, include)
                x = run.x[-1][:, -1].copy()
                include = False
                if t < t_final and _perfect_sees(guidance, scenario, t, x):
                    event, x = guidance.switch(t, x)
                    events.append(event)
                    include = True
            while not watching:
                law = guidance.law()
                if sensing and guidance.plan is None and law.region == 0:
                    end = _sense_cruise(run, t, x, t_final, ctx, scenario, sensor, draws, include)
                else:
                    t_stop = _next_revision(guidance, t, t_final, ctx)
                    end = _fly_region(run, law, t, x, t_stop, ctx, include)
                    if end is None and t_stop < t_final:  # the law looks at its obstacle again
                        t, x, include = _look_again(run, guidance, t_stop, events)
                        continue
                if end is None:
                    break
                t, x_end = end[0], end[1]
                event, x = guidance.switch(t, x_end)
                events.append(event)
                include = event.region_to != event.region_from or event.heading_jump != 0.0
        except RuntimeError as err:
            stop.check()  # an interrupt that made the integrator fail is an interrupt
            text = str(err).splitlines()[-1][:160] + _solver_text(said)
            trouble.append(("Integrator_Failed", f"integrator failed at t={t:g}: {text}"))
        except _Stalled as err:
            trouble.append(
                ("Guidance_Stalled", f"{err.args[0]} integrator calls (the budget) without "
                 f"reaching t_final={t_final:g} s; stopped after t={t:g} s")
            )  # fmt: skip
        if not run.t:  # failed before its first sample: the flight is its start
            run.add(t, x, int(guidance.region))
        tt = np.concatenate(run.t)
        xx = np.concatenate(run.x, axis=1).T
        region = np.concatenate(run.region)
        plan = guidance.plan
        clocked = np.column_stack([xx, tt]) if _clock(guidance) else xx
        velocity, turn = guidance.flown(clocked, region)
        dynamics = guidance.dynamics
        if hasattr(dynamics, "acceleration"):  # a vehicle that does not fly the command exactly
            # the turn-rate vector its actual lateral acceleration gives: a = omega x v
            acc = np.asarray(dynamics.acceleration(xx.T), dtype=float).T
            speed2 = np.einsum("ij,ij->i", velocity, velocity)
            turn = turn_rate_vector(velocity, acc, speed2)
        # the commanded lateral acceleration: |omega| V at the commanded speed (Eqs. 3.6, 4.7)
        # max |omega| as sqrt(max |omega|^2): the same number (sqrt is monotonic), one sqrt
        peak = math.sqrt(float(np.max(np.add.reduce(turn * turn, axis=1)))) * scenario.speed
        a_max = scenario.vehicle.a_max
        exceeds = bool(peak > a_max * (1 + 1e-9))
        traj = Trajectory(
            scenario=scenario,
            maneuver=maneuver,
            t=tt,
            position=np.ascontiguousarray(xx[:, 0:3]),
            velocity=np.ascontiguousarray(velocity),
            region=region,
            turn_rate=turn,
            events=tuple(events),
            plan=plan,
            clearance_radius=scenario.r_sphere,
            radius_source=scenario.radius_source,
            a_lat_peak=peak,
            exceeds_a_max=exceeds,
            status="ok",
            method=method,
            integrator_options=dict(options),
            guidance_rate=rate,
            form=form,
            integrator_calls=run.calls,
            transition=transition,
            sensor=sensor,
            maneuvers=tuple(getattr(guidance, "maneuvers", ())),
            encounters=guidance.encounters() if hasattr(guidance, "encounters") else (),
        )
        failed = bool(trouble)  # the integrator failed, or the replay stalled
        judge = _judge_field if watching else _judge
        trouble.extend(judge(traj, guidance, failed, t_final))
    if not trouble:
        return traj
    rank = {code: k for k, code in enumerate(STATUSES)}
    trouble.sort(key=lambda item: rank.get(item[0], len(rank)))
    judged = dataclasses.replace(
        traj, status=trouble[0][0], detail="; ".join(text for _, text in trouble)
    )
    for name in (
        "_checks",
        "_metrics",
        "_angles",
        "a_lat",
        "plane_angle",
        "obstacle_distance",
        "_centers",
    ):  # same samples: keep them
        if name in traj.__dict__:
            judged.__dict__[name] = traj.__dict__[name]
    return judged


def _judge(traj: Trajectory, guidance: Guidance, failed: bool, t_final: float) -> list:
    """What the samples flown show, and what the law reports: ``(code, detail)`` pairs."""
    m, scenario, plan = traj._checks, traj.scenario, traj.plan  # not every metric: cheaper
    found = []
    if m.collision:
        found.append(
            ("Collision", f"the path comes within the obstacle's radius "
             f"{scenario.obstacle.radius:g} m of its center, between samples too (closest "
             f"sample {m.min_distance:.6g} m)")
        )  # fmt: skip
    if m.sphere_crossed:
        found.append(
            ("Sphere_Violated", f"avoidance sphere crossed: min distance {m.min_distance:.6g} "
             f"m < r_sphere {scenario.r_sphere:g} m at t={m.min_distance_time:.6g} s")
        )  # fmt: skip
    if plan is None:
        found.append(_no_detection(traj, t_final))
    elif plan.needed and not plan.feasible and not plan.laws:  # detected inside r_sphere
        found.extend(guidance.status(t_final, failed))
    elif not plan.needed:
        found.append(("No_Maneuver", _path_clear(plan, scenario)))
    else:
        found.extend(guidance.status(t_final, failed))
        found.extend(guidance.review(traj))
        if m.maneuver_complete and not m.settled:
            found.append(
                ("Not_Rejoined", f"ends {m.final_offset:.3g} m off the commanded line, "
                 f"heading error {m.final_heading_error:.3g} rad (settled within "
                 f"{SETTLE_TOL:g} dd and {SETTLE_TOL:g} rad)")
            )  # fmt: skip
    if traj.exceeds_a_max:
        found.append(
            ("A_Max_Exceeded", f"a_max exceeded: peak a_lat {traj.a_lat_peak:.6g} m/s^2 > "
             f"a_max {scenario.vehicle.a_max:.6g} m/s^2")
        )  # fmt: skip
    return found


def _judge_field(traj: Trajectory, guidance, failed: bool, t_final: float) -> list:
    """What the samples of a flight through a field show, obstacle by obstacle, and what the
    law reports (:class:`~ccm_opt.sim.guidance.clutter_law.ClutterGuidance`)."""
    m, scenario = traj.metrics(), traj.scenario
    found = []
    if m.collision:
        found.append(
            ("Collision", f"the path comes within an obstacle's physical radius (least "
             f"separation from a surface {m.separation:.6g} m)")
        )  # fmt: skip
    found.extend(guidance.status(t_final, failed))
    found.extend(guidance.review(traj))
    table = traj.obstacle_metrics()
    for row in table.itertuples():
        if row.min_distance < row.radius * (1.0 - CONTACT_TOL):
            found.append(
                ("Sphere_Violated", f"avoidance sphere of obstacle {row.Index} crossed: min "
                 f"distance {row.min_distance:.6g} m < {row.radius:g} m at "
                 f"t={row.min_distance_time:.6g} s")
            )  # fmt: skip
    for man in traj.maneuvers:
        if man.resized:
            names = "+".join(str(k) for k in man.threats)
            found.append(
                ("Sphere_Reduced", f"obstacle {names} detected at {man.range:.6g} m: avoided "
                 f"on a radius re-sized to {man.radius:.6g} m (r_sphere {scenario.r_sphere:g})")
            )  # fmt: skip
    avoided = [man for man in traj.maneuvers if man.kind != "return"]
    if not any(e.detected for e in traj.encounters):
        found.append(("No_Detection", f"no obstacle detected before t_final={t_final:g} s"))
    elif not avoided:
        found.append(("No_Maneuver", "obstacles detected, none on a collision course"))
    elif not failed and not m.settled and not any(c == "Simulation_Incomplete" for c, _ in found):
        found.append(
            ("Not_Rejoined", f"ends {m.final_offset:.3g} m off the commanded line, heading "
             f"error {m.final_heading_error:.3g} rad (settled within {SETTLE_TOL:g} dd and "
             f"{SETTLE_TOL:g} rad)")
        )  # fmt: skip
    if traj.exceeds_a_max:
        found.append(
            ("A_Max_Exceeded", f"a_max exceeded: peak a_lat {traj.a_lat_peak:.6g} m/s^2 > "
             f"a_max {scenario.vehicle.a_max:.6g} m/s^2")
        )  # fmt: skip
    return found


def _check_samples(t_final, dt, rate, max_samples, default: bool, sensor=None) -> None:
    """Refuse a replay whose output grid, or whose sensor's updates (``t_final * rate + 1``,
    each asked at its own state), exceed ``max_samples``, before any allocation."""
    step = dt if rate is None else 1.0 / (rate * max(1, round(1.0 / (rate * dt))))
    samples = t_final / step + 1
    which = " (the default, 2 t_cpa + 2 dd / V)" if default else ""
    if samples > max_samples:
        raise InvalidParameterError(
            "t_final",
            t_final,
            f"needs {samples:.4g} output samples{which} at dt={step:g} s, above the limit "
            f"max_samples={max_samples:,}; raise dt or max_samples",
        )
    sensor_rate = None if sensor is None else sensor.rate
    if sensor_rate is not None and t_final * sensor_rate + 1 > max_samples:
        raise InvalidParameterError(
            "sensor.rate",
            sensor_rate,
            f"makes {t_final * sensor_rate + 1:.4g} sensor updates in t_final={t_final:g} s"
            f"{which}, above the limit max_samples={max_samples:,}; lower the rate or raise "
            "max_samples",
        )


def _no_detection(traj, t_final) -> tuple[str, str]:
    """No detection: missed by the law, or never detectable.

    A detection was missed only where a sample could have been one: within ``dd`` (with a
    rated sensor, its range: a field of view too narrow to see it is a miss) and closing on
    the obstacle (Eq. 4.16, the sensors' own closing test). An obstacle the flight came near
    without ever closing on it (behind, abeam, receding, or moving with the vehicle) is no
    failure of detection: no sensor is meant to report it.
    """
    s, rate, sensor = traj.scenario, traj.guidance_rate, traj.sensor
    rel = s.obstacle.position(traj.t) - traj.position
    closing = _closing(rel, traj.velocity - s.obstacle.velocity(traj.t))
    dist = np.linalg.norm(rel, axis=1)
    reach = s.detection_distance if sensor.ideal else getattr(sensor, "range", None)
    if reach is None:  # a sensor model of the user's: the law's own account is all there is
        return ("No_Detection", f"no detection before t_final={t_final:g} s")
    near = dist <= reach
    could = near & closing
    if np.any(could):
        closest = float(dist[could].min())
        if not sensor.ideal:
            return (
                "Detection_Missed",
                f"closed on the obstacle within the sensor's range {reach:g} m (closest such "
                f"sample {closest:.6g} m) but never had it in its footprint at an update "
                f"({sensor.describe() if hasattr(sensor, 'describe') else sensor})",
            )
        loop = f" (the {rate:g} Hz guidance loop never sampled it there)" if rate else ""
        return (
            "Detection_Missed",
            f"closed on the obstacle within dd={reach:g} m (closest such sample "
            f"{closest:.6g} m) but never detected it{loop}",
        )
    if np.any(near):
        return (
            "No_Detection",
            f"within {reach:g} m of the obstacle (closest sample {float(dist.min()):.6g} m) "
            f"but never closing on it there: no threat to detect before t_final={t_final:g} s",
        )
    return ("No_Detection", f"no detection before t_final={t_final:g} s")


def _path_clear(plan, scenario) -> str:
    """Why no maneuver: the path clears the zone, or only touches it (tangency)."""
    r_sphere, miss = scenario.r_sphere, plan.miss_distance
    if miss < r_sphere:
        return (
            f"the commanded path is tangent to the avoidance zone (miss distance {miss:.9g} m, "
            f"within {TANGENT_TOL:g} r_sphere of {r_sphere:g} m): flown straight"
        )
    return "the commanded path clears the avoidance zone"


def _guidance(scenario, maneuver, form, elevation_band, settle_tol, transition) -> Guidance:
    """The law that ``form`` names: the thesis's 3D equations, or the geometric form."""
    if scenario.obstacle is None:  # several obstacles
        return ClutterGuidance(scenario, maneuver, transition=transition)
    if form == "thesis":
        return ThesisGuidance(scenario, elevation_band, settle_tol, transition)
    if is_moving(scenario.obstacle):
        return IntruderGuidance(scenario, maneuver, transition=transition)
    return ReactiveGuidance(scenario, maneuver, transition=transition)
