"""The executors of a sweep: its chunks run serially, on local processes or on a Dask cluster.

:func:`execute` runs chunks (:func:`~ccm_opt.studies.sweeps.chunks.run_chunk`, or the
function a mode registered: :func:`~ccm_opt.studies.sweeps.chunks.chunk_function`) serially,
on local worker processes or on a Dask cluster reached by :func:`connect`; a chunk's result
depends only on its spec and index, so every executor gives the same table.
:func:`check_workers` checks the two arguments that choose the executor, and
:func:`incomplete_error` says which chunks failed. The public face is
:mod:`ccm_opt.studies.sweeps`.

A chunk's table reaches ``on_done`` (and so the store) only when every case of it finished:
a Ctrl-C anywhere in a chunk stops the sweep and the chunk has no table. Run serially, a
Ctrl-C is held back until the case being computed ends (a second press stops at once): the
solver or integrator is never cut short, so it neither fails nor prints its state. Local
workers leave Ctrl-C to the sweep's process, which stops them, and end when that process
ends, however it ends (``kill -9`` included): none is left running.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import select
import signal
import sys
import threading
import time
import uuid

from ..._casadi import interruptible
from ..._validation import whole_number
from ...errors import InvalidParameterError, SweepIncompleteError
from .chunks import SWEEP_MODES, SweepSpec, chunk_function, run_chunk

# the interface of the sweep's modules; the public face is ccm_opt.sweep
__all__ = ["check_workers", "connect", "execute", "incomplete_error"]

_CONNECT_TIMEOUT = 3.0


def connect(scheduler):
    """A running ``distributed.Client`` for ``scheduler``, and whether we own it.

    Or raise naming the address: a short TCP probe first, then the client with a short
    timeout.

    Parameters
    ----------
    scheduler : str or distributed.Client
        The address of a Dask scheduler (``"tcp://host:8786"``), or a running client.

    Returns
    -------
    client : distributed.Client
        A running client: ``scheduler`` itself, or a new one connected to it.
    owned : bool
        True for a new client, which the caller closes; False for the client given.

    Raises
    ------
    InvalidParameterError
        For ``scheduler``: dask and distributed are not installed, the client given is not
        running, the address is not one, or the scheduler cannot be reached.

    Examples
    --------
    >>> from ccm_opt.errors import InvalidParameterError
    >>> try:
    ...     connect(8786)
    ... except InvalidParameterError as err:
    ...     print(err.parameter)
    scheduler
    """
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


def check_workers(workers, scheduler) -> int | None:
    """Check the executor's arguments: local workers, or a Dask scheduler, not both.

    Parameters
    ----------
    workers : int or None
        Local worker processes, >= 1; None (or 1) runs serially.
    scheduler : object or None
        A Dask scheduler's address or client (checked by :func:`connect`, which reaches it).

    Returns
    -------
    int or None
        ``workers`` as an int, or None.

    Raises
    ------
    InvalidParameterError
        For ``workers`` not a whole number >= 1, or given with a ``scheduler``.

    Examples
    --------
    >>> check_workers(2, None), check_workers(None, "tcp://127.0.0.1:8786")
    (2, None)
    >>> check_workers(2, "tcp://127.0.0.1:8786")
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: workers=2: give workers or scheduler, not both
    """
    workers = whole_number("workers", workers, allow_none=True)
    if scheduler is not None and workers is not None:
        raise InvalidParameterError("workers", workers, "give workers or scheduler, not both")
    return workers


def incomplete_error(failures: list, n_chunks: int, path) -> SweepIncompleteError:
    """The error for chunks that failed as a whole, naming the first and where the rest are.

    Parameters
    ----------
    failures : list of (int, Exception)
        From :func:`execute`, not empty.
    n_chunks : int
        The chunks of the work.
    path : pathlib.Path or None
        The store holding the finished chunks, if any.

    Returns
    -------
    SweepIncompleteError
        To raise: how many chunks failed of how many, the first with its error, and how to
        carry on (``resume=True`` on the store, or a store to keep finished chunks).

    Examples
    --------
    >>> str(incomplete_error([(1, MemoryError("lost"))], 3, None)).split(";")[0]
    '1 of 3 chunks failed (chunk 1: MemoryError: lost)'
    """
    k, err = failures[0]
    kept = f"the finished ones are in {str(path)!r}: run again with resume=True"
    if path is None:
        kept = "give a store to keep finished chunks across attempts"
    return SweepIncompleteError(
        f"{len(failures)} of {n_chunks} chunks failed (chunk {k}: "
        f"{type(err).__name__}: {err}); {kept}"
    )


def execute(spec: SweepSpec, todo: list[int], workers: int, client, on_done) -> list:
    """Run the chunks ``todo``; ``on_done(k, frame)`` in this process as each finishes.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    todo : list of int
        The chunks to run.
    workers : int
        Local worker processes; 1 (or fewer) runs the chunks serially in this process.
        Ignored with a ``client``.
    client : distributed.Client or None
        Run the chunks on its Dask cluster (:func:`connect`).
    on_done : callable
        ``on_done(k, frame)`` with the table of chunk ``k``
        (:func:`~ccm_opt.studies.sweeps.chunks.run_chunk`, or the function of a registered
        mode, :func:`~ccm_opt.studies.sweeps.chunks.chunk_function`), called in this process
        as each chunk finishes, in the order they finish.

    Returns
    -------
    list of (int, Exception)
        The chunks that failed as a whole, with their errors.

    Raises
    ------
    InvalidParameterError
        For a spec whose mode has no chunk function (before any chunk runs).

    Examples
    --------
    >>> from ccm_opt.studies.sweeps.chunks import SweepSpec
    >>> spec = SweepSpec(
    ...     {"speed": (50.0, 75.0), "detection_distance": (300.0,), "obstacle_radius": (50.0,),
    ...      "a_max": (49.03325,)},
    ...     "kkt",
    ...     {"objective": "thesis", "time_weight": 0.0, "ipopt_options": {}},
    ...     1,
    ... )
    >>> sizes = {}
    >>> execute(spec, [0, 1], 1, None, lambda k, frame: sizes.update({k: len(frame)}))
    []
    >>> sizes
    {0: 1, 1: 1}
    """
    # a registered mode's function travels to the workers by reference (module and name)
    compute = run_chunk if spec.mode in SWEEP_MODES else chunk_function(spec.mode)
    failures = []
    if client is None and workers <= 1:
        for k in todo:
            # a Ctrl-C ends the block with KeyboardInterrupt, even one a library swallowed,
            # and the chunk's table is dropped, never stored
            with interruptible(), _held_interrupt() as stop:
                try:
                    frame = compute(spec, k, stop)
                except Exception as err:
                    failures.append((k, err))
                    continue
            on_done(k, frame)
        return failures
    if client is None:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(
            min(workers, len(todo)),
            _context(compute.__module__),
            initializer=_start_worker,
            initargs=(os.getpid(),),
        ) as pool:
            futures = {pool.submit(compute, spec, k): k for k in todo}
            try:
                _collect(as_completed(futures), futures, on_done, failures)
            except BaseException:
                _stop_workers(pool)
                raise
        return failures
    import distributed

    tag = f"ccm_opt-sweep-{spec.digest[:12]}-{uuid.uuid4().hex[:8]}"
    with client.as_current():
        futures = {client.submit(compute, spec, k, key=f"{tag}-{k}"): k for k in todo}
        try:
            _collect(distributed.as_completed(list(futures)), futures, on_done, failures)
        except BaseException:
            client.cancel(list(futures))
            raise
    return failures


@contextlib.contextmanager
def _held_interrupt():
    """Hold a Ctrl-C back until the case being computed ends; yield the check made after each.

    Python's handler would raise KeyboardInterrupt wherever the signal lands, inside the
    solver's or the integrator's callbacks too, which then fail, print their state and give
    a cut-short case. Here the first press is recorded and raised by the check (or at the end
    of the block); a second press raises at once. Only Python's own handler is replaced, in
    the main thread; an ignored or custom SIGINT is left alone.
    """
    pressed = []

    def stop() -> None:
        if pressed:
            raise KeyboardInterrupt("sweep interrupted")

    is_main = threading.current_thread() is threading.main_thread()
    if not is_main or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield stop
        return

    def hold(signum, frame) -> None:
        stop()  # pressed again: now
        pressed.append(signum)

    signal.signal(signal.SIGINT, hold)
    try:
        yield stop
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    stop()


def _context(module: str = "ccm_opt.studies.sweeps.chunks"):
    """Start method of the worker processes: never a plain fork of this process, whose CasADi
    and Ipopt state (threads, solver memory) may be mid-flight. A forkserver that has only
    imported ccm_opt (the module of the chunk function too, when it is the first to start it)
    forks workers in milliseconds and survives between pools; where there is none (Windows),
    workers are spawned."""
    import multiprocessing

    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(sorted({"ccm_opt.studies.sweeps.chunks", module}))
        return context
    return multiprocessing.get_context("spawn")


def _start_worker(sweep_pid: int) -> None:
    """The initializer of every local worker.

    Ctrl-C belongs to the sweep's process, which stops the workers: a worker that caught it
    would record its cut-short cases as results. And a worker must not outlive the sweep: its
    parent is the forkserver, which lives as long as any worker does, so the worker watches
    the sweep's process itself (a thread waiting on it) and, on Linux, is killed by the kernel
    if its parent dies.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    watch = threading.Thread(
        target=_end_with, args=(sweep_pid, os.getppid()), name="ccm_opt-sweep-watch", daemon=True
    )
    watch.start()


def _end_with(sweep_pid: int, parent: int) -> None:
    """End this worker when the sweep's process ends (or when this worker is orphaned)."""
    try:  # Linux: a descriptor that becomes readable when the process ends, exactly
        handle = os.pidfd_open(sweep_pid)
    except (AttributeError, OSError):  # no pidfd (or the process is gone already): poll
        handle = None
    if handle is not None:
        select.select([handle], [], [])
    else:
        while os.getppid() == parent:
            try:
                os.kill(sweep_pid, 0)
            except ProcessLookupError:
                break
            except OSError:  # no permission to signal it: it exists
                pass
            time.sleep(0.25)
    os._exit(1)


def _stop_workers(pool) -> None:
    """Stop a pool now: cancel what has not started and end the workers, whose chunks then
    have no table (the pool would otherwise wait for them to finish)."""
    terminate = getattr(pool, "terminate_workers", None)  # Python 3.14 and later
    if terminate is not None:
        terminate()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())  # gone after shutdown
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()


def _collect(finished, futures: dict, on_done, failures: list) -> None:
    for fut in finished:
        k = futures[fut]
        try:
            frame = fut.result()
        except Exception as err:  # a lost process or worker: the chunk is redone on resume
            failures.append((k, err))
            continue
        on_done(k, frame)
