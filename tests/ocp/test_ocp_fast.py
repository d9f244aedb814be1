"""The fast path of the optimal trajectory: fatrop on the stage-wise transcription, its
compiled functions and their cache."""

import numpy as np
import pytest

from ccm_opt import InvalidParameterError, Obstacle, Scenario, Vehicle, _cache
from ccm_opt.models.geometry import G0
from ccm_opt.ocp import driver, reflight, stagewise
from ccm_opt.ocp.driver import optimal_avoidance
from ccm_opt.studies.thesis import study_scenario

_COMPILER = _cache._compiler  # the machine's, before the fixture below takes it away


@pytest.fixture(autouse=True)
def no_compile(monkeypatch, tmp_path):
    """Keep the compiler off the tests' path: the solver's functions uncompiled (a cached
    solver built compiled elsewhere in this process is dropped), the cache in tmp_path."""
    monkeypatch.setenv("CCM_OPT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(_cache, "_compiler", lambda: None)
    stagewise.build_stagewise.cache_clear()
    yield
    stagewise.build_stagewise.cache_clear()


@pytest.mark.parametrize("dd", [200.0, 500.0, 1000.0])
def test_fatrop_matches_ipopt_on_table5(dd):
    scenario = study_scenario(75.0, dd)
    ipopt = optimal_avoidance(scenario)
    fast = optimal_avoidance(scenario, solver="fatrop")  # uncompiled: nothing compiled unasked
    assert fast.feasible and ipopt.feasible, (fast.status, fast.detail)
    assert abs(fast.energy - ipopt.energy) <= 5e-4 * ipopt.energy
    assert abs(fast.duration - ipopt.duration) <= 5e-4 * ipopt.duration
    # the same clearance margin fixed point, and the re-flight lands on the rejoin point
    assert fast.margin == pytest.approx(ipopt.margin, rel=2e-2)
    assert fast.rejoin_error <= 1e-3 and fast.rejoin_heading_error <= 1e-6


def test_fatrop_in_3d_matches_ipopt():
    s = Scenario(
        [0, 0, 0],
        [75, 0, 0],
        Obstacle([700, 20, 0], 50.0),
        "optimal",
        300.0,
        vehicle=Vehicle(a_max=5 * G0),
    )
    ipopt = optimal_avoidance(s, space="3d")
    fast = optimal_avoidance(s, space="3d", solver="fatrop")
    assert fast.feasible
    assert abs(fast.energy - ipopt.energy) <= 5e-4 * ipopt.energy


def test_missing_compiler_falls_back_with_a_warning():
    with pytest.warns(RuntimeWarning, match="uncompiled"):
        solver, layout = stagewise.build_stagewise(8, 1, 2, None, "build")
    assert not layout["compiled"]
    assert solver.size_in("x0")[0] == 8 * layout["step"] + layout["nx"]


def test_a_failing_compiler_falls_back_with_a_warning(monkeypatch):
    monkeypatch.setattr(_cache, "_compiler", lambda: "false")  # exits 1, compiles nothing
    with pytest.warns(RuntimeWarning, match="compiling ocp_stagewise"):
        _, layout = stagewise.build_stagewise(8, 1, 2, None, "build")
    assert not layout["compiled"]


def test_a_cached_library_that_is_no_fatrop_nlp_falls_back_with_a_warning(tmp_path, monkeypatch):
    # the cache hands over a library with the right name but none of the NLP's functions (a
    # library built under the key from another source): fatrop solves uncompiled, with one
    # warning, instead of raising CasADi's "Could not find any function/symbol" error
    monkeypatch.setattr(_cache, "_compiler", _COMPILER)  # this test compiles its library
    lib = _cache.cached_library("not_an_nlp", "int not_an_nlp(void) { return 0; }\n")
    if lib is None:
        pytest.skip("no working C compiler")
    monkeypatch.setattr(stagewise, "cached_library", lambda *args, **kwargs: lib)
    with pytest.warns(_cache.CacheWarning, match="is not a fatrop NLP"):
        solver, layout = stagewise.build_stagewise(8, 1, 2, None, "build")
    assert not layout["compiled"]
    assert solver.size_in("x0")[0] == 8 * layout["step"] + layout["nx"]


def test_bad_solver_name_is_refused():
    with pytest.raises(InvalidParameterError, match="solver") as err:
        optimal_avoidance(study_scenario(75.0, 400.0), solver="acados")
    assert err.value.parameter == "solver"


def test_fatrop_takes_no_ipopt_options():
    with pytest.raises(TypeError, match="max_iter"):
        optimal_avoidance(study_scenario(75.0, 400.0), solver="fatrop", max_iter=5)


def test_nothing_is_compiled_unasked(monkeypatch):
    def refuse():
        raise AssertionError("a compiler was looked for")

    monkeypatch.setattr(_cache, "_compiler", refuse)
    _, layout = stagewise.build_stagewise(8, 1, 2, None, True)  # looks the library up only
    assert not layout["compiled"]


def test_hermite_samples_of_a_circle_are_within_their_error_bound():
    # uniform circular flight, radius 50 m at 75 m/s: r'''' = V**4 / R**3, exact samples
    radius, speed = 50.0, 75.0
    omega = speed / radius
    t = np.linspace(0.0, 2.0, 41)

    def at(time):
        return radius * np.column_stack([np.sin(omega * time), 1 - np.cos(omega * time)])

    vel = speed * np.column_stack([np.cos(omega * t), np.sin(omega * t)])
    times, path = reflight._hermite(t, at(t), vel, 10)
    assert times.size == 40 * 10 + 1 and times[-1] == t[-1]
    h = t[1] - t[0]
    bound = h**4 / 384 * speed**4 / radius**3
    assert np.max(np.linalg.norm(path - at(times), axis=1)) <= bound


@pytest.mark.parametrize("dd", [200.0, 1000.0])
def test_fast_reflight_agrees_with_the_reference_flight(dd, monkeypatch):
    # the cached local-frame re-flight (ramps, coarse outputs and Hermite samples) against
    # the reference CVODES flight in the world frame (tolerance 1e-11, 4001 outputs)
    seen = {}
    fast = driver._resimulate_fast

    def spy(*args):
        seen["args"] = args
        return fast(*args)

    monkeypatch.setattr(reflight, "_resimulate_fast", spy)  # what the fatrop method flies
    optimal_avoidance(study_scenario(75.0, dd), solver="fatrop")
    ours, ref = fast(*seen["args"]), driver._resimulate(*seen["args"])
    assert ours[0] == pytest.approx(ref[0], abs=1e-5)
    assert abs(ours[1] - ref[1]) <= 1e-4  # m, both far inside 1e-6 of the track length
    assert abs(ours[2] - ref[2]) <= 1e-6  # rad


def test_clearance_read_on_the_steps_that_can_hold_it_equals_the_least_of_all_samples():
    # the pruned search gives the least of every Hermite sample, the same number
    rng = np.random.default_rng(11)
    frame, origin = np.eye(3), np.zeros(3)
    for trial in range(20):
        xs = np.linspace(0.0, 600.0, 401)
        amp, width = rng.uniform(20, 90), rng.uniform(80, 250)
        y = amp * np.exp(-(((xs - 300) / width) ** 2))
        dy = np.gradient(y, xs)
        t = np.cumsum(np.r_[0.0, np.diff(xs)]) / 75.0
        value = np.column_stack([t, xs, y])
        slope = np.column_stack([np.full_like(xs, 1 / 75.0), np.ones_like(xs), dy])
        center = np.array([rng.uniform(200, 400), rng.uniform(-20, 40), rng.uniform(-5, 5)])
        _, fine = reflight._hermite(xs, value, slope, reflight._REFLIGHT_REFINE)
        every = float(
            np.sqrt(np.min(reflight._squared_distance(center, fine[:, 1:], frame, origin, 2)))
        )
        pruned = reflight._least_distance_static(center, xs, value, slope, frame, origin, 2)
        assert pruned == every, trial
