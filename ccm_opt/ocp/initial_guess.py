"""The initial guesses of the transcription: the CCM replay's path, a smooth bump knowing only
the obstacle, or another mesh's solution resampled."""

from __future__ import annotations

import numpy as np

from ..sim.trajectory import Trajectory
from .transcription import path_samples

__all__: list[str] = []


def _ccm_guess(ccm: Trajectory, frame, origin, x_nodes, dims):
    """The CCM path between detection and rejoin, in the local frame, at the mesh nodes."""
    inside = (ccm.region >= 1) & (ccm.region <= 3)
    loc = (ccm.position[inside] - origin) @ frame.T
    vel = ccm.velocity[inside] @ frame.T
    x, keep = np.unique(loc[:, 0], return_index=True)
    y = np.vstack([np.interp(x_nodes, x, loc[keep, 1 + i]) for i in range(dims)])
    q = np.vstack([np.interp(x_nodes, x, vel[keep, 1 + i] / vel[keep, 0]) for i in range(dims)])
    u = np.gradient(q, x_nodes, axis=1)
    return y, q, u


def _cold_guess(obstacle, r_obs, x_nodes, dims):
    """A smooth bump clearing the obstacle on the avoidance side, knowing nothing of CCM."""
    length = x_nodes[-1]
    height = r_obs - min(obstacle[1], 0.0) + 0.1 * r_obs
    shape = np.sin(np.pi * x_nodes / length) ** 2
    slope = np.pi / length * np.sin(2 * np.pi * x_nodes / length)
    curve = 2 * (np.pi / length) ** 2 * np.cos(2 * np.pi * x_nodes / length)
    y, q, u = (np.zeros((dims, x_nodes.size)) for _ in range(3))
    y[0], q[0], u[0] = height * shape, height * slope, height * curve
    return y, q, u


def _resampled(sol, x_nodes):
    """Another mesh's local solution (``x``, ``y``, ``q``, ``u``) at the nodes ``x_nodes``: the
    guess of a companion mesh (:func:`optimal_avoidance`, Notes), read on its exact cubics."""
    xs, ys, qs, us = path_samples(sol, per_interval=8)
    return tuple(np.vstack([np.interp(x_nodes, xs, row) for row in a]) for a in (ys, qs, us))
