"""The optimal avoidance trajectory: never above CCM, clear of the obstacle, back on the line."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import ccm_opt
from ccm_opt import InvalidParameterError, Obstacle, Scenario, Vehicle
from ccm_opt.ocp.driver import (
    GAP_RTOL,
    MAX_REFINEMENTS,
    compare_with_optimal,
    extrapolated_optimum,
    optimal_avoidance,
)
from ccm_opt.ocp.transcription import build_ocp

G0 = ccm_opt.G0


def encounter(
    dd=300.0,
    speed=75.0,
    r_obs=50.0,
    a_max_g=5.0,
    offset=0.0,
    heading=0.0,
    plane="horizontal",
    r_sphere="optimal",
    objective="thesis",
):
    """An encounter ahead of the start, the obstacle ``offset`` to the right of the path."""
    direction = np.array([math.cos(heading), math.sin(heading), 0.0])
    right = np.array([-math.sin(heading), math.cos(heading), 0.0])
    center = (dd + 400.0) * direction + offset * right
    if plane == "vertical":
        direction, center = np.array([1.0, 0.0, 0.0]), np.array([dd + 400.0, 0.0, -offset])
    return Scenario(
        [0, 0, 0],
        speed * direction,
        Obstacle(center, r_obs),
        r_sphere,
        dd,
        plane=plane,
        vehicle=Vehicle(a_max=a_max_g * G0),
        objective=objective,
    )


@pytest.fixture(scope="module")
def table5_300():
    scenario = encounter()
    return scenario, optimal_avoidance(scenario)


def ccm_energies(scenario):
    out = {}
    for objective in ("thesis", "energy"):
        flown = ccm_opt.simulate(scenario.replace(r_sphere="optimal", objective=objective))
        out[objective] = flown.metrics().energy
    return out


def check_invariants(scenario, best):
    """The issue's required behavior, on one solution."""
    assert best.feasible, best.status
    energies = ccm_energies(scenario)
    # (a CCM variant that needs no maneuver flies straight: 0, and so may the optimum)
    assert best.energy <= min(energies.values()) + 1e-9 * max(energies.values())
    r_obs = scenario.obstacle.radius
    # clearance at every collocation point (the nodes of the maneuver's samples)
    traj = best.trajectory
    inside = (traj.region >= 1) & (traj.region <= 3)
    dist = np.linalg.norm(traj.position[inside] - np.asarray(scenario.obstacle.center), axis=1)
    assert dist.min() >= r_obs
    # and between them, re-flown by an integrator (to 1e-3 m)
    assert best.resimulated_min_distance >= r_obs - 1e-3
    # end state: on the commanded line with the commanded direction (to 1e-6)
    m = traj.metrics()
    assert m.rejoin_offset <= 1e-6 and m.rejoin_heading_error <= 1e-6
    # the integrator re-flight ends there too (to its tolerance, far below a metre)
    assert best.rejoin_error <= 1e-4 and best.rejoin_heading_error <= 1e-6
    assert best.peak_a_lat <= scenario.vehicle.a_max * (1 + 1e-6)


def test_table5_encounter(table5_300):
    scenario, best = table5_300
    check_invariants(scenario, best)
    # the CCM spends several times the optimum's energy (about 10x at the thesis radius)
    assert ccm_energies(scenario)["thesis"] > 5 * best.energy


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    dd=st.floats(200.0, 800.0),
    speed=st.floats(30.0, 80.0),
    r_obs=st.floats(10.0, 80.0),
    offset_frac=st.floats(0.0, 0.6),
    heading=st.floats(-math.pi, math.pi),
)
def test_random_planar_encounters(dd, speed, r_obs, offset_frac, heading):
    sized = [
        ccm_opt.optimize_radius(speed, dd, r_obs, 8.0 * G0, objective=objective)
        for objective in ("thesis", "energy")
    ]
    # a radius on the obstacle bound is the obstacle's surface, which no scenario can fly
    assume(all(s.feasible and s.multipliers.obstacle == 0.0 for s in sized))
    rs = sized[0].r_sphere
    scenario = encounter(
        dd=dd, speed=speed, r_obs=r_obs, heading=heading, a_max_g=8.0, offset=offset_frac * rs
    )
    check_invariants(scenario, optimal_avoidance(scenario))


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(dd=st.floats(250.0, 600.0), offset_frac=st.floats(0.0, 0.5))
def test_random_3d_encounters(dd, offset_frac):
    rs = ccm_opt.resolve_radius(encounter(dd=dd, plane="vertical")).r_sphere
    scenario = encounter(dd=dd, plane="vertical", offset=offset_frac * rs)
    best = optimal_avoidance(scenario, space="3d")
    check_invariants(scenario, best)
    plane = optimal_avoidance(scenario, space="plane")
    assert best.energy <= plane.energy * (1 + 1e-6) + 1e-6  # 3D can only do better


def test_mesh_refinement_changes_energy_by_less_than_half_a_percent(table5_300):
    scenario, best = table5_300
    fine = optimal_avoidance(scenario, n_intervals=2 * best.n_intervals)
    assert abs(fine.energy - best.energy) / best.energy < 0.005


def test_cold_and_warm_starts_find_the_same_path(table5_300):
    scenario, cold = table5_300
    warm = optimal_avoidance(scenario, warm_start="ccm")
    assert warm.feasible and cold.warm_start == "cold" and warm.warm_start == "ccm"
    assert abs(cold.energy - warm.energy) / cold.energy < 2e-4  # the 0.02 %


def test_energy_integral_matches_a_quadrature_of_the_trajectory(table5_300):
    _, best = table5_300
    traj = best.trajectory
    inside = (traj.region >= 1) & (traj.region <= 3)
    quad = np.trapezoid(traj.a_lat[inside] ** 2, traj.t[inside])
    assert quad == pytest.approx(best.energy, rel=1e-3)


def test_symmetric_on_path_solution_has_three_regions(table5_300):
    _, best = table5_300
    names = [e.name for e in best.trajectory.events]
    assert names == ["detection", "inflection", "inflection", "commanded line regained"]
    # an obstacle on the path: the optimum is symmetric about the closest approach
    traj = best.trajectory
    t1, t4 = traj.event_time(1), traj.event_time(4)
    assert traj.metrics().min_distance_time == pytest.approx(0.5 * (t1 + t4), abs=0.05)


def test_duration_bound_is_respected_or_reported(table5_300):
    scenario, best = table5_300
    bounded = optimal_avoidance(scenario, max_duration=best.duration * 0.999)
    # the fastest path is the straight line, which hits the obstacle: a tighter time costs
    # energy, or is infeasible
    if bounded.feasible:
        assert bounded.duration <= best.duration * 0.999 * (1 + 1e-6)
        assert bounded.energy >= best.energy
    else:
        assert bounded.trajectory is None and "Succeeded" not in bounded.status


def test_infeasible_setup_is_reported_not_returned():
    # a_max far too small to swing 50 m aside within the detection distance
    scenario = encounter(dd=300.0, r_sphere=60.0, a_max_g=0.05)
    best = optimal_avoidance(scenario)
    assert not best.feasible
    assert best.trajectory is None and math.isnan(best.energy)
    # no companion mesh for a problem without a path, and no estimate
    assert math.isnan(best.estimated_gap) and len(best.meshes) == 1
    assert best.status in (
        "Infeasible_Problem_Detected",
        "Restoration_Failed",
        "Local_Infeasibility",
        "Maximum_Iterations_Exceeded",
    )


def test_multipliers_and_stats(table5_300):
    _, best = table5_300
    assert set(best.multipliers) == {"dynamics", "a_lat", "clearance", "duration"}
    assert np.all(best.multipliers["clearance"] >= -1e-9)
    assert best.multipliers["clearance"].max() > 0  # the obstacle is touched
    assert best.stats["return_status"] == best.status and best.iterations > 0


def test_trajectory_samples_are_consistent(table5_300):
    _, best = table5_300
    traj = best.trajectory
    inside = np.flatnonzero((traj.region >= 1) & (traj.region <= 3))
    t, pos, vel = traj.t[inside], traj.position[inside], traj.velocity[inside]
    keep = np.concatenate([[True], np.diff(t) > 0])  # a switch repeats its sample
    t, pos, vel = t[keep], pos[keep], vel[keep]
    # positions and velocities come from the same cubic: dR/dt = V (Eq. 3.2), |V| constant
    assert np.allclose(np.gradient(pos, t, axis=0)[1:-1], vel[1:-1], atol=0.05)
    assert np.allclose(np.linalg.norm(vel, axis=1), best.ccm.scenario.speed, rtol=1e-9)
    assert layout_is_consistent(best.n_intervals)


def layout_is_consistent(n):
    from ccm_opt.ocp.transcription import IPOPT_DEFAULTS

    options = tuple(sorted(IPOPT_DEFAULTS.items()))
    solver, layout = build_ocp(n, 1, 8, options)
    groups = ("dynamics", "a_lat", "clearance", "duration")
    sizes = [layout[g].stop - layout[g].start for g in groups]
    return sum(sizes) == layout["n_g"] == solver.size_out("g")[0] and sizes[0] == 2 * n


def test_compare_with_optimal_table():
    scenario = encounter(dd=400.0)
    table = compare_with_optimal(scenario)
    assert list(table.index) == ["ccm_thesis", "ccm_energy", "optimal"]
    assert table.loc["optimal", "energy_ratio"] == pytest.approx(1.0)
    assert (table["energy_ratio"] >= 1.0).all()
    assert table.loc["ccm_thesis", "r_sphere"] > table.loc["ccm_energy", "r_sphere"]
    # the clearance means what metrics().clearance means: past the radius each row keeps out
    # of (r_sphere for CCM, flown exactly on it; the obstacle for the optimum)
    r_obs = scenario.obstacle.radius
    for row in ("ccm_thesis", "ccm_energy"):
        assert table.loc[row, "clearance"] == pytest.approx(0.0, abs=1e-6)
        assert table.loc[row, "min_distance"] == pytest.approx(table.loc[row, "r_sphere"])
    # clear of the obstacle by the margin for the dip between clearance samples (a few cm)
    assert 0.0 <= table.loc["optimal", "clearance"] < 0.05
    assert table.loc["optimal", "min_distance"] == pytest.approx(
        r_obs + table.loc["optimal", "clearance"], abs=1e-9
    )


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_intervals": 2}, "n_intervals"),
        ({"n_intervals": 10.5}, "n_intervals"),
        ({"warm_start": "lukewarm"}, "warm_start"),
        ({"space": "4d"}, "space"),
        ({"max_duration": -1.0}, "max_duration"),
        ({"clearance_samples": 0}, "clearance_samples"),
        ({"gap_rtol": 0.0}, "gap_rtol"),
        ({"gap_rtol": -1e-3}, "gap_rtol"),
        ({"gap_rtol": "tight"}, "gap_rtol"),
    ],
)
def test_bad_input(table5_300, kwargs, name):
    scenario, _ = table5_300
    with pytest.raises(InvalidParameterError, match=name):
        optimal_avoidance(scenario, **kwargs)


def test_nothing_to_avoid_is_an_error():
    clear = encounter(offset=400.0, r_sphere=60.0)
    with pytest.raises(InvalidParameterError, match="scenario"):
        optimal_avoidance(clear)


# ---------------------------------------------------------------------------------------------
# The estimated gap to the continuous optimum (issue 23, section 5). The solver's tolerance is
# 1e-8 (IPOPT_DEFAULTS) and the margin's band MARGIN_RTOL moves the energy by far less than
# 1e-6: the tolerances below are set by the meshes' own errors, never by the last bits.


def test_every_result_carries_the_estimate(table5_300):
    _, best = table5_300
    (n, energy), (companion, coarse) = best.meshes
    assert (n, companion) == (40, 20) and energy == best.energy and coarse > energy
    assert best.estimated_optimum == pytest.approx(energy + (energy - coarse) / 3, rel=1e-12)
    assert 0.0 < best.estimated_gap <= GAP_RTOL
    assert best.estimated_gap == pytest.approx(best.energy / best.estimated_optimum - 1)
    row = best.to_series()
    assert row["estimated_gap"] == best.estimated_gap
    assert row["estimated_optimum"] == best.estimated_optimum
    assert "estimated_gap=" in repr(best)


def test_richardson_removes_a_second_order_error():
    # E(n) = E* + C / n**2 + D / n**4: two meshes leave the fourth-order term alone
    star, c, d = 7.0, 3.0, 50.0

    def energy(n):
        return star + c / n**2 + d / n**4

    for fine, coarse in ((40, 20), (80, 40), (30, 20)):
        estimate = extrapolated_optimum((fine, energy(fine)), (coarse, energy(coarse)))
        ratio = fine / coarse
        exact_residual = d / fine**4 - (d / coarse**4 - d / fine**4) / (ratio**2 - 1)
        assert estimate - star == pytest.approx(exact_residual, rel=1e-9, abs=1e-14)
    first = extrapolated_optimum((40, 1.0 + 1 / 40), (20, 1.0 + 1 / 20), order=1.0)
    assert first == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize(
    ("fine", "coarse", "order", "name"),
    [
        ((20, 1.0), (20, 2.0), 2.0, "fine"),
        ((0, 1.0), (0, 2.0), 2.0, "fine"),
        ((40, 1.0), (20, 2.0), 0.0, "order"),
    ],
)
def test_richardson_bad_input(fine, coarse, order, name):
    with pytest.raises(InvalidParameterError, match=name):
        extrapolated_optimum(fine, coarse, order)


def test_a_gap_above_gap_rtol_refines_the_mesh(table5_300):
    scenario, best = table5_300
    tight = optimal_avoidance(scenario, gap_rtol=1e-9, ccm=best.ccm)
    assert [m[0] for m in tight.meshes] == [40, 20, 80, 160][: 2 + MAX_REFINEMENTS]
    assert tight.n_intervals == 160 and tight.feasible
    assert "exceeds gap_rtol" in tight.detail
    # the refinements approach the optimum from above, and the estimate stays where it was
    energies = [m[1] for m in tight.meshes]
    assert energies[1] > energies[0] > energies[2] > energies[3]
    assert tight.estimated_optimum == pytest.approx(best.estimated_optimum, rel=1e-5)
    assert 0.0 < tight.estimated_gap < best.estimated_gap / 10
    loose = optimal_avoidance(scenario, gap_rtol=math.inf, ccm=best.ccm)
    assert loose.energy == best.energy and len(loose.meshes) == 2


@pytest.mark.slow
@pytest.mark.parametrize("dd", [300.0, 400.0])
def test_the_default_is_within_gap_rtol_of_a_fine_mesh_optimum(dd):
    # the reference: the same problem on 320 intervals, 8 times finer; its own error is 1/64
    # of the default's (second order), below 3e-6, and does not use the estimate
    scenario = encounter(dd)
    best = optimal_avoidance(scenario)
    reference = optimal_avoidance(scenario, n_intervals=320, gap_rtol=math.inf).energy
    fine_error = 3e-6
    assert best.feasible and best.n_intervals == 40
    # above the optimum (the margin makes every mesh a restriction), within gap_rtol of it
    assert reference * (1 - fine_error) <= best.energy <= reference * (1 + GAP_RTOL)
    # the estimate of the optimum and of the gap, against the reference
    assert best.estimated_optimum == pytest.approx(reference, rel=fine_error + 1e-5)
    assert best.estimated_gap == pytest.approx(best.energy / reference - 1, abs=fine_error + 1e-5)


@pytest.mark.slow
def test_the_estimate_against_the_small_deflection_closed_form():
    # An obstacle that reaches h = 1 m across the commanded line: the least-energy path is a
    # clamped beam under a point load at the contact, a along the track of L, where
    # integral y''**2 dx = 3 L**3 h**2 / (a**3 b**3), b = L - a; the energy is V**3 times it,
    # to the small slopes' relative O(|y'|**2) (about 1e-4 here). The margin, a few mm, is a
    # large part of h: the default's gap exceeds gap_rtol and the mesh is refined.
    speed, radius, h, dd = 75.0, 50.0, 1.0, 300.0
    center = np.array([dd + 400.0, radius - h, 0.0])
    scenario = Scenario(
        [0, 0, 0],
        [speed, 0, 0],
        Obstacle(center, radius),
        200.0,
        dd,
        vehicle=Vehicle(a_max=5 * G0),
    )
    best = optimal_avoidance(scenario)
    assert best.feasible
    inside = (best.trajectory.region >= 1) & (best.trajectory.region <= 3)
    first, last = best.trajectory.position[inside][[0, -1]]
    length = float(np.linalg.norm(last - first))
    a = float((center - first) @ (last - first)) / length
    closed = 3 * length**3 * h**2 * speed**3 / (a**3 * (length - a) ** 3)
    assert len(best.meshes) > 2  # refined: the first mesh's gap was above gap_rtol
    first_gap = best.meshes[0][1] / closed - 1
    assert first_gap > GAP_RTOL
    assert best.estimated_optimum == pytest.approx(closed, rel=3e-4)
    assert best.energy / closed - 1 <= GAP_RTOL + 3e-4


def test_a_straight_flight_has_no_gap():
    # Table 3's obstacle is a point (radius 0): the optimum flies straight through, its energy
    # at the solver's zero on every mesh, and there is nothing to refine
    best = optimal_avoidance(ccm_opt.thesis.scenario(3), space="3d")
    assert best.feasible and best.energy < 1e-12
    assert best.estimated_gap == 0.0 and len(best.meshes) == 2 and best.detail == ""
