"""Exception types of ccm_opt.

Every error raised for bad input is an :class:`InvalidParameterError`, a subclass of
:class:`ValueError`, whose message names the parameter and the offending value. Physically
infeasible cases are not errors: they are results with ``feasible=False`` and a ``status``.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading

__all__ = ["CCMError", "InvalidParameterError", "SweepIncompleteError", "interruptible"]


class CCMError(Exception):
    """Base class of every exception raised by ccm_opt."""


class InvalidParameterError(CCMError, ValueError):
    """An argument is invalid: wrong value, shape, type or an unknown option.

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
