"""The notebooks: stored without outputs, driving the public API, executed top to bottom in a
fresh kernel (headless, Agg backend), failing on any error."""

from __future__ import annotations

import re
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
CELL_TIMEOUT = 300  # seconds per cell: a guard against a hang, not a speed requirement
EXPECTED = (
    "01_planar_maneuver",
    "02_3d_maneuver",
    "03_radius_optimization",
    "04_speed_and_radius",
    "05_ccm_vs_optimal",
    "06_sweeps_at_scale",
    "07_moving_obstacles",
    "08_cluttered_world",
    "09_vehicle_dynamics",
    "10_safety_assessment",
)


def _read(path):
    return nbformat.read(path, as_version=4)


def test_the_notebooks_are_there():
    assert set(EXPECTED) <= {p.stem for p in NOTEBOOKS}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_stored_without_outputs(path):
    nb = _read(path)
    nbformat.validate(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{path.name}: a cell has stored outputs"
            assert cell.execution_count is None, f"{path.name}: a cell has an execution count"
        assert not cell.get("attachments"), f"{path.name}: a cell has attachments"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_opens_with_what_it_studies_and_the_thesis_it_mirrors(path):
    first = _read(path).cells[0]
    assert first.cell_type == "markdown" and first.source.startswith("# ")
    assert "**What this studies.**" in first.source and "**Thesis.**" in first.source


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_uses_the_public_api_only(path):
    code = "\n".join(c.source for c in _read(path).cells if c.cell_type == "code")
    private = re.findall(r"ccm_opt(?:\.\w+)*\._\w+|from ccm_opt\S* import \(?\s*_\w+", code)
    assert not private, f"{path.name} reaches into private names: {private}"
    assert "matplotlib.use(" not in code, "the backend is the runner's choice (MPLBACKEND)"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_runs_top_to_bottom_in_a_fresh_kernel(path, monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")  # inherited by the kernel
    nb = _read(path)
    # The kernel must run this interpreter (jupyter_client puts sys.executable in place of
    # the "python3" kernelspec's "python"); a cell before the notebook's makes a kernel of
    # another environment, or another backend, fail loudly.
    check = nbformat.v4.new_code_cell(
        f"import sys, matplotlib\nassert sys.prefix == {sys.prefix!r}, sys.prefix\n"
        "assert matplotlib.get_backend().lower() == 'agg', matplotlib.get_backend()"
    )
    check["id"] = "runner-check"
    nb.cells.insert(0, check)
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        allow_errors=False,
        resources={"metadata": {"path": str(ROOT)}},
    )
    start = time.perf_counter()
    client.execute()
    print(f"{path.name}: {time.perf_counter() - start:.1f} s")
    errors = [
        o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"
    ]
    assert not errors
