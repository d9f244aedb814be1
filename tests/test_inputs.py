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
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

import ccm_opt
from ccm_opt import G0, Obstacle, Scenario, Vehicle, load_scenario, save_scenario
from ccm_opt._validation import (
    check_output_folder,
    check_output_path,
    positive_array,
    real_array,
    real_number,
    vector3,
    vector_norm,
    whole_number,
    within_limits,
)
from ccm_opt.cli import _exit, main
from ccm_opt.cli import simulate as simulate_command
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


def test_vector_norm_neither_overflows_nor_underflows():
    assert vector_norm([1e200, 0.0, 0.0]) == 1e200 and vector_norm([1e-200, 0.0, 0.0]) == 1e-200
    assert vector_norm([1e308, 1e308, 0.0]) == pytest.approx(np.sqrt(2) * 1e308)
    assert vector_norm([0.0, -0.0, 0.0]) == 0.0
    with np.errstate(over="ignore"):
        assert np.linalg.norm([1e200, 0.0, 0.0]) == np.inf  # why it exists


COMPONENT = st.floats(-1e3, 1e3).filter(lambda x: x == 0.0 or abs(x) > 1e-3)


@settings(max_examples=60, deadline=None)
@given(
    vector=st.lists(COMPONENT, min_size=3, max_size=3).filter(any), power=st.integers(-300, 300)
)
def test_vector_norm_scales_with_its_vector(vector, power):
    # |s v| = |s| |v| to rounding for any scale s = 10**power (the scaled components stay
    # normal floats), and |v| as numpy gives it where numpy does not overflow
    scale = 10.0**power
    want = float(np.linalg.norm(vector)) * scale
    assert vector_norm([x * scale for x in vector]) == pytest.approx(want, rel=1e-13)
    assert vector_norm(vector) == pytest.approx(np.linalg.norm(vector), rel=1e-15)


def test_within_limits_names_the_parameter_and_the_limits():
    within_limits("r_sphere", 0.0, (1e-50, 1e50), allow_zero=True)
    with pytest.raises(InvalidParameterError, match=r"r_sphere=0.0: must lie between 1e-50"):
        within_limits("r_sphere", 0.0, (1e-50, 1e50))
    with pytest.raises(InvalidParameterError, match=r"its speed 1e\+60 must lie .*\(X, SI"):
        within_limits(
            "velocity",
            [1e60, 0, 0],
            (1e-50, 1e50),
            magnitude=1e60,
            what="its speed 1e+60",
            source="X",
        )
    with pytest.raises(InvalidParameterError, match=r"start=.*: must lie at most 1e\+50"):
        within_limits("start", [0.0, -2e50, 0.0], (0.0, 1e50))


@pytest.mark.parametrize(
    ("argv", "said"),
    [
        (["simulate", "--scenario", "thesis-1", "--sensor-range", "0"], "--sensor-range=0.0: "),
        (
            [
                "simulate",
                "--scenario",
                "thesis-1",
                "--sensor-range",
                "100",
                "--field-of-view",
                "0",
            ],
            "--field-of-view=0.0: ",
        ),
        (
            ["simulate", "--scenario", "thesis-1", "--sensor-range", "100", "--sensor-rate", "0"],
            "--sensor-rate=0.0: ",
        ),
        (["simulate", "--scenario", "thesis-1", "--dt", "0"], "--dt=0.0: "),
        (["simulate", "--scenario", "thesis-1", "--guidance-rate", "0"], "--guidance-rate=0.0"),
        (
            ["optimize", "--speed", "75", "--detection-distance", "300", "--a-max-g", "-2"],
            "--a-max-g=-2.0: must be positive",
        ),  # in g, as given, not -19.6133 m/s^2
        (["optimize", "--speed", "0", "--detection-distance", "300"], "--speed=0.0: "),
        (
            [
                "sweep",
                "--speed",
                "75",
                "--detection-distance",
                "300",
                "--mode",
                "experiment",
                "--no-progress",
            ],
            "--r-sphere is not given: mode='experiment' flies given radii",
        ),
        (
            [
                "sweep",
                "--speed",
                "75",
                "--detection-distance",
                "300",
                "--workers",
                "0",
                "--no-progress",
            ],
            "--workers=0: ",
        ),
        (
            ["compare", "--scenario", "thesis-1", "--a-max-g", "5", "--obstacle-radius", "-1"],
            "--obstacle-radius=-1.0: must be non-negative",
        ),
    ],
)
def test_the_command_line_names_the_flag_not_the_parameter(argv, said, capsys):
    code, out, err = run(argv, capsys)
    assert code == 2 and out == ""
    assert err.startswith(f"ccm-opt: error: {said}"), err


def test_a_scenario_file_that_cannot_be_read_is_named_by_its_flag(tmp_path, capsys):
    (tmp_path / "bad.toml").write_text("start = [0, 0")
    code, out, err = run(["simulate", "--scenario", str(tmp_path / "bad.toml")], capsys)
    assert code == 2 and out == ""
    assert err.startswith("ccm-opt: error: --scenario='") and "is not valid TOML" in err


def test_a_scenario_files_field_keeps_its_own_name(tmp_path, capsys):
    # no flag set it: the TOML key is what the user wrote
    data = thesis_scenario(1).to_dict()
    data["velocity"] = [1e200, 0.0, 0.0]
    path = tmp_path / "huge.toml"
    path.write_text(tomli_w.dumps(data))
    code, out, err = run(["simulate", "--scenario", str(path)], capsys)
    assert code == 2 and out == "" and "error: velocity=[1e+200, 0.0, 0.0]: its speed" in err


@pytest.mark.parametrize(
    "flags", [["--field-of-view", "90"], ["--sensor-rate", "10"], ["--field-of-view", "360"]]
)
def test_sensor_flags_without_a_sensor_range_are_refused(flags, capsys, monkeypatch):
    monkeypatch.setattr(simulate_command, "simulate", lambda *a, **k: pytest.fail("flown"))
    code, out, err = run(["simulate", "--scenario", "thesis-1", *flags], capsys)
    assert code == 2 and out == ""
    assert f"{flags[0]}={float(flags[1])!r}: needs --sensor-range" in err


def test_the_incomplete_statuses_are_statuses():
    from ccm_opt.sim.trajectory import STATUSES

    assert set(_exit.INCOMPLETE) <= set(STATUSES)
    assert {_exit.flight_exit_code(s) for s in STATUSES if s not in _exit.INCOMPLETE} == {0}


def _failing_integrator(monkeypatch):
    flown = simulate_command.simulate  # CVODES allowed one step: it fails, for real
    monkeypatch.setattr(
        simulate_command, "simulate", lambda *a, **k: flown(*a, **k, max_num_steps=1)
    )


def _stalling_replay(monkeypatch):
    from ccm_opt.sim import replay

    monkeypatch.setattr(replay.flight, "CALL_BUDGET", -(10**9))  # no integrator call allowed


@pytest.mark.parametrize(
    ("status", "argv", "prepare"),
    [
        ("Integrator_Failed", [], _failing_integrator),
        ("Guidance_Stalled", [], _stalling_replay),
        ("Simulation_Incomplete", ["--t-final", "5"], None),
        ("Collision", ["--guidance-rate", "0.1"], None),  # completed: a result, exit code 0
        ("ok", [], None),
    ],
)
def test_the_exit_code_says_whether_the_flight_completed(
    status, argv, prepare, capsys, monkeypatch
):
    if prepare is not None:
        prepare(monkeypatch)
    code, out, err = run(["simulate", "--scenario", "thesis-1", *argv], capsys)
    assert f"status     {status}\n" in out
    if status in _exit.INCOMPLETE:
        assert code == _exit.EXIT_INCOMPLETE == 3
        assert f"the flight did not complete ({status}): exit code 3" in err
    else:
        assert code == 0 and err == ""


def test_the_exit_codes_are_documented_and_seen_by_the_shell():
    cli = [sys.executable, "-m", "ccm_opt.cli"]
    done = subprocess.run(
        [*cli, "simulate", "--scenario", "thesis-1", "--t-final", "5"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 3, done.stderr
    assert "Simulation_Incomplete" in done.stdout and "did not complete" in done.stderr
    for argv in ([], ["simulate"]):
        shown = subprocess.run([*cli, *argv, "--help"], capture_output=True, text=True).stdout
        assert re.search(r"3 a\s+flight that\s+did\s+not\s+complete", shown), shown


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
