"""One CasADi function, two faces: symbolic for the solvers, broadcasting numpy for users.

Every formula of the thesis is written once, as a CasADi SX expression inside a
:class:`SymbolicFunction`. The solvers and the simulator call :attr:`SymbolicFunction.casadi`
with symbols; users call the object itself with floats or numpy arrays, which broadcast
against each other like numpy ufuncs. The numeric call evaluates the very same CasADi
function (through a cached ``Function.map``), so no formula exists twice.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np

from .errors import InvalidParameterError

__all__ = ["SymbolicFunction", "doctests", "symbolic"]


class SymbolicFunction:
    """A CasADi SX function of named inputs, callable on numpy arrays with broadcasting.

    Parameters
    ----------
    name : str
        Name of the CasADi function.
    inputs : sequence of (str, int)
        Input names and their sizes (1 for a scalar, 3 for a vector such as a velocity).
    outputs : sequence of (str, tuple of int)
        Output names and shapes, e.g. ``("r2", (1, 1))`` or ``("matrix", (3, 3))``.
    build : callable
        ``build(*symbols) -> list of SX`` returning one expression per output.
    defaults : dict, optional
        Default values of trailing inputs for the numeric call.
    doc : str, optional
        Docstring shown by ``help``.
    """

    def __init__(
        self,
        name: str,
        inputs: Sequence[tuple[str, int]],
        outputs: Sequence[tuple[str, tuple[int, int]]],
        build: Callable[..., Sequence[ca.SX]],
        defaults: dict[str, float] | None = None,
        doc: str | None = None,
    ) -> None:
        self.name = name
        self.input_names = [n for n, _ in inputs]
        self.input_sizes = [s for _, s in inputs]
        self.output_names = [n for n, _ in outputs]
        self.output_shapes = [s for _, s in outputs]
        self._build = build
        self.defaults = dict(defaults or {})
        self.__doc__ = doc

    def __repr__(self) -> str:
        args = ", ".join(self.input_names)
        outs = ", ".join(self.output_names)
        return f"<ccm_opt symbolic function {self.name}({args}) -> ({outs})>"

    @functools.cached_property
    def casadi(self) -> ca.Function:
        """The CasADi ``Function`` (SX), built once on first use."""
        syms = [ca.SX.sym(n, s) for n, s in zip(self.input_names, self.input_sizes, strict=True)]
        outs = list(self._build(*syms))
        return ca.Function(self.name, syms, outs, self.input_names, self.output_names)

    @functools.lru_cache(maxsize=16)  # noqa: B019 - one cache per (function, size) is the point
    def _mapped(self, n: int) -> ca.Function:
        return self.casadi.map(n)

    def __call__(self, *args, **kwargs):
        """Evaluate numerically; arguments broadcast like numpy ufuncs.

        Scalars give floats; arrays give arrays of the broadcast shape (with the output's
        own dimensions appended for vector and matrix outputs). Several outputs come back
        as a tuple in the declared order.
        """
        values = self._bind(args, kwargs)
        arrays = []
        for name, size, value in zip(self.input_names, self.input_sizes, values, strict=True):
            arr = np.asarray(value, dtype=float)
            if size > 1:
                if arr.ndim == 0 or arr.shape[-1] != size:
                    raise InvalidParameterError(
                        name, value, f"must have a last dimension of length {size}"
                    )
            arrays.append(arr)
        sizes = zip(arrays, self.input_sizes, strict=True)
        lead = [a.shape[:-1] if s > 1 else a.shape for a, s in sizes]
        try:
            shape = np.broadcast_shapes(*lead)
        except ValueError:
            shown = {n: tuple(s) for n, s in zip(self.input_names, lead, strict=True)}
            raise InvalidParameterError(
                "shapes", shown, "these array shapes do not broadcast together"
            ) from None
        n = int(np.prod(shape)) if shape else 1
        flat = []
        for arr, size in zip(arrays, self.input_sizes, strict=True):
            full = np.broadcast_to(arr, (*shape, size) if size > 1 else shape)
            flat.append(full.reshape(n, size).T if size > 1 else full.reshape(1, n))
        if n == 0:
            results = [np.zeros((r, 0)) for r, c in self.output_shapes]
        else:
            func = self.casadi if n == 1 else self._mapped(n)
            res = func(*flat)
            res = [res] if len(self.output_names) == 1 else res
            results = [np.asarray(r) for r in res]
        out = []
        for res, (r, c) in zip(results, self.output_shapes, strict=True):
            per = res.reshape(r, n, c).transpose(1, 0, 2)
            dims = (r, c) if c > 1 else ((r,) if r > 1 else ())
            val = per.reshape((*shape, *dims)) + 0.0  # + 0.0 turns -0.0 into 0.0
            out.append(float(val) if val.ndim == 0 else val)
        return out[0] if len(out) == 1 else tuple(out)

    def _bind(self, args, kwargs) -> list:
        if len(args) > len(self.input_names):
            raise InvalidParameterError(
                "args", args, f"{self.name} takes at most {len(self.input_names)} arguments"
            )
        values = dict(zip(self.input_names, args, strict=False))
        for key, val in kwargs.items():
            if key not in self.input_names:
                raise InvalidParameterError(
                    key, val, f"unknown argument of {self.name}; expected {self.input_names}"
                )
            if key in values:
                raise InvalidParameterError(key, val, "given twice")
            values[key] = val
        missing = [n for n in self.input_names if n not in values and n not in self.defaults]
        if missing:
            raise InvalidParameterError(missing[0], None, f"missing argument of {self.name}")
        return [values.get(n, self.defaults.get(n)) for n in self.input_names]


def symbolic(
    inputs: Sequence[str | tuple[str, int]],
    outputs: Sequence[str | tuple[str, tuple[int, int]]],
    defaults: dict[str, float] | None = None,
) -> Callable[[Callable[..., Sequence[ca.SX]]], SymbolicFunction]:
    """Decorator turning an SX builder into a :class:`SymbolicFunction`.

    Inputs given as plain names are scalars; outputs given as plain names are scalars.
    The builder's docstring becomes the function's docstring.
    """
    ins = [(i, 1) if isinstance(i, str) else i for i in inputs]
    outs = [(o, (1, 1)) if isinstance(o, str) else o for o in outputs]

    def wrap(build: Callable[..., Sequence[ca.SX]]) -> SymbolicFunction:
        def as_list(*syms):
            res = build(*syms)
            return list(res) if isinstance(res, tuple | list) else [res]

        return SymbolicFunction(build.__name__, ins, outs, as_list, defaults, build.__doc__)

    return wrap


def doctests(namespace: dict) -> dict[str, str]:
    """Docstrings of the :class:`SymbolicFunction` objects in a module, for ``__test__``.

    doctest collects examples from functions and classes only; a module assigns
    ``__test__ = doctests(globals())`` so the examples of its symbolic functions run too.
    """
    return {
        name: obj.__doc__
        for name, obj in namespace.items()
        if isinstance(obj, SymbolicFunction) and obj.__doc__
    }
