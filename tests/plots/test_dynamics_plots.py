"""Figures of the maneuver on lagging vehicles: what plot_lag_study draws is its table and the
closed form V tau sin(chi1) / r_sphere, and what plot_lagged_replay draws is the flights
(positions and distances recomputed by hand from the replays)."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

import ccm_opt
from ccm_opt import FirstOrderLag, Obstacle, ReactiveGuidance, Scenario, SecondOrderLag
from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.lag import lag_clearance_loss
from ccm_opt.plots import FIGURES, plot_lag_study, plot_lagged_replay
from ccm_opt.plots.dynamics_figures import model_label
from ccm_opt.sim.vehicles import AnglePointMass
from ccm_opt.studies.lags import lag_study

PNG = b"\x89PNG\r\n\x1a\n"
TAUS = (0.01, 0.05)
FAR = Scenario([0, 0, 0], [30, 0, 0], Obstacle([400, 0, 0]), 50.0, 150.0, name="far")


@pytest.fixture(scope="module")
def table():
    table = lag_study([ccm_opt.thesis.scenario(1), FAR], TAUS, anticipate=False)
    return table.drop(columns=["anticipated_loss"])  # the time lost on the right


@pytest.fixture(autouse=True)
def close_all():
    yield
    plt.close("all")


def _lines(ax, gid):
    return [ln for ln in ax.get_lines() if ln.get_gid() == gid]


def _on_path_prediction(v, tau, dd, r):
    """V tau sin(chi1) on the path, sin(chi1) = 2 dd r / (dd^2 + r^2), relative to r."""
    return v * tau * 2 * dd * r / (dd**2 + r**2) / r


def test_the_points_are_the_tables_and_the_lines_the_first_order_prediction(table):
    fig = plot_lag_study(table)
    ax = fig.axes[0]
    points, lines = _lines(ax, "replay"), _lines(ax, "prediction")
    assert len(points) == len(lines) == 2
    for s, pts, line in zip((ccm_opt.thesis.scenario(1), FAR), points, lines, strict=True):
        rows = table[table["scenario"] == s.name].sort_values("tau_v_over_r")
        np.testing.assert_array_equal(pts.get_xdata(), rows["tau_v_over_r"])
        np.testing.assert_array_equal(pts.get_ydata(), rows["relative_loss"])
        np.testing.assert_allclose(line.get_xdata(), np.array(TAUS) * s.speed / s.r_sphere)
        loss = lag_clearance_loss(s.speed, np.array(TAUS), s.detection_distance, s.r_sphere)[0]
        np.testing.assert_allclose(line.get_ydata(), np.ravel(loss) / s.r_sphere, rtol=1e-6)
        closed = _on_path_prediction(s.speed, np.array(TAUS), s.detection_distance, s.r_sphere)
        np.testing.assert_allclose(line.get_ydata(), closed, rtol=1e-6)
        assert pts.get_linestyle() == "None" and line.get_linestyle() == "-"
        assert pts.get_color() == line.get_color()
    assert "tau V / r_sphere" in ax.get_xlabel() and "[" in ax.get_ylabel()


def test_without_anticipation_the_right_panel_is_the_time_lost(table):
    ax = plot_lag_study(table).axes[1]
    lines = _lines(ax, "time_lost")
    assert len(lines) == 2 and not _lines(ax, "anticipated")
    for name, line in zip(("thesis-1", "far"), lines, strict=True):
        rows = table[table["scenario"] == name].sort_values("tau_v_over_r")
        np.testing.assert_array_equal(line.get_ydata(), rows["time_lost"])
    assert ax.get_ylabel().endswith("[s]") and ax.get_yscale() == "linear"


def _synthetic(anticipated, r_sphere=None):
    t = pd.DataFrame(
        {
            "scenario": ["a"] * 3,
            "tau_v_over_r": [0.04, 0.01, 0.02],
            "clearance_loss": [2.0, 0.5, 1.0],
            "relative_loss": [0.04, 0.01, 0.02],
            "predicted_loss": [2.2, 0.55, 1.1],
            "anticipated_loss": anticipated,
        }
    )
    if r_sphere is not None:
        t["r_sphere"] = r_sphere
    return t


def test_the_anticipated_losses_are_drawn_on_log_axes_when_positive():
    fig = plot_lag_study(_synthetic([0.08, 0.005, 0.02]))  # r_sphere = 2.0 / 0.04 = 50
    ax = fig.axes[1]
    (line,) = _lines(ax, "anticipated")
    np.testing.assert_array_equal(line.get_xdata(), [0.01, 0.02, 0.04])  # sorted
    np.testing.assert_allclose(line.get_ydata(), np.array([0.005, 0.02, 0.08]) / 50.0)
    (faint,) = _lines(ax, "replay")
    np.testing.assert_array_equal(faint.get_ydata(), [0.01, 0.02, 0.04])
    assert ax.get_xscale() == ax.get_yscale() == "log"
    (pred,) = _lines(fig.axes[0], "prediction")
    np.testing.assert_allclose(pred.get_ydata(), np.array([0.55, 1.1, 2.2]) / 50.0)


def test_a_loss_that_is_not_positive_keeps_linear_axes_and_the_radius_column_is_read():
    fig = plot_lag_study(_synthetic([0.0, -0.01, 0.02], r_sphere=10.0))
    ax = fig.axes[1]
    assert ax.get_yscale() == "linear"
    (line,) = _lines(ax, "anticipated")
    np.testing.assert_allclose(line.get_ydata(), np.array([-0.01, 0.02, 0.0]) / 10.0)
    (pred,) = _lines(fig.axes[0], "prediction")
    np.testing.assert_allclose(pred.get_ydata(), np.array([0.55, 1.1, 2.2]) / 10.0)


def test_path_writes_the_figure(table, tmp_path):
    target = tmp_path / "lag.png"
    fig = plot_lag_study(table, path=target)
    assert target.read_bytes()[:8] == PNG and len(fig.axes) == 2
    replay = tmp_path / "replay.png"
    plot_lagged_replay(ccm_opt.thesis.scenario(1), FirstOrderLag(0.05), path=replay)
    assert replay.read_bytes()[:8] == PNG


_GOOD = _synthetic([0.08, 0.005, 0.02])


@pytest.mark.parametrize(
    ("bad", "named"),
    [
        ({"tau_v_over_r": [0.1]}, "DataFrame"),
        (_GOOD.drop(columns="predicted_loss"), "predicted_loss"),
        (_GOOD.drop(columns=["anticipated_loss"]), "time_lost"),
        (_GOOD.iloc[:0], "at least one"),
        (_GOOD.assign(relative_loss=["x", "y", "z"]), "numbers"),
        (_GOOD.assign(tau_v_over_r=[0.0, 0.01, 0.02]), "positive"),
        (_GOOD.assign(relative_loss=0.0), "r_sphere"),
    ],
)
def test_plot_lag_study_refuses_a_bad_table_naming_it(bad, named):
    with pytest.raises(InvalidParameterError, match=named) as err:
        plot_lag_study(bad)
    assert err.value.parameter == "table"


def test_a_bad_path_is_refused_before_drawing(table, tmp_path):
    before = plt.get_fignums()
    for bad in (tmp_path / "lag.txt", tmp_path / "no_such_folder" / "lag.png", 3):
        with pytest.raises(InvalidParameterError) as err:
            plot_lag_study(table, path=bad)
        assert err.value.parameter == "path"
        with pytest.raises(InvalidParameterError) as err:
            plot_lagged_replay(FAR, FirstOrderLag(0.05), path=bad)
        assert err.value.parameter == "path"
    assert plt.get_fignums() == before


def _track(s, points):
    """Along-track and right-of-heading coordinates, by hand (horizontal plane, NED)."""
    v = np.asarray(s.velocity, dtype=float)
    t = v / np.linalg.norm(v)
    right = np.array([-t[1], t[0], 0.0]) / math.hypot(t[0], t[1])
    rel = np.atleast_2d(points) - np.asarray(s.start)
    return rel @ t, rel @ right


MODELS = {
    "lag 0.1 s": FirstOrderLag(0.1),
    "second order": SecondOrderLag(natural_frequency=10.0, damping=0.7),
}


@pytest.fixture(scope="module")
def replay_figure():
    s = ccm_opt.thesis.scenario(1)
    return s, plot_lagged_replay(s, MODELS)


def test_the_replay_figure_draws_the_flights(replay_figure):
    s, fig = replay_figure
    plan, clearance = fig.axes
    flights = {"ideal": [ccm_opt.simulate(s)]}
    flights["plain"] = [
        ccm_opt.simulate(s, guidance=ReactiveGuidance(s, dynamics=m)) for m in MODELS.values()
    ]
    flights["anticipated"] = [
        ccm_opt.simulate(s, guidance=ReactiveGuidance(s, dynamics=m, anticipate=True))
        for m in MODELS.values()
    ]
    for gid, trajs in flights.items():
        lines, gaps = _lines(plan, gid), _lines(clearance, gid)
        assert len(lines) == len(gaps) == len(trajs)
        for line, gap, traj in zip(lines, gaps, trajs, strict=True):
            along, cross = _track(s, traj.position)
            np.testing.assert_allclose(line.get_xdata(), along, atol=1e-9)
            np.testing.assert_allclose(line.get_ydata(), cross, atol=1e-9)
            brute = np.linalg.norm(traj.position - np.asarray(s.obstacle.center), axis=1)
            np.testing.assert_allclose(gap.get_xdata(), traj.t)
            np.testing.assert_allclose(gap.get_ydata(), brute - s.r_sphere, atol=1e-9)
            assert line.get_linestyle() == ("--" if gid == "anticipated" else "-")
    # a color per model, the same for its plain and anticipating flights
    for plain, ahead in zip(_lines(plan, "plain"), _lines(plan, "anticipated"), strict=True):
        assert plain.get_color() == ahead.get_color()
    labels = [ln.get_label() for ln in _lines(plan, "plain")]
    assert labels == list(MODELS)


def test_the_avoidance_circle_is_r_sphere_about_the_obstacle(replay_figure):
    s, fig = replay_figure
    (circle,) = _lines(fig.axes[0], "avoidance")
    ox, oy = _track(s, s.obstacle.center)
    radius = np.hypot(circle.get_xdata() - ox[0], circle.get_ydata() - oy[0])
    np.testing.assert_allclose(radius, s.r_sphere, rtol=1e-12)


def test_the_clearance_panel_shows_the_cut_into_the_sphere(replay_figure):
    # the plain lag's least clearance is V tau sin(chi1) below zero to first order: inside
    # the visible window, below the zero line
    s, fig = replay_figure
    lo, hi = fig.axes[1].get_ylim()
    (first,) = [ln for ln in _lines(fig.axes[1], "plain") if ln.get_label().startswith("lag")]
    least = float(np.min(first.get_ydata()))
    assert least < 0 and lo < least and hi > 0
    predicted = _on_path_prediction(s.speed, 0.1, s.detection_distance, s.r_sphere) * s.r_sphere
    assert -least == pytest.approx(predicted, rel=0.15)  # second order at tau V / r = 0.085


def test_model_label_names_what_differs_from_the_defaults():
    assert model_label(FirstOrderLag(0.05)) == "FirstOrderLag(tau=0.05)"
    assert model_label(ccm_opt.CoordinatedTurn(roll_rate_max=1.0)) == (
        "CoordinatedTurn(roll_rate_max=1)"
    )
    assert model_label(AnglePointMass()) == "AnglePointMass"
    assert model_label("x") == "x"


@pytest.mark.parametrize(
    ("scenario", "models", "named"),
    [
        ("thesis-1", FirstOrderLag(0.05), "scenario"),
        (ccm_opt.thesis.scenario(2), FirstOrderLag(0.05), "scenario"),
        (
            FAR.replace(obstacle=Obstacle([400, 0, 0], velocity=[-5, 0, 0])),
            FirstOrderLag(0.05),
            "scenario",
        ),
        (FAR, [], "models"),
        (FAR, {}, "models"),
        (FAR, ["lag"], "models"),
        (FAR, 0.05, "models"),
        (FAR, [AnglePointMass()], "models"),
    ],
)
def test_plot_lagged_replay_refuses_bad_input_naming_it(scenario, models, named):
    with pytest.raises(InvalidParameterError) as err:
        plot_lagged_replay(scenario, models)
    assert err.value.parameter == named


def test_the_lag_clearance_figure_builds():
    builder, description = FIGURES["lag_clearance"]
    assert "V tau sin(chi1)" in description
    fig = builder()
    left, right = fig.axes
    assert len(_lines(left, "replay")) == 2 and len(_lines(right, "anticipated")) == 2
    for plain, ahead in zip(_lines(right, "replay"), _lines(right, "anticipated"), strict=True):
        assert (ahead.get_ydata() < plain.get_ydata()).all()
        # what anticipation leaves is second order: four times the loss when tau doubles
        x, y = ahead.get_xdata(), ahead.get_ydata()
        slope = math.log(y[1] / y[0]) / math.log(x[1] / x[0])
        assert slope == pytest.approx(2.0, abs=0.1)
    assert right.get_yscale() == "log"


# --- keep_sphere: the least distance against the margin, the flights with and without it ---

LAG = FirstOrderLag(0.05)


def _least_distance_by_hand(s, margin, factor=10):
    """The least sampled distance of the anticipating law with ``margin``, flown ``factor``
    times finer than keep_sphere's output step (no refinement between samples)."""
    law = ReactiveGuidance(s, anticipate=True, margin=margin)
    traj = ccm_opt.simulate(s, guidance=law, dt=s.r_sphere / (500 * factor * s.speed))
    return float(np.min(np.linalg.norm(traj.position - np.asarray(s.obstacle.center), axis=1)))


@pytest.fixture(scope="module")
def keeping_figure():
    from ccm_opt.plots import plot_sphere_keeping

    models = {"lag": LAG, "ideal": ccm_opt.PointMass()}
    return plot_sphere_keeping(FAR, models, margins=(0.0, 1.0, 2.0))


def test_the_least_distances_are_the_flights_in_units_of_the_cut(keeping_figure):
    left = keeping_figure.axes[0]
    (line,) = _lines(left, "least_distance")
    (answer,) = _lines(left, "answer")
    s = FAR.replace(vehicle=ccm_opt.Vehicle(dynamics=LAG))
    r = s.r_sphere
    cut = r - _least_distance_by_hand(s, 0.0)
    assert 0.0 < cut < 0.1  # second order: the anticipating law cuts centimetres in
    margin = float(answer.get_xdata()[0]) * cut  # keep_sphere's, read back off the figure
    # d'(m) ~ 1: the margin that keeps the sphere is about the cut
    assert margin == pytest.approx(cut, rel=0.01)
    x, y = line.get_xdata(), line.get_ydata()
    np.testing.assert_allclose(x, [0.0, margin / cut, 2 * margin / cut], rtol=1e-3)
    for xi, yi in zip(x, y, strict=True):
        d = _least_distance_by_hand(s, xi * cut)
        assert yi * cut + r == pytest.approx(d, abs=1e-6 * r)
    assert abs(float(answer.get_ydata()[0])) * cut < 1e-6 * r  # the sphere kept
    assert answer.get_marker() == "*"
    (slope,) = _lines(left, "unit_slope")
    sx, sy = slope.get_xdata(), slope.get_ydata()
    np.testing.assert_allclose(sy, np.asarray(sx) - 1.0)  # through (0, -1), slope 1


def test_the_ideal_vehicle_is_named_as_kept_without_a_line(keeping_figure):
    left = keeping_figure.axes[0]
    (named,) = _lines(left, "kept_as_planned")
    assert named.get_label().startswith("ideal: kept as planned")
    assert len(_lines(left, "least_distance")) == len(_lines(left, "answer")) == 1


def test_the_right_panel_is_the_distance_flown_near_the_closest_approach(keeping_figure):
    right = keeping_figure.axes[1]
    (plain,) = _lines(right, "no_margin")
    (kept,) = _lines(right, "margin")
    s = FAR.replace(vehicle=ccm_opt.Vehicle(dynamics=LAG))
    r = s.r_sphere
    dt = r / (500 * s.speed)
    traj = ccm_opt.simulate(s, guidance=ReactiveGuidance(s, anticipate=True), dt=dt)
    dist = np.linalg.norm(traj.position - np.asarray(s.obstacle.center), axis=1)
    cut = -float(np.min(plain.get_ydata()))
    assert cut == pytest.approx(1.0, abs=1e-3)  # the dashed flight reaches -1 cut
    t0 = traj.t[np.argmin(dist)]
    near = np.abs(traj.t - t0) <= 0.5 * r / s.speed
    scale = r - float(dist.min())
    np.testing.assert_allclose(plain.get_xdata(), traj.t[near] - t0, atol=1e-9)
    np.testing.assert_allclose(plain.get_ydata(), (dist[near] - r) / scale, rtol=1e-3, atol=1e-3)
    assert float(np.min(kept.get_ydata())) * scale > -1e-6 * r  # with the margin: kept
    assert plain.get_linestyle() == "--" and kept.get_linestyle() == "-"


def test_a_vehicle_the_margin_cannot_help_is_marked_with_its_shortfall():
    # rolling at 1 rad/s the coordinated turn is still banking when Table 1's region 1
    # (5.87 g for 0.87 s) ends; its plan at 2.83 g (n_max 3) is beyond a_max from the start
    from ccm_opt.plots import plot_sphere_keeping

    turn = ccm_opt.CoordinatedTurn(roll_rate_max=1.0, load_factor_max=3.0)
    vehicle = ccm_opt.Vehicle(a_max=ccm_opt.G0 * math.sqrt(8.0), dynamics=turn)
    fig = plot_sphere_keeping(ccm_opt.thesis.scenario(1), [vehicle])
    (answer,) = _lines(fig.axes[0], "answer")
    (line,) = _lines(fig.axes[0], "least_distance")
    assert answer.get_marker() == "X" and "Cannot_Keep_Sphere" in line.get_label()
    assert "a_max 2.83 g" in line.get_label()
    assert float(answer.get_xdata()[0]) == 0.0 and float(answer.get_ydata()[0]) == -1.0


@pytest.mark.parametrize(
    ("scenario", "kwargs", "named"),
    [
        ("thesis-1", {"models": LAG}, "scenario"),
        (
            FAR.replace(obstacle=Obstacle([400, 0, 0], velocity=[-5, 0, 0])),
            {"models": LAG},
            "scenario",
        ),
        (FAR, {"models": []}, "models"),
        (FAR, {"models": ["lag"]}, "models"),
        (FAR, {"models": [AnglePointMass()]}, "models"),
        (FAR, {"models": LAG, "margins": []}, "margins"),
        (FAR, {"models": LAG, "margins": [0.0, -1.0]}, "margins"),
        (FAR, {"models": LAG, "margins": "x"}, "margins"),
        (FAR, {"models": LAG, "path": "figure.txt"}, "path"),
    ],
)
def test_plot_sphere_keeping_refuses_bad_input_before_flying(scenario, kwargs, named):
    from ccm_opt.plots import plot_sphere_keeping

    before = plt.get_fignums()
    with pytest.raises(InvalidParameterError) as err:
        plot_sphere_keeping(scenario, **kwargs)
    assert err.value.parameter == named
    assert plt.get_fignums() == before


# --- flown_direction: the measure against the plane angle, on the vehicle and the ideal ---

GRAVITY = ccm_opt.GravityPointMass(30.0, drag_coefficient=1e-3)
OFF_PATH = Scenario(
    [0, 0, 0],
    [30, 0, 0],
    Obstacle([300, 12, -6]),
    50.0,
    150.0,
    plane="3d",
    vehicle=ccm_opt.Vehicle(dynamics=GRAVITY),
)
# the obstacle 12 m right of the path and 6 m above it: turning straight away from it is the
# plane angle atan2(-12, -6), and the planes flown are those within 90 deg of it
AWAY = math.degrees(math.atan2(-12.0, -6.0))
TOL = {"abstol": 1e-12, "reltol": 1e-12}


@pytest.fixture(scope="module")
def direction_figure():
    from ccm_opt.plots import plot_flown_direction
    from ccm_opt.studies.flown_plane import flown_direction

    result = flown_direction(OFF_PATH, "duration", grid=8)
    return result, plot_flown_direction(OFF_PATH, result=result, angles=6)


def test_the_curves_are_the_replays_over_the_far_half_circle(direction_figure):
    _, fig = direction_figure
    top, bottom = fig.axes
    (vehicle,) = _lines(top, "vehicle")
    (ideal,) = _lines(top, "ideal")
    expected = AWAY - 90.0 + 180.0 * (np.arange(6) + 0.5) / 6
    np.testing.assert_allclose(vehicle.get_xdata(), expected, atol=1e-9)
    np.testing.assert_allclose(ideal.get_xdata(), expected, atol=1e-9)
    point_mass = OFF_PATH.replace(vehicle=ccm_opt.Vehicle())
    for x, f, f_ideal in zip(expected, vehicle.get_ydata(), ideal.get_ydata(), strict=True):
        a = math.radians(x)
        flown = ccm_opt.simulate(OFF_PATH.replace(avoidance=a), **TOL).metrics()
        assert f == pytest.approx(flown.maneuver_duration, rel=1e-12)
        still = ccm_opt.simulate(point_mass.replace(avoidance=a), **TOL).metrics()
        assert f_ideal == pytest.approx(still.maneuver_duration, rel=1e-12)
    (c_ideal,) = _lines(bottom, "ideal")
    # the ideal point mass flies the three arcs on the sphere: no clearance lost on any plane
    assert np.max(np.abs(c_ideal.get_ydata())) < 1e-6


def test_the_marks_are_the_result_and_the_fixed_choices_at_the_angles_flown(direction_figure):
    result, fig = direction_figure
    top, bottom = fig.axes
    (best,) = _lines(top, "flown_optimum")
    assert float(best.get_ydata()[0]) == result.value
    x_best = float(best.get_xdata()[0])
    assert math.remainder(math.radians(x_best) - result.angle, 2 * math.pi) == pytest.approx(0)
    assert AWAY - 90.0 <= x_best <= AWAY + 90.0
    (c_best,) = _lines(bottom, "flown_optimum")
    assert float(c_best.get_ydata()[0]) == result.clearance
    (ideal,) = _lines(top, "ideal_optimum")
    assert float(ideal.get_ydata()[0]) == result.choices["ideal"]
    (choices,) = _lines(top, "choices")
    # off the path theta and theta + pi fly the same maneuver, to the obstacle's far side
    # (down and left of it): up flies as down (-180 deg here), right as left (-90 deg)
    np.testing.assert_allclose(
        choices.get_xdata(), [-180.0, -90.0, -180.0, -90.0, AWAY], atol=1e-6
    )
    np.testing.assert_array_equal(
        choices.get_ydata(), [result.choices[k] for k in ("up", "right", "down", "left", "away")]
    )
    names = sorted(t.get_text() for t in top.texts)
    assert names == ["away", "right = left", "up = down"]
    # the ideal optimum off the path turns straight away from the offset (optimal_direction)
    assert float(ideal.get_xdata()[0]) == pytest.approx(AWAY, abs=1e-4)


def test_the_ideal_point_mass_mark_is_its_own_replay(direction_figure):
    result, fig = direction_figure
    (mark,) = _lines(fig.axes[0], "ideal_optimum_point_mass")
    flown = ccm_opt.simulate(
        OFF_PATH.replace(vehicle=ccm_opt.Vehicle(), avoidance=result.ideal.angle), **TOL
    )
    assert float(mark.get_ydata()[0]) == pytest.approx(
        flown.metrics().maneuver_duration, rel=1e-12
    )
    # and it is optimal_direction's value of the ideal geometry, by another method
    assert float(mark.get_ydata()[0]) == pytest.approx(result.ideal.value, rel=1e-6)


@pytest.mark.parametrize(
    ("args", "kwargs", "named"),
    [
        (("x",), {}, "scenario"),
        ((FAR,), {}, "scenario"),
        ((OFF_PATH, "comfort"), {}, "measure"),
        ((OFF_PATH,), {"result": "no"}, "result"),
        ((OFF_PATH,), {"angles": 3}, "angles"),
        ((OFF_PATH,), {"guidance": None}, "guidance"),
        ((OFF_PATH,), {"form": "thesis"}, "form"),
        ((OFF_PATH,), {"path": "figure.txt"}, "path"),
    ],
)
def test_plot_flown_direction_refuses_bad_input_before_flying(args, kwargs, named):
    from ccm_opt.plots import plot_flown_direction

    before = plt.get_fignums()
    with pytest.raises(InvalidParameterError) as err:
        plot_flown_direction(*args, **kwargs)
    assert err.value.parameter == named
    assert plt.get_fignums() == before


def test_a_result_of_another_measure_is_refused(direction_figure):
    from ccm_opt.plots import plot_flown_direction

    result, _ = direction_figure
    with pytest.raises(InvalidParameterError) as err:
        plot_flown_direction(OFF_PATH, "lateral_energy", result=result)
    assert err.value.parameter == "result"


@pytest.mark.parametrize("name", ["sphere_keeping", "flown_direction"])
def test_the_new_figures_of_the_set_build(name):
    builder, description = FIGURES[name]
    fig = builder()
    gids = {ln.get_gid() for ax in fig.axes for ln in ax.get_lines()}
    assert ("answer" if name == "sphere_keeping" else "flown_optimum") in gids
    assert description
