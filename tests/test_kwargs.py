"""Every public function that takes ``**kwargs`` refuses a keyword it does not know.

Python's convention for an unknown keyword is :class:`TypeError`; a function that passes
``**options`` on (to Ipopt, to the integrator, to ``simulate``) must not swallow a misspelt
one. The functions are found by inspection of ``ccm_opt.__all__`` and every subpackage's
``__all__`` (functions, and the methods of public classes), and the list of those tested must
equal the list found: a new ``**kwargs`` function cannot escape this test.
"""

from __future__ import annotations

import importlib
import inspect
import math
import pkgutil

import matplotlib
import pytest
import scipy.stats

import ccm_opt
import ccm_opt.studies.safety
from ccm_opt import G0, Obstacle, Scenario
from ccm_opt.studies.thesis import scenario as thesis_scenario

matplotlib.use("Agg")

A5 = 5 * G0


def _packages():
    """``ccm_opt`` and every subpackage (the modules whose ``__all__`` is public)."""
    found = [ccm_opt]
    for info in pkgutil.walk_packages(ccm_opt.__path__, "ccm_opt."):
        if info.ispkg:
            found.append(importlib.import_module(info.name))
    return found


def _takes_kwargs(function) -> bool:
    try:
        parameters = inspect.signature(function).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.kind is p.VAR_KEYWORD for p in parameters)


def _own(member):
    """The plain function behind a member of a class (method, classmethod, staticmethod)."""
    function = getattr(member, "__func__", member)
    ours = inspect.isfunction(function) and function.__module__.startswith("ccm_opt")
    return function if ours else None


def kwargs_functions() -> list[str]:
    """``module.qualname`` of every public function or public method taking ``**kwargs``."""
    found = set()
    for package in _packages():
        for name in getattr(package, "__all__", []):
            obj = getattr(package, name)
            if inspect.isfunction(obj) and _takes_kwargs(obj):
                found.add(f"{obj.__module__}.{obj.__qualname__}")
            elif inspect.isclass(obj) and obj.__module__.startswith("ccm_opt"):
                for attr, member in inspect.getmembers(obj):
                    if attr.startswith("_") and attr != "__init__":
                        continue
                    function = _own(member)
                    if function is not None and _takes_kwargs(function):
                        found.add(f"{function.__module__}.{function.__qualname__}")
    return sorted(found)


def _static_3d() -> Scenario:
    return Scenario([0, 0, 0], [30, 0, 0], Obstacle([300, 12, -6]), 50.0, 150.0, plane="3d")


def _small_sweep():
    return ccm_opt.sweep([50.0, 75.0], [300.0, 400.0], 50.0, A5)


def _plot_flown_direction(**bogus):
    from ccm_opt.plots.dynamics_figures import plot_flown_direction

    return plot_flown_direction(_static_3d(), **bogus)


def _plot_ccm_vs_optimal(**bogus):
    from ccm_opt.plots.optimization_figures import plot_ccm_vs_optimal

    return plot_ccm_vs_optimal(thesis_scenario(1), **bogus)


# each called with minimal valid arguments; the bogus keyword is added by the test
CALLS = {
    "ccm_opt.ocp.driver.compare_with_optimal": lambda **kw: ccm_opt.compare_with_optimal(
        thesis_scenario(1), **kw
    ),
    "ccm_opt.ocp.driver.optimal_avoidance": lambda **kw: ccm_opt.optimal_avoidance(
        thesis_scenario(1), **kw
    ),
    "ccm_opt.optimize.intruder_radius.optimize_encounter": lambda **kw: ccm_opt.optimize_encounter(
        75.0, 600.0, 50.0, A5, 25.0, math.pi / 2, **kw
    ),
    "ccm_opt.optimize.intruder_radius.optimize_encounter_batch": lambda **kw: (
        ccm_opt.optimize_encounter_batch(75.0, 600.0, 50.0, A5, 25.0, math.pi / 2, **kw)
    ),
    "ccm_opt.optimize.joint.optimize_speed_and_radius": lambda **kw: (
        ccm_opt.optimize_speed_and_radius(300.0, 50.0, A5, 20.0, 90.0, **kw)
    ),
    "ccm_opt.optimize.joint.pareto_front": lambda **kw: ccm_opt.pareto_front(
        300.0, 50.0, A5, 20.0, 90.0, n_points=3, **kw
    ),
    "ccm_opt.optimize.radius.optimize_radius": lambda **kw: ccm_opt.optimize_radius(
        75.0, 300.0, 50.0, A5, **kw
    ),
    "ccm_opt.optimize.radius.optimize_radius_batch": lambda **kw: ccm_opt.optimize_radius_batch(
        75.0, 300.0, 50.0, A5, **kw
    ),
    "ccm_opt.plots.dynamics_figures.plot_flown_direction": _plot_flown_direction,
    "ccm_opt.plots.optimization_figures.plot_ccm_vs_optimal": _plot_ccm_vs_optimal,
    "ccm_opt.sim.keeping.keep_sphere": lambda **kw: ccm_opt.keep_sphere(thesis_scenario(1), **kw),
    "ccm_opt.sim.replay.flight.simulate": lambda **kw: ccm_opt.simulate(thesis_scenario(1), **kw),
    "ccm_opt.sim.replay.settings.ReplaySettings.__init__": lambda **kw: ccm_opt.ReplaySettings(
        **kw
    ),
    "ccm_opt.sim.scenario.Scenario.replace": lambda **kw: thesis_scenario(1).replace(**kw),
    "ccm_opt.studies.safety.encounter_model.Proposal.__init__": lambda **kw: (
        ccm_opt.studies.safety.Proposal(hmd=scipy.stats.norm(0.0, 100.0), **kw)
    ),
    "ccm_opt.studies.safety.risk_sizing.size_for_risk": lambda **kw: (
        ccm_opt.studies.safety.size_for_risk(
            ccm_opt.studies.safety.EncounterModel(), 0.1, seed=1, **kw
        )
    ),
    "ccm_opt.studies.comparisons.compare_directions": lambda **kw: ccm_opt.compare_directions(
        ((0.0, 0.0),), **kw
    ),
    "ccm_opt.studies.comparisons.compare_forms": lambda **kw: ccm_opt.compare_forms(
        thesis_scenario(3), **kw
    ),
    "ccm_opt.studies.experiment.direct_experimentation": lambda **kw: (
        ccm_opt.direct_experimentation([75.0], [150.0], 300.0, 50.0, A5, **kw)
    ),
    "ccm_opt.studies.fields.field_study": lambda **kw: ccm_opt.field_study(
        [1.0], seeds=range(1), **kw
    ),
    "ccm_opt.studies.fields.fly_field": lambda **kw: ccm_opt.fly_field(
        ccm_opt.random_field(1.0), **kw
    ),
    "ccm_opt.studies.flown_plane.flown_direction": lambda **kw: ccm_opt.flown_direction(
        _static_3d(), **kw
    ),
    "ccm_opt.studies.sweeps.run.SweepResult.plot": lambda **kw: _small_sweep().plot(**kw),
    "ccm_opt.studies.sweeps.run.sweep_fields": lambda **kw: ccm_opt.sweep_fields(
        [1.0], seeds=1, **kw
    ),
}


def test_every_kwargs_function_is_tested():
    assert sorted(CALLS) == kwargs_functions()


@pytest.mark.parametrize("name", sorted(CALLS))
def test_an_unknown_keyword_raises_type_error(name):
    with pytest.raises(TypeError, match="bogus_keyword"):
        CALLS[name](bogus_keyword=1)
