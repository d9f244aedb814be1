"""Rare events over flown encounters: the score of an encounter model's normals, by flight.

The rare-event estimators of :mod:`~ccm_opt.studies.safety.rare_events` search the standard
normals ``u`` behind an encounter model for an event ``score(u) <= 0``. :func:`encounter_score`
makes that score out of flights: each row of ``u`` is mapped to its encounter by
:meth:`~ccm_opt.studies.safety.encounter_model.EncounterModel.from_unit_normal` (the map a
plain sample uses), flown with the law (the batch replay) or straight (the unequipped
baseline), and measured by a continuous margin whose sign is the event's:

- ``"nmac"``: :func:`~ccm_opt.studies.safety.measurement.nmac_margin`, how many NMAC
  cylinder sizes the flight kept (below 0: an NMAC);
- ``"sphere"``: ``d_min / (r_sphere (1 - CONTACT_TOL)) - 1``, below 0 exactly when the
  flight entered its avoidance sphere as :func:`~.measurement.encounter_metrics` counts it.

The cross-entropy method then moves its proposal over the encounter parameters themselves,
towards the encounters that come closest, and each replay it counts is one encounter flown.
"""

from __future__ import annotations

import numpy as np

from ..._validation import check_choice, check_instance, real_array, real_number
from ...errors import InvalidParameterError
from ...models.well_clear import NMAC_THRESHOLDS, NMACThresholds
from ...sim.guidance.base import TRANSITIONS
from ...sim.guidance.planar import MANEUVERS
from ...sim.replay import simulate_batch
from ...sim.replay.batch import ENGINES
from ...sim.scenario import resolve_radius
from ...sim.trajectory import CONTACT_TOL
from .encounter_model import EncounterModel
from .estimators import FAILURE_POLICIES
from .measurement import (
    FAILED_STATUSES,
    _least_distance,
    _relative_track,
    nmac_margin,
    unmitigated_flight,
)

__all__ = ["FAILED_SCORE", "SCORE_EVENTS", "UNFLOWN_SCORE", "EncounterScore", "encounter_score"]

SCORE_EVENTS = ("nmac", "sphere")
"""The events an :class:`EncounterScore` measures: an NMAC, or the avoidance sphere entered."""

UNFLOWN_SCORE = 1e6
"""The score of a row whose encounter is not valid (not flown): no event, and farther from it
than any flight scores (the estimates are of P(event and valid encounter), as
:func:`~ccm_opt.studies.safety.assessment.assess` counts them)."""

FAILED_SCORE = -1.0
"""The score of a failed flight with ``failures="event"``: in the event."""


class EncounterScore:
    """A vectorised ``score(u)`` of an encounter model's normals, each row flown and measured.

    Made by :func:`encounter_score`; pass it, with :attr:`dimension`, to
    :func:`~ccm_opt.studies.safety.rare_events.cross_entropy`,
    :func:`~ccm_opt.studies.safety.rare_events.importance_sampling` or
    :func:`~ccm_opt.studies.safety.rare_events.monte_carlo`.

    Attributes
    ----------
    model : EncounterModel
        The encounter model.
    event : str
        One of :data:`SCORE_EVENTS`.
    mitigated : bool
        Whether the law flies (True) or the own vehicle flies its line straight (False).
    dimension : int
        The number of normals per encounter (``len(model.parameters)``).
    flights : int
        Encounters flown so far by this score (a valid row is one flight; an invalid one is
        none).
    """

    def __init__(self, model, event, mitigated, failures, flight, nmac) -> None:
        self.model, self.event, self.mitigated = model, event, mitigated
        self.failures, self.nmac = failures, nmac
        self._flight = flight
        self.dimension = len(model.parameters)
        self.flights = 0

    def __repr__(self) -> str:
        how = "with the law" if self.mitigated else "straight"
        return (
            f"EncounterScore({self.event!r}, flown {how}, {self.dimension} normals, "
            f"{self.flights} flights so far)"
        )

    def __call__(self, u) -> np.ndarray:
        """The scores of the rows of ``u`` (n, :attr:`dimension`): below 0 in the event."""
        u = np.atleast_2d(real_array("u", u))
        sample = self.model.from_unit_normal(u)
        scenarios = self.model.scenarios(sample)
        scores = np.full(len(scenarios), UNFLOWN_SCORE)
        rows = [k for k, sc in enumerate(scenarios) if sc is not None]
        cases = [scenarios[k] for k in rows]
        options = self._flight
        if self.mitigated and cases:
            flown = simulate_batch(cases, trajectories=True, metrics=False, **options)
            flights = list(flown.trajectories)
        else:
            end, dt = options["t_final"], options["dt"]
            flights = [unmitigated_flight(sc, end, dt) for sc in cases]
        for k, sc, flight in zip(rows, cases, flights, strict=True):
            if self.mitigated and str(flight.status) in FAILED_STATUSES:
                scores[k] = FAILED_SCORE if self.failures == "event" else UNFLOWN_SCORE
            elif self.event == "nmac":
                scores[k] = nmac_margin(sc, flight, nmac=self.nmac)
            else:
                scores[k] = _sphere_margin(sc, flight)
        self.flights += len(cases)
        return scores


def _sphere_margin(scenario, flight) -> float:
    """``d_min / (r_sphere (1 - CONTACT_TOL)) - 1`` of a flight (the least distance between
    samples too, as :func:`~.measurement.encounter_metrics` measures it)."""
    _, r, _, curving = _relative_track(scenario.obstacle, flight)
    least, _ = _least_distance(flight, scenario.obstacle, r, curving)
    r_sphere = float(resolve_radius(flight.scenario).r_sphere)
    return least / (r_sphere * (1.0 - CONTACT_TOL)) - 1.0


def encounter_score(
    model: EncounterModel,
    *,
    event: str = "nmac",
    mitigated: bool = True,
    failures: str = "event",
    nmac: NMACThresholds = NMAC_THRESHOLDS,
    maneuver: str = "curvature",
    engine: str = "auto",
    t_final: float | None = None,
    dt: float = 0.01,
    transition: str = "heading",
) -> EncounterScore:
    """The score of an encounter model's normals by flight, for the rare-event estimators.

    Parameters
    ----------
    model : EncounterModel
        The encounter model whose normals ``u`` are searched.
    event : {"nmac", "sphere"}, default "nmac"
        The event (:data:`SCORE_EVENTS`).
    mitigated : bool, default True
        Fly the law (the batch replay, :func:`~ccm_opt.sim.replay.simulate_batch`), or fly
        straight (:func:`~ccm_opt.studies.safety.measurement.unmitigated_flight`, the
        unequipped baseline).
    failures : {"event", "exclude"}, default "event"
        A failed flight of the law scores :data:`FAILED_SCORE` (in the event), or
        :data:`UNFLOWN_SCORE` (out of it: the estimate is then of P(event and not failed)).
    nmac : NMACThresholds, default NMAC_THRESHOLDS
        The NMAC cylinder.
    maneuver : {"curvature", "sharp"}, default "curvature"
        The law's maneuver.
    engine : {"auto", "batch", "single"}, default "auto"
        The replay engine.
    t_final : float, optional
        End time of each flight [s]; default the replay's (straight flights: the closest
        approach of the commanded line covered).
    dt : float, default 0.01
        Sample step [s]. The straight flights are exact at any step (the relative motion is
        straight between samples, and measured exactly there).
    transition : {"heading", "distance"}, default "heading"
        How region 3 ends.

    Returns
    -------
    EncounterScore
        ``score(u)`` for ``u`` of shape (n, ``score.dimension``): one number per row, below 0
        exactly in the event (module notes); :data:`UNFLOWN_SCORE` for a row whose encounter
        is not valid.

    Raises
    ------
    InvalidParameterError
        Before any flight: a model that is not an :class:`EncounterModel`, an unknown event,
        failure policy, maneuver, engine or transition, ``mitigated`` not a bool, thresholds
        of the wrong type, a ``t_final`` or ``dt`` not finite and positive.

    Notes
    -----
    With ``I(u) = 1{score(u) <= 0}``, ``E[I(u)]`` for ``u ~ N(0, I)`` is the probability of
    the event and a valid encounter under the model, as :func:`~.assessment.assess` estimates
    it from a plain sample: both map ``u`` by the same
    :meth:`~.encounter_model.EncounterModel.from_unit_normal`. The margins are continuous in
    the encounter's parameters where the flights are, so the cross-entropy levels can move
    towards the event from encounters that only come near it; an invalid encounter scores
    :data:`UNFLOWN_SCORE`, above any level the elite samples set, and never joins them once
    a level is below it.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy import stats
    >>> from ccm_opt.studies.safety import EncounterModel, encounter_score
    >>> fixed = dict(own_speed=25.0, intruder_speed=30.0, relative_course=np.pi,
    ...              own_course=0.0, own_vertical_rate=0.0, intruder_vertical_rate=0.0,
    ...              turn_probability=0.0, turn_rate=0.0, turn_start=0.0,
    ...              vertical_change_probability=0.0, vertical_rate_change=0.0,
    ...              vertical_change_start=0.0, t_cpa=50.0)   # level and head-on
    >>> model = EncounterModel(hmd=stats.norm(600.0, 200.0), vmd=stats.norm(0.0, 50.0), **fixed)
    >>> score = encounter_score(model, mitigated=False, dt=1.0)
    >>> score.dimension
    2
    >>> u = np.array([[0.0, 0.0], [-3.0, 0.0]])   # HMD 600 m, then 0 m; VMD 0 m
    >>> np.round(score(u), 6).tolist(), score.flights
    ([2.937008, -1.0], 2)
    """
    check_instance("model", model, EncounterModel, "an EncounterModel")
    check_choice("event", event, SCORE_EVENTS)
    if not isinstance(mitigated, bool):
        raise InvalidParameterError("mitigated", mitigated, "must be True or False")
    check_choice("failures", failures, FAILURE_POLICIES)
    check_instance("nmac", nmac, NMACThresholds, "an NMACThresholds")
    check_choice("maneuver", maneuver, MANEUVERS)
    check_choice("engine", engine, ENGINES)
    check_choice("transition", transition, TRANSITIONS)
    t_final = real_number("t_final", t_final, positive=True, allow_none=True)
    dt = real_number("dt", dt, positive=True)
    flight = dict(maneuver=maneuver, t_final=t_final, dt=dt, transition=transition, engine=engine)
    return EncounterScore(model, event, mitigated, failures, flight, nmac)
