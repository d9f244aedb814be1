"""Sobol' indices against closed forms and quadrature, on encounters, and on bad input."""

import ast
import inspect
import math
import sys

import numpy as np
import pytest
from numpy.polynomial.legendre import leggauss

from ccm_opt.errors import InvalidParameterError
from ccm_opt.sim.trajectory import CONTACT_TOL
from ccm_opt.studies.safety.encounter_model import EncounterModel
from ccm_opt.studies.safety.measurement import encounter_metrics, unmitigated_flight
from ccm_opt.studies.safety.sensitivity import (
    SobolIndices,
    encounter_sensitivity,
    sobol_indices,
    unmitigated_miss_distance,
    unmitigated_violation,
)

pytest.importorskip("SALib")

A, B = 7.0, 0.1  # the Ishigami function's constants
BOX = {name: (-math.pi, math.pi) for name in ("x1", "x2", "x3")}
HMD_NMAC = 500 * 0.3048  # m: the default model's hmd spans +-3 of these
VMD_NMAC = 100 * 0.3048  # m: and its vmd +-3 of these
LEVEL = dict.fromkeys(
    (
        "own_vertical_rate",
        "intruder_vertical_rate",
        "turn_probability",
        "turn_rate",
        "turn_start",
        "vertical_change_probability",
        "vertical_rate_change",
        "vertical_change_start",
    ),
    0.0,
)

ALL_FIXED = LEVEL | dict.fromkeys(
    ("own_speed", "intruder_speed", "own_course", "relative_course", "hmd", "vmd", "t_cpa"), 1.0
)


def ishigami(x):
    x1, x2, x3 = x.T
    return np.sin(x1) + A * np.sin(x2) ** 2 + B * x3**4 * np.sin(x1)


def ishigami_indices():
    """The closed forms (Ishigami and Homma 1990): S1 and ST of x1, x2, x3."""
    v1 = 0.5 * (1 + B * math.pi**4 / 5) ** 2
    v2 = A**2 / 8
    v13 = B**2 * math.pi**8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


class Counted:
    """A function that counts the rows it is evaluated on."""

    def __init__(self, function):
        self.function, self.rows = function, 0

    def __call__(self, x):
        self.rows += x.shape[0]
        return self.function(x)


# -- closed forms -------------------------------------------------------------------------------


def test_ishigami_closed_form_is_the_published_one():
    s1, st = ishigami_indices()
    assert np.round(s1, 4).tolist() == [0.3139, 0.4424, 0.0]
    assert np.round(st, 4).tolist() == [0.5576, 0.4424, 0.2437]


@pytest.mark.parametrize("seed", [0, 1])
def test_ishigami_within_confidence_and_tolerance(seed):
    s1, st = ishigami_indices()
    counted = Counted(ishigami)
    res = sobol_indices(counted, ("x1", "x2", "x3"), n=4096, seed=seed, bounds=BOX)
    assert counted.rows == res.evaluations == 4096 * (3 + 2)
    assert np.all(np.abs(res.s1[0] - s1) <= res.s1_conf[0])
    assert np.all(np.abs(res.st[0] - st) <= res.st_conf[0])
    # at n = 4096 the errors are a few 1e-3 (measured <= 2.2e-3 over four seeds)
    assert np.all(np.abs(res.s1[0] - s1) < 0.01)
    assert np.all(np.abs(res.st[0] - st) < 0.01)


def test_ishigami_second_order():
    _, st = ishigami_indices()
    res = sobol_indices(
        ishigami, ("x1", "x2", "x3"), n=4096, seed=0, bounds=BOX, second_order=True
    )
    assert res.evaluations == 4096 * (2 * 3 + 2)
    s2, conf = res.s2[0], res.s2_conf[0]
    # the only interaction is x1 with x3: S2_13 = V13 / V = ST_3; the others vanish
    expected = {(0, 1): 0.0, (0, 2): st[2], (1, 2): 0.0}
    for (i, j), value in expected.items():
        assert abs(s2[i, j] - value) <= max(conf[i, j], 0.0)
        assert abs(s2[i, j] - value) < 0.03
    assert np.isnan(s2[np.tril_indices(3)]).all()


def test_additive_linear_function():
    coefficients = np.array([1.0, -2.0, 0.5, 0.0])
    bounds = {"a": (0.0, 2.0), "b": (-1.0, 1.0), "c": (10.0, 16.0)}  # "d" on [0, 1]
    widths = np.array([2.0, 2.0, 6.0, 1.0])
    share = coefficients**2 * widths**2 / 12
    expected = share / share.sum()  # S1 = ST = a_i^2 var_i / sum_j a_j^2 var_j
    seen = []
    res = sobol_indices(
        lambda x: (seen.append(x.copy()), x @ coefficients)[1],
        ("a", "b", "c", "d"),
        n=2048,
        seed=3,
        bounds=bounds,
    )
    x = seen[0]
    assert np.all(x.min(axis=0) >= [0.0, -1.0, 10.0, 0.0])
    assert np.all(x.max(axis=0) <= [2.0, 1.0, 16.0, 1.0])
    for got, conf in ((res.s1[0], res.s1_conf[0]), (res.st[0], res.st_conf[0])):
        assert np.all(np.abs(got - expected) <= conf)
        assert np.all(np.abs(got - expected) < 0.01)
    assert res.st[0, 3] == 0.0 and res.s1[0, 3] == 0.0  # a parameter the function ignores
    assert np.allclose(res.variance, share.sum(), rtol=0.02)


def test_several_outputs_are_each_analysed():
    def both(x):
        return np.column_stack([ishigami(x), 3.0 * x[:, 0]])

    res = sobol_indices(both, ("x1", "x2", "x3"), n=2048, seed=0, bounds=BOX, outputs=("f", "g"))
    single = sobol_indices(ishigami, ("x1", "x2", "x3"), n=2048, seed=0, bounds=BOX)
    assert res.outputs == ("f", "g") and res.s1.shape == (2, 3)
    assert np.array_equal(res.s1[0], single.s1[0]) and np.array_equal(res.st[0], single.st[0])
    assert np.allclose(res.st[1], [1.0, 0.0, 0.0], atol=0.01)
    table = res.to_dataframe()
    assert table.index.names == ["output", "parameter"] and len(table) == 6
    assert table.loc[("g", "x1"), "S1"] == res.s1[1, 0]


def test_constant_output_has_no_indices():
    res = sobol_indices(lambda x: np.full(len(x), 2.0), ("a", "b"), n=64, seed=0)
    assert np.isnan(res.s1).all() and np.isnan(res.st).all()
    assert res.variance[0] == 0.0


def test_reproducible_by_seed():
    one = sobol_indices(ishigami, ("x1", "x2", "x3"), n=256, seed=5, bounds=BOX)
    two = sobol_indices(ishigami, ("x1", "x2", "x3"), n=256, seed=5, bounds=BOX)
    other = sobol_indices(ishigami, ("x1", "x2", "x3"), n=256, seed=6, bounds=BOX)
    for field in ("s1", "s1_conf", "st", "st_conf"):
        assert np.array_equal(getattr(one, field), getattr(two, field))
    assert not np.array_equal(one.s1, other.s1)
    # seed 0 too: the bootstrap's own seed is never SALib's "no seed"
    zero = [sobol_indices(ishigami, ("x1", "x2", "x3"), n=64, seed=0, bounds=BOX) for _ in "ab"]
    assert np.array_equal(zero[0].s1_conf, zero[1].s1_conf)


def test_result_is_frozen_and_reads():
    res = sobol_indices(ishigami, ("x1", "x2", "x3"), n=64, seed=0, bounds=BOX)
    assert isinstance(res, SobolIndices)
    with pytest.raises(AttributeError):
        res.n = 3
    with pytest.raises(ValueError):
        res.s1[0, 0] = 1.0
    text = str(res)
    assert "x1" in text and "95%" in text and "320 evaluations" in text
    assert "<table" in res._repr_html_() and "SobolIndices" in repr(res)


def test_confidence_level_widens_the_half_widths():
    narrow = sobol_indices(ishigami, ("x1", "x2", "x3"), n=256, seed=0, bounds=BOX, confidence=0.5)
    wide = sobol_indices(ishigami, ("x1", "x2", "x3"), n=256, seed=0, bounds=BOX, confidence=0.99)
    # the same bootstrap, scaled by z: z_0.995 / z_0.75
    assert np.allclose(wide.st_conf / narrow.st_conf, 2.5758293035489 / 0.6744897501960817)


# -- encounters ---------------------------------------------------------------------------------


def quadrature_indices(f, h_max, v_max, nodes=200):
    """S1 and ST of f(h, v) for h, v independent uniforms on +-h_max, +-v_max, f even in
    both: Gauss-Legendre on [0, 1]^2 (the kink at 0 on the interval's end)."""
    x, w = leggauss(nodes)
    x, w = (x + 1) / 2, w / 2
    grid = f(h_max * x[:, None], v_max * x[None, :])
    mean = w @ grid @ w
    variance = w @ grid**2 @ w - mean**2
    given_h, given_v = grid @ w, w @ grid
    s_h = (w @ given_h**2 - mean**2) / variance
    s_v = (w @ given_v**2 - mean**2) / variance
    return np.array([s_h, s_v]), np.array([1 - s_v, 1 - s_h])  # two inputs: ST_h = 1 - S1_v


@pytest.fixture(scope="module")
def level_head_on():
    """Head-on, level, no maneuver: the miss distance is sqrt(hmd^2 + vmd^2) alone."""
    return EncounterModel(relative_course=math.pi, **LEVEL)


def test_miss_distance_depends_on_hmd_and_vmd_only(level_head_on):
    model = level_head_on
    assert model.parameters == ("own_speed", "intruder_speed", "own_course", "hmd", "vmd", "t_cpa")
    res = encounter_sensitivity(model, unmitigated_miss_distance, n=1024, seed=0)
    assert res.substituted == 0 and res.outputs == ("unmitigated_miss_distance",)
    s1, st = quadrature_indices(np.hypot, 3 * HMD_NMAC, 3 * VMD_NMAC)
    at = [model.parameters.index("hmd"), model.parameters.index("vmd")]
    assert np.all(np.abs(res.s1[0, at] - s1) <= res.s1_conf[0, at])
    assert np.all(np.abs(res.st[0, at] - st) <= res.st_conf[0, at])
    assert np.all(np.abs(res.s1[0, at] - s1) < 0.02) and np.all(np.abs(res.st[0, at] - st) < 0.02)
    others = [k for k in range(6) if k not in at]
    # exactly irrelevant: only rounding of the placement (1e-13 m) reaches them
    assert np.all(np.abs(res.s1[0, others]) < 1e-9) and np.all(np.abs(res.st[0, others]) < 1e-9)
    assert res.st[0, at[0]] > 0.9 and res.s1[0, at[0]] > 10 * abs(res.s1[0, at[1]])


def test_violation_indices_against_quadrature(level_head_on):
    model = level_head_on
    radius = model.r_sphere * (1 - CONTACT_TOL)

    def inside(h, v):
        return (np.hypot(h, v) < radius).astype(float)

    res = encounter_sensitivity(model, unmitigated_violation, n=1024, seed=0)
    # the indicator's kink is a circle: a fine midpoint rule instead of Gauss-Legendre
    h = (np.arange(4000) + 0.5) / 4000 * 3 * HMD_NMAC
    v = (np.arange(4000) + 0.5) / 4000 * 3 * VMD_NMAC
    grid = inside(h[:, None], v[None, :])
    p = grid.mean()
    given_h, given_v = grid.mean(axis=1), grid.mean(axis=0)
    s_h = (np.mean(given_h**2) - p**2) / (p * (1 - p))
    s_v = (np.mean(given_v**2) - p**2) / (p * (1 - p))
    at = [model.parameters.index("hmd"), model.parameters.index("vmd")]
    assert np.all(np.abs(res.s1[0, at] - [s_h, s_v]) <= res.s1_conf[0, at])
    assert np.all(np.abs(res.st[0, at] - [1 - s_v, 1 - s_h]) <= res.st_conf[0, at])
    assert np.all(np.abs(res.st[0, at] - [1 - s_v, 1 - s_h]) < 0.05)
    others = [k for k in range(6) if k not in at]
    assert np.all(res.st[0, others] == 0.0)


def test_miss_distance_closed_form_against_the_straight_flight():
    # climbing and descending, every course: the 3-D closest approach is not the horizontal one
    model = EncounterModel(turn_probability=0.0, vertical_change_probability=0.0)
    sample = model.sample(6, seed=4)
    got = unmitigated_miss_distance(model, sample)
    hit = unmitigated_violation(model, sample)
    for k, scenario in enumerate(model.scenarios(sample)):
        if scenario is None:
            assert np.isnan(got[k]) and np.isnan(hit[k])
            continue
        # exact between samples for straight relative motion, whatever the step
        metrics = encounter_metrics(scenario, unmitigated_flight(scenario, dt=1.0))
        assert got[k] == pytest.approx(metrics.min_distance, rel=1e-9, abs=1e-9)
        assert hit[k] == float(metrics.sphere_violated)
    assert np.isfinite(got).sum() >= 4


def distance(scenario, t):
    """The straight flight's distance to the intruder's centre at the times ``t``."""
    own = np.multiply.outer(t, np.asarray(scenario.velocity))
    return np.linalg.norm(scenario.obstacle.position(t) - own, axis=1)


def test_maneuvering_miss_distance_against_brute_force():
    model = EncounterModel(turn_probability=1.0, vertical_change_probability=1.0)
    sample = model.sample(3, seed=7)
    got = unmitigated_miss_distance(model, sample)
    scenarios = model.scenarios(sample)
    assert sum(s is not None for s in scenarios) >= 2
    for k, scenario in enumerate(scenarios):
        if scenario is None:
            assert np.isnan(got[k])
            continue
        assert scenario.obstacle.motion.__class__.__name__ == "Track"
        # a 0.05 s grid over the straight flight's horizon, then 1e-5 s around its least
        end = unmitigated_flight(scenario, dt=5.0).t[-1]
        t = np.arange(0.0, end, 0.05)
        t = np.clip(t[np.argmin(distance(scenario, t))] + np.arange(-1.0, 1.0, 1e-5), 0.0, end)
        brute = distance(scenario, t).min()
        assert brute >= got[k] - 1e-9  # the exact least cannot be above a sampled one
        assert brute - got[k] < 1e-3


def test_invalid_encounters_refused_or_substituted():
    model = EncounterModel(detection_distance=2500.0, **LEVEL)  # many start within it
    rows = []

    def outcome(model, sample):
        rows.append(len(sample))
        return sample.parameters["hmd"].to_numpy()

    with pytest.raises(InvalidParameterError, match="starts_within_detection") as err:
        encounter_sensitivity(model, outcome, n=16, seed=0)
    assert err.value.parameter == "invalid" and rows == []  # refused before it ran
    res = encounter_sensitivity(model, outcome, n=16, seed=0, invalid=0.0)
    assert rows == [res.evaluations] and 0 < res.substituted < res.evaluations
    assert f"{res.substituted} of {res.evaluations}" in str(err.value)


def test_outcome_nan_on_valid_encounters_is_refused(level_head_on):
    def sometimes(model, sample):
        y = sample.parameters["hmd"].to_numpy().copy()
        y[:3] = np.nan
        return y

    with pytest.raises(InvalidParameterError, match="3 of 2048 rows not finite"):
        encounter_sensitivity(level_head_on, sometimes, n=256, seed=0)


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"model": "model"}, "model"),
        ({"model": EncounterModel(**ALL_FIXED)}, "model"),
        ({"outcome": 3}, "outcome"),
        ({"invalid": float("nan")}, "invalid"),
        ({"n": 100}, "n"),
        ({"confidence": 1.0}, "confidence"),
        ({"outcome": lambda m, s: np.zeros((3, 1))}, "outcome"),
    ],
)
def test_encounter_bad_input(level_head_on, kwargs, parameter):
    args = {"model": level_head_on, "outcome": unmitigated_miss_distance, "n": 8, "seed": 0}
    with pytest.raises(InvalidParameterError) as err:
        encounter_sensitivity(**(args | kwargs))
    assert err.value.parameter == parameter


# -- bad input ----------------------------------------------------------------------------------


def never(x):
    raise AssertionError("evaluated despite bad input")


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        ({"n": 1000}, "n"),
        ({"n": 1}, "n"),
        ({"n": 64.0}, "n"),
        ({"seed": -1}, "seed"),
        ({"function": "ishigami"}, "function"),
        ({"names": ("x1", "x1")}, "names"),
        ({"names": "x1"}, "names"),
        ({"names": ()}, "names"),
        ({"confidence": 0.0}, "confidence"),
        ({"confidence": 1.0}, "confidence"),
        ({"confidence": 1.5}, "confidence"),
        ({"bounds": {"x4": (0, 1)}}, "bounds.x4"),
        ({"bounds": {"x1": (1, 0)}}, "bounds.x1"),
        ({"bounds": {"x1": (0, math.inf)}}, "bounds.x1"),
        ({"bounds": {"x1": 1.0}}, "bounds.x1"),
        ({"bounds": [(0, 1)] * 2}, "bounds"),
        ({"second_order": 1}, "second_order"),
        ({"resamples": 1}, "resamples"),
        ({"outputs": ("a", "a")}, "outputs"),
    ],
)
def test_bad_input_refused_before_evaluation(kwargs, parameter):
    args = {"function": never, "names": ("x1", "x2"), "n": 64, "seed": 0}
    with pytest.raises(InvalidParameterError) as err:
        sobol_indices(**(args | kwargs))
    assert err.value.parameter == parameter


def test_power_of_two_named_in_the_message():
    with pytest.raises(InvalidParameterError, match=r"power of 2 .*, e\.g\. 512 or 1024"):
        sobol_indices(never, ("a",), n=1000, seed=0)


@pytest.mark.parametrize(
    "output",
    [
        lambda x: x[:-1, 0],  # a row short
        lambda x: x[:, :, None],  # three axes
        lambda x: np.zeros((len(x), 0)),  # no output column
        lambda x: "many",
    ],
)
def test_wrong_output_shape(output):
    with pytest.raises(InvalidParameterError, match="must return") as err:
        sobol_indices(output, ("a", "b"), n=8, seed=0)
    assert err.value.parameter == "function"


def test_output_not_finite():
    def half(x):
        y = x[:, 0].copy()
        y[::2] = np.inf
        return y

    with pytest.raises(InvalidParameterError, match="16 of 32 rows not finite"):
        sobol_indices(half, ("a", "b"), n=8, seed=0)


def test_outputs_count_must_match():
    with pytest.raises(InvalidParameterError) as err:
        sobol_indices(lambda x: x, ("a", "b"), n=8, seed=0, outputs=("only",))
    assert err.value.parameter == "outputs"


def test_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError):
        sobol_indices(ishigami, ("x1", "x2", "x3"), n=8, seed=0, samples=3)


def test_without_salib_the_message_names_the_extra(monkeypatch):
    for name in [m for m in sys.modules if m == "SALib" or m.startswith("SALib.")]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "SALib", None)
    with pytest.raises(ImportError, match=r"pip install ccm_opt\[safety\]"):
        sobol_indices(ishigami, ("x1", "x2", "x3"), n=8, seed=0)


def test_module_imports_without_salib():
    # SALib is imported inside the functions only: no import of it at the module's top level
    import ccm_opt.studies.safety.sensitivity as module

    tree = ast.parse(inspect.getsource(module))
    top = [node for node in tree.body if isinstance(node, ast.Import | ast.ImportFrom)]
    names = [alias.name for node in top if isinstance(node, ast.Import) for alias in node.names]
    names += [node.module or "" for node in top if isinstance(node, ast.ImportFrom)]
    assert names and not any(name.split(".")[0] == "SALib" for name in names)
