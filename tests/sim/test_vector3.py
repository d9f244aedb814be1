"""The laws' 3-vector arithmetic: fixed operations, the same bits on every machine.

The premises are built so that another order of the same sums, or another kernel, gives
another number: a sum whose first two terms absorb each other, and angles compared with the C
library's own sine and cosine.
"""

from __future__ import annotations

import ast
import inspect
import math

import numpy as np

from ccm_opt._casadi import columns_call
from ccm_opt.sim.guidance import intruder, planar
from ccm_opt.sim.guidance.vector3 import (
    _cos_sin,
    _cross3,
    _dot3,
    _norm3,
    _rows_cross3,
    _rows_dot3,
)

TINY = 2.0**-53  # half an ulp of 1: 1 + TINY rounds to 1


def test_a_dot_product_sums_in_the_exported_cs_order():
    """``(a0 b0 + a1 b1) + a2 b2``: with a0 b0 = 1, a1 b1 = 2^-53, a2 b2 = -1 that order gives
    0 (1 + 2^-53 rounds to 1), while summing the first and last terms first gives 2^-53."""
    a, b = [1.0, TINY, -1.0], [1.0, 1.0, 1.0]
    assert (1.0 + TINY) + -1.0 == 0.0 and (1.0 + -1.0) + TINY == TINY  # the premise
    assert _dot3(a, b) == 0.0
    rows = _rows_dot3(np.array([a, [-1.0, -TINY, 1.0], [3.0, 4.0, 12.0]]), np.array([b, b, b]))
    assert rows.tolist() == [0.0, 0.0, 19.0]


def test_norm_and_cross_product_are_the_written_out_operations():
    assert _norm3([3.0, 4.0, 12.0]) == 13.0
    assert _norm3([1.0, TINY, 0.0]) == 1.0
    rng = np.random.default_rng(3)
    for _ in range(200):
        a, b = rng.normal(size=3), rng.normal(size=3)
        a0, a1, a2 = a.tolist()
        b0, b1, b2 = b.tolist()
        assert _cross3(a, b).tolist() == [a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0]
        assert _norm3(a) == math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    rows = rng.normal(size=(50, 3))
    crossed = _rows_cross3(rows[0], rows)
    assert all(crossed[i].tolist() == _cross3(rows[0], rows[i]).tolist() for i in range(50))


def test_sine_and_cosine_are_the_c_librarys():
    angles = np.linspace(-20.0, 20.0, 4001)
    cos, sin = _cos_sin(angles)
    assert cos.tolist() == [math.cos(x) for x in angles.tolist()]
    assert sin.tolist() == [math.sin(x) for x in angles.tolist()]
    assert _cos_sin(np.zeros((2, 2)))[0].shape == (4,)


MACHINE_KERNELS = {"einsum", "dot", "cos", "sin", "power", "linalg", "cross", "inner", "vdot"}


def _machine_kernels(function) -> list[str]:
    """The numpy calls and ``@`` products in a function's source whose last bits vary by
    machine (module notes of ``vector3``)."""
    found = []
    for node in ast.walk(ast.parse(inspect.getsource(function).lstrip())):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            found.append(f"@ at line {node.lineno}")
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id == "np"
            and node.attr in MACHINE_KERNELS
        ):
            found.append(f"np.{node.attr} at line {node.lineno}")
    return found


def test_the_plans_compared_with_the_exported_c_use_no_machine_dependent_kernel():
    """The planar law's plan and the intruder planner, which the exported C laws repeat step
    for step, compute their products and trigonometry with the fixed operations alone."""
    functions = [
        planar.plan_about,
        planar.plans_about,
        planar._arcs,
        columns_call,
        intruder._Encounter.__init__,
        intruder._Encounter._geometry,
        intruder._Encounter.candidate,
        intruder._Encounter.least_distance,
        intruder._Encounter._snap,
        intruder._Encounter._geometries,
        intruder._Encounter.candidates,
        intruder._Encounter.least_distances,
        intruder._Encounter._snaps,
        intruder._hermite_lower,
        intruder._hermite_bounds,
        intruder._linspace_rows,
        intruder._squares,
        intruder._grid,
        intruder._scan,
        intruder._search,
        intruder._feasible,
        intruder._sufficient_dd,
    ]
    found = {f.__qualname__: _machine_kernels(f) for f in functions}
    assert {name: calls for name, calls in found.items() if calls} == {}
    # the guard itself sees what it looks for

    def reduced(a, b):
        return np.einsum("i,i", a, b) + a @ b + np.linalg.norm(a)

    assert sorted(call.split(" at ")[0] for call in _machine_kernels(reduced)) == [
        "@",
        "np.einsum",
        "np.linalg",
    ]
