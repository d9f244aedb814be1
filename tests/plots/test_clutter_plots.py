"""Figures of a flight through a field: what plot_field draws is where the flight and the
obstacles were (closed forms and brute force on the samples), and plot_field_study draws the
rates and medians of its table."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.patches import Circle, Wedge

import ccm_opt
from ccm_opt import G0, Obstacle, Scenario
from ccm_opt.errors import InvalidParameterError
from ccm_opt.plots import field_footprints, plot_field, plot_field_study
from ccm_opt.plots.style import REGION_COLORS
from ccm_opt.sim.obstacles import is_moving
from ccm_opt.sim.sensors import Sensor
from ccm_opt.sim.vehicles import Vehicle

PNG = b"\x89PNG\r\n\x1a\n"
R_SPHERE, DD = 50.0, 150.0
SENSOR = Sensor(range=110.0, field_of_view=90.0, rate=5.0)
PAIR = (1, 2)  # the two obstacles whose spheres overlap


def _field() -> Scenario:
    """Flying North: one obstacle on the line, an overlapping pair across it, a crossing
    intruder, a pop-up obstacle, one far off the line."""
    return Scenario(
        [0, 0, 0],
        [30, 0, 0],
        obstacles=[
            Obstacle([400, 10, 0], 5.0),
            Obstacle([800, -30, 0], 5.0),
            Obstacle([800, 30, 0], 5.0),
            Obstacle([1200, -360, 0], 5.0, velocity=[0, 10, 0]),
            Obstacle([1500, -10, 0], 5.0, pop_up_time=46.0),
            Obstacle([600, 250, 0], 5.0),  # never within dd of the flight: never seen
        ],
        r_sphere=R_SPHERE,
        detection_distance=DD,
        vehicle=Vehicle(a_max=5 * G0),
        name="test field",
    )


@pytest.fixture(scope="module")
def perfect():
    return ccm_opt.simulate(_field(), t_final=70.0)


@pytest.fixture(scope="module")
def sensed():
    return ccm_opt.simulate(_field(), sensor=SENSOR, t_final=70.0)


@pytest.fixture(scope="module")
def drawn(perfect, sensed):
    figs = {"perfect": plot_field(perfect), "sensed": plot_field(sensed)}
    yield figs
    for fig in figs.values():
        plt.close(fig)


def _patches(ax, gid, kind=None):
    return [p for p in ax.patches if p.get_gid() == gid and (kind is None or isinstance(p, kind))]


def _plan(fig):
    return fig.axes[0]


def _closest_sample(traj, obstacle) -> int:
    """Brute force: the sample nearest the obstacle where it is then."""
    gaps = np.linalg.norm(traj.position - obstacle.position(traj.t), axis=1)
    return int(np.argmin(gaps))


def test_the_field_flights_are_what_the_figures_show(perfect, sensed):
    # the premises of the tests below: both flights fine, the pair avoided as one sphere
    assert perfect.status == "ok" and sensed.status == "ok"
    for traj in (perfect, sensed):
        assert any(tuple(m.threats) == PAIR for m in traj.maneuvers)


@pytest.mark.parametrize("which", ["perfect", "sensed"])
def test_the_path_is_the_flown_samples_by_region(which, drawn, perfect, sensed):
    traj = {"perfect": perfect, "sensed": sensed}[which]
    lines = [ln for ln in _plan(drawn[which]).get_lines() if ln.get_gid() == "path"]
    assert len(lines) == len(np.unique(traj.region))
    covered = np.zeros(len(traj.t), dtype=bool)
    for line in lines:
        x, y = (np.asarray(v, dtype=float) for v in line.get_data())
        region = int(traj.region[np.flatnonzero(~np.isnan(x))[0]])
        mask = traj.region == region
        np.testing.assert_array_equal(np.isnan(x), ~mask)
        np.testing.assert_array_equal(x[mask], traj.position[mask, 1])  # East to the right
        np.testing.assert_array_equal(y[mask], traj.position[mask, 0])  # North up
        assert matplotlib.colors.to_hex(line.get_color()) == REGION_COLORS[region]
        covered |= mask
    assert covered.all()
    assert _plan(drawn[which]).get_xlabel() == "East [m]"


def test_every_obstacle_is_drawn_where_it_is_at_its_closest_approach(drawn, perfect):
    ax = _plan(drawn["perfect"])
    spheres = _patches(ax, "avoidance", Circle)
    bodies = _patches(ax, "obstacle", Circle)
    obstacles = perfect.scenario.obstacles
    assert len(spheres) == len(bodies) == len(obstacles)
    assert len([p for p in ax.patches if isinstance(p, Circle)]) >= 2 * len(obstacles)
    table = perfect.obstacle_metrics()
    for k, ob in enumerate(obstacles):
        when = 0.0
        if is_moving(ob):  # the closest approach, between the samples beside the closest one
            j = _closest_sample(perfect, ob)
            when = float(table.loc[k, "min_distance_time"])
            assert perfect.t[max(j - 1, 0)] <= when <= perfect.t[min(j + 1, len(perfect.t) - 1)]
        north, east, _ = ob.position(when)
        np.testing.assert_allclose(spheres[k].center, (east, north), atol=1e-9)
        np.testing.assert_allclose(bodies[k].center, (east, north), atol=1e-9)
        assert spheres[k].radius == pytest.approx(R_SPHERE)  # nothing re-sized here
        assert bodies[k].radius == pytest.approx(ob.radius)
        assert spheres[k].get_linestyle() == "--"
    labels = [t.get_text() for t in ax.texts if t.get_gid() == "label"]
    assert [s.split()[0] for s in labels] == [str(k) for k in range(len(obstacles))]
    assert "pop-up 46 s" in labels[4]


def test_moving_and_pop_up_obstacles_are_marked(drawn, perfect):
    ax = _plan(drawn["perfect"])
    tracks = [ln for ln in ax.get_lines() if ln.get_gid() == "track"]
    assert len(tracks) == 1  # obstacle 3 only
    x, y = tracks[0].get_data()
    np.testing.assert_allclose(x, -360 + 10 * np.linspace(0.0, perfect.t[-1], len(x)))
    np.testing.assert_allclose(y, 1200.0)
    (arrow,) = [a for a in ax.texts if a.get_gid() == "velocity"]
    head, tail = np.asarray(arrow.xy), np.asarray(arrow.xyann)
    np.testing.assert_allclose(head - tail, [10 * DD / 30.0, 0.0], atol=1e-9)  # u dd / V
    (hatched,) = _patches(ax, "pop-up")
    assert hatched.get_hatch() and hatched.center == pytest.approx((-10.0, 1500.0))


def test_the_pair_is_drawn_with_its_enclosing_sphere(drawn):
    # two spheres of r_sphere with centres 60 m apart: enclosed by the sphere on their
    # midpoint of radius 30 + r_sphere
    for fig in drawn.values():
        (sphere,) = _patches(_plan(fig), "enclosing", Circle)
        assert sphere.center == pytest.approx((0.0, 800.0))
        assert sphere.radius == pytest.approx(30.0 + R_SPHERE)


def test_perfect_footprints_are_dd_circles_around_the_detections(drawn, perfect):
    prints = _patches(_plan(drawn["perfect"]), "footprint", Wedge)
    detected = [e for e in perfect.encounters if e.detected]
    assert len(prints) == len(detected) == 5  # all but the one far off the line
    for wedge, e in zip(prints, sorted(detected, key=lambda e: e.detection_time), strict=True):
        assert wedge.r == pytest.approx(DD) and wedge.theta2 - wedge.theta1 == pytest.approx(360)
        j = int(np.searchsorted(perfect.t, e.detection_time, side="right")) - 1
        north, east, _ = perfect.position[j]
        assert wedge.center == pytest.approx((east, north))
        # the perfect sensor reports at dd (to the sample step: V dt = 0.3 m)
        where = perfect.scenario.obstacles[e.index].position(e.detection_time)
        assert np.linalg.norm(where - perfect.position[j]) == pytest.approx(DD, abs=0.31)


def test_sensor_footprints_are_sectors_about_the_velocity(drawn, sensed):
    prints = _patches(_plan(drawn["sensed"]), "footprint", Wedge)
    detected = sorted((e for e in sensed.encounters if e.detected), key=lambda e: e.detection_time)
    assert len(prints) == len(detected)
    markers = [ln for ln in _plan(drawn["sensed"]).get_lines() if ln.get_gid() == "detection"]
    assert len(markers[0].get_xdata()) == len(detected)
    for wedge, e in zip(prints, detected, strict=True):
        j = int(np.searchsorted(sensed.t, e.detection_time, side="right")) - 1
        v = sensed.velocity[j]
        heading = math.degrees(math.atan2(v[0], v[1]))  # from East towards North
        assert wedge.r == 110.0
        assert 0.5 * (wedge.theta1 + wedge.theta2) == pytest.approx(heading)
        assert wedge.theta2 - wedge.theta1 == pytest.approx(90.0)
        # what was detected lies in the sector drawn
        rel = sensed.scenario.obstacles[e.index].position(e.detection_time) - sensed.position[j]
        bearing = math.degrees(math.atan2(rel[0], rel[1]))
        assert np.linalg.norm(rel) <= 110.0 + 1e-6
        assert abs((bearing - heading + 180) % 360 - 180) <= 45.0 + 1e-6


def test_footprints_can_be_left_out(perfect):
    fig = plot_field(perfect, footprints=False)
    assert _patches(_plan(fig), "footprint") == []
    assert _patches(_plan(fig), "avoidance")  # the rest is drawn
    plt.close(fig)


def test_the_clearance_is_the_distance_minus_the_radius_in_force(drawn, perfect):
    ax = drawn["perfect"].axes[1]
    lines = [ln for ln in ax.get_lines() if ln.get_gid() == "clearance"]
    assert len(lines) == perfect.scenario.obstacle_count
    for line, ob in zip(lines, perfect.scenario.obstacles, strict=True):
        t, gap = (np.asarray(v, dtype=float) for v in line.get_data())
        brute = np.linalg.norm(perfect.position - ob.position(perfect.t), axis=1) - R_SPHERE
        if ob.pop_up_time is not None:
            assert np.isnan(gap[t < ob.pop_up_time]).all()
            keep = t >= ob.pop_up_time
            t, gap, brute = t[keep], gap[keep], brute[keep]
        np.testing.assert_allclose(gap, brute, atol=1e-9)
    assert any(ln.get_ydata()[0] == 0.0 for ln in ax.get_lines())  # the zero line
    assert "[m]" in ax.get_ylabel() and ax.get_xlabel() == "time [s]"


def test_the_figures_are_saved_and_drawn_into_given_axes(perfect, tmp_path):
    target = tmp_path / "field.png"
    fig = plot_field(perfect, path=target)
    assert target.read_bytes()[:8] == PNG and len(fig.axes) == 2
    plt.close(fig)
    ax = plt.figure().gca()
    assert plot_field(perfect, ax=ax) is ax.figure and len(ax.figure.axes) == 1
    assert _patches(ax, "avoidance")
    plt.close(ax.figure)


def test_the_footprints_of_a_single_obstacle_flight():
    traj = ccm_opt.simulate(ccm_opt.thesis.scenario(1))
    (fp,) = field_footprints(traj)
    north, east, _ = traj.plan.detection_point
    assert fp["center"] == pytest.approx((east, north), abs=1e-9)
    assert (fp["range"], fp["field_of_view"]) == (traj.scenario.detection_distance, 360.0)


def test_trajectory_plot_draws_the_field_for_several_obstacles(perfect):
    fig = perfect.plot()
    assert [ln.get_gid() for ln in fig.axes[1].get_lines()].count("clearance") == 6
    plt.close(fig)
    single = ccm_opt.simulate(ccm_opt.thesis.scenario(1)).plot()
    assert len(single.axes) == 5  # the replay: trajectory and four time histories
    plt.close(single)


@pytest.mark.parametrize("bad", ["trajectory", 3.0, None])
def test_plot_field_refuses_what_is_not_a_trajectory(bad):
    with pytest.raises(InvalidParameterError) as err:
        plot_field(bad)
    assert err.value.parameter == "trajectory"
    with pytest.raises(InvalidParameterError) as err:
        field_footprints(bad)
    assert err.value.parameter == "trajectory"


def test_plot_field_refuses_a_non_boolean_footprints(perfect):
    with pytest.raises(InvalidParameterError) as err:
        plot_field(perfect, footprints="yes")
    assert err.value.parameter == "footprints"


def _study_table() -> pd.DataFrame:
    rows = []
    rng = np.random.default_rng(1)
    for kind in ("static", "moving"):
        for sensor_range in (None, 120.0, 80.0):
            for density in (2.0, 4.0, 8.0):
                for seed in range(5):
                    ok = bool(rng.random() < 0.9 - 0.05 * density)
                    rows.append(
                        {
                            "density": density,
                            "kind": kind,
                            "sensor_range": sensor_range,
                            "seed": seed,
                            "succeeded": ok,
                            "energy": float(rng.uniform(100, 900)),
                        }
                    )
    table = pd.DataFrame(rows)
    # a density where no flight succeeded has no energy
    table.loc[(table["kind"] == "moving") & (table["density"] == 8.0), "succeeded"] = False
    return table


def test_plot_field_study_draws_the_rates_and_medians(tmp_path):
    table = _study_table()
    fig = plot_field_study(table, path=tmp_path / "study.png")
    assert (tmp_path / "study.png").read_bytes()[:8] == PNG
    rate_ax, energy_ax = fig.axes
    rates = {ln.get_label(): ln for ln in rate_ax.get_lines()}
    energies = {ln.get_label(): ln for ln in energy_ax.get_lines()}
    names = {"perfect sensor": None, "sensor range 120 m": 120.0, "sensor range 80 m": 80.0}
    assert set(rates) == {f"{k}, {s}" for k in ("static", "moving") for s in names}
    for label, line in rates.items():
        kind, sensor = label.split(", ")
        for x, y, e in zip(
            line.get_xdata(), line.get_ydata(), energies[label].get_ydata(), strict=True
        ):
            flights = [
                r
                for r in table.itertuples()
                if r.kind == kind
                and r.density == x
                and (
                    pd.isna(r.sensor_range)
                    if names[sensor] is None
                    else r.sensor_range == names[sensor]
                )
            ]
            good = sorted(r.energy for r in flights if r.succeeded)
            assert y == pytest.approx(100.0 * len(good) / len(flights))
            if good:
                assert e == pytest.approx(np.median(good))
            else:
                assert math.isnan(e)
    assert "[" in rate_ax.get_xlabel() and "[%]" in rate_ax.get_ylabel()
    plt.close(fig)


def test_plot_field_study_reads_nan_zero_and_inf_as_the_perfect_sensor():
    table = pd.DataFrame(
        {
            "density": [2.0] * 4,
            "kind": ["static"] * 4,
            "sensor_range": [np.nan, 0.0, math.inf, None],
            "succeeded": [True, False, True, True],
            "energy": [1.0, 2.0, 3.0, 5.0],
        }
    )
    fig = plot_field_study(table)
    (line,) = fig.axes[0].get_lines()
    assert line.get_label() == "static, perfect sensor"
    assert line.get_ydata().tolist() == [75.0]
    assert fig.axes[1].get_lines()[0].get_ydata().tolist() == [3.0]
    plt.close(fig)


_COLUMNS = ["density", "kind", "sensor_range", "succeeded", "energy"]
_ROW = {
    "density": [1.0],
    "kind": ["static"],
    "sensor_range": [None],
    "succeeded": [True],
    "energy": [1.0],
}


@pytest.mark.parametrize(
    ("table", "named"),
    [
        (pd.DataFrame(_ROW).drop(columns="energy"), "energy"),
        (pd.DataFrame(_ROW).drop(columns="density"), "density"),
        (_ROW, "DataFrame"),
        (pd.DataFrame(columns=_COLUMNS), "at least one"),
    ],
)
def test_plot_field_study_refuses_a_table_without_its_columns(table, named):
    with pytest.raises(InvalidParameterError, match=named) as err:
        plot_field_study(table)
    assert err.value.parameter == "table"
