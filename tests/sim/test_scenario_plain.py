"""A plain scenario's cheap checks against the general path of ``Scenario.__post_init__``.

A planar scenario with one obstacle at rest and its numbers as Python floats is checked by
comparisons of floats (``Scenario._plain``); the general path, every check of
``ccm_opt._validation`` in turn, is the reference: with it forced (``_plain`` answering no),
the same inputs must give the same fields, of the same types, or the same error, word for
word.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.geometry import G0
from ccm_opt.sim.obstacles import Obstacle
from ccm_opt.sim.scenario import Scenario
from ccm_opt.sim.vehicles import Vehicle
from ccm_opt.studies.experiment import case_scenario


def _built(general: bool, make, *args, **kwargs):
    """What ``make(*args, **kwargs)`` gives (a scenario or an error), by the general path
    (``_plain`` answering no) or with the plain one."""
    with pytest.MonkeyPatch.context() as m:
        if general:
            m.setattr(Scenario, "_plain", lambda self: False)
        try:
            return make(*args, **kwargs)
        except InvalidParameterError as err:
            return err


def _same(fast, slow) -> None:
    """Two outcomes alike: the same error text, or the same fields of the same types."""
    assert type(fast) is type(slow)
    if isinstance(slow, Exception):
        assert str(fast) == str(slow)
        return
    for f in dataclasses.fields(Scenario):
        a, b = getattr(fast, f.name), getattr(slow, f.name)
        assert type(a) is type(b), f.name
        assert repr(a) == repr(b), f.name
        if isinstance(b, tuple):
            assert [type(x) for x in a] == [type(x) for x in b], f.name
    assert fast == slow and hash(fast) == hash(slow)


def _took_plain_path(make, *args, **kwargs) -> bool:
    """Whether building the scenario took the plain path."""
    taken, plain = [], Scenario._plain
    with pytest.MonkeyPatch.context() as m:
        m.setattr(Scenario, "_plain", lambda self: taken.append(plain(self)) or taken[-1])
        make(*args, **kwargs)
    return taken == [True]


def test_the_experiments_case_takes_the_plain_path():
    # the guards below mean something only if the plain path is taken where it should be
    assert _took_plain_path(case_scenario, 75.0, 300.0, 157.0)
    ints = ((0, 0, 0), (75, 0, 0), Obstacle((300, 0, 0)), 157, 300)
    assert not _took_plain_path(Scenario, *ints)
    floats = ((0.0, 0.0, 0.0), (75.0, 0.0, 0.0), Obstacle((300.0, 0.0, 0.0)), 157.0, 300.0)
    assert _took_plain_path(Scenario, *floats)
    assert not _took_plain_path(Scenario, *floats, plane="3d")


def _check(start, velocity, ahead, off, radius, r_sphere, dd, plane, turn, limits) -> None:
    """The obstacle ahead along the velocity's horizontal part, offset; both paths alike."""
    h = math.hypot(velocity[0], velocity[1])
    u = (velocity[0] / h, velocity[1] / h) if math.isfinite(h) and h > 0 else (1.0, 0.0)
    base = [x if abs(x) < 1e3 else 0.0 for x in start]  # a start at the edges: near 0
    center = (
        base[0] + ahead * u[0] - off[0] * u[1],
        base[1] + ahead * u[1] + off[0] * u[0],
        base[2] + off[1],
    )
    vehicle = Vehicle(a_max=5 * G0, speed_min=limits[0], speed_max=limits[1])
    args = (start, velocity, Obstacle(center, radius), r_sphere, dd)
    kwargs = dict(plane=plane, turn=turn, vehicle=vehicle)
    _same(_built(False, Scenario, *args, **kwargs), _built(True, Scenario, *args, **kwargs))


coordinate = st.floats(-1e3, 1e3, allow_nan=False)
speed = st.floats(-100.0, 100.0)
starts = st.tuples(coordinate, coordinate, st.sampled_from([0.0, -0.0, 5.0]))
offsets = st.tuples(st.floats(-300.0, 300.0), st.sampled_from([0.0, 5.0, -40.0]))


@settings(max_examples=300, deadline=None)
@given(
    start=starts,
    velocity=st.tuples(speed, speed, st.sampled_from([0.0, -0.0]) | speed),
    ahead=st.floats(-200.0, 2000.0),
    off=offsets,
    radius=st.sampled_from([0.0, 5.0, 49.0]),
    r_sphere=st.floats(50.0, 299.0),
    dd=st.sampled_from([300.0, 600.0]),
    plane=st.sampled_from(["horizontal", "vertical"]),
    turn=st.sampled_from([None, "right", "left", "up", "down"]),
)
def test_a_plain_scenario_is_the_general_paths(
    start, velocity, ahead, off, radius, r_sphere, dd, plane, turn
):
    _check(start, velocity, ahead, off, radius, r_sphere, dd, plane, turn, (0.0, math.inf))


odd = [0.0, -0.0, 1e-9, -3.0, 1e49, 1e51, math.inf, math.nan]  # edges, and beyond them


@settings(max_examples=300, deadline=None)
@given(
    start=starts | st.sampled_from([(math.nan, 0.0, 0.0), (2e50, 0.0, 0.0), (1e50, 0.0, 0.0)]),
    velocity=st.tuples(st.sampled_from(odd) | speed, st.sampled_from(odd), st.sampled_from(odd)),
    ahead=st.floats(-200.0, 2000.0),
    off=offsets,
    radius=st.sampled_from([0.0, 1e-60, 5.0, 60.0]),
    r_sphere=st.sampled_from([50.0, 60.0, 1e-60, 1e60, 300.0]),
    dd=st.sampled_from([300.0, 150.0, 1e60, math.nan, math.inf]),
    plane=st.sampled_from(["horizontal", "vertical"]),
    turn=st.sampled_from([None, "right", "up", 3]),
    limits=st.sampled_from([(0.0, math.inf), (30.0, 80.0), (1e-9, 1e-9)]),
)
def test_a_scenario_at_the_edges_is_refused_alike(
    start, velocity, ahead, off, radius, r_sphere, dd, plane, turn, limits
):
    _check(start, velocity, ahead, off, radius, r_sphere, dd, plane, turn, limits)


@pytest.mark.parametrize(
    ("speed", "dd", "rs"),
    [
        (75.0, 300.0, 157.0),
        (75.0, 300.0, 300.0),  # r_sphere at dd
        (75.0, 300.0, 400.0),
        (0.0, 300.0, 157.0),
        (-30.0, 300.0, 157.0),  # flying away: a case all the same
        (1e60, 300.0, 157.0),
        (math.nan, 300.0, 157.0),
        (75.0, 1e60, 157.0),
        (75.0, 300.0, 1e-60),
        (75.0, math.inf, 157.0),
        (75.0, 1e-40, 1e-45),
    ],
)
def test_a_case_of_the_experiment_is_the_general_paths(speed, dd, rs):
    args = (case_scenario, speed, dd, rs)
    _same(_built(False, *args), _built(True, *args))


def test_a_list_is_normalized_like_a_tuple():
    args = ([0.0, 0.0, 10.0], [30.0, 30.0, 0.0], Obstacle([150.0, 150.0, 10.0]), 50.0, 75.0)
    fast, slow = _built(False, Scenario, *args), _built(True, Scenario, *args)
    _same(fast, slow)
    assert fast.start == (0.0, 0.0, 10.0)
