"""The assessment at scale: its chunks on the sweeps' executors (local workers, Dask), each
drawn from the recorded options alone, the same rows serially, on workers, resumed and on a
cluster; the executor's arguments refused before any work; failures and Ctrl-C as in the
sweeps; the command's ``--workers`` and ``--scheduler``."""

import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tomli_w
from scipy import stats

import ccm_opt.studies.safety.assessment as assessment_module
from ccm_opt.cli import main
from ccm_opt.errors import InvalidParameterError, SweepIncompleteError
from ccm_opt.studies.safety.assessment import assess
from ccm_opt.studies.safety.encounter_model import EncounterModel, Proposal
from ccm_opt.studies.safety.measurement import assess_encounters
from ccm_opt.studies.sweeps.chunks import (
    SweepSpec,
    chunk_function,
    register_chunk_mode,
    run_chunk,
)

# level, straight intruders, a short encounter (the doctest's): a fraction of a second a flight
MODEL = EncounterModel(
    own_vertical_rate=0.0,
    intruder_vertical_rate=0.0,
    turn_probability=0.0,
    vertical_change_probability=0.0,
    t_cpa=20.0,
    detection_distance=400.0,
)
FLIGHT = {"t_final": 40.0, "dt": 0.1}
ROOT = Path(__file__).resolve().parents[3]
N, SEED = 7, 5  # an odd n: the last chunk short
CHUNKED = {"chunk_size": 3, **FLIGHT}


def _same(a, b):
    pd.testing.assert_frame_equal(a.table, b.table, check_exact=True)
    assert a.estimates() == b.estimates()


@pytest.fixture(scope="module")
def serial():
    """The serial assessment every executor is compared with, by sampling method."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # Sobol' balance: n is not a power of 2
        return {m: assess(MODEL, N, seed=SEED, method=m, **CHUNKED) for m in ("sobol", "random")}


# ------------------------------------------------------------------------------ one chunk
@pytest.mark.parametrize("method", ["sobol", "random"])
@pytest.mark.parametrize("chunk_size", [1, 3, 256])
def test_a_chunk_flies_its_share_of_the_whole_sample_exactly(method, chunk_size, monkeypatch):
    """A chunk rebuilt from the options alone flies the scenarios of the whole sample's rows,
    bit for bit (the default model: every dimension sampled, maneuvering intruders), in any
    order of the chunks, with a proposal's weights too."""
    model = EncounterModel()
    proposal = Proposal(hmd=stats.norm(0.0, 250.0))
    n = 10
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        whole = model.sample(n, seed=11, method=method, proposal=proposal)
    expected = model.scenarios(whole)
    flying = []

    def record(scenarios, **kwargs):
        flying.append(list(scenarios))
        raise _Recorded

    monkeypatch.setattr(assessment_module, "assess_encounters", record)
    flight = {
        "maneuver": "curvature",
        "nmac": assessment_module.NMAC_THRESHOLDS,
        "well_clear": assessment_module.DO365_PHASE1,
        "engine": "auto",
        "t_final": 40.0,
        "dt": 0.1,
        "transition": "heading",
    }
    options = assessment_module._identity(model, proposal, 11, method, flight)
    spec = SweepSpec({"encounter": range(n)}, "safety-assessment", options, chunk_size)
    for k in reversed(range(spec.n_chunks)):  # a worker may be handed any chunk first
        try:
            run_chunk(spec, k)
        except _Recorded:  # it had encounters to fly (a chunk without any flies none)
            pass
        part = expected[k * chunk_size : (k + 1) * chunk_size]
        assert (flying.pop() if flying else []) == [sc for sc in part if sc is not None]
    assert sum(sc is not None for sc in expected) > 0


class _Recorded(Exception):
    """Raised by the spy once it has the scenarios: nothing is flown."""


def test_the_spec_of_rows_as_a_range_is_that_of_their_values_listed():
    """A store written when the rows were listed as floats is resumed by the same digest."""
    options = {"seed": 1}
    listed = SweepSpec({"encounter": (0.0, 1.0, 2.0)}, "safety-assessment", options, 2)
    ranged = SweepSpec({"encounter": range(3)}, "safety-assessment", options, 2)
    assert ranged.identity() == listed.identity() and ranged.digest == listed.digest
    assert (ranged.n_cases, ranged.n_chunks) == (3, 2)


def test_the_assessment_mode_is_registered_with_the_executors():
    assert chunk_function("safety-assessment") is assessment_module._fly_chunk
    register_chunk_mode("safety-assessment", assessment_module._fly_chunk)  # again: allowed
    with pytest.raises(InvalidParameterError, match="registered already") as err:
        register_chunk_mode("safety-assessment", assess)
    assert err.value.parameter == "mode"
    with pytest.raises(InvalidParameterError) as err:
        register_chunk_mode("kkt", assess)
    assert err.value.parameter == "mode" and err.value.value == "kkt"
    with pytest.raises(InvalidParameterError) as err:
        register_chunk_mode("elsewhere", lambda spec, k, stop=None: None)
    assert err.value.parameter == "compute"
    with pytest.raises(InvalidParameterError, match="no chunk function") as err:
        chunk_function("elsewhere")
    assert err.value.value == "elsewhere"


# ------------------------------------------------------------------------------ executors
def test_local_workers_give_the_serial_rows(serial):
    # (a random sample on workers: the resumed store and the command below)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        on_workers = assess(MODEL, N, seed=SEED, method="sobol", workers=2, **CHUNKED)
    _same(on_workers, serial["sobol"])
    assert (on_workers.chunks_computed, on_workers.chunks_reused) == (3, 0)


def test_a_partial_store_resumed_on_workers_gives_the_serial_rows(serial, tmp_path):
    store = tmp_path / "store"
    kept = assess(MODEL, N, seed=SEED, method="random", store=store, **CHUNKED)
    _same(kept, serial["random"])
    (store / "chunk-000000.parquet").unlink()  # as if the run had stopped before it
    (store / "chunk-000002.parquet").unlink()
    resumed = assess(
        MODEL, N, seed=SEED, method="random", store=store, resume=True, workers=2, **CHUNKED
    )
    assert (resumed.chunks_computed, resumed.chunks_reused) == (2, 1)
    _same(resumed, serial["random"])


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as lc:
        yield lc


@pytest.mark.slow
def test_a_dask_cluster_gives_the_serial_rows(serial, cluster, tmp_path):
    import distributed

    by_address = assess(
        MODEL, N, seed=SEED, method="random", scheduler=cluster.scheduler_address, **CHUNKED
    )
    _same(by_address, serial["random"])
    with distributed.Client(cluster) as client, warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        stored = assess(MODEL, N, seed=SEED, scheduler=client, store=tmp_path / "s", **CHUNKED)
        assert client.status == "running"  # a client we were given stays open
    _same(stored, serial["sobol"])
    assert len(list((tmp_path / "s").glob("chunk-*.parquet"))) == 3


# ------------------------------------------------------------------------------ refusals
def _no_work(*args, **kwargs):
    raise AssertionError("a refused assessment started work")


@pytest.mark.parametrize(
    ("change", "parameter", "value"),
    [
        ({"workers": 0}, "workers", 0),
        ({"workers": 2.5}, "workers", 2.5),
        ({"workers": "2"}, "workers", "2"),
        ({"workers": 2, "scheduler": "tcp://127.0.0.1:8786"}, "workers", 2),
        ({"scheduler": 8786}, "scheduler", 8786),
        ({"scheduler": ""}, "scheduler", ""),
    ],
)
def test_bad_executor_arguments_are_refused_before_any_work(change, parameter, value, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(assessment_module, "assess_encounters", _no_work)
    monkeypatch.setattr(EncounterModel, "sample", _no_work)
    with pytest.raises(InvalidParameterError) as err:
        assess(MODEL, 4, seed=0, **change)
    assert err.value.parameter == parameter and err.value.value == value


def test_an_unreachable_scheduler_is_refused_naming_it(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(EncounterModel, "sample", _no_work)
    with pytest.raises(InvalidParameterError, match="cannot reach") as err:
        assess(MODEL, 4, seed=0, scheduler="tcp://127.0.0.1:9")
    assert err.value.parameter == "scheduler" and "127.0.0.1:9" in str(err.value)


class _Exponential(stats.rv_continuous):
    """A distribution of its own: not one of scipy.stats, so not rebuilt by its name."""

    def _pdf(self, x):
        return np.exp(-x)


def test_a_marginal_a_worker_cannot_rebuild_is_refused_with_workers(monkeypatch):
    own = _Exponential(a=0.0, name="norm")  # named as scipy's normal, and not it
    model = EncounterModel(t_cpa=own(loc=40.0, scale=5.0))
    monkeypatch.setattr(EncounterModel, "sample", _no_work)
    with pytest.raises(InvalidParameterError, match="t_cpa=norm") as err:
        assess(model, 4, seed=0, workers=2)
    assert err.value.parameter == "model"


# ------------------------------------------------------------------------------ failures
def _failing_on(monkeypatch, calls: int, error: BaseException) -> None:
    """Flights as usual, but the ``calls``-th call of the flights raises ``error``."""
    seen = []

    def fly(scenarios, **kwargs):
        seen.append(1)
        if len(seen) == calls:
            raise error
        return assess_encounters(scenarios, **kwargs)

    monkeypatch.setattr(assessment_module, "assess_encounters", fly)


@pytest.mark.parametrize(
    ("error", "raised"),
    [(MemoryError("worker lost"), SweepIncompleteError), (KeyboardInterrupt(), KeyboardInterrupt)],
)
def test_a_lost_or_interrupted_chunk_keeps_the_others_and_resumes(
    serial, tmp_path, monkeypatch, error, raised
):
    """As in the sweeps: a chunk that fails as a whole is reported after the others are
    stored; Ctrl-C stops at once, the chunks before it stored; resuming flies the rest."""
    store = tmp_path / "store"
    _failing_on(monkeypatch, 2, error)
    with pytest.raises(raised) as err:
        assess(MODEL, N, seed=SEED, method="random", store=store, **CHUNKED)
    kept = sorted(p.name for p in store.glob("chunk-*.parquet"))
    if raised is SweepIncompleteError:
        assert "1 of 3 chunks failed (chunk 1: MemoryError: worker lost)" in str(err.value)
        assert "resume=True" in str(err.value)
        assert kept == ["chunk-000000.parquet", "chunk-000002.parquet"]
    else:
        assert kept == ["chunk-000000.parquet"]
    monkeypatch.setattr(assessment_module, "assess_encounters", assess_encounters)
    resumed = assess(MODEL, N, seed=SEED, method="random", store=store, resume=True, **CHUNKED)
    assert resumed.chunks_reused == len(kept)
    _same(resumed, serial["random"])


# ------------------------------------------------------------------------------ command
MODEL_FILE = {
    "own_vertical_rate": 0.0,
    "intruder_vertical_rate": 0.0,
    "turn_probability": 0.0,
    "vertical_change_probability": 0.0,
    "t_cpa": 20.0,
    "detection_distance": 400.0,
}
FLAGS = ["--encounters", "4", "--seed", "5", "--t-final", "40", "--dt", "0.1"]


@pytest.fixture
def model_file(tmp_path):
    path = tmp_path / "model.toml"
    path.write_text(tomli_w.dumps(MODEL_FILE), encoding="utf-8")
    return path


def test_the_command_flies_on_workers_the_rows_flown_serially(serial, tmp_path, model_file):
    flags = ["--encounters", str(N), "--seed", str(SEED), "--chunk-size", "3"]
    flags += ["--t-final", "40", "--dt", "0.1", "--method", "random", "--workers", "2"]
    out = tmp_path / "workers.parquet"
    assert main(["assess", "--model", str(model_file), *flags, "--output", str(out)]) == 0
    expected = serial["random"].to_parquet(tmp_path / "serial.parquet")
    pd.testing.assert_frame_equal(
        pd.read_parquet(out), pd.read_parquet(expected), check_exact=True
    )


@pytest.mark.parametrize(
    ("flags", "said"),
    [
        (["--workers", "0"], "--workers=0"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "--workers=2"),
        (["--scheduler", "tcp://127.0.0.1:9"], "--scheduler='tcp://127.0.0.1:9'"),
    ],
)
def test_the_command_refuses_bad_executor_flags_naming_them(
    tmp_path, model_file, capsys, monkeypatch, flags, said
):
    pytest.importorskip("distributed")
    monkeypatch.setattr(EncounterModel, "sample", _no_work)
    out = tmp_path / "table.parquet"
    argv = ["assess", "--model", str(model_file), *FLAGS, *flags, "--output", str(out)]
    assert main(argv) == 2
    assert said in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_ctrl_c_stops_the_command_on_workers_and_it_resumes(tmp_path, model_file):
    """A real Ctrl-C: the workers stopped, exit 130, the finished chunks kept; resumed, the
    rows are those of a serial run."""
    store = tmp_path / "interrupted"
    n, n_chunks = 24, 12
    flags = ["--encounters", str(n), "--seed", "5", "--t-final", "40", "--dt", "0.1"]
    flags += ["--method", "random", "--chunk-size", "2", "--workers", "2"]
    out = tmp_path / "t.parquet"
    cmd = [sys.executable, "-m", "ccm_opt.cli", "assess", "--model", str(model_file), *flags]
    cmd += ["--store", str(store), "--output", str(out)]

    def usual_ctrl_c():  # a background child of a shell without job control ignores SIGINT
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    proc = subprocess.Popen(
        cmd, cwd=ROOT, stderr=subprocess.PIPE, text=True, preexec_fn=usual_ctrl_c
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(store.glob("chunk-*.parquet"))) >= 2:
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    done = len(list(store.glob("chunk-*.parquet")))
    assert proc.returncode == 130, err
    assert 2 <= done < n_chunks and "--resume" in err and not out.exists()
    again = {"method": "random", "chunk_size": 2, **FLIGHT}
    resumed = assess(MODEL, n, seed=5, store=store, resume=True, **again)
    assert (resumed.chunks_reused, resumed.chunks_computed) == (done, n_chunks - done)
    _same(resumed, assess(MODEL, n, seed=5, **again))
