"""Sweeps under hostile use: two writers at once, Ctrl-C, kill -9, damaged chunks, huge grids,
bad paths; and the status convention of sweep tables (a short code, its text in ``detail``)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import ccm_opt
import ccm_opt.studies.sweeps.chunks as chunks
import ccm_opt.studies.sweeps.executors as executors  # run_chunk is patched where execute finds it
from ccm_opt.cli import main
from ccm_opt.errors import InvalidParameterError, StoreLockedError
from ccm_opt.optimize.results import STATUSES
from ccm_opt.studies.sweeps import MAX_CASES, load_sweep, sweep
from ccm_opt.studies.sweeps.chunks import identity_digest
from ccm_opt.studies.sweeps.store import open_store

psutil = pytest.importorskip("psutil")

G0 = ccm_opt.G0
ROOT = Path(__file__).resolve().parents[2]

# a KKT grid of radii in three chunks, and a simulated one of ten chunks
KKT = dict(
    speed=[40.0, 75.0],
    detection_distance=300.0,
    obstacle_radius=50.0,
    a_max=5 * G0,
    r_sphere=np.arange(100.0, 221.0, 15.0),
)
EXP = dict(
    speed=[40.0, 60.0, 75.0, 90.0],
    detection_distance=300.0,
    obstacle_radius=50.0,
    a_max=5 * G0,
    r_sphere=np.arange(100.0, 250.0, 15.0),
)
EXP_CHUNK = 4


def _same(a, b):
    pd.testing.assert_frame_equal(a.data, b.data, check_exact=True)


def _python(script: str, *args: str, **popen) -> subprocess.Popen:
    """A child Python running ``script``, with the usual Ctrl-C whatever starts this test (a
    shell without job control starts background children with SIGINT ignored)."""

    def usual_ctrl_c():
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(script), *args],
        cwd=ROOT,
        preexec_fn=usual_ctrl_c,
        **popen,
    )


def _wait_for(predicate, proc, seconds=60.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and proc.poll() is None and not predicate():
        time.sleep(0.005)
    return predicate()


@pytest.fixture(scope="module")
def experiment():
    """The uninterrupted simulated sweep, without a store: the reference of every run here."""
    return sweep(**EXP, mode="experiment", chunk_size=EXP_CHUNK)


# ------------------------------------------------------------------------------ 1. one writer
def test_a_second_writer_is_refused_naming_the_holder_and_never_merged(tmp_path):
    store = tmp_path / "s"
    spec = chunks.SweepSpec(
        {
            "speed": (40.0,),
            "detection_distance": (300.0,),
            "obstacle_radius": (50.0,),
            "a_max": (5 * G0,),
        },
        "kkt",
        {"objective": "thesis", "time_weight": 0.0, "ipopt_options": {}},
        4096,
    )
    args = dict(detection_distance=300.0, obstacle_radius=50.0, a_max=5 * G0)
    with open_store(store, spec, resume=False):
        before = sorted(p.name for p in store.iterdir())
        for grid in (dict(speed=40.0), dict(speed=[40.0, 50.0])):  # the same sweep, another
            with pytest.raises(StoreLockedError) as err:
                sweep(**grid, **args, store=store, resume=True)
            assert err.value.pid == os.getpid() and str(store) in str(err.value)
        assert sorted(p.name for p in store.iterdir()) == before
        assert not load_sweep(store).complete  # a reader reads meanwhile, without waiting
    assert sweep(speed=40.0, **args, store=store, resume=True).chunks_computed == 1


RACER = """
    import sys, time
    from pathlib import Path
    import numpy as np
    from ccm_opt.errors import StoreLockedError
    from ccm_opt.studies.sweeps import sweep
    go, store = Path(sys.argv[1]), sys.argv[2]
    Path(sys.argv[3]).touch()  # imported: ready to race
    while not go.exists():
        time.sleep(0.001)
    try:
        res = sweep([40.0, 60.0, 75.0, 90.0], 300.0, 50.0, 5 * 9.80665,
                    np.arange(100.0, 250.0, 15.0), mode="experiment", chunk_size=4, store=store)
    except StoreLockedError as err:
        print("locked", err.pid)
        sys.exit(3)
    print("done", len(res), res.complete)
"""


def test_two_sweeps_started_at_once_into_one_store(tmp_path, experiment):
    go, store = tmp_path / "go", tmp_path / "store"
    ready = [tmp_path / f"ready-{k}" for k in range(2)]
    procs = [
        _python(
            RACER,
            str(go),
            str(store),
            str(flag),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for flag in ready
    ]
    deadline = time.monotonic() + 60.0
    while not all(flag.exists() for flag in ready) and time.monotonic() < deadline:
        time.sleep(0.01)  # both have imported ccm_opt (a second or more on a busy machine)
    go.touch()  # then both start together
    runs = [(p.pid, *p.communicate(timeout=120), p.returncode) for p in procs]
    outcomes = sorted((rc, out.split()[0] if out else err[-300:]) for _, out, err, rc in runs)
    assert outcomes == [(0, "done"), (3, "locked")], runs
    (winner,) = [pid for pid, _, _, rc in runs if rc == 0]
    (loser_out,) = [out for _, out, _, rc in runs if rc == 3]
    assert loser_out.split() == ["locked", str(winner)]
    _same(experiment, load_sweep(store))  # the winner's rows only, each once
    assert not list(store.glob(".*.tmp"))


def test_clean_up_removes_only_the_temporary_files_of_dead_writers(tmp_path):
    sweep(**KKT, store=tmp_path / "s", chunk_size=7)
    (tmp_path / "s" / "chunk-000001.parquet").unlink()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    try:
        kept = tmp_path / "s" / f".chunk-000001.parquet.{live.pid}-0123456789ab.tmp"
        gone = tmp_path / "s" / f".chunk-000001.parquet.{dead.pid}-0123456789ab.tmp"
        for file in (kept, gone):
            file.write_bytes(b"half")
        res = sweep(**KKT, store=tmp_path / "s", chunk_size=7, resume=True)
        assert (res.chunks_reused, res.chunks_computed) == (2, 1)
        assert kept.exists() and not gone.exists()
    finally:
        live.kill()
        live.wait()


WRITER = """
    import sys
    import numpy as np
    from ccm_opt.studies.sweeps import sweep
    sweep([40.0, 60.0, 75.0, 90.0], 300.0, 50.0, 5 * 9.80665, np.arange(100.0, 250.0, 15.0),
          mode="experiment", chunk_size=4, store=sys.argv[1], workers=int(sys.argv[2]),
          progress=False)
"""


def test_load_sweep_while_another_process_writes_never_mixes(tmp_path, experiment):
    store = tmp_path / "s"
    proc = _python(WRITER, str(store), "1")
    assert _wait_for(lambda: (store / "manifest.json").exists(), proc)
    seen = set()
    while proc.poll() is None:
        part = load_sweep(store)
        assert part.complete == (len(part) == len(experiment)) and not part.damaged
        seen.add(len(part))
        if len(part):
            rows = part.data.drop(columns="best").set_index("case")
            ref = experiment.data.drop(columns="best").set_index("case").loc[rows.index]
            pd.testing.assert_frame_equal(rows, ref, check_categorical=False)
    assert proc.returncode == 0 and min(seen) < len(experiment)  # read while partial
    _same(experiment, load_sweep(store))


# ------------------------------------------------------------------------------ 2. Ctrl-C
def test_ctrl_c_in_a_chunk_stores_nothing_of_it_even_if_the_chunk_returned(tmp_path, monkeypatch):
    # what a solver or integrator does with a Ctrl-C it catches: the chunk returns, its cases
    # cut short; the press must still stop the sweep, and that chunk must not be stored
    real = executors.run_chunk

    def swallowing(spec, k, *args):
        frame = real(spec, k, *args)
        if k == 1:
            signal.raise_signal(signal.SIGINT)  # delivered, and caught, inside the chunk
        return frame

    monkeypatch.setattr(executors, "run_chunk", swallowing)
    with pytest.raises(KeyboardInterrupt):
        sweep(**KKT, store=tmp_path / "s", chunk_size=7)
    assert sorted(p.name for p in (tmp_path / "s").glob("chunk-*")) == ["chunk-000000.parquet"]


def test_an_error_in_a_kkt_case_is_a_failed_row_and_an_interrupt_is_not(monkeypatch):
    real = chunks.optimize_radius_batch

    def flaky(speed, *args, **kwargs):
        if 75.0 in np.atleast_1d(speed):
            raise RuntimeError("lost at 75")
        return real(speed, *args, **kwargs)

    monkeypatch.setattr(chunks, "optimize_radius_batch", flaky)
    data = sweep([40.0, 75.0], 300.0, 50.0, 5 * G0).data
    assert data["status"].tolist() == ["Solve_Succeeded", "Failed"]
    assert data["detail"].tolist() == ["", "RuntimeError: lost at 75"]

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(chunks, "optimize_radius_batch", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sweep([40.0, 75.0], 300.0, 50.0, 5 * G0)


def test_ctrl_c_during_a_simulated_sweep_and_resume(tmp_path, experiment):
    store = tmp_path / "s"
    cli = """
        import sys
        from ccm_opt.cli import main
        sys.exit(main(sys.argv[1:]))
    """
    argv = [
        "sweep",
        "--mode",
        "experiment",
        "--speed",
        "40,60,75,90",
        "--detection-distance",
        "300",
        "--r-sphere",
        "100:235:15",
        "--store",
        str(store),
        "--chunk-size",
        str(EXP_CHUNK),
        "--no-progress",
    ]
    proc = _python(cli, *argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert _wait_for(lambda: any(store.glob("chunk-*.parquet")), proc)
    proc.send_signal(signal.SIGINT)  # mid-chunk: a case is being flown
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert err.splitlines() == [
        f"ccm-opt: sweep interrupted; finished chunks are in {store}: rerun with --resume"
    ]  # one line: no solver's or integrator's dump, no traceback
    part = load_sweep(store)
    assert 1 <= part.chunks_reused < 10 and not part.damaged
    rows = part.data.drop(columns="best").set_index("case")
    ref = experiment.data.drop(columns="best").set_index("case").loc[rows.index]
    pd.testing.assert_frame_equal(rows, ref, check_categorical=False)  # no cut-short case
    res = sweep(**EXP, mode="experiment", chunk_size=EXP_CHUNK, store=store, resume=True)
    assert res.chunks_reused == part.chunks_reused
    _same(experiment, res)


# ------------------------------------------------------------------------------ 7. kill -9
def test_no_worker_outlives_a_sweep_killed_by_sigkill_and_its_store_resumes(tmp_path, experiment):
    store = tmp_path / "s"
    proc = _python(WRITER, str(store), "2")
    assert _wait_for(lambda: any(store.glob("chunk-*.parquet")), proc)
    family = psutil.Process(proc.pid).children(recursive=True)  # forkserver, tracker, workers
    assert len(family) >= 3
    proc.kill()
    proc.wait()

    def alive():
        return [p.pid for p in family if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]

    deadline = time.monotonic() + 10  # a worker ends after its current solver call at most
    while alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    left = alive()
    for pid in left:  # do not leave them to the next test
        os.kill(pid, signal.SIGKILL)
    assert not left
    # and the lock died with it: the store resumes, to the uninterrupted table
    res = sweep(**EXP, mode="experiment", chunk_size=EXP_CHUNK, store=store, resume=True)
    _same(experiment, res)


# ------------------------------------------------------------------------------ 8. damage
def _damage(file: Path, whole: bool = False) -> None:
    """Flip one byte in the middle of the data pages, or every byte of them (``whole``); the
    footer stays intact, so the file opens and its metadata reads."""
    data = bytearray(file.read_bytes())
    end = len(data) - int.from_bytes(data[-8:-4], "little") - 8  # footer, its length, PAR1
    for i in range(4, end) if whole else [(4 + end) // 2]:
        data[i] ^= 0x5A
    file.write_bytes(bytes(data))


def test_a_chunk_damaged_inside_its_data_pages_is_reported_and_recomputed(tmp_path):
    full = sweep(**KKT, store=tmp_path / "s", chunk_size=7)
    victim = tmp_path / "s" / "chunk-000001.parquet"
    _damage(victim)
    pq.ParquetFile(victim)  # the footer is intact: only a check of the whole file sees it
    part = load_sweep(tmp_path / "s")
    assert not part.complete and part.damaged == {1: "its checksum does not match"}
    assert part.data["case"].tolist() == [*range(7), *range(14, 18)]
    assert "damaged chunks [1]" in repr(part)
    res = sweep(**KKT, store=tmp_path / "s", chunk_size=7, resume=True)
    assert (res.chunks_reused, res.chunks_computed) == (2, 1)
    _same(full, res)
    assert load_sweep(tmp_path / "s").complete


def _old_store(path: Path, res) -> dict:
    """A store as format ccm_opt.sweep/1 wrote it: statuses with their text, no checksums."""
    path.mkdir()
    identity = {
        "format": "ccm_opt.sweep/1",
        "ccm_opt_version": "0.9.0",
        "mode": "kkt",
        "axes": {k: [float(x) for x in v] for k, v in res.axes.items()},
        "options": res.options,
        "chunk_size": 7,
    }
    digest = identity_digest(identity)
    record = {**identity, "digest": digest, "n_cases": 18, "n_chunks": 3}
    (path / "manifest.json").write_text(json.dumps(record))
    old = res.data.drop(columns="best").copy()
    for status, detail in (("status", "detail"), ("status_opt", "detail_opt")):
        text = old[status].astype(str) + np.where(old[detail] != "", ": " + old[detail], "")
        old[status] = text.to_numpy()
        old = old.drop(columns=detail)
    for k in range(3):
        table = pa.Table.from_pandas(old.iloc[7 * k : 7 * k + 7], preserve_index=False)
        tag = json.dumps({"digest": digest, "chunk": k, "rows": len(table)}).encode()
        table = table.replace_schema_metadata({**table.schema.metadata, b"ccm_opt": tag})
        pq.write_table(table, path / f"chunk-{k:06d}.parquet")
    return record


def test_a_store_of_the_previous_format_is_read_and_not_resumed(tmp_path):
    res = sweep(**KKT, chunk_size=7)
    assert (res.data["detail"] != "").any()  # some statuses carry text in this grid
    _old_store(tmp_path / "old", res)
    back = load_sweep(tmp_path / "old")
    assert back.complete
    _same(res, back)  # the statuses split into the same code and detail
    with pytest.raises(InvalidParameterError, match="older store format") as err:
        sweep(**KKT, chunk_size=7, store=tmp_path / "old", resume=True)
    assert err.value.parameter == "store"
    _damage(tmp_path / "old" / "chunk-000002.parquet", whole=True)  # no checksum: a full read
    damaged = load_sweep(tmp_path / "old")
    assert list(damaged.damaged) == [2] and len(damaged) == 14


# ------------------------------------------------------------------------------ 6. sizes
def test_a_huge_python_grid_is_refused_before_any_allocation(monkeypatch):
    monkeypatch.setattr(executors, "run_chunk", lambda *a: pytest.fail("work started"))
    grid = dict(speed=np.arange(1.0, 5001.0), detection_distance=np.arange(1000.0, 3001.0))
    assert 5000 * 2001 > MAX_CASES
    with pytest.raises(InvalidParameterError) as err:
        sweep(**grid, obstacle_radius=50.0, a_max=5 * G0)
    assert err.value.parameter == "speed"
    assert "10,005,000 cases" in str(err.value) and f"{MAX_CASES:,}" in str(err.value)
    assert "max_cases=" in str(err.value)
    with pytest.raises(InvalidParameterError, match=r"18 cases.*limit of 17"):
        sweep(**KKT, max_cases=17)
    monkeypatch.undo()
    assert len(sweep(**KKT, max_cases=18)) == 18


def test_a_huge_command_line_range_is_refused_before_it_is_made(capsys):
    tracemalloc.start()
    try:
        code = main(["sweep", "--speed", "1:1e9:1", "--detection-distance", "300"])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    err = capsys.readouterr().err
    assert code == 2 and "speed='1:1e9:1'" in err and "1,000,000,000 cases" in err
    assert "--max-cases" in err and peak < 50e6  # a list of 1e9 floats would be 32 GB
    argv = ["sweep", "--speed", "40,75,90", "--detection-distance", "300", "--no-progress"]
    assert main([*argv, "--max-cases", "2"]) == 2
    assert "limit of 2" in capsys.readouterr().err
    assert main([*argv, "--max-cases", "3"]) == 0


# ------------------------------------------------------------------------------ 9, 11. paths
@pytest.mark.parametrize("store", [None, 5, "", b"bytes"])
def test_a_store_that_is_not_a_path_is_our_error(store):
    with pytest.raises(InvalidParameterError) as err:
        load_sweep(store)
    assert err.value.parameter == "store"
    if store is not None:
        with pytest.raises(InvalidParameterError) as err:
            sweep(**KKT, store=store)
        assert err.value.parameter == "store"


def test_store_paths_and_flags_are_checked_before_any_work(tmp_path, monkeypatch):
    monkeypatch.setattr(executors, "run_chunk", lambda *a: pytest.fail("work started"))
    (tmp_path / "file").write_text("")
    with pytest.raises(InvalidParameterError, match="is a file") as err:
        sweep(**KKT, store=tmp_path / "file" / "deeper" / "store")
    assert err.value.parameter == "store"
    with pytest.raises(InvalidParameterError, match="not a readable sweep store"):
        load_sweep(tmp_path / "absent")
    for flag in ("resume", "progress"):
        with pytest.raises(InvalidParameterError) as err:
            sweep(**KKT, store=tmp_path / "s", **{flag: "no"})
        assert err.value.parameter == flag
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize(
    ("output", "message"),
    [
        ("out.xlsx", "must end in .csv, .parquet or .json"),
        ("absent/out.csv", "does not exist"),
        ("file/out.csv", "does not exist"),
    ],
)
def test_cli_output_is_checked_before_any_work(tmp_path, monkeypatch, capsys, output, message):
    monkeypatch.setattr(executors, "run_chunk", lambda *a: pytest.fail("work started"))
    (tmp_path / "file").write_text("")
    argv = ["sweep", "--speed", "75", "--detection-distance", "300", "--no-progress"]
    assert main([*argv, "--output", str(tmp_path / output)]) == 2
    err = capsys.readouterr().err
    assert "--output=" in err and message in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_cli_output_in_a_read_only_folder_is_refused_before_any_work(tmp_path, capsys):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    argv = ["sweep", "--speed", "75", "--detection-distance", "300", "--no-progress"]
    assert main([*argv, "--output", str(folder / "out.csv")]) == 2
    assert "cannot be written" in capsys.readouterr().err


# ------------------------------------------------------------------------------ status
def test_sweep_statuses_are_short_codes_with_their_text_in_detail():
    data = sweep(**KKT).data
    for status, detail in (("status", "detail"), ("status_opt", "detail_opt")):
        assert isinstance(data[status].dtype, pd.CategoricalDtype)
        assert not data[status].astype(str).str.contains(":").any()
        assert data[detail].dtype.kind in "OT" or str(data[detail].dtype) in ("str", "string")
    assert set(data["status"]) == {"Evaluated", "Infeasible_Limits"}
    broken = data[data["status"] == "Infeasible_Limits"]
    assert (broken["limit"] != "").all() and broken["detail"].str.startswith("breaks the").all()
    assert (data.loc[data["status"] == "Evaluated", "detail"] == "").all()
    assert set(data["status_opt"]) <= set(STATUSES)


def test_a_specs_digest_is_hashed_once_however_many_chunks_are_written(tmp_path, monkeypatch):
    """Every chunk file carries the spec's digest; a spec of many rows (an assessment's
    range of encounters) is hashed once, not at each write, and the digest is the hash of
    its identity."""
    from ccm_opt.studies.sweeps.store import write_chunk

    calls = []
    hashed = chunks.identity_digest
    monkeypatch.setattr(chunks, "identity_digest", lambda ident: calls.append(1) or hashed(ident))
    spec = chunks.SweepSpec({"encounter": range(100_000)}, "no-such-mode", {"a": 1}, 256)
    frame = pd.DataFrame({"case": np.arange(3, dtype=np.int64), "x": [1.0, 2.0, 3.0]})
    with open_store(tmp_path / "store", spec, resume=False) as (path, _):
        for k in range(5):
            write_chunk(path, spec, k, frame)
    assert len(calls) == 1
    assert spec.digest == hashed(spec.identity())
    tags = [
        json.loads(pq.read_schema(path / chunks_file).metadata[b"ccm_opt"])
        for chunks_file in sorted(p.name for p in path.glob("chunk-*.parquet"))
    ]
    assert [t["chunk"] for t in tags] == list(range(5))
    assert {t["digest"] for t in tags} == {spec.digest}
