"""Arithmetic on 3-vectors whose numbers do not depend on the machine.

numpy picks the kernels of its reductions and of some of its elementwise functions by machine:
``a @ b`` and ``linalg.norm`` go through the BLAS (OpenBLAS chooses its dot kernel for the CPU
at run time), ``einsum`` sums in the order of its unrolled loops, and on AVX-512 CPUs float64
``sin``, ``cos`` and ``power`` run SIMD kernels whose results differ from the C library's by
an ulp. The last bits of such a result change from one machine to another. Where a law's
decision rests on them (a plan's refinement, a clearance bound compared with ``r_sphere``),
the decision may then change with the machine, and the exported C law, which is held to the
package's law step for step, would be equal on one machine and not on another.

These helpers fix the operations instead. A dot product is ``(a0 b0 + a1 b1) + a2 b2``, the
order of ``dot3`` in the exported C; a norm is its square root; a cross product is numpy's
products and differences written out; sine and cosine are the C library's, called element by
element (as the exported C calls them). Each elementwise operation of numpy is rounded as
IEEE 754 prescribes, whatever its SIMD width, so these give the same bits on every machine
with the same C library, and the same bits as the exported C.
"""

from __future__ import annotations

import math

import numpy as np

__all__: list[str] = []


def _floats(a) -> list:
    """The three components of a vector as Python floats (the same numbers, rounded once)."""
    if type(a) is np.ndarray and a.dtype == np.float64:
        return a.tolist()
    return [float(x) for x in a]


def _dot3(a, b) -> float:
    """``(a0 b0 + a1 b1) + a2 b2`` of two 3-vectors, as the exported C's ``dot3``.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.vector3 import _dot3
    >>> _dot3([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    32.0
    """
    a0, a1, a2 = _floats(a)
    b0, b1, b2 = _floats(b)
    return a0 * b0 + a1 * b1 + a2 * b2


def _norm3(a) -> float:
    """``sqrt(a . a)`` of a 3-vector (:func:`_dot3`), as the exported C's ``norm3``.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.vector3 import _norm3
    >>> _norm3([3.0, 4.0, 12.0])
    13.0
    """
    return math.sqrt(_dot3(a, a))


def _cross3(a, b) -> np.ndarray:
    """The cross product ``a x b`` of two 3-vectors, written out.

    The same products and differences as ``numpy.cross`` (so the same numbers), without its
    dispatch over shapes, which costs some 30 times the arithmetic on one pair of vectors.

    Examples
    --------
    >>> from ccm_opt.sim.guidance.vector3 import _cross3
    >>> _cross3([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]).tolist()
    [0.0, 0.0, 1.0]
    """
    a0, a1, a2 = _floats(a)
    b0, b1, b2 = _floats(b)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _rows_dot3(a, b) -> np.ndarray:
    """:func:`_dot3` of each row of two arrays (N, 3), by columns.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.sim.guidance.vector3 import _rows_dot3
    >>> _rows_dot3(np.array([[1.0, 2.0, 3.0], [0.0, 1.0, 0.0]]), np.ones((2, 3))).tolist()
    [6.0, 1.0]
    """
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def _rows_cross3(a, b) -> np.ndarray:
    """:func:`_cross3` of each row of two arrays (N, 3) (or of a 3-vector with each row of
    the other), by columns: the same products and differences.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.sim.guidance.vector3 import _rows_cross3
    >>> _rows_cross3(np.array([1.0, 0.0, 0.0]), np.array([[0.0, 1.0, 0.0]])).tolist()
    [[0.0, 0.0, 1.0]]
    """
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    a0, a1, a2 = a[:, 0], a[:, 1], a[:, 2]
    b0, b1, b2 = b[:, 0], b[:, 1], b[:, 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=1)


def _cos_sin(angles) -> tuple[np.ndarray, np.ndarray]:
    """Cosine and sine of each angle by the C library (``math.cos``, ``math.sin``).

    Examples
    --------
    >>> import math
    >>> from ccm_opt.sim.guidance.vector3 import _cos_sin
    >>> c, s = _cos_sin([0.0, 0.5])
    >>> c.tolist() == [1.0, math.cos(0.5)] and s.tolist() == [0.0, math.sin(0.5)]
    True
    """
    values = [float(x) for x in np.ravel(angles)]
    n = len(values)
    cos = np.fromiter(map(math.cos, values), float, n)
    return cos, np.fromiter(map(math.sin, values), float, n)
