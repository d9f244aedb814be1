"""Docstrings of the public API: numpydoc sections, every parameter and field documented,
thesis equations cited, runnable examples (run by ``pytest --doctest-modules ccm_opt``)."""

import dataclasses
import importlib
import inspect
import pkgutil
import re

import pytest

import ccm_opt
from ccm_opt._casadi import SymbolicFunction
from ccm_opt.models import geometry, kinematics, objectives
from ccm_opt.optimize import radius as optimize


def public_modules():
    """The package and every module or subpackage of it whose name has no private part."""
    found = [ccm_opt]
    for info in pkgutil.walk_packages(ccm_opt.__path__, "ccm_opt."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            found.append(importlib.import_module(info.name))
    return found


MODULES = public_modules()


def public_objects():
    """(qualified name, object) for every function, class or SymbolicFunction in an __all__."""
    seen = {}
    for module in MODULES:
        for name in module.__all__:
            obj = getattr(module, name)
            if (
                isinstance(obj, SymbolicFunction)
                or inspect.isclass(obj)
                or inspect.isfunction(obj)
            ):
                seen.setdefault(id(obj), (f"{module.__name__}.{name}", obj))
    return sorted(seen.values(), key=lambda item: item[0])


PUBLIC = public_objects()
FUNCTIONS = [(n, o) for n, o in PUBLIC if not inspect.isclass(o)]
CLASSES = [(n, o) for n, o in PUBLIC if inspect.isclass(o)]
DATACLASSES = [(n, o) for n, o in CLASSES if dataclasses.is_dataclass(o)]

# Functions that implement the thesis's formulas: the kinematics and geometry of Chs. 3-4,
# the objectives and the radius problem of Ch. 6.
FORMULAS = [
    (n, o)
    for n, o in FUNCTIONS
    if isinstance(o, SymbolicFunction)
    and n.startswith(("ccm_opt.models.kinematics", "ccm_opt.models.geometry"))
] + [
    ("optimize_radius", optimize.optimize_radius),
    ("optimize_radius_batch", optimize.optimize_radius_batch),
    ("objectives.thesis_cost", objectives.thesis_cost),
    ("objectives.energy", objectives.energy),
]


def ids(items):
    return [n for n, _ in items]


def doc_of(obj):
    return inspect.cleandoc(obj.__doc__ or "")


def section(doc, title):
    """Body of a numpydoc section (between its dashed header and the next header)."""
    lines = doc.splitlines()
    for i in range(len(lines) - 1):
        if lines[i].strip() == title and re.fullmatch(r"-{3,}", lines[i + 1].strip()):
            body = []
            for j in range(i + 2, len(lines)):
                nxt = lines[j + 1].strip() if j + 1 < len(lines) else ""
                if lines[j].strip() and re.fullmatch(r"-{3,}", nxt):
                    break
                body.append(lines[j])
            return "\n".join(body)
    return None


def documented_names(body):
    """Names of the entries of a Parameters/Returns/Attributes section: its unindented lines,
    ``name : type`` or ``name1, name2 : type`` (``**kwargs`` as ``kwargs``)."""
    names = set()
    for line in body.splitlines():
        if line and not line[0].isspace():
            head = line.split(" : ")[0]
            names.update(part.strip().lstrip("*") for part in head.split(","))
    return names


def parameters_of(obj):
    if isinstance(obj, SymbolicFunction):
        return list(obj.input_names)
    return [p for p in inspect.signature(obj).parameters if p != "self"]


@pytest.mark.parametrize(("name", "obj"), PUBLIC, ids=ids(PUBLIC))
def test_summary_line(name, obj):
    doc = doc_of(obj)
    assert doc, f"{name} has no docstring"
    lines = doc.splitlines()
    assert lines[0].strip(), f"{name}: the docstring must open with a summary line"
    assert lines[0].rstrip().endswith((".", "?", ")")), f"{name}: summary is not a sentence"
    assert len(lines) == 1 or not lines[1].strip(), f"{name}: summary must be one line"


@pytest.mark.parametrize(("name", "obj"), FUNCTIONS, ids=ids(FUNCTIONS))
def test_function_sections(name, obj):
    doc = doc_of(obj)
    for title in ("Parameters", "Returns", "Examples"):
        assert section(doc, title) is not None, f"{name} has no {title} section"
    assert ">>>" in section(doc, "Examples"), f"{name}: the Examples section has no example"


@pytest.mark.parametrize(("name", "obj"), FUNCTIONS, ids=ids(FUNCTIONS))
def test_every_parameter_is_documented(name, obj):
    documented = documented_names(section(doc_of(obj), "Parameters") or "")
    missing = [p for p in parameters_of(obj) if p not in documented]
    assert not missing, f"{name}: parameters {missing} are not in its Parameters section"


MULTI = [
    (n, o) for n, o in FUNCTIONS if isinstance(o, SymbolicFunction) and len(o.output_names) > 1
]


@pytest.mark.parametrize(("name", "obj"), MULTI, ids=ids(MULTI))
def test_every_output_is_documented(name, obj):
    documented = documented_names(section(doc_of(obj), "Returns") or "")
    missing = [o for o in obj.output_names if o not in documented]
    assert not missing, f"{name}: outputs {missing} are not in its Returns section"


@pytest.mark.parametrize(("name", "obj"), DATACLASSES, ids=ids(DATACLASSES))
def test_every_field_is_documented(name, obj):
    # numpydoc: fields as Attributes, or as Parameters for a class built by its constructor
    doc = doc_of(obj)
    documented = documented_names(
        (section(doc, "Attributes") or "") + "\n" + (section(doc, "Parameters") or "")
    )
    missing = [f.name for f in dataclasses.fields(obj) if f.name not in documented]
    assert not missing, f"{name}: fields {missing} are in neither Attributes nor Parameters"


@pytest.mark.parametrize(("name", "obj"), FORMULAS, ids=ids(FORMULAS))
def test_thesis_formulas_cite_an_equation(name, obj):
    assert re.search(r"\bEqs?\.\s*\d", doc_of(obj)), f"{name} cites no equation (Eq. n.m)"


def test_symbolic_functions_carry_their_doctests():
    # doctest only collects functions and classes; the modules hand their symbolic functions'
    # docstrings over through __test__
    for module in (kinematics, geometry, objectives):
        symbolic = {n for n in module.__all__ if isinstance(getattr(module, n), SymbolicFunction)}
        assert symbolic <= set(module.__test__), module.__name__


def test_every_module_is_checked():
    names = {m.__name__ for m in MODULES}
    assert {"ccm_opt.sim.replay", "ccm_opt.studies.sweeps.run", "ccm_opt.cli.command"} <= names
    assert len(names) > 40


def test_package_exports_the_foundation():
    for name in (
        "G0",
        "CCMError",
        "InvalidParameterError",
        "KKTCertificate",
        "Multipliers",
        "RadiusSolution",
        "optimize_radius",
        "optimize_radius_batch",
        "reproduce_table",
    ):
        assert name in ccm_opt.__all__
        assert hasattr(ccm_opt, name)
    for module in MODULES:
        for name in module.__all__:
            assert hasattr(module, name), f"{module.__name__}.__all__ lists missing {name}"
    assert ccm_opt.G0 == 9.80665
    assert issubclass(ccm_opt.InvalidParameterError, ValueError)
    assert issubclass(ccm_opt.InvalidParameterError, ccm_opt.CCMError)
