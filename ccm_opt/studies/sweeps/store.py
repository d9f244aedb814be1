"""The checkpoint store of a sweep: a manifest, one Parquet file per finished chunk, checksums.

The store is a directory with a ``manifest.json`` (the sweep's identity,
:meth:`~ccm_opt.studies.sweeps.chunks.SweepSpec.identity`, and its digest), one Parquet file
per finished chunk, tagged with the sweep's digest, its chunk and its number of rows, and
``chunks.sha256``, the SHA-256 of each chunk file (the format of ``sha256sum``, so
``sha256sum -c chunks.sha256`` checks a store by hand).

- One writer at a time: a sweep holds an exclusive lock on the store's ``.lock`` file for as
  long as it runs (:func:`open_store`); a second writer is refused with
  :class:`~ccm_opt.errors.StoreLockedError`, never merged. The lock is the operating
  system's (``flock``): it ends with the process that holds it, however it ends (``kill -9``
  included), so a store is never locked by a dead process.
- Every file is written under a temporary name unique to its writer (its process id and a
  random part) and renamed atomically; a reader never sees a half-written file, and clean-up
  removes only the temporary files of processes that no longer run.
- A chunk counts only when its file is whole, end to end: its checksum matches the one
  recorded when it was written and it reads back as this sweep's chunk. A chunk file that
  does not is recomputed on resume, and reported as damaged by :func:`read_store`, which reads
  without the lock and so sees a store being written as incomplete, never mixed.

The public face is :mod:`ccm_opt.studies.sweeps`.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import time
import uuid
from pathlib import Path

import pandas as pd

from ..._validation import path_value, writable_folder
from ...errors import InvalidParameterError, StoreLockedError
from .chunks import FORMAT, SweepSpec, chunk_rows, identity_digest, normalize, split_status

try:  # POSIX
    import fcntl
except ImportError:  # Windows: a byte-range lock of the C runtime instead
    fcntl = None
    import msvcrt

# the interface of the sweep's modules; the public face is ccm_opt.sweep
__all__ = [
    "CHECKSUMS",
    "LOCK",
    "MANIFEST",
    "check_store",
    "chunk_name",
    "open_store",
    "read_store",
    "write_chunk",
]

MANIFEST = "manifest.json"
"""The name of a store's manifest: the sweep's identity, digest and size, as JSON."""

CHECKSUMS = "chunks.sha256"
"""The name of a store's checksums: one ``<sha256>  <chunk file>`` line per chunk written."""

LOCK = ".lock"
"""The name of a store's lock file; it holds the process id of the sweep writing it."""

_READABLE = ("ccm_opt.sweep/1", FORMAT)  # the store formats this version reads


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


# ------------------------------------------------------------------------------ the path
def check_store(store) -> Path:
    """Check a store's path before any work: a path, a folder (or none yet), writable.

    Nothing is made: the store's folder is created by :func:`open_store`.

    Parameters
    ----------
    store : str or os.PathLike
        The store's directory.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InvalidParameterError
        For ``store``: not a path, a file in the way, or a folder (or, for a new store, the
        nearest existing folder above it) that cannot be written.

    Examples
    --------
    >>> import tempfile
    >>> check_store(tempfile.mkdtemp() + "/new/store").name
    'store'
    >>> check_store(5)
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: store=5: must be a folder path (str or os.PathLike)
    """
    path = path_value("store", store, "folder")
    folder = path
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise InvalidParameterError(
            "store", str(store), f"cannot be written: {str(folder)!r} is a file, not a folder"
        )
    writable_folder("store", store, folder)
    return path


# ------------------------------------------------------------------------------ the lock
def _lock(fd: int) -> bool:
    """Take the exclusive lock of an open lock file without waiting; False if it is held."""
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        else:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
    except OSError:  # BlockingIOError (POSIX), PermissionError (Windows)
        return False
    return True


def _holder(path: Path) -> int | None:
    """The process id in a held lock file; the holder writes it just after it locks, so a
    writer refused at that moment looks again for a little while."""
    for _ in range(20):
        try:
            return int(path.read_text().split()[0])
        except (ValueError, IndexError):  # not written yet
            time.sleep(0.005)
        except OSError:  # unreadable
            break
    return None


@contextlib.contextmanager
def _locked(path: Path, store):
    fd = os.open(path / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        if not _lock(fd):
            raise StoreLockedError(str(store), _holder(path / LOCK))
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        os.close(fd)  # releases the lock (and so does the end of the process, however it ends)


# ------------------------------------------------------------------------------ writing
def _temporary(final: Path) -> Path:
    """A temporary name for ``final``, unique to this process and this write."""
    return final.parent / f".{final.name}.{os.getpid()}-{uuid.uuid4().hex[:12]}.tmp"


def _atomic_write(final: Path, payload: bytes) -> None:
    tmp = _temporary(final)
    try:
        with open(tmp, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):  # another user's process, or no way to tell: keep
        return True
    return True


def _remove_stale_temporaries(path: Path) -> None:
    """Remove the temporary files left by writers that no longer run (never a live one's)."""
    for tmp in path.glob(".*.tmp"):
        owner = tmp.name.rsplit(".", 2)[-2].split("-")[0]
        if owner.isdigit() and int(owner) != os.getpid() and _alive(int(owner)):
            continue  # a live process writes it (a writer that does not lock the store)
        tmp.unlink(missing_ok=True)


def _read_checksums(path: Path) -> dict[str, str] | None:
    """File name -> SHA-256 of the store's checksums (the last line of a file wins), or None
    for a store that has none (format ``/1``). A torn line is ignored: its chunk is unknown."""
    try:
        text = (path / CHECKSUMS).read_text()
    except FileNotFoundError:
        return None
    sums = {}
    for line in text.splitlines():
        digest, _, name = line.partition("  ")
        if len(digest) == 64 and name.startswith("chunk-"):
            sums[name] = digest
    return sums


def _record_checksum(path: Path, name: str, digest: str) -> None:
    fd = os.open(path / CHECKSUMS, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, f"{digest}  {name}\n".encode())  # one write: a line, whole or torn
        os.fsync(fd)
    finally:
        os.close(fd)


def write_chunk(path: Path, spec: SweepSpec, k: int, frame: pd.DataFrame) -> None:
    """Write the table of chunk ``k`` to the store, atomically, and record its checksum.

    Called by the process that holds the store (:func:`open_store`).

    Parameters
    ----------
    path : pathlib.Path
        The store's directory (from :func:`open_store`).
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
        and the number of rows in its Parquet metadata, and its SHA-256 in :data:`CHECKSUMS`.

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
    >>> with open_store(tempfile.mkdtemp(), spec, resume=False) as (path, done):
    ...     write_chunk(path, spec, 0, run_chunk(spec, 0))
    >>> sorted(p.name for p in path.iterdir())
    ['.lock', 'chunk-000000.parquet', 'chunks.sha256', 'manifest.json']
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False)
    tag = json.dumps({"digest": spec.digest, "chunk": k, "rows": len(frame)}).encode()
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), b"ccm_opt": tag})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    payload = sink.getvalue().to_pybytes()
    # the checksum first: a chunk file in place always has its checksum recorded
    _record_checksum(path, chunk_name(k), hashlib.sha256(payload).hexdigest())
    _atomic_write(path / chunk_name(k), payload)


# ------------------------------------------------------------------------------ reading
def _load_chunk(path: Path, spec: SweepSpec, digest: str, k: int, sums) -> tuple[str, object]:
    """``("ok", frame)``, ``("missing", None)`` or ``("damaged", reason)`` for chunk ``k``.

    ``sums`` are the store's checksums (None for a store of format ``/1``, whose chunks are
    checked by reading them whole)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    name = chunk_name(k)
    try:
        payload = (path / name).read_bytes()
    except FileNotFoundError:  # not written yet (or being recomputed)
        return "missing", None
    if sums is not None:
        if name not in sums:  # its checksum is recorded before it is renamed into place
            return "damaged", "its checksum was never recorded"
        if hashlib.sha256(payload).hexdigest() != sums[name]:
            return "damaged", "its checksum does not match"
    try:
        file = pq.ParquetFile(pa.BufferReader(payload))
        tag = json.loads(file.metadata.metadata[b"ccm_opt"])
        if tag != {"digest": digest, "chunk": k, "rows": chunk_rows(spec, k)}:
            return "damaged", "it is not this chunk of this sweep"
        frame = file.read().to_pandas()
    except Exception as err:  # truncated, corrupt or foreign: whatever pyarrow raises
        return "damaged", f"it cannot be read ({type(err).__name__})"
    if len(frame) != chunk_rows(spec, k):
        return "damaged", "it has the wrong number of rows"
    return "ok", normalize(split_status(frame))


def _read_manifest(path: Path, store) -> tuple[dict, SweepSpec, str]:
    """The manifest's record, the spec it describes, and the digest its chunks carry."""
    try:
        record = json.loads((path / MANIFEST).read_text())
        axes = {k: tuple(v) for k, v in record["axes"].items()}
        spec = SweepSpec(axes, record["mode"], record["options"], int(record["chunk_size"]))
        digest = record["digest"]
        recorded = {k: record[k] for k in spec.identity()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as err:
        raise InvalidParameterError(
            "store", str(store), f"is not a readable sweep store: {type(err).__name__}: {err}"
        ) from None
    if record["format"] not in _READABLE:
        raise InvalidParameterError(
            "store",
            str(store),
            f"is in store format {record['format']!r}, which this version of ccm_opt does not "
            f"read (it reads {', '.join(_READABLE)}): read it with the version that wrote it "
            f"({record.get('ccm_opt_version')})",
        )
    if identity_digest(recorded) != digest:
        raise InvalidParameterError(
            "store", str(store), f"has a {MANIFEST} whose digest does not match its contents"
        )
    return record, spec, digest


def read_store(store) -> tuple[SweepSpec, dict[int, pd.DataFrame], dict[int, str]]:
    """Read a store without the lock: its sweep, its whole chunks, and the damaged ones.

    A store being written by another sweep reads as it stands: the chunks finished so far,
    each whole (a chunk's checksum is recorded, then its file renamed into place whole).

    Parameters
    ----------
    store : str or os.PathLike
        A directory written by :func:`~ccm_opt.studies.sweeps.run.sweep`, of this store
        format or of ``ccm_opt.sweep/1``.

    Returns
    -------
    spec : SweepSpec
        The sweep, from the manifest.
    frames : dict of int to pandas.DataFrame
        The table of each whole chunk, by chunk.
    damaged : dict of int to str
        The chunks whose files are there but not whole, with the reason; they are
        recomputed when the sweep is resumed.

    Raises
    ------
    InvalidParameterError
        For ``store``: not a path, or no readable manifest.

    Examples
    --------
    >>> import tempfile
    >>> from ccm_opt.studies.sweeps.chunks import SweepSpec, run_chunk
    >>> spec = SweepSpec(
    ...     {"speed": (50.0, 75.0), "detection_distance": (300.0,), "obstacle_radius": (50.0,),
    ...      "a_max": (49.03325,)},
    ...     "kkt",
    ...     {"objective": "thesis", "time_weight": 0.0, "ipopt_options": {}},
    ...     1,
    ... )
    >>> with open_store(tempfile.mkdtemp(), spec, resume=False) as (path, done):
    ...     write_chunk(path, spec, 0, run_chunk(spec, 0))
    >>> _, frames, damaged = read_store(path)
    >>> sorted(frames), damaged
    ([0], {})
    >>> file = path / chunk_name(0)
    >>> data = bytearray(file.read_bytes())
    >>> data[len(data) // 3] ^= 0xFF  # one byte flipped in the data pages
    >>> _ = file.write_bytes(bytes(data))
    >>> read_store(path)[2]
    {0: 'its checksum does not match'}
    """
    path = path_value("store", store, "folder")  # no write needed: a read-only store reads
    _, spec, digest = _read_manifest(path, store)
    sums = _read_checksums(path)
    frames, damaged = {}, {}
    for k in range(spec.n_chunks):
        state, value = _load_chunk(path, spec, digest, k, sums)
        if state == "damaged" and sums is not None and chunk_name(k) not in sums:
            sums = _read_checksums(path) or {}  # written after they were read: look again
            state, value = _load_chunk(path, spec, digest, k, sums)
        if state == "ok":
            frames[k] = value
        elif state == "damaged":
            damaged[k] = value
    return spec, frames, damaged


# ------------------------------------------------------------------------------ opening
def _differences(old: dict, new: dict) -> list[str]:
    diffs = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict) and key in ("axes", "options"):
            diffs += [f"{key}.{d}" for d in _differences(a, b)]
        elif a != b:
            diffs.append(key)
    return diffs


def _not_foreign(path: Path, store) -> None:
    """Refuse a directory of other files (dot files aside) that has no manifest."""
    others = [p.name for p in path.iterdir() if not p.name.startswith(".")]
    if others and not (path / MANIFEST).exists():
        raise InvalidParameterError(
            "store",
            str(store),
            f"is not empty and has no {MANIFEST} (found {others[0]!r}): it is not a sweep store",
        )


def _prepare(path: Path, store, spec: SweepSpec, resume: bool) -> dict[int, pd.DataFrame]:
    """Under the lock: check the manifest (or write it), clean up, load the whole chunks."""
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
        if isinstance(old, dict) and old.get("format") != FORMAT:
            raise InvalidParameterError(
                "store",
                str(store),
                f"is in the older store format {old.get('format')!r} (this version writes "
                f"{FORMAT!r}): load_sweep still reads it, but it cannot be resumed; start the "
                "sweep in a new store",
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
        _not_foreign(path, store)
        record = {
            **identity,
            "digest": spec.digest,
            "n_cases": spec.n_cases,
            "n_chunks": spec.n_chunks,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        _atomic_write(manifest, json.dumps(record, indent=1).encode())
    _remove_stale_temporaries(path)
    sums = _read_checksums(path) or {}
    done = {}
    for k in range(spec.n_chunks):
        state, frame = _load_chunk(path, spec, spec.digest, k, sums)
        if state == "ok":
            done[k] = frame
        else:  # recomputed: no file without its checksum, none that is not whole
            (path / chunk_name(k)).unlink(missing_ok=True)
    # the checksums of the whole chunks only, rewritten at once: no torn or stale line stays
    lines = "".join(f"{sums[chunk_name(k)]}  {chunk_name(k)}\n" for k in sorted(done))
    _atomic_write(path / CHECKSUMS, lines.encode())
    return done


@contextlib.contextmanager
def open_store(store, spec: SweepSpec, resume: bool):
    """Hold ``store`` for this sweep: made if absent, locked, checked, its whole chunks read.

    The lock is held until the block ends: a second writer is refused
    (:class:`~ccm_opt.errors.StoreLockedError`), never merged. A store of another sweep is
    refused; a new store gets its manifest; temporary files of writers that no longer run are
    removed, and so is every chunk file that is not whole (it is recomputed).

    Parameters
    ----------
    store : str or os.PathLike
        The store's directory; made if absent.
    spec : SweepSpec
        The sweep.
    resume : bool
        Whether a store that already holds this sweep may be carried on.

    Returns
    -------
    context manager
        Its block gets ``(path, done)``: ``path`` the store's directory
        (:class:`pathlib.Path`), ``done`` the table of each finished chunk found in the
        store (dict of int to :class:`pandas.DataFrame`).

    Raises
    ------
    InvalidParameterError
        For ``store``: it cannot be written, its manifest cannot be read, it holds this sweep
        and ``resume`` is false, it holds another sweep or an older store format, or it is a
        directory of other files.
    StoreLockedError
        When another process is writing the store.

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
    >>> with open_store(tempfile.mkdtemp(), spec, resume=False) as (path, done):
    ...     sorted(p.name for p in path.iterdir()), done
    (['.lock', 'chunks.sha256', 'manifest.json'], {})
    >>> with open_store(path, spec, resume=True) as (_, done):  # doctest: +ELLIPSIS
    ...     with open_store(path, spec, resume=True):
    ...         pass
    Traceback (most recent call last):
    ...
    ccm_opt.errors.StoreLockedError: store ... is being written by another sweep ...
    """
    path = check_store(store)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InvalidParameterError(
            "store", str(store), f"cannot be written: {err.strerror}"
        ) from None
    _not_foreign(path, store)  # before the lock file is made in someone else's folder
    with _locked(path, store):
        yield path, _prepare(path, store, spec, resume)
