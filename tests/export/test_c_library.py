"""The exported C library's files: what export_c writes, and what it refuses before writing.

These tests need no C compiler (the compile, sizing and in-the-loop tests are in
``test_loop.py``).
"""

import re

import pytest

from ccm_opt import InvalidParameterError
from ccm_opt.export import GENERATED, LAWS, export_c, generated_source
from ccm_opt.models.objectives import CLOSED_FORM_RATIO
from ccm_opt.sim.guidance.base import DETECTION_RTOL, TANGENT_TOL

ALLOWED_INCLUDES = {"<math.h>", "<stddef.h>", "<float.h>", '"ccm.h"', '"ccm_generated.h"'}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    return export_c(tmp_path_factory.mktemp("ccm"))


def all_c(files):
    return {p.name: p.read_text() for p in files.directory.iterdir() if p.suffix in (".c", ".h")}


def test_the_folder_holds_the_library(exported):
    names = sorted(p.name for p in exported.directory.iterdir())
    assert names == [
        "CMakeLists.txt",
        "Makefile",
        "ccm.h",
        "ccm_generated.c",
        "ccm_generated.h",
        "ccm_planar.c",
        "ccm_sizing.c",
    ]
    assert exported.functions == tuple(
        f"ccm_gen_{fn.name}" for part in ("sizing", "planar") for fn in GENERATED[part]
    )
    for build in exported.build:
        assert "ccm_generated.c ccm_sizing.c ccm_planar.c" in build.read_text()


def test_every_generated_function_is_declared_and_defined(exported):
    header = (exported.directory / "ccm_generated.h").read_text()
    source = (exported.directory / "ccm_generated.c").read_text()
    for name in exported.functions:
        assert f"int {name}(const casadi_real** arg" in header
        assert re.search(rf"^int {name}\(", source, re.MULTILINE)
        assert f"#define {name}_SZ_W" in header


def test_the_header_carries_the_package_constants(exported):
    header = exported.header.read_text()
    ratio = re.search(r"#define CCM_THESIS_RATIO (\S+)", header).group(1)
    assert float(ratio) == CLOSED_FORM_RATIO["thesis"]  # to the last bit
    assert float(re.search(r"#define CCM_TANGENT_TOL (\S+)", header).group(1)) == TANGENT_TOL
    rtol = float(re.search(r"#define CCM_DETECTION_RTOL (\S+)", header).group(1))
    assert rtol == DETECTION_RTOL
    assert "@" not in header  # every placeholder filled


def test_no_dynamic_memory_no_mutable_globals_only_libc_and_libm(exported):
    for name, text in all_c(exported).items():
        assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text), name
        for include in re.findall(r"#include\s+(\S+)", text):
            assert include in ALLOWED_INCLUDES, (name, include)
        # at file scope, only constants and functions: no variable a call could change
        for line in text.splitlines():
            if line.startswith("static ") and "(" not in line:
                assert line.startswith("static const "), (name, line)
        assert not re.search(
            r"^(?:double|int|casadi_real|casadi_int)\s+\w+\s*(?:=|;|\[)", text, re.M
        )


def test_the_generated_code_is_casadis_of_the_package_functions():
    fn = GENERATED["sizing"][0]
    source, header = generated_source([fn])
    assert f"ccm_gen_{fn.name}" in header
    # the expression's operations, as CasADi writes the package's function
    assert "sqrt(" in source and "casadi_fmin" in source


def test_two_exports_are_the_same_bytes(exported, tmp_path):
    again = export_c(tmp_path)
    for path in exported.directory.iterdir():
        if path.suffix in (".c", ".h") or path.name in ("Makefile", "CMakeLists.txt"):
            assert (again.directory / path.name).read_bytes() == path.read_bytes(), path.name


def test_sizing_or_law_alone(tmp_path):
    only_sizing = export_c(tmp_path / "sizing", laws=())
    assert [p.name for p in only_sizing.sources] == ["ccm_generated.c", "ccm_sizing.c"]
    only_law = export_c(tmp_path / "law", sizing=False)
    assert [p.name for p in only_law.sources] == ["ccm_generated.c", "ccm_planar.c"]
    assert only_law.functions[0] == "ccm_gen_cone_angles"


def test_the_3d_law_brings_the_planar_step_along(tmp_path):
    files = export_c(tmp_path, laws=("3d",), sizing=False)
    assert [p.name for p in files.sources] == ["ccm_generated.c", "ccm_planar.c", "ccm_3d.c"]
    assert files.functions[-3:] == (
        "ccm_gen_heading_elevation",
        "ccm_gen_body_to_ned",
        "ccm_gen_thesis_rates",
    )
    both = export_c(tmp_path / "both", laws=("3d", "planar"), sizing=False)
    assert [p.name for p in both.sources] == [p.name for p in files.sources]


def test_laws_may_be_named_as_one_string(tmp_path):
    assert export_c(tmp_path, laws="planar").functions[-1] == "ccm_gen_angle_between"


@pytest.mark.parametrize(
    ("kwargs", "parameter", "reason"),
    [
        ({"laws": ["4d"]}, "laws", "must be one of"),
        ({"laws": ["planar", "planar"]}, "laws", "names a law twice"),
        ({"laws": 5}, "laws", "must be a sequence"),
        ({"laws": [], "sizing": False}, "laws", "nothing to export"),
        ({"sizing": "yes"}, "sizing", "True or False"),
        ({"lead": -0.1}, "lead", "lead="),
        ({"lead": float("nan")}, "lead", "lead="),
    ],
)
def test_bad_options_are_refused_before_anything_is_written(tmp_path, kwargs, parameter, reason):
    target = tmp_path / "out"
    with pytest.raises(InvalidParameterError, match=reason) as err:
        export_c(target, **kwargs)
    assert err.value.parameter == parameter
    assert not target.exists()


def test_an_unwritable_directory_is_refused(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(InvalidParameterError, match="cannot be written") as err:
        export_c(blocker / "sub")
    assert err.value.parameter == "directory"
    with pytest.raises(InvalidParameterError, match="folder path"):
        export_c(3)


def test_the_lead_is_the_headers_default(tmp_path):
    header = export_c(tmp_path, lead=0.25).header.read_text()
    assert "#define CCM_DEFAULT_LEAD 0.25" in header


def test_the_laws_are_named():
    assert LAWS == ("planar", "3d", "intruder")


def test_the_variants_are_chosen_per_flight(exported):
    """One library holds both maneuvers and both transition rules (run-time parameters),
    the sharp turn's formulas generated from the package's own functions."""
    header = exported.header.read_text()
    for name in ("CCM_MANEUVER_SHARP", "CCM_TRANSITION_DISTANCE", "velocity_reset"):
        assert name in header
    for name in ("sharp_maneuver", "rotate_about_axis", "angle_between"):
        assert f"ccm_gen_{name}" in exported.functions


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"maneuver": "instant"}, "maneuver"),
        ({"maneuver": 1}, "maneuver"),
        ({"transition": "time"}, "transition"),
    ],
)
def test_an_unknown_variant_is_refused_naming_it(kwargs, parameter):
    from ccm_opt.export import law_parameters, python_law
    from ccm_opt.studies.thesis import scenario

    for make in (law_parameters, python_law):
        with pytest.raises(InvalidParameterError) as err:
            make(scenario(1), **kwargs)
        assert err.value.parameter == parameter
        assert err.value.value == kwargs[parameter]
