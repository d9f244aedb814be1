"""Exception types of ccm_opt.

Every error raised for a bad value is an :class:`InvalidParameterError`, a subclass of
:class:`ValueError`, whose message names the parameter and the offending value; a keyword a
function does not take (a solver option that does not exist included) raises :class:`TypeError`,
as Python does. Physically infeasible cases are not errors: they are results with
``feasible=False`` and a ``status``.
"""

from __future__ import annotations

__all__ = ["CCMError", "InvalidParameterError", "StoreLockedError", "SweepIncompleteError"]


class CCMError(Exception):
    """Base class of every exception raised by ccm_opt."""


class InvalidParameterError(CCMError, ValueError):
    """An argument is invalid: wrong value, shape or type, or a value an option rejects.

    Parameters
    ----------
    parameter : str
        Name of the offending parameter, as the user wrote it.
    value : object
        The offending value (shown with ``repr``, shortened when long).
    reason : str
        What is wrong with it.

    Examples
    --------
    >>> err = InvalidParameterError("speed", -3.0, "must be positive")
    >>> str(err)
    'speed=-3.0: must be positive'
    """

    def __init__(self, parameter: str, value: object, reason: str) -> None:
        self.parameter = parameter
        self.value = value
        self.reason = reason
        shown = repr(value)
        if len(shown) > 80:
            shown = shown[:77] + "..."
        super().__init__(f"{parameter}={shown}: {reason}")


class SweepIncompleteError(CCMError, RuntimeError):
    """Some chunks of a sweep failed as a whole, e.g. with a lost process or worker.

    The finished chunks are in the sweep's store, and ``resume=True`` computes only the
    missing ones.
    """


class StoreLockedError(CCMError, RuntimeError):
    """A sweep store is being written by another process: a second writer is refused.

    A sweep holds an exclusive lock on its store for as long as it runs; the operating system
    releases it when the process ends, however it ends, so a store is never left locked by a
    process that no longer exists.

    Parameters
    ----------
    store : str
        The store's directory.
    pid : int or None
        The process that holds the lock, when it could be read.

    Examples
    --------
    >>> err = StoreLockedError("runs/grid", 4242)
    >>> err.pid, str(err).split(":")[0]
    (4242, "store 'runs/grid' is being written by another sweep (process 4242)")
    """

    def __init__(self, store: str, pid: int | None) -> None:
        self.store = store
        self.pid = pid
        who = f"process {pid}" if pid is not None else "process id unknown"
        super().__init__(
            f"store {store!r} is being written by another sweep ({who}): wait for it to end, "
            "or use another store; load_sweep reads it meanwhile"
        )
