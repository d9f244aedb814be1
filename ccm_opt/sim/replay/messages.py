"""What CasADi says while a replay flies: its ``sys.stderr`` text kept for the status detail.

CasADi's Python build writes SUNDIALS's messages and, when an integrator call fails, the dump
of its inputs through ``sys.stderr``. A replay listens (:func:`_solver_messages`) and turns
what was said into the detail of an ``Integrator_Failed`` status (:func:`_solver_text`).
"""

from __future__ import annotations

import contextlib
import re
import sys
import threading

__all__: list[str] = []

_SAID = threading.local()  # per thread: what CasADi writes to sys.stderr while a replay flies
_HEARING = threading.Lock()
_LISTENERS = [0, None]  # replays listening, and the stand-in for sys.stderr while any is


class _Stderr:
    """``sys.stderr`` while replays listen: a listening thread's text kept, others' passed on."""

    def __init__(self, stream) -> None:
        self.stream = stream

    def write(self, text: str) -> int:
        kept = getattr(_SAID, "text", None)
        if kept is None:
            return self.stream.write(text)
        kept.append(text)
        return len(text)

    def flush(self) -> None:
        self.stream.flush()

    def __getattr__(self, name):
        return getattr(self.stream, name)


@contextlib.contextmanager
def _solver_messages():
    """Keep what CasADi writes to ``sys.stderr`` in this thread (the list yielded).

    CasADi's Python build writes SUNDIALS's messages and, when a call fails, the dump of its
    inputs through ``sys.stderr``; the replay turns them into the status detail. What is
    left in the list at the end (a warning of a flight that did not fail) is passed on.
    """
    with _HEARING:
        if _LISTENERS[0] == 0:
            _LISTENERS[1] = _Stderr(sys.stderr)
            sys.stderr = _LISTENERS[1]
        _LISTENERS[0] += 1
    before, kept = getattr(_SAID, "text", None), []
    _SAID.text = kept
    try:
        yield kept
    finally:
        _SAID.text = before
        with _HEARING:
            _LISTENERS[0] -= 1
            stand_in = _LISTENERS[1]
            if _LISTENERS[0] == 0 and sys.stderr is stand_in:
                sys.stderr = stand_in.stream
        if kept:
            print("".join(kept), end="", file=sys.stderr)


def _solver_text(kept: list) -> str:
    """The solver's account of a failure for the detail: its lines joined, less the empty
    inputs of CasADi's dump and the object's address; '' when it said nothing."""
    lines = [ln.strip() for ln in "".join(kept).splitlines()]
    kept.clear()
    lines = [
        re.sub(r" \(0x[0-9a-f]+\)", "", ln)
        for ln in lines
        if ln and not re.fullmatch(r"Input \d+ \(\w+\): 0x\d+", ln)
    ]
    said = "; ".join(lines)
    return f" (the solver: {said[:600]})" if said else ""
