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
import functools
import os
import signal
import threading
from collections.abc import Callable, Mapping, Sequence

import casadi as ca
import numpy as np

from ._validation import no_unknown_keywords
from .errors import InvalidParameterError

__all__ = [
    "NLP_SOLVERS",
    "SymbolicFunction",
    "check_integrator",
    "doctests",
    "interruptible",
    "nlp_options",
    "scalar_call",
    "symbolic",
]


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


_LOCAL = threading.local()  # per-thread CasADi buffers: a buffer is not re-entrant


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


class _Interrupt:
    """What :func:`interruptible` yields: ``check(stats)`` after each solver call."""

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

    def check(self, stats: dict) -> None:
        """Raise :class:`KeyboardInterrupt` if the solve stopped for a Ctrl-C."""
        if stats.get("return_status") == "User_Requested_Stop" or self.seen():
            raise KeyboardInterrupt("interrupted inside Ipopt")


@contextlib.contextmanager
def interruptible():
    """Let Ctrl-C stop the CasADi solver calls made in this block.

    A SIGINT during a solve often does not reach Python as a :class:`KeyboardInterrupt`:
    CasADi polls for it and consumes it, in the solve (which then stops with the status
    ``NonIpopt_Exception_Thrown``) or after it (nothing happens at all), and Ipopt's own
    handler, where active, gives ``User_Requested_Stop``. A long batch or sweep would go on.
    Inside this block the interpreter's wakeup pipe records every signal as it is delivered;
    the yielded object's ``check(stats)``, called after each solve, and the end of the block
    raise :class:`KeyboardInterrupt` if a SIGINT came. Outside the main thread, where Python
    delivers no signals, only the status is checked.

    Yields
    ------
    object
        With a method ``check(stats)`` taking ``solver.stats()``.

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
    finally:
        signal.set_wakeup_fd(previous, warn_on_full_buffer=False)
        interrupted = state.seen()
        for fd in state.pipe:
            os.close(fd)
    if interrupted:
        raise KeyboardInterrupt("interrupted during a solver call")


NLP_SOLVERS = {"ipopt": "ipopt"}
"""The NLP solvers by name: the key a function's ``solver`` names, the CasADi plugin behind it.
Ipopt is the default of every problem of ccm_opt; its options are passed through as one dict
(the keyword arguments of the solving function), merged over that problem's defaults."""


def _option_error(err: RuntimeError, unknown_marks: tuple[str, ...]) -> tuple[bool, str]:
    """(whether CasADi or the plugin says the option does not exist, the reason shown)."""
    text = str(err)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    for ln in lines:
        for mark in unknown_marks:
            if mark in ln:
                name = ln.split(mark, 1)[1].strip()
                hints = [h.split('"')[1] for h in lines if h.startswith('> "')][:3]
                near = f"; did you mean {', '.join(hints)}?" if hints else ""
                return True, f"{name!r} is not an option{near}"
    reason = lines[-1].split(": ", 1)[-1] if lines else "rejected"
    return False, reason


@functools.cache
def _vet_nlp(plugin: str, options: tuple) -> None:
    x = ca.SX.sym("x")
    try:
        ca.nlpsol("check", plugin, {"x": x, "f": x**2}, {plugin: dict(options)})
    except RuntimeError as err:
        unknown, reason = _option_error(err, ("No such IPOPT option:", "Unknown option:"))
        if unknown:
            raise TypeError(f"{plugin} options: {reason}") from None
        raise InvalidParameterError(f"{plugin}_options", dict(options), reason) from None


def nlp_options(solver: str, defaults: Mapping, options: Mapping) -> tuple:
    """The options of an NLP solver, merged over a problem's defaults and vetted once.

    Parameters
    ----------
    solver : str
        A name in :data:`NLP_SOLVERS`.
    defaults : mapping
        The problem's own defaults (print level, tolerances).
    options : mapping
        The user's options, passed through to the solver plugin.

    Returns
    -------
    tuple of (str, value)
        The merged options, sorted, hashable: the key under which solvers are cached.

    Raises
    ------
    TypeError
        For an option the solver does not have (Python's convention for an unknown keyword).
    InvalidParameterError
        For an unknown solver or an option value it rejects.

    Examples
    --------
    >>> nlp_options("ipopt", {"print_level": 0}, {"tol": 1e-9})
    (('print_level', 0), ('tol', 1e-09))
    >>> nlp_options("ipopt", {}, {"tol2": 1e-9})
    Traceback (most recent call last):
    ...
    TypeError: ipopt options: 'tol2' is not an option
    """
    if solver not in NLP_SOLVERS:
        raise InvalidParameterError("solver", solver, f"must be one of {list(NLP_SOLVERS)}")
    key = tuple(sorted({**defaults, **options}.items()))
    try:
        hash(key)
    except TypeError:
        raise InvalidParameterError(
            f"{solver}_options", dict(options), "values must be numbers or strings"
        ) from None
    _vet_nlp(NLP_SOLVERS[solver], key)
    return key


@functools.lru_cache(maxsize=64)
def check_integrator(method: str, options: tuple) -> None:
    """Build tiny integrators to reject an unknown plugin or option before any work.

    Raises
    ------
    TypeError
        For an option the plugin does not have.
    InvalidParameterError
        For an unknown plugin or a value it rejects, naming the option.

    Examples
    --------
    >>> check_integrator("cvodes", (("abstol", 1e-8),))
    >>> check_integrator("cvodes", (("abstoll", 1e-8),))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    TypeError: cvodes options: 'abstoll' is not an option; did you mean abstol, ...?
    """
    x = ca.SX.sym("x")

    def build(opts):
        ca.integrator("check", method, {"x": x, "ode": -x}, 0.0, 1.0, dict(opts))

    try:
        build(())
    except RuntimeError as err:
        raise InvalidParameterError("method", method, str(err).splitlines()[-1][:200]) from None
    for key, value in options:
        try:
            build(((key, value),))
        except RuntimeError as err:
            unknown, reason = _option_error(err, ("Unknown option:",))
            if unknown:
                raise TypeError(f"{method} options: {reason}") from None
            raise InvalidParameterError(key, value, reason[:200]) from None
    try:
        build(options)
    except RuntimeError as err:
        raise InvalidParameterError(
            "integrator_options", dict(options), str(err).splitlines()[-1][:200]
        ) from None
