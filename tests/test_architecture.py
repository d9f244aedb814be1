"""The architecture of the package, as tests: the import contracts of ``pyproject.toml``, and
the conventions the contracts cannot express (private names, lazy imports, ``__all__``,
modules named like functions, import cycles between modules).

Run with ``-s`` to see how many private imports stay inside their subpackage.
"""

import ast
import importlib
import importlib.util
import inspect
import logging.config
import pkgutil
import re
import sys
from pathlib import Path

import grimp
from importlinter.cli import EXIT_STATUS_SUCCESS, lint_imports

import ccm_opt

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "ccm_opt"

# Imports a function may make: optional or heavy modules, imported only when they are used
# (matplotlib and pyarrow take longer to import than the rest of ccm_opt's start).
LAZY_MODULES = (
    "SALib",  # the optional extra ccm_opt[safety]
    "matplotlib",
    "pyarrow",
    "distributed",
    "dask",
    "xarray",
    "multiprocessing",
    "socket",
    "concurrent.futures",
)


# ------------------------------------------------------------------------------ helpers
def module_files():
    """Every module of ``ccm_opt`` as ``(path, dotted name, is a package)``, sorted by path."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        is_package = parts[-1] == "__init__"
        found.append((path, ".".join(parts[:-1] if is_package else parts), is_package))
    return found


PACKAGES = {name for _, name, is_package in module_files() if is_package}


def own_package(module, is_package):
    """The package a module belongs to: itself for a package, its parent for a leaf."""
    return module if is_package else module.rpartition(".")[0]


def resolve_from(node, module, is_package):
    """The full name of the ``X`` of ``from X import ...``, relative imports resolved."""
    if not node.level:
        return node.module
    base = own_package(module, is_package).split(".")
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def within(module, package):
    """Whether ``module`` is ``package`` or inside it (``a.b`` is within ``a``, ``ab`` is not)."""
    return module == package or module.startswith(package + ".")


def imports_with_scope(tree):
    """Every ``import`` node of a module, with the chain of ``def``/``class`` nodes around it."""

    def visit(node, scope):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Import | ast.ImportFrom):
                yield child, scope
            elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                yield from visit(child, (*scope, child))
            else:
                yield from visit(child, scope)

    yield from visit(tree, ())


def is_private(name):
    """A single leading underscore: ``_x`` is private, ``__x__`` and ``x`` are not."""
    return name.startswith("_") and not name.startswith("__")


def private_imports():
    """Every ``from X import _name`` in ``ccm_opt`` as ``(where, importer, X, name, crosses)``.

    ``crosses`` is true when the importer is outside the package ``_name`` belongs to (``X``
    itself if ``X`` is a package, else the parent of ``X``).
    """
    found = []
    for path, module, is_package in module_files():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if not isinstance(node, ast.ImportFrom):
                continue
            source = resolve_from(node, module, is_package)
            home = own_package(source, source in PACKAGES)
            where = f"{path.relative_to(ROOT)}:{node.lineno}"
            for alias in node.names:
                if is_private(alias.name):
                    found.append((where, module, source, alias.name, not within(module, home)))
    return found


def imported_names(node, module, is_package):
    """For each name an import node binds, the modules it may be: ``[X, X.name]`` or ``[a.b]``."""
    if isinstance(node, ast.Import):
        return [[alias.name] for alias in node.names]
    source = resolve_from(node, module, is_package)
    return [[source, f"{source}.{alias.name}"] for alias in node.names]


def is_lazy_import_allowed(candidates, scope):
    """A function may import an optional/heavy module, or the plots layer in a ``plot`` method."""
    innermost = max(i for i, node in enumerate(scope) if not isinstance(node, ast.ClassDef))
    in_plot_method = (
        scope[innermost].name == "plot"
        and innermost > 0
        and isinstance(scope[innermost - 1], ast.ClassDef)
    )
    return any(
        any(within(name, lazy) for lazy in LAZY_MODULES)
        or (in_plot_method and within(name, "ccm_opt.plots"))
        for name in candidates
    )


# ------------------------------------------------------------------------------ tests
def test_import_contracts_hold(capsys, monkeypatch):
    """The layers, acyclic-siblings and private-modules contracts of pyproject.toml are kept."""
    monkeypatch.chdir(ROOT)  # lint_imports reads the pyproject.toml of the working directory
    monkeypatch.setattr(sys, "path", list(sys.path))  # it prepends the working directory
    # It calls logging.config.dictConfig, which would disable every logger of the test session.
    monkeypatch.setattr(logging.config, "dictConfig", lambda config: None)
    exit_status = lint_imports(no_cache=True, no_logo=True)
    report = re.sub(r"\x1b\[[0-9;]*[A-Za-z]", "", capsys.readouterr().out)
    assert exit_status == EXIT_STATUS_SUCCESS, f"import-linter failed:\n{report}"


def test_no_private_name_crosses_a_subpackage():
    """A ``_name`` is an implementation detail of its subpackage: no other subpackage uses it."""
    found = private_imports()
    offenders = [
        f"{where}: {module} imports {name} from {source}"
        for where, module, source, name, crosses in found
        if crosses
    ]
    print(f"\n{len(found) - len(offenders)} private imports stay inside their subpackage")
    assert not offenders, "private names imported across subpackages:\n" + "\n".join(offenders)


def test_no_imports_inside_functions():
    """Imports sit at the top of a module, except the lazy ones that keep imports quick."""
    offenders = []
    for path, module, is_package in module_files():
        if within(module, "ccm_opt.cli"):
            continue  # the command line imports lazily for its start time
        for node, scope in imports_with_scope(ast.parse(path.read_text(), str(path))):
            if all(isinstance(s, ast.ClassDef) for s in scope):
                continue  # module or class level
            for candidates in imported_names(node, module, is_package):
                if not is_lazy_import_allowed(candidates, scope):
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: {candidates[-1]}")
    assert not offenders, "imports inside functions:\n" + "\n".join(offenders)


def test_no_module_is_named_like_what_it_exports():
    """``ccm_opt.x.f`` must mean one thing: a module ``f.py`` exports no ``f``, and no function
    ``f`` of a package hides a submodule ``f`` (``import ccm_opt.simulate`` must fail)."""
    offenders = []
    for path, module, is_package in module_files():
        if is_package or path.stem == "__main__":
            continue
        if path.stem in getattr(importlib.import_module(module), "__all__", ()):
            offenders.append(f"{path.relative_to(ROOT)}: exports {path.stem!r}")
    for package in sorted(PACKAGES):
        namespace = importlib.import_module(package)
        for name in getattr(namespace, "__all__", ()):
            value = getattr(namespace, name, None)
            if not callable(value) or inspect.isclass(value):
                continue
            if importlib.util.find_spec(f"{package}.{name}") is not None:
                offenders.append(f"{package}.{name} is a function and a module")
    assert not offenders, "modules named like their exports:\n" + "\n".join(offenders)


def test_every_module_has_all_and_its_names_exist():
    """``__all__`` is the public API of every module, and it names only what is there."""
    unimportable = []  # walk_packages skips a package it cannot import, unless told
    walk = pkgutil.walk_packages(ccm_opt.__path__, "ccm_opt.", onerror=unimportable.append)
    names = ["ccm_opt", *(info.name for info in walk)]
    offenders = [f"{name}: cannot be imported" for name in unimportable]
    for name in names:
        if name.rpartition(".")[2] == "__main__":
            continue  # a script: importing it runs the command
        module = importlib.import_module(name)
        if not hasattr(module, "__all__"):
            offenders.append(f"{name}: no __all__")
            continue
        missing = [n for n in module.__all__ if not hasattr(module, n)]
        if missing:
            offenders.append(f"{name}: __all__ names missing {missing}")
    assert not offenders, "\n".join(offenders)


def test_no_import_cycle_between_modules():
    """No leaf module imports one that imports it back, directly or through others."""
    graph = grimp.build_graph("ccm_opt", cache_dir=None)
    leaves = graph.modules - PACKAGES  # a package's __init__ re-exports, so it may loop back
    offenders = [
        " -> ".join([importer, *graph.find_shortest_chain(importer=imported, imported=importer)])
        for importer in sorted(leaves)
        for imported in sorted(graph.find_modules_directly_imported_by(importer) & leaves)
        if graph.chain_exists(importer=imported, imported=importer)
    ]
    assert not offenders, "import cycles:\n" + "\n".join(offenders)


def test_the_tests_mirror_the_subpackages():
    """Each folder of ``tests/`` (but its data) is named for a subpackage of ``ccm_opt``, and
    only the package's shared ground and the project as a whole are tested at the top."""
    tests = ROOT / "tests"
    folders = {p.name for p in tests.iterdir() if p.is_dir() and not p.name.startswith((".", "_"))}
    subpackages = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()}
    assert folders - {"data"} <= subpackages, sorted(folders - {"data"} - subpackages)
    for folder in folders - {"data"}:
        assert any((tests / folder).glob("test_*.py")), f"tests/{folder} holds no tests"


def test_module_names_are_unique_by_role():
    """No two modules share a name: a name says which role a module plays (``intruder_radius``,
    ``intruder_geometry``, ``encounter_figures``), so a traceback or an import names one file."""
    names = {}
    for path, module, is_package in module_files():
        if not is_package and path.stem != "__main__":
            names.setdefault(path.stem, []).append(module)
    assert not {n: m for n, m in names.items() if len(m) > 1}


def test_the_legacy_aliases_are_gone():
    """The earlier names of three modules were removed (see CHANGELOG.md): one name each."""
    for alias in ("avoidance", "guidance3d", "compare3d"):
        assert not hasattr(ccm_opt, alias), alias


def test_the_replay_never_probes_the_law_or_the_vehicle():
    """``simulate`` reads the law and the vehicle model through their declared contracts:
    no ``getattr``/``hasattr`` on them and no ``isinstance`` of a concrete law anywhere in
    the replay's modules (DESIGN.md, the Guidance seam)."""
    laws = {
        "ReactiveGuidance",
        "IntruderGuidance",
        "ClutterGuidance",
        "ConeGuidance",
        "ThesisGuidance",
    }
    offenders = []
    for path in sorted((PACKAGE / "sim" / "replay").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)):
                continue
            first = ast.unparse(node.args[0]) if node.args else ""
            probed = node.func.id in ("getattr", "hasattr") and re.search(
                r"guidance|dynamics|law", first
            )
            kind = node.func.id == "isinstance" and any(
                name in ast.unparse(node.args[1]) for name in laws
            )
            if probed or kind:
                offenders.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    assert not offenders, "\n".join(offenders)


def test_no_law_reads_its_parameters_by_index():
    """A law's parameters reach CasADi by name (``ParameterLayout``): no ``q[3]``, ``p[4:7]``
    or ``q[: nq - 1]`` in the laws or the replay."""
    pattern = re.compile(r"\b[pq]s?\[\s*-?\d|\[\s*:\s*nq\b|\bnq - 1\b")
    offenders = [
        f"{path.relative_to(ROOT)}:{k}: {line.strip()}"
        for folder in ("guidance", "replay")
        for path in sorted((PACKAGE / "sim" / folder).glob("*.py"))
        for k, line in enumerate(path.read_text().splitlines(), 1)
        if pattern.search(line.split("#")[0]) and ">>>" not in line
    ]
    assert not offenders, "\n".join(offenders)


# The solvers and replays a plot never runs: it draws results (a figure can be drawn from a
# stored result); the studies compute them, and only the figure set of ``ccm-opt figures``
# runs the studies.
SOLVER_CALLS = {
    "simulate",
    "optimize_radius",
    "optimize_radius_batch",
    "optimal_avoidance",
    "keep_sphere",
    "flown_direction",
    "sweep",
}


def _called_name(call: ast.Call) -> str | None:
    func = call.func
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute):
        return func.attr
    return None


def test_no_plot_runs_a_solver():
    found = []
    for path in sorted((PACKAGE / "plots").glob("*.py")):
        if path.name == "figure_set.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call):
                name = _called_name(node)
                if name in SOLVER_CALLS or (name or "").startswith("optimize_"):
                    found.append(f"{path.name}:{node.lineno} {name}()")
    assert not found, "plots draw results; these run a solver: " + ", ".join(found)
