"""Tables 5 and 7 of the thesis (Sec. 6.4.3.1), typed in as CSV, against ccm_opt.

``data/table5.csv`` and ``data/table7.csv`` copy the printed tables digit for digit; a "No
Solution" row has empty cells. The tests check the package's copy of the tables against them,
check the printed digits against the equations at the thesis's own radius (so a typo on either
side shows), and compare every cell of the reproduction under the strict rule: a cell agrees
when ours, rounded or truncated (as the thesis's column does) to the printed decimals, is the
printed value. The cells that do not, and why, are literal data below, found by hand from the
thesis's text and the closed forms; brute-force scans check the figures the notes give.
"""

import csv
import math
from decimal import ROUND_CEILING, ROUND_DOWN, ROUND_FLOOR, ROUND_HALF_UP, Decimal
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from ccm_opt import G0, InvalidParameterError, reproduce_table, thesis

DATA = Path(__file__).resolve().parents[1] / "data"
COLUMNS = ["r_min", "r_max", "r_sphere", "a_region2_g", "a_region13_g", "cost_g2"]
ACCELERATIONS = ["a_region2_g", "a_region13_g", "cost_g2"]

# Tables 4 and 6: the parameters of Tables 5 and 7
OBSTACLE, A_MAX_G = 50.0, 5.0
TABLE5_SPEED = 75.0
TABLE7_DD = 200.0


def read_table(number):
    """{parameter: {column: printed text}} (None for "No Solution")."""
    with open(DATA / f"table{number}.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    key = "detection_distance" if number == 5 else "speed"
    out = {}
    for row in rows:
        cells = {c: row[c] for c in COLUMNS}
        out[int(row[key])] = None if not any(cells.values()) else cells
    return out


PRINTED = {5: read_table(5), 7: read_table(7)}

# How each column turns exact values into printed digits, found by hand: the bounds are the
# whole metres inside [R_min, R_max]; the other columns round, truncate, or mix the two
# ("either"). Then the rows where only rounding, only truncation or neither of them gives the
# printed digits (of the Eq. 6.14 optimum for the radius, of the equations at the printed
# radius for the accelerations and L).
RULES = {
    5: dict(
        r_min="ceil",
        r_max="floor",
        r_sphere="round",
        a_region2_g="either",
        a_region13_g="either",
        cost_g2="either",
    ),
    7: dict(
        r_min="ceil",
        r_max="floor",
        r_sphere="round",
        a_region2_g="round",
        a_region13_g="either",
        cost_g2="round",
    ),
}
EVIDENCE = {
    5: {
        "r_sphere": ((200, 500, 800), (), (400,)),
        "a_region2_g": ((500, 600, 700, 800, 900, 1000), (200,), ()),
        "a_region13_g": ((600, 700, 900, 1000), (200, 300, 400, 500), (800,)),
        "cost_g2": ((300, 400, 700), (600, 800, 900), ()),
    },
    7: {
        "r_sphere": ((20, 30, 40, 50, 60, 70), (), ()),
        "a_region2_g": ((20, 30, 40), (), ()),
        "a_region13_g": ((20, 40, 60), (50,), (30,)),
        "cost_g2": ((20, 70), (), ()),
    },
}

# Every cell that disagrees, by table and method, with its reason: Table 5 dd = 200 m (the
# continuous optimum on R_min, the thesis at its grid's 115 m), dd = 400 m (the thesis's 210 m
# is not its own 1 m grid's optimum, 209 m), dd = 800 m (a_region13 1.04, where its own 419 m
# gives 1.0349), Table 7 V = 30 m/s (a_region13 0.67: no radius gives it with 0.88), and
# V = 50 m/s (a_region2 2.43 is 2.43485 at the printed 104.7 m; ours at 104.693 m is
# 2.43502, which rounds to 2.44, the column rounding).
CONTINUOUS5 = {
    (200, "a_region2_g"): "on_bound",
    (200, "a_region13_g"): "on_bound",
    (400, "r_sphere"): "thesis_grid",
    (800, "a_region13_g"): "not_from_radius",
}
CONTINUOUS7 = {(30, "a_region13_g"): "typo", (50, "a_region2_g"): "printed_radius"}
DISAGREE = {
    (5, "kkt"): CONTINUOUS5,
    (5, "closed_form"): CONTINUOUS5,
    (5, "grid"): {
        (400, "r_sphere"): "thesis_grid",
        (400, "a_region2_g"): "thesis_grid",
        (400, "a_region13_g"): "thesis_grid",
        (800, "a_region13_g"): "not_from_radius",
    },
    (7, "kkt"): CONTINUOUS7,
    (7, "closed_form"): CONTINUOUS7,
    (7, "grid"): {(30, "a_region13_g"): "typo"},
}

MODES = {
    "round": ROUND_HALF_UP,
    "truncate": ROUND_DOWN,
    "ceil": ROUND_CEILING,
    "floor": ROUND_FLOOR,
}


def decimals(text):
    return len(text.partition(".")[2])


def digits(x, text, mode):
    """``x`` to the decimals ``text`` prints, by ``mode``, as a Decimal."""
    return Decimal(float(x)).quantize(Decimal(1).scaleb(-decimals(text)), rounding=MODES[mode])


def prints_as(x, text, rule):
    modes = ("round", "truncate") if rule == "either" else (rule,)
    return any(digits(x, text, m) == Decimal(text) for m in modes)


def prints_as_array(x, text):
    """Vectorised ``prints_as(x, text, "either")`` for brute-force scans."""
    scale = 10.0 ** decimals(text)
    target = round(float(text) * scale)
    return (np.floor(x * scale + 0.5) == target) | (np.floor(x * scale) == target)


def case(number, param):
    """(V, dd) of a row."""
    return (TABLE5_SPEED, float(param)) if number == 5 else (float(param), TABLE7_DD)


def last_digit(text):
    """One unit in the last printed digit: '11.8' -> 0.1, '49' -> 1."""
    return 10.0 ** -len(text.partition(".")[2])


def truncate(x, digits=2):
    return math.floor(x * 10**digits) / 10**digits


def equations_at(v, dd, rs, g=G0):
    """Region-2 and region-1/3 accelerations [g] and L [g^2] at a radius (Eqs. 3.6, 4.8, 6.14)."""
    r2 = (dd**2 - rs**2) / (2 * rs)
    a2, a13 = v**2 / rs / g, v**2 / r2 / g
    return a2, a13, a2**2 + a13**2


def bounds(v, dd, g=G0):
    """Eq. 6.13 with the thesis's parameters."""
    k = v**2 / (A_MAX_G * g)
    return max(OBSTACLE, k), -k + math.sqrt(k**2 + dd**2)


def optimum(v, dd, g=G0):
    """Eq. 6.14's optimum by a bounded scalar search (independent of the package's solvers)."""
    lo, hi = bounds(v, dd, g)
    res = minimize_scalar(
        lambda r: equations_at(v, dd, r, g)[2],
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-10},
    )
    return res.x


# ---------------------------------------------------------------------------------------------
# the data themselves


@pytest.mark.parametrize(("number", "table"), [(5, thesis.TABLE5), (7, thesis.TABLE7)])
def test_package_tables_equal_the_csv(number, table):
    printed = PRINTED[number]
    assert list(table) == list(printed) == list(thesis.PRINTED[number])
    for param, row in printed.items():
        if row is None:
            assert table[param] is None and thesis.PRINTED[number][param] is None
        else:
            assert tuple(table[param]) == tuple(float(row[c]) for c in COLUMNS), param
            # the text, as printed: "1.1" keeps its one decimal
            assert thesis.PRINTED[number][param] == tuple(row[c] for c in COLUMNS), param


def test_parameter_tables():
    assert thesis.TABLE4 == {
        "obstacle_radius": OBSTACLE,
        "a_max_g": A_MAX_G,
        "speed": TABLE5_SPEED,
        "detection_distance": tuple(range(100, 1001, 100)),
    }
    assert thesis.TABLE6 == {
        "obstacle_radius": OBSTACLE,
        "a_max_g": A_MAX_G,
        "detection_distance": TABLE7_DD,
        "speed": tuple(range(20, 101, 10)),
    }


ROWS = [(n, p) for n in (5, 7) for p in PRINTED[n]]


@pytest.mark.parametrize(("number", "param"), ROWS)
def test_printed_digits_against_the_printed_radius(number, param):
    """The bounds are ceil(R_min) and floor(R_max) of Eq. 6.13, the No Solution rows have
    R_min > R_max, and the accelerations and L are the printed radius put through Eqs. 3.6,
    4.8 and 6.14, rounded or truncated to the printed decimals, in the rows EVIDENCE says."""
    v, dd = case(number, param)
    r_min, r_max = bounds(v, dd)
    row = PRINTED[number][param]
    if row is None:
        assert r_min > r_max
        return
    assert float(row["r_min"]) == math.ceil(r_min)
    assert float(row["r_max"]) == math.floor(r_max)
    exact = dict(zip(ACCELERATIONS, equations_at(v, dd, float(row["r_sphere"])), strict=True))
    exact["r_sphere"] = optimum(v, dd)
    for q, (rounded, truncated, neither) in EVIDENCE[number].items():
        by_round = prints_as(exact[q], row[q], "round")
        by_trunc = prints_as(exact[q], row[q], "truncate")
        assert (by_round and not by_trunc) == (param in rounded), (q, exact[q], row[q])
        assert (by_trunc and not by_round) == (param in truncated), (q, exact[q], row[q])
        assert (not by_round and not by_trunc) == (param in neither), (q, exact[q], row[q])


@pytest.mark.parametrize("number", [5, 7])
def test_printed_rounding_is_the_evidence(number):
    table = thesis.printed_rounding(number)
    assert list(table.index) == COLUMNS
    assert table["rule"].to_dict() == RULES[number]
    assert set(table["rule"]) <= set(thesis.ROUNDINGS)
    for q, (rounded, truncated, neither) in EVIDENCE[number].items():
        assert table.loc[q, "rounded"] == rounded
        assert table.loc[q, "truncated"] == truncated
        # a mixed column ("either") explains every row either rule explains
        assert table.loc[q, "unexplained"] == neither
    for q in ("r_min", "r_max"):
        assert table.loc[q, "unexplained"] == ()


def test_rules_follow_from_the_evidence():
    # a column rounds when some row only rounding explains and none only truncation does
    for number in (5, 7):
        for q, (rounded, truncated, _) in EVIDENCE[number].items():
            expected = (
                "either"
                if bool(rounded) == bool(truncated)
                else ("round" if rounded else "truncate")
            )
            assert RULES[number][q] == expected


def test_table5_dd200_digits_are_those_of_115_m():
    # the thesis's 1 m grid radius, not the continuous optimum on R_min = V^2/a_max = 114.72 m
    a2, a13, _ = equations_at(75.0, 200.0, 115.0)
    assert truncate(a2) == 4.98
    assert truncate(a13) == 4.92
    # at the continuous optimum region 2 flies exactly at the limit: 5.00 g, not 4.98
    r_min, _ = bounds(75.0, 200.0)
    a2_opt, _, _ = equations_at(75.0, 200.0, r_min)
    assert a2_opt == pytest.approx(A_MAX_G, rel=1e-13)


# ---------------------------------------------------------------------------------------------
# the reproduction


METHODS = ["kkt", "closed_form", "grid"]


REPRODUCTIONS = [(n, m) for n in (5, 7) for m in METHODS]


@pytest.fixture(
    scope="module", params=REPRODUCTIONS, ids=[f"table{n}-{m}" for n, m in REPRODUCTIONS]
)
def reproduction(request):
    number, method = request.param
    return number, method, reproduce_table(number, method)


def test_thesis_columns_are_the_printed_values(reproduction):
    number, _, table = reproduction
    assert list(table.index) == list(PRINTED[number])
    for param, row in PRINTED[number].items():
        for c in COLUMNS:
            value = table.loc[param, (c, "thesis")]
            if row is None:
                assert math.isnan(value)
            else:
                assert value == float(row[c])


def test_disagreeing_cells_are_exactly_the_known_ones(reproduction):
    number, method, table = reproduction
    found = {
        (param, q): table.loc[param, (q, "reason")]
        for param in table.index
        for q in COLUMNS
        if not table.loc[param, (q, "agrees")]
    }
    assert found == DISAGREE[number, method]
    assert set(REASONS_DOCUMENTED) == set(thesis.REASONS)
    for q in COLUMNS:
        assert list(table[(q, "reason")].cat.categories) == ["", *thesis.REASONS]
    bad_rows = {param for param, _ in found}
    for param in table.index:
        assert bool(table.loc[param, ("agrees", "")]) == (param not in bad_rows)
        note = table.loc[param, ("note", "")]
        assert (note == "") == (param not in bad_rows)
        for (p, q), reason in found.items():
            if p == param:
                assert f"({reason})" in note and q in note


REASONS_DOCUMENTED = [
    "solution",
    "on_bound",
    "thesis_grid",
    "typo",
    "not_from_radius",
    "printed_radius",
    "unexplained",
]


def test_each_cell_agrees_by_the_rule_of_its_column(reproduction):
    """Recomputed here, cell by cell: ours (the bounds from Eq. 6.13) through the column's
    rule, to the decimals the thesis prints, against the printed text."""
    number, _, table = reproduction
    for param, row in PRINTED[number].items():
        if row is None:
            assert all(table.loc[param, (q, "agrees")] for q in COLUMNS)
            continue
        v, dd = case(number, param)
        exact = dict(zip(("r_min", "r_max"), bounds(v, dd), strict=True))
        for q in COLUMNS[2:]:
            exact[q] = table.loc[param, (q, "ours")]
        for q in COLUMNS:
            expected = prints_as(exact[q], row[q], RULES[number][q])
            assert bool(table.loc[param, (q, "agrees")]) == expected, (param, q)


def test_strict_rule_is_stricter_than_the_old_tolerance():
    # the old 0.015 g tolerance called these agreeing; the printed digits do not
    t5, t7 = reproduce_table(5), reproduce_table(7)
    assert abs(t5.loc[800, ("a_region13_g", "delta")]) < 0.015
    assert not t5.loc[800, ("a_region13_g", "agrees")]
    assert abs(t7.loc[30, ("a_region13_g", "delta")]) < 0.015
    assert not t7.loc[30, ("a_region13_g", "agrees")]


def test_note_on_the_bound_gives_the_thesis_radius_values():
    note = reproduce_table(5).loc[200, ("note", "")]
    a2, a13, _ = equations_at(75.0, 200.0, 115.0)
    r_min, _ = bounds(75.0, 200.0)
    assert f"R_min = {r_min:.2f} m" in note
    assert f"a_region2_g = {a2:.5f}" in note and f"a_region13_g = {a13:.5f}" in note


@pytest.mark.parametrize("method", METHODS)
def test_thesis_grid_is_not_at_its_own_optimum(method):
    # dd = 400 m on the thesis's own 1 m grid, by brute force
    v, dd = 75.0, 400.0
    lo, hi = bounds(v, dd)
    radii = np.arange(math.ceil(lo), math.floor(hi) + 1, dtype=float)
    cost = np.array([equations_at(v, dd, r)[2] for r in radii])
    best = radii[np.argmin(cost)]
    assert best == 209.0
    at_209, at_210 = equations_at(v, dd, 209.0)[2], equations_at(v, dd, 210.0)[2]
    assert at_209 < at_210
    note = reproduce_table(5, method).loc[400, ("note", "")]
    assert f"least at 209 m: {at_209:.5f} g^2 against {at_210:.5f} g^2 at 210 m" in note
    assert f"{at_209:.5f}" == "11.78070" and f"{at_210:.5f}" == "11.78097"


def scan(v, dd, a2_text, a13_text, step):
    """Brute force: the radii of [R_min, R_max] (at ``step``) whose accelerations print as
    each text, rounded or truncated, refined to 1e-6 m at the ends."""

    def extent(mask_of):
        lo, hi = bounds(v, dd)
        radii = np.arange(lo, hi, step)
        hit = radii[mask_of(radii)]
        if hit.size == 0:
            return None
        ends = []
        for edge in (hit.min(), hit.max()):
            fine = np.arange(edge - step, edge + step, 1e-6)
            ends.append(fine[mask_of(fine)])
        return ends[0].min(), ends[1].max()

    def a2_ok(r):
        return prints_as_array(equations_at(v, dd, r)[0], a2_text)

    def a13_ok(r):
        return prints_as_array(equations_at(v, dd, r)[1], a13_text)

    return extent(a2_ok), extent(a13_ok), extent(lambda r: a2_ok(r) & a13_ok(r))


@pytest.mark.parametrize("method", METHODS)
def test_table7_v30_is_a_likely_typo(method):
    region2, region13, both = scan(30.0, 200.0, "0.88", "0.67", 1e-3)
    assert both is None  # no radius gives the printed 0.88 g and 0.67 g together
    note = reproduce_table(7, method).loc[30, ("note", "")]
    assert f"0.88 for r_sphere in {region2[0]:.2f}-{region2[1]:.2f} m" in note
    assert f"0.67 for {region13[0]:.2f}-{region13[1]:.2f} m" in note
    assert "no radius gives both" in note
    # the thesis's radius gives 0.66 g, rounded or truncated
    assert truncate(equations_at(30.0, 200.0, 104.7)[1]) == 0.66


@pytest.mark.parametrize("method", METHODS)
def test_table5_dd800_follows_from_a_nearby_radius_only(method):
    _, _, both = scan(75.0, 800.0, "1.37", "1.04", 1e-3)
    assert both is not None and both[0] > 419.0  # not the thesis's own 419 m
    note = reproduce_table(5, method).loc[800, ("note", "")]
    assert f"radii {both[0]:.2f}-{both[1]:.2f} m give both" in note
    a13 = equations_at(75.0, 800.0, 419.0)[1]
    assert f"{a13:.5f} (1.03, printed 1.04)" in note


def test_table7_v50_straddles_a_rounding_edge():
    at_printed = equations_at(50.0, 200.0, 104.7)[0]
    r_opt = optimum(50.0, 200.0)
    at_ours = equations_at(50.0, 200.0, r_opt)[0]
    assert round(r_opt, 1) == 104.7
    assert at_printed < 2.435 <= at_ours  # 2.43 rounded at the thesis's radius, 2.44 at ours
    note = reproduce_table(7).loc[50, ("note", "")]
    assert f"{at_printed:.5f} (2.43, printed 2.43)" in note
    assert f"{at_ours:.5f} (2.44, printed 2.43)" in note


def test_a_changed_cell_is_flagged(monkeypatch):
    # a bound the equations do not give, and a solution where there is none
    rows = dict(thesis.PRINTED[5])
    rows[300] = ("115", "207", *rows[300][2:])
    rows[100] = rows[200]
    monkeypatch.setitem(thesis.PRINTED, 5, rows)
    table = reproduce_table(5)
    assert table.loc[300, ("r_max", "reason")] == "unexplained"
    assert not table.loc[300, ("agrees", "")]
    assert "ours gives r_max = " in table.loc[300, ("note", "")]
    assert all(table.loc[100, (q, "reason")] == "solution" for q in COLUMNS)
    assert "the thesis reports a solution" in table.loc[100, ("note", "")]


def test_bounds_are_exactly_the_printed_ones(reproduction):
    number, _, table = reproduction
    for param, row in PRINTED[number].items():
        if row is None:
            continue
        assert table.loc[param, ("r_min", "ours")] == float(row["r_min"])
        assert table.loc[param, ("r_max", "ours")] == float(row["r_max"])
        assert table.loc[param, ("r_min", "delta")] == 0.0
        assert table.loc[param, ("r_max", "delta")] == 0.0


def test_no_solution_rows_are_infeasible(reproduction):
    number, _, table = reproduction
    for param, row in PRINTED[number].items():
        printed_solution = row is not None
        assert bool(table.loc[param, ("solution", "thesis")]) == printed_solution
        assert bool(table.loc[param, ("solution", "ours")]) == printed_solution
        if not printed_solution:
            assert all(math.isnan(table.loc[param, (c, "ours")]) for c in COLUMNS)


def test_our_columns_follow_from_our_radius(reproduction):
    """Our accelerations and L are our radius through the equations, and our radius is within
    the thesis's printed resolution (1 m, or 0.1 m for Table 7's 104.7)."""
    number, _, table = reproduction
    for param, row in PRINTED[number].items():
        if row is None:
            continue
        v, dd = case(number, param)
        rs = table.loc[param, ("r_sphere", "ours")]
        a2, a13, cost = equations_at(v, dd, rs)
        assert table.loc[param, ("a_region2_g", "ours")] == pytest.approx(a2, rel=1e-12)
        assert table.loc[param, ("a_region13_g", "ours")] == pytest.approx(a13, rel=1e-12)
        assert table.loc[param, ("cost_g2", "ours")] == pytest.approx(cost, rel=1e-12)
        assert abs(rs - float(row["r_sphere"])) <= last_digit(row["r_sphere"]), (param, rs)
        delta = table.loc[param, ("r_sphere", "delta")]
        assert delta == pytest.approx(rs - float(row["r_sphere"]), abs=1e-12)


def test_grid_reproduction_scans_the_printed_resolution():
    t5, t7 = reproduce_table(5, "grid"), reproduce_table(7, "grid")
    radii5 = t5[("r_sphere", "ours")].dropna().to_numpy()
    np.testing.assert_array_equal(radii5, np.round(radii5))  # whole metres
    radii7 = t7[("r_sphere", "ours")].dropna().to_numpy()
    np.testing.assert_allclose(radii7, 104.7, atol=1e-9)  # 0.1 m steps reach 104.7


@pytest.mark.parametrize("bad", [4, 6, 8, 0, "5", None])
def test_bad_table_number_raises(bad):
    with pytest.raises(InvalidParameterError) as info:
        reproduce_table(bad)
    assert info.value.parameter == "table"
    assert "table=" in str(info.value)
    with pytest.raises(InvalidParameterError):
        thesis.printed_rounding(bad)


def test_bad_method_raises():
    with pytest.raises(InvalidParameterError) as info:
        reproduce_table(5, "simplex")
    assert info.value.parameter == "method"
