"""The optimal path re-flown: the point mass flies the lateral acceleration the path prescribes.

:func:`~ccm_opt.ocp.driver.optimal_avoidance` checks every solution by flying its command,
``a = V**2 kappa(y'(flown), y''(X))`` (:data:`~ccm_opt.models.kinematics.path_curvature`),
and reports the flight's least distance to the obstacle and where and how it ends.

- :func:`_resimulate`, the reference (Ipopt's path, today's numbers): CVODES in the world
  frame, tolerance 1e-11, 4001 outputs.
- :func:`_resimulate_fast` (fatrop's path): RK4 along the track, its steps ending on the
  mesh's nodes, in one CasADi call (compiled by :func:`compile_reflights` on request), the
  clearance on cubic Hermite samples; it agrees with the reference to about 1e-7 m.
"""

from __future__ import annotations

import functools
import warnings

import casadi as ca
import numpy as np

from .._cache import CacheWarning, cached_library, library_dir
from .._casadi import buffered_call
from ..models.hermite import hermite_interpolant
from ..models.kinematics import path_curvature

__all__ = ["compile_reflights"]


def _resimulate(sol, frame, origin, speed, center, t0):
    """Re-fly the optimal control with CVODES: the point mass of Eqs. 3.2-3.3 under the
    lateral acceleration that the transcribed path prescribes at each along-track position.
    Returns the smallest distance to the obstacle center [m] (``center`` a point, or a
    function of the time after detection for a moving obstacle), the distance of the end point
    from the rejoin point [m] and the end heading's angle to the commanded direction [rad]."""
    x_nodes, dims = sol.x, sol.u.shape[0]
    u_of_x = ca.interpolant("u", "linear", [x_nodes], sol.u.ravel(order="F").tolist())
    state = ca.MX.sym("s", 6)
    pos, vel = state[:3], state[3:]
    f = ca.DM(frame)
    loc_v = f @ vel
    xl = ca.dot(f[0, :].T, pos - ca.DM(origin))
    ddy = ca.vertcat(0, u_of_x(ca.fmin(ca.fmax(xl, 0), x_nodes[-1])), *([0] * (2 - dims)))
    slope = loc_v[1:3] / loc_v[0]  # y'(x) from the current velocity
    curv = path_curvature.named(slope, ddy[1:3])["curvature"]
    acc = f.T @ (speed**2 * curv)
    grid = np.linspace(0.0, sol.duration, 4001)  # dense: the clearance between samples
    ode = {"x": state, "ode": ca.vertcat(vel, acc)}
    opts = {"abstol": 1e-11, "reltol": 1e-11}
    integ = ca.integrator("resim", "cvodes", ode, 0.0, grid[1:], opts)
    v0 = speed * frame[0]
    out = np.asarray(integ(x0=np.concatenate([origin, v0]))["xf"]).T
    path = np.vstack([origin, out[:, :3]])
    if callable(center):  # a moving obstacle: its centre at each time after detection
        center = center(grid)
    distance = float(np.min(np.linalg.norm(path - center, axis=1)))
    end, v_end = out[-1, :3], out[-1, 3:]
    target = origin + x_nodes[-1] * frame[0]
    cosang = np.clip(v_end @ frame[0] / np.linalg.norm(v_end), -1.0, 1.0)
    return distance, float(np.linalg.norm(end - target)), float(np.arccos(cosang))


_REFLIGHT_SUBSTEPS = 10  # RK4 steps per mesh interval, along the track
_REFLIGHT_REFINE = 10  # Hermite samples per step: 4001 clearance samples on 40 intervals


@functools.cache
def _reflight_interval(dims: int) -> ca.Function:
    """One mesh interval of the fast re-flight: :data:`_REFLIGHT_SUBSTEPS` classical RK4 steps
    of the point mass with the along-track position ``X`` as the independent variable.

    The state is ``(t, Y, V_X, V_Y)`` (time, cross-track offsets, velocity in the local
    frame): ``dt/dX = 1 / V_X``, ``dY/dX = V_Y / V_X`` and ``dV/dX = a / V_X`` with ``a = V**2
    kappa`` the lateral acceleration the path prescribes (:data:`path_curvature` of the
    slope flown, ``V_Y / V_X``, and ``y''(X)``, linear on the interval between its nodes'
    values ``u0, u1``). Inputs ``(state, u0, u1, h, V)``; outputs the state at the interval's
    end and at each step's end (a ``(2 + 2 dims, substeps)`` matrix).
    """
    m = 1 + dims
    state, u0, u1 = ca.SX.sym("s", 2 * m), ca.SX.sym("u0", dims), ca.SX.sym("u1", dims)
    h, speed, xi = ca.SX.sym("h"), ca.SX.sym("V"), ca.SX.sym("xi")
    pad = ca.DM.zeros(2 - dims)
    vel = state[m:]
    ddy = u0 + (xi / h) * (u1 - u0)
    curv = path_curvature.named(ca.vertcat(vel[1:] / vel[0], pad), ca.vertcat(ddy, pad))
    acc = speed**2 * curv["curvature"][:m]
    rhs = ca.Function("rhs", [xi, state, u0, u1, h, speed], [ca.vertcat(1, vel[1:], acc) / vel[0]])

    def f(z, s):
        return rhs(z, s, u0, u1, h, speed)

    dz = h / _REFLIGHT_SUBSTEPS
    s, outs = state, []
    for k in range(_REFLIGHT_SUBSTEPS):
        z = k * dz
        k1 = f(z, s)
        k2 = f(z + dz / 2, s + dz / 2 * k1)
        k3 = f(z + dz / 2, s + dz / 2 * k2)
        k4 = f(z + dz, s + dz * k3)
        s = s + dz / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        outs.append(s)
    return ca.Function(
        "reflight_interval", [state, u0, u1, h, speed], [s, ca.horzcat(*outs)]
    ).expand()


def _reflight_library(n: int, dims: int, build: bool):
    """The compiled library of the fast re-flight over ``n`` intervals, from the cache
    (compiled there first with ``build``), or None."""
    name = f"reflight_{n}_{dims}"

    def source() -> str:
        gen = ca.CodeGenerator(name, {"with_header": False})
        gen.add(_reflight_interval(dims).mapaccum(name, n, [0], [0]))
        return gen.dump()

    # the interval's function and the recipe fix the source: a look-up generates none
    key = "\n".join([_reflight_interval(dims).serialize(), name, str(_REFLIGHT_SUBSTEPS)])
    return cached_library(name, source, key=key, build=build)


@functools.cache
def _reflight_integrator(n: int, dims: int) -> ca.Function:
    """The fast re-flight over a mesh of ``n`` intervals: :func:`_reflight_interval` mapped
    with accumulation, one CasADi call for the whole path; the compiled library when the
    cache holds it (:func:`compile_reflights`), which gives the same numbers
    (:data:`ccm_opt._cache.FLAGS`)."""
    name = f"reflight_{n}_{dims}"
    plain = _reflight_interval(dims).mapaccum(name, n, [0], [0])
    lib = _reflight_library(n, dims, False) if library_dir().exists() else None
    if lib is None:
        return plain
    try:
        return ca.external(name, str(lib))
    except RuntimeError as err:
        warnings.warn(
            f"{lib} does not hold {name} ({str(err).splitlines()[-1]}): the "
            "re-flight runs uncompiled",
            CacheWarning,
            stacklevel=2,
        )
        return plain


def compile_reflights(n_intervals: int = 40, spaces: tuple = ("plane", "3d")) -> dict:
    """Compile the fast re-flight and the path curvature once per machine, into the user cache.

    The path curvature is evaluated by the re-flight and on the driver's samples; the
    libraries go to :func:`ccm_opt._cache.cached_library`'s directory.
    :func:`ccm_opt.ocp.stagewise.compile_fatrop_path`, which compiles the whole fast path, calls
    it; nothing is compiled unasked.

    Parameters
    ----------
    n_intervals : int, default 40
        The mesh (``optimal_avoidance``'s default).
    spaces : tuple of {"plane", "3d"}, default both
        The searches to compile for.

    Returns
    -------
    dict
        ``{space: compiled}``: whether each re-flight is compiled (False without a working
        compiler, with a :class:`~ccm_opt._cache.CacheWarning`).

    Examples
    --------
    >>> from ccm_opt.ocp import reflight
    >>> reflight.compile_reflights  # doctest: +ELLIPSIS
    <function compile_reflights at ...>
    """
    path_curvature.compile()
    done = {}
    for space in spaces:
        dims = 1 if space == "plane" else 2
        done[space] = _reflight_library(n_intervals, dims, True) is not None
    _reflight_integrator.cache_clear()  # one built before without the library is dropped
    return done


def _hermite(t, position, velocity, refine: int) -> tuple[np.ndarray, np.ndarray]:
    """Times and positions ``refine`` per step between the outputs ``(t, position,
    velocity)`` of a flight: the cubic Hermite interpolant of each step, whose error is at
    most ``h**4 / 384 max |r''''|`` (``h`` the step). Any parameter serves for the time, the
    velocity being then the derivative with respect to it."""
    times, fine = _hermite_steps(
        t[:-1], np.diff(t), position[:-1], position[1:], velocity[:-1], velocity[1:], refine
    )
    return np.append(times, t[-1]), np.vstack([fine, position[-1]])


def _hermite_steps(t0, h, p0, p1, v0, v1, refine: int) -> tuple[np.ndarray, np.ndarray]:
    """The samples ``s = 0, 1/refine, ...`` of each step's cubic Hermite interpolant (step
    ``j`` from ``t0[j]``, of length ``h[j]``, from ``p0[j]`` to ``p1[j]`` with derivatives
    ``v0[j]`` and ``v1[j]``), step after step."""
    h = h[:, None, None]
    s = (np.arange(refine) / refine)[None, :, None]
    fine = hermite_interpolant(p0[:, None], v0[:, None], p1[:, None], v1[:, None], h, s)
    times = (t0[:, None] + h[:, :, 0] * s[:, :, 0]).ravel()
    return times, fine.reshape(-1, p0.shape[1])


def _resimulate_fast(sol, frame, origin, speed, center, t0):
    """:func:`_resimulate`'s three numbers, by a fixed-step flight along the track.

    The same point mass under the same lateral acceleration, integrated with the along-track
    position as the independent variable (:func:`_reflight_interval`): the RK4 steps end on
    the mesh's nodes, where ``y''`` has its kinks, so that each step is smooth and the method
    keeps its fourth order (the tests check it against the reference CVODES flight). The
    clearance is read on :data:`_REFLIGHT_REFINE` cubic Hermite samples per step (the values
    and their derivatives along the track known at both ends), as dense as
    :func:`_resimulate`'s outputs. The end point is the state at ``X = L`` carried on at its
    velocity to the transcription's duration (a difference of rounding size).
    """
    x_nodes, dims = sol.x, sol.u.shape[0]
    n, length = x_nodes.size - 1, float(x_nodes[-1])
    m = 1 + dims
    start = np.zeros(2 * m)  # (t, Y, V_X, V_Y)
    start[m] = speed
    u = sol.u
    h = np.full(n, x_nodes[1] - x_nodes[0])
    fn = _reflight_integrator(n, dims)
    steps = buffered_call(fn, start, u[:, :-1], u[:, 1:], h, np.full(n, speed))[1]
    states = np.vstack([start, steps.reshape(n * _REFLIGHT_SUBSTEPS, 2 * m)])
    xs = np.linspace(0.0, length, n * _REFLIGHT_SUBSTEPS + 1)
    vx, vy = states[:, m], states[:, m + 1 :]
    value = np.column_stack([states[:, 0], xs, states[:, 1:m]])  # t, X, Y
    slope = np.column_stack([1.0 / vx, np.ones_like(vx), vy / vx[:, None]])
    if callable(center):  # a moving obstacle: its centre at every sample's time
        _, fine = _hermite(xs, value, slope, _REFLIGHT_REFINE)
        squared = _squared_distance(center(fine[:, 0]), fine[:, 1:], frame, origin, m)
        distance = float(np.sqrt(np.min(squared)))
    else:
        distance = _least_distance_static(center, xs, value, slope, frame, origin, m)
    v_end = states[-1, m:]
    end = np.concatenate([[length], states[-1, 1:m]]) + v_end * (sol.duration - states[-1, 0])
    target = np.zeros(m)
    target[0] = length
    cosang = np.clip(v_end[0] / np.linalg.norm(v_end), -1.0, 1.0)
    return distance, float(np.linalg.norm(end - target)), float(np.arccos(cosang))


def _squared_distance(center, path, frame, origin, m: int) -> np.ndarray:
    """Squared distance from each sample of ``path`` (local frame, ``m`` columns) to
    ``center`` (world frame: one point, or one per sample)."""
    local = np.atleast_2d((np.asarray(center, dtype=float) - origin) @ frame.T)
    rel = local[:, :m] - path
    return np.sum(rel**2, axis=1) + np.sum(local[:, m:] ** 2, axis=1)


def _least_distance_static(center, xs, value, slope, frame, origin, m: int) -> float:
    """The least distance of all the Hermite samples of a flight past a point, read only on
    the steps that can hold it.

    On a step of length ``h`` from ``p0`` to ``p1`` with derivatives ``v0, v1``, every sample
    lies within ``B = |p1 - p0| + 4/27 h (|v0| + |v1|)`` of ``p0`` and of ``p1`` (the Hermite
    weights of the derivatives are at most 4/27 in size). A step whose nearer end is farther
    than ``d + B`` from the centre, ``d`` the least distance of the outputs (themselves
    samples), holds no sample nearer than ``d``: the least over the other steps and the
    outputs is the least over all samples, computed sample by sample by the same formula,
    so the same number.
    """
    ends = value[:, 1:]  # X, Y
    d_out = np.sqrt(_squared_distance(center, ends, frame, origin, m))
    h = np.diff(xs)
    size = np.linalg.norm(slope[:, 1:], axis=1)
    reach = np.linalg.norm(np.diff(ends, axis=0), axis=1) + 4.0 / 27.0 * h * (size[:-1] + size[1:])
    best = float(d_out.min())
    near = np.flatnonzero(np.minimum(d_out[:-1], d_out[1:]) - reach <= best)
    _, fine = _hermite_steps(
        xs[near],
        h[near],
        value[near],
        value[near + 1],
        slope[near],
        slope[near + 1],
        _REFLIGHT_REFINE,
    )
    inner = _squared_distance(center, fine[:, 1:], frame, origin, m)
    return min(best, float(np.sqrt(np.min(inner)))) if inner.size else best
