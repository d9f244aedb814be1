"""The machinery of a sweep: its chunks, their checkpoint store and the executors.

A :class:`_Spec` (grid, mode, options, chunk size) defines a sweep; :func:`_run_chunk` computes
one chunk from the spec alone, so any process can; the store is a directory with a
``manifest.json`` and one Parquet file per finished chunk, each written under a temporary name
and renamed atomically; :func:`_execute` runs chunks serially, on local worker processes or
on a Dask cluster. The public face is :mod:`ccm_opt.studies.sweeps`.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..._casadi import interruptible
from ..._version import __version__
from ...errors import InvalidParameterError
from ...models import geometry
from ...models.objectives import OBJECTIVES
from ...optimize.radius import optimize_radius_batch
from ..experiment import limit_status, simulate_cases

__all__: list[str] = []  # private: the public face is ccm_opt.sweep

AXES = ("speed", "detection_distance", "r_sphere", "obstacle_radius", "a_max")
"""The sweep's dimensions, in the order of the grid (C order: the last varies fastest)."""

_FORMAT = "ccm_opt.sweep/1"
_MANIFEST = "manifest.json"
_CONNECT_TIMEOUT = 3.0
_RADIUS_COLUMNS = (
    "speed", "detection_distance", "r_sphere", "obstacle_radius", "a_max", "time_weight",
    "objective", "feasible", "status", "limit", "r2", "r_min", "r_max", "a_region2",
    "a_region13", "cost",
)  # fmt: skip


# ------------------------------------------------------------------------------ the spec
@dataclass(frozen=True)
class _Spec:
    """Everything a chunk needs: picklable, small, identical on every executor."""

    axes: dict
    mode: str
    options: dict
    chunk_size: int

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.axes.values())

    @property
    def n_cases(self) -> int:
        return math.prod(self.shape)

    @property
    def n_chunks(self) -> int:
        return -(-self.n_cases // self.chunk_size)

    def identity(self) -> dict:
        return {
            "format": _FORMAT,
            "ccm_opt_version": __version__,
            "mode": self.mode,
            "axes": {k: [float(x) for x in v] for k, v in self.axes.items()},
            "options": self.options,
            "chunk_size": self.chunk_size,
        }

    @property
    def digest(self) -> str:
        text = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def cases(self, k: int) -> dict[str, np.ndarray]:
        start = k * self.chunk_size
        index = np.arange(start, min(start + self.chunk_size, self.n_cases))
        subs = np.unravel_index(index, self.shape)
        out = {"case": index.astype(np.int64)}
        for (name, values), sub in zip(self.axes.items(), subs, strict=True):
            out[name] = np.asarray(values, dtype=float)[sub]
        return out


def _run_chunk(spec: _Spec, k: int) -> pd.DataFrame:
    """Compute chunk ``k``; a case that fails is recorded with its status, never raised."""
    c, o = spec.cases(k), spec.options
    if spec.mode == "experiment":
        weight = o["time_weight"] if o["objective"] == "energy_time" else None
        cases = [c[n] for n in ("speed", "detection_distance", "r_sphere", "obstacle_radius")]
        frame = simulate_cases(*cases, c["a_max"], objective=o["objective"], time_weight=weight,
                               limit_tol=o["limit_tol"], **o["integrator_options"])  # fmt: skip
    elif "r_sphere" in spec.axes:
        frame = _evaluate_radii(c, o)
    else:
        frame = _solve_cases(c, o)
    frame.insert(0, "case", c["case"])
    return _normalize(frame)


def _batch(c: dict, opts: dict) -> pd.DataFrame:
    w = opts["time_weight"] if opts["objective"] == "energy_time" else None
    cases = [c[n] for n in ("speed", "detection_distance", "obstacle_radius", "a_max")]
    return optimize_radius_batch(
        *cases, objective=opts["objective"], threads=1, time_weight=w, **opts["ipopt_options"]
    )


def _solve_cases(c: dict, opts: dict) -> pd.DataFrame:
    try:
        return _batch(c, opts)
    except Exception:  # not expected; keep the cases that do solve
        rows = []
        for i in range(c["case"].size):
            one = {k: v[i : i + 1] for k, v in c.items()}
            try:
                rows.append(_batch(one, opts))
            except Exception as err:
                row = {k: float(one[k][0]) for k in AXES if k in one}
                row.update(objective=opts["objective"], method="kkt", feasible=False)
                row["status"] = f"Failed: {type(err).__name__}: {err}"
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
    values = [v, dd, rs, ro, am, np.full(v.size, w), [objective] * v.size, feasible, status,
              limit, r2, r_min, r_max, a2, a13, cost]  # fmt: skip
    frame = pd.DataFrame(dict(zip(_RADIUS_COLUMNS, values, strict=True)))
    for key in ("r_sphere", "cost", "active", "status"):
        frame[f"{key}_opt"] = opt[key].to_numpy()
    return frame


def _normalize(frame: pd.DataFrame) -> pd.DataFrame:
    """One dtype per kind of column, whether built in memory or read from Parquet."""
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


# ------------------------------------------------------------------------------ the store
def _chunk_name(k: int) -> str:
    return f"chunk-{k:06d}.parquet"


def _chunk_rows(spec: _Spec, k: int) -> int:
    return min(spec.chunk_size, spec.n_cases - k * spec.chunk_size)


def _differences(old: dict, new: dict) -> list[str]:
    diffs = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict) and key in ("axes", "options"):
            diffs += [f"{key}.{d}" for d in _differences(a, b)]
        elif a != b:
            diffs.append(key)
    return diffs


def _prepare_store(store, spec: _Spec, resume: bool) -> tuple[Path, set[int]]:
    """Check that ``store`` can be written and holds this sweep (or nothing); return the
    finished chunks. A store of another sweep is refused, never mixed."""
    path = Path(store)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".probe-{uuid.uuid4().hex}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise InvalidParameterError("store", str(store), f"cannot be written: {err}") from None
    manifest = path / _MANIFEST
    identity = spec.identity()
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, ValueError) as err:
            raise InvalidParameterError(
                "store", str(store), f"has an unreadable {_MANIFEST}: {err}"
            ) from None
        if not resume:
            raise InvalidParameterError(
                "store",
                str(store),
                "already holds a sweep: pass resume=True (CLI --resume) "
                "to carry it on, or choose another store path",
            )
        diffs = _differences({k: old.get(k) for k in identity}, identity)
        if diffs:
            raise InvalidParameterError(
                "store",
                str(store),
                f"was made by a different sweep (differs in "
                f"{', '.join(diffs)}); use another store path, or the same grid and options "
                "to resume it",
            )
    else:
        others = [p.name for p in path.iterdir() if not p.name.startswith(".")]
        if others:
            raise InvalidParameterError(
                "store",
                str(store),
                f"is not empty and has no {_MANIFEST} "
                f"(found {others[0]!r}): it is not a sweep store",
            )
        record = {
            **identity,
            "digest": spec.digest,
            "n_cases": spec.n_cases,
            "n_chunks": spec.n_chunks,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        _atomic_write(manifest, json.dumps(record, indent=1).encode())
    for stale in path.glob(".*.tmp"):  # left by an interrupted write
        stale.unlink(missing_ok=True)
    done = set()
    for k in range(spec.n_chunks):
        file = path / _chunk_name(k)
        if file.exists():
            if _valid_chunk(file, spec, k):
                done.add(k)
            else:
                file.unlink()
    return path, done


def _atomic_write(final: Path, payload: bytes) -> None:
    tmp = final.parent / f".{final.name}.{uuid.uuid4().hex}.tmp"
    with open(tmp, "wb") as fh:
        fh.write(payload)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, final)


def _write_chunk(path: Path, spec: _Spec, k: int, frame: pd.DataFrame) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False)
    tag = json.dumps({"digest": spec.digest, "chunk": k, "rows": len(frame)}).encode()
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), b"ccm_opt": tag})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    _atomic_write(path / _chunk_name(k), sink.getvalue().to_pybytes())


def _valid_chunk(file: Path, spec: _Spec, k: int) -> bool:
    import pyarrow.parquet as pq

    try:
        meta = pq.ParquetFile(file).metadata
        tag = json.loads(meta.metadata[b"ccm_opt"])
    except Exception:  # truncated or foreign: recompute it
        return False
    expected = {"digest": spec.digest, "chunk": k, "rows": _chunk_rows(spec, k)}
    return tag == expected and meta.num_rows == expected["rows"]


def _read_chunks(path: Path, chunks) -> list[pd.DataFrame]:
    import pyarrow.parquet as pq

    return [_normalize(pq.read_table(path / _chunk_name(k)).to_pandas()) for k in chunks]


# ------------------------------------------------------------------------------ executors
def _connect(scheduler):
    """A running ``distributed.Client`` for ``scheduler`` (and whether we own it), or raise
    naming the address: a short TCP probe first, then the client with a short timeout."""
    try:
        import distributed
    except ImportError:
        raise InvalidParameterError(
            "scheduler", scheduler, "needs dask and distributed: pip install 'ccm_opt[dask]'"
        ) from None
    if isinstance(scheduler, distributed.Client):
        if scheduler.status != "running":
            raise InvalidParameterError("scheduler", scheduler, "the client is not running")
        return scheduler, False
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise InvalidParameterError(
            "scheduler", scheduler, "must be an address such as 'tcp://host:8786' or a Client"
        )
    proto, _, rest = scheduler.rpartition("://")
    if proto in ("", "tcp"):
        import socket

        host, _, port = rest.rpartition(":")
        try:
            socket.create_connection((host or "127.0.0.1", int(port)), _CONNECT_TIMEOUT).close()
        except (OSError, ValueError) as err:
            raise InvalidParameterError(
                "scheduler", scheduler, f"cannot reach the Dask scheduler: {err}"
            ) from None
    try:
        client = distributed.Client(
            scheduler, timeout=f"{_CONNECT_TIMEOUT}s", set_as_default=False
        )
    except (OSError, TimeoutError, ValueError) as err:
        raise InvalidParameterError(
            "scheduler", scheduler, f"cannot reach the Dask scheduler: {err}"
        ) from None
    return client, True


def _execute(spec: _Spec, todo: list[int], workers: int, client, on_done) -> list:
    """Run the chunks ``todo``; ``on_done(k, frame)`` in this process as each finishes.
    Returns the chunks that failed as a whole, with their errors."""
    failures = []
    if client is None and workers <= 1:
        for k in todo:
            with interruptible():  # a Ctrl-C that a library swallowed still stops the sweep
                try:
                    frame = _run_chunk(spec, k)
                except Exception as err:
                    failures.append((k, err))
                    continue
                on_done(k, frame)
        return failures
    if client is None:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(min(workers, len(todo)), _context()) as pool:
            futures = {pool.submit(_run_chunk, spec, k): k for k in todo}
            try:
                _collect(as_completed(futures), futures, on_done, failures)
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
        return failures
    import distributed

    tag = f"ccm_opt-sweep-{spec.digest[:12]}-{uuid.uuid4().hex[:8]}"
    with client.as_current():
        futures = {client.submit(_run_chunk, spec, k, key=f"{tag}-{k}"): k for k in todo}
        try:
            _collect(distributed.as_completed(list(futures)), futures, on_done, failures)
        except BaseException:
            client.cancel(list(futures))
            raise
    return failures


def _context():
    """Start method of the worker processes: never a plain fork of this process, whose CasADi
    and Ipopt state (threads, solver memory) may be mid-flight. A forkserver that has only
    imported ccm_opt forks workers in milliseconds and survives between pools; where there is
    none (Windows), workers are spawned."""
    import multiprocessing

    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["ccm_opt._sweep_engine"])
        return context
    return multiprocessing.get_context("spawn")


def _collect(finished, futures: dict, on_done, failures: list) -> None:
    for fut in finished:
        k = futures[fut]
        try:
            frame = fut.result()
        except Exception as err:  # a lost process or worker: the chunk is redone on resume
            failures.append((k, err))
            continue
        on_done(k, frame)
