"""Plots of a replay (headless): every figure draws, shades the regions and saves."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from ccm_opt.plots.replay_figures import (
    plane_coordinates,
    plot_replay,
    plot_time_histories,
    plot_trajectory,
)
from ccm_opt.sim.replay import simulate
from ccm_opt.studies.thesis import scenario as thesis_scenario


@pytest.fixture(scope="module", params=[(1, "curvature"), (2, "sharp")])
def traj(request):
    number, maneuver = request.param
    return simulate(thesis_scenario(number), maneuver, dt=0.05)


def test_trajectory_plot_draws_path_and_circles(traj):
    ax = plot_trajectory(traj)
    circles = 1 + (2 if traj.maneuver == "curvature" else 0)
    assert len(ax.lines) >= 5 + circles  # regions, commanded line, obstacle, circles, detection
    x, y, _ = plane_coordinates(traj.scenario, traj.plan.centers[1])
    xs, ys = ax.lines[-2 - (2 if traj.maneuver == "curvature" else 0)].get_data()
    r = np.hypot(np.asarray(xs) - x[0], np.asarray(ys) - y[0])
    np.testing.assert_allclose(r, traj.plan.r_effective, rtol=1e-12)
    plt.close("all")


def test_time_histories_shade_regions(traj):
    axes = plot_time_histories(traj)
    assert len(axes) == 4
    for ax in axes:
        assert len(ax.patches) == 3  # regions 1, 2, 3 shaded
    a_lat = axes[0].lines[0].get_ydata()
    assert np.max(np.abs(a_lat)) == pytest.approx(traj.a_lat_peak / 9.80665, rel=1e-6)
    plt.close("all")


def test_replay_figure_saves(traj, tmp_path):
    path = tmp_path / "replay.png"
    fig = plot_replay(traj, path)
    assert path.stat().st_size > 10_000 and len(fig.axes) == 5
    plt.close("all")


@pytest.fixture(scope="module", params=["geometric", "thesis"])
def traj3d(request):
    return simulate(thesis_scenario(3), dt=0.05, form=request.param)


def test_3d_trajectory_draws_path_sphere_and_line(traj3d):
    from ccm_opt.plots.replay_figures import plot_trajectory_3d

    ax = plot_trajectory_3d(traj3d)
    assert ax.name == "3d" and ax.get_zlabel() == "altitude [m]"
    assert len(ax.collections) == 1  # the avoidance sphere (wireframe)
    drawn = np.concatenate([np.asarray(line.get_data_3d()[2]) for line in ax.lines[:5]])
    assert drawn.max() > 100.0  # altitude is -down: the path climbs
    both = plot_trajectory_3d([traj3d, simulate(thesis_scenario(3), dt=0.05)], labels=["a", "b"])
    assert [t.get_text() for t in both.get_legend().get_texts()] == ["a", "b"]
    plt.close("all")


def test_3d_time_histories_are_figs_23_to_27(traj3d):
    from ccm_opt.plots.replay_figures import plot_time_histories_3d

    axes = plot_time_histories_3d(traj3d)
    assert len(axes) == 6 and all(len(ax.patches) == 3 for ax in axes)
    heading = axes[1].lines[0].get_ydata()
    elevation = axes[2].lines[0].get_ydata()
    assert heading[0] == pytest.approx(60.0) and elevation[0] == pytest.approx(30.0)
    vertical = axes[5].lines[0].get_ydata()
    assert vertical[0] == pytest.approx(15.0)  # 30 sin(30 deg), up
    plt.close("all")


def test_3d_replay_figure_and_plane_view(traj3d, tmp_path):
    fig = plot_replay(traj3d, tmp_path / "r.png")
    assert len(fig.axes) == 7 and (tmp_path / "r.png").stat().st_size > 10_000
    x, y, _ = plane_coordinates(traj3d.scenario, traj3d.plan.detection_point)
    assert x[0] == pytest.approx(100.0) and y[0] == pytest.approx(0.0, abs=1e-9)
    ax = plot_trajectory(traj3d)  # the avoidance plane seen face-on
    assert ax.get_xlabel().startswith("along commanded")
    plt.close("all")


def test_results_plot_themselves(tmp_path):
    # .plot() on the results with a natural picture draws the same figure as the plots layer
    import ccm_opt

    s = thesis_scenario(1)
    traj = simulate(s, dt=0.05)
    fig = traj.plot(tmp_path / "replay.png")
    assert (tmp_path / "replay.png").stat().st_size > 0
    assert len(fig.axes) == len(plot_replay(traj).axes)
    sized = s.replace(
        r_sphere="optimal",
        obstacle=ccm_opt.Obstacle(s.obstacle.center, 10.0),
        vehicle=ccm_opt.Vehicle(a_max=5 * ccm_opt.G0),
    )
    path = ccm_opt.optimal_avoidance(sized).trajectory  # a flight path with no CCM plan
    assert "flight path" in path.plot().axes[0].get_title()
    res = ccm_opt.sweep([60.0, 75.0], [200.0, 300.0], 50.0, 5 * ccm_opt.G0, progress=False)
    assert res.plot("r_sphere").axes
    exp = ccm_opt.direct_experimentation([75.0], [150.0, 160.0], 300.0, 50.0, 5 * ccm_opt.G0)
    assert exp.plot().axes
    plt.close("all")
