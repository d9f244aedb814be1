"""The smallest sphere enclosing several avoidance spheres, and the clusters that need one.

In clutter, two avoidance spheres of radius ``r_sphere`` whose centres are closer than
``2 r_sphere`` leave no path between them that keeps outside both, so the reactive collision
cone law avoids such a group as one obstacle: the smallest sphere that contains every sphere
of the group. :func:`overlap_clusters` finds the groups (connected components of the overlap
graph), :func:`enclosing_sphere` the sphere of each, exactly.

Both are plain numpy: the enclosing sphere is a combinatorial computation (which balls touch
the result), not a formula to differentiate, so it has no CasADi expression.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from .._validation import positive_array, real_array, real_number
from ..errors import InvalidParameterError

__all__ = ["enclosing_sphere", "overlap_clusters"]

# "Inside" means |x - c_i| + r_i <= R (1 + _INSIDE): the tolerance relative to the result.
_INSIDE = 1e-9
# A support set whose centres span their affine hull with a singular-value ratio below this
# has no well-defined circumsphere (collinear triples, coplanar quadruples): it is skipped.
_DEGENERATE = 1e-10


def _centers(value) -> np.ndarray:
    """``centers`` as a finite float array of shape (N, 3), N >= 1, else raise."""
    what = "an (N, 3) array of numbers, N >= 1"
    arr = real_array("centers", value, what)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 1:
        raise InvalidParameterError("centers", value, f"must be {what}")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError("centers", value, "must be finite (not NaN or inf)")
    return arr


def _candidate_centers(c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Centres of the spheres internally tangent to every support set of 1 to 4 balls.

    For a support set ``T = {0, ..., k-1}`` the centre is ``x = c_0 + y`` with ``y`` in the
    span of ``d_i = c_i - c_0``; tangency ``|x - c_i| = R - r_i`` minus the one of ball 0 is
    linear, ``d_i . y = e_i + g_i R`` with ``e_i = (|d_i|^2 - r_i^2 + r_0^2) / 2`` and
    ``g_i = r_i - r_0``, so ``y = p + q R`` (``p, q`` by the pseudo-inverse of the rows
    ``d_i``), and ``|p + q R|^2 = (R - r_0)^2`` is a quadratic in ``R``. Both roots give a
    candidate; a wrong one only costs a candidate that loses the comparison.
    """
    found = [c]
    for k in range(2, min(4, len(c)) + 1):
        idx = np.array(list(combinations(range(len(c)), k)))
        c0, r0 = c[idx[:, 0]], r[idx[:, 0]]
        d = c[idx[:, 1:]] - c0[:, None, :]
        u, s, vt = np.linalg.svd(d, full_matrices=False)
        keep = s[:, -1] > _DEGENERATE * s[:, 0]
        if not keep.any():
            continue
        c0, r0, d, u, s, vt = c0[keep], r0[keep], d[keep], u[keep], s[keep], vt[keep]
        rk = r[idx[keep, 1:]]
        e = 0.5 * (np.einsum("mij,mij->mi", d, d) - rk**2 + r0[:, None] ** 2)
        g = rk - r0[:, None]
        p = np.einsum("mil,mi->ml", vt, np.einsum("mji,mj->mi", u, e) / s)
        q = np.einsum("mil,mi->ml", vt, np.einsum("mji,mj->mi", u, g) / s)
        a = np.einsum("ml,ml->m", q, q) - 1.0
        b = 2.0 * (np.einsum("ml,ml->m", p, q) + r0)
        cc = np.einsum("ml,ml->m", p, p) - r0**2
        # the stable pair of roots; a double root when rounding makes the discriminant < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            half = -0.5 * (b + np.copysign(np.sqrt(np.maximum(b * b - 4 * a * cc, 0.0)), b))
            for root in (half / a, cc / half):
                ok = np.isfinite(root)
                found.append(c0[ok] + p[ok] + q[ok] * root[ok, None])
    return np.vstack(found)


def _reach(x: np.ndarray, c: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``|x - c_i| + r_i``: the radius a sphere centred at ``x`` needs to contain ball i."""
    return np.sqrt(np.sum((x[..., None, :] - c) ** 2, axis=-1)) + r


def enclosing_sphere(centers, radii) -> tuple[np.ndarray, float]:
    """The smallest sphere containing every one of several spheres (balls), exactly.

    Parameters
    ----------
    centers : array_like, shape (N, 3)
        The spheres' centres [m], N >= 1 (NED, or any Cartesian frame).
    radii : float or array_like, shape (N,)
        Their radii [m], non-negative: one for all (avoidance spheres of one ``r_sphere``)
        or one each.

    Returns
    -------
    center : ndarray, shape (3,)
        The centre of the enclosing sphere [m].
    radius : float
        Its radius [m]: ``max_i |center - c_i| + r_i``, so every sphere is inside it.

    Raises
    ------
    InvalidParameterError
        For ``centers`` that are not a finite (N, 3) array with N >= 1, or ``radii`` that are
        not finite, non-negative and a scalar or of shape (N,).

    Notes
    -----
    The sphere is the minimiser of the convex function ``f(x) = max_i |x - c_i| + r_i``
    (radius ``f(x)``). At the optimum it touches a *support set* of at most 4 balls whose
    centres are affinely independent and whose convex hull holds the centre (0 is in the
    convex hull of the active gradients ``(x - c_i)/|x - c_i|``; Caratheodory keeps an
    affinely independent subset), and it is the sphere internally tangent to those balls,
    ``|x - c_i| = R - r_i``, with ``x`` in their affine hull: a linear system plus one
    quadratic in ``R`` (Fischer and Gaertner, 2004). For equal radii this is the minimal
    enclosing ball of the centres (circumspheres of 1 to 4 points), plus ``r``.

    Algorithm: enumeration of support sets on a growing active set. The active set ``S``
    starts with the ball farthest from the centroid; each round enumerates every support set
    of 1 to 4 balls of ``S``, takes the candidate centre with the least ``max_{i in S}
    |x - c_i| + r_i`` (the exact enclosing sphere of ``S``), and adds the ball that reaches
    farthest outside it, until none is outside by more than 1e-9 of the radius. Support sets
    whose centres are affinely dependent (collinear triples, coplanar quadruples: every
    quadruple when all centres are in a plane) have no circumsphere and are skipped. The
    result is never smaller than the true one (its radius is the ``f`` of its centre) and
    contains every ball. Cost: a round with ``m`` active balls solves ``O(m^4)`` 3x3 problems
    (vectorised) and evaluates ``O(m^5)`` distances; at most ``N`` rounds, each ``O(N)`` for
    the outside test. The active set stays small in practice (at most about 6-8 balls for
    random sets of tens), so the cost is close to linear in ``N``.

    Examples
    --------
    >>> center, radius = enclosing_sphere([[0, 0, 0], [0, 10, 0]], 4.0)
    >>> center.tolist(), radius
    ([0.0, 5.0, 0.0], 9.0)
    """
    c = _centers(centers)
    r = positive_array("radii", radii, allow_zero=True)
    if r.ndim == 0:
        r = np.full(len(c), float(r))
    elif r.shape != (len(c),):
        raise InvalidParameterError(
            "radii", radii, f"must be a number or an array of shape ({len(c)},), one per centre"
        )
    active = [int(np.argmax(_reach(c.mean(axis=0), c, r)))]
    while True:
        cs, rs = c[active], r[active]
        candidates = _candidate_centers(cs, rs)
        need = _reach(candidates, cs, rs).max(axis=1)
        best = int(np.argmin(need))
        center, radius_s = candidates[best], float(need[best])
        reach = _reach(center, c, r)
        worst = int(np.argmax(reach))
        if reach[worst] <= radius_s * (1.0 + _INSIDE) or worst in active:
            return center + 0.0, float(reach[worst])
        active.append(worst)


def overlap_clusters(centers, radius, gap=0.0) -> list[tuple[int, ...]]:
    """Groups of avoidance spheres linked by overlaps: no path between them keeps outside.

    Parameters
    ----------
    centers : array_like, shape (N, 3)
        The avoidance centres [m], N >= 1.
    radius : float
        The avoidance radius ``r_sphere`` [m], non-negative, the same for every sphere.
    gap : float, default 0.0
        Extra clearance [m], non-negative: spheres closer than ``2 radius + gap`` are joined
        too (a passage narrower than ``gap`` counts as closed).

    Returns
    -------
    list of tuple of int
        The connected components of the graph ``i ~ j`` when ``|c_i - c_j| < 2 radius + gap``:
        the indices of each sorted, the components sorted by their smallest index. A sphere
        that overlaps none is a component of its own.

    Raises
    ------
    InvalidParameterError
        For ``centers`` that are not a finite (N, 3) array with N >= 1, or a ``radius`` or
        ``gap`` that is not a finite non-negative number.

    Notes
    -----
    Two spheres of radius ``r`` at distance ``d`` overlap when ``d < 2 r``; the components
    (transitive closure of the overlaps) come from a union-find over the ``N (N - 1) / 2``
    pairs, ``O(N^2)`` distances. Each component with more than one sphere is avoided as its
    :func:`enclosing_sphere`.

    Examples
    --------
    >>> overlap_clusters([[0, 0, 0], [15, 0, 0], [30, 0, 0], [100, 0, 0]], 10.0)
    [(0, 1, 2), (3,)]
    """
    c = _centers(centers)
    radius = real_number("radius", radius, nonneg=True)
    gap = real_number("gap", gap, nonneg=True)
    parent = list(range(len(c)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]  # path halving keeps the trees flat
            i = parent[i]
        return i

    distance = np.sqrt(np.sum((c[:, None, :] - c[None, :, :]) ** 2, axis=-1))
    for i, j in zip(*np.nonzero(np.triu(distance < 2.0 * radius + gap, k=1)), strict=True):
        a, b = root(int(i)), root(int(j))
        if a != b:
            parent[max(a, b)] = min(a, b)
    groups: dict[int, list[int]] = {}
    for i in range(len(c)):
        groups.setdefault(root(i), []).append(i)
    return sorted((tuple(g) for g in groups.values()), key=lambda g: g[0])
