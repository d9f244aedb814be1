"""The gap to the continuous optimum: Richardson's estimate from two meshes, and the refinement
of the mesh while the estimated gap exceeds the tolerance (:func:`~ccm_opt.optimal_avoidance`,
Notes)."""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

from .._validation import real_number, whole_number
from ..errors import InvalidParameterError
from .optimum import OptimalAvoidance

__all__ = ["GAP_RTOL", "MAX_REFINEMENTS", "extrapolated_optimum"]

GAP_RTOL = 5e-4
"""Default ``gap_rtol`` of :func:`optimal_avoidance`: the estimated gap to the continuous
optimum, relative, that the result must meet before the mesh is no longer refined."""

MAX_REFINEMENTS = 2
"""Most doublings of the mesh :func:`optimal_avoidance` makes to bring the estimated gap
below ``gap_rtol`` (from 40 intervals: 80, then 160)."""


def extrapolated_optimum(fine: tuple, coarse: tuple, order: float = 2.0) -> float:
    """Richardson's estimate of the continuous optimum from the optima on two meshes.

    Parameters
    ----------
    fine, coarse : (int, float)
        ``(n_intervals, energy)`` of the finer and the coarser mesh (``n_fine > n_coarse``).
    order : float, default 2
        The order ``p`` of the error in the interval (Notes).

    Returns
    -------
    float
        ``E* = E_f + (E_f - E_c) / (r**p - 1)`` with ``r = n_f / n_c``.

    Raises
    ------
    InvalidParameterError
        For meshes that are not ``n_fine > n_coarse >= 1``, or an ``order`` that is not > 0.

    Notes
    -----
    On a mesh of ``n`` intervals the optimum is ``E(n) = E* + C n**-p + o(n**-p)``, and two
    meshes eliminate ``C``. The order is 2 here: the error is dominated by the clearance
    margin (:func:`clearance_margin`, ``m ~ ds**2 / 8 (1 / R + kappa)``, the sample spacing
    ``ds`` proportional to ``1 / n``), which costs energy in proportion to ``m`` (the
    clearance multiplier times ``m``); the cubic's own error and the quadrature's are of
    higher order. Measured on Table 5's dd = 400 m (8 samples an interval): 388.826, 387.974,
    387.766, 387.715 m^2/s^3 at 20, 40, 80, 160 intervals, the successive differences falling
    by 4.1 and 4.1, as ``p = 2`` has it.

    Examples
    --------
    >>> from ccm_opt.ocp.driver import extrapolated_optimum
    >>> round(extrapolated_optimum((40, 1.0 + 1 / 40**2), (20, 1.0 + 1 / 20**2)), 12)
    1.0
    """
    (n_f, e_f), (n_c, e_c) = fine, coarse
    n_f, n_c = (whole_number(name, v, minimum=1) for name, v in (("fine", n_f), ("coarse", n_c)))
    if not n_f > n_c:
        raise InvalidParameterError("fine", fine, f"must have more intervals than {coarse}")
    order = real_number("order", order, positive=True)
    return float(e_f + (e_f - e_c) / ((n_f / n_c) ** order - 1.0))


class _MeshEnergy(NamedTuple):
    """What a companion mesh of :func:`optimal_avoidance` reports: its energy (NaN when the
    solver found no path), the solver's status, its iterations and time."""

    energy: float
    status: str
    iterations: int
    solve_time: float


def _estimated(
    solve, n_intervals: int, gap_rtol: float, floor: float = 0.0, order: float = 2.0
) -> OptimalAvoidance:
    """The result on ``n_intervals``, with the estimate of its gap to the continuous optimum
    from a companion mesh, refined while the gap exceeds ``gap_rtol`` (:func:`optimal_avoidance`,
    Notes). ``solve(n, previous, full)`` solves one mesh from another's ``(result,
    solution)``; ``full=False`` reads its energy alone. Energies up to ``floor`` are zero (a
    straight flight): their gap is 0. ``order``: of the error in the interval, for
    :func:`extrapolated_optimum`."""

    def gap(energy, estimate):
        return _gap(energy, estimate, floor)

    best, n = solve(n_intervals, None), n_intervals
    meshes, spent, notes, estimate = [(n, best[0].energy)], [best[0]], [], math.nan
    if math.isfinite(best[0].energy):
        coarse = n // 2 if n // 2 >= 4 else None  # the smallest meshes: a finer companion
        other = solve(coarse, best, full=False) if coarse else solve(2 * n, best)
        spent.append(other[0])
        meshes.append((coarse or 2 * n, other[0].energy))
        if not math.isfinite(other[0].energy):
            notes.append(
                f"the companion mesh of {coarse or 2 * n} intervals found no path "
                f"({other[0].status}): no estimate of the gap"
            )
        elif coarse:
            estimate = extrapolated_optimum((n, best[0].energy), (coarse, other[0].energy), order)
        else:
            estimate = extrapolated_optimum((2 * n, other[0].energy), (n, best[0].energy), order)
            best, n = other, 2 * n
        for _ in range(MAX_REFINEMENTS):
            if not abs(gap(best[0].energy, estimate)) > gap_rtol:  # NaN: no estimate
                break
            finer = solve(2 * n, best)
            spent.append(finer[0])
            meshes.append((2 * n, finer[0].energy))
            if not math.isfinite(finer[0].energy):
                notes.append(
                    f"the refined mesh of {2 * n} intervals found no path ({finer[0].status})"
                )
                break
            estimate = extrapolated_optimum((2 * n, finer[0].energy), (n, best[0].energy), order)
            best, n = finer, 2 * n
    result = best[0]
    estimate = max(estimate, 0.0) if math.isfinite(estimate) else estimate  # energy >= 0
    last = gap(result.energy, estimate)
    if abs(last) > gap_rtol:
        notes.append(
            f"the estimated gap to the continuous optimum, {last:.3g}, exceeds "
            f"gap_rtol {gap_rtol:g} after {MAX_REFINEMENTS} refinements"
        )
    detail = "; ".join(text for text in (result.detail, *notes) if text)
    return dataclasses.replace(
        result,
        detail=detail,
        estimated_optimum=estimate,
        estimated_gap=last,
        meshes=tuple(meshes),
        iterations=sum(r.iterations for r in spent),
        solve_time=sum(r.solve_time for r in spent),
    )


def _gap(energy: float, estimate: float, floor: float = 0.0) -> float:
    """``energy / estimate - 1``; NaN without an estimate; 0 when both are at most ``floor``
    (a straight flight), inf for an energy above an estimate at or below it."""
    if not (math.isfinite(energy) and math.isfinite(estimate)):
        return math.nan
    if max(abs(energy), abs(estimate)) <= floor:
        return 0.0
    if estimate <= floor:
        return math.inf
    return energy / estimate - 1.0
