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

A stiff vehicle model (:attr:`~ccm_opt.sim.vehicles.VehicleDynamics.stiff`, a lag of
milliseconds or less) would hold an explicit pair to steps of its time constant (stability,
not accuracy: ``h |lambda|`` below about 3.3). Its cases are stepped instead by RODAS4
(Hairer and Wanner, *Solving Ordinary Differential Equations II*, Sects. IV.7 and VI.3; the
coefficients of Hairer's ``rodas.f``), a linearly implicit (Rosenbrock) method of order 4 with
an embedded order 3, stiffly accurate and L-stable, in its transformed form for the
autonomous system ``x' = f(x)``::

    (I / (h gamma) - J) U_i = f(x0 + sum_{j<i} a_ij U_j) + sum_{j<i} (c_ij / h) U_j,
    i = 1..6,   J = df/dx (x0),   x1 = x0 + sum_{j<6} a_6j U_j + U_6,

whose embedded solution is the sixth stage's argument, so that ``U_6`` is the error
estimate. The matrix is factored once per step (one QR, written out in the compiled
function), the six stages are back-substitutions, and ``f(x1)`` gives the signal's rate. The
controller is the same with the exponent of the embedded order, ``(0.9 / err)^(1/4)``.
An L-stable step damps a lag of any time constant in one step, so the steps are set by the
flight's accuracy alone: ``FirstOrderLag(1e-6)`` flies in as many steps as ``1e-3``.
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

# RODAS4 in the transformed form (module notes): gamma, the stages' a_ij and c_ij (Hairer's
# rodas.f, METH = 1; the sixth stage's a_6j are the fifth's and 1)
_GAMMA = 0.25
_RA = (
    (),
    (1.544,),
    (0.9466785280815826, 0.2557011698983284),
    (3.314825187068521, 2.896124015972201, 0.9986419139977817),
    (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895),
    (1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895, 1.0),
)
_RC = (
    (),
    (-5.6688,),
    (-2.430093356833875, -0.2063599157091915),
    (-0.1073529058151375, -9.594562251023355, -20.47028614809616),
    (7.496443313967647, -10.24680431464352, -33.99990352819905, 11.7089089320616),
    (
        8.083246795921522,
        -7.981132988064893,
        -31.52159432874371,
        16.31930543123136,
        -6.058818238834054,
    ),
)

# the continuous extension of order 4 (Shampine's, as in Hairer's dopri5)
_D = (
    -12715105075 / 11282082432,
    0.0,
    87487479700 / 32700410799,
    -10690763975 / 1880347072,
    701980252875 / 199316789632,
    -1453857185 / 822651844,
    69997945 / 29380423,
)

SAFETY, SHRINK, GROW = 0.9, 0.2, 5.0  # the step controller's factors


def _dopri(rhs, x, h):
    """One Dormand-Prince 5(4) step of ``x' = rhs(x)``: ``(x1, e, dense)``, ``dense`` the
    rows ``h k_1, h k_7, h sum_i d_i k_i`` of its continuous extension (module notes)."""
    k = []
    for i in range(7):
        xi = x
        for j, a in enumerate(_A[i]):
            if a:
                xi = xi + (h * a) * k[j]
        k.append(rhs(xi))
    x1, err, r5 = x, 0, 0
    for b, e, d, ki in zip(_B, _E, _D, k, strict=True):
        if b:
            x1 = x1 + (h * b) * ki
        if e:
            err = err + (h * e) * ki
        if d:
            r5 = r5 + (h * d) * ki
    return x1, err, [h * k[0], h * k[6], r5]


def _rodas(rhs, x, h):
    """One RODAS4 step of ``x' = rhs(x)``: ``(x1, e)``, ``e = U_6`` (module notes)."""
    n = x.shape[0]
    f0 = rhs(x)
    q, r = ca.qr(ca.SX.eye(n) / (h * _GAMMA) - ca.jacobian(f0, x))

    def solve(b):  # (Q R) u = b: R u = Q' b, back-substituted
        y = ca.mtimes(q.T, b)
        u = [None] * n
        for i in reversed(range(n)):
            acc = y[i]
            for j in range(i + 1, n):
                acc = acc - r[i, j] * u[j]
            u[i] = acc / r[i, i]
        return ca.vertcat(*u)

    stages = []
    for i in range(6):
        xi = x
        for j, a in enumerate(_RA[i]):
            xi = xi + a * stages[j]
        b = f0 if i == 0 else rhs(xi)
        for j, c in enumerate(_RC[i]):
            b = b + (c / h) * stages[j]
        stages.append(solve(b))
    return xi + stages[5], stages[5], []


_METHODS = {"dopri5": (_dopri, 0.2), "rodas4": (_rodas, 0.25)}
"""The lockstep pairs: a step ``(rhs, x, h) -> (x1, e, dense rows)`` (no dense rows: the
steps land on every sample) and the controller's exponent."""


def dense_states(x0, x1, dense, theta) -> np.ndarray:
    """The states a fraction ``theta`` of a step into it, from its continuous extension.

    Parameters
    ----------
    x0, x1 : ndarray (m, nx)
        The states at the step's start and end, one row per sample.
    dense : ndarray (m, 3 nx)
        The step's dense rows ``h k_1, h k_7, h sum_i d_i k_i``.
    theta : ndarray (m,)
        Where in the step, in [0, 1].

    Returns
    -------
    ndarray (m, nx)
        ``y0 + th (r2 + (1 - th) (r3 + th (r4 + (1 - th) r5)))`` with ``r2 = y1 - y0``,
        ``r3 = h k_1 - r2``, ``r4 = r2 - h k_7 - r3``: Hermite's cubic through both ends and
        their slopes, corrected to order 4 (Hairer, Norsett and Wanner I, Sect. II.6); the
        samples at ``theta = 1`` are ``x1`` itself.
    """
    nx = x0.shape[1]
    hk1, hk7, r5 = dense[:, :nx], dense[:, nx : 2 * nx], dense[:, 2 * nx :]
    r2 = x1 - x0
    r3 = hk1 - r2
    r4 = r2 - hk7 - r3
    th = theta[:, None]
    out = x0 + th * (r2 + (1 - th) * (r3 + th * (r4 + (1 - th) * r5)))
    return np.where(th == 1.0, x1, out)


class _Stepper:
    """One step of the law's pair and the region's signal, for one law and one signal.

    The pair is Dormand-Prince 5(4), or RODAS4 for a stiff vehicle model (module notes);
    ``exponent`` is its controller's.

    Inputs ``(x, p, h, q)``: the integrated state (positions relative to the region's start,
    the time appended for a law with a clock), the command parameters, the step and the
    signal parameters with the region's lead (:func:`~ccm_opt.sim.replay.segment._signal_q`).
    :meth:`step` gives ``[x1, e, dense, g, g']`` per case (``dense``, the three rows of
    :func:`dense_states`, for Dormand-Prince only; ``g, g'``, from column ``gcol``, only
    with a signal), and :meth:`probe` the signal and its rate at a state. A lead ``L`` makes
    the signal ``g + L g'`` and its rate ``g' + L g''``, as the single-case replay's segment
    does.
    """

    def __init__(self, guidance, signal: str | None, lead: bool) -> None:
        dyn, command, signals = guidance.dynamics, guidance.command, guidance.signals
        method = "rodas4" if dyn.stiff else "dopri5"
        pair_step, self.exponent = _METHODS[method]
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
        self.dense = method == "dopri5"  # its samples come from the continuous extension
        self.gcol = (5 if self.dense else 2) * nx  # the column of the signal
        rows = self.gcol + (2 if pair is not None else 0)
        self.rows = rows
        tag = f"{dyn.name}_{signal or 'none'}{'_lead' if lead else ''}"
        if method != "dopri5":
            tag = f"{method}_{tag}"

        def step(x, p, h, q):
            x1, err, dense = pair_step(lambda s: rhs(s, p), x, h)
            outs = [x1, err, *dense]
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


def _next_step(h, err, exponent: float = 0.2) -> np.ndarray:
    """The controller's next step after steps ``h`` of error norms ``err``: ``h (0.9 /
    err)^exponent`` within its bounds, ``exponent`` the pair's (module notes)."""
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        fac = SAFETY * np.power(err, -exponent)
    fac = np.where(np.isfinite(fac), fac, GROW)
    return h * np.clip(fac, SHRINK, GROW)
