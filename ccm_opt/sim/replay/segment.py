"""The cached integrator segment: one CasADi function integrates an output grid of the
vehicle's model under the law's command and evaluates the region's switching signal on it.

Positions are integrated relative to the call's start point, which keeps the relative
tolerance meaningful far from the origin. A segment is built once per (method, options, grid
size, signal, vehicle model, law) and cached per thread (a CasADi buffer is not re-entrant).
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..guidance.base import Guidance, ParameterLayout

__all__: list[str] = []

# Output-grid sizes of the cached integrators: steps of at most 25% keep the overshoot past a
# predicted switch small; longer flights take several calls of the largest.
_LADDER = tuple(sorted({k * 2**e for e in range(2, 9) for k in (4, 5, 6, 7)}))
_LOCAL = threading.local()  # per-thread CasADi buffers: a buffer is not re-entrant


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
        layout = _signal_layout(signals)  # the law's signal parameters, then the region's lead
        nq = layout.size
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
            part = layout.unpack(q)
            sig = signals.named(_law_state(x, nv, signals), part["law"])[signal]
            gdot = ca.jtimes(sig, x, rhs)
            if lead:
                gddot = ca.jtimes(gdot, x, rhs)
                lead_time = part["lead"]
                sig, gdot = sig + lead_time * gdot, gdot + lead_time * gddot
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
    return _signal_layout(guidance.signals).pack(law=q, lead=float(lead))


def _signal_layout(signals) -> ParameterLayout:
    """A segment's signal input by name: the law's signal parameters, then the region's lead."""
    return _layout(int(signals.input_sizes[1]))


@functools.lru_cache(maxsize=64)
def _layout(size: int) -> ParameterLayout:
    return ParameterLayout(("law", size), ("lead", 1))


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
    """1 for a law whose command or signals read the time (``guidance.clock``), else 0.

    Such a law's ``command`` and ``signals`` take the vehicle's state with the time appended
    (size ``dynamics.state_size + 1``), and so do the samples given to ``flown`` (which may
    recompute a time-dependent command); ``initial_state``, ``switch`` and ``detects`` see
    the vehicle's state alone (``switch`` is given the time, ``detects`` is asked at t = 0).
    """
    return int(bool(guidance.clock))


def _segment(ctx: _Context, n: int, signal: str | None, lead: bool = False) -> _Segment:
    if not hasattr(_LOCAL, "segments"):  # this thread's first replay
        _LOCAL.segments = {}
    cache = _LOCAL.segments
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
        self.now = 0.0  # the start of the region being flown (a failure's message says it)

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
