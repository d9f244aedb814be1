"""The end-to-end safety assessment of a law: sample, fly, measure, estimate.

:func:`assess` draws encounters from an
:class:`~ccm_opt.studies.safety.encounter_model.EncounterModel` (at random or as a scrambled
Sobol' sequence, from the model or from an importance-sampling proposal), makes a
:class:`~ccm_opt.sim.scenario.Scenario` of each valid one, flies each with the law and
straight (:func:`~ccm_opt.studies.safety.measurement.assess_encounters`), and turns the
per-encounter outcomes into probabilities with confidence intervals
(:func:`~ccm_opt.studies.safety.estimators.estimate_probability`,
:func:`~ccm_opt.studies.safety.estimators.risk_ratio`). The result, a
:class:`SafetyAssessment`, keeps one row per sampled encounter, flown or not.

Denominators
------------
Every estimate counts all ``n`` sampled encounters. An encounter the model could not make a
scenario of (its sample status is not ``"ok"``:
:data:`~ccm_opt.studies.safety.encounter_model.ENCOUNTER_STATUSES`, e.g. the intruder already
within the detection distance at the start) is not flown; it is a row of the table with its
sample status, and it counts in every estimate as an encounter *without* the event, with the
law and without it alike. The probabilities are therefore those of a valid encounter with the
event, per encounter of the model, ``P(event and valid)``; ``P(event | valid)`` is that
divided by the fraction of valid encounters, whose count :meth:`SafetyAssessment.counts`
gives. The risk ratio does not depend on the choice: the unflown rows add nothing to either
probability's numerator and the same to both denominators (and nothing to the delta method's
variance sum, their terms being 0). A flight that failed (the replay stopped early) is an
event by default, the conservative reading, or left out of the denominators with
``failures="exclude"`` (:func:`~ccm_opt.studies.safety.estimators.estimate_probability`); a
straight flight never fails.

Chunks and stores
-----------------
The valid encounters are flown in chunks of ``chunk_size`` consecutive sampled encounters
(:data:`ASSESSMENT_CHUNK`), one call of the flights each. With ``store=`` each chunk's rows
go, as it finishes, to the checkpoint store of :mod:`ccm_opt.studies.sweeps` (manifest,
checksummed Parquet chunks, a lock), whose manifest records what makes the flights (the
model's marginals and fields in full precision, the proposal, ``n``, seed and method, the
maneuver, thresholds and flight settings); ``resume=True`` reads the finished chunks back and
flies only the others, and the table is the same, bit for bit, as a run without a store of
the same chunks.

Workers
-------
A chunk is computed from those recorded options alone (the chunk mode ``"safety-assessment"``
of the sweeps' executors, :func:`~ccm_opt.studies.sweeps.chunks.register_chunk_mode`), so it
can be flown anywhere: in this process, on local worker processes (``workers=N``) or on a
Dask cluster (``scheduler=``), as the sweeps' chunks are. A worker rebuilds the model and
the proposal from their recorded marginals (a :mod:`scipy.stats` distribution by its name
and parameters), draws only its chunk's share of the sample, makes the scenarios of its
valid encounters and flies them; nothing but the options and the chunk's index travels. Its
share is drawn exactly: a Sobol' sample's points ``start .. stop - 1`` by
``fast_forward(start)`` of the same scrambled engine; a random sample's normals by running
the same generator past the ``start * d`` normals before them (``Generator.standard_normal``
fills an array value after value, so the stream does not depend on how it is cut), each
process keeping its generator where the last chunk left it, so that chunks asked in order
cost one pass over the stream in all. The chunk's encounters are therefore those of the
whole sample, bit for bit, and every executor flies the same chunks: the same rows
serially, on workers, on a cluster and resumed.
"""

from __future__ import annotations

import contextlib
import dataclasses
import html
import json
import threading
import time
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ..._validation import (
    check_choice,
    check_flag,
    check_instance,
    check_output_path,
    real_number,
    whole_number,
)
from ...errors import InvalidParameterError
from ...models.well_clear import DO365_PHASE1, NMAC_THRESHOLDS, NMACThresholds, WellClearThresholds
from ...sim.guidance.base import TRANSITIONS
from ...sim.guidance.planar import MANEUVERS
from ...sim.replay.batch import ENGINES
from ..sweeps.chunks import SweepSpec, chunk_rows, normalize, register_chunk_mode
from ..sweeps.executors import check_workers, connect, execute, incomplete_error
from ..sweeps.store import check_store, open_store, write_chunk
from .encounter_model import (
    ENCOUNTER_STATUSES,
    EncounterModel,
    EncounterSample,
    Proposal,
    _unit_normals,
)
from .estimators import FAILURE_POLICIES, Estimate, RiskRatio, _confidence
from .estimators import estimate_probability as _estimate
from .estimators import risk_ratio as _risk_ratio
from .measurement import EncounterMetrics, _check_thresholds, _columns, assess_encounters

__all__ = [
    "ASSESSMENT_CHUNK",
    "ASSESSMENT_ESTIMATES",
    "SAMPLING_METHODS",
    "SafetyAssessment",
    "assess",
]

ASSESSMENT_CHUNK = 256
"""Encounters flown per chunk by :func:`assess` (one call of the batch engine, one file of a
store), unless its ``chunk_size`` says otherwise."""

SAMPLING_METHODS = ("sobol", "random")
"""How :func:`assess` draws the encounters: scrambled Sobol' points or independent normals."""

ASSESSMENT_ESTIMATES = {
    "p_nmac": "P(NMAC) with the law",
    "p_nmac_unmitigated": "P(NMAC) without the law (straight flight)",
    "p_loss_of_well_clear": "P(loss of DO-365 well-clear) with the law",
    "p_loss_of_well_clear_unmitigated": "P(loss of well-clear) without the law",
    "p_sphere_violated": "P(avoidance sphere entered) with the law",
    "risk_ratio": "NMAC risk ratio P(NMAC | law) / P(NMAC | no law), paired",
}
"""The estimates of a :class:`SafetyAssessment`, by field name, with what each is."""

_FLIGHT_RENAMES = {"status": "flight_status", "detail": "flight_detail"}
_FLIGHT_NAMES = {v: k for k, v in _FLIGHT_RENAMES.items()}
_MODE = "safety-assessment"  # the mode of an assessment's store (SweepSpec.mode)
_FIELD_TYPES = {f.name: str(f.type) for f in dataclasses.fields(EncounterMetrics)}


@dataclass(frozen=True, eq=False)
class SafetyAssessment:
    """A law assessed over sampled encounters: one row per encounter, and the estimates.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per sampled encounter, in sample order: ``encounter`` (its row, 0-based),
        the sampled parameters (:attr:`EncounterSample.parameters`, SI units), ``weight``
        (1 without a proposal), ``sample_status`` (a key of
        :data:`~ccm_opt.studies.safety.encounter_model.ENCOUNTER_STATUSES`), ``flown``
        (whether it was a valid encounter, flown), then the columns of
        :attr:`~ccm_opt.studies.safety.measurement.EncounterAssessment.table` but
        ``case`` and ``name``, with ``status`` and ``detail`` named ``flight_status`` and
        ``flight_detail``: missing (``<NA>``, NaN) on the rows not flown; the boolean
        columns are pandas' nullable ``boolean``.
    p_nmac, p_nmac_unmitigated : Estimate
        P(NMAC) with the law and without it.
    p_loss_of_well_clear, p_loss_of_well_clear_unmitigated : Estimate
        P(loss of well-clear) with the law and without it.
    p_sphere_violated : Estimate
        P(the law's flight entered its avoidance sphere).
    risk_ratio : RiskRatio
        The paired NMAC risk ratio.
    sample : EncounterSample
        The encounters drawn.
    model : EncounterModel
        The model they were drawn from.
    maneuver : str
        The law's maneuver.
    confidence : float
        The intervals' confidence level.
    failures : str
        How the failed flights were counted (:data:`~ccm_opt.studies.safety.estimators.
        FAILURE_POLICIES`).
    weighted : bool
        Whether the estimates are weighted (the sample was drawn from a proposal).
    nmac_thresholds : NMACThresholds
        The NMAC cylinder used.
    well_clear_thresholds : WellClearThresholds
        The well-clear thresholds used.
    seconds : float
        Wall time of the assessment [s].
    store : str or None
        The checkpoint folder, if any.
    chunks_computed, chunks_reused : int
        The chunks flown in this call, and those read from the store.
    """

    table: pd.DataFrame
    p_nmac: Estimate
    p_nmac_unmitigated: Estimate
    p_loss_of_well_clear: Estimate
    p_loss_of_well_clear_unmitigated: Estimate
    p_sphere_violated: Estimate
    risk_ratio: RiskRatio
    sample: EncounterSample
    model: EncounterModel
    maneuver: str
    confidence: float
    failures: str
    weighted: bool
    nmac_thresholds: NMACThresholds
    well_clear_thresholds: WellClearThresholds
    seconds: float
    store: str | None = None
    chunks_computed: int = 0
    chunks_reused: int = 0

    def __len__(self) -> int:
        return len(self.table)

    def estimates(self) -> dict:
        """The estimates by field name (:data:`ASSESSMENT_ESTIMATES`), in that order."""
        return {name: getattr(self, name) for name in ASSESSMENT_ESTIMATES}

    def summary(self) -> pd.DataFrame:
        """The estimates as a table, one row each (:data:`ASSESSMENT_ESTIMATES`).

        Returns
        -------
        pandas.DataFrame
            Index the estimate's name; columns ``estimate``, ``lower``, ``upper`` (the
            interval at :attr:`confidence`), ``events`` (counted encounters with the event;
            missing for the ratio), ``n`` (the encounters counted), ``effective_sample_size``
            (Kish's; for the ratio, that of its pairs), ``relative_error`` (standard error
            over estimate; for the ratio the delta method's standard error of its logarithm,
            the same to first order), ``method`` (of the interval).
        """
        rows = {}
        for name, est in self.estimates().items():
            if isinstance(est, RiskRatio):
                rows[name] = {
                    "estimate": est.ratio,
                    "lower": est.lower,
                    "upper": est.upper,
                    "events": pd.NA,
                    "n": est.encounters,
                    "effective_sample_size": est.mitigated.effective_sample_size,
                    "relative_error": est.log_standard_error,
                    "method": est.method,
                }
            else:
                rows[name] = {
                    "estimate": est.value,
                    "lower": est.lower,
                    "upper": est.upper,
                    "events": est.events,
                    "n": est.encounters,
                    "effective_sample_size": est.effective_sample_size,
                    "relative_error": est.relative_error,
                    "method": est.method,
                }
        table = pd.DataFrame.from_dict(rows, orient="index")
        table["events"] = table["events"].astype("Int64")
        table["n"] = table["n"].astype(int)
        return table

    def counts(self) -> pd.Series:
        """How many encounters: sampled, flown, not flown by sample status, and with each
        outcome.

        Returns
        -------
        pandas.Series
            ``encounters`` (sampled), ``flown``, one entry per sample status other than
            ``"ok"`` (:data:`~ccm_opt.studies.safety.encounter_model.ENCOUNTER_STATUSES`,
            zero ones included), ``failed`` (flights), and the flown encounters with
            ``nmac``, ``unmitigated_nmac``, ``induced_nmac``, ``resolved_nmac``,
            ``loss_of_well_clear``, ``unmitigated_loss_of_well_clear``,
            ``sphere_violated`` (a failed flight counted by what it flew).
        """
        t = self.table
        out = {"encounters": len(t), "flown": int(t["flown"].sum())}
        status = t["sample_status"]
        out |= {s: int((status == s).sum()) for s in ENCOUNTER_STATUSES if s != "ok"}
        for name in (
            "failed",
            "nmac",
            "unmitigated_nmac",
            "induced_nmac",
            "resolved_nmac",
            "loss_of_well_clear",
            "unmitigated_loss_of_well_clear",
            "sphere_violated",
        ):
            out[name] = int(t[name].fillna(False).sum())
        return pd.Series(out, name="count")

    def to_dataframe(self) -> pd.DataFrame:
        """The per-encounter table (a copy)."""
        return self.table.copy()

    def to_parquet(self, path):
        """Write the per-encounter table to a Parquet file; returns its path.

        Parameters
        ----------
        path : str or os.PathLike
            The file, ending in ``.parquet``, in a folder that exists.

        Returns
        -------
        pathlib.Path

        Raises
        ------
        InvalidParameterError
            For a path of another suffix, or whose folder does not exist or cannot be written
            (before writing).
        """
        out = check_output_path("path", path, [".parquet"])
        self.table.to_parquet(out, index=False)
        return out

    def _head(self) -> str:
        c = self.counts()
        lost = c["encounters"] - c["flown"]
        how = "weighted, " if self.weighted else ""
        return (
            f"{c['encounters']} encounters ({self.sample.method}, seed {self.sample.seed}), "
            f"{c['flown']} flown, {lost} not flown, {c['failed']} flights failed "
            f"(counted {'as events' if self.failures == 'event' else 'out'}); "
            f"{how}{self.confidence:.0%} intervals; maneuver {self.maneuver}; "
            f"{self.seconds:.3g} s"
        )

    def __repr__(self) -> str:
        return f"<SafetyAssessment: {self._head()}>"

    def _repr_html_(self) -> str:
        head = f"<p><b>SafetyAssessment</b>: {html.escape(self._head())}</p>"
        return head + self.summary()._repr_html_() + self.table.head(10)._repr_html_()


def _kind(column: str) -> str:
    """The type of a flight column: ``"bool"``, ``"float"`` or ``"str"``."""
    if column in ("failed", "induced_nmac", "resolved_nmac"):
        return "bool"
    if column in ("engine", "status", "detail"):
        return "str"
    return _FIELD_TYPES[column.removeprefix("unmitigated_")]


def _flight_table(flights: pd.DataFrame, flown: np.ndarray) -> pd.DataFrame:
    """The flights' rows placed at their encounters, the rows not flown missing."""
    table = flights.drop(columns=["case", "name"])
    table.index = np.flatnonzero(flown)
    table = table.reindex(range(flown.size))
    for c in table.columns:
        kind = _kind(c)
        if kind == "bool":
            table[c] = table[c].astype("boolean")
        elif kind == "float":
            table[c] = table[c].astype(float)
        else:
            table[c] = table[c].astype(object).where(table[c].notna(), None)
    return table.rename(columns=_FLIGHT_RENAMES)


def _encoded(table: pd.DataFrame) -> pd.DataFrame:
    """A chunk's flight table as the store keeps it (the sweeps' dtypes, :func:`normalize`):
    the nullable booleans as 1.0, 0.0 and NaN, a missing text as ``""``."""
    out = table.copy()
    for c in out.columns:
        if str(out[c].dtype) == "boolean":
            out[c] = out[c].astype("Float64").astype(float)
    return normalize(out)


def _decoded(flights: pd.DataFrame, flown: np.ndarray) -> pd.DataFrame:
    """The flight columns of the table from their stored form (:func:`_encoded`)."""
    out = flights.copy()
    for c in out.columns:
        kind = _kind(_FLIGHT_NAMES.get(c, c))
        if kind == "bool":
            out[c] = pd.array([pd.NA if np.isnan(x) else bool(x) for x in out[c]], dtype="boolean")
        elif kind == "str":
            out[c] = out[c].astype(object).where(flown, None)
    return out


def _marginal_identity(value):
    """A marginal as plain JSON: a number, or a distribution's name and parameters."""
    if isinstance(value, float):
        return value
    return {
        "distribution": value.dist.name,
        "args": [float(a) for a in value.args],
        "kwds": {k: float(v) for k, v in sorted(value.kwds.items())},
    }


def _identity(model, proposal, seed: int, method: str, flight) -> dict:
    """What makes an assessment's flights: the options recorded in its store's manifest."""
    fields = {}
    for f in dataclasses.fields(model):
        value = getattr(model, f.name)
        fields[f.name] = list(value) if f.name == "wind" else _marginal_identity(value)
    q = None if proposal is None else {k: _marginal_identity(v) for k, v in proposal.marginals}
    settings = dict(flight)
    settings["nmac"] = dataclasses.asdict(flight["nmac"])
    settings["well_clear"] = dataclasses.asdict(flight["well_clear"])
    return {
        "model": fields,
        "proposal": q,
        "seed": seed,
        "method": method,
        "flight": settings,
    }


# ------------------------------------------------------------------------------ one chunk
# the model and proposal of the assessment running in this process (its own objects), and
# those rebuilt from recorded options by a worker; by the options' JSON
_MODELS: dict[str, tuple[EncounterModel, Proposal | None]] = {}
# per process, the random generators of the samples being flown, where the last chunk left
# them: (seed, d) -> [generator, rows drawn]
_STREAMS: dict[tuple[int, int], list] = {}
_LOCK = threading.Lock()  # a Dask worker may fly chunks in several threads
_SKIP_ROWS = 1 << 16  # rows of normals drawn at a time to run a generator past a chunk's start
_CACHED = 8  # models and generators kept per process


def _options_key(options: dict) -> str:
    return json.dumps(options, sort_keys=True, separators=(",", ":"))


def _marginal_of(value):
    """A marginal from its recorded form (:func:`_marginal_identity`)."""
    if isinstance(value, dict):
        return getattr(stats, value["distribution"])(*value["args"], **value["kwds"])
    return value


def _rebuilt(options: dict) -> tuple[EncounterModel, Proposal | None]:
    """The model and the proposal of recorded options (a worker's copy)."""
    fields = {
        k: (tuple(v) if k == "wind" else _marginal_of(v)) for k, v in options["model"].items()
    }
    q = options["proposal"]
    proposal = None if q is None else Proposal(**{k: _marginal_of(v) for k, v in q.items()})
    return EncounterModel(**fields), proposal


def _check_rebuilds(model: EncounterModel, proposal: Proposal | None) -> None:
    """Refuse a marginal a worker could not rebuild by its :mod:`scipy.stats` name."""
    given = [("model", f.name, getattr(model, f.name)) for f in dataclasses.fields(model)]
    if proposal is not None:
        given += [("proposal", name, value) for name, value in proposal.marginals]
    for owner, name, value in given:
        dist = getattr(value, "dist", None)
        if dist is None:
            continue
        named = getattr(stats, dist.name, None)
        if type(named) is not type(dist):
            raise InvalidParameterError(
                owner,
                f"{name}={dist.name}",
                "is not a scipy.stats distribution a worker can rebuild by its name: "
                "assess it without workers or scheduler",
            )


def _models_of(options: dict) -> tuple[EncounterModel, Proposal | None]:
    key = _options_key(options)
    with _LOCK:
        held = _MODELS.get(key)
    if held is None:
        held = _rebuilt(options)
        with _LOCK:
            if len(_MODELS) >= _CACHED:
                _MODELS.clear()
            _MODELS.setdefault(key, held)
    return held


def _unit_normal(d: int, seed: int, method: str, start: int, stop: int) -> np.ndarray:
    """Rows ``start .. stop - 1`` of the standard normals :meth:`EncounterModel.sample` draws
    (:func:`~ccm_opt.studies.safety.encounter_model._unit_normals`); at random, from the
    generator this process last left past ``start`` when it can (module notes)."""
    if method == "sobol":
        with warnings.catch_warnings():  # the whole sample's draw warned already, if at all
            warnings.filterwarnings("ignore", "The balance properties", UserWarning)
            return _unit_normals(d, seed, method, start, stop)
    with _LOCK:
        rng, at = _STREAMS.pop((seed, d), (None, 0))
        if rng is None or at > start:
            rng, at = np.random.default_rng(seed), 0
        while at < start:
            step = min(start - at, _SKIP_ROWS)
            rng.standard_normal((step, d))
            at += step
        u = _unit_normals(d, seed, method, start, stop, rng=rng)
        if len(_STREAMS) >= _CACHED:
            _STREAMS.clear()
        _STREAMS[(seed, d)] = [rng, stop]
    return u


def _flight_settings(recorded: dict) -> dict:
    """The keywords of :func:`assess_encounters` from their recorded form."""
    flight = dict(recorded)
    flight["nmac"] = NMACThresholds(**recorded["nmac"])
    flight["well_clear"] = WellClearThresholds(**recorded["well_clear"])
    return flight


def _fly_chunk(spec: SweepSpec, k: int, stop=None) -> pd.DataFrame:
    """The flights of chunk ``k`` of an assessment, from its recorded options alone.

    The chunk function of the mode ``"safety-assessment"`` of the sweeps' executors
    (:func:`~ccm_opt.studies.sweeps.chunks.register_chunk_mode`): the chunk's encounters,
    rows ``k * chunk_size`` on, drawn exactly as the whole sample draws them (module notes),
    their valid ones flown with the law and straight.

    Parameters
    ----------
    spec : SweepSpec
        The assessment's spec: its options are :func:`_identity`'s.
    k : int
        The chunk.
    stop : callable, optional
        Called after the chunk's flights (the executors' Ctrl-C check).

    Returns
    -------
    pandas.DataFrame
        One row per encounter of the chunk, the flight columns in their stored form
        (:func:`_encoded`), missing on the rows not flown.
    """
    o = spec.options
    model, proposal = _models_of(o)
    start = k * spec.chunk_size
    stop_row = start + chunk_rows(spec, k)
    u = _unit_normal(len(model.parameters), int(o["seed"]), o["method"], start, stop_row)
    sample = model.from_unit_normal(u, proposal=proposal)
    # named by their rows in the whole sample, as its scenarios are
    params = sample.parameters.set_axis(pd.RangeIndex(start, stop_row))
    scenarios = model.scenarios(dataclasses.replace(sample, parameters=params))
    flown = np.array([sc is not None for sc in scenarios], dtype=bool)
    cases = [sc for sc in scenarios if sc is not None]
    flight = _flight_settings(o["flight"])
    flights = (
        assess_encounters(cases, **flight).table if cases else pd.DataFrame(columns=_columns())
    )
    if stop is not None:
        stop()
    return _encoded(_flight_table(flights, flown))


register_chunk_mode(_MODE, _fly_chunk)


@contextlib.contextmanager
def _own_models(options: dict, model: EncounterModel, proposal: Proposal | None):
    """This process flies its chunks with the caller's own model and proposal objects."""
    key = _options_key(options)
    with _LOCK:
        _MODELS[key] = (model, proposal)
    try:
        yield
    finally:
        with _LOCK:
            _MODELS.pop(key, None)


def assess(
    model: EncounterModel,
    n: int,
    *,
    seed: int,
    method: str = "sobol",
    proposal: Proposal | None = None,
    maneuver: str = "curvature",
    nmac: NMACThresholds = NMAC_THRESHOLDS,
    well_clear: WellClearThresholds = DO365_PHASE1,
    confidence: float = 0.95,
    failures: str = "event",
    engine: str = "auto",
    t_final: float | None = None,
    dt: float = 0.01,
    transition: str = "heading",
    chunk_size: int = ASSESSMENT_CHUNK,
    store=None,
    resume: bool = False,
    workers: int | None = None,
    scheduler=None,
) -> SafetyAssessment:
    """Assess a law over ``n`` encounters of a model, with and without it, with intervals.

    The estimates are P(NMAC), P(loss of well-clear) and P(sphere entered) with the law,
    the first two without it, and the paired NMAC risk ratio.

    Parameters
    ----------
    model : EncounterModel
        The encounter model.
    n : int
        How many encounters to draw, >= 1 (a power of 2 for ``method="sobol"`` keeps the
        sequence balanced; scipy warns otherwise).
    seed : int
        Keyword: the sample's seed (:meth:`EncounterModel.sample`).
    method : {"sobol", "random"}, default "sobol"
        Scrambled Sobol' points or independent normals.
    proposal : Proposal, optional
        Importance-sampling marginals; the estimates are then weighted by the encounters'
        weights (nominal over proposal density).
    maneuver : {"curvature", "sharp"}, default "curvature"
        The law's maneuver.
    nmac : NMACThresholds, default NMAC_THRESHOLDS
        The NMAC cylinder (500 ft by 100 ft).
    well_clear : WellClearThresholds, default DO365_PHASE1
        The well-clear thresholds.
    confidence : float, default 0.95
        The intervals' confidence level, strictly between 0 and 1.
    failures : {"event", "exclude"}, default "event"
        A failed flight is an event, or left out of the denominators (module notes).
    engine : {"auto", "batch", "single"}, default "auto"
        The replay engine (:func:`~ccm_opt.sim.replay.simulate_batch`).
    t_final : float, optional
        End time of every flight [s]; default the replay's (which can be long: a bound near
        ``2 t_cpa`` keeps an assessment fast).
    dt : float, default 0.01
        Sample step of the flights [s].
    transition : {"heading", "distance"}, default "heading"
        How region 3 ends.
    chunk_size : int, default ASSESSMENT_CHUNK (256)
        Encounters flown per call of the flights (and per file of a store). The lockstep
        batch engine flies a chunk's encounters together: the same chunks give the same
        rows, bit for bit; other chunks agree to the replay's accuracy.
    store : str or os.PathLike, optional
        A checkpoint folder (the store of :mod:`ccm_opt.studies.sweeps`: a manifest and one
        Parquet file per finished chunk, checksummed, locked while written). Each chunk's
        flights are written as it finishes; a run stopped (Ctrl-C, a lost machine) keeps its
        finished chunks.
    resume : bool, default False
        Carry on the assessment in ``store``: its finished chunks are read, not flown again
        (the store must hold this assessment: the same model, proposal, ``n``, seed, method,
        maneuver, thresholds, flight settings and chunks). The estimates' ``confidence`` and
        ``failures`` may differ: they are not in the store.
    workers : int, optional
        Fly the chunks on this many local worker processes (forked from a fresh forkserver,
        or spawned); default (or 1) in this process. As with any such pool, a script must
        call :func:`assess` under ``if __name__ == "__main__":``.
    scheduler : str or distributed.Client, optional
        Fly the chunks on a Dask cluster: its address (``"tcp://host:8786"``) or a client
        (:func:`~ccm_opt.studies.sweeps.executors.connect`); not with ``workers``. Its
        workers need ccm_opt installed. Every executor gives the same rows, bit for bit.

    Returns
    -------
    SafetyAssessment
        The per-encounter table and the estimates.

    Raises
    ------
    InvalidParameterError
        Before any sampling or flight: a model that is not an :class:`EncounterModel`, a bad
        ``n``, ``seed``, ``method``, proposal, maneuver, thresholds, confidence, failure
        policy, engine, transition, ``t_final``, ``dt``, ``chunk_size`` or ``resume``; a
        store that cannot be written, holds this assessment without ``resume=True`` or holds
        another one; ``workers`` not a whole number >= 1 or given with a ``scheduler``; a
        scheduler that cannot be reached; with workers or a scheduler, a marginal that is not
        a :mod:`scipy.stats` distribution a worker can rebuild by its name.
    StoreLockedError
        When another process is writing ``store``.
    SweepIncompleteError
        When whole chunks failed (a lost worker process); the others are in the store.
    KeyboardInterrupt
        On Ctrl-C: in this process it is held until the chunk being flown ends (a second
        press stops at once); the finished chunks are in the store, none cut short.

    Notes
    -----
    With ``I_i`` the event's indicator of encounter ``i`` (False for an encounter not flown,
    module notes) and ``w_i`` its weight (1 without a proposal), every probability is the
    mean ``P = (1/n) sum_i w_i I_i`` over the ``n`` encounters counted, unbiased for
    ``P(event and valid)`` under the model since ``E_q[w I] = E_p[I]``; its interval is
    Wilson's without a proposal and the normal one with
    (:func:`~ccm_opt.studies.safety.estimators.estimate_probability`). The risk ratio is
    ``P_1 / P_0`` of the paired flights, its interval the delta method's on
    ``log P_1 - log P_0`` (:func:`~ccm_opt.studies.safety.estimators.risk_ratio`). A Sobol'
    sample's intervals are those of independent draws: conservative for a smooth
    integrand, not a statement about the sequence's own error.

    Examples
    --------
    >>> from scipy import stats
    >>> from ccm_opt.studies.safety.assessment import assess
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> model = EncounterModel(own_vertical_rate=0.0, intruder_vertical_rate=0.0,
    ...                        turn_probability=0.0, vertical_change_probability=0.0,
    ...                        t_cpa=20.0, detection_distance=400.0)
    >>> result = assess(model, 4, seed=1, t_final=40.0, dt=0.1)
    >>> result.counts()[["encounters", "flown"]].tolist()
    [4, 4]
    >>> list(result.summary().columns[:3]), int(result.summary().loc["p_nmac", "n"])
    (['estimate', 'lower', 'upper'], 4)
    """
    check_instance("model", model, EncounterModel, "an EncounterModel")
    n = whole_number("n", n)
    seed = whole_number("seed", seed, minimum=0)
    check_choice("method", method, SAMPLING_METHODS)
    proposal = model._check_proposal(proposal)
    check_choice("maneuver", maneuver, MANEUVERS)
    _check_thresholds(nmac, well_clear)
    level = _confidence(confidence)
    check_choice("failures", failures, FAILURE_POLICIES)
    check_choice("engine", engine, ENGINES)
    check_choice("transition", transition, TRANSITIONS)
    t_final = real_number("t_final", t_final, positive=True, allow_none=True)
    dt = real_number("dt", dt, positive=True)
    chunk_size = whole_number("chunk_size", chunk_size)
    check_flag("resume", resume, numpy=False)
    workers = check_workers(workers, scheduler)
    if store is not None:
        check_store(store)
    elif resume:
        raise InvalidParameterError("resume", resume, "needs a store to resume")
    flight = {
        "maneuver": maneuver,
        "nmac": nmac,
        "well_clear": well_clear,
        "engine": engine,
        "t_final": t_final,
        "dt": dt,
        "transition": transition,
    }
    options = _identity(model, proposal, seed, method, flight)
    if (workers or 1) > 1 or scheduler is not None:
        _check_rebuilds(model, proposal)
    # the encounters' rows as a range: the same identity as their values listed, and light
    # to send with every chunk
    spec = SweepSpec({"encounter": range(n)}, _MODE, options, chunk_size)
    client, owned = connect(scheduler) if scheduler is not None else (None, False)
    try:
        start = time.perf_counter()
        sample = model.sample(n, seed=seed, method=method, proposal=proposal)
        flown = sample.valid
        with contextlib.ExitStack() as held:
            if store is not None:  # locked until every chunk is flown
                path, done = held.enter_context(open_store(store, spec, resume))
            else:
                path, done = None, {}
            frames, reused = dict(done), len(done)
            todo = [k for k in range(spec.n_chunks) if k not in frames]

            def on_done(k: int, frame: pd.DataFrame) -> None:
                if path is not None:
                    write_chunk(path, spec, k, frame)
                frames[k] = frame

            held.enter_context(_own_models(options, model, proposal))
            lost = execute(spec, todo, workers or 1, client, on_done) if todo else []
        if lost:
            raise incomplete_error(lost, spec.n_chunks, path)
    finally:
        if owned:
            client.close()
    n_chunks = spec.n_chunks
    flights = pd.concat([frames[k] for k in range(n_chunks)], ignore_index=True)
    params = sample.to_dataframe().rename(columns={"status": "sample_status"})
    params.insert(0, "encounter", np.arange(len(sample)))
    params["flown"] = flown
    params = params.reset_index(drop=True)
    table = pd.concat([params, _decoded(flights, flown)], axis=1)

    weights = sample.weights if proposal is not None else None
    failed = table["failed"].fillna(False).to_numpy(dtype=bool)

    def indicator(column: str) -> np.ndarray:
        return table[column].fillna(False).to_numpy(dtype=bool)

    common = {"confidence": level}
    mitigated = {"failed": failed, "failures": failures, **common}
    try:
        estimates = {
            "p_nmac": _estimate(indicator("nmac"), weights, **mitigated),
            "p_nmac_unmitigated": _estimate(indicator("unmitigated_nmac"), weights, **common),
            "p_loss_of_well_clear": _estimate(
                indicator("loss_of_well_clear"), weights, **mitigated
            ),
            "p_loss_of_well_clear_unmitigated": _estimate(
                indicator("unmitigated_loss_of_well_clear"), weights, **common
            ),
            "p_sphere_violated": _estimate(indicator("sphere_violated"), weights, **mitigated),
            "risk_ratio": _risk_ratio(
                indicator("nmac"), indicator("unmitigated_nmac"), weights, **mitigated
            ),
        }
    except InvalidParameterError as err:
        # only the sample can make this: every weight 0, or every flight failed and excluded
        raise InvalidParameterError(
            err.parameter, err.value, f"{err.reason}: no encounter left to estimate from"
        ) from None
    return SafetyAssessment(
        table=table,
        **estimates,
        sample=sample,
        model=model,
        maneuver=maneuver,
        confidence=level,
        failures=failures,
        weighted=weights is not None,
        nmac_thresholds=nmac,
        well_clear_thresholds=well_clear,
        seconds=time.perf_counter() - start,
        store=None if store is None else str(store),
        chunks_computed=n_chunks - reused,
        chunks_reused=reused,
    )
