"""The lockstep stepper: one embedded Runge-Kutta step of many encounters at once.

The batch engine (:mod:`~ccm_opt.sim.replay.batch`) integrates every case of a batch with
the Dormand-Prince 5(4) pair, each case with its own step size and its own error control,
all cases of one law and region signal in one call of one compiled CasADi function: the
step of the law's vehicle model driven by its command, ``dynamics.rhs(x, command(x, p))``,
with the region's switching signal and its rate at the step's end, written once per
(vehicle model, law, signal, lead) and evaluated column after column
(:meth:`~ccm_opt._casadi.SymbolicFunction.evaluate`, compiled through the cache).

Notes
-----
The pair (Dormand and Prince, 1980; Hairer, Norsett and Wanner, *Solving Ordinary
Differential Equations I*, Table 5.2) advances the fifth-order solution
``x1 = x0 + h sum_i b_i k_i`` and estimates its local error by the difference from the
embedded fourth-order one, ``e = h sum_i (b_i - b*_i) k_i``; its seventh stage is the
right-hand side at ``x1`` (first same as last), so the signal's rate there,
``g' = grad g . f(x1)``, costs no further evaluation of the vehicle model. A step is accepted
when ``max_j |e_j| / (atol + rtol max(|x0_j|, |x1_j|)) <= 1`` and the next step is the
classical ``h (0.9 / err)^(1/5)``, between 0.2 and 5 times the last.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from ..._casadi import SymbolicFunction
from .segment import _clock, _law_state, _signal_layout

__all__: list[str] = []

# Dormand-Prince 5(4): nodes, stage matrix, fifth-order weights, their difference from the
# embedded fourth-order weights
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
_B = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0)
_E = (
    71 / 57600,
    0.0,
    -71 / 16695,
    71 / 1920,
    -17253 / 339200,
    22 / 525,
    -1 / 40,
)

SAFETY, SHRINK, GROW = 0.9, 0.2, 5.0  # the step controller's factors


class _Stepper:
    """One Dormand-Prince step and the region's signal, for one law and one signal.

    Inputs ``(x, p, h, q)``: the integrated state (positions relative to the region's start,
    the time appended for a law with a clock), the command parameters, the step and the
    signal parameters with the region's lead (:func:`~ccm_opt.sim.replay.segment._signal_q`).
    :meth:`step` gives ``[x1, e, g, g']`` per case (``g, g'`` only with a signal), and
    :meth:`probe` the signal and its rate at a state. A lead ``L`` makes the signal
    ``g + L g'`` and its rate ``g' + L g''``, as the single-case replay's segment does.
    """

    def __init__(self, guidance, signal: str | None, lead: bool) -> None:
        dyn, command, signals = guidance.dynamics, guidance.command, guidance.signals
        nv = dyn.state_size
        nx = nv + _clock(guidance)
        npar, nq = command.input_sizes[1], _signal_layout(signals).size
        self.nx, self.signal = nx, signal
        clock = nx > nv

        def rhs(s, p):
            f = dyn.rhs(s[:nv], command.casadi(_law_state(s, nv, command), p))
            return ca.vertcat(f, 1.0) if clock else f

        xs, ps, qs = ca.SX.sym("x", nx), ca.SX.sym("p", npar), ca.SX.sym("q", nq)
        pair = None
        if signal is not None:
            part = _signal_layout(signals).unpack(qs)
            f = rhs(xs, ps)
            g = signals.named(_law_state(xs, nv, signals), part["law"])[signal]
            gdot = ca.jtimes(g, xs, f)
            if lead:
                gddot = ca.jtimes(gdot, xs, f)
                g, gdot = g + part["lead"] * gdot, gdot + part["lead"] * gddot
            pair = ca.Function("signal", [xs, ps, qs], [ca.vertcat(g, gdot)])
        rows = 2 * nx + (2 if pair is not None else 0)
        self.rows = rows
        tag = f"{dyn.name}_{signal or 'none'}{'_lead' if lead else ''}"

        def step(x, p, h, q):
            k = []
            for i in range(7):
                xi = x
                for j, a in enumerate(_A[i]):
                    if a:
                        xi = xi + (h * a) * k[j]
                k.append(rhs(xi, p))
            x1 = x
            for b, ki in zip(_B, k, strict=True):
                if b:
                    x1 = x1 + (h * b) * ki
            err = 0
            for e, ki in zip(_E, k, strict=True):
                if e:
                    err = err + (h * e) * ki
            outs = [x1, err]
            if pair is not None:
                outs.append(pair(x1, p, q))
            return [ca.vertcat(*outs)]

        ins = [("x", nx), ("p", npar), ("h", 1), ("q", nq)]
        self._step = SymbolicFunction(f"lockstep_{tag}", ins, [("out", (rows, 1))], step)
        self._probe = None
        if pair is not None:

            def probe(x, p, q):
                return [pair(x, p, q)]

            self._probe = SymbolicFunction(
                f"lockprobe_{tag}", [("x", nx), ("p", npar), ("q", nq)], [("out", (2, 1))], probe
            )

    compiled = False

    def compile(self) -> None:
        """Evaluate the step and the probe compiled: built once per machine, in the user's
        cache (:func:`ccm_opt._cache.cached_library`), loaded by every later process; without
        a C compiler they are evaluated by CasADi's virtual machine (with one warning)."""
        if not self.compiled:
            self._step.compile(build=True)
            if self._probe is not None:
                self._probe.compile(build=True)
            self.compiled = True

    def step(self, x, p, h, q) -> np.ndarray:
        """``(n, rows)``: each case's step from the rows of ``x, p, q`` over its own ``h``."""
        n = len(h)
        out = self._step.evaluate(
            np.ascontiguousarray(x).ravel(),
            np.ascontiguousarray(p).ravel(),
            np.ascontiguousarray(h, dtype=float),
            np.ascontiguousarray(q).ravel(),
            n=n,
        )[0]
        return out.reshape(n, self.rows)

    def probe(self, x, p, q) -> np.ndarray:
        """``(n, 2)``: the signal and its rate at the rows of ``x``."""
        n = len(x)
        out = self._probe.evaluate(
            np.ascontiguousarray(x).ravel(),
            np.ascontiguousarray(p).ravel(),
            np.ascontiguousarray(q).ravel(),
            n=n,
        )[0]
        return out.reshape(n, 2)


@functools.lru_cache(maxsize=256)
def _stepper(dynamics, command, signals, clock: bool, signal, lead: bool) -> _Stepper:
    """The stepper of a law's (vehicle model, command, signals, clock), built once."""
    return _Stepper(_LawParts(dynamics, command, signals, clock), signal, lead)


class _LawParts:
    """The members of a law a stepper is built from (the cache key holds them, not the law)."""

    def __init__(self, dynamics, command, signals, clock: bool) -> None:
        self.dynamics, self.command, self.signals, self.clock = dynamics, command, signals, clock


def _stepper_for(guidance, signal, lead: bool) -> _Stepper:
    """The cached stepper of ``guidance``'s parts for a region's ``signal`` and lead."""
    return _stepper(
        guidance.dynamics,
        guidance.command,
        guidance.signals,
        bool(guidance.clock),
        signal,
        bool(lead) and signal is not None,
    )


def _error_norm(err, x0, x1, rtol: float, atol: float) -> np.ndarray:
    """Each row's ``max_j |e_j| / (atol + rtol max(|x0_j|, |x1_j|))`` (module notes)."""
    scale = atol + rtol * np.maximum(np.abs(x0), np.abs(x1))
    return np.max(np.abs(err) / scale, axis=1)


def _next_step(h, err) -> np.ndarray:
    """The controller's next step after steps ``h`` of error norms ``err`` (module notes)."""
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        fac = SAFETY * np.power(err, -0.2)
    fac = np.where(np.isfinite(fac), fac, GROW)
    return h * np.clip(fac, SHRINK, GROW)
