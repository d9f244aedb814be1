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
    "ENCOUNTER_CONSTRAINTS",
    "IPOPT_STATUSES",
    "SQPMETHOD_STATUSES",
    "STATUSES",
    "SUCCESS",
    "EncounterMultipliers",
    "EncounterSolution",
    "KKTCertificate",
    "Multipliers",
    "RadiusSolution",
]

SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""The return statuses of a converged solve: Ipopt's two, of which ``"Solve_Succeeded"`` is
also ``sqpmethod``'s (the statuses for which CasADi's ``stats()["success"]`` is true)."""

IPOPT_STATUSES = (
    "Solve_Succeeded",
    "Solved_To_Acceptable_Level",
    "Feasible_Point_Found",
    "Infeasible_Problem_Detected",
    "Search_Direction_Becomes_Too_Small",
    "Diverging_Iterates",
    "User_Requested_Stop",
    "Maximum_Iterations_Exceeded",
    "Maximum_CpuTime_Exceeded",
    "Maximum_WallTime_Exceeded",
    "Restoration_Failed",
    "Error_In_Step_Computation",
    "Not_Enough_Degrees_Of_Freedom",
    "Invalid_Problem_Definition",
    "Invalid_Option",
    "Invalid_Number_Detected",
    "Unrecoverable_Exception",
    "NonIpopt_Exception_Thrown",
    "Insufficient_Memory",
    "Internal_Error",
)
"""The return statuses of Ipopt, as CasADi reports them (``solver.stats()["return_status"]``)."""

SQPMETHOD_STATUSES = (
    "Solve_Succeeded",
    "Maximum_Iterations_Exceeded",
    "Search_Direction_Becomes_Too_Small",
    "Non_Regular_Sensitivities",
    "User_Requested_Stop",
)
"""The return statuses of CasADi's ``sqpmethod`` (the names it shares with Ipopt mean the same:
converged, out of iterations, a step below ``min_step_size``, interrupted), and
``"Non_Regular_Sensitivities"``, its own code for a step computation that broke down: a failed
solve, like every code here but ``"Solve_Succeeded"``."""

STATUSES = (
    *IPOPT_STATUSES,
    *[s for s in SQPMETHOD_STATUSES if s not in IPOPT_STATUSES],
    "Solved_Closed_Form",
    "Solved_Grid",
    "Infeasible_Limits",
    "Infeasible_Grid",
    "No_Conflict",
    "Infeasible_Encounter",
)
"""Every ``status`` of the radius and joint problems: a short code, the same for every case
that ends the same way (the numbers of a case are in its ``detail``).

- a return status of the NLP solver for ``method="kkt"`` and the joint problem: Ipopt's
  (:data:`IPOPT_STATUSES`) or ``sqpmethod``'s (:data:`SQPMETHOD_STATUSES`, the same names
  where they mean the same);
- ``"Solved_Closed_Form"``, ``"Solved_Grid"``: the other methods of the radius problem;
- ``"Infeasible_Limits"``: the limits leave no admissible radius (the detail names the two
  that collide and the radii they demand);
- ``"Infeasible_Grid"``: ``method="grid"`` has no grid radius in the admissible range;
- ``"No_Conflict"`` (encounter sizing): the intruder's straight course keeps the protected
  radius, so no maneuver is flown;
- ``"Infeasible_Encounter"`` (encounter sizing): radii within a_max exist, but none keeps the
  clearance from the moving obstacle (the detail gives the shortfall).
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
    lead : float, default 0
        The vehicle's effective delay the radius was sized for [s] (0: the ideal point mass
        of the thesis); see :func:`~ccm_opt.optimize.radius.optimize_radius`.
    kept : float, optional
        The sphere the lagging vehicle keeps, ``r_sphere - V lead sin(chi1)`` [m]
        (:data:`~ccm_opt.models.lag.lag_clearance_loss`); ``r_sphere`` itself when
        ``lead = 0`` (its default then), NaN when infeasible.

    Raises
    ------
    InvalidParameterError
        For ``lead > 0`` without ``kept``, or ``lead = 0`` with a ``kept`` other than
        ``r_sphere``.

    Examples
    --------
    >>> from ccm_opt import G0, optimize_radius
    >>> sol = optimize_radius(30.0, 150.0, 40.0, 5 * G0, objective="energy", lead=0.2)
    >>> round(sol.r_sphere, 4), round(sol.kept, 6), sol.lead
    (43.1907, 40.0, 0.2)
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
    lead: float = 0.0
    kept: float | None = None

    def __post_init__(self) -> None:
        if self.kept is None:
            if self.lead != 0:
                raise InvalidParameterError(
                    "kept", None, f"is needed for a radius sized with lead={self.lead!r}"
                )
            object.__setattr__(self, "kept", self.r_sphere)
        elif self.lead == 0 and not _same(self.kept, self.r_sphere):
            raise InvalidParameterError(
                "kept", self.kept, f"must equal r_sphere={self.r_sphere!r} when lead is 0"
            )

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
        certificate as ``kkt_*`` (the columns of :func:`optimize_radius_batch`).

        ``lead`` and ``kept`` are left out when ``lead = 0`` (the ideal point mass), so the
        dictionary is the one of a solution sized without a lag; otherwise they follow
        ``time_weight`` and ``r_sphere``, as in ``optimize_radius_batch(..., lead=...)``.
        """
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        mult, kkt = d.pop("multipliers"), d.pop("kkt")
        lead, kept = d.pop("lead"), d.pop("kept")
        for name in CONSTRAINTS:
            d[f"mu_{name}"] = getattr(mult, name)
        d["lambda_lower"], d["lambda_upper"] = mult.lower, mult.upper
        for f in dataclasses.fields(KKTCertificate):
            d[f"kkt_{f.name}"] = getattr(kkt, f.name)
        d["iterations"] = d.pop("iterations")  # last, as in optimize_radius_batch
        if lead == 0:
            return d
        order = _lagged_keys(list(d))
        d |= {"lead": lead, "kept": kept}
        return {k: d[k] for k in order}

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
            Every key of :meth:`to_dict`; other keys raise. ``lead`` and ``kept`` may be
            absent (a solution sized without a lag: ``lead = 0``, ``kept = r_sphere``).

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
            if key not in row and key not in _OPTIONAL:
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
        if "lead" in typed:
            typed["lead"] = float(typed["lead"])
        return cls(multipliers=mult, kkt=kkt, **typed)


_OPTIONAL = ("lead", "kept")
"""The keys of :meth:`RadiusSolution.to_dict` present only for a radius sized with a lag."""


def _same(a: float, b: float) -> bool:
    """Equal, NaN equal to NaN."""
    return a == b or (a != a and b != b)


def _lagged_keys(keys: list[str]) -> list[str]:
    """The flat keys (or batch columns) ``keys`` with ``lead`` after ``time_weight`` and
    ``kept`` after ``r_sphere``: the order of a radius sized with a lag.

    Parameters
    ----------
    keys : list of str
        The keys of a solution sized without a lag (holding ``time_weight`` and
        ``r_sphere``).

    Returns
    -------
    list of str
        ``keys`` with the two inserted.

    Examples
    --------
    >>> _lagged_keys(["speed", "time_weight", "r_sphere", "cost"])
    ['speed', 'time_weight', 'lead', 'r_sphere', 'kept', 'cost']
    """
    out = []
    for key in keys:
        out.append(key)
        if key in ("time_weight", "r_sphere"):
            out.append("lead" if key == "time_weight" else "kept")
    return out


def _flat_keys() -> list[str]:
    """The keys of :meth:`RadiusSolution.to_dict` (``lead``, ``kept`` included)."""
    keys = [f.name for f in dataclasses.fields(RadiusSolution)]
    keys.remove("multipliers")
    keys.remove("kkt")
    keys += [f"mu_{n}" for n in CONSTRAINTS] + ["lambda_lower", "lambda_upper"]
    return keys + [f"kkt_{f.name}" for f in dataclasses.fields(KKTCertificate)]


ENCOUNTER_CONSTRAINTS = ("a_region2", "a_region13", "offset", "detection", "clearance")
"""The encounter sizing's constraints, in the order of :class:`EncounterMultipliers`."""


@dataclass(frozen=True)
class EncounterMultipliers:
    """Lagrange multipliers of the encounter sizing at the solution (all non-negative).

    Attributes
    ----------
    a_region2 : float
        Of ``V**2 / R - a_max <= 0`` (Eq. 6.9) [cost per m/s^2].
    a_region13 : float
        Of ``V**2 / R2 - a_max <= 0`` (Eq. 6.10, R2 at the predicted point) [cost per m/s^2].
    offset : float
        Of ``h - R <= 0``, the predicted point's offset below the radius [cost per m].
    detection : float
        Of ``R - range <= 0`` (Eq. 6.11 at the predicted point) [cost per m].
    clearance : float
        Of the clearance samples ``(r_p**2 - L_j) / (r_p + R) <= 0``, summed [cost per m];
        for a static obstacle the obstacle multiplier of Eq. 6.11.
    clearance_sample : int
        Index of the binding clearance sample (-1 when none binds).
    """

    a_region2: float
    a_region13: float
    offset: float
    detection: float
    clearance: float
    clearance_sample: int


@dataclass(frozen=True)
class EncounterSolution:
    """The three-arc maneuver sized against an intruder at constant velocity, for one case.

    Attributes
    ----------
    speed, detection_distance, obstacle_radius, a_max : float
        The vehicle and obstacle [m/s, m, m, m/s^2].
    intruder_speed, crossing_angle : float
        The intruder's speed [m/s] and the angle of its velocity from the commanded one [rad].
    protected_radius : float
        The distance to the moving centre the maneuver keeps [m].
    time_weight : float
        Price on time of ``"energy_time"`` [m^2/s^4] (0 otherwise).
    objective : str
        ``"thesis"``, ``"energy"`` or ``"energy_time"``.
    side : float
        Side of the turn flown: +1 left, -1 right.
    feasible : bool
        False when no radius within a_max keeps the clearance.
    status : str
        A code of :data:`STATUSES`: Ipopt's return status, ``"No_Conflict"``,
        ``"Infeasible_Limits"`` or ``"Infeasible_Encounter"``.
    detail : str
        The case's numbers in words (the shortfall of an infeasible encounter).
    active : str
        The binding constraint (a name of :data:`ENCOUNTER_CONSTRAINTS`), ``"interior"`` or
        ``"infeasible"``.
    r_sphere, r2 : float
        Radius of region 2's arc around the predicted point, and of regions 1 and 3 [m].
    r_min, r_max : float
        The radii within the acceleration limits with the geometry defined [m].
    t_pass : float
        Time from detection to the middle of region 2 [s].
    predicted_x, predicted_y : float
        The predicted point in the encounter frame (x along the path, y to its left) [m].
    range : float
        Distance from the detection point to the predicted point [m].
    min_distance : float
        Least distance from the planned path to the moving centre, during and after the
        maneuver (a dense time grid and the closed form after the rejoin) [m].
    separation : float
        ``min_distance - obstacle_radius``, the least distance to the surface [m].
    a_region2, a_region13 : float
        Lateral accelerations ``V**2 / R`` and ``V**2 / R2`` [m/s^2] (Eq. 3.6).
    cost : float
        The objective's value (0 for ``"No_Conflict"``).
    cost_left, cost_right : float
        The optimum on each side (NaN where that side was not solved or is infeasible).
    separation_kept : float
        For an infeasible encounter, the largest certified separation from the surface that
        a radius within a_max keeps [m] (NaN otherwise).
    detection_distance_needed : float
        For an infeasible encounter, the smallest detection distance that would have
        sufficed [m] (NaN otherwise, or when not computed).
    multipliers : EncounterMultipliers
        Multipliers of every constraint (NaN when infeasible).
    kkt : KKTCertificate
        Residuals at the solution (NaN when infeasible).
    iterations : int
        Ipopt iterations of the run that solved this case.
    """

    speed: float
    detection_distance: float
    obstacle_radius: float
    a_max: float
    intruder_speed: float
    crossing_angle: float
    protected_radius: float
    time_weight: float
    objective: str
    side: float
    feasible: bool
    status: str
    detail: str
    active: str
    r_sphere: float
    r2: float
    r_min: float
    r_max: float
    t_pass: float
    predicted_x: float
    predicted_y: float
    range: float
    min_distance: float
    separation: float
    a_region2: float
    a_region13: float
    cost: float
    cost_left: float
    cost_right: float
    separation_kept: float
    detection_distance_needed: float
    multipliers: EncounterMultipliers
    kkt: KKTCertificate
    iterations: int

    @property
    def success(self) -> bool:
        """True for a feasible case whose solve succeeded (or that needs no maneuver)."""
        return self.feasible and (self.status in SUCCESS or self.status == "No_Conflict")

    def to_dict(self) -> dict:
        """Flat dictionary: the fields, multipliers as ``mu_*`` and ``clearance_sample``,
        the certificate as ``kkt_*`` (the columns of ``optimize_encounter_batch``)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        mult, kkt = d.pop("multipliers"), d.pop("kkt")
        for name in ENCOUNTER_CONSTRAINTS:
            d[f"mu_{name}"] = getattr(mult, name)
        d["clearance_sample"] = mult.clearance_sample
        for f in dataclasses.fields(KKTCertificate):
            d[f"kkt_{f.name}"] = getattr(kkt, f.name)
        d["iterations"] = d.pop("iterations")
        return d

    def to_dataframe(self) -> pd.DataFrame:
        """One-row DataFrame with the columns of ``optimize_encounter_batch``."""
        frame = pd.DataFrame([self.to_dict()])
        frame["status"] = status_categorical(frame["status"])
        return frame

    def _repr_html_(self) -> str:
        return self.to_dataframe().T.rename(columns={0: "value"}).to_html()
