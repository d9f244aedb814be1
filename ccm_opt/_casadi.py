"""The CasADi ground of ccm_opt: symbolic functions, point evaluation, solvers, Ctrl-C.

One CasADi function, two faces: symbolic for the solvers, broadcasting numpy for users.

Every formula of the thesis is written once, as a CasADi SX expression inside a
:class:`SymbolicFunction`. The solvers and the simulator call :attr:`SymbolicFunction.casadi`
with symbols; users call the object itself with floats or numpy arrays, which broadcast
against each other like numpy ufuncs. The numeric call evaluates the very same CasADi
function (through a cached ``Function.map``), so no formula exists twice.

Beside it: :func:`scalar_call` (one point through a preallocated buffer, for the guidance
law's switches), the registry of NLP solvers with their option checks
(:func:`nlp_options`), the check of integrator options, and :func:`interruptible`, which lets
Ctrl-C stop a solver call.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import os
import signal
import threading
import warnings
from collections.abc import Callable, Mapping, Sequence

import casadi as ca
import numpy as np

from ._cache import CacheWarning, cached_library
from ._cache import library_dir as _library_dir
from ._validation import check_choice, no_unknown_keywords, real_array
from .errors import InvalidParameterError

__all__ = [
    "COMPILED_BLOCKS",
    "EVAL_BLOCK",
    "NLP_SOLVERS",
    "NLPSolver",
    "SymbolicFunction",
    "buffered_call",
    "buffered_stats",
    "check_integrator",
    "default_options",
    "doctests",
    "interruptible",
    "nlp_options",
    "nlpsol",
    "plugin_options",
    "scalar_call",
    "symbolic",
]

EVAL_BLOCK = 1024
"""Points per evaluation of a numeric call (:meth:`SymbolicFunction.evaluate`): the largest map
it builds, and the largest its compiled library has."""

COMPILED_BLOCKS = (1024, 256, 64, 16, 4)
"""The maps a compiled library holds, largest first: a call is cut into blocks of these
sizes (:func:`_blocks`: as many of the largest as fit, the rest in the fewest blocks worth
their padding), so that a call of a few hundred points, or of a batch whose cases are
finishing, evaluates neither many padding points nor many small blocks."""

_COMPILE_LOCK = threading.RLock()  # one lookup or build of a function's library at a time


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
    checks : dict, optional
        Per input name, a check ``check(name, array)`` from :mod:`ccm_opt._validation`, run
        by the numeric call before any evaluation (a threshold that must not be negative, a
        latitude within +-90 degrees); it raises
        :class:`~ccm_opt.errors.InvalidParameterError` naming the input and the value.
    """

    def __init__(
        self,
        name: str,
        inputs: Sequence[tuple[str, int]],
        outputs: Sequence[tuple[str, tuple[int, int]]],
        build: Callable[..., Sequence[ca.SX]],
        defaults: dict[str, float] | None = None,
        doc: str | None = None,
        checks: Mapping[str, Callable[[str, np.ndarray], object]] | None = None,
    ) -> None:
        self.name = name
        self.input_names = [n for n, _ in inputs]
        self.input_sizes = [s for _, s in inputs]
        self.output_names = [n for n, _ in outputs]
        self.output_shapes = [s for _, s in outputs]
        self._build = build
        self.defaults = dict(defaults or {})
        self.checks = dict(checks or {})
        self.__doc__ = doc
        self._maps: dict[int, ca.Function] = {}
        self._compiled: ca.Function | bool | None = None  # None: not looked up yet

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

    def named(self, *args) -> dict:
        """The outputs by name: symbolic at CasADi symbols, else numeric with broadcasting.

        Code that uses another formula's outputs reads them this way, never by position.

        Examples
        --------
        >>> import casadi as ca
        >>> from ccm_opt.models.geometry import maneuver
        >>> round(maneuver.named(75.0, 300.0, 157.0, 0.0)["r2"], 4)
        208.1242
        >>> type(maneuver.named(ca.SX.sym("v"), 300.0, 157.0, 0.0)["total_duration"])
        <class 'casadi.casadi.SX'>
        """
        if any(isinstance(a, ca.SX | ca.MX) for a in args):
            out = self.casadi.call(list(args))
        else:
            out = self(*args)
            out = (out,) if len(self.output_names) == 1 else out
        return dict(zip(self.output_names, out, strict=True))

    def _map(self, n: int) -> ca.Function:
        """The CasADi function mapped over ``n`` points, built once per size (a map costs
        about 1 us a point to build, so the numeric call uses a few fixed sizes)."""
        func = self._maps.get(n)
        if func is None:
            func = self._maps[n] = self.casadi if n == 1 else self.casadi.map(n)
        return func

    def compile(self, build: bool = True) -> bool:
        """Evaluate this function, in numeric calls of 4 points or more, compiled.

        The CasADi function mapped over each of :data:`COMPILED_BLOCKS` points is written as
        C (one library, the function's code in it once), compiled by the system C compiler
        and kept in the user's cache
        (:func:`ccm_opt._cache.cached_library`); later processes load it from there, and the
        numeric call uses it without being asked whenever it is cached.

        Parameters
        ----------
        build : bool, default True
            Compile the library if it is not cached (about 0.1 s for a formula). With False,
            only look it up.

        Returns
        -------
        bool
            Whether numeric calls now evaluate the compiled library. False (with a
            :class:`~ccm_opt._cache.CacheWarning`) when no C compiler is found (said once
            per process) or it fails, or when the cached library does not hold this
            function: the calls are then evaluated by CasADi, as before.

        Notes
        -----
        The compiled function is the same expression graph, evaluated in the same order with
        the same operations; compiled without contracting a multiply and an add
        (:data:`ccm_opt._cache.FLAGS`) it gives the same numbers as CasADi's virtual machine,
        about ten times faster (the map's loop is C, not one virtual-machine call per point).

        Examples
        --------
        >>> import os, tempfile
        >>> from ccm_opt.models.geometry import r2
        >>> os.environ["CCM_OPT_CACHE_DIR"] = tempfile.mkdtemp()
        >>> r2.compile(build=False)  # nothing cached yet
        False
        >>> del os.environ["CCM_OPT_CACHE_DIR"]
        """
        with _COMPILE_LOCK:
            self._compiled = _load_compiled(self, build) or False
            return self._compiled is not False

    def _compiled_map(self) -> dict[int, ca.Function] | None:
        """The compiled maps (by block size) when cached (looked up once per process, and
        only when the cache's directory exists: no source is generated otherwise)."""
        if self._compiled is None:
            with _COMPILE_LOCK:
                if self._compiled is None:
                    found = _library_dir().exists() and _load_compiled(self, build=False)
                    self._compiled = found or False
        return self._compiled or None

    def evaluate(self, *columns: np.ndarray, n: int) -> list[np.ndarray]:
        """The outputs at ``n`` points, from inputs already flat: the numeric call's core.

        Parameters
        ----------
        *columns : numpy.ndarray
            One C-contiguous float array per input, ``n * size`` values, point after point.
        n : int
            The number of points, >= 1.

        Returns
        -------
        list of numpy.ndarray
            One flat array per output, ``n * rows * cols`` values, each point's block in
            CasADi's column-major order.

        Notes
        -----
        The arrays are handed to CasADi through a buffer (converting them to CasADi
        matrices would cost several times the evaluation), over blocks of fixed sizes: the
        compiled library's :data:`COMPILED_BLOCKS` (the largest that fits, then the next),
        or, uncompiled, :data:`EVAL_BLOCK` points or the power of two that holds a smaller
        call; the last point is repeated to fill the last block. Each point is evaluated on
        its own, so the padding and the block sizes change no number; the evaluation
        releases the GIL.
        """
        # (a scalar call never looks for a library: most formulas are only called so)
        compiled = self._compiled_map() if n >= COMPILED_BLOCKS[-1] else None
        if compiled is not None:
            blocks = _blocks(n)
        else:
            block = min(EVAL_BLOCK, 1 << (n - 1).bit_length())
            blocks = [block] * -(-n // block)
        total = sum(blocks)
        ins = []
        for col, size in zip(columns, self.input_sizes, strict=True):
            if total > n:  # the last point repeated
                full = np.empty(total * size)
                full[: n * size] = col
                full[n * size :].reshape(total - n, size)[:] = col[(n - 1) * size : n * size]
                col = full
            ins.append(col)
        per, scatter = self._layout
        outs = [np.empty(total * k) for k in per]
        start = 0
        for block in blocks:
            buf, run = _buffer(compiled[block] if compiled is not None else self._map(block))
            for i, (arr, size) in enumerate(zip(ins, self.input_sizes, strict=True)):
                buf.set_arg(i, memoryview(arr[start * size : (start + block) * size]))
            for i, (arr, k) in enumerate(zip(outs, per, strict=True)):
                buf.set_res(i, memoryview(arr[start * k : (start + block) * k]))
            run()
            start += block
        dense = []
        for o, k, (r, c), where in zip(outs, per, self.output_shapes, scatter, strict=True):
            if where is None:
                dense.append(o[: n * k])
            else:  # scatter the nonzeros (column-major, as CasADi stores them) into place
                full = np.zeros((n, r * c))
                full[:, where] = o[: n * k].reshape(n, k)
                dense.append(full.ravel())
        return dense

    @functools.cached_property
    def _layout(self) -> tuple[list[int], list]:
        """Per output, its stored nonzeros and, for a sparse one, where they go in the dense
        column-major block (None for a dense output)."""
        f = self.casadi
        per, scatter = [], []
        for i, (r, c) in enumerate(self.output_shapes):
            k = f.nnz_out(i)
            per.append(k)
            if k == r * c:
                scatter.append(None)
            else:
                rows, cols = f.sparsity_out(i).get_triplet()
                scatter.append(np.asarray(cols) * r + np.asarray(rows))
        return per, scatter

    def __call__(self, *args, **kwargs):
        """Evaluate numerically; arguments broadcast like numpy ufuncs.

        Scalars give floats; arrays give arrays of the broadcast shape (with the output's
        own dimensions appended for vector and matrix outputs). Several outputs come back
        as a tuple in the declared order. The points are evaluated by :meth:`evaluate`
        (compiled when :meth:`compile` has cached this function's library).
        """
        values = self._bind(args, kwargs)
        arrays = []
        for name, size, value in zip(self.input_names, self.input_sizes, values, strict=True):
            arr = real_array(name, value)
            if size > 1:
                if arr.ndim == 0 or arr.shape[-1] != size:
                    raise InvalidParameterError(
                        name, value, f"must have a last dimension of length {size}"
                    )
            check = self.checks.get(name)
            if check is not None:
                check(name, arr)
            arrays.append(arr)
        sizes = zip(arrays, self.input_sizes, strict=True)
        lead = [a.shape[:-1] if s > 1 else a.shape for a, s in sizes]
        try:
            shape = np.broadcast_shapes(*lead)
        except ValueError:
            shown = {n: tuple(s) for n, s in zip(self.input_names, lead, strict=True) if s}
            raise InvalidParameterError(
                "shapes", shown, "these array shapes do not broadcast together"
            ) from None
        n = int(np.prod(shape)) if shape else 1
        if n == 0:
            results = [np.zeros(0) for _ in self.output_shapes]
        else:
            flat = []
            for arr, size in zip(arrays, self.input_sizes, strict=True):
                full = np.broadcast_to(arr, (*shape, size) if size > 1 else shape)
                flat.append(np.ascontiguousarray(full, dtype=float).reshape(n * size))
            results = self.evaluate(*flat, n=n)
        out = []
        for res, (r, c) in zip(results, self.output_shapes, strict=True):
            per = res.reshape(n, c, r).transpose(0, 2, 1)
            dims = (r, c) if c > 1 else ((r,) if r > 1 else ())
            val = per.reshape((*shape, *dims)) + 0.0  # + 0.0 turns -0.0 into 0.0
            out.append(float(val) if val.ndim == 0 else val)
        return out[0] if len(out) == 1 else tuple(out)

    def _bind(self, args, kwargs) -> list:
        if len(args) > len(self.input_names):
            raise TypeError(
                f"{self.name}() takes at most {len(self.input_names)} arguments "
                f"({len(args)} given)"
            )
        values = dict(zip(self.input_names, args, strict=False))
        for key, val in kwargs.items():
            if key in values:
                raise TypeError(f"{self.name}() got multiple values for argument {key!r}")
            values[key] = val
        no_unknown_keywords(self.name, kwargs, self.input_names)
        missing = [n for n in self.input_names if n not in values and n not in self.defaults]
        if missing:
            raise TypeError(f"{self.name}() missing required argument {missing[0]!r}")
        return [values.get(n, self.defaults.get(n)) for n in self.input_names]


BLOCK_CALL_COST = 16
"""The cost of one more block in a compiled call, in evaluated points (some 5 us of setting
its buffers and calling it, against some 0.3 us a point of a Runge-Kutta step): what a block
must save in padding to be worth its call (:func:`_blocks`)."""


def _blocks(n: int) -> list[int]:
    """The compiled blocks of a call of ``n`` points, largest first: as many of the largest
    of :data:`COMPILED_BLOCKS` as fit, and the rest covered at the least cost, a block
    costing :data:`BLOCK_CALL_COST` points beside the points it evaluates (its padding
    included): 250 points are one block of 256, not nine blocks of 64, 16 and 4."""
    top = COMPILED_BLOCKS[0]
    return [top] * (n // top) + list(_cover(n % top))


@functools.cache
def _cover(left: int) -> tuple[int, ...]:
    """The blocks that cover ``left`` points at the least cost (:func:`_blocks`)."""
    if left <= 0:
        return ()
    best = None
    for size in COMPILED_BLOCKS:
        rest = _cover(left - size)
        cost = (len(rest) + 1) * BLOCK_CALL_COST + size + sum(rest)
        if best is None or cost < best[0]:
            best = (cost, (size, *rest))
    return tuple(sorted(best[1], reverse=True))


def _load_compiled(fn: SymbolicFunction, build: bool) -> dict[int, ca.Function] | None:
    """``fn`` mapped over each of :data:`COMPILED_BLOCKS` points, loaded from its compiled
    library (built first with ``build``), or None. The library is keyed by the generated code
    of ``fn`` itself (a fraction of a millisecond to write) and the maps' sizes, which fix the
    code of the maps; that longer code is generated only to compile it."""
    gen = ca.CodeGenerator(fn.name, {"with_header": False})
    gen.add(fn.casadi)
    sizes = ", ".join(map(str, COMPILED_BLOCKS))
    key = gen.dump() + f"\n/* mapped serially over {sizes} points */\n"
    names = {size: f"map{size}_{fn.name}" for size in COMPILED_BLOCKS}
    library = names[EVAL_BLOCK]

    def source() -> str:
        whole = ca.CodeGenerator(library, {"with_header": False})
        for size in COMPILED_BLOCKS:
            whole.add(fn.casadi.map(names[size], "serial", size, [], []))
        return whole.dump()

    path = cached_library(library, source, key=key, build=build, symbols=tuple(names.values()))
    if path is None:
        return None
    maps = {}
    for size, name in names.items():
        try:
            ext = ca.external(name, str(path))
        except RuntimeError as err:
            warnings.warn(
                f"{path} does not hold {name} ({str(err).splitlines()[-1]}): "
                f"{fn.name} runs uncompiled",
                CacheWarning,
                stacklevel=3,
            )
            return None
        want_in = [s * size for s in fn.input_sizes]
        want_out = [fn.casadi.nnz_out(i) * size for i in range(fn.casadi.n_out())]
        got_in = [ext.nnz_in(i) for i in range(ext.n_in())]
        got_out = [ext.nnz_out(i) for i in range(ext.n_out())]
        if (got_in, got_out) != (want_in, want_out):
            warnings.warn(
                f"{path} has the wrong shapes for {name}: {fn.name} runs uncompiled",
                CacheWarning,
                stacklevel=3,
            )
            return None
        maps[size] = ext
    return maps


def symbolic(
    inputs: Sequence[str | tuple[str, int]],
    outputs: Sequence[str | tuple[str, tuple[int, int]]],
    defaults: dict[str, float] | None = None,
    checks: Mapping[str, Callable[[str, np.ndarray], object]] | None = None,
) -> Callable[[Callable[..., Sequence[ca.SX]]], SymbolicFunction]:
    """Decorator turning an SX builder into a :class:`SymbolicFunction`.

    Inputs given as plain names are scalars; outputs given as plain names are scalars.
    The builder's docstring becomes the function's docstring; ``checks`` are the numeric
    call's input checks (:class:`SymbolicFunction`).
    """
    ins = [(i, 1) if isinstance(i, str) else i for i in inputs]
    outs = [(o, (1, 1)) if isinstance(o, str) else o for o in outputs]

    def wrap(build: Callable[..., Sequence[ca.SX]]) -> SymbolicFunction:
        def as_list(*syms):
            res = build(*syms)
            return list(res) if isinstance(res, tuple | list) else [res]

        return SymbolicFunction(
            build.__name__, ins, outs, as_list, defaults, build.__doc__, checks
        )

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


_LOCAL = threading.local()  # per-thread CasADi buffers: a buffer is not re-entrant


def _buffer(f: ca.Function):
    """This thread's buffer of ``f`` and its evaluation, made once (``Function.buffer()``
    costs tens of microseconds); the caller sets every argument and result before each run."""
    cache = getattr(_LOCAL, "function_buffers", None)
    if cache is None:
        cache = _LOCAL.function_buffers = {}
    entry = cache.get(id(f))
    if entry is None or entry[0] is not f:
        entry = cache[id(f)] = (f, *f.buffer())  # f kept alive: the buffer refers to it
    return entry[1], entry[2]


def buffered_call(f: ca.Function, *args) -> list[np.ndarray]:
    """Evaluate a CasADi function on numpy arguments through this thread's buffer of it.

    Converting arguments to CasADi matrices and results back costs far more than a small
    compiled function's evaluation; this hands numpy memory to CasADi instead.

    Parameters
    ----------
    f : casadi.Function
        With dense inputs and outputs.
    *args : array_like
        One per input, of its shape (column-major, as CasADi stores it).

    Returns
    -------
    list of numpy.ndarray
        One flat array per output, its values column-major.

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt._casadi import buffered_call
    >>> x = ca.SX.sym("x", 2)
    >>> buffered_call(ca.Function("f", [x], [2 * x]), [1.0, 3.0])[0].tolist()
    [2.0, 6.0]
    """
    buf, run = _buffer(f)
    ins = [np.asarray(a, dtype=float).ravel(order="F") for a in args]
    outs = [np.empty(f.nnz_out(i)) for i in range(f.n_out())]
    for i, a in enumerate(ins):
        buf.set_arg(i, memoryview(a))
    for i, o in enumerate(outs):
        buf.set_res(i, memoryview(o))
    run()
    return outs


def buffered_stats(f: ca.Function) -> dict:
    """The statistics of this thread's last :func:`buffered_call` of ``f`` (a solver's
    ``stats()``: its call through the buffer leaves ``f.stats()`` unset).

    Examples
    --------
    >>> import casadi as ca
    >>> from ccm_opt._casadi import buffered_call, buffered_stats
    >>> x = ca.SX.sym("x")
    >>> solver = ca.nlpsol("s", "ipopt", {"x": x, "f": (x - 1) ** 2},
    ...                    {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"})
    >>> out = dict(zip(solver.name_out(), buffered_call(solver, 0, [], -10, 10, [], [], 0, [])))
    >>> round(float(out["x"][0]), 6)
    1.0
    >>> buffered_stats(solver)["success"]
    True
    """
    return _buffer(f)[0].stats()


def scalar_call(fn: SymbolicFunction, *args) -> dict:
    """Evaluate a symbolic function at one point straight through its CasADi function.

    The broadcasting call of :class:`SymbolicFunction` is built for arrays;
    the guidance law evaluates single points, once per switch, where converting arguments to
    CasADi matrices would dominate. This evaluates the same CasADi function through a
    preallocated buffer: same function, same formula. The outputs come back by name, vectors
    as arrays and scalars as floats.

    Examples
    --------
    >>> from ccm_opt._casadi import scalar_call
    >>> from ccm_opt.models.geometry import r2
    >>> scalar_call(r2, 300.0, 157.0, 0.0)
    {'r2': 208.12420382165604}
    """
    cache = getattr(_LOCAL, "buffers", None)
    if cache is None:
        cache = _LOCAL.buffers = {}
    entry = cache.get(fn)
    if entry is None:
        f = fn.casadi
        ins = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        buf, run = f.buffer()
        for i, arr in enumerate(ins):
            buf.set_arg(i, memoryview(arr))
        for i, arr in enumerate(outs):
            buf.set_res(i, memoryview(arr))
        entry = cache[fn] = (f, buf, run, ins, outs)
    _, _, run, ins, outs = entry
    for arr, value in zip(ins, args, strict=True):
        arr[:] = value
    run()
    return {
        name: o.copy() if o.size > 1 else float(o[0])
        for name, o in zip(fn.output_names, outs, strict=True)
    }


def columns_call(fn: SymbolicFunction, k: int, names, *args) -> dict:
    """Evaluate a symbolic function at ``k`` points by CasADi's virtual machine, each point
    with :func:`scalar_call`'s operations: the many-point form of it.

    Parameters
    ----------
    fn : SymbolicFunction
        The formula.
    k : int
        The number of points, >= 1.
    names : sequence of str
        The outputs wanted.
    *args : float or array_like
        One per input: one value of the input's size (the same at every point), or ``k`` of
        them (an array ``(k,)`` for a scalar input, ``(k, size)`` for a vector).

    Returns
    -------
    dict
        The outputs ``names``: ``(k,)`` for a scalar, ``(k, size)`` for a vector.

    Notes
    -----
    A serial map evaluates each column with the single call's operations, so a point gives
    the numbers :func:`scalar_call` gives it, alone or among any others. The map of ``k``
    points and its buffers are made once per ``k`` and thread, and kept (no padding: a column
    costs about a microsecond).

    Examples
    --------
    >>> from ccm_opt._casadi import columns_call, scalar_call
    >>> from ccm_opt.models.geometry import r2
    >>> out = columns_call(r2, 2, ["r2"], 300.0, [157.0, 100.0], 0.0)
    >>> bool(out["r2"][0] == scalar_call(r2, 300.0, 157.0, 0.0)["r2"])
    True
    """
    cache = getattr(_LOCAL, "maps", None)
    if cache is None:
        cache = _LOCAL.maps = {}
    entry = cache.get((fn, k))
    if entry is None:
        f = fn.casadi.map(k)
        ins = [np.zeros((k, size)) for size in fn.input_sizes]
        outs = {name: np.zeros((k, f.nnz_out(i) // k)) for i, name in enumerate(fn.output_names)}
        buf, run = f.buffer()
        for i, arr in enumerate(ins):
            buf.set_arg(i, memoryview(arr.reshape(-1)))
        for i, arr in enumerate(outs.values()):
            buf.set_res(i, memoryview(arr.reshape(-1)))
        entry = cache[(fn, k)] = (f, buf, run, ins, outs)  # f and buf kept alive
    run, ins, outs = entry[2:]
    for arr, a, size in zip(ins, args, fn.input_sizes, strict=True):
        arr[:] = np.reshape(a, (-1, size))
    run()
    return {
        name: (outs[name][:, 0] if outs[name].shape[1] == 1 else outs[name]).copy()
        for name in names
    }


class _Interrupt:
    """What :func:`interruptible` yields: ``check(stats)`` after each solver call, ``check()``
    where an integrator call raised."""

    def __init__(self) -> None:
        self.pressed: list[int] = []
        self.pipe: tuple[int, int] | None = None

    def seen(self) -> bool:
        """Whether a SIGINT was delivered since the block began (read from the wakeup pipe,
        which the interpreter writes at delivery, whoever consumes the signal later)."""
        if self.pipe is not None:
            try:
                self.pressed.extend(os.read(self.pipe[0], 512))
            except BlockingIOError:
                pass
        return signal.SIGINT in self.pressed

    def check(self, stats: dict | None = None) -> None:
        """Raise :class:`KeyboardInterrupt` if the call stopped for a Ctrl-C.

        ``stats`` is a solver's ``stats()``; without it (an integrator, which has no return
        status, or a call that raised) only the signals delivered so far are read.
        """
        if (stats or {}).get("return_status") == "User_Requested_Stop" or self.seen():
            raise KeyboardInterrupt("interrupted inside a CasADi solver or integrator call")


@contextlib.contextmanager
def interruptible():
    """Let Ctrl-C stop the CasADi solver and integrator calls made in this block.

    A SIGINT during a solve often does not reach Python as a :class:`KeyboardInterrupt`:
    CasADi polls for it and consumes it, in the solve (which then stops with the status
    ``NonIpopt_Exception_Thrown``) or after it (nothing happens at all), and Ipopt's own
    handler, where active, gives ``User_Requested_Stop``; inside an integrator the right-hand
    side fails and CVODES raises a ``RuntimeError`` (``CV_RHSFUNC_FAIL``). A long batch or
    sweep would go on, or record the interrupted case as a failure. Inside this block the
    interpreter's wakeup pipe records every signal as it is delivered; the yielded object's
    ``check(stats)``, called after each solve (``check()`` where an integrator call raised),
    and the end of the block raise :class:`KeyboardInterrupt` if a SIGINT came; so does an
    exception that leaves the block after a SIGINT came (CasADi's error for the call it
    interrupted). Outside the main thread, where Python delivers no signals, only the status
    is checked.

    Yields
    ------
    object
        With a method ``check(stats=None)`` taking ``solver.stats()``.

    Raises
    ------
    KeyboardInterrupt
        When Ctrl-C was pressed during the block.

    Examples
    --------
    >>> with interruptible() as stop:
    ...     stop.check({"return_status": "Solve_Succeeded"})
    """
    state = _Interrupt()
    if threading.current_thread() is not threading.main_thread():
        yield state
        return
    state.pipe = os.pipe()
    for fd in state.pipe:
        os.set_blocking(fd, False)
    previous = signal.set_wakeup_fd(state.pipe[1], warn_on_full_buffer=False)
    try:
        yield state
    except Exception as err:
        # CasADi turns an interrupt it caught into its own error (a RuntimeError from the
        # integrator, a NotImplementedError from a call's argument check): that is the
        # interrupt, not a result
        if state.seen():
            raise KeyboardInterrupt("interrupted during a CasADi call") from err
        raise
    finally:
        signal.set_wakeup_fd(previous, warn_on_full_buffer=False)
        interrupted = state.seen()
        for fd in state.pipe:
            os.close(fd)
    if interrupted:
        raise KeyboardInterrupt("interrupted during a solver call")


@dataclasses.dataclass(frozen=True)
class NLPSolver:
    """An NLP solver of the registry: the CasADi plugin and how its options are passed.

    Attributes
    ----------
    plugin : str
        The ``casadi.nlpsol`` plugin.
    nested : bool
        True when the plugin's own options go in a dict under its name (Ipopt:
        ``{"ipopt": {...}}``), False when they are options of ``nlpsol`` itself
        (``sqpmethod``: ``{"qpsol": ..., "tol_du": ...}``).
    defaults : mapping
        Options every problem gets unless it or the user overrides them (the QP solver of an
        SQP method, silence).
    """

    plugin: str
    nested: bool
    defaults: Mapping = dataclasses.field(default_factory=dict)


NLP_SOLVERS = {
    # silence (print_time is False for every plugin, see plugin_options): no banner, no log
    "ipopt": NLPSolver("ipopt", nested=True, defaults={"print_level": 0, "sb": "yes"}),
    # Sec. 6.3's sequential quadratic programming, with CasADi's own sparse active-set QP
    # solver: an active-set method ends on the exact active set, so its bound multipliers
    # are exact (an interior-point QP such as OSQP's ADMM would leave them approximate), it
    # is sparse (a batch of the radius problem is one diagonal QP of up to 4096 variables,
    # where the dense qpOASES would factorize a dense matrix) and it prints nothing.
    "sqpmethod": NLPSolver(
        "sqpmethod",
        nested=False,
        defaults={
            "qpsol": "qrqp",
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
        },
    ),
}
"""The NLP solvers by name: the key a function's ``solver`` names, the :class:`NLPSolver`
behind it. Ipopt is the default of every problem of ccm_opt; ``"sqpmethod"`` is CasADi's SQP
method with the QP solver ``qrqp``. A solver's options are passed through as one dict (the
keyword arguments of the solving function), merged over that problem's defaults for that
solver and the registry's. Silence is the registry's: a problem's defaults hold only its own
numerical settings."""

_QP_DEFAULTS = {
    "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
    "qpoases": {"printLevel": "none"},  # its licence banner it prints whatever it is told
    "osqp": {"osqp": {"verbose": False}},
}
"""``qpsol_options`` of an SQP method's QP solver, merged under the user's: silence, and
``error_on_fail=False`` so that a QP stopped short (at its iteration limit) gives its step to
the SQP method, whose own convergence test and status judge the answer, instead of raising."""


class _Options(tuple):
    """A mapping option in canonical hashable form (sorted pairs); :func:`plugin_options`
    turns it back into a dict for CasADi."""

    __slots__ = ()


def _plain(value):
    """The CasADi form of a canonical option value: mappings as dicts, sequences as lists."""
    if isinstance(value, _Options):
        return {k: _plain(v) for k, v in value}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def plugin_options(solver: str, options: tuple) -> dict:
    """The ``casadi.nlpsol`` options dict of a solver, from the key :func:`nlp_options` gave.

    Parameters
    ----------
    solver : str
        A name in :data:`NLP_SOLVERS`.
    options : tuple of (str, value)
        The canonical options of :func:`nlp_options`.

    Returns
    -------
    dict
        ``{"print_time": False, "ipopt": {...}}`` for Ipopt, the options themselves (beside
        ``print_time``) for a plugin that takes them flat.

    Examples
    --------
    >>> plugin_options("ipopt", (("tol", 1e-9),))
    {'print_time': False, 'ipopt': {'tol': 1e-09}}
    >>> plugin_options("sqpmethod", (("qpsol_options", _Options((("print_iter", False),))),))
    {'print_time': False, 'qpsol_options': {'print_iter': False}}
    """
    entry = NLP_SOLVERS[solver]
    plain = {k: _plain(v) for k, v in options}
    if entry.nested:
        return {"print_time": False, entry.plugin: plain}
    return {"print_time": False, **plain}


def default_options(solver: str, defaults: Mapping) -> dict:
    """The ``casadi.nlpsol`` options of a problem's own ``defaults`` over the registry's.

    For a solver built once inside ccm_opt, with no options of the user's (so not vetted, as
    :func:`nlp_options` vets them).

    Parameters
    ----------
    solver : str
        A name in :data:`NLP_SOLVERS`.
    defaults : mapping
        The problem's own options (tolerances, the Hessian), without the plugin's prefix.

    Returns
    -------
    dict

    Examples
    --------
    >>> default_options("ipopt", {"tol": 1e-12})
    {'print_time': False, 'ipopt': {'print_level': 0, 'sb': 'yes', 'tol': 1e-12}}
    """
    return plugin_options(solver, _complete(solver, defaults))


def nlpsol(name: str, solver: str, nlp: dict, options: tuple) -> ca.Function:
    """``casadi.nlpsol`` for a solver of :data:`NLP_SOLVERS` with vetted options.

    Parameters
    ----------
    name : str
        The CasADi function's name.
    solver : str
        A name in :data:`NLP_SOLVERS`.
    nlp : dict
        The problem (``x``, ``p``, ``f``, ``g``).
    options : tuple of (str, value)
        The key :func:`nlp_options` returned.

    Returns
    -------
    casadi.Function
        The solver.
    """
    return ca.nlpsol(name, NLP_SOLVERS[solver].plugin, nlp, plugin_options(solver, options))


def _unknown_option(err: RuntimeError, unknown_marks: tuple[str, ...]) -> tuple[str, str] | None:
    """(the option CasADi or the plugin says does not exist, "; did you mean ...?"), or None."""
    lines = [ln for ln in str(err).splitlines() if ln.strip()]
    for ln in lines:
        for mark in unknown_marks:
            if mark in ln:
                name = ln.split(mark, 1)[1].strip()
                hints = [h.split('"')[1] for h in lines if h.startswith('> "')][:3]
                return name, (f"; did you mean {', '.join(hints)}?" if hints else "")
    return None


def _option_error(err: RuntimeError, unknown_marks: tuple[str, ...]) -> tuple[bool, str]:
    """(whether CasADi or the plugin says the option does not exist, the reason shown)."""
    unknown = _unknown_option(err, unknown_marks)
    if unknown is not None:
        return True, f"{unknown[0]!r} is not an option{unknown[1]}"
    lines = [ln for ln in str(err).splitlines() if ln.strip()]
    reason = lines[-1].split(": ", 1)[-1] if lines else "rejected"
    return False, reason


_NLP_UNKNOWN = ("No such IPOPT option:", "Unknown option:")


class _UnknownNLPOption(TypeError):
    """An option the NLP plugin does not have (``option``, ``hint``: "; did you mean ...")."""

    def __init__(self, plugin: str, option: str, hint: str) -> None:
        self.option, self.hint = option, hint
        super().__init__(f"{plugin} options: {option!r} is not an option{hint}")


def _build_nlp(solver: str, options: tuple) -> None:
    x = ca.SX.sym("x")
    nlpsol("check", solver, {"x": x, "f": x**2}, options)


@functools.cache
def _vet_nlp(solver: str, options: tuple) -> None:
    """Build a one-variable NLP with ``options`` (cached: each set of options is vetted once).

    An option the plugin does not have raises :class:`_UnknownNLPOption` (a TypeError); a
    value it rejects (an unknown option inside a dict-valued one, such as ``qpsol_options``,
    included) raises :class:`InvalidParameterError` naming that option when one option alone
    is rejected, else the whole set.
    """
    plugin = NLP_SOLVERS[solver].plugin
    try:
        _build_nlp(solver, options)
    except RuntimeError as err:
        unknown = _unknown_option(err, _NLP_UNKNOWN)
        if unknown is not None and unknown[0] in dict(options):
            raise _UnknownNLPOption(plugin, *unknown) from None
        shown, reason = _shown(options), _option_error(err, _NLP_UNKNOWN)[1]
        given = dict(options)
        qp = {"qpsol": given["qpsol"]} if "qpsol" in given else {}
        # which option is it? Each alone, with the QP solver it is meant for (the QP solver
        # itself first, as every other option is tried with it); only on failure, so cheap
        for key, value in sorted(options, key=lambda kv: kv[0] != "qpsol"):
            try:
                _build_nlp(solver, _complete(solver, {**qp, key: value}))
            except RuntimeError as one:
                shown = {key: _plain(value)}
                reason = f"{key}: {_option_error(one, _NLP_UNKNOWN)[1]}"
                break
        raise InvalidParameterError(f"{solver}_options", shown, reason) from None


def _complete(solver: str, options: Mapping) -> tuple:
    """``options`` over the registry's defaults and the QP solver's, in canonical form."""
    merged = {**NLP_SOLVERS[solver].defaults, **options}
    quiet = None if NLP_SOLVERS[solver].nested else _QP_DEFAULTS.get(merged.get("qpsol"))
    if quiet is not None:  # under whatever the user asked of the QP solver
        quiet = {**quiet, "error_on_fail": False}
        asked = merged.get("qpsol_options", {})
        asked = dict(asked) if isinstance(asked, _Options) else asked
        merged["qpsol_options"] = {**quiet, **asked} if isinstance(asked, Mapping) else asked
    return tuple(sorted((str(k), _hashable(v)) for k, v in merged.items()))


def _shown(options: tuple) -> dict:
    return {k: _plain(v) for k, v in options}


def _hashable(value):
    """A value in a canonical hashable form: sequences as tuples, mappings as sorted tuples
    of pairs, numpy scalars as Python scalars (so equal options share one cache entry)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, _Options):
        return value
    if isinstance(value, Mapping):
        return _Options(sorted((str(k), _hashable(v)) for k, v in value.items()))
    if isinstance(value, list | tuple | np.ndarray):
        return tuple(_hashable(v) for v in value)
    try:
        hash(value)
    except TypeError:
        return repr(value)  # e.g. a set: the plugin rejects it, naming the option
    return value


def nlp_options(
    solver: str,
    defaults: Mapping,
    options: Mapping,
    *,
    function: str | None = None,
    keywords: Sequence[str] = (),
) -> tuple:
    """The options of an NLP solver, merged over a problem's defaults and vetted once.

    Parameters
    ----------
    solver : str
        A name in :data:`NLP_SOLVERS`.
    defaults : mapping
        The problem's own defaults for this solver (print level, tolerances), merged over the
        registry's (:attr:`NLPSolver.defaults`). For an SQP method whose QP solver is
        ``qrqp``, ``qpoases`` or ``osqp``, ``qpsol_options`` that silence it and set
        ``error_on_fail=False`` (a QP stopped short hands its step to the SQP method, whose
        convergence test and status judge the answer) are merged under the user's.
    options : mapping
        The user's options, passed through to the solver plugin (the keyword arguments of
        ``function`` that are not its own parameters).
    function : str, optional
        The public function that took ``options`` as keyword arguments: an option the solver
        does not have is then reported as that function's unexpected keyword argument.
    keywords : sequence of str, optional
        ``function``'s own parameters, listed in that message.

    Returns
    -------
    tuple of (str, value)
        The merged options, sorted, in a canonical hashable form (lists and arrays as tuples,
        mappings as sorted tuples of pairs, numpy scalars as Python scalars): the key under
        which solvers are cached.

    Raises
    ------
    TypeError
        For an option the solver does not have (Python's convention for an unknown keyword),
        naming it and, with ``function``, that function's own keywords.
    InvalidParameterError
        For an unknown solver or an option value it rejects (naming the option).

    Examples
    --------
    >>> nlp_options("ipopt", {"mu_init": 1e-3}, {"tol": 1e-9})  # silence is the registry's
    (('mu_init', 0.001), ('print_level', 0), ('sb', 'yes'), ('tol', 1e-09))
    >>> nlp_options("ipopt", {}, {"tol2": 1e-9})
    Traceback (most recent call last):
    ...
    TypeError: ipopt options: 'tol2' is not an option
    >>> nlp_options("ipopt", {}, {"n": 0}, function="pareto_front", keywords=["n_points"])
    Traceback (most recent call last):
    ...
    TypeError: pareto_front() got an unexpected keyword argument 'n' (it takes n_points, or an ipopt option)
    >>> dict(nlp_options("sqpmethod", {"tol_du": 1e-6}, {"max_iter": 20}))["qpsol"]
    'qrqp'
    >>> nlp_options("sqpmethod", {}, {"tol_duu": 1e-6})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: sqpmethod options: 'tol_duu' is not an option; did you mean tol_du, ...?
    """  # noqa: E501
    check_choice("solver", solver, NLP_SOLVERS)
    key = _complete(solver, {**defaults, **options})
    try:
        _vet_nlp(solver, key)
    except _UnknownNLPOption as err:
        raise _unexpected(function, keywords, f"an {solver}", err.option, err.hint) from None
    return key


def _unexpected(function, keywords, plugin: str, option: str, hint: str) -> TypeError:
    """The TypeError for an option ``plugin`` does not have: with ``function``, worded as
    Python words an unexpected keyword argument of that function, listing its own keywords."""
    if function is None:
        return TypeError(f"{plugin.split()[-1]} options: {option!r} is not an option{hint}")
    takes = ", ".join([*keywords, f"or {plugin} option"])
    return TypeError(
        f"{function}() got an unexpected keyword argument {option!r} (it takes {takes}){hint}"
    )


_INTEGRATORS_VETTED: set = set()  # (plugin, canonical options) built once already


def check_integrator(
    method: str,
    options: Mapping | Sequence,
    *,
    function: str | None = None,
    keywords: Sequence[str] = (),
) -> tuple:
    """Build tiny integrators to reject an unknown plugin or option before any work.

    Parameters
    ----------
    method : str
        The ``casadi.integrator`` plugin.
    options : mapping or sequence of (str, value)
        Its options; values may be lists or mappings.
    function : str, optional
        The public function that took ``options`` as keyword arguments: an option the plugin
        does not have is then reported as that function's unexpected keyword argument.
    keywords : sequence of str, optional
        ``function``'s own parameters, listed in that message.

    Returns
    -------
    tuple of (str, value)
        The options, sorted, in a canonical hashable form (lists as tuples, mappings as sorted
        tuples of pairs): the key under which integrators are cached. Each set is built once.

    Raises
    ------
    TypeError
        For an option the plugin does not have.
    InvalidParameterError
        For an unknown plugin or a value it rejects, naming the option.

    Examples
    --------
    >>> check_integrator("cvodes", {"abstol": 1e-8})
    (('abstol', 1e-08),)
    >>> check_integrator("cvodes", (("abstoll", 1e-8),))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: cvodes options: 'abstoll' is not an option; did you mean abstol, ...?
    >>> check_integrator("cvodes", {"t_finl": 1.0}, function="simulate", keywords=["t_final"])
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: simulate() got an unexpected keyword argument 't_finl' (it takes t_final, or ...
    """
    items = options.items() if isinstance(options, Mapping) else options
    plain = {str(k): v for k, v in items}
    key = tuple(sorted((k, _hashable(v)) for k, v in plain.items()))
    if (method, key) in _INTEGRATORS_VETTED:
        return key
    x = ca.SX.sym("x")

    def build(opts: dict) -> None:
        ca.integrator("check", method, {"x": x, "ode": -x}, 0.0, 1.0, opts)

    try:
        build({})
    except RuntimeError as err:
        raise InvalidParameterError("method", method, str(err).splitlines()[-1][:200]) from None
    for name, value in plain.items():
        try:
            build({name: value})
        except RuntimeError as err:
            unknown = _unknown_option(err, ("Unknown option:",))
            if unknown is not None:
                raise _unexpected(function, keywords, f"a {method}", *unknown) from None
            raise InvalidParameterError(name, value, _option_error(err, ())[1][:200]) from None
    try:
        build(plain)
    except RuntimeError as err:
        raise InvalidParameterError(
            "integrator_options", plain, str(err).splitlines()[-1][:200]
        ) from None
    if len(_INTEGRATORS_VETTED) > 256:
        _INTEGRATORS_VETTED.clear()
    _INTEGRATORS_VETTED.add((method, key))
    return key
