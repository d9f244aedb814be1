"""The checkpoint store of a sweep: a manifest and one Parquet file per finished chunk.

The store is a directory with a ``manifest.json`` (the sweep's identity,
:meth:`~ccm_opt.studies.sweeps.chunks.SweepSpec.identity`, and its digest) and one Parquet
file per finished chunk, each written under a temporary name and renamed atomically, and
tagged with the sweep's digest, its chunk and its number of rows; a store of another sweep is
refused, never mixed, and a truncated or foreign chunk file is recomputed. The public face is
:mod:`ccm_opt.studies.sweeps`.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from pathlib import Path

import pandas as pd

from ...errors import InvalidParameterError
from .chunks import SweepSpec, chunk_rows, normalize

# the interface of the sweep's modules; the public face is ccm_opt.sweep
__all__ = ["MANIFEST", "chunk_name", "prepare_store", "read_chunks", "valid_chunk", "write_chunk"]

MANIFEST = "manifest.json"
"""The name of a store's manifest: the sweep's identity, digest and size, as JSON."""


def chunk_name(k: int) -> str:
    """The name of the Parquet file of chunk ``k`` in a store.

    Parameters
    ----------
    k : int
        The chunk.

    Returns
    -------
    str
        ``chunk-NNNNNN.parquet``, ``k`` in six digits.

    Examples
    --------
    >>> chunk_name(3)
    'chunk-000003.parquet'
    """
    return f"chunk-{k:06d}.parquet"


def _differences(old: dict, new: dict) -> list[str]:
    diffs = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict) and key in ("axes", "options"):
            diffs += [f"{key}.{d}" for d in _differences(a, b)]
        elif a != b:
            diffs.append(key)
    return diffs


def prepare_store(store, spec: SweepSpec, resume: bool) -> tuple[Path, set[int]]:
    """Check that ``store`` can be written and holds this sweep (or nothing); list its chunks.

    A store of another sweep is refused, never mixed. A new store gets its manifest; the
    temporary files of an interrupted write are removed, and so is a chunk file that is not
    valid (:func:`valid_chunk`), to be recomputed.

    Parameters
    ----------
    store : str or path-like
        The store's directory; made if absent.
    spec : SweepSpec
        The sweep.
    resume : bool
        Whether a store that already holds this sweep may be carried on.

    Returns
    -------
    path : pathlib.Path
        The store's directory.
    done : set of int
        The finished chunks found in the store.

    Raises
    ------
    InvalidParameterError
        For ``store``: it cannot be written, its manifest cannot be read, it holds this sweep
        and ``resume`` is false, it holds another sweep, or it is a directory of other files.

    Examples
    --------
    >>> import tempfile
    >>> from ccm_opt.studies.sweeps.chunks import SweepSpec
    >>> spec = SweepSpec(
    ...     {"speed": (50.0, 75.0), "detection_distance": (300.0,), "obstacle_radius": (50.0,),
    ...      "a_max": (49.03325,)},
    ...     "kkt",
    ...     {"objective": "thesis", "time_weight": 0.0, "ipopt_options": {}},
    ...     4096,
    ... )
    >>> path, done = prepare_store(tempfile.mkdtemp(), spec, resume=False)
    >>> [p.name for p in path.iterdir()], done
    (['manifest.json'], set())
    >>> prepare_store(path, spec, resume=True)[1]
    set()
    """
    path = Path(store)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".probe-{uuid.uuid4().hex}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as err:
        raise InvalidParameterError("store", str(store), f"cannot be written: {err}") from None
    manifest = path / MANIFEST
    identity = spec.identity()
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, ValueError) as err:
            raise InvalidParameterError(
                "store", str(store), f"has an unreadable {MANIFEST}: {err}"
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
                f"is not empty and has no {MANIFEST} "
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
        file = path / chunk_name(k)
        if file.exists():
            if valid_chunk(file, spec, k):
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


def write_chunk(path: Path, spec: SweepSpec, k: int, frame: pd.DataFrame) -> None:
    """Write the table of chunk ``k`` to the store, atomically, tagged as this sweep's.

    Parameters
    ----------
    path : pathlib.Path
        The store's directory (from :func:`prepare_store`).
    spec : SweepSpec
        The sweep.
    k : int
        The chunk.
    frame : pandas.DataFrame
        Its table (from :func:`~ccm_opt.studies.sweeps.chunks.run_chunk`).

    Returns
    -------
    None
        The file :func:`chunk_name` of ``k`` is in ``path``, with the sweep's digest, ``k``
        and the number of rows in its Parquet metadata.

    Examples
    --------
    >>> import tempfile
    >>> from ccm_opt.studies.sweeps.chunks import SweepSpec, run_chunk
    >>> spec = SweepSpec(
    ...     {"speed": (50.0, 75.0), "detection_distance": (300.0,), "obstacle_radius": (50.0,),
    ...      "a_max": (49.03325,)},
    ...     "kkt",
    ...     {"objective": "thesis", "time_weight": 0.0, "ipopt_options": {}},
    ...     4096,
    ... )
    >>> path, _ = prepare_store(tempfile.mkdtemp(), spec, resume=False)
    >>> write_chunk(path, spec, 0, run_chunk(spec, 0))
    >>> sorted(p.name for p in path.iterdir())
    ['chunk-000000.parquet', 'manifest.json']
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False)
    tag = json.dumps({"digest": spec.digest, "chunk": k, "rows": len(frame)}).encode()
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), b"ccm_opt": tag})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    _atomic_write(path / chunk_name(k), sink.getvalue().to_pybytes())


def valid_chunk(file: Path, spec: SweepSpec, k: int) -> bool:
    """Whether ``file`` is chunk ``k`` of this sweep, whole.

    Parameters
    ----------
    file : pathlib.Path
        A chunk file of the store.
    spec : SweepSpec
        The sweep.
    k : int
        The chunk it should be.

    Returns
    -------
    bool
        True when its tag names this sweep's digest, ``k`` and the chunk's number of rows
        (:func:`~ccm_opt.studies.sweeps.chunks.chunk_rows`), and it has that many; False for
        a file that is truncated, foreign or of another chunk or sweep.

    Examples
    --------
    >>> import tempfile
    >>> from ccm_opt.studies.sweeps.chunks import SweepSpec, run_chunk
    >>> spec = SweepSpec(
    ...     {"speed": (50.0, 75.0), "detection_distance": (300.0,), "obstacle_radius": (50.0,),
    ...      "a_max": (49.03325,)},
    ...     "kkt",
    ...     {"objective": "thesis", "time_weight": 0.0, "ipopt_options": {}},
    ...     4096,
    ... )
    >>> path, _ = prepare_store(tempfile.mkdtemp(), spec, resume=False)
    >>> write_chunk(path, spec, 0, run_chunk(spec, 0))
    >>> file = path / chunk_name(0)
    >>> valid_chunk(file, spec, 0)
    True
    >>> _ = file.write_bytes(file.read_bytes()[:100])  # truncated
    >>> valid_chunk(file, spec, 0)
    False
    """
    import pyarrow.parquet as pq

    try:
        meta = pq.ParquetFile(file).metadata
        tag = json.loads(meta.metadata[b"ccm_opt"])
    except Exception:  # truncated or foreign: recompute it
        return False
    expected = {"digest": spec.digest, "chunk": k, "rows": chunk_rows(spec, k)}
    return tag == expected and meta.num_rows == expected["rows"]


def read_chunks(path: Path, chunks) -> list[pd.DataFrame]:
    """Read chunks of the store, with the dtypes they had when computed.

    Parameters
    ----------
    path : pathlib.Path
        The store's directory.
    chunks : iterable of int
        The chunks to read (their files must exist).

    Returns
    -------
    list of pandas.DataFrame
        Their tables, in the order of ``chunks``, normalized by
        :func:`~ccm_opt.studies.sweeps.chunks.normalize`.

    Examples
    --------
    >>> import tempfile
    >>> from ccm_opt.studies.sweeps.chunks import SweepSpec, run_chunk
    >>> spec = SweepSpec(
    ...     {"speed": (50.0, 75.0), "detection_distance": (300.0,), "obstacle_radius": (50.0,),
    ...      "a_max": (49.03325,)},
    ...     "kkt",
    ...     {"objective": "thesis", "time_weight": 0.0, "ipopt_options": {}},
    ...     4096,
    ... )
    >>> path, _ = prepare_store(tempfile.mkdtemp(), spec, resume=False)
    >>> frame = run_chunk(spec, 0)
    >>> write_chunk(path, spec, 0, frame)
    >>> [back] = read_chunks(path, [0])
    >>> back.equals(frame)
    True
    """
    import pyarrow.parquet as pq

    return [normalize(pq.read_table(path / chunk_name(k)).to_pandas()) for k in chunks]
