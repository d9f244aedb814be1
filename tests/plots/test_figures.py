"""The study figures and ``ccm-opt figures``: every figure draws headless, titled and labeled
with units, and the command writes the files it names (PNG, and PDF when asked)."""

from __future__ import annotations

import argparse
import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

import ccm_opt
from ccm_opt import G0
from ccm_opt import plots as figures
from ccm_opt.cli.figures import add_figures_command
from ccm_opt.errors import InvalidParameterError
from ccm_opt.plots.style import REGION_COLORS

PNG = b"\x89PNG\r\n\x1a\n"


def _cli(argv):
    parser = argparse.ArgumentParser(prog="ccm-opt")
    add_figures_command(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["figures", *argv])
    return args.run(args)


def _plot_axes(fig):
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


@pytest.fixture
def close_all():
    yield
    plt.close("all")


@pytest.mark.parametrize("name", list(figures.FIGURES))
def test_every_figure_is_titled_and_labeled_with_units(name, close_all):
    fig = figures.FIGURES[name][0]()
    axes = _plot_axes(fig)
    assert axes
    titles = [fig.get_suptitle()] + [ax.get_title() for ax in axes]
    assert any(t.strip() for t in titles), f"{name} has no title"
    for ax in axes:
        assert "[" in ax.get_ylabel(), f"{name}: y label {ax.get_ylabel()!r} without a unit"
    xlabels = [ax.get_xlabel() for ax in axes]
    assert any("[" in x for x in xlabels), f"{name}: no x label with a unit"
    for ax in axes:  # an axes without an x label shares it with the one below
        assert not ax.get_xlabel() or "[" in ax.get_xlabel()


def test_the_command_writes_every_png_and_nothing_else(tmp_path, capsys):
    out = tmp_path / "figs"
    assert _cli(["--out", str(out)]) == 0
    expected = {f"{name}.png" for name in figures.FIGURES}
    assert {p.name for p in out.iterdir()} == expected
    for path in out.iterdir():
        assert path.read_bytes()[:8] == PNG and path.stat().st_size > 10_000
    printed = capsys.readouterr().out.split()
    assert sorted(printed) == sorted(str(out / name) for name in expected)


def test_pdf_on_request(tmp_path):
    assert _cli(["--out", str(tmp_path), "--pdf", "--only", "radius_table7", "cost_curves"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [
        "cost_curves.pdf",
        "cost_curves.png",
        "radius_table7.pdf",
        "radius_table7.png",
    ]
    for pdf in tmp_path.glob("*.pdf"):
        assert pdf.read_bytes()[:5] == b"%PDF-"


def test_write_figures_returns_the_paths_in_order_and_sets_the_resolution(tmp_path):
    paths = figures.write_figures(tmp_path, formats=("png",), names=["cost_curves"], dpi=50)
    small = paths[0].stat().st_size
    big = figures.write_figures(tmp_path / "big", names=["cost_curves"], dpi=150)[0]
    assert [p.name for p in paths] == ["cost_curves.png"] and big.stat().st_size > small
    assert plt.get_fignums() == []  # every figure written is closed


def test_the_list_and_bad_requests(tmp_path, capsys):
    assert _cli(["--list"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert listed == list(figures.FIGURES)
    with pytest.raises(InvalidParameterError, match="--out"):
        _cli([])
    with pytest.raises(SystemExit):
        _cli(["--out", str(tmp_path), "--only", "no_such_figure"])
    for kwargs, parameter in [
        ({"formats": ("png", "gif")}, "formats"),
        ({"formats": ()}, "formats"),
        ({"names": ["no_such_figure"]}, "names"),
        ({"dpi": 0}, "dpi"),
    ]:
        with pytest.raises(InvalidParameterError) as err:
            figures.write_figures(tmp_path / "bad", **kwargs)
        assert err.value.parameter == parameter
    assert not (tmp_path / "bad").exists()  # refused before any work


def test_regions_keep_their_colors(close_all):
    fig = figures.plot_radius_optimization(5, n_points=31)
    colors = {
        line.get_label(): matplotlib.colors.to_hex(line.get_color())
        for line in fig.axes[1].get_lines()
    }
    assert colors["region 2"] == REGION_COLORS[2] and colors["regions 1 & 3"] == REGION_COLORS[1]
    fig = figures.plot_avoidance_zone_limits()
    lines = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("enters")]
    markers = {ln.get_label(): matplotlib.colors.to_hex(ln.get_color()) for ln in lines}
    assert markers == {
        "enters region 1": REGION_COLORS[1],
        "enters region 2": REGION_COLORS[2],
        "enters region 3": REGION_COLORS[3],
        "enters rejoined": REGION_COLORS[4],
    }


def test_radius_figure_draws_the_solution_it_reports(close_all):
    fig = figures.plot_radius_optimization(7, n_points=9)
    line = next(ln for ln in fig.axes[0].get_lines() if ln.get_label() == "r_sphere (Ipopt)")
    x, y = line.get_data()
    sol = ccm_opt.optimize_radius_batch(np.asarray(x), 200.0, 50.0, 5 * G0)
    ok = sol["feasible"].to_numpy()
    np.testing.assert_allclose(np.asarray(y)[ok], sol["r_sphere"][ok])
    assert np.isnan(np.asarray(y)[~ok]).all()


def test_heatmap_needs_a_value_for_every_other_axis(close_all):
    res = ccm_opt.sweep([40.0, 60.0], [200.0, 300.0], 50.0, np.array([3.0, 5.0]) * G0)
    with pytest.raises(InvalidParameterError, match="a_max"):
        figures.plot_sweep_heatmap(res)
    fig = figures.plot_sweep_heatmap(res, select={"a_max": 5 * G0})
    mesh = fig.axes[0].collections[0]
    table = res.data[np.isclose(res.data["a_max"], 5 * G0)]
    expected = table.pivot(index="detection_distance", columns="speed", values="r_sphere")
    np.testing.assert_allclose(
        np.ma.filled(mesh.get_array(), np.nan).reshape(2, 2),
        expected.where(
            table.pivot(index="detection_distance", columns="speed", values="feasible")
        ).to_numpy(),
        equal_nan=True,
    )
    with pytest.raises(InvalidParameterError, match="value"):
        figures.plot_sweep_heatmap(res, "no_such_column", select={"a_max": 5 * G0})


@pytest.mark.parametrize(
    ("name", "form"), [("replay_table3", "geometric"), ("replay_table3_thesis", "thesis")]
)
def test_table_3_figures_are_figs_22_to_27_of_the_replay(name, form, close_all):
    assert "Figs. 22-27" in figures.FIGURES[name][1] and form in figures.FIGURES[name][1]
    fig = figures.FIGURES[name][0]()
    traj = ccm_opt.simulate(ccm_opt.thesis.scenario(3), form=form)
    path, *panels = _plot_axes(fig)
    assert path.name == "3d" and f"{form} form" in path.get_title()  # Fig. 22
    drawn = np.concatenate(
        [
            np.column_stack(line.get_data_3d())
            for line in path.get_lines()
            if line.get_label().startswith(("cruise", "region", "rejoined"))
        ]
    )
    flown = traj.position * [1.0, 1.0, -1.0]  # North, East, altitude; regions in time order
    np.testing.assert_allclose(drawn, flown)
    labels = [ax.get_ylabel() for ax in panels]
    assert labels == [
        "lateral acceleration [g]",
        "heading [deg]",
        "elevation [deg]",
        "downrange velocity [m/s]",
        "crossrange velocity [m/s]",
        "vertical velocity (up) [m/s]",
    ]  # Figs. 23-27
    # Table 3 at the start and, settled on the commanded direction, at the end: heading
    # 60 deg, elevation 30 deg, V 30 m/s (downrange 30 cos 30 deg, vertical 30 sin 30 deg)
    expected = [60.0, 30.0, 30 * math.cos(math.radians(30)), 0.0, 15.0]
    for ax, value in zip(panels[1:], expected, strict=True):
        y = ax.get_lines()[0].get_ydata()
        np.testing.assert_allclose([y[0], y[-1]], [value, value], atol=1e-6)
    peak = np.max(panels[0].get_lines()[0].get_ydata())
    assert peak == pytest.approx(traj.a_lat_peak / G0, rel=1e-9)
