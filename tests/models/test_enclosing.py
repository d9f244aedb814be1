"""The smallest enclosing sphere of spheres and the overlap clusters: closed forms, a convex
solver from several starts, an optimality certificate, and the input checks."""

import numpy as np
import pytest
from scipy.optimize import minimize, nnls

from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.enclosing import enclosing_sphere, overlap_clusters

INSIDE = 1e-9  # the tolerance the function promises, relative to the result radius


def reach(x, centers, radii):
    """``|x - c_i| + r_i`` for every ball: the radius a sphere at ``x`` needs for each."""
    centers = np.asarray(centers, float)
    return np.linalg.norm(centers - x, axis=1) + np.broadcast_to(radii, len(centers))


def assert_contains_all(center, radius, centers, radii):
    assert center.shape == (3,)
    assert isinstance(radius, float)
    assert np.all(reach(center, centers, radii) <= radius * (1 + INSIDE) + 1e-300)


def brute_force(centers, radii):
    """min_x max_i |x - c_i| + r_i by SLSQP on the epigraph form, from several starts.

    Variables ``(x, t)``: minimise ``t`` subject to ``t >= r_i`` and
    ``(t - r_i)^2 >= |x - c_i|^2`` (a smooth form of ``t >= |x - c_i| + r_i``); the feasible
    set is convex, so every start should reach the one optimum. Returns the least radius
    ``max_i |x - c_i| + r_i`` over the solutions, a feasible value whatever the solver says.
    """
    c = np.asarray(centers, float)
    r = np.broadcast_to(np.asarray(radii, float), len(c))
    far = np.argmax(np.linalg.norm(c - c[0], axis=1))
    starts = [c.mean(axis=0), c[0], c[-1], 0.5 * (c[0] + c[far])]

    def cons(z):
        x, t = z[:3], z[3]
        return np.concatenate([t - r, (t - r) ** 2 - np.sum((x - c) ** 2, axis=1)])

    def cons_jac(z):
        x, t = z[:3], z[3]
        top = np.hstack([np.zeros((len(c), 3)), np.ones((len(c), 1))])
        bottom = np.hstack([-2 * (x - c), 2 * (t - r)[:, None]])
        return np.vstack([top, bottom])

    best = np.inf
    for x0 in starts:
        z0 = np.append(x0, reach(x0, c, r).max() * 1.01)
        sol = minimize(
            lambda z: z[3],
            z0,
            jac=lambda z: np.array([0.0, 0.0, 0.0, 1.0]),
            constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
            method="SLSQP",
            options={"ftol": 1e-14, "maxiter": 1000},
        )
        best = min(best, reach(sol.x[:3], c, r).max())
    return best


def optimality_residual(center, radius, centers, radii):
    """How far 0 is from the convex hull of the touching balls' outward normals.

    The KKT condition of min_x max_i |x - c_i| + r_i: with ``u_i = (x - c_i)/|x - c_i|`` for
    the balls that touch the sphere, ``sum mu_i u_i = 0`` with ``mu >= 0, sum mu_i = 1``.
    A ball whose centre is the sphere's centre makes the sphere that ball (trivially optimal).
    """
    c = np.asarray(centers, float)
    r = np.broadcast_to(np.asarray(radii, float), len(c))
    offset = center - c
    dist = np.linalg.norm(offset, axis=1)
    touching = reach(center, c, r) >= radius * (1 - 1e-7)
    if np.any(touching & (dist <= 1e-12 * max(radius, 1.0))):
        return 0.0
    normals = offset[touching] / dist[touching, None]
    a = np.vstack([normals.T, np.ones(len(normals))])
    return nnls(a, np.array([0.0, 0.0, 0.0, 1.0]))[1]


# --- closed forms ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("a", "b", "r"),
    [
        ([0, 0, 0], [10, 0, 0], 4.0),
        ([1e4, -2e3, 150], [1e4 + 30, -2e3 + 40, 150], 25.0),
        ([3, 4, 5], [-1, 2, 9], 0.0),
        ([0, 0, 0], [0, 0, 0], 7.5),
    ],
)
def test_two_equal_spheres(a, b, r):
    a, b = np.array(a, float), np.array(b, float)
    center, radius = enclosing_sphere([a, b], r)
    d = np.linalg.norm(b - a)
    np.testing.assert_allclose(center, 0.5 * (a + b), rtol=0, atol=1e-9 * max(1, d))
    assert radius == pytest.approx(d / 2 + r, rel=1e-12)


@pytest.mark.parametrize("r", [0.0, 3.0])
def test_one_sphere(r):
    center, radius = enclosing_sphere([[5.0, -2.0, 100.0]], r)
    assert center.tolist() == [5.0, -2.0, 100.0]
    assert radius == r


def test_coincident_centres():
    center, radius = enclosing_sphere([[1.0, 2.0, 3.0]] * 4, [1.0, 4.0, 2.0, 0.5])
    assert center.tolist() == [1.0, 2.0, 3.0]
    assert radius == 4.0


@pytest.mark.parametrize("direction", [[1, 0, 0], [0, 0, 1], [1, 2, -2]])
def test_three_collinear_equal(direction):
    u = np.array(direction, float) / np.linalg.norm(direction)
    origin = np.array([100.0, -50.0, 20.0])
    centers = origin + np.outer([0.0, 1.0, 5.0], u)
    center, radius = enclosing_sphere(centers, 2.0)
    np.testing.assert_allclose(center, origin + 2.5 * u, atol=1e-12)
    assert radius == pytest.approx(2.5 + 2.0, rel=1e-12)


def test_collinear_unequal_is_the_covering_interval():
    # on a line the balls cover [min(s_i - r_i), max(s_i + r_i)]: the sphere is its midpoint
    u = np.array([2.0, -1.0, 2.0]) / 3.0
    s = np.array([0.0, 3.0, 4.0, 9.0, 10.0])
    r = np.array([2.0, 6.0, 1.0, 0.5, 1.5])
    lo, hi = np.min(s - r), np.max(s + r)
    center, radius = enclosing_sphere(np.outer(s, u), r)
    np.testing.assert_allclose(center, 0.5 * (lo + hi) * u, atol=1e-12)
    assert radius == pytest.approx(0.5 * (hi - lo), rel=1e-12)


@pytest.mark.parametrize(
    ("normal", "offset"),
    [([0, 0, 1], [0, 0, 0]), ([0, 0, 1], [1e4, -3e3, 120]), ([1, 1, 1], [5, 5, 5])],
)
def test_equilateral_triangle(normal, offset):
    d, r = 30.0, 10.0
    n = np.array(normal, float) / np.linalg.norm(normal)
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    angles = np.array([0.0, 2.0, 4.0]) * np.pi / 3
    rho = d / np.sqrt(3)
    centers = np.asarray(offset, float) + rho * (
        np.outer(np.cos(angles), e1) + np.outer(np.sin(angles), e2)
    )
    center, radius = enclosing_sphere(centers, r)
    np.testing.assert_allclose(center, centers.mean(axis=0), rtol=0, atol=1e-9)
    assert radius == pytest.approx(d / np.sqrt(3) + r, rel=1e-12)


def test_obtuse_triangle_is_held_by_its_longest_side():
    centers = [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [5.0, 1.0, 0.0]]
    center, radius = enclosing_sphere(centers, 1.0)
    np.testing.assert_allclose(center, [5.0, 0.0, 0.0], atol=1e-12)
    assert radius == pytest.approx(6.0, rel=1e-12)


@pytest.mark.parametrize("r", [0.0, 5.0])
def test_regular_tetrahedron(r):
    # vertices of a cube's alternate corners: edge 2 sqrt(2), circumradius sqrt(3)
    corners = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    scale, origin = 40.0, np.array([200.0, -100.0, 50.0])
    center, radius = enclosing_sphere(origin + scale * corners, r)
    edge = scale * 2 * np.sqrt(2)
    np.testing.assert_allclose(center, origin, rtol=0, atol=1e-9)
    assert radius == pytest.approx(edge * np.sqrt(6) / 4 + r, rel=1e-12)


def test_tetrahedron_with_a_centre_inside():
    corners = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], float)
    centers = np.vstack([corners, [[0.1, 0.2, -0.3]]])
    center, radius = enclosing_sphere(centers, 0.5)
    np.testing.assert_allclose(center, 0.0, atol=1e-12)
    assert radius == pytest.approx(np.sqrt(3) + 0.5, rel=1e-12)


def test_two_unequal_balls():
    # not nested: the sphere spans the far ends, R = (d + r1 + r2) / 2 on the line of centres
    c1, c2, r1, r2 = np.array([0.0, 0, 0]), np.array([0.0, 12, 5]), 3.0, 7.0
    d = np.linalg.norm(c2 - c1)
    big = (d + r1 + r2) / 2
    center, radius = enclosing_sphere([c1, c2], [r1, r2])
    np.testing.assert_allclose(center, c1 + (big - r1) * (c2 - c1) / d, atol=1e-12)
    assert radius == pytest.approx(big, rel=1e-12)


@pytest.mark.parametrize("extra", [0, 1, 3])
def test_a_ball_inside_another_is_the_big_ball(extra):
    big_center, big_radius = np.array([10.0, 20.0, -5.0]), 50.0
    rng = np.random.default_rng(extra)
    small = np.vstack([[13.0, 20.0, -5.0], big_center + rng.uniform(-15, 15, (extra, 3))])
    centers = np.vstack([small, big_center])
    radii = np.append(rng.uniform(1.0, 20.0, len(small)), big_radius)
    center, radius = enclosing_sphere(centers, radii)
    np.testing.assert_allclose(center, big_center, atol=1e-12)
    assert radius == pytest.approx(big_radius, rel=1e-12)


def test_square_in_a_plane():
    # the common case of avoidance spheres at one altitude: every quadruple is coplanar
    centers = [[0.0, 0.0, -100.0], [20.0, 0.0, -100.0], [20.0, 20.0, -100.0], [0.0, 20.0, -100.0]]
    center, radius = enclosing_sphere(centers, 10.0)
    np.testing.assert_allclose(center, [10.0, 10.0, -100.0], atol=1e-12)
    assert radius == pytest.approx(10 * np.sqrt(2) + 10.0, rel=1e-12)


# --- random sets against a convex solver and the KKT condition -------------------------------


def random_set(seed, kind):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 13))
    centers = rng.normal(scale=100.0, size=(n, 3)) + rng.uniform(-1e3, 1e3, 3)
    if kind == "plane":
        centers[:, 2] = -120.0
    elif kind == "line":
        centers = centers[:1] + np.outer(rng.normal(scale=100.0, size=n), rng.normal(size=3))
    radii = rng.uniform(0.0, 60.0, n) if seed % 2 else float(rng.uniform(0.0, 60.0))
    return centers, radii


@pytest.mark.parametrize("kind", ["space", "plane", "line"])
@pytest.mark.parametrize("seed", range(12))
def test_random_sets(seed, kind):
    centers, radii = random_set(seed, kind)
    center, radius = enclosing_sphere(centers, radii)
    assert_contains_all(center, radius, centers, radii)
    assert radius <= brute_force(centers, radii) * (1 + 1e-6)
    assert optimality_residual(center, radius, centers, radii) < 1e-6


def test_many_spheres_stay_fast_and_optimal():
    rng = np.random.default_rng(7)
    centers = rng.normal(scale=300.0, size=(500, 3))
    radii = rng.uniform(10.0, 80.0, 500)
    center, radius = enclosing_sphere(centers, radii)
    assert_contains_all(center, radius, centers, radii)
    assert optimality_residual(center, radius, centers, radii) < 1e-6


def test_order_does_not_matter():
    centers, radii = random_set(5, "space")
    center, radius = enclosing_sphere(centers, radii)
    order = np.random.default_rng(0).permutation(len(centers))
    center2, radius2 = enclosing_sphere(centers[order], np.asarray(radii)[order])
    np.testing.assert_allclose(center2, center, atol=1e-9 * radius)
    assert radius2 == pytest.approx(radius, rel=1e-12)


# --- clusters --------------------------------------------------------------------------------


def test_chain_of_three_and_one_far():
    centers = [[0, 0, 0], [15, 0, 0], [30, 0, 0], [100, 0, 0]]
    assert overlap_clusters(centers, 10.0) == [(0, 1, 2), (3,)]


def test_components_are_sorted_by_their_smallest_index():
    centers = [[100, 0, 0], [0, 0, 0], [115, 0, 0], [15, 0, 0], [500, 0, 0], [50, 50, 0]]
    assert overlap_clusters(centers, 10.0) == [(0, 2), (1, 3), (4,), (5,)]


def test_touching_spheres_are_not_joined():
    # |c_i - c_j| < 2 r is strict: spheres that just touch leave the tangent point open
    assert overlap_clusters([[0, 0, 0], [20, 0, 0]], 10.0) == [(0,), (1,)]
    assert overlap_clusters([[0, 0, 0], [19.999, 0, 0]], 10.0) == [(0, 1)]


def test_gap_closes_narrow_passages():
    centers = [[0, 0, 0], [25, 0, 0], [50, 0, 0], [90, 0, 0]]
    assert overlap_clusters(centers, 10.0) == [(0,), (1,), (2,), (3,)]
    assert overlap_clusters(centers, 10.0, gap=5.0) == [(0,), (1,), (2,), (3,)]
    assert overlap_clusters(centers, 10.0, gap=5.5) == [(0, 1, 2), (3,)]
    assert overlap_clusters(centers, 10.0, gap=20.5) == [(0, 1, 2, 3)]


def test_clusters_match_a_graph_search():
    rng = np.random.default_rng(3)
    centers = rng.uniform(0, 200, (40, 3))
    centers[:, 2] = 0.0
    radius = 12.0
    linked = np.linalg.norm(centers[:, None] - centers[None], axis=-1) < 2 * radius
    seen, expected = set(), []
    for start in range(len(centers)):  # depth-first search, independent of union-find
        if start in seen:
            continue
        stack, component = [start], set()
        while stack:
            i = stack.pop()
            if i not in component:
                component.add(i)
                stack.extend(int(j) for j in np.nonzero(linked[i])[0])
        seen |= component
        expected.append(tuple(sorted(component)))
    found = overlap_clusters(centers, radius)
    assert found == expected
    assert any(len(g) > 2 for g in found) and any(len(g) == 1 for g in found)


def test_one_centre_is_one_cluster():
    assert overlap_clusters([[1.0, 2.0, 3.0]], 0.0) == [(0,)]


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("centers", "radii", "name"),
    [
        ([[0, 0]], 1.0, "centers"),
        ([0, 0, 0], 1.0, "centers"),
        ([], 1.0, "centers"),
        (np.zeros((0, 3)), 1.0, "centers"),
        ([[0, 0, np.nan]], 1.0, "centers"),
        ([[0, 0, np.inf]], 1.0, "centers"),
        ([[True, 0, 0]], 1.0, "centers"),
        ("origin", 1.0, "centers"),
        ([[0, 0, 0]], -1.0, "radii"),
        ([[0, 0, 0]], np.nan, "radii"),
        ([[0, 0, 0]], np.inf, "radii"),
        ([[0, 0, 0]], [1.0, 2.0], "radii"),
        ([[0, 0, 0], [1, 0, 0]], [[1.0, 2.0]], "radii"),
        ([[0, 0, 0]], "1", "radii"),
        ([[0, 0, 0]], None, "radii"),
    ],
)
def test_enclosing_sphere_rejects(centers, radii, name):
    with pytest.raises(InvalidParameterError) as err:
        enclosing_sphere(centers, radii)
    assert err.value.parameter == name


@pytest.mark.parametrize(
    ("centers", "radius", "gap", "name"),
    [
        ([[0, 0]], 1.0, 0.0, "centers"),
        ([[np.nan, 0, 0]], 1.0, 0.0, "centers"),
        ([[0, 0, 0]], -1.0, 0.0, "radius"),
        ([[0, 0, 0]], np.inf, 0.0, "radius"),
        ([[0, 0, 0]], [1.0], 0.0, "radius"),
        ([[0, 0, 0]], 1.0, -0.5, "gap"),
        ([[0, 0, 0]], 1.0, np.nan, "gap"),
        ([[0, 0, 0]], 1.0, "wide", "gap"),
    ],
)
def test_overlap_clusters_rejects(centers, radius, gap, name):
    with pytest.raises(InvalidParameterError) as err:
        overlap_clusters(centers, radius, gap)
    assert err.value.parameter == name
