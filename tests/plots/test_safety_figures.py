"""The safety figures: the risk curve (the estimate, its band, the target, the choice, the
thesis's radius), the encounter geometry, the risk ratios and the worst encounters flown."""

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


# --- the encounter geometry: the drawn and the reweighted densities of the miss distances


def _stairs(ax):
    from matplotlib.patches import StepPatch

    return {p.get_label(): p for p in ax.patches if isinstance(p, StepPatch)}


def test_the_geometry_figure_draws_both_densities_and_reweights_to_the_nominal_model():
    from scipy import stats as st

    from ccm_opt.plots.safety_figures import encounter_geometry_figure
    from ccm_opt.studies.safety.encounter_model import Proposal

    model = EncounterModel(**LEVEL, t_cpa=12.0)
    near = Proposal(hmd=st.norm(0.0, 120.0))
    sample = model.sample(2048, seed=2, proposal=near)
    fig = encounter_geometry_figure(sample, bins=8)
    hmd_ax, vmd_ax = fig.axes
    assert [hmd_ax.get_xlabel(), vmd_ax.get_xlabel()] == ["HMD (signed) [m]", "VMD [m]"]
    for ax, name in ((hmd_ax, "hmd"), (vmd_ax, "vmd")):
        patches = _stairs(ax)
        assert set(patches) == {"drawn", "weighted (nominal model)"}
        values = sample.parameters[name].to_numpy()
        drawn, edges = patches["drawn"].get_data()[:2]
        # the drawn density is numpy's own density histogram (an independent formulation)
        expected, _ = np.histogram(values, bins=edges, density=True)
        np.testing.assert_allclose(drawn, expected, rtol=1e-12)
        weighted = patches["weighted (nominal model)"].get_data()[0]
        assert np.sum(weighted * np.diff(edges)) == pytest.approx(1.0, rel=1e-12)
    # the nominal HMD is uniform on [-200, 200]: each bin's weighted density is its overlap
    # with the support over 400 m and its width (draws outside it weigh 0), within the
    # sampling error of 2048 draws in 8 bins
    weighted, edges = _stairs(hmd_ax)["weighted (nominal model)"].get_data()[:2]
    overlap = np.clip(np.minimum(edges[1:], 200.0) - np.maximum(edges[:-1], -200.0), 0.0, None)
    np.testing.assert_allclose(weighted, overlap / (400.0 * np.diff(edges)), atol=0.3 / 400.0)
    plt.close(fig)


def test_an_unweighted_sample_draws_the_same_density_twice():
    from ccm_opt.plots.safety_figures import encounter_geometry_figure

    sample = EncounterModel(**LEVEL, t_cpa=12.0).sample(64, seed=0)
    fig = encounter_geometry_figure(sample)
    for ax in fig.axes:
        patches = _stairs(ax)
        np.testing.assert_array_equal(
            patches["drawn"].get_data()[0], patches["weighted (nominal model)"].get_data()[0]
        )
    plt.close(fig)


def test_the_geometry_figure_refuses_what_is_not_a_sample_and_bad_bins():
    import pandas as pd

    from ccm_opt.plots.safety_figures import encounter_geometry_figure

    with pytest.raises(InvalidParameterError) as err:
        encounter_geometry_figure(pd.DataFrame({"hmd": [1.0]}))
    assert err.value.parameter == "sample"
    sample = EncounterModel(**LEVEL, t_cpa=12.0).sample(4, seed=0)
    for bins in (0, 2.5, True):
        with pytest.raises(InvalidParameterError) as err:
            encounter_geometry_figure(sample, bins=bins)
        assert err.value.parameter == "bins"


# --- risk ratios: across laws (error bars) and against a parameter (a band)


@pytest.fixture(scope="module")
def ratios():
    from ccm_opt.studies.safety.estimators import risk_ratio

    unmitigated = np.array([1, 1, 1, 1, 0, 0, 1, 1, 0, 0], dtype=bool)
    return {
        "half": risk_ratio(np.array([1, 0, 1, 0, 0, 0, 1, 0, 0, 0], bool), unmitigated),
        "same": risk_ratio(unmitigated, unmitigated),
        # weighted, no event with the law: a ratio of 0 without an upper bound
        "none": risk_ratio(np.zeros(10, bool), unmitigated, np.full(10, 0.5)),
        "no events": risk_ratio(np.zeros(10, bool), np.zeros(10, bool)),
    }


def test_ratios_across_laws_are_markers_with_their_asymmetric_error_bars(ratios):
    from ccm_opt.plots.safety_figures import risk_ratio_figure

    half = ratios["half"]
    assert half.ratio == pytest.approx(0.5)  # 3 events with the law against 6 without
    assert half.upper - half.ratio != pytest.approx(half.ratio - half.lower)
    fig = risk_ratio_figure({"half": half, "same": ratios["same"]})
    (ax,) = fig.axes
    assert [t.get_text() for t in ax.get_xticklabels()] == ["half", "same"]
    (container,) = ax.containers
    marks = container.lines[0]
    np.testing.assert_allclose(marks.get_ydata(), [0.5, 1.0])
    (bars,) = container.lines[2]
    ends = np.array([seg[:, 1] for seg in bars.get_segments()])
    np.testing.assert_allclose(ends[0], [half.lower, half.upper], rtol=1e-12)
    assert set(_line(ax, "no change").get_ydata()) == {1.0}
    assert ax.get_title() == "Risk ratios over the same encounters"
    plt.close(fig)


def test_ratios_without_an_estimate_or_an_interval_are_named(ratios):
    from ccm_opt.plots.safety_figures import risk_ratio_figure

    assert ratios["none"].ratio == 0.0 and not math.isfinite(ratios["none"].upper)
    assert math.isnan(ratios["no events"].ratio)
    fig = risk_ratio_figure(ratios)
    (ax,) = fig.axes
    marks = ax.containers[0].lines[0]
    np.testing.assert_allclose(marks.get_ydata(), [0.5, 1.0, 0.0])  # the nan ratio left out
    assert "no estimate: no events" in ax.get_title()
    assert "no interval: none" in ax.get_title()
    plt.close(fig)


def test_ratios_against_a_parameter_are_a_line_and_a_band_in_order(ratios):
    from ccm_opt.plots.safety_figures import risk_ratio_figure

    fig = plt.figure()
    ax = fig.add_subplot()
    out = risk_ratio_figure([ratios["same"], ratios["half"]], [30.0, 10.0], name="tau [s]", ax=ax)
    assert out is fig
    line = _line(ax, "risk ratio")
    np.testing.assert_array_equal(line.get_xdata(), [10.0, 30.0])
    np.testing.assert_allclose(line.get_ydata(), [0.5, 1.0])
    (band,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert band.get_label() == "95% interval"
    top = band.get_paths()[0].vertices[:, 1].max()
    assert top == pytest.approx(max(ratios["half"].upper, ratios["same"].upper), rel=1e-12)
    assert ax.get_xlabel() == "tau [s]"
    plt.close(fig)


def test_the_ratio_figure_refuses_bad_input_naming_the_parameter(ratios):
    from ccm_opt.plots.safety_figures import risk_ratio_figure

    for bad in ([], {}, [1.0], {"law": object()}):
        with pytest.raises(InvalidParameterError) as err:
            risk_ratio_figure(bad)
        assert err.value.parameter == "ratios"
    for values in ([1.0], [1.0, np.nan], "ab", 3.0):
        with pytest.raises(InvalidParameterError) as err:
            risk_ratio_figure([ratios["half"], ratios["same"]], values)
        assert err.value.parameter == "values"


# --- the worst encounters flown


@pytest.fixture(scope="module")
def encounters():
    from ccm_opt import simulate
    from ccm_opt.studies.encounters import intruder_scenario
    from ccm_opt.studies.safety.measurement import unmitigated_flight

    out = []
    for name in ("head-on", "crossing"):
        s = intruder_scenario(name, 25.0, r_sphere=200.0, detection_distance=800.0)
        out.append((s, simulate(s, t_final=40.0, dt=0.1), unmitigated_flight(s, 40.0, 0.1)))
    return out


def test_the_worst_encounters_draw_both_own_tracks_and_the_intruder(encounters):
    from ccm_opt.plots.safety_figures import worst_encounters_figure

    fig = worst_encounters_figure(encounters, labels=["a", "b"])
    assert len(fig.axes) == 2
    for ax, (scenario, flown, straight), title in zip(fig.axes, encounters, "ab", strict=True):
        assert ax.get_title() == title
        law = _line(ax, "with the law")
        # east right, north up
        np.testing.assert_array_equal(law.get_xdata(), flown.position[:, 1])
        np.testing.assert_array_equal(law.get_ydata(), flown.position[:, 0])
        np.testing.assert_array_equal(_line(ax, "unequipped").get_xdata(), straight.position[:, 1])
        intruder = scenario.obstacle.position(flown.t)
        np.testing.assert_array_equal(_line(ax, "intruder").get_ydata(), intruder[:, 0])
        ring = _line(ax, "sphere at the closest sample")
        k = np.argmin(np.linalg.norm(flown.position - intruder, axis=1))
        centre = intruder[k]
        radius = np.hypot(ring.get_xdata() - centre[1], ring.get_ydata() - centre[0])
        np.testing.assert_allclose(radius, scenario.r_sphere, rtol=1e-12)
    assert fig.axes[0].get_legend() is not None
    plt.close(fig)


def test_five_encounters_take_two_rows_and_hide_the_spare_axes(encounters):
    from ccm_opt.plots.safety_figures import worst_encounters_figure

    fig = worst_encounters_figure([encounters[0]] * 5)
    assert len(fig.axes) == 8
    assert [ax.axison for ax in fig.axes] == [True] * 5 + [False] * 3
    assert fig.axes[4].get_title() == "encounter 4"
    plt.close(fig)


def test_the_worst_encounters_figure_refuses_bad_input_naming_the_parameter(encounters):
    from ccm_opt.plots.safety_figures import worst_encounters_figure

    s, flown, straight = encounters[0]
    for bad in ([], [encounters[0]] * 9, [(s, flown)], [(flown, flown, straight)], 3):
        with pytest.raises(InvalidParameterError) as err:
            worst_encounters_figure(bad)
        assert err.value.parameter == "encounters"
    for labels in (["one", "two"], "a"):
        with pytest.raises(InvalidParameterError) as err:
            worst_encounters_figure([encounters[0]], labels=labels)
        assert err.value.parameter == "labels"
