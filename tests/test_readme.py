"""What the README and the guide (``docs/``) print stays what the package computes: their
examples' numbers and the output of ``ccm-opt reproduce`` (kept from before the package was
reorganized). The README stays a front door: short, its links resolving, its two set-up
commands the ones CI runs; each number checked here is quoted from the page that prints it."""

from __future__ import annotations

import contextlib
import io
import math
import re
from decimal import ROUND_CEILING, ROUND_DOWN, ROUND_FLOOR, ROUND_HALF_UP, Decimal
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

import ccm_opt
from ccm_opt import G0, Obstacle, Scenario, Vehicle, geometry, thesis
from ccm_opt.cli import main

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SETUP = ("pip install . && ccm-opt reproduce", 'pip install ".[test]" && python -m pytest')

# (page, what it prints) for every figure the tests below compute; whitespace is not compared
PRINTED = [
    ("README.md", "157.04 m, 3.65 g, True"),
    ("README.md", "905 against the CCM's 9094 m^2/s^3"),
    ("docs/radius.md", "157.04 m, 3.65 g, 2.76 g, 20.94 g^2"),
    ("docs/radius.md", "'interior', ..., True"),
    ("docs/radius.md", "Eq. 4.8: 208.1 m"),
    ("docs/radius.md", "20.0, 104.69, 4.58, True"),
    ("docs/replay.md", "1e-7 m from the exact three arcs"),
    ("docs/optimal.md", "905 against the CCM's 9094 m^2/s^3"),
    ("docs/optimal.md", "905.03 m^2/s^3 for the continuous problem; 1.0e-04"),
    ("docs/optimal.md", "dd = 400 m: 387.766 m^2/s^3 from the default start"),
    ("docs/optimal.md", "the default result is 1.0e-4 and 1.8e-4 above"),
    (
        "docs/optimal.md",
        "converge to (905.03 and 387.70 m^2/s^3), and the estimate is within 1e-5",
    ),
    ("docs/optimal.md", "13-21 iterations on Table 5's grid against 24-57"),
    ("docs/thesis.md", "5-108 times less energy than CCM with the thesis's radius, and 5-68"),
    ("docs/dynamics.md", "costs 913.5 m^2/s^3, its `estimated_gap` 4.3e-04"),
    ("docs/dynamics.md", "905.3 for `FirstOrderLag(0.001)` (the point mass: 905.1)"),
    ("docs/dynamics.md", "the lagging CCM replay spends ten times as much"),
    ("docs/dynamics.md", "-1.92 m: the thesis's law, unchanged"),
    ("docs/dynamics.md", "-0.08 m: planned a lead on, switched early"),
    ("docs/fields.md", '"ok": five maneuvers, every sphere kept, back on the line'),
    ("docs/fields.md", "the pair: one 80 m sphere"),
    ("docs/fields.md", "late: re-sized radii, an escape"),
    (
        "docs/thesis.md",
        "Table 5 dd = 700 m gives a_region2 = 1.565 g (printed 1.57) and L = 3.844 g^2",
    ),
    ("docs/thesis.md", "Table 7 V = 70 m/s gives L = 35.73 g^2 (35.8)"),
    ("docs/thesis.md", "Table 7 V = 50 m/s's a_region2 (2.434 g)"),
    ("docs/thesis.md", "need 9.8027 < g <= 9.8077 m/s^2"),
    ("docs/thesis.md", "for dd = 300-1000 m, it spends 21-37 % less energy"),
    ("docs/thesis.md", "At dd = 200 m both objectives sit on R_min and the saving is 0"),
]


def _words(text):
    return " ".join(text.split())


@pytest.mark.parametrize(("page", "printed"), PRINTED)
def test_the_numbers_checked_here_are_where_they_are_printed(page, printed):
    assert _words(printed) in _words((ROOT / page).read_text()), f"{page}: {printed!r}"


def test_the_readme_is_a_front_door():
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    blocks = re.findall(r"```bash\n(.*?)\n```", text, flags=re.DOTALL)
    assert [b for b in blocks if b in SETUP] == list(SETUP)  # the two set-up commands, as they are
    assert SETUP[1] in (ROOT / ".ci" / "run").read_text()  # CI runs the README's test command


def test_every_link_of_the_readme_resolves():
    links = re.findall(r"\]\(([^)\s]+)\)", README.read_text())
    local = [link.split("#")[0] for link in links if not re.match(r"[a-z]+://", link)]
    assert local, "the README links to nothing of the repository"
    missing = [link for link in local if not (ROOT / link).exists()]
    assert not missing, f"the README links to files that do not exist: {missing}"


def test_the_readme_lists_every_notebook_in_order():
    linked = re.findall(r"\]\((notebooks/[^)]+\.ipynb)\)", README.read_text())
    assert linked == sorted(p.relative_to(ROOT).as_posix() for p in ROOT.glob("notebooks/*.ipynb"))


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
    s = Scenario(
        [0, 0, 0],
        [75, 0, 0],
        Obstacle([1100, 0, 0], 50.0),
        "optimal",
        300.0,
        vehicle=Vehicle(a_max=5 * G0),
    )
    best = ccm_opt.optimal_avoidance(s)
    assert (round(best.energy), round(best.ccm.metrics().energy)) == (905, 9094)


def _quick_start(dd=300.0, dynamics=None):
    """The README's quick-start scenario ``s`` (Table 5's encounter), at ``dd``."""
    vehicle = Vehicle(a_max=5 * G0) if dynamics is None else Vehicle(5 * G0, dynamics=dynamics)
    return Scenario(
        [0, 0, 0], [75, 0, 0], Obstacle([1100, 0, 0], 50.0), "optimal", dd, vehicle=vehicle
    )


def test_the_optimal_trajectory_section():
    # "905.03 m^2/s^3 for the continuous problem; 1.0e-04"; "dd = 400 m: 387.766 m^2/s^3
    # from the default start"; "the default result is 1.0e-4 and 1.8e-4 above"
    best = ccm_opt.optimal_avoidance(_quick_start())
    assert round(best.estimated_optimum, 2) == 905.03
    assert f"{best.estimated_gap:.1e}" == "1.0e-04"
    at_400 = ccm_opt.optimal_avoidance(_quick_start(400.0))
    assert round(at_400.energy, 3) == 387.766 and f"{at_400.estimated_gap:.1e}" == "1.8e-04"


@pytest.mark.slow
def test_the_optimal_trajectory_references_and_iterations():
    # "meshes of up to 320 intervals converge to (905.03 and 387.70 m^2/s^3), and the
    # estimate is within 1e-5 of it"; "13-21 iterations on Table 5's grid against 24-57"
    for dd, printed in ((300.0, 905.03), (400.0, 387.70)):
        s = _quick_start(dd)
        fine = ccm_opt.optimal_avoidance(s, n_intervals=320, gap_rtol=math.inf).energy
        assert round(fine, 2) == printed
        assert abs(ccm_opt.optimal_avoidance(s).estimated_optimum / fine - 1) < 1e-5
    iterations = {"cold": [], "ccm": []}
    for dd in range(200, 1001, 100):
        s = thesis.study_scenario(75.0, float(dd))
        ccm = ccm_opt.simulate(s)
        for start, seen in iterations.items():
            seen.append(ccm_opt.optimal_avoidance(s, ccm=ccm, warm_start=start).iterations)
    assert (min(iterations["cold"]), max(iterations["cold"])) == (13, 21)
    assert (min(iterations["ccm"]), max(iterations["ccm"])) == (24, 57)


@pytest.mark.slow
def test_ccm_against_the_optimum():
    # "5-108 times less energy than CCM with the thesis's radius, and 5-68 times less than
    # CCM with the energy-optimal radius"
    gap = thesis.optimality_gap(5).dropna()
    for column, printed in (("ratio_ccm_thesis", (5, 108)), ("ratio_ccm_energy", (5, 68))):
        assert (int(gap[column].min()), int(gap[column].max())) == printed


@pytest.mark.slow
def test_the_optimum_for_the_vehicle():
    # "costs 913.5 m^2/s^3, its estimated_gap 4.3e-04"; "905.3 for FirstOrderLag(0.001) (the
    # point mass: 905.1)"; "the lagging CCM replay spends ten times as much"
    s = _quick_start()
    lagging = s.replace(vehicle=Vehicle(5 * G0, dynamics=ccm_opt.FirstOrderLag(0.1)))
    best = ccm_opt.optimal_avoidance(lagging)
    assert best.feasible, best.detail
    assert round(best.energy, 1) == 913.5 and f"{best.estimated_gap:.1e}" == "4.3e-04"
    assert round(ccm_opt.simulate(lagging).metrics().energy / best.energy) == 10
    fast = s.replace(vehicle=Vehicle(5 * G0, dynamics=ccm_opt.FirstOrderLag(0.001)))
    assert round(ccm_opt.optimal_avoidance(fast).energy, 1) == 905.3
    assert round(ccm_opt.optimal_avoidance(s).energy, 1) == 905.1


def test_the_field_example():
    # "ok": five maneuvers, every sphere kept, back on the line; "the pair: one 80 m sphere";
    # "late: re-sized radii, an escape"
    field = Scenario(
        [0, 0, 0],
        [30, 0, 0],
        r_sphere=50.0,
        detection_distance=150.0,
        vehicle=Vehicle(a_max=3 * G0),
        obstacles=[
            Obstacle([400, 10, 0], 10.0),
            Obstacle([700, 30, 0], 10.0),
            Obstacle([700, -30, 0], 10.0),
            Obstacle([1300, 30, 0], 10.0, velocity=[-10, 0, 0]),
            Obstacle([1650, -20, 0], 10.0, pop_up_time=45.0),
        ],
    )
    traj = ccm_opt.simulate(field)
    assert traj.status == "ok" and traj.metrics().settled
    assert [m.kind for m in traj.maneuvers] == ["avoid"] * 5
    assert (traj.obstacle_metrics()["clearance"] >= -1e-6 * 50).all()
    pair = [m for m in traj.maneuvers if m.threats == (1, 2)]
    assert len(pair) == 1 and pair[0].radius == pytest.approx(80.0, rel=1e-12)
    late = ccm_opt.simulate(field, sensor=ccm_opt.Sensor(range=80, field_of_view=90, rate=5))
    assert any(m.resized for m in late.maneuvers)
    assert any(m.kind == "escape" for m in late.maneuvers)


def test_the_vehicle_dynamics_example():
    # "-1.92 m: the thesis's law, unchanged"; "-0.08 m: planned a lead on, switched early"
    s = thesis.scenario(1)
    lag = ccm_opt.FirstOrderLag(0.05)
    plain = ccm_opt.simulate(s, guidance=ccm_opt.ReactiveGuidance(s, dynamics=lag))
    ahead = ccm_opt.ReactiveGuidance(s, dynamics=lag, anticipate=True)
    assert round(plain.metrics().clearance, 2) == -1.92
    assert round(ccm_opt.simulate(s, guidance=ahead).metrics().clearance, 2) == -0.08


def test_the_reproduce_command_prints_what_it_printed():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["reproduce"]) == 0
    assert out.getvalue() == (DATA / "reproduce.txt").read_text()


# ---------------------------------------------------------------------------------------------
# "## The thesis's tables" and "## What the numbers say": each figure computed here with the
# closed forms (Eqs. 3.6, 4.8, 6.8, 6.13, 6.14), independently of the package's solvers


def _digits_of(text):
    return len(text.partition(".")[2])


def _prints_as(x, text, rule):
    """``x`` rounded half up or truncated (``rule``: "round", "truncate", "ceil", "floor" or
    "either") to the decimals of ``text`` is the printed value."""
    modes = {
        "round": ROUND_HALF_UP,
        "truncate": ROUND_DOWN,
        "ceil": ROUND_CEILING,
        "floor": ROUND_FLOOR,
    }
    chosen = ("round", "truncate") if rule == "either" else (rule,)
    step = Decimal(1).scaleb(-_digits_of(text))
    return any(
        Decimal(float(x)).quantize(step, rounding=modes[m]) == Decimal(text) for m in chosen
    )


def _cells(v, dd, rs, g):
    """a_region2 [g], a_region13 [g], L [g^2] at a radius (Eqs. 3.6, 4.8, 6.14)."""
    r2 = (dd**2 - rs**2) / (2 * rs)
    a2, a13 = v**2 / rs / g, v**2 / r2 / g
    return a2, a13, a2**2 + a13**2


def _cases(number):
    """(parameter, V, dd, printed cells) of the rows with a solution."""
    for param, row in thesis.PRINTED[number].items():
        if row is not None:
            v, dd = (75.0, float(param)) if number == 5 else (float(param), 200.0)
            yield param, v, dd, row


def _solve(v, dd, g):
    """Eq. 6.14's optimum at a_max = 5 g: its stationary point (scalar search, which does not
    depend on g) clipped to Eq. 6.13's bounds, then the bounds as whole metres."""
    k = v**2 / (5 * g)
    lo, hi = max(50.0, k), -k + math.sqrt(k**2 + dd**2)
    free = minimize_scalar(
        lambda r: _cells(v, dd, r, 1.0)[2],
        bounds=(1e-3 * dd, dd),
        method="bounded",
        options={"xatol": 1e-10},
    ).x
    rs = min(max(free, lo), hi)
    return (lo, hi, rs, *_cells(v, dd, rs, g))


def _disagreeing(g):
    """{(table, parameter, quantity)} of the cells whose digits ours does not give."""
    out = set()
    for number in (5, 7):
        rules = thesis.printed_rounding(number)["rule"]
        for param, v, dd, row in _cases(number):
            for q, x, text in zip(thesis.QUANTITIES, _solve(v, dd, g), row, strict=True):
                if not _prints_as(x, text, rules[q]):
                    out.add((number, param, q))
    return out


def test_g_9_81_does_not_reproduce_the_tables():
    # "with it, Table 5 dd = 700 m gives a_region2 = 1.565 g (printed 1.57) and L = 3.844 g^2
    # (3.85), and Table 7 V = 70 m/s gives L = 35.73 g^2 (35.8) ... V = 50 m/s's a_region2
    # agrees (2.434 g)"
    standard, rounded_g = _disagreeing(G0), _disagreeing(9.81)
    assert standard == {
        (5, 200, "a_region2_g"),
        (5, 200, "a_region13_g"),
        (5, 400, "r_sphere"),
        (5, 800, "a_region13_g"),
        (7, 30, "a_region13_g"),
        (7, 50, "a_region2_g"),
    }
    assert rounded_g - standard == {
        (5, 700, "a_region2_g"),
        (5, 700, "cost_g2"),
        (7, 70, "cost_g2"),
    }
    assert standard - rounded_g == {(7, 50, "a_region2_g")}
    _, _, _, a2, _, cost = _solve(75.0, 700.0, 9.81)
    assert (round(a2, 4), round(cost, 4)) == (1.5648, 3.8441)
    assert round(_solve(70.0, 200.0, 9.81)[5], 2) == 35.73
    assert round(_solve(50.0, 200.0, 9.81)[3], 3) == 2.434


def test_the_printed_digits_pin_g():
    # "its printed accelerations and L ... need 9.8027 < g <= 9.8077 m/s^2 (rounded or
    # truncated) at the thesis's own radii": scan g and keep the values every cell allows
    # (bar the two a_region13 cells that follow from no rounding of the thesis's radius)
    g = np.arange(9.79, 9.83, 1e-6)
    ok = np.ones_like(g, dtype=bool)
    for number in (5, 7):
        for param, v, dd, row in _cases(number):
            values = _cells(v, dd, float(row[2]), g)
            for q, x, text in zip(thesis.QUANTITIES[3:], values, row[3:], strict=True):
                if (number, param, q) in {(5, 800, "a_region13_g"), (7, 30, "a_region13_g")}:
                    continue
                scale = 10.0 ** _digits_of(text)
                target = round(float(text) * scale)
                ok &= (np.floor(x * scale + 0.5) == target) | (np.floor(x * scale) == target)
    allowed = g[ok]
    assert np.all(np.diff(allowed) < 1.5e-6)  # one interval
    assert (round(allowed.min(), 4), round(allowed.max(), 4)) == (9.8027, 9.8077)
    assert allowed.min() < G0 < allowed.max() < 9.81


def test_energy_saving_on_table5():
    # "21-37 % less energy ... for dd = 300-1000 m, in a shorter maneuver, at the full 5 g;
    # at dd = 200 m both objectives sit on R_min and the saving is 0"
    def energy_and_time(v, dd, rs):  # Eq. 6.8 on the three arcs (Eqs. 4.8, 4.17-4.18)
        r2 = (dd**2 - rs**2) / (2 * rs)
        chi1 = math.acos(r2 / (r2 + rs))
        return 2 * v**3 * chi1 * (1 / r2 + 1 / rs), (2 * r2 * chi1 + 2 * rs * chi1) / v

    study = thesis.compare_objectives(5)
    saving = {}
    for dd in range(200, 1001, 100):
        r_min, _, r_thesis, *_ = _solve(75.0, float(dd), G0)
        (e_thesis, t_thesis), (e_energy, t_energy) = (
            energy_and_time(75.0, dd, r) for r in (r_thesis, r_min)
        )
        saving[dd] = 1 - e_energy / e_thesis
        assert study.loc[dd, ("energy_saving", "")] == pytest.approx(saving[dd], abs=1e-9)
        assert study.loc[dd, ("a_peak_g", "energy")] == pytest.approx(5.0, rel=1e-12)
        if dd > 200:
            assert t_energy < t_thesis
    assert r_min == pytest.approx(75.0**2 / (5 * G0))  # R_min is V^2/a_max: 5 g in region 2
    assert abs(saving[200]) < 1e-12
    assert (round(100 * saving[300]), round(100 * saving[1000])) == (21, 37)
    grows = [saving[dd] for dd in range(300, 1001, 100)]
    assert grows == sorted(grows)
