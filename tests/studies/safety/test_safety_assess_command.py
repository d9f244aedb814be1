"""``ccm-opt assess``: a model file assessed from the command line, its Parquet table and its
printed estimates the library's, bad flags refused before any flight."""

import math

import pandas as pd
import pytest
import tomli_w

import ccm_opt.studies.safety.assessment as assessment_module
from ccm_opt.cli import main
from ccm_opt.studies.safety.assessment import ASSESSMENT_ESTIMATES, assess
from ccm_opt.studies.safety.model_file import read_model

MODEL = {
    "own_vertical_rate": 0.0,
    "intruder_vertical_rate": 0.0,
    "turn_probability": 0.0,
    "vertical_change_probability": 0.0,
    "t_cpa": 30.0,
    "detection_distance": 800.0,
    "r_sphere": 200.0,
    "hmd": {"distribution": "uniform", "low": -200.0, "high": 200.0},
    "vmd": {"distribution": "uniform", "low": -60.0, "high": 60.0},
}
FLAGS = ["--encounters", "8", "--seed", "3", "--t-final", "60", "--dt", "0.1"]


@pytest.fixture
def model_file(tmp_path):
    path = tmp_path / "model.toml"
    path.write_text(tomli_w.dumps(MODEL), encoding="utf-8")
    return path


def _printed_summary(text: str) -> dict[str, list[str]]:
    """The rows of the printed estimate table: name -> its cells."""
    rows = {}
    for line in text.splitlines():
        cells = line.split()
        if cells and cells[0] in ASSESSMENT_ESTIMATES and len(cells) == 9:
            rows[cells[0]] = cells[1:]
    return rows


def test_the_command_writes_the_table_and_prints_the_estimates(tmp_path, model_file, capsys):
    out = tmp_path / "table.parquet"
    code = main(["assess", "--model", str(model_file), *FLAGS, "--output", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    result = assess(read_model(model_file), 8, seed=3, t_final=60.0, dt=0.1)

    table = pd.read_parquet(out)
    assert len(table) == 8 and table.columns.tolist() == result.table.columns.tolist()
    assert table["sample_status"].tolist() == result.table["sample_status"].tolist()
    assert table["nmac"].tolist() == result.table["nmac"].tolist()
    pd.testing.assert_series_equal(table["hmd"], result.table["hmd"])

    rows = _printed_summary(printed)
    assert list(rows) == list(ASSESSMENT_ESTIMATES)
    summary = result.summary()
    for name, cells in rows.items():
        for column, cell in zip(("estimate", "lower", "upper"), cells[:3], strict=True):
            expected = summary.loc[name, column]
            if math.isnan(expected):
                assert cell.lower() == "nan"
            else:
                assert float(cell) == pytest.approx(expected, rel=1e-5, abs=1e-12)
        assert int(cells[4]) == summary.loc[name, "n"] == 8
    c = result.counts()
    assert f"encounters 8, flown {c['flown']}," in printed
    assert f"starts_within_detection {c['starts_within_detection']}," in printed
    assert f"nmac {c['nmac']}, unmitigated_nmac {c['unmitigated_nmac']}," in printed
    assert f"table written to {out} (8 rows)" in printed


def _no_flight(*args, **kwargs):
    raise AssertionError("a refused command reached the flights")


@pytest.mark.parametrize(
    ("flags", "said"),
    [
        (["--encounters", "0"], "--encounters=0"),
        (["--seed", "-2"], "--seed=-2"),
        (["--confidence", "1.5"], "--confidence=1.5"),
        (["--t-final", "-1"], "--t-final=-1.0"),
        (["--dt", "0"], "--dt=0.0"),
    ],
)
def test_bad_flags_are_refused_naming_the_flag(
    tmp_path, model_file, capsys, monkeypatch, flags, said
):
    monkeypatch.setattr(assessment_module, "assess_encounters", _no_flight)
    out = tmp_path / "table.parquet"
    argv = ["assess", "--model", str(model_file), *FLAGS, *flags, "--output", str(out)]
    assert main(argv) == 2
    assert said in capsys.readouterr().err
    assert not out.exists()


def test_a_bad_output_or_model_is_refused(tmp_path, model_file, capsys, monkeypatch):
    monkeypatch.setattr(assessment_module, "assess_encounters", _no_flight)
    base = ["assess", *FLAGS]
    assert main([*base, "--model", str(model_file), "--output", str(tmp_path / "t.csv")]) == 2
    assert "--output=" in capsys.readouterr().err
    missing = tmp_path / "none.toml"
    assert main([*base, "--model", str(missing), "--output", str(tmp_path / "t.parquet")]) == 2
    assert "--model=" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text(tomli_w.dumps({"hmd": {"distribution": "normal", "loc": 0}}), "utf-8")
    assert main([*base, "--model", str(bad), "--output", str(tmp_path / "t.parquet")]) == 2
    err = capsys.readouterr().err
    assert "hmd.scale" in err and "bad.toml" in err


def test_an_unknown_method_is_refused_by_the_parser(tmp_path, model_file):
    with pytest.raises(SystemExit) as err:
        main(
            [
                "assess",
                "--model",
                str(model_file),
                *FLAGS,
                "--output",
                "t.parquet",
                "--method",
                "x",
            ]
        )
    assert err.value.code == 2


def test_a_stored_assessment_is_resumed_without_flying_again(
    tmp_path, model_file, capsys, monkeypatch
):
    store, out = tmp_path / "store", tmp_path / "table.parquet"
    argv = ["assess", "--model", str(model_file), "--encounters", "4", "--seed", "3"]
    argv += ["--t-final", "60", "--dt", "0.1", "--output", str(out), "--store", str(store)]
    assert main(argv) == 0
    first = capsys.readouterr().out
    assert f"store {store}: 1 chunks flown, 0 reused" in first
    table = pd.read_parquet(out)
    assert main(argv) == 2  # the store holds it: a second start is refused
    assert "--store=" in capsys.readouterr().err
    monkeypatch.setattr(assessment_module, "assess_encounters", _no_flight)
    assert main([*argv, "--resume"]) == 0
    again = capsys.readouterr().out
    assert f"store {store}: 0 chunks flown, 1 reused" in again
    assert _printed_summary(again) == _printed_summary(first)
    pd.testing.assert_frame_equal(pd.read_parquet(out), table, check_exact=True)
