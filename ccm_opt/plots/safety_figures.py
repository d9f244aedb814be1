"""Figures of the safety assessment: the risk curve of a sized parameter, the encounter
geometry of a sample, risk ratios with their intervals, and the worst encounters flown.

Conventions of :mod:`ccm_opt.plots.style`: lengths in m; the thesis's radius keeps
:data:`~ccm_opt.plots.style.LIMIT_COLOR`, the radii of Sec. 6.4.1. The results are read by
their fields (the figures do not import the studies that make them). matplotlib is imported
when a figure is drawn.
"""

from __future__ import annotations

import math

import numpy as np

from .._validation import whole_number
from ..errors import InvalidParameterError
from .style import LIMIT_COLOR, REGION_COLORS, figure

__all__ = [
    "encounter_geometry_figure",
    "risk_curve_figure",
    "risk_ratio_figure",
    "worst_encounters_figure",
]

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


_RAW_COLOR = REGION_COLORS[4]
_WEIGHTED_COLOR = REGION_COLORS[1]
_SAMPLE_FIELDS = ("parameters", "weights")
"""What the geometry figure reads of an :class:`~ccm_opt.studies.safety.EncounterSample`."""
_RATIO_FIELDS = ("ratio", "lower", "upper", "confidence", "status")
"""What the ratio figure reads of a :class:`~ccm_opt.studies.safety.RiskRatio`."""


def _weighted_density(values, weights, edges):
    """Self-normalised density of weighted values over the bins ``edges`` (shape (m,))."""
    mass, _ = np.histogram(values, bins=edges, weights=weights)
    total = float(np.sum(weights))
    return mass / (total * np.diff(edges)) if total > 0 else np.zeros_like(mass, dtype=float)


def encounter_geometry_figure(sample, bins=20):
    """The miss distances of an encounter sample, as drawn and as the weights restore them.

    Parameters
    ----------
    sample : EncounterSample
        A sample of :meth:`~ccm_opt.studies.safety.EncounterModel.sample` (its
        ``parameters`` table with columns ``hmd`` and ``vmd``, and its ``weights``).
    bins : int, default 20
        Number of histogram bins of each panel, at least 1.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes, the signed horizontal miss distance (HMD) and the vertical miss distance
        (VMD). Each holds the density of the drawn encounters (a grey step histogram,
        label ``"drawn"``) and the weighted density (label ``"weighted (nominal model)"``).

    Raises
    ------
    InvalidParameterError
        For ``sample`` that is not an encounter sample (no ``parameters``, ``weights``, or no
        ``hmd``/``vmd`` column), and ``bins`` below 1 or not an integer.

    Notes
    -----
    Over bins :math:`[e_j, e_{j+1})`, the drawn density is
    :math:`h_j = n_j / (n (e_{j+1} - e_j))` and the weighted one
    :math:`\\tilde h_j = \\sum_{i \\in j} w_i / ((e_{j+1} - e_j) \\sum_i w_i)`, the
    self-normalised importance-sampling estimate of the nominal density: with
    :math:`w = p / q` for draws from the proposal :math:`q`,
    :math:`E_q[w \\, 1_j] = P_p(j)`. Without a proposal every weight is 1 and the two
    coincide. A weight of 0 (a proposal's draw outside the nominal support) adds nothing.

    Examples
    --------
    >>> from scipy import stats
    >>> from ccm_opt.studies.safety import EncounterModel, Proposal
    >>> from ccm_opt.plots.safety_figures import encounter_geometry_figure
    >>> near = Proposal(hmd=stats.norm(0, 250), vmd=stats.norm(0, 50))
    >>> sample = EncounterModel().sample(64, seed=0, proposal=near)
    >>> fig = encounter_geometry_figure(sample, bins=8)
    >>> [ax.get_xlabel() for ax in fig.axes]
    ['HMD (signed) [m]', 'VMD [m]']
    """
    missing = [name for name in _SAMPLE_FIELDS if not hasattr(sample, name)]
    columns = getattr(getattr(sample, "parameters", None), "columns", ())
    missing += [name for name in ("hmd", "vmd") if not missing and name not in columns]
    if missing:
        raise InvalidParameterError(
            "sample", type(sample).__name__, f"must be an EncounterSample (no {missing[0]})"
        )
    bins = whole_number("bins", bins)
    weights = np.asarray(sample.weights, dtype=float)
    fig = figure((10, 4))
    axes = fig.subplots(1, 2)
    for ax, name, label in zip(axes, ("hmd", "vmd"), ("HMD (signed)", "VMD"), strict=True):
        values = sample.parameters[name].to_numpy(dtype=float)
        edges = np.histogram_bin_edges(values, bins=bins)
        drawn = _weighted_density(values, np.ones_like(values), edges)
        weighted = _weighted_density(values, weights, edges)
        ax.stairs(drawn, edges, color=_RAW_COLOR, fill=True, alpha=0.35, label="drawn")
        ax.stairs(weighted, edges, color=_WEIGHTED_COLOR, lw=1.8, label="weighted (nominal model)")
        ax.set_xlabel(f"{label} [m]")
        ax.set_ylabel("density [1/m]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle(
        f"{len(weights)} encounters: the miss distances drawn and reweighted "
        f"(Kish effective size {float(np.sum(weights)) ** 2 / float(np.sum(weights**2)):.3g})"
        if np.sum(weights**2) > 0
        else f"{len(weights)} encounters: the miss distances drawn (every weight 0)"
    )
    return fig


def risk_ratio_figure(ratios, values=None, *, name=None, ax=None):
    """Risk ratios with their confidence intervals, across laws or against a parameter.

    Parameters
    ----------
    ratios : mapping of str to RiskRatio, or sequence of RiskRatio
        Results of :func:`~ccm_opt.studies.safety.risk_ratio`; a mapping's keys label them.
    values : array_like of float, optional
        One parameter value per ratio: the ratios are drawn against it (a line and its
        band). Default: one category per ratio (markers and error bars).
    name : str, optional
        The parameter's axis label (with ``values``).
    ax : matplotlib.axes.Axes, optional
        Axes to draw on; default a new figure's.

    Returns
    -------
    matplotlib.figure.Figure
        The finite ratios (markers, label ``"risk ratio"``) with their intervals (a band with
        ``values``, error bars otherwise) and the line of no change (ratio 1, label
        ``"no change"``). A ratio without an estimate (no unmitigated event: a nan ratio) is
        left out and named in the title; a ratio without a finite interval (no mitigated
        event: a ratio of 0 and no upper bound) is drawn without one and named there too.

    Raises
    ------
    InvalidParameterError
        For ``ratios`` that is empty or holds something that is not a risk ratio, and for
        ``values`` that are not finite numbers, one per ratio.

    Notes
    -----
    The risk ratio of a law is :math:`RR = P(\\text{NMAC} \\mid \\text{law}) /
    P(\\text{NMAC} \\mid \\text{unequipped})` over the same encounters; its interval
    :math:`[RR_-, RR_+]` is drawn as it is (asymmetric about :math:`RR`, from the delta method
    on :math:`\\log RR`). :math:`RR < 1` means the law removes risk, :math:`RR > 1` that it
    adds some.

    Examples
    --------
    >>> from ccm_opt.studies.safety import risk_ratio
    >>> from ccm_opt.plots.safety_figures import risk_ratio_figure
    >>> rr = risk_ratio([1, 0, 0, 0, 1, 0], [1, 1, 0, 1, 1, 0])
    >>> fig = risk_ratio_figure({"law": rr})
    >>> [t.get_text() for t in fig.axes[0].get_xticklabels()]
    ['law']
    """
    if isinstance(ratios, dict):
        labels, items = [str(k) for k in ratios], list(ratios.values())
    else:
        items = list(ratios) if np.iterable(ratios) else [ratios]
        labels = [str(k) for k in range(len(items))]
    if not items:
        raise InvalidParameterError("ratios", ratios, "must hold at least one risk ratio")
    for item in items:
        missing = [f for f in _RATIO_FIELDS if not hasattr(item, f)]
        if missing:
            raise InvalidParameterError(
                "ratios", type(item).__name__, f"must hold RiskRatio results (no {missing[0]})"
            )
    if values is not None:
        try:
            x = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            x = np.array([np.nan])
        if x.shape != (len(items),) or not np.all(np.isfinite(x)):
            raise InvalidParameterError(
                "values", values, f"must be {len(items)} finite numbers, one per ratio"
            )
    else:
        x = np.arange(len(items), dtype=float)
    if ax is None:
        fig = figure((7, 4.5))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    ratio = np.array([float(r.ratio) for r in items])
    lower = np.array([float(r.lower) for r in items])
    upper = np.array([float(r.upper) for r in items])
    shown = np.isfinite(ratio)
    bounded = shown & np.isfinite(lower) & np.isfinite(upper)
    lower, upper = np.where(bounded, lower, ratio), np.where(bounded, upper, ratio)
    if values is not None:
        order = np.argsort(x)
        keep = order[shown[order]]
        ax.plot(x[keep], ratio[keep], "o-", color=_CURVE_COLOR, ms=4, label="risk ratio")
        ax.fill_between(
            x[keep],
            lower[keep],
            upper[keep],
            color=_CURVE_COLOR,
            alpha=0.2,
            lw=0,
            label=f"{items[0].confidence:.0%} interval",
        )
        ax.set_xlabel(name or "parameter")
    else:
        ax.errorbar(
            x[shown],
            ratio[shown],
            yerr=[ratio[shown] - lower[shown], upper[shown] - ratio[shown]],
            fmt="o",
            color=_CURVE_COLOR,
            capsize=4,
            label="risk ratio",
        )
        ax.set_xticks(x, labels)
        ax.set_xlim(-0.5, len(items) - 0.5)
    ax.axhline(1.0, color=_TARGET_COLOR, ls="--", lw=1.2, label="no change")
    ax.set_ylabel("risk ratio P(law) / P(unequipped)")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    named = [labels[k] if values is None else f"{x[k]:g}" for k in range(len(items))]
    notes = [
        f"{what}: {', '.join(named[k] for k in np.flatnonzero(which))}"
        for what, which in (("no estimate", ~shown), ("no interval", shown & ~bounded))
        if which.any()
    ]
    ax.set_title(
        "Risk ratios over the same encounters" + (f" ({'; '.join(notes)})" if notes else "")
    )
    return fig


def worst_encounters_figure(encounters, labels=None):
    """A few encounters flown: the own tracks with and without the law, and the intruder's.

    Parameters
    ----------
    encounters : sequence of (Scenario, flight, flight)
        Each encounter's scenario (one obstacle), the flight of the law and the straight
        (unmitigated) flight: anything with ``t`` (N,) [s] and ``position`` (N, 3) [m], such
        as a :class:`~ccm_opt.sim.trajectory.Trajectory` and a
        :class:`~ccm_opt.studies.safety.StraightFlight`. One to eight encounters.
    labels : sequence of str, optional
        A title per encounter; default ``"encounter k"``.

    Returns
    -------
    matplotlib.figure.Figure
        One axes per encounter, in the horizontal plane (east right, north up, equal scales):
        the own track flown with the law (label ``"with the law"``), straight (``"unequipped"``,
        dashed), the intruder's track over the law's flight (``"intruder"``), the starts
        (markers), and the avoidance sphere's horizontal circle about the intruder when the
        law's flight passes it closest (dotted).

    Raises
    ------
    InvalidParameterError
        For ``encounters`` that is empty, longer than eight, or not triples of a scenario
        (with ``obstacle`` and ``r_sphere``) and two flights; for ``labels`` not one per
        encounter.

    Notes
    -----
    The closest sample is :math:`k^* = \\arg\\min_k |p(t_k) - c(t_k)|`, with :math:`p` the own
    position flown and :math:`c` the intruder's centre (``obstacle.position``); the circle of
    radius :math:`r_s` is drawn about :math:`c(t_{k^*})`. It is a picture on the samples: the
    measured least separation is the assessment's ``min_distance`` (refined between them).

    Examples
    --------
    >>> from ccm_opt import simulate
    >>> from ccm_opt.studies.encounters import intruder_scenario
    >>> from ccm_opt.studies.safety import unmitigated_flight
    >>> from ccm_opt.plots.safety_figures import worst_encounters_figure
    >>> s = intruder_scenario("head-on", 25.0, r_sphere=200.0, detection_distance=800.0)
    >>> flight = simulate(s, t_final=40.0, dt=0.1)
    >>> fig = worst_encounters_figure([(s, flight, unmitigated_flight(s, 40.0, 0.1))])
    >>> [line.get_label() for line in fig.axes[0].lines][:3]
    ['with the law', 'unequipped', 'intruder']
    """
    items = list(encounters) if np.iterable(encounters) else None
    if not items or len(items) > 8:
        raise InvalidParameterError(
            "encounters", encounters, "must hold one to eight (scenario, flight, flight)"
        )
    for item in items:
        ok = isinstance(item, tuple | list) and len(item) == 3
        ok = ok and all(hasattr(item[0], f) for f in ("obstacle", "r_sphere"))
        ok = ok and all(hasattr(f, "t") and hasattr(f, "position") for f in item[1:])
        if not ok:
            raise InvalidParameterError(
                "encounters",
                type(item).__name__,
                "must hold (scenario, flight, flight) triples: a scenario with obstacle and "
                "r_sphere, flights with t and position",
            )
    if labels is None:
        labels = [f"encounter {k}" for k in range(len(items))]
    elif isinstance(labels, str) or len(labels) != len(items):
        raise InvalidParameterError("labels", labels, f"must be {len(items)} titles")
    columns = min(len(items), 4)
    rows = -(-len(items) // columns)
    fig = figure((3.6 * columns, 3.6 * rows))
    axes = np.atleast_1d(fig.subplots(rows, columns, squeeze=False)).ravel()
    for ax, (scenario, flown, straight), label in zip(axes, items, labels, strict=False):
        t = np.asarray(flown.t, dtype=float)
        own = np.asarray(flown.position, dtype=float)
        free = np.asarray(straight.position, dtype=float)
        intruder = np.asarray(scenario.obstacle.position(t), dtype=float)
        ax.plot(own[:, 1], own[:, 0], color=_CURVE_COLOR, lw=1.6, label="with the law")
        ax.plot(free[:, 1], free[:, 0], color=_RAW_COLOR, ls="--", lw=1.2, label="unequipped")
        ax.plot(intruder[:, 1], intruder[:, 0], color=_TARGET_COLOR, lw=1.4, label="intruder")
        ax.plot(own[0, 1], own[0, 0], "o", color=_CURVE_COLOR, ms=4)
        ax.plot(intruder[0, 1], intruder[0, 0], "o", color=_TARGET_COLOR, ms=4)
        k = int(np.argmin(np.linalg.norm(own - intruder, axis=1)))
        angle = np.linspace(0.0, 2.0 * np.pi, 121)
        ring = float(scenario.r_sphere)
        ax.plot(
            intruder[k, 1] + ring * np.sin(angle),
            intruder[k, 0] + ring * np.cos(angle),
            color=_TARGET_COLOR,
            ls=":",
            lw=1.0,
            label="sphere at the closest sample",
        )
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("east [m]")
        ax.set_ylabel("north [m]")
        ax.set_title(label, fontsize="medium")
        ax.grid(alpha=0.3)
    for ax in axes[len(items) :]:
        ax.set_axis_off()
    axes[0].legend(fontsize="x-small")
    return fig
