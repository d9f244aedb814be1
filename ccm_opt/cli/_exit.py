"""The exit codes of ``ccm-opt``, and which flights count as not completed.

A flight that ends in a physical verdict (a collision, the sphere entered, an infeasible
avoidance, no detection) is a result, exit code 0; a flight the replay could not finish
(:data:`INCOMPLETE`) is not a result, and a script calling ``ccm-opt simulate`` must be able
to tell from the code alone.
"""

from __future__ import annotations

__all__ = [
    "EPILOG",
    "EXIT_INCOMPLETE",
    "EXIT_INTERRUPTED",
    "EXIT_INVALID",
    "EXIT_OK",
    "INCOMPLETE",
    "flight_exit_code",
]

EXIT_OK = 0
"""Done: the output is the answer (for a flight, whatever its physical status)."""
EXIT_INVALID = 2
"""Invalid input, refused before any work (the message names the flag and the value)."""
EXIT_INCOMPLETE = 3
"""``simulate``: the flight did not complete (a status of :data:`INCOMPLETE`); the output up
to where it stopped is printed."""
EXIT_INTERRUPTED = 130
"""Stopped by Ctrl-C (``sweep``: the finished chunks are kept in ``--store``)."""

INCOMPLETE = ("Integrator_Failed", "Guidance_Stalled", "Simulation_Incomplete")
"""The statuses of :data:`~ccm_opt.sim.trajectory.STATUSES` of a flight that did not
complete: the integrator failed, the replay stalled, or ``t_final`` came before the maneuver
ended. Every other status is a completed flight's verdict, feasible or not."""

EPILOG = (
    f"exit codes: {EXIT_OK} done (a flight flown to its end, whatever its status); "
    f"{EXIT_INVALID} invalid input; {EXIT_INCOMPLETE} a flight that did not complete "
    f"({', '.join(INCOMPLETE)}); {EXIT_INTERRUPTED} interrupted (Ctrl-C)"
)
"""The exit codes as the help of ``ccm-opt`` and ``ccm-opt simulate`` shows them."""


def flight_exit_code(status: str) -> int:
    """The exit code of ``ccm-opt simulate`` for a flight that ended with ``status``.

    Parameters
    ----------
    status : str
        A code of :data:`~ccm_opt.sim.trajectory.STATUSES`.

    Returns
    -------
    int
        :data:`EXIT_INCOMPLETE` for a status of :data:`INCOMPLETE`, else :data:`EXIT_OK`.

    Examples
    --------
    >>> from ccm_opt.cli._exit import flight_exit_code
    >>> flight_exit_code("Collision"), flight_exit_code("Integrator_Failed")
    (0, 3)
    """
    return EXIT_INCOMPLETE if status in INCOMPLETE else EXIT_OK
