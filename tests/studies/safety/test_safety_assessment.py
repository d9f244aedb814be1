"""The end-to-end assessment: its table against the sample and the flights, its estimates
against the closed forms of a proportion and an importance-sampling mean, and its refusals."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import ccm_opt.studies.safety.assessment as assessment_module
from ccm_opt.errors import InvalidParameterError
from ccm_opt.studies.safety.assessment import ASSESSMENT_ESTIMATES, SafetyAssessment, assess
from ccm_opt.studies.safety.encounter_model import EncounterModel, Proposal
from ccm_opt.studies.safety.estimators import risk_ratio
from ccm_opt.studies.safety.measurement import assess_encounters

# level, straight intruders, a short encounter: some 0.5 s a flight with t_final = 60 s
MODEL = EncounterModel(
    own_vertical_rate=0.0,
    intruder_vertical_rate=0.0,
    turn_probability=0.0,
    vertical_change_probability=0.0,
    t_cpa=30.0,
    detection_distance=800.0,
    r_sphere=200.0,
    hmd=stats.uniform(-200.0, 400.0),
    vmd=stats.uniform(-60.0, 120.0),
)
FLIGHT = {"t_final": 60.0, "dt": 0.1}
N, SEED = 16, 3


@pytest.fixture(scope="module")
def spied():
    """One assessment, with the scenarios handed to the flights and their table recorded."""
    seen = {}

    def spy(scenarios, **kwargs):
        seen["scenarios"] = list(scenarios)
        seen["kwargs"] = kwargs
        seen["result"] = assess_encounters(seen["scenarios"], **kwargs)
        return seen["result"]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(assessment_module, "assess_encounters", spy)
        result = assess(MODEL, N, seed=SEED, **FLIGHT)
    return result, seen


@pytest.fixture
def replayed(spied, monkeypatch):
    """Later assessments of the same encounters reuse the recorded flights (no new flight)."""
    _, seen = spied

    def replay(scenarios, **kwargs):
        assert [s.name for s in scenarios] == [s.name for s in seen["scenarios"]]
        return seen["result"]

    monkeypatch.setattr(assessment_module, "assess_encounters", replay)
    return seen


def _events(table: pd.DataFrame, column: str) -> np.ndarray:
    """A nullable boolean column as events, a row not flown being none."""
    return table[column].fillna(False).to_numpy(dtype=bool)


def _wilson(k: int, n: int, z: float) -> tuple[float, float]:
    """Wilson's score interval written from its definition: the roots in pi of
    (k/n - pi)^2 = z^2 pi (1 - pi) / n."""
    p = k / n
    a = 1 + z * z / n
    b = -(2 * p + z * z / n)
    c = p * p
    disc = math.sqrt(b * b - 4 * a * c)
    return (-b - disc) / (2 * a), (-b + disc) / (2 * a)


def test_one_row_per_sampled_encounter_with_its_parameters(spied):
    result, _ = spied
    sample = MODEL.sample(N, seed=SEED, method="sobol")
    t = result.table
    assert len(t) == N and t["encounter"].tolist() == list(range(N))
    for name in sample.parameters.columns.drop("status"):
        np.testing.assert_array_equal(t[name].to_numpy(), sample.parameters[name].to_numpy())
    assert t["sample_status"].tolist() == sample.status.tolist()
    np.testing.assert_array_equal(t["weight"].to_numpy(), np.ones(N))
    assert t["flown"].tolist() == (sample.status == "ok").tolist()


def test_the_model_makes_some_encounters_it_cannot_fly(spied):
    # the premise of the denominator tests: rows not flown, and NMACs both ways
    counts = spied[0].counts()
    assert 0 < counts["flown"] < N
    assert counts["starts_within_detection"] == N - counts["flown"]
    assert counts["nmac"] > 0 and counts["unmitigated_nmac"] > 0


def test_the_flown_rows_are_the_flights_of_the_valid_scenarios(spied):
    result, seen = spied
    t = result.table
    flown = t[t["flown"]]
    expected = [s for s in MODEL.scenarios(MODEL.sample(N, seed=SEED, method="sobol")) if s]
    assert [s.name for s in seen["scenarios"]] == [s.name for s in expected]
    assert [s.name for s in seen["scenarios"]] == [f"encounter {k}" for k in flown["encounter"]]
    assert seen["kwargs"]["t_final"] == 60.0 and seen["kwargs"]["dt"] == 0.1
    flights = seen["result"].table
    for column in ("nmac", "unmitigated_nmac", "loss_of_well_clear", "failed"):
        assert flown[column].astype(bool).tolist() == flights[column].tolist()
    assert flown["flight_status"].tolist() == flights["status"].tolist()
    np.testing.assert_array_equal(flown["min_distance"], flights["min_distance"])


def test_rows_not_flown_have_no_flight(spied):
    t = spied[0].table
    rest = t[~t["flown"]]
    assert rest["nmac"].isna().all() and rest["flight_status"].isna().all()
    assert rest["min_distance"].isna().all() and rest["unmitigated_nmac"].isna().all()
    assert str(t["nmac"].dtype) == "boolean"


def test_unweighted_estimates_count_every_sampled_encounter(spied):
    result, _ = spied
    t = result.table
    z = stats.norm.ppf(0.975)
    for name, column in [
        ("p_nmac", "nmac"),
        ("p_nmac_unmitigated", "unmitigated_nmac"),
        ("p_loss_of_well_clear", "loss_of_well_clear"),
        ("p_sphere_violated", "sphere_violated"),
    ]:
        est = getattr(result, name)
        k = int(_events(t, column).sum())
        assert (est.encounters, est.events, est.method) == (N, k, "wilson")
        assert est.value == pytest.approx(k / N, rel=1e-12)
        lower, upper = _wilson(k, N, z)
        assert est.lower == pytest.approx(lower, rel=1e-9, abs=1e-12)
        assert est.upper == pytest.approx(upper, rel=1e-9)


def test_the_risk_ratio_is_that_of_the_flown_pairs_alone(spied):
    result, _ = spied
    t = result.table
    flown = t[t["flown"]]
    nmac, bare = flown["nmac"].astype(bool), flown["unmitigated_nmac"].astype(bool)
    alone = risk_ratio(nmac.to_numpy(), bare.to_numpy())
    rr = result.risk_ratio
    assert rr.encounters == N
    assert rr.ratio == pytest.approx(nmac.sum() / bare.sum(), rel=1e-12)
    assert rr.ratio == pytest.approx(alone.ratio, rel=1e-12)
    if rr.status == "ok":  # the rows not flown add nothing to the delta method's variance
        assert rr.lower == pytest.approx(alone.lower, rel=1e-9)
        assert rr.upper == pytest.approx(alone.upper, rel=1e-9)


def test_summary_and_counts_say_the_estimates(spied):
    result, _ = spied
    s = result.summary()
    assert s.index.tolist() == list(ASSESSMENT_ESTIMATES)
    assert s.loc["p_nmac", "estimate"] == result.p_nmac.value
    assert s.loc["p_nmac", "upper"] == result.p_nmac.upper
    assert s.loc["risk_ratio", "lower"] == result.risk_ratio.lower or (
        math.isnan(s.loc["risk_ratio", "lower"]) and math.isnan(result.risk_ratio.lower)
    )
    assert (s["n"] == N).all() and pd.isna(s.loc["risk_ratio", "events"])
    c = result.counts()
    t = result.table
    assert c["encounters"] == N and c["nmac"] == int(_events(t, "nmac").sum())
    html = result._repr_html_()
    assert "SafetyAssessment" in html and "p_nmac" in html
    assert repr(result).startswith(f"<SafetyAssessment: {N} encounters (sobol, seed {SEED})")


def test_the_table_goes_to_parquet_and_back(spied, tmp_path):
    result, _ = spied
    path = result.to_parquet(tmp_path / "table.parquet")
    back = pd.read_parquet(path)
    assert back.columns.tolist() == result.table.columns.tolist()
    assert back["nmac"].tolist() == result.table["nmac"].tolist()
    np.testing.assert_array_equal(back["hmd"], result.table["hmd"])
    assert back["flight_status"].isna().sum() == N - result.counts()["flown"]
    with pytest.raises(InvalidParameterError, match="path"):
        result.to_parquet(tmp_path / "table.csv")


def test_a_failed_flight_is_an_event_or_left_out(spied, replayed):
    flights = replayed["result"].table
    first = int(np.flatnonzero(~flights["nmac"].to_numpy())[0])  # a flight without an NMAC
    flights.loc[first, "failed"] = True
    try:
        event = assess(MODEL, N, seed=SEED, **FLIGHT)
        out = assess(MODEL, N, seed=SEED, failures="exclude", **FLIGHT)
    finally:
        flights.loc[first, "failed"] = False
    k = int(flights["nmac"].sum())
    assert (event.p_nmac.events, event.p_nmac.encounters, event.p_nmac.failed) == (k + 1, N, 1)
    assert (out.p_nmac.events, out.p_nmac.encounters, out.p_nmac.failed) == (k, N - 1, 1)
    # the straight flight does not fail: its estimate keeps every encounter
    assert out.p_nmac_unmitigated.encounters == N
    assert event.counts()["failed"] == 1


def test_weighted_estimates_are_the_importance_sampling_means():
    proposal = Proposal(hmd=stats.norm(0.0, 150.0))
    result = assess(MODEL, 8, seed=5, proposal=proposal, **FLIGHT)
    sample = MODEL.sample(8, seed=5, method="sobol", proposal=proposal)
    w = sample.weights
    assert result.weighted and not np.all(w == 1.0)
    np.testing.assert_array_equal(result.table["weight"], w)
    t = result.table
    for name, column in [("p_nmac", "nmac"), ("p_nmac_unmitigated", "unmitigated_nmac")]:
        est = getattr(result, name)
        terms = w * _events(t, column)
        assert est.method == "normal" and est.encounters == 8
        assert est.value == pytest.approx(terms.mean(), rel=1e-12)
        se = terms.std(ddof=1) / math.sqrt(8)
        assert est.standard_error == pytest.approx(se, rel=1e-9, abs=1e-15)
        assert est.effective_sample_size == pytest.approx(w.sum() ** 2 / (w**2).sum(), rel=1e-12)


def _no_flight(*args, **kwargs):
    raise AssertionError("an invalid argument reached the flights")


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"n": 0}, "n"),
        ({"seed": -1}, "seed"),
        ({"method": "halton"}, "method"),
        ({"maneuver": "loop"}, "maneuver"),
        ({"confidence": 1.0}, "confidence"),
        ({"failures": "ignore"}, "failures"),
        ({"engine": "gpu"}, "engine"),
        ({"transition": "late"}, "transition"),
        ({"t_final": -1.0}, "t_final"),
        ({"dt": 0.0}, "dt"),
        ({"nmac": 152.4}, "nmac"),
        ({"well_clear": None}, "well_clear"),
        ({"proposal": Proposal(t_cpa=stats.uniform(10, 40))}, "proposal.t_cpa"),
        ({"model": "default"}, "model"),
    ],
)
def test_bad_arguments_are_refused_before_any_flight(monkeypatch, kwargs, parameter):
    monkeypatch.setattr(assessment_module, "assess_encounters", _no_flight)
    args = {"model": MODEL, "n": 4, "seed": 0} | kwargs
    model, n = args.pop("model"), args.pop("n")
    with pytest.raises(InvalidParameterError) as err:
        assess(model, n, **args)
    assert err.value.parameter == parameter


def test_a_sample_with_nothing_to_fly_is_all_rows_not_flown(monkeypatch):
    monkeypatch.setattr(assessment_module, "assess_encounters", _no_flight)
    close = EncounterModel(
        own_vertical_rate=0.0,
        intruder_vertical_rate=0.0,
        turn_probability=0.0,
        vertical_change_probability=0.0,
        t_cpa=1.0,  # the intruder a second from its CPA: within any detection distance
    )
    result = assess(close, 4, seed=0, method="random")
    assert isinstance(result, SafetyAssessment)
    assert result.counts()["flown"] == 0 and result.counts()["starts_within_detection"] == 4
    assert result.p_nmac.value == 0.0 and result.p_nmac.encounters == 4
    assert result.risk_ratio.status == "no_unmitigated_events"


_FLOWN: dict = {}  # the flights of the store tests, by their encounters and settings


def _counting(monkeypatch) -> list[int]:
    """Fly each set of encounters once (later calls reuse the flights: the store is under
    test, not the replay), and count the encounters handed to the flights by each call."""
    calls = []

    def count(scenarios, **kwargs):
        scenarios = list(scenarios)
        calls.append(len(scenarios))
        key = (tuple(repr(s) for s in scenarios), repr(sorted(kwargs.items())))
        if key not in _FLOWN:
            _FLOWN[key] = assess_encounters(scenarios, **kwargs)
        return _FLOWN[key]

    monkeypatch.setattr(assessment_module, "assess_encounters", count)
    return calls


def test_a_store_keeps_the_chunks_and_a_resumed_run_flies_only_the_missing(tmp_path, monkeypatch):
    flown = _counting(monkeypatch)
    chunked = {"chunk_size": 4, **FLIGHT}
    plain = assess(MODEL, 8, seed=SEED, **chunked)
    store = tmp_path / "store"
    kept = assess(MODEL, 8, seed=SEED, store=store, **chunked)
    assert (kept.chunks_computed, kept.chunks_reused, kept.store) == (2, 0, str(store))
    pd.testing.assert_frame_equal(kept.table, plain.table, check_exact=True)
    assert sorted(p.name for p in store.glob("chunk-*.parquet")) == [
        "chunk-000000.parquet",
        "chunk-000001.parquet",
    ]
    (store / "chunk-000001.parquet").unlink()  # as if the run had stopped there
    flown.clear()
    resumed = assess(MODEL, 8, seed=SEED, store=store, resume=True, **chunked)
    assert (resumed.chunks_computed, resumed.chunks_reused) == (1, 1)
    assert flown == [int(plain.table["flown"].iloc[4:].sum())]  # the second chunk's alone
    pd.testing.assert_frame_equal(resumed.table, plain.table, check_exact=True)
    assert resumed.p_nmac == plain.p_nmac and resumed.risk_ratio == plain.risk_ratio


def test_a_store_refuses_another_assessment_or_a_second_start(tmp_path, monkeypatch):
    _counting(monkeypatch)
    store = tmp_path / "store"
    assess(MODEL, 4, seed=SEED, store=store, chunk_size=4, **FLIGHT)
    monkeypatch.setattr(assessment_module, "assess_encounters", _no_flight)
    with pytest.raises(InvalidParameterError, match="resume"):
        assess(MODEL, 4, seed=SEED, store=store, chunk_size=4, **FLIGHT)
    with pytest.raises(InvalidParameterError, match=r"options\.seed"):
        assess(MODEL, 4, seed=SEED + 1, store=store, chunk_size=4, resume=True, **FLIGHT)
    # the estimates' settings are not the flights': a stored run gives other intervals
    again = assess(
        MODEL, 4, seed=SEED, store=store, chunk_size=4, resume=True, confidence=0.9, **FLIGHT
    )
    assert again.chunks_reused == 1 and again.p_nmac.confidence == 0.9
    with pytest.raises(InvalidParameterError) as err:
        assess(MODEL, 4, seed=SEED, resume=True, **FLIGHT)
    assert err.value.parameter == "resume"
