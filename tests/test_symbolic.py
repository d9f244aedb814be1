"""The numeric face of SymbolicFunction: numpy broadcasting over one CasADi function.

Every numeric call must give what the CasADi function itself gives on ``DM`` arguments, so the
reference values here come from ``.casadi`` called element by element, never from the numeric
call under test.
"""

import casadi as ca
import numpy as np
import pytest

from ccm_opt import InvalidParameterError
from ccm_opt._casadi import SymbolicFunction, symbolic
from ccm_opt.models.geometry import r2
from ccm_opt.models.kinematics import heading_elevation, range_rate, rotation_heading, velocity_ned

# One CasADi evaluation against another of the same expression: only the order of the
# floating-point operations may differ (map vs. a single call), so a few ulps.
RTOL = 1e-14


@symbolic(["a", "b", ("w", 3)], ["s", ("m", (3, 3)), ("col", (3, 1))], defaults={"b": 2.0})
def toy(a, b, w):
    """A toy function with scalar, matrix and vector outputs."""
    return a * b, a * ca.DM.eye(3) + b * (w @ w.T), a * w + b


def _dm(value):
    return ca.DM(np.asarray(value, dtype=float))


def _reference(func, *args):
    """Evaluate ``func.casadi`` case by case on DM arguments, looping over the broadcast shape.

    ``args`` are already broadcast to a common leading shape (vector inputs carry a trailing 3).
    """
    sizes = func.input_sizes
    lead = args[0].shape[:-1] if sizes[0] > 1 else args[0].shape
    outs = []
    for idx in np.ndindex(*lead):
        res = func.casadi(*[_dm(a[idx]) for a in args])
        res = [res] if len(func.output_names) == 1 else res
        outs.append([np.asarray(r) for r in res])
    return outs


# ---------------------------------------------------------------------------------------------
# broadcasting and agreement with .casadi


@pytest.mark.parametrize(
    ("dd_shape", "rs_shape", "h_shape"),
    [((), (), ()), ((5,), (), ()), ((2, 3), (3,), ()), ((2, 1), (1, 4), (2, 4)), ((0,), (), ())],
)
def test_scalar_inputs_broadcast_like_numpy(dd_shape, rs_shape, h_shape):
    rng = np.random.default_rng(1)
    dd = rng.uniform(200, 400, dd_shape)
    rs = rng.uniform(50, 150, rs_shape)
    h = rng.uniform(0, 40, h_shape)
    out = r2(dd, rs, h)
    shape = np.broadcast_shapes(dd_shape, rs_shape, h_shape)
    if shape == ():
        assert isinstance(out, float)
    else:
        assert isinstance(out, np.ndarray)
        assert out.shape == shape
    args = np.broadcast_arrays(dd, rs, h)
    ref = _reference(r2, *args)
    expected = np.array([r[0].item() for r in ref]).reshape(shape)
    np.testing.assert_allclose(out, expected, rtol=RTOL)


@pytest.mark.parametrize("shape", [(), (4,), (2, 3)])
def test_matrix_output_has_trailing_3x3(shape):
    chi = np.random.default_rng(2).uniform(-np.pi, np.pi, shape)
    out = rotation_heading(chi)
    assert out.shape == (*shape, 3, 3)
    ref = _reference(rotation_heading, np.asarray(chi))
    expected = np.array([r[0] for r in ref]).reshape((*shape, 3, 3))
    np.testing.assert_allclose(out, expected, rtol=RTOL, atol=1e-15)


@pytest.mark.parametrize(
    ("v_shape", "chi_shape", "gamma_shape"),
    [((), (), ()), ((3,), (), ()), ((2, 1), (1, 3), ()), ((), (4,), (4,))],
)
def test_vector_output_has_trailing_3(v_shape, chi_shape, gamma_shape):
    rng = np.random.default_rng(3)
    v = rng.uniform(10, 100, v_shape)
    chi = rng.uniform(-np.pi, np.pi, chi_shape)
    gamma = rng.uniform(-1.5, 1.5, gamma_shape)
    out = velocity_ned(v, chi, gamma)
    shape = np.broadcast_shapes(v_shape, chi_shape, gamma_shape)
    assert out.shape == (*shape, 3)
    ref = _reference(velocity_ned, *np.broadcast_arrays(v, chi, gamma))
    expected = np.array([r[0].ravel() for r in ref]).reshape((*shape, 3))
    np.testing.assert_allclose(out, expected, rtol=RTOL, atol=1e-13)


@pytest.mark.parametrize(
    ("pos_shape", "vel_shape", "obs_shape"),
    [((3,), (3,), (3,)), ((5, 3), (3,), (3,)), ((2, 1, 3), (1, 4, 3), (3,))],
)
def test_vector_inputs_broadcast_over_leading_dims(pos_shape, vel_shape, obs_shape):
    rng = np.random.default_rng(4)
    pos = rng.normal(0, 100, pos_shape)
    vel = rng.normal(0, 30, vel_shape)
    obs = rng.normal(500, 100, obs_shape)
    out = range_rate(pos, vel, obs)
    lead = np.broadcast_shapes(pos_shape[:-1], vel_shape[:-1], obs_shape[:-1])
    if lead == ():
        assert isinstance(out, float)
    else:
        assert out.shape == lead
    full = [np.broadcast_to(a, (*lead, 3)) for a in (pos, vel, obs)]
    ref = _reference(range_rate, *full)
    expected = np.array([r[0].item() for r in ref]).reshape(lead)
    np.testing.assert_allclose(out, expected, rtol=RTOL)


def test_several_outputs_come_back_as_a_tuple_in_declared_order():
    vel = np.array([[30.0, 30.0, 0.0], [0.0, 10.0, -10.0]])
    out = heading_elevation(vel)
    assert isinstance(out, tuple)
    assert len(out) == 2
    for k in range(2):
        chi, gamma = heading_elevation.casadi(_dm(vel[k]))
        assert out[0][k] == pytest.approx(float(chi), rel=RTOL)
        assert out[1][k] == pytest.approx(float(gamma), rel=RTOL)


def test_mixed_outputs_and_defaults():
    a = np.array([1.0, 2.0, 3.0])
    w = np.array([1.0, -2.0, 0.5])
    s, m, col = toy(a, w=w)  # b takes its default, 2
    assert s.shape == (3,)
    assert m.shape == (3, 3, 3)
    assert col.shape == (3, 3)
    np.testing.assert_allclose(s, 2.0 * a, rtol=RTOL)
    for k in range(3):
        np.testing.assert_allclose(m[k], a[k] * np.eye(3) + 2.0 * np.outer(w, w), rtol=RTOL)
        np.testing.assert_allclose(col[k], a[k] * w + 2.0, rtol=RTOL)
    # an explicit value overrides the default, positionally or by keyword
    assert toy(1.0, 5.0, w)[0] == 5.0
    assert toy(a=1.0, b=5.0, w=w)[0] == 5.0


def test_default_offset_equals_explicit_zero():
    assert r2(300.0, 157.0) == r2(300.0, 157.0, 0.0)
    assert r2(300.0, 157.0) == r2(detection_distance=300.0, r_sphere=157.0)


def test_scalar_results_are_python_floats_and_not_negative_zero():
    out = rotation_heading(0.0)
    assert out.shape == (3, 3)
    # -sin(0) would print as -0.0; the wrapper normalizes it
    assert not np.signbit(out).any()
    assert type(r2(75.0, 50.0)) is float


def test_empty_batch_keeps_output_dims():
    assert r2(np.zeros(0), 1.0).shape == (0,)
    assert rotation_heading(np.zeros(0)).shape == (0, 3, 3)
    assert velocity_ned(np.zeros(0), 0.0, 0.0).shape == (0, 3)


def test_the_casadi_face_is_a_casadi_function():
    assert isinstance(r2.casadi, ca.Function)
    assert r2.casadi.name_in() == ["detection_distance", "r_sphere", "offset"]
    assert r2.casadi.name_out() == ["r2"]
    assert r2.casadi is r2.casadi  # built once
    # usable symbolically: differentiate Eq. 4.8's solution, dR2/dRs = -(dd^2 + Rs^2)/(2 Rs^2)
    rs = ca.SX.sym("rs")
    grad = ca.Function("g", [rs], [ca.gradient(r2.casadi(300.0, rs, 0.0), rs)])
    assert float(grad(157.0)) == pytest.approx(-(300.0**2 + 157.0**2) / (2 * 157.0**2), rel=1e-14)


def test_repr_names_inputs_and_outputs():
    text = repr(heading_elevation)
    assert "heading_elevation(velocity)" in text
    assert "heading, elevation" in text


def test_direct_construction():
    f = SymbolicFunction("double", [("x", 1)], [("y", (1, 1))], lambda x: [2 * x], doc="Twice.")
    assert f(np.arange(3.0)).tolist() == [0.0, 2.0, 4.0]
    assert f.__doc__ == "Twice."


def test_input_checks_run_before_any_evaluation():
    calls = []

    def nonneg(name, arr):
        calls.append(name)
        if np.any(arr < 0):
            raise InvalidParameterError(name, float(arr.min()), "must be non-negative")

    @symbolic(["x", "limit"], ["y"], defaults={"limit": 1.0}, checks={"limit": nonneg})
    def clipped(x, limit):
        """A clip of x at limit."""
        return ca.fmin(x, limit)

    assert clipped(np.array([0.5, 2.0])).tolist() == [0.5, 1.0]  # the default is checked too
    assert calls == ["limit"]
    with pytest.raises(InvalidParameterError, match=r"limit=-2\.0"):
        clipped([0.5, 2.0], [1.0, -2.0])
    assert clipped.casadi(3.0, -1.0) == -1.0  # the symbolic face is not checked


# ---------------------------------------------------------------------------------------------
# errors


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: r2(300.0, 157.0, bogus=1.0), "unexpected keyword argument 'bogus'"),
        (lambda: r2(300.0), "missing required argument 'r_sphere'"),
        (lambda: r2(r_sphere=157.0), "missing required argument 'detection_distance'"),
        (lambda: r2(300.0, 157.0, 0.0, 1.0), "takes at most 3 arguments"),
        (lambda: r2(300.0, 157.0, detection_distance=300.0), "multiple values"),
    ],
)
def test_bad_signatures_raise_type_error(call, message):
    # Python's convention for a call that does not fit the signature
    with pytest.raises(TypeError, match=message):
        call()


@pytest.mark.parametrize(
    ("call", "parameter"),
    [
        (lambda: range_rate([0.0, 0.0], [1.0, 0.0, 0.0], [5.0, 0.0, 0.0]), "position"),
        (lambda: range_rate(np.zeros((4, 2)), np.zeros(3), np.ones(3)), "position"),
        (lambda: heading_elevation(30.0), "velocity"),
        (lambda: r2(np.ones(3), np.ones(4)), "shapes"),
        (lambda: range_rate(np.zeros((2, 3)), np.ones((5, 3)), np.ones(3)), "shapes"),
        (lambda: velocity_ned(np.ones((2, 3)), np.ones(2), 0.0), "shapes"),
    ],
)
def test_bad_values_raise_invalid_parameter(call, parameter):
    with pytest.raises(InvalidParameterError) as info:
        call()
    assert isinstance(info.value, ValueError)
    assert info.value.parameter == parameter
    assert parameter in str(info.value)


def test_buffered_call_gives_the_numbers_of_the_plain_call():
    from ccm_opt._casadi import buffered_call, buffered_stats

    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2, 2)
    f = ca.Function("f", [x, p], [ca.sin(x) * p[0, 1], ca.mtimes(p, x[:2])])
    rng = np.random.default_rng(3)
    for _ in range(3):  # the same thread's buffer, reused
        xv, pv = rng.normal(size=3), rng.normal(size=(2, 2))
        plain = [np.asarray(v).ravel(order="F") for v in f(xv, pv)]
        for got, want in zip(buffered_call(f, xv, pv), plain, strict=True):
            assert np.array_equal(got, want)
    # a solver's statistics through its buffer
    y = ca.SX.sym("y")
    quiet = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    solver = ca.nlpsol("s", "ipopt", {"x": y, "f": (y - 2) ** 2}, quiet)
    out = dict(
        zip(solver.name_out(), buffered_call(solver, 0, [], -10, 10, [], [], 0, []), strict=True)
    )
    assert out["x"][0] == pytest.approx(2.0) and buffered_stats(solver)["success"]


def test_compiled_calls_are_cut_into_the_cheapest_blocks():
    """Every call is covered, by the library's block sizes, at the least cost of calls and
    padding: against every other cover of the rest after the largest blocks."""
    from ccm_opt._casadi import BLOCK_CALL_COST, COMPILED_BLOCKS, _blocks

    def cost(blocks):
        return len(blocks) * BLOCK_CALL_COST + sum(blocks)

    top, sizes = COMPILED_BLOCKS[0], COMPILED_BLOCKS[1:]
    for n in [1, 3, 4, 5, 17, 63, 65, 100, 250, 257, 700, 1000, 1023, 1024, 1025, 1300, 4097]:
        blocks = _blocks(n)
        assert sum(blocks) >= n and set(blocks) <= set(COMPILED_BLOCKS)
        assert blocks == sorted(blocks, reverse=True)
        assert blocks.count(top) >= n // top
        rest = n % top
        best = cost([top]) if rest else 0  # one more of the largest covers any rest
        for a in range(rest // sizes[0] + 2):
            for b in range(rest // sizes[1] + 2):
                for c in range(rest // sizes[2] + 2):
                    left = rest - a * sizes[0] - b * sizes[1] - c * sizes[2]
                    d = max(0, -(-left // sizes[3]))
                    cover = [sizes[0]] * a + [sizes[1]] * b + [sizes[2]] * c + [sizes[3]] * d
                    best = min(best, cost(cover))
        assert cost(blocks[n // top :]) == best, n
