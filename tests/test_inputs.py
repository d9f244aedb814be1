"""Bad input refused the same way everywhere, before any work (issue: reliability, items 9-15).

Numbers go through one validator (finite reals: not strings, booleans or None; NumPy integers
wherever an int is taken); files and output paths are checked before the work; the CLI names
its flags.
"""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

import ccm_opt
from ccm_opt import G0, Obstacle, Scenario, Vehicle, load_scenario, save_scenario
from ccm_opt._validation import (
    check_output_folder,
    check_output_path,
    positive_array,
    real_array,
    real_number,
    vector3,
    whole_number,
)
from ccm_opt.cli import main
from ccm_opt.errors import InvalidParameterError
from ccm_opt.studies.thesis import scenario as thesis_scenario

NOT_NUMBERS = ["75", b"75", True, np.bool_(True), None, [75.0, "80"], [True, False], {"v": 1}]


@pytest.mark.parametrize("value", NOT_NUMBERS, ids=repr)
@pytest.mark.parametrize("check", [real_number, positive_array, real_array])
def test_not_a_number_is_refused(check, value):
    with pytest.raises(InvalidParameterError, match=r"^speed="):
        check("speed", value)


@pytest.mark.parametrize("value", [np.int64(40), np.int32(40), np.float32(40.0), np.array(40.0)])
def test_numpy_numbers_are_numbers(value):
    assert real_number("speed", value) == 40.0
    assert positive_array("speed", value).tolist() == 40.0


def test_whole_numbers_take_numpy_integers_not_bools():
    assert whole_number("n_intervals", np.int64(40)) == 40
    with pytest.raises(InvalidParameterError, match="n_intervals=True"):
        whole_number("n_intervals", True)


def test_none_is_named_as_none_not_nan():
    with pytest.raises(InvalidParameterError, match=r"speed=None: .*not None"):
        ccm_opt.optimize_radius(None, 400.0, 50.0, 5 * G0)


@pytest.mark.parametrize("speed", ["75", True])
def test_optimize_radius_refuses_strings_and_bools(speed):
    with pytest.raises(InvalidParameterError, match=r"^speed="):
        ccm_opt.optimize_radius(speed, 400.0, 50.0, 5 * G0)


@pytest.mark.parametrize("velocity", [["75", "0", "0"], [True, 0, 0], [75, None, 0]], ids=repr)
def test_vectors_refuse_strings_bools_and_none(velocity):
    with pytest.raises(InvalidParameterError, match=r"^velocity="):
        vector3("velocity", velocity)
    with pytest.raises(InvalidParameterError, match=r"^velocity="):
        Scenario([0, 0, 0], velocity, Obstacle([1100, 0, 0], 50.0), 150.0, 300.0)


def test_symbolic_functions_refuse_strings():
    with pytest.raises(InvalidParameterError, match=r"^speed="):
        ccm_opt.geometry.radius_bounds("75", 300.0, 50.0, 5 * G0)


def test_shape_mismatch_names_every_shape_in_full():
    with pytest.raises(InvalidParameterError) as err:
        ccm_opt.optimize_radius_batch(np.ones(3) * 70, np.ones(4) * 400, 50.0, 5 * G0)
    text = str(err.value)
    assert "'speed': (3,)" in text and "'detection_distance': (4,)" in text
    assert "..." not in text


def test_thesis_preset_with_an_optimal_radius_flies():
    """The documented ``thesis.scenario(1, r_sphere="optimal", vehicle=...)``: a point obstacle."""
    s = thesis_scenario(1, r_sphere="optimal", vehicle=Vehicle(a_max=5 * G0))
    traj = ccm_opt.simulate(s)
    closed = ccm_opt.optimize_radius(s.speed, 75.0, 0.0, 5 * G0, method="closed_form")
    assert traj.r_sphere == pytest.approx(closed.r_sphere, rel=1e-9)
    assert traj.metrics().clearance >= -1e-6


def test_point_obstacle_kkt_matches_closed_form():
    kkt = ccm_opt.optimize_radius(42.0, 300.0, 0.0, 5 * G0)
    closed = ccm_opt.optimize_radius(42.0, 300.0, 0.0, 5 * G0, method="closed_form")
    assert kkt.feasible and kkt.r_sphere == pytest.approx(closed.r_sphere, rel=1e-9)
    assert np.isfinite(kkt.kkt.primal_feasibility)


# ---- files ---------------------------------------------------------------------------------


@pytest.mark.parametrize("path", [None, 5, ""], ids=repr)
def test_load_scenario_refuses_what_is_not_a_path(path):
    with pytest.raises(InvalidParameterError, match=r"^path="):
        load_scenario(path)


def test_load_scenario_refuses_non_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "Düsseldorf"\n'.encode("latin-1"))
    with pytest.raises(InvalidParameterError, match="not UTF-8"):
        load_scenario(path)


def test_save_scenario_checks_the_folder_before_writing(tmp_path):
    with pytest.raises(InvalidParameterError, match="does not exist"):
        save_scenario(thesis_scenario(1), tmp_path / "missing" / "s.toml")
    with pytest.raises(InvalidParameterError, match=r"must end in \.toml"):
        save_scenario(thesis_scenario(1), tmp_path / "s.json")
    assert not any(tmp_path.iterdir())


def test_output_path_checks(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(InvalidParameterError, match=r"must end in \.csv or \.parquet"):
        check_output_path("--output", tmp_path / "t.xlsx", [".csv", ".parquet"])
    with pytest.raises(InvalidParameterError, match="does not exist"):
        check_output_path("--csv", tmp_path / "file" / "t.csv", [".csv"])
    (tmp_path / "d.csv").mkdir()
    with pytest.raises(InvalidParameterError, match="is a folder"):
        check_output_path("--csv", tmp_path / "d.csv", [".csv"])
    assert check_output_path("--csv", tmp_path / "T.CSV", [".csv"]).name == "T.CSV"
    with pytest.raises(InvalidParameterError, match="cannot be written"):
        check_output_folder("--out", tmp_path / "file" / "figs")


@pytest.mark.skipif(sys.platform != "linux", reason="/proc refuses new files on Linux only")
def test_unwritable_folder_is_refused_even_for_root():
    with pytest.raises(InvalidParameterError, match="cannot be written"):
        check_output_path("--csv", "/proc/out.csv", [".csv"])


# ---- the command line ------------------------------------------------------------------------


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--csv", "out.xlsx", r"--csv='.*out.xlsx': must end in \.csv"),
        ("--plot", "out.xyz", r"--plot='.*out.xyz': must end in .*\.png"),
        ("--csv", "missing-folder/out.csv", "does not exist"),
    ],
)
def test_simulate_checks_outputs_before_the_replay(flag, value, message, capsys, tmp_path):
    argv = ["simulate", "--scenario", "thesis-1", flag, str(tmp_path / value)]
    code, out, err = run(argv, capsys)
    assert code == 2 and out == ""
    assert re.search(message, err)


def test_unknown_preset_lists_the_presets(capsys):
    code, _, err = run(["simulate", "--scenario", "thesis-9"], capsys)
    assert code == 2 and "thesis-1, thesis-2, thesis-3" in err


def test_compare_names_the_flags_a_preset_needs(capsys):
    code, out, err = run(["compare", "--scenario", "thesis-1"], capsys)
    assert code == 2 and out == ""
    assert "--a-max-g" in err and "--obstacle-radius" in err


def test_figures_refuses_an_unwritable_folder_before_drawing(capsys, tmp_path):
    (tmp_path / "file").write_text("")
    code, out, err = run(["figures", "--out", str(tmp_path / "file" / "figs")], capsys)
    assert code == 2 and out == "" and "cannot be written" in err


def test_version():
    proc = subprocess.run(
        [sys.executable, "-m", "ccm_opt.cli", "--version"], capture_output=True, text=True
    )
    assert proc.returncode == 0 and proc.stdout.strip() == f"ccm-opt {ccm_opt.__version__}"


def test_implements_remembers_a_type_only_when_the_type_carries_every_member():
    from typing import Protocol, runtime_checkable

    from ccm_opt._validation import _PROTOCOL_TYPES, implements

    @runtime_checkable
    class Sized(Protocol):
        size: int

        def area(self) -> float: ...

    class OnType:
        size = 3

        def area(self) -> float:
            return 1.0

    class PerInstance:
        def __init__(self, with_size: bool) -> None:
            if with_size:
                self.size = 3

        def area(self) -> float:
            return 1.0

    assert implements(OnType(), Sized) and (OnType, Sized) in _PROTOCOL_TYPES
    # a member set per instance: each object is checked itself, nothing is remembered
    assert implements(PerInstance(True), Sized)
    assert not implements(PerInstance(False), Sized)
    assert (PerInstance, Sized) not in _PROTOCOL_TYPES
    assert not implements(object(), Sized)
