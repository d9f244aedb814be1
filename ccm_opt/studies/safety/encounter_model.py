"""A parametric uncorrelated encounter model: the encounters a law's safety is assessed over.

Two aircraft fly independently drawn straight courses, paired so that their unmitigated flights
reach a sampled horizontal and vertical miss distance (HMD, VMD) at a sampled time of closest
approach (CPA), as the uncorrelated encounter models of the detect-and-avoid community do: each
aircraft's state is drawn on its own (hence *uncorrelated*), and the pairing sets the geometry.
The intruder may then maneuver: a turn at a constant rate and a change of vertical rate, each
with its probability and its start time. Importance sampling over the miss distances, with an
encounter weight that restores the nominal model, concentrates the samples near the near
mid-air collision volume (:data:`~ccm_opt.models.well_clear.NMAC_THRESHOLDS`).

:class:`EncounterModel` holds the marginals and the constants of each encounter,
:meth:`EncounterModel.sample` draws an :class:`EncounterSample` (one row per encounter, with its
weight and status), and :meth:`EncounterModel.scenarios` turns its rows into
:class:`~ccm_opt.sim.scenario.Scenario` objects that ``simulate`` and ``simulate_batch`` fly.

Frames
------
The replay's frame is the **air mass**: the vehicle flies air-relative, and a law sees the
intruder's air-relative motion. The sampled speeds, courses and vertical rates are
**ground-referenced** (what the surveillance data behind an encounter model report): the own
vehicle's ground velocity ``v_g`` and the intruder's ``u_g``. With a steady wind ``W`` (the
air mass's NED velocity over the ground) their velocities in the replay's frame are
``v = v_g - W`` and ``u = u_g - W``; the relative velocity ``u - v = u_g - v_g`` is the same in
both frames, so the miss distances, the CPA and the relative motion of the straight flights do
not depend on the wind: only the own vehicle's airspeed (the speed the law turns at) does. A
ground-fixed obstacle drifts at ``-W`` in the air mass (:func:`air_frame_obstacle`). The
maneuvers are flown in the air mass (an aircraft banks against the air): the turn rate is the
rate of the air-relative heading, so a turn rotates ``u_g - W``, and the relative motion after a
turn's start does depend on the wind; a change of vertical rate does not (it is the same in
both frames). The miss distances and ``t_cpa`` are relative, hence frame-free; the times are
the replay's, from the start.

Notes
-----
*Placement* (the straight flights). The own vehicle starts at the origin, ``p(t) = v t``; the
intruder at ``c0``, ``c(t) = c0 + u t``. The relative position is ``r(t) = c0 + w t`` with
``w = u - v``. Its horizontal part ``r_h`` is closest to zero at
``t* = -(c0_h . w_h) / |w_h|^2``. Choose ``r(t_cpa) = r_cpa = (hmd n, -vmd)`` with ``n`` the
horizontal unit vector to the right of ``w_h`` (``n = (-w_e, w_n) / |w_h|``, so
``n . w_h = 0``) and the down component ``-vmd`` (a positive ``vmd``: the intruder above), and
set ``c0 = r_cpa - w t_cpa``. Then ``c0_h . w_h = -|w_h|^2 t_cpa``, so ``t* = t_cpa``, and
``r_h(t_cpa) = hmd n``: the horizontal miss is ``|hmd|`` and the vertical separation there is
``vmd``. The CPA is the horizontal one (the encounter models' time of closest approach); the
3D closest approach is at the same time when the vertical rates are equal, and otherwise
``w_d vmd / |w|^2`` away from it. A maneuvering intruder keeps this geometry up to the start
of its first maneuver; after it, the CPA is wherever the maneuver takes it (a maneuver that
starts after ``t_cpa`` leaves it exact).

*The maps.* Every sampled dimension ``k`` is the image of an independent standard normal
``u_k``: ``x_k = F_k^{-1}(Phi(u_k))`` (evaluated as ``F_k^{-1}(Phi(u_k))`` for ``u_k <= 0`` and
``Fbar_k^{-1}(Phi(-u_k))`` above, so that the upper tail keeps its precision), and a maneuver
flag is ``u_k < Phi^{-1}(p)``, true with probability ``p``. :meth:`EncounterModel.sample` draws
the ``u`` at random or as scrambled Sobol' points through ``Phi^{-1}``, then uses the same map,
so that one ``u`` gives one encounter whichever path made it.

*Weights.* Under a :class:`Proposal` with densities ``q_k`` replacing some nominal marginals
``f_k``, an encounter's weight is ``prod_k f_k(x_k) / q_k(x_k)`` over the replaced ones, so
that ``E_q[w g(x)] = E_f[g(x)]`` for any ``g`` and ``E_q[w] = 1``.

The design follows the encounter generation of MIT Lincoln Laboratory's uncorrelated encounter
model (pairing at sampled HMD and VMD at a time of CPA, importance sampling over them, encounter
weights), with closed-form marginals instead of its Bayesian networks.

Examples
--------
>>> from ccm_opt.studies.safety.encounter_model import EncounterModel
>>> model = EncounterModel()
>>> sample = model.sample(8, seed=1)
>>> len(sample), bool((sample.weights == 1).all())
(8, True)
"""

from __future__ import annotations

import dataclasses
import html
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy import special, stats
from scipy.stats import qmc

from ..._validation import (
    check_choice,
    check_instance,
    check_length,
    no_unknown_keywords,
    real_array,
    real_number,
    vector3,
    whole_number,
    within_interval,
    within_limits,
)
from ...errors import InvalidParameterError
from ...models.geometry import G0
from ...models.well_clear import NMAC_THRESHOLDS
from ...optimize.radius import INPUT_RANGE
from ...sim.obstacles import ConstantVelocity, Obstacle, Static, Track
from ...sim.scenario import Scenario
from ...sim.vehicles import Vehicle

__all__ = [
    "CONTINUOUS_PARAMETERS",
    "ENCOUNTER_STATUSES",
    "EncounterModel",
    "EncounterSample",
    "Proposal",
    "air_frame_obstacle",
    "encounter_scenarios",
]

_H, _V = NMAC_THRESHOLDS.horizontal, NMAC_THRESHOLDS.vertical

# name -> (lowest value allowed, unit, what it is); the order is the order of the dimensions
_DOMAINS: dict[str, tuple[float, str, str]] = {
    "own_speed": (0.0, "m/s", "own horizontal ground speed"),
    "intruder_speed": (0.0, "m/s", "intruder horizontal ground speed"),
    "own_course": (-math.inf, "rad", "own ground course (from north, clockwise)"),
    "relative_course": (-math.inf, "rad", "intruder's ground course minus own"),
    "own_vertical_rate": (-math.inf, "m/s", "own climb rate over the ground (up positive)"),
    "intruder_vertical_rate": (-math.inf, "m/s", "intruder climb rate (up positive)"),
    "hmd": (-math.inf, "m", "signed horizontal miss at CPA (+: right of u - v)"),
    "vmd": (-math.inf, "m", "vertical separation at CPA (+: intruder above)"),
    "t_cpa": (0.0, "s", "time of the horizontal closest approach"),
    "turn_rate": (-math.inf, "rad/s", "intruder turn rate (+: to the right)"),
    "turn_start": (0.0, "s", "start of the intruder's turn"),
    "vertical_rate_change": (-math.inf, "m/s", "change of the intruder's climb rate"),
    "vertical_change_start": (0.0, "s", "time of the intruder's vertical-rate change"),
}
CONTINUOUS_PARAMETERS = tuple(_DOMAINS)
"""The continuous parameters of an encounter, in the order of their dimensions."""

_FLAGS = {"turn": "turn_probability", "vertical_change": "vertical_change_probability"}
# the dimensions' order: each maneuver's flag before its rate (or change) and its time
_ORDER = (
    *CONTINUOUS_PARAMETERS[:9],
    "turn",
    *CONTINUOUS_PARAMETERS[9:11],
    "vertical_change",
    *CONTINUOUS_PARAMETERS[11:],
)

ENCOUNTER_STATUSES = {
    "ok": "a valid encounter: the start outside the detection distance of the intruder",
    "no_airspeed": "the own vehicle's ground velocity equals the wind: no airspeed to fly "
    "(below INPUT_RANGE's least magnitude, 1e-50 m/s)",
    "out_of_range": "a start position or velocity beyond INPUT_RANGE's largest magnitude "
    "(1e50, SI units), which a Scenario refuses",
    "no_closure": "equal horizontal velocities: the horizontal range never closes, no CPA",
    "starts_within_detection": "the intruder is within the detection distance at the start",
}
"""What a sampled encounter's ``status`` says; only ``"ok"`` rows become scenarios."""

_RANGE = "INPUT_RANGE"
_CLOSURE_TOL = 1e-9  # relative horizontal speed [m/s] below which the range does not close


def _unit_normals(d: int, seed: int, method: str, start: int, stop: int, rng=None):
    """Rows ``start .. stop - 1`` of the standard normals of :meth:`EncounterModel.sample`.

    Random: ``rng`` (default a fresh ``numpy.random.default_rng(seed)``), which the caller
    has run past the rows before ``start``. Sobol': the scrambled engine fast-forwarded to
    ``start`` (its points are integer sequences: exact), through ``Phi^{-1}``.
    """
    m = stop - start
    if method == "random":
        return (np.random.default_rng(seed) if rng is None else rng).standard_normal((m, d))
    engine = qmc.Sobol(max(d, 1), scramble=True, rng=seed)
    if start:  # scipy refuses fast_forward(0) on a fresh engine
        engine.fast_forward(start)
    points = engine.random(m)[:, :d]
    # the scrambled points lie in (0, 1); keep them off the ends all the same
    return special.ndtri(np.clip(points, np.finfo(float).tiny, 1.0 - np.finfo(float).eps))


def _uniform(low: float, high: float):
    return stats.uniform(loc=low, scale=high - low)


def _truncnorm(mean: float, std: float, low: float, high: float):
    return stats.truncnorm((low - mean) / std, (high - mean) / std, loc=mean, scale=std)


def _describe(marginal) -> str:
    """A marginal in words: ``"uniform(loc=0, scale=1)"`` or the fixed number."""
    if isinstance(marginal, float):
        return f"{marginal:g} (fixed)"
    args = [f"{a:.6g}" for a in marginal.args]
    args += [f"{k}={v:.6g}" for k, v in marginal.kwds.items()]
    return f"{marginal.dist.name}({', '.join(args)})"


def _is_distribution(value) -> bool:
    return isinstance(getattr(value, "dist", None), stats.rv_continuous) and hasattr(value, "ppf")


def _marginal(name: str, value, owner: str = ""):
    """A checked marginal: a finite number in the parameter's domain, or a frozen scipy
    continuous distribution whose support lies in it."""
    lowest, unit, _ = _DOMAINS[name]
    label = f"{owner}{name}"
    if _is_distribution(value):
        lo, hi = (float(x) for x in value.support())
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            raise InvalidParameterError(label, _describe(value), "has no support to sample")
        if lo < lowest:
            raise InvalidParameterError(
                label,
                _describe(value),
                f"its support starts at {lo:g}, below the parameter's lowest value "
                f"{lowest:g} {unit} (truncate it, e.g. scipy.stats.truncnorm)",
            )
        return value
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | float | np.number):
        raise InvalidParameterError(
            label, value, "must be a frozen scipy.stats continuous distribution or a number"
        )
    x = real_number(label, value)
    if x < lowest or (name == "t_cpa" and x <= 0):
        bound = "positive" if name == "t_cpa" else f"at least {lowest:g} {unit}"
        raise InvalidParameterError(label, value, f"must be {bound}")
    return x


@dataclass(frozen=True, init=False)
class Proposal:
    """Importance-sampling marginals that replace some of the model's nominal ones.

    Parameters
    ----------
    **marginals : scipy.stats frozen continuous distribution
        By parameter name (one of :data:`CONTINUOUS_PARAMETERS`), e.g. ``hmd=`` and ``vmd=``
        concentrated near the NMAC volume. Each must cover the nominal marginal's support
        (where it does not, the weights cannot restore the nominal model: checked by
        :meth:`EncounterModel.sample`).

    Raises
    ------
    InvalidParameterError
        For no marginal, or a value that is not a frozen continuous distribution within the
        parameter's domain.
    TypeError
        For a name that is not a continuous parameter (an unknown keyword).

    Examples
    --------
    >>> from scipy import stats
    >>> from ccm_opt.studies.safety.encounter_model import Proposal
    >>> Proposal(hmd=stats.norm(0, 150), vmd=stats.norm(0, 30)).names
    ('hmd', 'vmd')
    """

    marginals: tuple[tuple[str, Any], ...]

    def __init__(self, **marginals) -> None:
        no_unknown_keywords("Proposal", marginals, CONTINUOUS_PARAMETERS)
        if not marginals:
            raise InvalidParameterError("proposal", {}, "must replace at least one marginal")
        checked = []
        for name in sorted(marginals, key=lambda key: _ORDER.index(key) if key in _ORDER else -1):
            value = marginals[name]
            if not _is_distribution(value):
                raise InvalidParameterError(
                    f"proposal.{name}",
                    value,
                    "must be a frozen scipy.stats continuous distribution",
                )
            checked.append((name, _marginal(name, value, "proposal.")))
        object.__setattr__(self, "marginals", tuple(checked))

    @property
    def names(self) -> tuple[str, ...]:
        """The parameters the proposal replaces, in the model's order."""
        return tuple(name for name, _ in self.marginals)

    def __getitem__(self, name: str):
        return dict(self.marginals)[name]


@dataclass(frozen=True, eq=False)
class EncounterSample:
    """Sampled encounters: their parameters, weights and statuses, one row per encounter.

    Attributes
    ----------
    parameters : pandas.DataFrame
        One row per encounter, SI units: every continuous parameter of
        :data:`CONTINUOUS_PARAMETERS` (fixed ones repeated), the flags ``turn`` and
        ``vertical_change`` (whether the intruder maneuvers so), and ``status`` (a key of
        :data:`ENCOUNTER_STATUSES`).
    weights : ndarray, shape (n,)
        Nominal density over proposal density of each encounter (ones without a proposal;
        0 for a proposal's draw outside the nominal support).
    unit_normal : ndarray, shape (n, d)
        The standard normals behind the rows (:meth:`EncounterModel.from_unit_normal` of it
        gives this sample again); ``d = len(model.parameters)``.
    method : str
        ``"random"``, ``"sobol"`` or ``"unit_normal"`` (made from given normals).
    seed : int or None
        The seed of the draw (None for given normals).
    proposal : Proposal or None
        The proposal sampled, if any.

    Examples
    --------
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> s = EncounterModel().sample(4, seed=0)
    >>> s.to_dataframe().columns[-3:].tolist()
    ['vertical_change_start', 'status', 'weight']
    """

    parameters: pd.DataFrame
    weights: np.ndarray
    unit_normal: np.ndarray = field(repr=False)
    method: str = "random"
    seed: int | None = None
    proposal: Proposal | None = None

    def __len__(self) -> int:
        return len(self.parameters)

    @property
    def status(self) -> np.ndarray:
        """The status of each encounter (:data:`ENCOUNTER_STATUSES`)."""
        return self.parameters["status"].to_numpy()

    @property
    def valid(self) -> np.ndarray:
        """Which encounters are valid (status ``"ok"``), as a boolean array."""
        return self.status == "ok"

    def to_dataframe(self) -> pd.DataFrame:
        """The parameters with a ``weight`` column (a copy).

        Examples
        --------
        >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
        >>> EncounterModel().sample(2, seed=0).to_dataframe()["weight"].tolist()
        [1.0, 1.0]
        """
        table = self.parameters.copy()
        table["weight"] = self.weights
        return table

    def _repr_html_(self) -> str:
        counts = pd.Series(self.status).value_counts()
        shown = ", ".join(f"{k}: {v}" for k, v in counts.items())
        head = (
            f"<p><b>EncounterSample</b>: {len(self)} encounters ({html.escape(self.method)}"
            f"{'' if self.seed is None else f', seed {self.seed}'}"
            f"{'' if self.proposal is None else ', proposal on ' + ', '.join(self.proposal.names)}"
            f"); {html.escape(shown)}; mean weight {float(np.mean(self.weights)):.4g}</p>"
        )
        return head + self.to_dataframe().head(10)._repr_html_()


@dataclass(frozen=True, repr=False)
class EncounterModel:
    """A parametric uncorrelated encounter model with independent marginals (checked when made).

    Every marginal is a frozen :mod:`scipy.stats` continuous distribution, or a number that
    holds the parameter fixed (no dimension is sampled for it). The defaults describe a
    small-UAS encounter: tens of m/s, the miss distances spread over three NMAC radii and
    half-heights around the NMAC volume (500 ft by 100 ft).

    Parameters
    ----------
    own_speed : distribution or float
        Own horizontal ground speed [m/s], support in ``[0, inf)``. Default truncated normal
        25 +- 5 on [12, 40].
    intruder_speed : distribution or float
        Intruder horizontal ground speed [m/s], in ``[0, inf)``. Default truncated normal
        30 +- 10 on [10, 60].
    own_course : distribution or float
        Own ground course [rad] from north, clockwise. Default uniform on [-pi, pi); it
        matters only with a wind (it is the own course relative to the wind).
    relative_course : distribution or float
        Intruder ground course minus own [rad] (0: same course, pi: head-on). Default uniform
        on [-pi, pi).
    own_vertical_rate, intruder_vertical_rate : distribution or float
        Climb rates over the ground [m/s], up positive. Defaults truncated normals 0 +- 1 on
        [-4, 4] and 0 +- 2 on [-8, 8].
    hmd : distribution or float
        Signed horizontal miss distance at CPA [m]: ``|hmd|`` is the HMD, the sign the side
        (positive: the intruder to the right of the relative velocity ``u - v``). Default
        uniform on +- 3 NMAC radii (+- 1500 ft).
    vmd : distribution or float
        Vertical separation at CPA [m], positive with the intruder above. Default uniform on
        +- 3 NMAC half-heights (+- 300 ft).
    t_cpa : distribution or float
        Time of the horizontal closest approach of the straight flights [s], positive.
        Default uniform on [40, 60].
    turn_probability : float, default 0.2
        Probability that the intruder turns, in [0, 1].
    turn_rate : distribution or float
        Its turn rate [rad/s], positive to the right. Default truncated normal 0 +- 3 deg/s
        on +- 6 deg/s.
    turn_start : distribution or float
        When the turn starts [s], in ``[0, inf)``. Default uniform on [0, 60].
    turn_duration : float, default 10
        How long the turn lasts [s]; the intruder flies straight at its new heading after.
    vertical_change_probability : float, default 0.2
        Probability that the intruder changes its vertical rate, in [0, 1].
    vertical_rate_change : distribution or float
        The change [m/s], added at once. Default truncated normal 0 +- 2 on [-5, 5].
    vertical_change_start : distribution or float
        When it changes [s], in ``[0, inf)``. Default uniform on [0, 60].
    wind : array_like (3,), default (0, 0, 0)
        Steady wind, the air mass's NED velocity over the ground [m/s].
    obstacle_radius : float, default 10
        The intruder's physical radius in each scenario [m].
    r_sphere : float, default 152.4
        The avoidance radius of each scenario [m] (the NMAC radius, 500 ft); above
        ``obstacle_radius``.
    detection_distance : float, default 600
        The detection distance of each scenario [m]; above ``r_sphere``.
    a_max : float, default 1 g
        The own vehicle's acceleration limit in each scenario [m/s^2] (inf: none).
    turn_step : float, default 1
        Time step [s] of the intruder's turn as straight segments of a
        :class:`~ccm_opt.sim.obstacles.Track` (the waypoints lie on the arc).

    Raises
    ------
    InvalidParameterError
        Naming the field: a marginal that is neither a frozen continuous distribution nor a
        finite number, a support or number below its parameter's lowest value (a speed, a
        time), a probability outside [0, 1], a non-positive duration or step, a wind that is
        not three finite numbers, ``r_sphere <= obstacle_radius``,
        ``detection_distance <= r_sphere``, or a length outside
        :data:`~ccm_opt.optimize.radius.INPUT_RANGE` (what
        :class:`~ccm_opt.sim.scenario.Scenario` would refuse for every encounter).

    Notes
    -----
    The module notes derive the placement, the maps and the weights. ``parameters`` names the
    sampled dimensions, in order: the continuous parameters given as distributions, and the
    flags ``turn`` and ``vertical_change`` when their probability is strictly between 0 and 1.

    Examples
    --------
    >>> from scipy import stats
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> level = EncounterModel(own_vertical_rate=0.0, intruder_vertical_rate=0.0,
    ...                        turn_probability=0.0, vertical_change_probability=0.0,
    ...                        turn_rate=0.0, turn_start=0.0, vertical_rate_change=0.0,
    ...                        vertical_change_start=0.0)
    >>> level.parameters
    ('own_speed', 'intruder_speed', 'own_course', 'relative_course', 'hmd', 'vmd', 't_cpa')
    >>> EncounterModel(r_sphere=5.0)
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: r_sphere=5.0: must exceed obstacle_radius=10
    """

    own_speed: Any = field(default_factory=lambda: _truncnorm(25.0, 5.0, 12.0, 40.0))
    intruder_speed: Any = field(default_factory=lambda: _truncnorm(30.0, 10.0, 10.0, 60.0))
    own_course: Any = field(default_factory=lambda: _uniform(-math.pi, math.pi))
    relative_course: Any = field(default_factory=lambda: _uniform(-math.pi, math.pi))
    own_vertical_rate: Any = field(default_factory=lambda: _truncnorm(0.0, 1.0, -4.0, 4.0))
    intruder_vertical_rate: Any = field(default_factory=lambda: _truncnorm(0.0, 2.0, -8.0, 8.0))
    hmd: Any = field(default_factory=lambda: _uniform(-3 * _H, 3 * _H))
    vmd: Any = field(default_factory=lambda: _uniform(-3 * _V, 3 * _V))
    t_cpa: Any = field(default_factory=lambda: _uniform(40.0, 60.0))
    turn_probability: float = 0.2
    turn_rate: Any = field(
        default_factory=lambda: _truncnorm(0.0, math.radians(3), -math.radians(6), math.radians(6))
    )
    turn_start: Any = field(default_factory=lambda: _uniform(0.0, 60.0))
    turn_duration: float = 10.0
    vertical_change_probability: float = 0.2
    vertical_rate_change: Any = field(default_factory=lambda: _truncnorm(0.0, 2.0, -5.0, 5.0))
    vertical_change_start: Any = field(default_factory=lambda: _uniform(0.0, 60.0))
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)
    obstacle_radius: float = 10.0
    r_sphere: float = _H
    detection_distance: float = 600.0
    a_max: float = G0
    turn_step: float = 1.0

    def __post_init__(self) -> None:
        for name in CONTINUOUS_PARAMETERS:
            object.__setattr__(self, name, _marginal(name, getattr(self, name)))
        for name in _FLAGS.values():
            value = getattr(self, name)
            real_number(name, value)
            unit = "(a probability)"
            object.__setattr__(self, name, float(within_interval(name, value, (0, 1), unit=unit)))
        for name in ("turn_duration", "turn_step"):
            object.__setattr__(self, name, real_number(name, getattr(self, name), positive=True))
        object.__setattr__(self, "wind", vector3("wind", self.wind))
        radius = real_number("obstacle_radius", self.obstacle_radius, nonneg=True)
        within_limits("obstacle_radius", radius, INPUT_RANGE, allow_zero=True, source=_RANGE)
        r_sphere = check_length("r_sphere", self.r_sphere, INPUT_RANGE, source=_RANGE)
        dd = check_length(
            "detection_distance", self.detection_distance, INPUT_RANGE, source=_RANGE
        )
        if r_sphere <= radius:
            raise InvalidParameterError(
                "r_sphere", r_sphere, f"must exceed obstacle_radius={radius:g}"
            )
        if dd <= r_sphere:
            raise InvalidParameterError(
                "detection_distance", dd, f"must exceed r_sphere={r_sphere:g}"
            )
        a_max = real_number("a_max", self.a_max, positive=True, allow_inf=True)
        for name, value in [
            ("obstacle_radius", radius),
            ("r_sphere", r_sphere),
            ("detection_distance", dd),
            ("a_max", a_max),
        ]:
            object.__setattr__(self, name, value)

    @property
    def parameters(self) -> tuple[str, ...]:
        """The sampled dimensions, in order (the columns of ``u`` in :meth:`from_unit_normal`).

        Examples
        --------
        >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
        >>> len(EncounterModel().parameters)
        15
        """
        names = []
        for name in _ORDER:
            if name in _FLAGS:
                if 0.0 < getattr(self, _FLAGS[name]) < 1.0:
                    names.append(name)
            elif not isinstance(getattr(self, name), float):
                names.append(name)
        return tuple(names)

    def marginals(self) -> pd.DataFrame:
        """Each parameter's marginal in words, with its unit and meaning.

        Examples
        --------
        >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
        >>> EncounterModel().marginals().loc["t_cpa", "marginal"]
        'uniform(loc=40, scale=20)'
        """
        rows = {
            name: {"marginal": _describe(getattr(self, name)), "unit": unit, "meaning": what}
            for name, (_, unit, what) in _DOMAINS.items()
        }
        for flag, prob in _FLAGS.items():
            rows[flag] = {
                "marginal": f"bernoulli({getattr(self, prob):g})",
                "unit": "",
                "meaning": f"whether the intruder makes the {flag.replace('_', ' ')}",
            }
        return pd.DataFrame.from_dict(rows, orient="index").loc[list(_ORDER)]

    # -- sampling ---------------------------------------------------------------------------

    def _check_proposal(self, proposal) -> Proposal | None:
        if proposal is None:
            return None
        check_instance("proposal", proposal, Proposal, "a Proposal")
        for name, q in proposal.marginals:
            nominal = getattr(self, name)
            if isinstance(nominal, float):
                raise InvalidParameterError(
                    f"proposal.{name}", _describe(q), "replaces a parameter the model holds fixed"
                )
            lo, hi = nominal.support()
            qlo, qhi = q.support()
            slack = 1e-12 * max(1.0, *(abs(x) for x in (lo, hi) if math.isfinite(x)))
            if qlo > lo + slack or qhi < hi - slack:  # slack: bounds written two ways
                raise InvalidParameterError(
                    f"proposal.{name}",
                    _describe(q),
                    f"its support [{qlo:g}, {qhi:g}] must cover the nominal one "
                    f"[{lo:g}, {hi:g}] (else the weights cannot restore the model)",
                )
        return proposal

    def sample(
        self, n: int, *, seed: int, method: str = "random", proposal: Proposal | None = None
    ) -> EncounterSample:
        """Draw ``n`` encounters, at random or as a scrambled Sobol' sequence.

        Parameters
        ----------
        n : int
            How many encounters, >= 1. With ``method="sobol"`` a power of 2 keeps the
            sequence's balance (scipy warns otherwise).
        seed : int
            Keyword: the seed (``numpy.random.default_rng(seed)`` draws the normals, or
            ``scipy.stats.qmc.Sobol(d, scramble=True, rng=seed)`` the points).
        method : {"random", "sobol"}, default "random"
            Independent standard normals, or Sobol' points ``s`` through ``Phi^{-1}(s)``.
        proposal : Proposal, optional
            Marginals to draw from instead of the nominal ones; the weights restore the model.

        Returns
        -------
        EncounterSample
            The encounters (:meth:`from_unit_normal` of the normals drawn).

        Raises
        ------
        InvalidParameterError
            For ``n < 1``, a seed that is not a whole number >= 0, an unknown method, or a
            proposal that is not a :class:`Proposal`, replaces a fixed parameter or does not
            cover the nominal support (before any work).

        Examples
        --------
        >>> from scipy import stats
        >>> from ccm_opt.studies.safety.encounter_model import EncounterModel, Proposal
        >>> model = EncounterModel()
        >>> near = Proposal(hmd=stats.norm(0, 250), vmd=stats.norm(0, 50))
        >>> s = model.sample(1024, seed=3, method="sobol", proposal=near)
        >>> bool(s.weights.min() >= 0), bool(abs(s.weights.mean() - 1) < 0.05)
        (True, True)

        A proposal draw outside the nominal support (here beyond 1500 ft) weighs 0.
        """
        n = whole_number("n", n)
        seed = whole_number("seed", seed, minimum=0)
        check_choice("method", method, ("random", "sobol"))
        proposal = self._check_proposal(proposal)
        u = _unit_normals(len(self.parameters), seed, method, 0, n)
        out = self._encounters(u, proposal)
        return dataclasses.replace(out, method=method, seed=seed)

    def from_unit_normal(self, u, *, proposal: Proposal | None = None) -> EncounterSample:
        """The encounters of independent standard normals ``u`` (the map of :meth:`sample`).

        Parameters
        ----------
        u : array_like, shape (n, d) or (d,)
            Finite standard-normal coordinates, one column per entry of :attr:`parameters`.
        proposal : Proposal, optional
            Read the replaced dimensions through the proposal's marginals (and weight them).

        Returns
        -------
        EncounterSample
            ``x_k = F_k^{-1}(Phi(u_k))`` per dimension (module notes), method
            ``"unit_normal"``.

        Raises
        ------
        InvalidParameterError
            For ``u`` that is not a finite real array of ``d`` columns and at least one row,
            or a bad proposal (before any work).

        Examples
        --------
        >>> import numpy as np
        >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
        >>> model = EncounterModel()
        >>> s = model.from_unit_normal(np.zeros(len(model.parameters)))
        >>> round(float(s.parameters["t_cpa"].iloc[0]), 9), bool(s.parameters["turn"].iloc[0])
        (50.0, False)
        """
        d = len(self.parameters)
        arr = real_array("u", u, "an array of standard normal coordinates")
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != d or arr.shape[0] < 1:
            raise InvalidParameterError(
                "u", f"array of shape {np.shape(u)}", f"must have shape (n, {d}) with n >= 1"
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidParameterError("u", arr[~np.isfinite(arr)][0].item(), "must be finite")
        proposal = self._check_proposal(proposal)
        out = self._encounters(arr, proposal)
        return dataclasses.replace(out, method="unit_normal", seed=None)

    def _encounters(self, u: np.ndarray, proposal: Proposal | None) -> EncounterSample:
        n = u.shape[0]
        column = {name: k for k, name in enumerate(self.parameters)}
        replaced = {} if proposal is None else dict(proposal.marginals)
        values: dict[str, Any] = {}
        log_w = np.zeros(n)
        for name in _ORDER:
            if name in _FLAGS:
                p = getattr(self, _FLAGS[name])
                if name in column:
                    values[name] = u[:, column[name]] < special.ndtri(p)
                else:
                    values[name] = np.full(n, p == 1.0)
                continue
            nominal = getattr(self, name)
            if name not in column:
                values[name] = np.full(n, nominal)
                continue
            marginal = replaced.get(name, nominal)
            z = u[:, column[name]]
            with np.errstate(all="ignore"):
                x = np.where(z <= 0, marginal.ppf(special.ndtr(z)), marginal.isf(special.ndtr(-z)))
            values[name] = x.astype(float)
            if name in replaced:
                log_w += nominal.logpdf(x) - marginal.logpdf(x)
        table = pd.DataFrame(values)
        table["status"] = self._status(table)
        weights = np.exp(log_w)
        weights.setflags(write=False)
        u = np.array(u, dtype=float)
        u.setflags(write=False)
        return EncounterSample(table, weights, u, proposal=proposal)

    # -- geometry ---------------------------------------------------------------------------

    def _velocities(self, table: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
        """Own and intruder ground velocities, NED [m/s], shape (n, 3)."""
        course = table["own_course"].to_numpy()
        intruder_course = course + table["relative_course"].to_numpy()
        vo, vi = table["own_speed"].to_numpy(), table["intruder_speed"].to_numpy()
        own = np.stack(
            [vo * np.cos(course), vo * np.sin(course), -table["own_vertical_rate"].to_numpy()],
            axis=-1,
        )
        intruder = np.stack(
            [
                vi * np.cos(intruder_course),
                vi * np.sin(intruder_course),
                -table["intruder_vertical_rate"].to_numpy(),
            ],
            axis=-1,
        )
        return own, intruder

    def _placement(self, table: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Air-frame own velocity, intruder velocity and intruder start c0 (module notes)."""
        own, intruder = self._velocities(table)
        w = intruder - own
        speed_h = np.hypot(w[:, 0], w[:, 1])
        with np.errstate(all="ignore"):
            side = np.stack([-w[:, 1], w[:, 0], np.zeros(len(w))], axis=-1) / speed_h[:, None]
        side[~(speed_h > _CLOSURE_TOL)] = 0.0
        hmd, vmd = table["hmd"].to_numpy(), table["vmd"].to_numpy()
        r_cpa = hmd[:, None] * side
        r_cpa[:, 2] = -vmd
        c0 = r_cpa - w * table["t_cpa"].to_numpy()[:, None]
        wind = np.asarray(self.wind)
        return own - wind, intruder - wind, c0

    def _status(self, table: pd.DataFrame) -> np.ndarray:
        v, u, c0 = self._placement(table)
        w = u - v
        status = np.full(len(table), "ok", dtype=object)
        status[np.linalg.norm(c0, axis=1) <= self.detection_distance] = "starts_within_detection"
        status[~(np.hypot(w[:, 0], w[:, 1]) > _CLOSURE_TOL)] = "no_closure"
        with np.errstate(all="ignore"):
            large = np.abs(np.concatenate([v, u, c0], axis=1)).max(axis=1)
        status[~(large <= INPUT_RANGE[1])] = "out_of_range"
        status[np.linalg.norm(v, axis=1) < INPUT_RANGE[0]] = "no_airspeed"
        return status

    def _track(self, row, c0: np.ndarray, u: np.ndarray) -> Track:
        """The maneuvering intruder's track in the air mass (waypoints on the true path)."""
        turns, changes = bool(row["turn"]), bool(row["vertical_change"])
        t_s, rate, t_v = float(row["turn_start"]), float(row["turn_rate"]), 0.0
        times = [0.0]
        if turns:
            steps = max(1, math.ceil(self.turn_duration / self.turn_step - 1e-9))
            times += list(t_s + np.linspace(0.0, self.turn_duration, steps + 1))
        if changes:
            t_v = float(row["vertical_change_start"])
            times.append(t_v)
        times = np.unique(np.asarray(times))
        times = times[np.concatenate([[True], np.diff(times) > 1e-6])]
        times = np.append(times, times[-1] + max(self.turn_step, 1.0))
        speed_h, heading = math.hypot(u[0], u[1]), math.atan2(u[1], u[0])
        points = np.empty((times.size, 3))
        for k, t in enumerate(times):
            if turns and t > t_s:
                arc = min(t, t_s + self.turn_duration) - t_s
                start = c0[:2] + u[:2] * t_s
                turned = heading + rate * arc
                if abs(rate) * arc > 1e-12:
                    shift = (speed_h / rate) * np.array(
                        [
                            math.sin(turned) - math.sin(heading),
                            math.cos(heading) - math.cos(turned),
                        ]
                    )
                else:  # no turn to speak of: the chord is the straight path
                    shift = u[:2] * arc
                after = t - t_s - arc
                end = speed_h * np.array([math.cos(turned), math.sin(turned)]) * after
                points[k, :2] = start + shift + end
            else:
                points[k, :2] = c0[:2] + u[:2] * t
            down = c0[2] + u[2] * t
            if changes and t > t_v:
                down -= float(row["vertical_rate_change"]) * (t - t_v)
            points[k, 2] = down
        return Track(tuple(times), tuple(map(tuple, points)))

    def scenarios(self, sample: EncounterSample) -> list[Scenario | None]:
        """The scenarios of the sample's encounters (None for a row whose status is not ok).

        Parameters
        ----------
        sample : EncounterSample
            Encounters drawn from this model (:meth:`sample` or :meth:`from_unit_normal`).

        Returns
        -------
        list of Scenario or None
            One per row, in order: the own vehicle at the origin with its air-relative
            velocity, the intruder a :class:`~ccm_opt.sim.obstacles.ConstantVelocity`
            obstacle at ``c0`` (module notes), or a :class:`~ccm_opt.sim.obstacles.Track`
            when it maneuvers; the model's ``obstacle_radius``, ``r_sphere``,
            ``detection_distance`` and ``a_max``; plane ``"horizontal"`` when the own
            vehicle flies level in the air mass, else ``"3d"``; named ``"encounter k"``.

        Raises
        ------
        InvalidParameterError
            For ``sample`` that is not an :class:`EncounterSample` of this model's columns.

        Examples
        --------
        >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
        >>> model = EncounterModel()
        >>> s = model.scenarios(model.sample(4, seed=2))[0]
        >>> s.name, s.r_sphere, s.detection_distance
        ('encounter 0', 152.4, 600.0)
        """
        check_instance("sample", sample, EncounterSample, "an EncounterSample")
        table = sample.parameters
        missing = [c for c in (*CONTINUOUS_PARAMETERS, *_FLAGS, "status") if c not in table]
        if missing:
            raise InvalidParameterError(
                "sample", f"columns {list(table.columns)}", f"lacks the columns {missing}"
            )
        v, u, c0 = self._placement(table)
        status = self._status(table)
        out: list[Scenario | None] = []
        vehicle = Vehicle(a_max=self.a_max)
        for k, (index, row) in enumerate(table.iterrows()):
            if status[k] != "ok":
                out.append(None)
                continue
            if row["turn"] or row["vertical_change"]:
                track = self._track(row, c0[k], u[k])
                obstacle = Obstacle(None, self.obstacle_radius, motion=track)
            else:
                obstacle = Obstacle(tuple(c0[k]), self.obstacle_radius, velocity=tuple(u[k]))
            out.append(
                Scenario(
                    (0.0, 0.0, 0.0),
                    tuple(float(x) for x in v[k]),
                    obstacle,
                    self.r_sphere,
                    self.detection_distance,
                    plane="horizontal" if v[k, 2] == 0.0 else "3d",
                    vehicle=vehicle,
                    name=f"encounter {index}",
                )
            )
        return out

    def __repr__(self) -> str:
        shown = []
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            text = _describe(value) if f.name in _DOMAINS else repr(value)
            shown.append(f"{f.name}={text.removesuffix(' (fixed)')}")
        return f"EncounterModel({', '.join(shown)})"

    def _repr_html_(self) -> str:
        extra = (
            f"<p>wind {self.wind} m/s, obstacle radius {self.obstacle_radius:g} m, r_sphere "
            f"{self.r_sphere:g} m, detection distance {self.detection_distance:g} m, a_max "
            f"{self.a_max:g} m/s^2, turn {self.turn_duration:g} s in steps of "
            f"{self.turn_step:g} s</p>"
        )
        return "<p><b>EncounterModel</b></p>" + self.marginals()._repr_html_() + extra


def encounter_scenarios(model: EncounterModel, sample: EncounterSample) -> list[Scenario | None]:
    """The scenarios of a sample's encounters: :meth:`EncounterModel.scenarios` as a function.

    Parameters
    ----------
    model : EncounterModel
        The model the sample was drawn from.
    sample : EncounterSample
        Its encounters.

    Returns
    -------
    list of Scenario or None
        One per row (None where the status is not ``"ok"``).

    Raises
    ------
    InvalidParameterError
        For a model that is not an :class:`EncounterModel`, and as the method raises.

    Examples
    --------
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel, encounter_scenarios
    >>> model = EncounterModel()
    >>> len(encounter_scenarios(model, model.sample(3, seed=0)))
    3
    """
    check_instance("model", model, EncounterModel, "an EncounterModel")
    return model.scenarios(sample)


def air_frame_obstacle(obstacle: Obstacle, wind) -> Obstacle:
    """A ground-referenced obstacle as the replay's air-mass frame sees it.

    Parameters
    ----------
    obstacle : Obstacle
        An obstacle whose position and motion are given over the ground, with the frames
        coinciding at ``t = 0``.
    wind : array_like (3,)
        Steady wind: the air mass's NED velocity over the ground [m/s].

    Returns
    -------
    Obstacle
        The same radius and pop-up time; the motion seen from the air mass: a static
        obstacle becomes ``ConstantVelocity(-wind)``, a constant velocity ``u`` becomes
        ``u - wind``, a track's waypoints ``w_k`` at ``t_k`` become ``w_k - wind t_k``.

    Raises
    ------
    InvalidParameterError
        For something that is not an Obstacle, a wind that is not three finite numbers, or a
        motion model other than the built-in ones.

    Notes
    -----
    A position ``x_g(t)`` over the ground is ``x_a(t) = x_g(t) - W t`` in the frame moving
    with the air at ``W`` (equal at ``t = 0``); its velocity is ``dx_g/dt - W``.

    Examples
    --------
    >>> from ccm_opt import Obstacle
    >>> from ccm_opt.studies.safety.encounter_model import air_frame_obstacle
    >>> air_frame_obstacle(Obstacle([300, 0, 0], 5.0), [4, -3, 0]).motion
    ConstantVelocity(vector=(-4.0, 3.0, 0.0))
    """
    check_instance("obstacle", obstacle, Obstacle, "an Obstacle")
    w = np.asarray(vector3("wind", wind))
    motion = obstacle.motion
    if type(motion) is Static:
        moved = ConstantVelocity(tuple(-w + 0.0))
    elif type(motion) is ConstantVelocity:
        moved = ConstantVelocity(tuple(np.asarray(motion.vector) - w + 0.0))
    elif type(motion) is Track:
        times = np.asarray(motion.times)
        points = np.asarray(motion.waypoints) - times[:, None] * w
        moved = Track(motion.times, tuple(map(tuple, points)))
    else:
        raise InvalidParameterError(
            "obstacle.motion", motion, "only Static, ConstantVelocity and Track are moved"
        )
    return Obstacle(
        obstacle.center, obstacle.radius, motion=moved, pop_up_time=obstacle.pop_up_time
    )
