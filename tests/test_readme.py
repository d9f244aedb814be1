"""What the README prints stays what the package computes: its examples' numbers and the
output of ``ccm-opt reproduce`` (kept from before the package was reorganized)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import ccm_opt
from ccm_opt import G0, Obstacle, Scenario, Vehicle, geometry, thesis
from ccm_opt.cli import main

DATA = Path(__file__).parent / "data"


def test_the_radius_example():
    # "157.04 m, 3.65 g, 2.76 g, 20.94 g^2" and "'interior', ..., True"
    sol = ccm_opt.optimize_radius(75.0, 300.0, 50.0, 5 * G0)
    shown = (round(sol.r_sphere, 2), round(sol.a_region2_g, 2), round(sol.a_region13_g, 2))
    assert shown == (157.04, 3.65, 2.76) and round(sol.cost_g2, 2) == 20.94
    assert sol.active == "interior" and sol.kkt.satisfied()
    assert round(geometry.r2(300.0, 157.0), 1) == 208.1  # "Eq. 4.8: 208.1 m"


def test_the_joint_example():
    # "20.0, 104.69, 4.58, True"
    j = ccm_opt.optimize_speed_and_radius(200.0, 50.0, 5 * G0, v_stall=20.0, v_max=200.0)
    assert (j.speed, round(j.r_sphere, 2), round(j.multipliers.v_stall, 2), j.unique) == (
        20.0,
        104.69,
        4.58,
        True,
    )


def test_the_replay_and_optimal_examples():
    # "1e-7 m from the exact three arcs"; "905 against the CCM's 9094 m^2/s^3"
    assert ccm_opt.simulate(thesis.scenario(1)).geometry_error() < 2e-7
    s = Scenario([0, 0, 0], [75, 0, 0], Obstacle([1100, 0, 0], 50.0), "optimal", 300.0,
                 vehicle=Vehicle(a_max=5 * G0))  # fmt: skip
    best = ccm_opt.optimal_avoidance(s)
    assert (round(best.energy), round(best.ccm.metrics().energy)) == (905, 9094)


def test_the_reproduce_command_prints_what_it_printed():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["reproduce"]) == 0
    assert out.getvalue() == (DATA / "reproduce.txt").read_text()
