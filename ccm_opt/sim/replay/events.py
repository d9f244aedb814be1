"""Event location: one region integrated until its switching signal crosses zero.

Each integrator call returns a whole output grid with the region's signal on it; a sign change
brackets the switch, a cubic Hermite root of the signal places a first guess, and Newton steps
on fresh integrator calls place it to the switch tolerance, not to the output grid. A discrete
guidance loop tests the signal on its own samples only. The law may also stop a region to look
at its obstacles again (:func:`_next_revision`, :func:`_look_again`).
"""

from __future__ import annotations

import math

import numpy as np

from .segment import _LADDER, _clock, _Context, _segment, _shift, _signal_layout, _signal_q

__all__: list[str] = []

_MIN_STEPS = 16  # output steps at least in a region whose end is located as an event
_MIN_PROGRESS = 1e-12  # relative to t_final: the finest output step (far above rounding)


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
    lead = law.lead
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
            sensed = watch.scan(
                run, out, times, hit if hit is not None else last, t_cap, base, ctx
            )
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
    one = _segment(ctx, 1, signal, _signal_layout(ctx.guidance.signals).unpack(qs)["lead"] != 0.0)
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


def _next_revision(guidance, t: float, t_final: float, ctx: _Context) -> float:
    """Where the replay stops a region for the law to look at its obstacle again: the law's
    ``next_revision(t, t_final)``, on a discrete loop the first of its samples at or after it
    (a sampled law acts only there)."""
    when = float(guidance.next_revision(t, t_final))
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
