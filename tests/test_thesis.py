"""Tables 5 and 7 of the thesis (Sec. 6.4.3.1), typed in as CSV, against ccm_opt.

``data/table5.csv`` and ``data/table7.csv`` copy the printed tables digit for digit; a "No
Solution" row has empty cells. The tests check the package's copy of the tables against them,
check the printed digits against the equations at the thesis's own radius (so a typo on either
side shows), and compare every row of the reproduction.
"""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from ccm_opt import G0, InvalidParameterError, reproduce_table, thesis

DATA = Path(__file__).parent / "data"
COLUMNS = ["r_min", "r_max", "r_sphere", "a_region2_g", "a_region13_g", "cost_g2"]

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


def case(number, param):
    """(V, dd) of a row."""
    return (TABLE5_SPEED, float(param)) if number == 5 else (float(param), TABLE7_DD)


def last_digit(text):
    """One unit in the last printed digit: '11.8' -> 0.1, '49' -> 1."""
    return 10.0 ** -len(text.partition(".")[2])


def truncate(x, digits=2):
    return math.floor(x * 10**digits) / 10**digits


def equations_at(v, dd, rs):
    """Region-2 and region-1/3 accelerations [g] and L [g^2] at a radius (Eqs. 3.6, 4.8, 6.14)."""
    r2 = (dd**2 - rs**2) / (2 * rs)
    a2, a13 = v**2 / rs / G0, v**2 / r2 / G0
    return a2, a13, a2**2 + a13**2


def bounds(v, dd):
    """Eq. 6.13 with the thesis's parameters."""
    k = v**2 / (A_MAX_G * G0)
    return max(OBSTACLE, k), -k + math.sqrt(k**2 + dd**2)


# ---------------------------------------------------------------------------------------------
# the data themselves


@pytest.mark.parametrize(("number", "table"), [(5, thesis.TABLE5), (7, thesis.TABLE7)])
def test_package_tables_equal_the_csv(number, table):
    printed = PRINTED[number]
    assert list(table) == list(printed)
    for param, row in printed.items():
        if row is None:
            assert table[param] is None
        else:
            assert tuple(table[param]) == tuple(float(row[c]) for c in COLUMNS), param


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
def test_printed_digits_follow_from_the_printed_radius(number, param):
    """The thesis's accelerations and L are its radius put through Eqs. 3.6, 4.8 and 6.14,
    truncated or rounded (it does both) to two decimals; its bounds are ceil(R_min) and
    floor(R_max) of Eq. 6.13; its No Solution rows have R_min > R_max."""
    v, dd = case(number, param)
    r_min, r_max = bounds(v, dd)
    row = PRINTED[number][param]
    if row is None:
        assert r_min > r_max
        return
    assert float(row["r_min"]) == math.ceil(r_min)
    assert float(row["r_max"]) == math.floor(r_max)
    a2, a13, cost = equations_at(v, dd, float(row["r_sphere"]))
    # 0.01 g: truncation (< 0.01) or rounding (<= 0.005) to two decimals; trailing zeros are
    # dropped in print ("1.1", "0.3"), so the printed text's own last digit is not the precision
    assert abs(a2 - float(row["a_region2_g"])) < 0.01
    assert abs(a13 - float(row["a_region13_g"])) < 0.01
    assert abs(cost - float(row["cost_g2"])) < last_digit(row["cost_g2"])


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


def test_every_row_agrees_but_the_known_one(reproduction):
    number, method, table = reproduction
    disagree = set(table.index[~table[("agrees", "")].astype(bool)])
    # Table 5's dd = 200 m row prints the values at 115 m (its grid's radius); the continuous
    # methods sit on R_min = 114.72 m, 0.02 g away. The grid scans whole metres like the thesis.
    expected = {200} if number == 5 and method in ("kkt", "closed_form") else set()
    assert disagree == expected
    for param in disagree:
        note = table.loc[param, ("note", "")]
        assert "the thesis's digits follow from its own radius" in note
        assert "a_region2_g" in note
    for param in set(table.index) - disagree:
        assert table.loc[param, ("note", "")] == ""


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


def test_bad_method_raises():
    with pytest.raises(InvalidParameterError) as info:
        reproduce_table(5, "simplex")
    assert info.value.parameter == "method"
