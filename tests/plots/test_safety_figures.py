"""The risk curve figure: the estimate, its band, the target, the choice, the thesis's radius."""

from __future__ import annotations

import math

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from scipy import stats

from ccm_opt.errors import InvalidParameterError
from ccm_opt.models.well_clear import NMACThresholds
from ccm_opt.plots.safety_figures import risk_curve_figure
from ccm_opt.studies.safety.encounter_model import EncounterModel
from ccm_opt.studies.safety.risk_sizing import size_for_risk

matplotlib.use("Agg")  # headless, before any figure

LEVEL = dict(
    own_speed=25.0,
    intruder_speed=0.0,
    own_course=0.0,
    relative_course=0.0,
    own_vertical_rate=0.0,
    intruder_vertical_rate=0.0,
    turn_probability=0.0,
    vertical_change_probability=0.0,
    hmd=stats.uniform(-200.0, 400.0),
    vmd=stats.uniform(-100.0, 200.0),
    detection_distance=250.0,
)
FAST = {"nmac": NMACThresholds(horizontal=100.0, vertical=100.0), "dt": 0.05}


@pytest.fixture(scope="module")
def sizing():
    model = EncounterModel(t_cpa=12.0, **LEVEL)
    out = size_for_risk(model, 0.6, seed=1, n=8, candidates=[90.0, 150.0], **FAST)
    assert out.status == "ok" and math.isfinite(out.kkt_radius)
    return out


def _line(ax, prefix):
    (line,) = [x for x in ax.lines if x.get_label().startswith(prefix)]
    return line


def test_the_figure_draws_every_element(sizing):
    fig = risk_curve_figure(sizing)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    curve = _line(ax, "estimate")
    np.testing.assert_array_equal(curve.get_xdata(), sizing.candidates)
    np.testing.assert_array_equal(curve.get_ydata(), [e.value for e in sizing.estimates])
    assert set(_line(ax, "target").get_ydata()) == {sizing.target}
    assert set(_line(ax, "chosen r_sphere").get_xdata()) == {sizing.chosen}
    assert set(_line(ax, "thesis radius").get_xdata()) == {sizing.kkt_radius}
    (band,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert band.get_label() == "95% interval"
    # the band spans the intervals: its vertices reach the largest upper bound
    top = band.get_paths()[0].vertices[:, 1].max()
    assert top == pytest.approx(max(e.upper for e in sizing.estimates), rel=1e-12)
    assert ax.get_legend() is not None
    assert ax.get_xlabel() == "avoidance radius r_sphere [m]"
    plt.close(fig)


def test_the_result_plots_itself_on_given_axes(sizing):
    fig = plt.figure()
    ax = fig.add_subplot()
    assert sizing.plot(ax=ax) is fig
    assert any(x.get_label() == "estimate" for x in ax.lines)
    plt.close(fig)


def test_no_choice_and_a_distance_axis_draw_no_vertical_marks():
    model = EncounterModel(t_cpa=12.0, r_sphere=120.0, **LEVEL)
    out = size_for_risk(
        model, 0.01, seed=0, n=2, parameter="detection_distance", candidates=[200.0], **FAST
    )
    assert out.status == "no_candidate_meets_target"
    fig = risk_curve_figure(out)
    labels = [x.get_label() for x in fig.axes[0].lines]
    assert labels == ["estimate", "target P = 0.01"]
    assert "no candidate meets target" in fig.axes[0].get_title()
    plt.close(fig)


def test_a_figure_needs_a_risk_sizing():
    with pytest.raises(InvalidParameterError) as err:
        risk_curve_figure({"candidates": [1.0]})
    assert err.value.parameter == "sizing"
