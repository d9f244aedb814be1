"""Plots of a replay (headless): every figure draws, shades the regions and saves."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from ccm_opt.plotting import (
    plane_coordinates,
    plot_replay,
    plot_time_histories,
    plot_trajectory,
)
from ccm_opt.scenario import thesis_scenario
from ccm_opt.simulate import simulate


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
