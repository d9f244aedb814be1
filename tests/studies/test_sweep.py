"""Sweeps: grids, modes, executor equivalence, the checkpoint store, resume and refusals."""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import ccm_opt
import ccm_opt.studies.sweeps.chunks as chunks
import ccm_opt.studies.sweeps.executors as executors  # run_chunk is patched where execute finds it
from ccm_opt.cli.sweep import add_sweep_command, run_sweep_command
from ccm_opt.errors import InvalidParameterError
from ccm_opt.studies.sweeps import SweepIncompleteError, load_sweep, sweep
from ccm_opt.studies.sweeps.run import sweep_fields

G0 = ccm_opt.G0
ROOT = Path(__file__).resolve().parents[2]

# a KKT grid of several chunks, and a small simulated one
KKT = dict(
    speed=np.linspace(20.0, 100.0, 9),
    detection_distance=np.linspace(150.0, 1000.0, 18),
    obstacle_radius=[10.0, 50.0],
    a_max=np.array([3.0, 5.0]) * G0,
)
EXP = dict(
    speed=[40.0, 75.0],
    detection_distance=300.0,
    obstacle_radius=50.0,
    a_max=5 * G0,
    r_sphere=np.arange(100.0, 221.0, 15.0),
)


def _same(a, b):
    pd.testing.assert_frame_equal(a.data, b.data, check_exact=True)


# ------------------------------------------------------------------------------ modes
def test_kkt_sweep_is_the_batch_solve_in_grid_order():
    res = sweep(**KKT, chunk_size=10_000)
    grids = np.meshgrid(*KKT.values(), indexing="ij")
    ref = ccm_opt.optimize_radius_batch(*(g.ravel() for g in grids), threads=1)
    assert res.data["case"].tolist() == list(range(len(ref)))
    expected = chunks.normalize(ref).assign(status=ref["status"])  # the batch's Categorical
    pd.testing.assert_frame_equal(res.data.drop(columns="case"), expected)
    assert res.dims == ("speed", "detection_distance", "obstacle_radius", "a_max")
    assert res.grid("r_sphere").shape == (9, 18, 2, 2)
    assert res.grid("r_sphere")[2, 3, 1, 1] == ref["r_sphere"][(2 * 18 + 3) * 4 + 3]


def test_chunking_does_not_change_feasibility_or_radii_beyond_solver_tolerance():
    one = sweep(**KKT, chunk_size=10_000).data
    many = sweep(**KKT, chunk_size=37).data
    assert (one["feasible"] == many["feasible"]).all()
    np.testing.assert_allclose(many["r_sphere"], one["r_sphere"], rtol=1e-7)


def test_grid_views():
    res = sweep([50.0, 75.0], [300.0, 400.0, 500.0], 50.0, 5 * G0)
    assert res.dims == ("speed", "detection_distance")
    table = res.unstack("r_sphere")
    assert table.shape == (2, 3) and list(table.columns) == [300.0, 400.0, 500.0]
    assert table.loc[75.0, 300.0] == res.grid("r_sphere")[1, 0]
    assert res.grid("status", squeeze=False).shape == (2, 3, 1, 1)
    try:
        import xarray  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="grid"):
            res.to_xarray()
    else:
        assert res.to_xarray()["r_sphere"].shape == (2, 3)


def test_kkt_with_a_radius_axis_evaluates_the_given_radii_beside_the_optimum():
    radii = np.arange(100.0, 231.0, 1.0)
    res = sweep([50.0, 75.0], 300.0, 50.0, 5 * G0, r_sphere=radii)
    data = res.data
    for speed, group in data.groupby("speed"):
        sol = ccm_opt.optimize_radius(speed, 300.0, 50.0, 5 * G0)
        assert (group["feasible"] == ((radii >= sol.r_min) & (radii <= sol.r_max))).all()
        assert np.allclose(group["r_sphere_opt"], sol.r_sphere)
        best = group[group["best"]]
        assert len(best) == 1 and abs(best["r_sphere"].iloc[0] - sol.r_sphere) <= 1.0
        exact = ccm_opt.models.geometry.pointwise_cost(speed, 300.0, group["r_sphere"].to_numpy())
        np.testing.assert_allclose(group["cost"], exact, rtol=1e-14)
    fast = data[data["speed"] == 75.0]
    assert set(fast.loc[fast["r_sphere"] < 114.7, "limit"]) == {"a_region2"}
    assert set(fast.loc[fast["r_sphere"] > 206.5, "limit"]) == {"a_region13"}


def test_experiment_sweep_agrees_with_the_closed_form_evaluation():
    sim = sweep(**EXP, mode="experiment").data
    closed = sweep(**EXP).data
    assert (sim["feasible"] == closed["feasible"]).all()
    assert (sim["best"] == closed["best"]).all()
    np.testing.assert_allclose(sim["cost"], closed["cost"], rtol=1e-7)


def test_a_failing_case_is_recorded_and_the_sweep_goes_on(monkeypatch):
    sim = importlib.import_module("ccm_opt.studies.experiment")  # where the cases are flown

    real = sim.simulate

    def flaky(scenario, *args, **kwargs):
        if scenario.r_sphere == 145.0 and scenario.speed == 75.0:
            raise RuntimeError("lost")
        return real(scenario, *args, **kwargs)

    monkeypatch.setattr(sim, "simulate", flaky)
    # integrator options fly the cases case by case (the single-case replay's failures are
    # errors, the batch engine's statuses)
    data = sweep(**EXP, mode="experiment", integrator_options={"reltol": 1e-10}).data
    failed = data[data["status"].str.startswith("Failed")]
    assert failed[["speed", "r_sphere"]].values.tolist() == [[75.0, 145.0]]
    assert (data["status"] == "Simulated").sum() >= 10


# ------------------------------------------------------------------------------ executors
@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as lc:
        yield lc


@pytest.mark.slow
def test_every_executor_gives_identical_results(cluster, tmp_path):
    import distributed

    kkt = sweep(**KKT, chunk_size=64)
    exp = sweep(**EXP, mode="experiment", chunk_size=4)
    _same(kkt, sweep(**KKT, chunk_size=64, workers=2))
    _same(exp, sweep(**EXP, mode="experiment", chunk_size=4, workers=2))
    _same(kkt, sweep(**KKT, chunk_size=64, scheduler=cluster.scheduler_address))
    with distributed.Client(cluster) as client:
        _same(exp, sweep(**EXP, mode="experiment", chunk_size=4, scheduler=client))
        assert client.status == "running"  # a client we were given stays open
    _same(kkt, sweep(**KKT, chunk_size=64, workers=2, store=tmp_path / "s"))


# ------------------------------------------------------------------------------ store
def test_store_records_the_grid_and_options_and_reads_back(tmp_path):
    res = sweep(**EXP, store=tmp_path / "s", chunk_size=7)
    manifest = json.loads((tmp_path / "s" / "manifest.json").read_text())
    assert manifest["mode"] == "kkt" and manifest["chunk_size"] == 7
    assert manifest["axes"]["r_sphere"] == EXP["r_sphere"].tolist()
    assert manifest["options"]["objective"] == "thesis"
    assert manifest["n_chunks"] == len(list((tmp_path / "s").glob("chunk-*.parquet"))) == 3
    _same(res, load_sweep(tmp_path / "s"))
    _same(res, sweep(**EXP, chunk_size=7))  # a store changes nothing in the answers


def test_interrupted_sweep_resumes_without_recomputing(tmp_path, monkeypatch):
    full = sweep(**EXP, mode="experiment", chunk_size=3)
    real, calls = executors.run_chunk, []

    def interrupt(spec, k, *args):
        if k == 3:
            raise KeyboardInterrupt
        calls.append(k)
        return real(spec, k, *args)

    monkeypatch.setattr(executors, "run_chunk", interrupt)
    with pytest.raises(KeyboardInterrupt):
        sweep(**EXP, mode="experiment", chunk_size=3, store=tmp_path / "s")
    partial = load_sweep(tmp_path / "s")
    assert not partial.complete and len(partial) == 9
    monkeypatch.setattr(executors, "run_chunk", real)
    res = sweep(**EXP, mode="experiment", chunk_size=3, store=tmp_path / "s", resume=True)
    assert (res.chunks_reused, res.chunks_computed) == (3, 3)
    _same(full, res)


@pytest.mark.slow
def test_sweep_killed_by_sigkill_resumes_row_for_row(tmp_path):
    store = tmp_path / "killed"
    grid = dict(
        speed=[30.0, 45.0, 60.0, 75.0],
        detection_distance=[300.0, 400.0],
        obstacle_radius=50.0,
        a_max=5 * G0,
        r_sphere=np.arange(100.0, 250.0, 2.0),
    )
    opts = dict(mode="experiment", chunk_size=8)
    script = textwrap.dedent(f"""
        import numpy as np
        from ccm_opt.studies.sweeps import sweep
        sweep({grid["speed"]}, {grid["detection_distance"]}, 50.0, {5 * G0!r},
              np.arange(100.0, 250.0, 2.0), mode="experiment", chunk_size=8,
              store={str(store)!r}, progress=False)
    """)
    n_chunks = -(-4 * 2 * 75 // 8)
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(store.glob("chunk-*.parquet"))) >= 5:
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list(store.glob("chunk-*.parquet")))
    assert proc.returncode == -signal.SIGKILL and 5 <= done < n_chunks
    res = sweep(**grid, **opts, store=store, resume=True)
    assert res.chunks_reused == done and res.chunks_computed == n_chunks - done
    assert res.data["case"].tolist() == list(range(600))  # no duplicate, no missing row
    assert not list(store.glob(".*.tmp"))
    _same(sweep(**grid, **opts), res)


def test_a_truncated_chunk_file_is_recomputed(tmp_path):
    full = sweep(**EXP, store=tmp_path / "s", chunk_size=7)
    victim = tmp_path / "s" / "chunk-000001.parquet"
    victim.write_bytes(victim.read_bytes()[:100])
    (tmp_path / "s" / ".chunk-000002.parquet.abc.tmp").write_bytes(b"half")
    res = sweep(**EXP, store=tmp_path / "s", chunk_size=7, resume=True)
    assert (res.chunks_reused, res.chunks_computed) == (2, 1)
    _same(full, res)
    assert not list((tmp_path / "s").glob(".*.tmp"))


@pytest.mark.parametrize(
    ("change", "differs"),
    [
        ({"speed": [40.0, 80.0]}, "axes.speed"),
        ({"objective": "energy"}, "options.objective"),
        ({"chunk_size": 5}, "chunk_size"),
        ({"mode": "experiment"}, "mode"),
    ],
)
def test_a_store_of_another_sweep_is_refused(tmp_path, change, differs):
    sweep(**EXP, store=tmp_path / "s", chunk_size=7)
    before = sorted(p.name for p in (tmp_path / "s").iterdir())
    args = {**EXP, "chunk_size": 7, **change}
    with pytest.raises(InvalidParameterError, match=differs.replace(".", r"\.")) as err:
        sweep(**args, store=tmp_path / "s", resume=True)
    assert err.value.parameter == "store" and "different sweep" in str(err.value)
    assert sorted(p.name for p in (tmp_path / "s").iterdir()) == before  # never mixed


def test_a_finished_store_is_not_overwritten_without_resume(tmp_path):
    sweep(**EXP, store=tmp_path / "s")
    with pytest.raises(InvalidParameterError, match="resume=True"):
        sweep(**EXP, store=tmp_path / "s")


def test_resume_on_an_empty_store_starts_it(tmp_path):
    res = sweep(**EXP, store=tmp_path / "new", resume=True)
    assert res.chunks_computed == 1 and res.chunks_reused == 0


def test_a_foreign_directory_is_not_taken_as_a_store(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(InvalidParameterError, match="not a sweep store"):
        sweep(**EXP, store=tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]  # nothing left in it


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "change",
    [
        {"ipopt_options": {"no_such_option": 1}},
        {"mode": "experiment", "integrator_options": {"no_such_option": 1}},
    ],
)
def test_unknown_solver_options_are_type_errors_before_any_work(change, monkeypatch):
    monkeypatch.setattr(executors, "run_chunk", lambda *a: pytest.fail("work started"))
    with pytest.raises(TypeError, match="no_such_option"):
        sweep(**{**EXP, **change})


@pytest.mark.parametrize(
    ("change", "parameter"),
    [
        ({"speed": []}, "speed"),
        ({"speed": [50.0, math.nan]}, "speed"),
        ({"detection_distance": [300.0, math.inf]}, "detection_distance"),
        ({"a_max": -1.0}, "a_max"),
        ({"r_sphere": [100.0, 100.0]}, "r_sphere"),
        ({"speed": [[50.0]]}, "speed"),
        ({"obstacle_radius": [50.0, 400.0]}, "detection_distance"),
        ({"mode": "guess"}, "mode"),
        ({"mode": "experiment", "r_sphere": None}, "r_sphere"),
        ({"objective": "energy_time"}, "time_weight"),
        ({"limit_tol": 1e-3}, "limit_tol"),
        ({"integrator_options": {"reltol": 1e-8}}, "integrator_options"),
        ({"mode": "experiment", "ipopt_options": {"tol": 1e-9}}, "ipopt_options"),
        ({"chunk_size": 0}, "chunk_size"),
        ({"workers": 0}, "workers"),
        ({"workers": 2, "scheduler": "tcp://127.0.0.1:8786"}, "workers"),
        ({"resume": True}, "resume"),
        ({"scheduler": 8786}, "scheduler"),
    ],
)
def test_bad_input_is_refused_before_any_work(change, parameter, monkeypatch):
    monkeypatch.setattr(executors, "run_chunk", lambda *a: pytest.fail("work started"))
    with pytest.raises(InvalidParameterError) as err:
        sweep(**{**EXP, **change})
    assert err.value.parameter == parameter


def test_an_unwritable_store_is_refused_before_any_work(tmp_path, monkeypatch):
    monkeypatch.setattr(executors, "run_chunk", lambda *a: pytest.fail("work started"))
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(InvalidParameterError, match="cannot be written") as err:
        sweep(**EXP, store=blocker / "store")
    assert err.value.parameter == "store"


def test_an_unreachable_scheduler_is_refused_quickly_naming_it(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(executors, "run_chunk", lambda *a: pytest.fail("work started"))
    start = time.monotonic()
    with pytest.raises(InvalidParameterError, match="cannot reach") as err:
        sweep(**EXP, scheduler="tcp://127.0.0.1:9")
    assert err.value.parameter == "scheduler" and "127.0.0.1:9" in str(err.value)
    assert time.monotonic() - start < 10


def test_a_lost_chunk_is_reported_after_the_others_are_stored(tmp_path, monkeypatch):
    real = executors.run_chunk

    def crash(spec, k, *args):
        if k == 1:
            raise MemoryError("worker lost")
        return real(spec, k, *args)

    monkeypatch.setattr(executors, "run_chunk", crash)
    with pytest.raises(SweepIncompleteError, match="resume=True"):
        sweep(**EXP, store=tmp_path / "s", chunk_size=7)
    assert len(list((tmp_path / "s").glob("chunk-*.parquet"))) == 2


# ------------------------------------------------------------------------------ progress, CLI
def test_progress_bar_only_when_asked_or_on_a_terminal(capsys):
    sweep(**EXP, progress=True)
    assert "case" in capsys.readouterr().err
    sweep(**EXP)  # standard error is not a terminal under pytest
    assert capsys.readouterr().err == ""


def _cli(argv):
    parser = argparse.ArgumentParser(prog="ccm-opt")
    add_sweep_command(parser.add_subparsers(dest="command"))
    return run_sweep_command(parser.parse_args(["sweep", *argv]))


def test_cli_sweep_writes_a_table_and_resumes(tmp_path, capsys):
    argv = [
        "--speed",
        "40:75:35",
        "--detection-distance",
        "300",
        "--r-sphere",
        "100:220:15",
        "--store",
        str(tmp_path / "s"),
        "--output",
        str(tmp_path / "out.csv"),
    ]
    assert _cli(argv) == 0
    table = pd.read_csv(tmp_path / "out.csv")
    assert len(table) == 18 and table["best"].sum() == 2
    assert _cli([*argv, "--resume"]) == 0
    assert "0 chunks computed, 1 reused" in capsys.readouterr().out
    with pytest.raises(InvalidParameterError, match="different sweep"):
        _cli([*argv, "--resume", "--objective", "energy"])


def test_cli_grid_syntax():
    from ccm_opt.cli.sweep import _grid_values

    assert _grid_values("20:100:20").values().tolist() == [20.0, 40.0, 60.0, 80.0, 100.0]
    assert _grid_values("0.1:0.3:0.1").values().tolist() == pytest.approx([0.1, 0.2, 0.3])
    assert _grid_values("5,7.5").values().tolist() == [5.0, 7.5]
    assert _grid_values("0:1e9:1").count == 1_000_000_001  # counted, not made
    with pytest.raises(argparse.ArgumentTypeError):
        _grid_values("10:1:1")


@pytest.mark.slow
def test_ctrl_c_stops_a_kkt_sweep_and_it_resumes(tmp_path):
    # CasADi swallows a SIGINT that lands inside Ipopt; the sweep must stop all the same
    store = tmp_path / "interrupted"
    args = [
        "--speed",
        "20:200:0.5",
        "--detection-distance",
        "100:1000:4",
        "--store",
        str(store),
        "--chunk-size",
        "1024",
        "--no-progress",
    ]
    cmd = [sys.executable, "-m", "ccm_opt.cli", "sweep", *args]

    # a shell without job control starts background children with SIGINT ignored; give the
    # child Python's usual Ctrl-C whatever this test runs under
    def usual_ctrl_c():
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    proc = subprocess.Popen(
        cmd, cwd=ROOT, stderr=subprocess.PIPE, text=True, preexec_fn=usual_ctrl_c
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(store.glob("chunk-*.parquet"))) >= 3:
            break
        time.sleep(0.005)
    # one press is enough: the sweep holds it until the case ends. Pressing again while the
    # process exits would kill it (the interpreter restores the default handler as it shuts
    # down), so press again only after a long wait, as a user would
    for _ in range(6):
        os.kill(proc.pid, signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=10)
            break
        except subprocess.TimeoutExpired:
            continue
    done = len(list(store.glob("chunk-*.parquet")))
    n_chunks = -(-361 * 226 // 1024)
    assert proc.returncode == 130, err
    assert 3 <= done < n_chunks and "--resume" in err
    grid = dict(
        speed=np.arange(20.0, 200.25, 0.5),
        detection_distance=np.arange(100.0, 1000.5, 4),
        obstacle_radius=50.0,
        a_max=5 * G0,
    )
    res = sweep(**grid, chunk_size=1024, store=store, resume=True)
    assert res.chunks_reused == done and res.chunks_computed == n_chunks - done
    _same(sweep(**grid, chunk_size=1024), res)


# ------------------------------------------------------------------------------ field mode
FIELDS = dict(
    densities=[4.0, 10.0], sensor_ranges=(None, 150.0), seeds=2, length=800.0, width=300.0
)


def test_field_sweep_rows_are_the_seeded_fields_flown():
    from ccm_opt.studies.fields import case_seed, field_sensor, fly_field, random_field

    res = sweep_fields(**FIELDS, base_seed=5, chunk_size=3)
    assert res.mode == "field" and res.dims == ("density", "sensor_range", "seed")
    assert res.axes["sensor_range"].tolist() == [0.0, 150.0]  # 0.0: the perfect sensor
    data = res.data
    assert data["case"].tolist() == list(range(8))
    assert data["seed"].tolist() == [0, 1] * 4 and str(data["status"].dtype) == "category"
    for row in data.itertuples():
        f = random_field(row.density, length=800.0, width=300.0, seed=case_seed(5, row.seed))
        assert row.name == f.name and row.n_obstacles in (f.obstacle_count, 0)
        sensor = field_sensor(row.sensor_range)
        try:
            expected = fly_field(f, sensor)
        except ccm_opt.CCMError as err:  # the law may raise: then the row says so
            assert row.status == "Failed" and type(err).__name__ in row.detail
            continue
        for key, value in expected.items():
            got = getattr(row, key)
            assert got == value or (
                isinstance(value, float) and math.isnan(value) and math.isnan(got)
            ), key
    # both sensors of one replicate fly the same field, and a replicate's field is the same
    # in every sweep that has it
    by_field = data.groupby(["density", "seed"])["name"].nunique()
    assert (by_field == 1).all()
    more = sweep_fields(10.0, 150.0, 3, base_seed=5, length=800.0, width=300.0).data
    kept = data[(data["density"] == 10.0) & (data["sensor_range"] == 150.0)]
    pd.testing.assert_frame_equal(
        more[more["seed"] < 2].drop(columns="case").reset_index(drop=True),
        kept.drop(columns="case").reset_index(drop=True),
        check_categorical=False,
    )


def test_field_sweep_is_the_same_serial_and_on_workers(tmp_path):
    serial = sweep_fields(**FIELDS, chunk_size=3)
    _same(serial, sweep_fields(**FIELDS, chunk_size=3, workers=2))
    _same(serial, sweep_fields(**FIELDS, chunk_size=3, workers=2, store=tmp_path / "s"))
    _same(serial, load_sweep(tmp_path / "s"))


def test_field_sweep_store_records_its_options_and_resumes(tmp_path, monkeypatch):
    full = sweep_fields(**FIELDS, chunk_size=3, a_max=math.inf, kind="mixed")
    real, calls = executors.run_chunk, []

    def interrupt(spec, k, *args):
        if k == 2:
            raise KeyboardInterrupt
        calls.append(k)
        return real(spec, k, *args)

    monkeypatch.setattr(executors, "run_chunk", interrupt)
    store = tmp_path / "s"
    with pytest.raises(KeyboardInterrupt):
        sweep_fields(**FIELDS, chunk_size=3, a_max=math.inf, kind="mixed", store=store)
    manifest = json.loads((store / "manifest.json").read_text())
    assert manifest["mode"] == "field" and manifest["n_chunks"] == 3
    assert manifest["axes"] == {
        "density": [4.0, 10.0],
        "sensor_range": [0.0, 150.0],
        "seed": [0.0, 1.0],
    }
    options = manifest["options"]
    assert (options["kind"], options["base_seed"]) == ("mixed", 0)
    assert options["field"]["length"] == 800.0 and options["field"]["a_max"] is None
    assert options["field"]["intruder_speed"] == [5.0, 15.0]
    assert options["sensor"] == {"field_of_view": 120.0, "rate": 10.0}
    partial = load_sweep(store)
    assert not partial.complete and len(partial) == 6
    monkeypatch.setattr(executors, "run_chunk", real)
    res = sweep_fields(
        **FIELDS, chunk_size=3, a_max=math.inf, kind="mixed", store=store, resume=True
    )
    assert (res.chunks_reused, res.chunks_computed) == (2, 1)
    _same(full, res)
    with pytest.raises(InvalidParameterError, match=r"options\.kind"):
        sweep_fields(**FIELDS, chunk_size=3, a_max=math.inf, store=store, resume=True)


def test_a_field_case_that_fails_is_recorded_and_the_sweep_goes_on(monkeypatch):
    real = chunks.fly_field

    def flaky(scenario, sensor=None, **kwargs):
        if scenario.name == "field-static-d10-s0-1" and sensor is not None:
            raise RuntimeError("lost")
        return real(scenario, sensor, **kwargs)

    whole = sweep_fields(**FIELDS).data
    monkeypatch.setattr(chunks, "fly_field", flaky)
    data = sweep_fields(**FIELDS).data
    lost = data["detail"] == "RuntimeError: lost"
    assert data.loc[lost, ["density", "sensor_range", "seed"]].values.tolist() == [
        [10.0, 150.0, 1]
    ]
    failed = data[lost].iloc[0]
    assert failed.status == "Failed" and not failed.succeeded and failed.n_obstacles == 0
    assert math.isnan(failed.energy)
    pd.testing.assert_frame_equal(data[~lost], whole[~lost], check_categorical=False)


@pytest.mark.parametrize(
    ("change", "parameter"),
    [
        ({"densities": [2.0, 2.0]}, "densities"),
        ({"densities": [-1.0]}, "densities"),
        ({"densities": [math.nan]}, "densities"),
        ({"densities": []}, "densities"),
        ({"sensor_ranges": (None, 0.0)}, "sensor_ranges"),  # both the perfect sensor
        ({"sensor_ranges": (-5.0,)}, "sensor_ranges"),
        ({"seeds": 0}, "seeds"),
        ({"kind": "flying"}, "kind"),
        ({"base_seed": -1}, "base_seed"),
        ({"length": 200.0}, "length"),
        ({"pop_up_fraction": 2.0}, "pop_up_fraction"),
        ({"chunk_size": 0}, "chunk_size"),
        ({"workers": 0}, "workers"),
        ({"resume": True}, "resume"),
    ],
)
def test_bad_field_sweep_input_is_refused_before_any_work(change, parameter, monkeypatch):
    monkeypatch.setattr(executors, "run_chunk", lambda *a: pytest.fail("work started"))
    with pytest.raises(InvalidParameterError) as err:
        sweep_fields(**{**FIELDS, **change})
    assert err.value.parameter == parameter


def test_an_unknown_field_option_is_a_type_error():
    with pytest.raises(TypeError, match="lenght"):
        sweep_fields([2.0], lenght=900.0)
    with pytest.raises(TypeError, match="seed"):
        sweep_fields([2.0], seed=3)  # the replicates are seeds=, their stream base_seed=
