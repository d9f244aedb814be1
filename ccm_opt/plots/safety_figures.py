"""Figures of the safety assessment: the probability of an outcome against a sized parameter.

Conventions of :mod:`ccm_opt.plots.style`: lengths in m; the thesis's radius keeps
:data:`~ccm_opt.plots.style.LIMIT_COLOR`, the radii of Sec. 6.4.1. matplotlib is imported when
a figure is drawn.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidParameterError
from .style import LIMIT_COLOR, REGION_COLORS, figure

__all__ = ["risk_curve_figure"]

_METRIC_LABELS = {
    "nmac": "NMAC",
    "loss_of_well_clear": "loss of well-clear",
    "sphere_violated": "sphere entered",
}
_FIELDS = (
    "candidates",
    "chosen",
    "confidence",
    "encounters",
    "estimates",
    "kkt_radius",
    "method",
    "metric",
    "nominal_speed",
    "parameter",
    "status",
    "target",
)
"""What the figure reads of a :class:`~ccm_opt.studies.safety.risk_sizing.RiskSizing`."""
_PARAMETER_LABELS = {"r_sphere": "avoidance radius", "detection_distance": "detection distance"}
_TARGET_COLOR = REGION_COLORS[2]
_CHOSEN_COLOR = REGION_COLORS[3]
_CURVE_COLOR = REGION_COLORS[1]


def risk_curve_figure(sizing, ax=None):
    """The probability of the outcome against the sized parameter, with its confidence band.

    Parameters
    ----------
    sizing : RiskSizing
        A result of :func:`~ccm_opt.studies.safety.risk_sizing.size_for_risk`.
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default a new figure's.

    Returns
    -------
    matplotlib.figure.Figure
        The estimates (line and markers, label ``"estimate"``), their interval (a band), the
        target (a horizontal dashed line), the chosen value (a vertical line, when one was
        chosen) and, on a radius axis, the thesis's radius of the nominal case (a dotted
        vertical line, when it exists).

    Raises
    ------
    InvalidParameterError
        For ``sizing`` that is not a :class:`~ccm_opt.studies.safety.risk_sizing.RiskSizing`.

    Examples
    --------
    >>> from scipy import stats
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> from ccm_opt.studies.safety.risk_sizing import size_for_risk
    >>> from ccm_opt.plots.safety_figures import risk_curve_figure
    >>> model = EncounterModel(own_speed=25.0, intruder_speed=0.0, own_course=0.0,
    ...     relative_course=0.0, own_vertical_rate=0.0, intruder_vertical_rate=0.0,
    ...     hmd=stats.uniform(-200, 400), vmd=0.0, t_cpa=12.0, turn_probability=0.0,
    ...     vertical_change_probability=0.0, detection_distance=250.0)
    >>> sizing = size_for_risk(model, 0.5, seed=0, n=4, candidates=[150.0, 160.0], dt=0.05)
    >>> fig = risk_curve_figure(sizing)
    >>> [line.get_label() for line in fig.axes[0].lines][:2]
    ['estimate', 'target P = 0.5']
    """
    # the result's fields, read as they are (the figure does not import the studies' result)
    missing = [name for name in _FIELDS if not hasattr(sizing, name)]
    if missing:
        raise InvalidParameterError(
            "sizing", type(sizing).__name__, f"must be a RiskSizing (no field {missing[0]})"
        )
    if ax is None:
        fig = figure((7, 4.5))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    x = np.asarray(sizing.candidates)
    metric = _METRIC_LABELS[sizing.metric]
    name = _PARAMETER_LABELS[sizing.parameter]
    if sizing.estimates:
        value = np.array([e.value for e in sizing.estimates])
        lower = np.array([e.lower for e in sizing.estimates])
        upper = np.array([e.upper for e in sizing.estimates])
        ax.plot(x, value, "o-", color=_CURVE_COLOR, ms=4, label="estimate")
        ax.fill_between(
            x,
            lower,
            upper,
            color=_CURVE_COLOR,
            alpha=0.2,
            lw=0,
            label=f"{sizing.confidence:.0%} interval",
        )
    ax.axhline(
        sizing.target, color=_TARGET_COLOR, ls="--", lw=1.2, label=f"target P = {sizing.target:g}"
    )
    if math.isfinite(sizing.chosen):
        ax.axvline(
            sizing.chosen,
            color=_CHOSEN_COLOR,
            lw=1.5,
            label=f"chosen {sizing.parameter} = {sizing.chosen:.4g} m",
        )
    if sizing.parameter == "r_sphere" and math.isfinite(sizing.kkt_radius):
        ax.axvline(
            sizing.kkt_radius,
            color=LIMIT_COLOR,
            ls=":",
            lw=1.5,
            label=f"thesis radius (KKT, V {sizing.nominal_speed:.3g} m/s) = "
            f"{sizing.kkt_radius:.4g} m",
        )
    ax.set_xlabel(f"{name} {sizing.parameter} [m]")
    ax.set_ylabel(f"P({metric})")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    shown = "" if sizing.status == "ok" else f"; {sizing.status.replace('_', ' ')}"
    ax.set_title(
        f"P({metric}) against the {name}: {sizing.encounters} common encounters "
        f"({sizing.method}){shown}"
    )
    return fig
