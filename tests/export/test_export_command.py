"""``ccm-opt export``: the library written from the command line, bad flags refused."""

import pytest

from ccm_opt.cli import main


def test_the_command_writes_the_library(tmp_path, capsys):
    out = tmp_path / "lib"
    assert main(["export", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed[0].endswith("ccm.h")
    written = ["ccm.h", "ccm_generated.c", "ccm_generated.h", "ccm_sizing.c", "ccm_planar.c"]
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [*written, "Makefile", "CMakeLists.txt"]
    )


def test_the_sizing_alone(tmp_path, capsys):
    assert main(["export", "--out", str(tmp_path), "--law"]) == 0
    assert not (tmp_path / "ccm_planar.c").exists()
    assert "ccm_sizing.c" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("flags", "said"),
    [
        (["--lead", "-1"], "--lead=-1.0"),
        (["--law", "--no-sizing"], "--law=()"),
    ],
)
def test_bad_flags_are_refused_naming_the_flag(tmp_path, capsys, flags, said):
    out = tmp_path / "lib"
    assert main(["export", "--out", str(out), *flags]) == 2
    assert said in capsys.readouterr().err
    assert not out.exists()


def test_the_lead_is_written(tmp_path):
    assert main(["export", "--out", str(tmp_path), "--lead", "0.5"]) == 0
    assert "#define CCM_DEFAULT_LEAD 0.5" in (tmp_path / "ccm.h").read_text()


def test_an_unwritable_folder_is_refused(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["export", "--out", str(blocker / "lib")]) == 2
    assert "--out=" in capsys.readouterr().err


def test_an_unknown_law_is_refused_by_the_parser(tmp_path):
    out = tmp_path / "lib"
    with pytest.raises(SystemExit) as err:
        main(["export", "--out", str(out), "--law", "4d"])
    assert err.value.code == 2
    assert not out.exists()


def test_the_3d_law_is_written_with_the_planar_step(tmp_path, capsys):
    assert main(["export", "--out", str(tmp_path), "--law", "3d", "--no-sizing"]) == 0
    printed = [line.rsplit("/", 1)[-1] for line in capsys.readouterr().out.split()]
    assert [n for n in printed if n.endswith(".c")] == [
        "ccm_generated.c",
        "ccm_planar.c",
        "ccm_3d.c",
    ]
    assert "ccm_law3d_step" in (tmp_path / "ccm.h").read_text()


def test_the_intruder_law_is_written_on_its_own(tmp_path, capsys):
    assert main(["export", "--out", str(tmp_path), "--law", "intruder", "--no-sizing"]) == 0
    printed = [line.rsplit("/", 1)[-1] for line in capsys.readouterr().out.split()]
    assert [n for n in printed if n.endswith(".c")] == ["ccm_generated.c", "ccm_intruder.c"]
    header = (tmp_path / "ccm.h").read_text()
    assert "ccm_intruder_step" in header and "CCM_INTRUDER_SCAN" in header
