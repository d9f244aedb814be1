"""The optimal trajectory is the answer of one problem, whatever its initial guess.

The clearance margin (the dip of the path between clearance samples) is sized on the
solution and the problem solved again until the two agree; these tests check the margin's
bound against brute-force dense sampling of curves of bounded curvature, the fixed point on
the returned path, and that the energy no longer depends on the warm start or on the CCM
radius that shapes the CCM guess.
"""

import inspect
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import ccm_opt
from ccm_opt import InvalidParameterError, Obstacle, Scenario, Vehicle
from ccm_opt.ocp import driver, margin
from ccm_opt.ocp.driver import MARGIN_RTOL, clearance_margin, optimal_avoidance
from ccm_opt.studies.thesis import study_scenario

SAMPLES = inspect.signature(optimal_avoidance).parameters["clearance_samples"].default

TABLE5_DD = (200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0, 900.0, 1000.0)
AGREE = 2e-4  # the issue's 0.02 %


def random_curves(rng, n, ds, kappa, rho, pieces=4, steps=400):
    """``n`` planar curves of length ``ds`` and curvature in [-kappa, kappa] (piecewise
    constant over ``pieces`` arcs), each starting at distance ``rho`` from the origin in a
    random direction; sampled exactly at ``steps + 1`` points (an arc's chord over each step).
    Returns the points (n, steps + 1, 2)."""
    k = rng.uniform(-kappa, kappa, (n, pieces))
    # a third of the curves at the extremes: arcs bending fully one way
    k[: n // 3] = kappa * np.sign(rng.uniform(-1, 1, (n // 3, 1)))
    k_step = np.repeat(k, steps // pieces, axis=1)
    h = ds / steps
    theta0 = rng.uniform(0, 2 * np.pi, (n, 1))
    start = rho * np.concatenate([np.cos(theta0), np.sin(theta0)], axis=1)
    phi0 = rng.uniform(0, 2 * np.pi, (n, 1))
    phi = phi0 + np.concatenate([np.zeros((n, 1)), np.cumsum(k_step * h, axis=1)], axis=1)
    mid = 0.5 * (phi[:, 1:] + phi[:, :-1])
    chord = h * np.sinc(k_step * h / (2 * np.pi))  # 2 sin(k h / 2) / k, exact for an arc
    steps_xy = np.stack([chord * np.cos(mid), chord * np.sin(mid)], axis=2)
    return start[:, None, :] + np.concatenate(
        [np.zeros((n, 1, 2)), np.cumsum(steps_xy, axis=1)], axis=1
    )


@pytest.mark.parametrize(
    ("spacing", "slope", "kappa", "radius"),
    [
        (2.5, 0.0, 0.0, 50.0),
        (2.5, 0.4, 49.03 / 75**2, 50.0),
        (6.25, 0.3, 0.01, 50.0),
        (1.0, 1.0, 0.05, 10.0),
        (3.0, 0.0, 0.02, 4.0),
    ],
)
def test_margin_bound_holds_on_dense_samples_of_bounded_curvature_curves(
    spacing, slope, kappa, radius
):
    """Brute force: every curve of length <= ds and curvature <= kappa whose two ends keep
    ``radius + m`` from the center stays outside ``radius`` in between."""
    m = clearance_margin(spacing, slope, kappa, radius)
    ds = spacing * math.sqrt(1 + slope**2)
    rho = radius + m
    rng = np.random.default_rng(12)
    pts = random_curves(rng, 6000, ds, kappa, rho)
    d = np.linalg.norm(pts, axis=2)
    ends_out = d[:, -1] >= rho  # the second sample is outside rho too
    assert ends_out.sum() > 1000
    dip = rho - d[ends_out].min(axis=1)
    assert dip.max() <= m + 1e-12
    # the bound is nearly tight: it takes the sphere's curvature as 1 / (rho - ds / 2), not
    # 1 / rho, and random curves come within 0.8 of the worst one
    assert dip.max() >= 0.8 * (1 - ds / (2 * radius)) * m
    # and the former bound, kappa ds**2 / 8 (the sphere's own curvature left out), is not one
    assert dip.max() > kappa * ds**2 / 8


def test_margin_for_a_straight_line_is_the_chord_dip_to_first_order():
    # two samples ds apart at rho, the line between: closest rho - sqrt(rho**2 - ds**2 / 4)
    for radius, ds in ((50.0, 2.5), (50.0, 6.25), (10.0, 1.0)):
        m = clearance_margin(ds, 0.0, 0.0, radius)
        rho = radius + m
        chord_dip = rho - math.sqrt(rho**2 - ds**2 / 4)
        assert chord_dip <= m <= chord_dip * (1 + 2 * ds / radius)


def test_margin_solves_its_own_condition():
    # m = (1 / (R + m - ds / 2) + kappa) ds**2 / 8, root-found independently
    for spacing, slope, kappa, radius in ((2.5, 0.3, 0.0087, 50.0), (4.0, 0.0, 0.0, 1.0)):
        ds = spacing * math.sqrt(1 + slope**2)

        def excess(m, ds=ds, kappa=kappa, radius=radius):
            return m - (1 / (radius + m - ds / 2) + kappa) * ds**2 / 8

        root = brentq(excess, ds / 2 - radius + 1e-12, 10 * ds, xtol=1e-15)
        assert clearance_margin(spacing, slope, kappa, radius) == pytest.approx(root, rel=1e-12)


@pytest.mark.parametrize(
    ("name", "args"),
    [
        ("spacing", (0.0, 0.1, 0.01, 50.0)),
        ("slope", (1.0, -0.1, 0.01, 50.0)),
        ("curvature", (1.0, 0.1, math.nan, 50.0)),
        ("radius", (1.0, 0.1, 0.01, -1.0)),
    ],
)
def test_margin_bad_input(name, args):
    with pytest.raises(InvalidParameterError, match=name):
        clearance_margin(*args)


@pytest.fixture(scope="module")
def table5_400():
    return study_scenario(75.0, 400.0)


def local_path(best):
    """The maneuver's positions, along-track slopes and curvatures from the FlightPath."""
    traj, plan = best.trajectory, best.ccm.plan
    inside = (traj.region >= 1) & (traj.region <= 3)
    frame = np.vstack([plan.tangent, plan.avoid_direction, plan.normal])
    vel = traj.velocity[inside] @ frame.T
    slope = np.linalg.norm(vel[:, 1:], axis=1) / vel[:, 0]
    kappa = traj.a_lat[inside] / best.ccm.scenario.speed**2
    return traj.position[inside], slope, kappa


def test_margin_is_a_fixed_point_on_the_returned_path(table5_400):
    best = optimal_avoidance(table5_400, clearance_samples=SAMPLES)
    assert best.feasible and best.solves >= 1
    assert best.margin_needed <= best.margin <= best.margin_needed * (1 + MARGIN_RTOL)
    # the margin the path needs, read off the FlightPath (velocities and accelerations, not
    # the transcription) and solved for independently
    _, slope, kappa = local_path(best)
    length = 2 * 400.0  # detection to rejoin: 2 dd along the track
    spacing = length / best.n_intervals / SAMPLES
    ds = spacing * math.sqrt(1 + slope.max() ** 2)
    r_obs = table5_400.obstacle.radius

    def excess(m):
        return m - (1 / (r_obs + m - ds / 2) + kappa.max()) * ds**2 / 8

    need = brentq(excess, ds / 2 - r_obs + 1e-12, 10 * ds, xtol=1e-14)
    assert need == pytest.approx(best.margin_needed, rel=1e-3)
    # the path keeps the margin's promise: outside the obstacle on dense samples and re-flown
    assert best.clearance >= 0 and best.resimulated_min_distance >= r_obs


@pytest.mark.parametrize(("n_intervals", "samples"), [(41, 7), (41, 3)])
def test_contact_between_clearance_samples_stays_clear(table5_400, n_intervals, samples):
    """With an odd mesh the closest approach falls between two clearance samples, where the
    former margin let the path into the obstacle (by 14 mm and 78 mm from the cold start)."""
    r_obs = table5_400.obstacle.radius
    for warm_start in ("cold", "ccm"):
        best = optimal_avoidance(
            table5_400, n_intervals=n_intervals, clearance_samples=samples, warm_start=warm_start
        )
        assert best.feasible, best.detail
        assert best.clearance >= 0 and best.resimulated_min_distance >= r_obs


@pytest.fixture(scope="module")
def guesses_400():
    """The issue's scenario with each warm start and CCM radius (209.39 m is the thesis's)."""
    out = {}
    for r_sphere in (100.0, 209.39, 300.0):
        scenario = study_scenario(75.0, 400.0, r_sphere=r_sphere)
        for warm_start in ("ccm", "cold"):
            out[warm_start, r_sphere] = optimal_avoidance(scenario, warm_start=warm_start)
    return out


def test_energy_is_independent_of_warm_start_and_ccm_radius(guesses_400):
    energies = np.array([best.energy for best in guesses_400.values()])
    assert all(best.feasible for best in guesses_400.values())
    assert (energies.max() - energies.min()) / energies.min() < AGREE
    # the radius only shapes the CCM guess: the track, obstacle and limits are the same
    lengths = {round(b.ccm.plan.detection_point[0], 9) for b in guesses_400.values()}
    assert lengths == {700.0}


def test_the_thesis_radius_is_the_one_in_the_issue():
    flown = ccm_opt.resolve_radius(study_scenario(75.0, 400.0))
    assert flown.r_sphere == pytest.approx(209.39, abs=0.005)


@pytest.fixture(scope="module")
def table5_grid():
    out = {}
    for dd in TABLE5_DD:
        scenario = study_scenario(75.0, dd)
        ccm = ccm_opt.simulate(scenario)
        for warm_start in ("ccm", "cold"):
            out[dd, warm_start] = optimal_avoidance(scenario, warm_start=warm_start, ccm=ccm)
    return out


@pytest.mark.parametrize("dd", TABLE5_DD)
def test_table5_warm_starts_agree(table5_grid, dd):
    warm, cold = table5_grid[dd, "ccm"], table5_grid[dd, "cold"]
    assert warm.feasible and cold.feasible
    assert abs(warm.energy - cold.energy) / cold.energy < AGREE
    for best in (warm, cold):
        assert best.margin_needed <= best.margin <= best.margin_needed * (1 + MARGIN_RTOL)


def test_default_start_does_not_lose_to_the_other(table5_grid):
    default = inspect.signature(optimal_avoidance).parameters["warm_start"].default
    other = {"cold": "ccm", "ccm": "cold"}[default]
    ours = sum(table5_grid[dd, default].iterations for dd in TABLE5_DD)
    theirs = sum(table5_grid[dd, other].iterations for dd in TABLE5_DD)
    assert ours <= theirs
    for dd in TABLE5_DD:  # nor on energy, beyond the agreement of the two
        mine, alt = table5_grid[dd, default].energy, table5_grid[dd, other].energy
        assert mine <= alt * (1 + AGREE)


def test_an_inconsistent_margin_is_reported(monkeypatch, table5_400):
    # one solve from the CCM path leaves the margin of the guess, not of the solution
    monkeypatch.setattr(margin, "MARGIN_SOLVES", 1)  # where the fixed point reads it
    best = optimal_avoidance(table5_400.replace(r_sphere=300.0), warm_start="ccm")
    assert best.solves == 1
    assert not best.margin_needed <= best.margin <= best.margin_needed * (1 + MARGIN_RTOL)
    assert best.status == "Margin_Not_Converged" and not best.feasible
    assert "MARGIN_RTOL" in best.detail and best.trajectory is not None
    assert best.status in driver.STATUSES


def test_a_point_obstacle_needs_no_margin():
    # radius 0: every path keeps d >= 0, so no margin, and the optimum flies straight on
    assert clearance_margin(3.0, 0.5, 0.02, 0.0) == 0.0
    s = Scenario(
        [0, 0, 0],
        [75, 0, 0],
        Obstacle([700, 0, 0], 0.0),
        120.0,
        300.0,
        vehicle=Vehicle(a_max=5 * ccm_opt.G0),
    )
    best = optimal_avoidance(s)
    assert best.feasible, best.detail
    assert best.margin == 0.0 and best.energy == pytest.approx(0.0, abs=1e-9)
