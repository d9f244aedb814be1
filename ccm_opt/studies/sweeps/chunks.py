"""The chunks of a sweep: its spec, and the computation of one chunk from the spec alone.

A :class:`SweepSpec` (grid, mode, options, chunk size) defines a sweep; its cases are cut in
fixed chunks in C order of the grid, and :func:`run_chunk` computes one chunk from the spec
alone, so any process can (the executors of :mod:`~ccm_opt.studies.sweeps.executors`); the
store of :mod:`~ccm_opt.studies.sweeps.store` keeps the tables it gives. The public face is
:mod:`ccm_opt.studies.sweeps`.

Other work cut in chunks (the safety assessment's flights) runs on the same executors and
store: its module registers the function that computes one of its chunks under its own mode
(:func:`register_chunk_mode`), and :func:`chunk_function` gives the function of a mode. A
registered function is a module-level one, so it travels to a worker process by reference
(its module and name) and the worker imports its module to run it: this layer never imports
the modules that register, nor names them.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..._version import __version__
from ...errors import CCMError, InvalidParameterError
from ...models import geometry
from ...models.objectives import OBJECTIVES
from ...optimize.radius import optimize_radius_batch
from ..experiment import limit_status, simulate_cases
from ..fields import FIELD_COLUMNS, case_seed, field_sensor, fly_field, random_field

# the interface of the sweep's modules; the public face is ccm_opt.sweep
__all__ = [
    "AXES",
    "FIELD_AXES",
    "FORMAT",
    "STATUS_DETAIL",
    "SWEEP_MODES",
    "SweepSpec",
    "chunk_function",
    "chunk_rows",
    "field_scenario",
    "identity_digest",
    "normalize",
    "register_chunk_mode",
    "run_chunk",
    "split_status",
]

AXES = ("speed", "detection_distance", "r_sphere", "obstacle_radius", "a_max")
"""The sweep's dimensions, in the order of the grid (C order: the last varies fastest)."""

FIELD_AXES = ("density", "sensor_range", "seed")
"""The dimensions of a field sweep (``mode="field"``): obstacles per km^2, the sensor's range
[m] (0.0 for the perfect sensor), and the replicate (the seed index, 0, 1, ...)."""

FORMAT = "ccm_opt.sweep/2"
"""The format of a sweep store, recorded in its manifest by :meth:`SweepSpec.identity`.

``/2``: ``status`` a short code beside a ``detail`` column, and a checksum of every chunk
file. ``/1`` (a status with its text, no checksums) is still read, not resumed."""

STATUS_DETAIL = {"status": "detail", "status_opt": "detail_opt"}
"""Each status column of a chunk and the column of its per-case text."""

SWEEP_MODES = ("kkt", "experiment", "field")
"""The modes of the sweeps themselves, computed by :func:`run_chunk`; other modes are
registered by the modules that define them (:func:`register_chunk_mode`)."""

_REGISTERED: dict[str, Callable] = {}

_RADIUS_COLUMNS = (
    "speed",
    "detection_distance",
    "r_sphere",
    "obstacle_radius",
    "a_max",
    "time_weight",
    "objective",
    "feasible",
    "status",
    "limit",
    "r2",
    "r_min",
    "r_max",
    "a_region2",
    "a_region13",
    "cost",
)


# ------------------------------------------------------------------------------ the spec
@dataclass(frozen=True)
class SweepSpec:
    """Everything a chunk needs: picklable, small, identical on every executor.

    Parameters
    ----------
    axes : dict of str to tuple of float
        The grid: for each swept one of :data:`AXES`, in that order, its values; for
        ``mode="field"`` the three :data:`FIELD_AXES`. Any sequence of numbers will do (a
        registered mode may give a ``range``, light to send to a worker): the identity
        records them as floats.
    mode : str
        ``"kkt"`` or ``"experiment"`` (:data:`~ccm_opt.studies.sweeps.run.MODES`), or
        ``"field"`` (:func:`~ccm_opt.studies.sweeps.run.sweep_fields`); or a mode that
        another module registered (:func:`register_chunk_mode`).
    options : dict
        The per-case options of the mode, plain numbers and strings (they are recorded in
        the manifest): ``objective``, ``time_weight`` and ``ipopt_options`` for ``kkt``;
        ``objective``, ``time_weight``, ``limit_tol`` and ``integrator_options`` for
        ``experiment``; ``kind``, ``base_seed``, ``field`` (the options of
        :func:`~ccm_opt.studies.fields.random_field`, ``a_max`` None for no limit) and
        ``sensor`` (its field of view and rate) for ``field``.
    chunk_size : int
        Cases per chunk.

    Examples
    --------
    >>> spec = SweepSpec(
    ...     {"speed": (50.0, 75.0), "detection_distance": (300.0,), "obstacle_radius": (50.0,),
    ...      "a_max": (49.03325,)},
    ...     "kkt",
    ...     {"objective": "thesis", "time_weight": 0.0, "ipopt_options": {}},
    ...     4096,
    ... )
    >>> spec.shape, spec.n_cases, spec.n_chunks
    ((2, 1, 1, 1), 2, 1)
    >>> spec.cases(0)["speed"]
    array([50., 75.])
    """

    axes: dict
    mode: str
    options: dict
    chunk_size: int

    @property
    def shape(self) -> tuple[int, ...]:
        """The number of values of each axis: the shape of the grid."""
        return tuple(len(v) for v in self.axes.values())

    @property
    def n_cases(self) -> int:
        """The number of cases: the size of the grid."""
        return math.prod(self.shape)

    @property
    def n_chunks(self) -> int:
        """The number of chunks (the last may be short)."""
        return -(-self.n_cases // self.chunk_size)

    def identity(self) -> dict:
        """What makes the sweep: the record of its store's manifest.

        Returns
        -------
        dict
            ``format`` (:data:`FORMAT`), ``ccm_opt_version``, ``mode``, ``axes`` (lists of
            floats), ``options`` and ``chunk_size``: plain JSON.
        """
        return {
            "format": FORMAT,
            "ccm_opt_version": __version__,
            "mode": self.mode,
            "axes": {k: [float(x) for x in v] for k, v in self.axes.items()},
            "options": self.options,
            "chunk_size": self.chunk_size,
        }

    @functools.cached_property
    def digest(self) -> str:
        """The SHA-256 of :meth:`identity` (:func:`identity_digest`), in hex.

        Computed once per spec (a spec is not changed after it is made): every chunk file
        written carries it, and the identity of a million-encounter assessment lists a
        million rows, so that hashing it at each write would cost more than the flights."""
        return identity_digest(self.identity())

    def cases(self, k: int) -> dict[str, np.ndarray]:
        """The cases of chunk ``k``.

        Parameters
        ----------
        k : int
            The chunk, from 0 to ``n_chunks - 1``.

        Returns
        -------
        dict of str to ndarray
            ``case`` (the flat indices in C order of the grid, int64) and the values of each
            axis at those cases.
        """
        start = k * self.chunk_size
        index = np.arange(start, min(start + self.chunk_size, self.n_cases))
        subs = np.unravel_index(index, self.shape)
        out = {"case": index.astype(np.int64)}
        for (name, values), sub in zip(self.axes.items(), subs, strict=True):
            out[name] = np.asarray(values, dtype=float)[sub]
        return out


def identity_digest(identity: dict) -> str:
    """The SHA-256 of a sweep's identity, as compact JSON with sorted keys, in hex.

    Parameters
    ----------
    identity : dict
        Plain JSON: :meth:`SweepSpec.identity`, or the same keys read from a manifest.

    Returns
    -------
    str
        64 hexadecimal digits: the tag of every chunk of the sweep.

    Examples
    --------
    >>> identity_digest({"b": 1, "a": [2.0]}) == identity_digest({"a": [2.0], "b": 1})
    True
    >>> len(identity_digest({}))
    64
    """
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def chunk_rows(spec: SweepSpec, k: int) -> int:
    """The number of cases, and so of rows, of chunk ``k``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    k : int
        The chunk.

    Returns
    -------
    int
        ``spec.chunk_size``, or fewer for the last chunk.

    Examples
    --------
    >>> spec = SweepSpec(
    ...     {"speed": (25.0, 50.0, 75.0), "detection_distance": (300.0,),
    ...      "obstacle_radius": (50.0,), "a_max": (49.03325,)},
    ...     "kkt",
    ...     {"objective": "thesis", "time_weight": 0.0, "ipopt_options": {}},
    ...     2,
    ... )
    >>> chunk_rows(spec, 0), chunk_rows(spec, 1)
    (2, 1)
    """
    return min(spec.chunk_size, spec.n_cases - k * spec.chunk_size)


# ------------------------------------------------------------------------------ chunk kinds
def register_chunk_mode(mode: str, compute: Callable) -> None:
    """Let the executors and :func:`run_chunk` compute the chunks of a mode beyond the sweeps'.

    Called by the module that defines the mode, when it is imported (registering the same
    function again is allowed).

    Parameters
    ----------
    mode : str
        The mode, as the :class:`SweepSpec` of that work names it; not one of
        :data:`SWEEP_MODES`.
    compute : callable
        ``compute(spec, k, stop=None)``: the table of chunk ``k`` of ``spec``, computed from
        the spec alone, with the dtypes of :func:`normalize` (``stop`` as in
        :func:`run_chunk`). A function defined at the top level of an importable module: a
        worker process receives it by its module and name, and imports the module.

    Returns
    -------
    None

    Raises
    ------
    InvalidParameterError
        For a mode that is not a non-empty string, is a sweep mode, or is registered already
        to another function; for a ``compute`` that is not a top-level function of a module.

    Examples
    --------
    >>> register_chunk_mode("kkt", len)
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: mode='kkt': is a sweep's own mode ...
    """
    if not isinstance(mode, str) or not mode:
        raise InvalidParameterError("mode", mode, "must be a non-empty string")
    if mode in SWEEP_MODES:
        raise InvalidParameterError(
            "mode", mode, f"is a sweep's own mode {SWEEP_MODES}: choose another name"
        )
    module = getattr(compute, "__module__", None)
    qualname = getattr(compute, "__qualname__", "")
    if not callable(compute) or not module or module == "__main__" or "<" in qualname:
        raise InvalidParameterError(
            "compute",
            compute,
            "must be a function defined at the top level of an importable module "
            "(a worker process imports it by name)",
        )
    held = _REGISTERED.get(mode)
    if held is not None and held is not compute:
        raise InvalidParameterError(
            "mode", mode, f"is registered already, to {held.__module__}.{held.__qualname__}"
        )
    _REGISTERED[mode] = compute


def chunk_function(mode: str) -> Callable:
    """The function computing a chunk of ``mode``: :func:`run_chunk` or a registered one.

    Parameters
    ----------
    mode : str
        One of :data:`SWEEP_MODES`, or a mode registered by :func:`register_chunk_mode`
        (whose module has been imported in this process).

    Returns
    -------
    callable
        ``f(spec, k, stop=None)``, the table of chunk ``k``.

    Raises
    ------
    InvalidParameterError
        For a mode neither a sweep's nor registered.

    Examples
    --------
    >>> chunk_function("kkt") is run_chunk
    True
    >>> chunk_function("guess")
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: mode='guess': has no chunk function: ...
    """
    if mode in SWEEP_MODES:
        return run_chunk
    try:
        return _REGISTERED[mode]
    except (KeyError, TypeError):
        known = [*SWEEP_MODES, *_REGISTERED]
        raise InvalidParameterError(
            "mode", mode, f"has no chunk function: one of {known}, or import its module"
        ) from None


# ------------------------------------------------------------------------------ computing
def run_chunk(spec: SweepSpec, k: int, stop=None) -> pd.DataFrame:
    """Compute chunk ``k``; a case that fails is recorded with its status, never raised.

    A case whose solve or simulation raises an :class:`Exception` is a row with the status
    ``"Failed"`` and the error in ``detail``; an interrupt (:class:`KeyboardInterrupt`, not an
    :class:`Exception`) is never a row: it propagates, and the chunk has no table. A chunk of
    a registered mode is computed by its function (:func:`chunk_function`).

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    k : int
        The chunk, from 0 to ``spec.n_chunks - 1``.
    stop : callable, optional
        Called without arguments after each simulated case: it raises
        :class:`KeyboardInterrupt` to stop the chunk (the executors' Ctrl-C).

    Returns
    -------
    pandas.DataFrame
        One row per case of the chunk: ``case`` then the mode's columns (see
        :func:`~ccm_opt.studies.sweeps.run.sweep`), each status a short code beside its
        ``detail`` (:func:`split_status`), with the dtypes of :func:`normalize`.

    Examples
    --------
    >>> spec = SweepSpec(
    ...     {"speed": (50.0, 75.0), "detection_distance": (300.0,), "obstacle_radius": (50.0,),
    ...      "a_max": (49.03325,)},
    ...     "kkt",
    ...     {"objective": "thesis", "time_weight": 0.0, "ipopt_options": {}},
    ...     4096,
    ... )
    >>> frame = run_chunk(spec, 0)
    >>> frame["case"].tolist(), frame["active"].tolist()
    ([0, 1], ['interior', 'interior'])
    >>> round(float(frame["r_sphere"][1]), 2)
    157.04
    """
    if spec.mode not in SWEEP_MODES:
        return chunk_function(spec.mode)(spec, k, stop)
    c, o = spec.cases(k), spec.options
    if spec.mode == "field":
        frame = _fly_fields(c, o, stop)
    elif spec.mode == "experiment":
        weight = o["time_weight"] if o["objective"] == "energy_time" else None
        cases = [c[n] for n in ("speed", "detection_distance", "r_sphere", "obstacle_radius")]
        done = None if stop is None else (lambda n: stop())
        frame = simulate_cases(
            *cases,
            c["a_max"],
            objective=o["objective"],
            time_weight=weight,
            limit_tol=o["limit_tol"],
            progress=done,
            max_cases=len(c["case"]),  # the sweep checked its size
            **o["integrator_options"],
        )
    elif "r_sphere" in spec.axes:
        frame = _evaluate_radii(c, o)
    else:
        frame = _solve_cases(c, o)
    frame.insert(0, "case", c["case"])
    return normalize(split_status(frame))


def field_scenario(options: dict, density: float, seed: int):
    """The field of one case of a field sweep, rebuilt from the sweep's options.

    Parameters
    ----------
    options : dict
        The sweep's options (``SweepResult.options``, or those of a store's manifest).
    density : float
        The case's density [1/km^2] (its ``density`` column).
    seed : int
        The case's replicate (its ``seed`` column).

    Returns
    -------
    Scenario
        ``random_field(density, kind=options["kind"], seed=case_seed(options["base_seed"],
        seed), **options["field"])``: the field the case flew.

    Examples
    --------
    >>> from ccm_opt.studies.fields import case_seed, random_field
    >>> options = {"kind": "static", "base_seed": 7, "field": {"length": 900.0}}
    >>> field_scenario(options, 4.0, 2) == random_field(4.0, length=900.0, seed=case_seed(7, 2))
    True
    """
    field_kw = dict(options["field"])
    if "a_max" in field_kw and field_kw["a_max"] is None:  # JSON has no inf: None is no limit
        field_kw["a_max"] = math.inf
    seed = case_seed(int(options["base_seed"]), int(seed))
    return random_field(float(density), kind=options["kind"], seed=seed, **field_kw)


_CASE_ERRORS = (CCMError, RuntimeError, ArithmeticError, np.linalg.LinAlgError)


def _fly_fields(c: dict, opts: dict, stop) -> pd.DataFrame:
    """Each case's field, drawn from its seed and flown; a case that fails is a row."""
    rows = []
    for density, sensor_range, seed in zip(
        c["density"], c["sensor_range"], c["seed"], strict=True
    ):
        head = {"density": float(density), "sensor_range": float(sensor_range), "seed": int(seed)}
        try:
            field = field_scenario(opts, density, int(seed))
            head["name"] = field.name
            row = fly_field(field, field_sensor(float(sensor_range), **opts["sensor"]))
        except _CASE_ERRORS as err:  # recorded, the sweep goes on (an interrupt is no error)
            head.setdefault("name", "")
            row = {key: math.nan for key in FIELD_COLUMNS}
            row.update(
                status="Failed", detail=f"{type(err).__name__}: {err}"[:300], succeeded=False
            )
            for key in (
                "n_obstacles",
                "n_detected",
                "n_maneuvers",
                "n_resized",
                "integrator_calls",
            ):
                row[key] = 0
        rows.append({**head, **row})
        if stop is not None:
            stop()
    return pd.DataFrame(rows)


def _batch(c: dict, opts: dict) -> pd.DataFrame:
    w = opts["time_weight"] if opts["objective"] == "energy_time" else None
    cases = [c[n] for n in ("speed", "detection_distance", "obstacle_radius", "a_max")]
    return optimize_radius_batch(
        *cases, objective=opts["objective"], threads=1, time_weight=w, **opts["ipopt_options"]
    )


def _solve_cases(c: dict, opts: dict) -> pd.DataFrame:
    try:
        return _batch(c, opts)
    except Exception:  # not expected; keep the cases that do solve (an interrupt is no Exception)
        rows = []
        for i in range(c["case"].size):
            one = {k: v[i : i + 1] for k, v in c.items()}
            try:
                rows.append(_batch(one, opts))
            except Exception as err:
                row = {k: float(one[k][0]) for k in AXES if k in one}
                row.update(objective=opts["objective"], method="kkt", feasible=False)
                row.update(status="Failed", detail=f"{type(err).__name__}: {err}")
                rows.append(pd.DataFrame([row]))
        return pd.concat(rows, ignore_index=True)


def _evaluate_radii(c: dict, opts: dict) -> pd.DataFrame:
    """Given radii in closed form (Eqs. 4.8, 6.9-6.14), beside the KKT optimum of each case."""
    v, dd, rs, ro, am = (c[k] for k in AXES)
    objective, w = opts["objective"], opts["time_weight"]
    r_min, r_max, k2, r13 = (np.atleast_1d(a) for a in geometry.radius_bounds(v, dd, ro, am))
    flown = rs < dd
    r2 = np.where(flown, np.atleast_1d(geometry.r2(dd, np.where(flown, rs, 0.5 * dd))), np.nan)
    a2 = np.atleast_1d(geometry.lateral_acceleration(v, rs))
    a13 = np.where(flown, v**2 / np.where(flown, r2, 1.0), np.inf)
    cost = np.where(
        flown,
        np.atleast_1d(OBJECTIVES[objective](v, dd, np.where(flown, rs, 0.5 * dd), w)),
        np.nan,
    )
    broken = {"a_region2": rs < k2, "a_region13": rs > r13}
    broken.update(obstacle=rs < ro, detection=rs > dd)
    limit = [",".join(n for n, b in broken.items() if b[i]) for i in range(v.size)]
    status = [limit_status(lim, "Evaluated") for lim in limit]
    # the KKT optimum of each distinct (speed, dd, obstacle radius, a_max) of the chunk
    names = ("speed", "detection_distance", "obstacle_radius", "a_max")
    uniq, inverse = np.unique(np.column_stack([c[n] for n in names]), axis=0, return_inverse=True)
    sub = {"case": np.arange(len(uniq)), **{n: uniq[:, j] for j, n in enumerate(names)}}
    opt = _solve_cases(sub, opts).iloc[inverse.ravel()]
    feasible = (r_min <= rs) & (rs <= r_max)
    values = [
        v,
        dd,
        rs,
        ro,
        am,
        np.full(v.size, w),
        [objective] * v.size,
        feasible,
        status,
        limit,
        r2,
        r_min,
        r_max,
        a2,
        a13,
        cost,
    ]
    frame = pd.DataFrame(dict(zip(_RADIUS_COLUMNS, values, strict=True)))
    for key in ("r_sphere", "cost", "active", "status", "detail"):
        if key in opt:  # the batch solve gives each status's text apart
            frame[f"{key}_opt"] = opt[key].to_numpy()
    return frame


def split_status(frame: pd.DataFrame) -> pd.DataFrame:
    """Each status column as a short code, its per-case text in a ``detail`` column beside it.

    A status written ``"Code: text"`` (as a case's producer may give it, and as stores of
    format ``ccm_opt.sweep/1`` hold it) becomes the code ``Code``, and ``text`` goes to the
    detail column of :data:`STATUS_DETAIL` (made, right after the status, if absent); a
    status that is a code already keeps its detail, ``""`` when there is none.

    Parameters
    ----------
    frame : pandas.DataFrame
        A chunk's table.

    Returns
    -------
    pandas.DataFrame
        A copy, with the status columns as codes and their detail columns as text.

    Examples
    --------
    >>> import pandas as pd
    >>> frame = pd.DataFrame({"status": ["Simulated", "Infeasible_Limits: breaks the ..."]})
    >>> out = split_status(frame)
    >>> out["status"].tolist(), out["detail"].tolist()
    (['Simulated', 'Infeasible_Limits'], ['', 'breaks the ...'])
    """
    frame = frame.copy()
    for status, detail in STATUS_DETAIL.items():
        if status not in frame.columns:
            continue
        text = frame[status].astype(object).where(frame[status].notna(), "").astype(str)
        if detail not in frame.columns:
            frame.insert(frame.columns.get_loc(status) + 1, detail, "")
        given = frame[detail].astype(object).where(frame[detail].notna(), "").astype(str)
        parts = text.str.partition(": ")
        joined = (parts[1] != "") & (given == "")
        frame[status] = parts[0].where(joined, text).to_numpy()
        frame[detail] = parts[2].where(joined, given).to_numpy()
    return frame


def normalize(frame: pd.DataFrame) -> pd.DataFrame:
    """One dtype per kind of column, whether built in memory or read from Parquet.

    Parameters
    ----------
    frame : pandas.DataFrame
        A chunk's table, as computed or as read back from its Parquet file.

    Returns
    -------
    pandas.DataFrame
        A copy with a fresh index: text columns as strings (a missing value as ``""``),
        floats as float64, integers as int64; other columns (booleans) as they were.

    Examples
    --------
    >>> import numpy as np
    >>> import pandas as pd
    >>> frame = pd.DataFrame({"n": np.array([1, 2], dtype=np.int32), "s": ["a", None]})
    >>> out = normalize(frame)
    >>> str(out["n"].dtype), out["s"].tolist()
    ('int64', ['a', ''])
    """
    frame = frame.reset_index(drop=True)
    for col in frame.columns:
        kind = frame[col].dtype.kind
        if kind in "OSUT" or str(frame[col].dtype) in ("str", "string"):
            frame[col] = frame[col].astype(object).where(frame[col].notna(), "").astype(str)
        elif kind == "f":
            frame[col] = frame[col].astype(np.float64)
        elif kind in "iu":
            frame[col] = frame[col].astype(np.int64)
    return frame
