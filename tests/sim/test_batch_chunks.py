"""The batch engine a chunk at a time: iterators of cases, memory bounded by the chunk, and the
ragged samples as an xarray Dataset."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pandas as pd
import pytest

from ccm_opt.errors import InvalidParameterError
from ccm_opt.sim.obstacles import Obstacle
from ccm_opt.sim.replay import batch as batch_module
from ccm_opt.sim.replay import simulate_batch
from ccm_opt.studies.experiment import case_scenario
from ccm_opt.studies.thesis import scenario as thesis_scenario


def _cases(n: int, seed: int = 11) -> list:
    rng = np.random.default_rng(seed)
    return [
        case_scenario(float(v), 300.0, float(r))
        for v, r in zip(rng.uniform(25.0, 120.0, n), rng.uniform(50.0, 250.0, n), strict=True)
    ]


@pytest.fixture
def small_chunks(monkeypatch):
    """Chunks of four cases, so that a few cases span several."""
    monkeypatch.setattr(batch_module, "CHUNK", 4)


def test_an_iterator_of_cases_gives_the_rows_of_the_same_sequence(small_chunks):
    cases = _cases(10)
    listed = simulate_batch(cases, dt=0.1, trajectories=True)
    streamed = simulate_batch(iter(cases), dt=0.1, trajectories=True)
    pd.testing.assert_frame_equal(listed.table, streamed.table)
    assert listed.table["case"].tolist() == list(range(10))
    for a, b in zip(listed.trajectories, streamed.trajectories, strict=True):
        np.testing.assert_array_equal(a.position, b.position)


def test_chunks_of_a_mixed_batch_keep_the_input_order(small_chunks):
    o = thesis_scenario(1).obstacle
    popping = thesis_scenario(1).replace(obstacle=Obstacle(o.center, o.radius, pop_up_time=1.0))
    cases = _cases(5)
    cases.insert(3, popping)  # a single-case replay inside the first chunk
    table = simulate_batch(cases, dt=0.1).table
    assert table["case"].tolist() == list(range(6))
    assert table["engine"].tolist() == ["batch"] * 3 + ["single"] + ["batch"] * 2
    alone = simulate_batch(cases[4:5], dt=0.1).table
    assert table["min_distance"][4] == pytest.approx(alone["min_distance"][0], abs=1e-9)


def test_an_iterator_beyond_the_limit_is_refused_at_the_chunk_that_exceeds_it(small_chunks):
    with pytest.raises(InvalidParameterError, match="max_cases=6"):
        simulate_batch(iter(_cases(9)), dt=0.1, max_cases=6)
    with pytest.raises(InvalidParameterError, match="dt"):
        simulate_batch(iter(_cases(2)), dt=[0.1, 0.1])
    with pytest.raises(InvalidParameterError, match=r"scenarios\[5\]"):
        simulate_batch(iter([*_cases(5), "not a scenario"]), dt=0.1)
    with pytest.raises(InvalidParameterError, match="iterable of Scenario"):
        simulate_batch(42)


def test_engine_batch_checks_every_chunk_before_flying_any(small_chunks, monkeypatch):
    o = thesis_scenario(1).obstacle
    popping = thesis_scenario(1).replace(obstacle=Obstacle(o.center, o.radius, pop_up_time=1.0))
    flown = []
    real = batch_module._fly_lockstep
    monkeypatch.setattr(
        batch_module, "_fly_lockstep", lambda *a, **k: flown.append(1) or real(*a, **k)
    )
    with pytest.raises(InvalidParameterError, match=r"scenarios\[9\].*pop-up"):
        simulate_batch([*_cases(9), popping], dt=0.1, engine="batch")
    assert flown == []


def test_memory_is_bounded_by_the_chunk_not_by_the_number_of_cases(small_chunks):
    """The traced peak of 48 streamed cases is that of 12 and a little (the table's rows):
    the cases of one chunk are prepared and flown at a time."""

    def peak(n: int) -> int:
        cases = (case_scenario(30.0 + 0.5 * k, 300.0, 80.0) for k in range(n))
        tracemalloc.start()
        try:
            simulate_batch(cases, dt=0.1)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    peak(4)  # the compiled steps loaded
    small, large = peak(12), peak(48)
    assert large < 1.15 * small


def test_the_samples_as_an_xarray_dataset_are_the_contiguous_ragged_array():
    xarray = pytest.importorskip("xarray")
    result = simulate_batch([thesis_scenario(1), thesis_scenario(3)], trajectories=True)
    ds = result.to_xarray()
    assert isinstance(ds, xarray.Dataset)
    sizes = ds["row_size"].values
    assert sizes.tolist() == [t.t.size for t in result.trajectories]
    assert ds["row_size"].attrs["sample_dimension"] == "sample"
    ends = np.concatenate([[0], np.cumsum(sizes)])
    for k, traj in enumerate(result.trajectories):
        part = slice(ends[k], ends[k + 1])
        np.testing.assert_array_equal(ds["t"].values[part], traj.t)
        np.testing.assert_array_equal(ds["east"].values[part], traj.position[:, 1])
        np.testing.assert_array_equal(ds["v_down"].values[part], traj.velocity[:, 2])
        assert set(ds["sample_case"].values[part]) == {k}
    np.testing.assert_array_equal(ds["min_distance"].values, result.table["min_distance"])
    assert ds["status"].values.tolist() == ["ok", "ok"]
    assert ds["north"].attrs["units"] == "m" and ds["v_east"].attrs["units"] == "m/s"
    empty = simulate_batch([], trajectories=True).to_xarray()
    assert dict(empty.sizes) == {"case": 0, "sample": 0}
    with pytest.raises(InvalidParameterError, match="trajectories"):
        simulate_batch([thesis_scenario(1)]).to_xarray()
