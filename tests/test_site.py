"""The guide builds: ``mkdocs build --strict`` (no broken link, no warning), and its API
reference documents every name each public namespace lists in ``__all__``."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NAMESPACES = [
    "ccm_opt",
    "ccm_opt.models",
    "ccm_opt.optimize",
    "ccm_opt.sim",
    "ccm_opt.sim.guidance",
    "ccm_opt.ocp",
    "ccm_opt.studies",
    "ccm_opt.studies.sweeps",
    "ccm_opt.studies.safety",
    "ccm_opt.export",
    "ccm_opt.plots",
]


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    build = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**_environment(), "NO_MKDOCS_2_WARNING": "1"},
        check=False,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    return out


def _environment() -> dict:
    # the checkout under test is the one documented, wherever the package is installed from
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    return {**os.environ, "PYTHONPATH": path}


def inventory(site: Path) -> set[str]:
    """The object names of the site's ``objects.inv`` (Sphinx inventory, version 2)."""
    raw = (site / "objects.inv").read_bytes()
    start = 0
    for _ in range(4):  # four header lines, then the zlib-compressed body
        start = raw.index(b"\n", start) + 1
    body = zlib.decompress(raw[start:]).decode()
    return {line.split(" ", 1)[0] for line in body.splitlines() if line.strip()}


def test_the_site_builds_strictly(site):
    assert (site / "index.html").is_file() and (site / "api" / "index.html").is_file()
    for page in ("develop", "trust", "speed"):
        assert (site / page / "index.html").is_file(), page


@pytest.mark.parametrize("namespace", NAMESPACES)
def test_every_public_name_is_in_the_api_reference(site, namespace):
    documented = inventory(site)
    names = importlib.import_module(namespace).__all__
    # a dunder such as __version__ is not an object mkdocstrings renders
    missing = [n for n in names if not n.startswith("__") and f"{namespace}.{n}" not in documented]
    assert not missing, f"{namespace}.__all__ names missing from the API reference: {missing}"


def test_the_api_pages_name_namespaces_not_modules():
    # the leaf modules are free to move: the reference reaches objects through the namespaces
    allowed = set(NAMESPACES) | {"ccm_opt.cli", "ccm_opt.scenario", "ccm_opt.trajectory"}
    for page in sorted((ROOT / "docs" / "api").glob("*.md")):
        for line in page.read_text().splitlines():
            if line.startswith(":::"):
                assert line.split()[1] in allowed, f"{page.name}: {line}"


def test_every_page_is_in_the_nav():
    nav = (ROOT / "mkdocs.yml").read_text()
    for page in sorted((ROOT / "docs").rglob("*.md")):
        assert page.relative_to(ROOT / "docs").as_posix() in nav, page
