"""The cubics on one interval (models/hermite.py) against closed forms."""

import casadi as ca
import numpy as np
import pytest

from ccm_opt.models.hermite import (
    hermite_interpolant,
    interval_offset,
    interval_second,
    interval_slope,
)

# a cubic and its derivatives, written out: c0 + c1 x + c2 x**2 + c3 x**3
C = (0.7, -1.3, 0.45, 0.21)


def cubic(x, d=0):
    c0, c1, c2, c3 = C
    return (
        c0 + c1 * x + c2 * x**2 + c3 * x**3,
        c1 + 2 * c2 * x + 3 * c3 * x**2,
        2 * c2 + 6 * c3 * x,
    )[d]


@pytest.mark.parametrize(("a", "h"), [(0.0, 1.0), (-2.0, 0.5), (3.0, 4.0)])
def test_the_interval_cubic_reproduces_a_cubic(a, h):
    s = np.linspace(0.0, h, 11)
    du = cubic(a + h, 2) - cubic(a, 2)
    y0, q0, u0 = cubic(a), cubic(a, 1), cubic(a, 2)
    tol = 1e-13 * (1 + abs(a) + h) ** 3
    assert np.allclose(interval_offset(y0, q0, u0, du, h, s), cubic(a + s), rtol=0, atol=tol)
    assert np.allclose(interval_slope(q0, u0, du, h, s), cubic(a + s, 1), rtol=0, atol=tol)
    assert np.allclose(interval_second(u0, du, h, s), cubic(a + s, 2), rtol=0, atol=tol)


def test_the_interval_slope_and_second_derivative_are_derivatives_of_the_offset():
    # central differences of the offset, of error eps**2 times the next derivative
    y0, q0, u0, du, h = 1.0, 0.3, -0.8, 2.4, 1.5
    s, eps = np.linspace(0.1, 1.4, 9), 1e-4
    off = interval_offset(y0, q0, u0, du, h, s + eps), interval_offset(y0, q0, u0, du, h, s - eps)
    slope = interval_slope(q0, u0, du, h, s)
    assert np.allclose((off[0] - off[1]) / (2 * eps), slope, rtol=0, atol=1e-7)
    ds = interval_slope(q0, u0, du, h, s + eps) - interval_slope(q0, u0, du, h, s - eps)
    assert np.allclose(ds / (2 * eps), interval_second(u0, du, h, s), rtol=0, atol=1e-7)


@pytest.mark.parametrize(("a", "h"), [(0.0, 1.0), (-2.0, 0.5), (3.0, 4.0)])
def test_the_hermite_interpolant_reproduces_a_cubic(a, h):
    s = np.linspace(0.0, 1.0, 11)
    p = hermite_interpolant(cubic(a), cubic(a, 1), cubic(a + h), cubic(a + h, 1), h, s)
    assert np.allclose(p, cubic(a + s * h), rtol=0, atol=1e-13 * (1 + abs(a) + h) ** 3)


def test_the_hermite_interpolant_matches_values_and_slopes_at_both_ends():
    p0, v0, p1, v1, h = (
        np.array([1.0, -2.0]),
        np.array([0.5, 3.0]),
        np.array([4.0, 0.0]),
        np.array([-1.0, 2.0]),
        2.0,
    )
    assert np.array_equal(hermite_interpolant(p0, v0, p1, v1, h, 0.0), p0)
    assert np.array_equal(hermite_interpolant(p0, v0, p1, v1, h, 1.0), p1)
    eps = 1e-6  # one-sided differences in the step's parameter, s h
    start = (hermite_interpolant(p0, v0, p1, v1, h, eps) - p0) / (eps * h)
    end = (p1 - hermite_interpolant(p0, v0, p1, v1, h, 1.0 - eps)) / (eps * h)
    assert np.allclose(start, v0, atol=1e-5) and np.allclose(end, v1, atol=1e-5)


def test_the_cubics_are_casadi_expressions_too():
    y0, q0, u0, du, h, s = (ca.SX.sym(n) for n in ("y0", "q0", "u0", "du", "h", "s"))
    f = ca.Function(
        "f",
        [y0, q0, u0, du, h, s],
        [
            interval_offset(y0, q0, u0, du, h, s),
            interval_slope(q0, u0, du, h, s),
            interval_second(u0, du, h, s),
        ],
    )
    args = (1.0, 0.3, -0.8, 2.4, 1.5, 0.6)
    got = [float(v) for v in f(*args)]
    want = [interval_offset(*args), interval_slope(*args[1:]), interval_second(*args[2:])]
    assert got == pytest.approx(want, rel=1e-15)  # CasADi's powers round on their own
    # the symbolic slope is the derivative of the symbolic offset
    grad = ca.Function(
        "g", [y0, q0, u0, du, h, s], [ca.jacobian(interval_offset(y0, q0, u0, du, h, s), s)]
    )
    assert float(grad(*args)) == pytest.approx(interval_slope(*args[1:]), rel=1e-14)
