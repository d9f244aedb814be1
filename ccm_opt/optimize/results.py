"""Result types of the optimization problems: solutions, multipliers, KKT certificates."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..errors import InvalidParameterError
from ..models import geometry

__all__ = [
    "CONSTRAINTS",
    "IPOPT_STATUSES",
    "SQPMETHOD_STATUSES",
    "STATUSES",
    "SUCCESS",
    "KKTCertificate",
    "Multipliers",
    "RadiusSolution",
]

SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""The return statuses of a converged solve: Ipopt's two, of which ``"Solve_Succeeded"`` is
also ``sqpmethod``'s (the statuses for which CasADi's ``stats()["success"]`` is true)."""

IPOPT_STATUSES = (
    "Solve_Succeeded", "Solved_To_Acceptable_Level", "Feasible_Point_Found",
    "Infeasible_Problem_Detected", "Search_Direction_Becomes_Too_Small",
    "Diverging_Iterates", "User_Requested_Stop", "Maximum_Iterations_Exceeded",
    "Maximum_CpuTime_Exceeded", "Maximum_WallTime_Exceeded", "Restoration_Failed",
    "Error_In_Step_Computation", "Not_Enough_Degrees_Of_Freedom",
    "Invalid_Problem_Definition", "Invalid_Option", "Invalid_Number_Detected",
    "Unrecoverable_Exception", "NonIpopt_Exception_Thrown", "Insufficient_Memory",
    "Internal_Error",
)  # fmt: skip
"""The return statuses of Ipopt, as CasADi reports them (``solver.stats()["return_status"]``)."""

SQPMETHOD_STATUSES = (
    "Solve_Succeeded", "Maximum_Iterations_Exceeded", "Search_Direction_Becomes_Too_Small",
    "Non_Regular_Sensitivities", "User_Requested_Stop",
)  # fmt: skip
"""The return statuses of CasADi's ``sqpmethod`` (the names it shares with Ipopt mean the same:
converged, out of iterations, a step below ``min_step_size``, interrupted), and
``"Non_Regular_Sensitivities"``, its own code for a step computation that broke down: a failed
solve, like every code here but ``"Solve_Succeeded"``."""

STATUSES = (*IPOPT_STATUSES,
            *[s for s in SQPMETHOD_STATUSES if s not in IPOPT_STATUSES],
            "Solved_Closed_Form", "Solved_Grid", "Infeasible_Limits",
            "Infeasible_Grid")  # fmt: skip
"""Every ``status`` of the radius and joint problems: a short code, the same for every case
that ends the same way (the numbers of a case are in its ``detail``).

- a return status of the NLP solver for ``method="kkt"`` and the joint problem: Ipopt's
  (:data:`IPOPT_STATUSES`) or ``sqpmethod``'s (:data:`SQPMETHOD_STATUSES`, the same names
  where they mean the same);
- ``"Solved_Closed_Form"``, ``"Solved_Grid"``: the other methods of the radius problem;
- ``"Infeasible_Limits"``: the limits leave no admissible radius (the detail names the two
  that collide and the radii they demand);
- ``"Infeasible_Grid"``: ``method="grid"`` has no grid radius in the admissible range.
"""


def status_categorical(values) -> pd.Categorical:
    """A status column as a pandas Categorical of the codes it holds.

    Parameters
    ----------
    values : array_like of str
        One status code per row.

    Returns
    -------
    pandas.Categorical
        Its categories are the codes that occur, in the order of :data:`STATUSES` (any code
        outside it last), so that ``value_counts()`` lists the outcomes of this table only.

    Examples
    --------
    >>> col = status_categorical(["Infeasible_Limits", "Solve_Succeeded", "Infeasible_Limits"])
    >>> list(col.categories), col.codes.tolist()
    (['Solve_Succeeded', 'Infeasible_Limits'], [1, 0, 1])
    """
    values = np.asarray(values, dtype=object)
    seen = set(values.tolist())
    order = [s for s in STATUSES if s in seen] + sorted(seen - set(STATUSES), key=str)
    return pd.Categorical(values, categories=order)


CONSTRAINTS = ("a_region2", "a_region13", "obstacle", "detection")
"""The radius problem's constraints (Eqs. 6.9-6.11), in the order of its multipliers."""


@dataclass(frozen=True)
class Multipliers:
    """Lagrange multipliers of the radius problem at the solution (all non-negative).

    Attributes
    ----------
    a_region2 : float
        Of ``V**2 / R_sphere - a_max <= 0`` (Eq. 6.9) [cost per m/s^2].
    a_region13 : float
        Of ``V**2 / R2 - a_max <= 0`` (Eq. 6.10) [cost per m/s^2].
    obstacle : float
        Of ``r_obstacle - R_sphere <= 0`` (Eq. 6.11) [cost per m].
    detection : float
        Of ``R_sphere - dd <= 0`` (Eq. 6.11) [cost per m]; never active for ``V > 0``, since
        the region-1/3 limit is always the tighter upper bound.
    lower, upper : float
        The thesis's lambda_1 and lambda_2 of Eq. 6.14, for ``R_min - R_sphere <= 0`` and
        ``R_sphere - R_max <= 0`` [cost per m]: the bound multipliers.
    """

    a_region2: float
    a_region13: float
    obstacle: float
    detection: float
    lower: float
    upper: float


@dataclass(frozen=True)
class KKTCertificate:
    """KKT residuals at a returned point and multipliers (Eqs. 6.15-6.21), dimensionless.

    Evaluated with CasADi's derivatives of the original problem (four constraints, unscaled
    cost) at the returned ``r_sphere`` and :class:`Multipliers`.

    Attributes
    ----------
    stationarity : float
        ``|dcost/dR + sum_i mu_i dc_i/dR| * R_sphere / cost`` (Eq. 6.15).
    primal_feasibility : float
        Largest constraint violation, each relative to its own scale (a_max or a radius).
    complementarity : float
        ``max_i |mu_i c_i| / cost`` (Eqs. 6.19-6.20).
    dual_feasibility : float
        Largest negative multiplier, in the same relative units (Eq. 6.21).
    """

    stationarity: float
    primal_feasibility: float
    complementarity: float
    dual_feasibility: float

    @property
    def max_residual(self) -> float:
        """The largest of the four residuals."""
        return max(dataclasses.astuple(self))

    def satisfied(self, tol: float = 1e-6) -> bool:
        """True when every residual is at most ``tol`` (NaN residuals never satisfy)."""
        return bool(self.max_residual <= tol)


@dataclass(frozen=True)
class RadiusSolution:
    """Solution of the avoidance-radius problem for one case (Sec. 6.4.1).

    Attributes
    ----------
    speed, detection_distance, obstacle_radius, a_max : float
        The case [m/s, m, m, m/s^2].
    time_weight : float
        Price on time of ``"energy_time"`` [m^2/s^4] (0 for the other objectives).
    objective : str
        ``"thesis"`` (Eq. 6.14), ``"energy"`` (Eq. 6.8) or ``"energy_time"``.
    method : str
        ``"kkt"`` (an NLP solver: Ipopt or SQP), ``"closed_form"`` or ``"grid"``.
    feasible : bool
        False when the limits leave no admissible radius.
    status : str
        A short code of :data:`STATUSES`: the NLP solver's return status for ``kkt``,
        ``"Solved_Closed_Form"`` or ``"Solved_Grid"``, ``"Infeasible_Limits"`` (no admissible
        radius) or ``"Infeasible_Grid"`` (no grid radius in the admissible range).
    detail : str
        What the status says about this case in words and numbers (for
        ``"Infeasible_Limits"``: the two limits that collide and the radii they demand);
        ``""`` when there is nothing to add.
    active : str
        ``"interior"``, ``"lower"`` (R_min), ``"upper"`` (R_max) or ``"infeasible"``.
    r_sphere, r2 : float
        Optimal avoidance radius and the auxiliary radius of Eq. 4.8 [m] (NaN if infeasible).
    r_min, r_max : float
        Admissible range of Eq. 6.13 [m] (the thesis tabulates ``ceil(r_min)`` and
        ``floor(r_max)``).
    a_region2, a_region13 : float
        Lateral accelerations in region 2 and in regions 1 and 3 [m/s^2] (Eq. 3.6).
    cost : float
        Objective value (m^2/s^4 for ``thesis``, m^2/s^3 for ``energy``).
    multipliers : Multipliers
        Multipliers of every constraint (NaN for ``grid`` and infeasible cases).
    kkt : KKTCertificate
        Residuals at the solution (NaN for ``grid`` and infeasible cases).
    iterations : int
        Iterations of the NLP solver run that solved this case (0 for other methods).
    """

    speed: float
    detection_distance: float
    obstacle_radius: float
    a_max: float
    time_weight: float
    objective: str
    method: str
    feasible: bool
    status: str
    detail: str
    active: str
    r_sphere: float
    r2: float
    r_min: float
    r_max: float
    a_region2: float
    a_region13: float
    cost: float
    multipliers: Multipliers
    kkt: KKTCertificate
    iterations: int

    @property
    def success(self) -> bool:
        """True for a feasible case whose solve succeeded."""
        return self.feasible and (self.status in SUCCESS or self.status.startswith("Solved_"))

    @property
    def a_region2_g(self) -> float:
        """Region-2 lateral acceleration in g."""
        return self.a_region2 / geometry.G0

    @property
    def a_region13_g(self) -> float:
        """Region-1/3 lateral acceleration in g."""
        return self.a_region13 / geometry.G0

    @property
    def cost_g2(self) -> float:
        """The thesis's pointwise cost L in g^2 (Tables 5 and 7); NaN for other objectives."""
        return self.cost / geometry.G0**2 if self.objective == "thesis" else float("nan")

    def to_dict(self) -> dict:
        """Flat dictionary: the fields, with multipliers as ``mu_*``/``lambda_*`` and the
        certificate as ``kkt_*`` (the columns of :func:`optimize_radius_batch`)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        mult, kkt = d.pop("multipliers"), d.pop("kkt")
        for name in CONSTRAINTS:
            d[f"mu_{name}"] = getattr(mult, name)
        d["lambda_lower"], d["lambda_upper"] = mult.lower, mult.upper
        for f in dataclasses.fields(KKTCertificate):
            d[f"kkt_{f.name}"] = getattr(kkt, f.name)
        d["iterations"] = d.pop("iterations")  # last, as in optimize_radius_batch
        return d

    def to_dataframe(self) -> pd.DataFrame:
        """One-row DataFrame with the columns of :func:`optimize_radius_batch` (``status`` a
        Categorical over :data:`STATUSES`)."""
        frame = pd.DataFrame([self.to_dict()])
        frame["status"] = status_categorical(frame["status"])
        return frame

    def _repr_html_(self) -> str:
        return self.to_dataframe().T.rename(columns={0: "value"}).to_html()

    @classmethod
    def from_dict(cls, data: Mapping) -> RadiusSolution:
        """The solution back from the flat dictionary of :meth:`to_dict` (a saved scenario's
        ``[radius_solution]`` table, or a row of :func:`optimize_radius_batch`).

        Parameters
        ----------
        data : mapping
            Every key of :meth:`to_dict`; other keys raise.

        Returns
        -------
        RadiusSolution
            Equal to the solution :meth:`to_dict` was called on.

        Raises
        ------
        InvalidParameterError
            For a missing or unknown key, naming it.

        Examples
        --------
        >>> from ccm_opt import G0, optimize_radius
        >>> sol = optimize_radius(75.0, 300.0, 50.0, 5 * G0)
        >>> RadiusSolution.from_dict(sol.to_dict()) == sol
        True
        """
        if not isinstance(data, Mapping):
            raise InvalidParameterError("radius_solution", data, "must be a table of fields")
        row = dict(data)
        expected = _flat_keys()
        for key in row:
            if key not in expected:
                raise InvalidParameterError(f"radius_solution.{key}", row[key], "unknown field")
        for key in expected:
            if key not in row:
                raise InvalidParameterError(f"radius_solution.{key}", None, "missing field")
        mult = Multipliers(
            **{n: float(row.pop(f"mu_{n}")) for n in CONSTRAINTS},
            lower=float(row.pop("lambda_lower")),
            upper=float(row.pop("lambda_upper")),
        )
        kkt = KKTCertificate(
            **{f.name: float(row.pop(f"kkt_{f.name}")) for f in dataclasses.fields(KKTCertificate)}
        )
        typed = {k: (v.item() if hasattr(v, "item") else v) for k, v in row.items()}
        return cls(multipliers=mult, kkt=kkt, **typed)


def _flat_keys() -> list[str]:
    """The keys of :meth:`RadiusSolution.to_dict`."""
    keys = [f.name for f in dataclasses.fields(RadiusSolution)]
    keys.remove("multipliers")
    keys.remove("kkt")
    keys += [f"mu_{n}" for n in CONSTRAINTS] + ["lambda_lower", "lambda_upper"]
    return keys + [f"kkt_{f.name}" for f in dataclasses.fields(KKTCertificate)]
