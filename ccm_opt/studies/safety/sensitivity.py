"""Global sensitivity of an outcome to its inputs: Sobol' indices by Saltelli's scheme.

Which parameters of an encounter decide its outcome, and which hardly matter? Variance-based
global sensitivity answers over the whole input distribution at once, not around one point:
the first-order index ``S1_i`` is the share of the output's variance that the parameter
``x_i`` explains alone, the total index ``ST_i`` the share it has a hand in (alone or through
interactions with the others). ``ST_i`` near 0 says ``x_i`` can be fixed anywhere in its range
without changing the outcome's distribution; ``ST_i - S1_i`` measures its interactions.

- :func:`sobol_indices`: the indices of any vectorised ``function(X)`` over independent
  uniform inputs (the unit hypercube or given bounds);
- :func:`encounter_sensitivity`: the indices of an encounter outcome over the sampled
  parameters of an :class:`~.encounter_model.EncounterModel`, each with its nominal marginal;
- :func:`unmitigated_miss_distance` and :func:`unmitigated_violation`: two ready outcomes of
  the straight (unmitigated) flights, cheap enough for the many encounters a design needs.

Both return a :class:`SobolIndices`. The sampling (Saltelli's cross-sampled scrambled Sobol'
points) and the estimators (Saltelli 2010 for ``S1``, Jansen for ``ST``, bootstrap confidence
half-widths) are SALib's, an optional dependency (``pip install ccm_opt[safety]``) imported
only when an index is computed. The same seed gives the same numbers.

Notes
-----
For independent inputs ``X = (x_1, ..., x_d)`` and ``Y = f(X)`` of finite variance ``V``,

``S1_i = V[E(Y | x_i)] / V`` and ``ST_i = E[V(Y | X_~i)] / V``

(``X_~i``: every input but ``x_i``), with ``0 <= S1_i <= ST_i <= 1``,
``sum_i S1_i <= 1`` (equality for an additive ``f``) and ``sum_i ST_i >= 1``. From two
independent ``N``-point matrices ``A`` and ``B`` of inputs and ``A_B^(i)`` (``A`` with its
column ``i`` from ``B``) the estimators are

``S1_i ~ mean(f(B) (f(A_B^(i)) - f(A))) / V`` and
``ST_i ~ mean((f(A) - f(A_B^(i)))**2) / (2 V)``,

``V`` the variance of ``f`` over the ``2 N`` rows of ``A`` and ``B``: ``N (d + 2)``
evaluations (``N (2 d + 2)`` with the second-order indices). The confidence half-widths are
``z_{(1 + c)/2}`` times the standard deviation of each estimator over bootstrap resamples of
the ``N`` rows.

References: I. M. Sobol' (2001), *Math. Comput. Simul.* 55, 271-280; A. Saltelli et al.
(2010), *Comput. Phys. Commun.* 181, 259-270; J. Herman and W. Usher (2017), SALib, *J. Open
Source Softw.* 2(9), 97.

Examples
--------
>>> import numpy as np
>>> from ccm_opt.studies.safety.sensitivity import sobol_indices
>>> res = sobol_indices(lambda x: x[:, 0] + 0.1 * x[:, 1], ("a", "b"), n=1024, seed=1)
>>> np.round(res.s1[0], 2).tolist()
[0.99, 0.01]
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import special

from ..._validation import check_flag, check_instance, real_number, whole_number
from ...errors import InvalidParameterError
from ...sim.trajectory import CONTACT_TOL
from .encounter_model import EncounterModel, EncounterSample
from .measurement import encounter_metrics, unmitigated_flight

__all__ = [
    "SobolIndices",
    "encounter_sensitivity",
    "sobol_indices",
    "unmitigated_miss_distance",
    "unmitigated_violation",
]

_INSTALL = "pip install ccm_opt[safety]"
_EDGE = np.finfo(float).eps  # the unit points kept this far off 0 and 1 before Phi^{-1}
_FLIGHT_DT = 5.0  # straight-flight sample step [s] against a Track (exact for any step)


def _salib():
    """SALib's Saltelli sampler and Sobol' analysis, imported on first use."""
    try:
        from SALib.analyze import sobol as analyze
        from SALib.sample import sobol as sample
    except ImportError as err:
        raise ImportError(
            f"Sobol' indices need SALib, an optional dependency: {_INSTALL}"
        ) from err
    return sample, analyze


@dataclass(frozen=True, repr=False)
class SobolIndices:
    """First-order and total Sobol' indices, with their confidence half-widths.

    Attributes
    ----------
    names : tuple of str
        The inputs, in the order of the indices' last axis.
    outputs : tuple of str
        The outputs, in the order of the indices' first axis.
    s1, s1_conf : ndarray, shape (k, d)
        First-order indices ``S1`` of each output (row) and input (column), and their
        confidence half-widths.
    st, st_conf : ndarray, shape (k, d)
        Total indices ``ST`` and their confidence half-widths.
    s2, s2_conf : ndarray, shape (k, d, d), or None
        Second-order indices ``S2[i, j]`` (the share of the interaction of ``x_i`` and
        ``x_j`` alone) above the diagonal (NaN elsewhere), and their half-widths; None
        unless asked for.
    mean, variance : ndarray, shape (k,)
        Each output's mean and variance over the evaluations of the base matrices ``A`` and
        ``B``. An output of zero variance has NaN indices (no variance to apportion).
    n : int
        Rows of each base matrix (a power of 2).
    evaluations : int
        Rows of inputs evaluated: ``n (d + 2)``, or ``n (2 d + 2)`` with ``s2``.
    confidence : float
        Level of the half-widths (the bootstrap's normal interval).
    resamples : int
        Bootstrap resamples behind the half-widths.
    seed : int
        The seed of the design (the bootstrap uses ``seed + 1``).
    substituted : int, default 0
        Rows whose outcome was a given substitute (:func:`encounter_sensitivity`'s
        ``invalid``, for encounters that are not valid); 0 when every row was evaluated.

    Notes
    -----
    The estimates carry sampling error: an index near 0 may come out slightly negative, and
    ``S1`` slightly above ``ST``; read each with its half-width. The half-widths treat the
    ``n`` rows as independent, which the scrambled Sobol' points are not (their errors are
    smaller), so they are conservative.

    Examples
    --------
    >>> from ccm_opt.studies.safety.sensitivity import sobol_indices
    >>> res = sobol_indices(lambda x: x[:, 0], ("a", "b"), n=256, seed=0)
    >>> res.to_dataframe().loc["y"]["ST"].round(2).tolist()
    [1.0, 0.0]
    """

    names: tuple[str, ...]
    outputs: tuple[str, ...]
    s1: np.ndarray
    s1_conf: np.ndarray
    st: np.ndarray
    st_conf: np.ndarray
    s2: np.ndarray | None
    s2_conf: np.ndarray | None
    mean: np.ndarray
    variance: np.ndarray
    n: int
    evaluations: int
    confidence: float
    resamples: int
    seed: int
    substituted: int = 0

    def to_dataframe(self) -> pd.DataFrame:
        """One row per output and input: ``S1, S1_conf, ST, ST_conf`` (and ``ST - S1``).

        Returns
        -------
        pandas.DataFrame
            Indexed by ``(output, parameter)``; ``interaction`` is ``ST - S1``.

        Examples
        --------
        >>> from ccm_opt.studies.safety.sensitivity import sobol_indices
        >>> res = sobol_indices(lambda x: x[:, 0] * x[:, 1], ("a", "b"), n=64, seed=0)
        >>> res.to_dataframe().columns.tolist()
        ['S1', 'S1_conf', 'ST', 'ST_conf', 'interaction']
        """
        index = pd.MultiIndex.from_product(
            [self.outputs, self.names], names=["output", "parameter"]
        )
        table = pd.DataFrame(
            {
                "S1": self.s1.ravel(),
                "S1_conf": self.s1_conf.ravel(),
                "ST": self.st.ravel(),
                "ST_conf": self.st_conf.ravel(),
            },
            index=index,
        )
        table["interaction"] = table["ST"] - table["S1"]
        return table

    def __str__(self) -> str:
        pct = f"{self.confidence:.0%}"
        lines = [
            f"Sobol' indices of {len(self.outputs)} output(s) over {len(self.names)} inputs "
            f"({self.evaluations} evaluations, n = {self.n}, seed {self.seed}; +- {pct} "
            f"half-widths{'' if not self.substituted else f'; {self.substituted} substituted'})"
        ]
        width = max(len(name) for name in self.names)
        for k, output in enumerate(self.outputs):
            lines.append(f"  {output} (variance {self.variance[k]:.4g}):")
            for i in np.argsort(-np.nan_to_num(self.st[k], nan=-1.0), kind="stable"):
                lines.append(
                    f"    {self.names[i]:<{width}}  S1 {self.s1[k, i]:7.4f} +- "
                    f"{self.s1_conf[k, i]:.4f}   ST {self.st[k, i]:7.4f} +- "
                    f"{self.st_conf[k, i]:.4f}"
                )
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"<SobolIndices {len(self.outputs)} output(s) x {len(self.names)} inputs, "
            f"{self.evaluations} evaluations>"
        )

    def _repr_html_(self) -> str:
        head = (
            f"<p><b>SobolIndices</b>: {self.evaluations} evaluations (n = {self.n}, seed "
            f"{self.seed}), {self.confidence:.0%} half-widths from {self.resamples} bootstrap "
            f"resamples{'' if not self.substituted else f', {self.substituted} substituted'}"
            "</p>"
        )
        return head + self.to_dataframe()._repr_html_()


# -- checks -----------------------------------------------------------------------------------


def _check_names(names) -> tuple[str, ...]:
    if isinstance(names, str) or not isinstance(names, Sequence):
        raise InvalidParameterError("names", names, "must be a sequence of parameter names")
    names = tuple(names)
    if not names:
        raise InvalidParameterError("names", names, "must name at least one parameter")
    for name in names:
        if not isinstance(name, str) or not name:
            raise InvalidParameterError("names", name, "must be a non-empty string")
    if len(set(names)) != len(names):
        twice = next(name for name in names if names.count(name) > 1)
        raise InvalidParameterError("names", twice, "appears twice")
    return names


def _check_bounds(bounds, names: tuple[str, ...]) -> list[list[float]]:
    limits = [[0.0, 1.0] for _ in names]
    if bounds is None:
        return limits
    check_instance("bounds", bounds, Mapping, "a mapping of parameter name to (low, high)")
    for name, value in bounds.items():
        if name not in names:
            raise InvalidParameterError(f"bounds.{name}", value, f"is not one of {list(names)}")
        if isinstance(value, str) or np.shape(value) != (2,):
            raise InvalidParameterError(f"bounds.{name}", value, "must be (low, high)")
        low = real_number(f"bounds.{name}", value[0])
        high = real_number(f"bounds.{name}", value[1])
        if not low < high:
            raise InvalidParameterError(f"bounds.{name}", value, "must have low < high")
        limits[names.index(name)] = [low, high]
    return limits


def _check_design(n, seed, second_order, confidence, resamples) -> tuple[int, int, float, int]:
    n = whole_number("n", n, minimum=2)
    if n & (n - 1):
        raise InvalidParameterError(
            "n",
            n,
            f"must be a power of 2 (Sobol' points keep their balance only so), e.g. "
            f"{1 << (n.bit_length() - 1)} or {1 << n.bit_length()}",
        )
    seed = whole_number("seed", seed, minimum=0)
    check_flag("second_order", second_order)
    confidence = real_number("confidence", confidence)
    if not 0.0 < confidence < 1.0:
        raise InvalidParameterError("confidence", confidence, "must lie strictly between 0 and 1")
    resamples = whole_number("resamples", resamples, minimum=2)
    return n, seed, confidence, resamples


def _check_outputs(outputs, k: int) -> tuple[str, ...]:
    if outputs is None:
        return ("y",) if k == 1 else tuple(f"y{j}" for j in range(k))
    if isinstance(outputs, str):
        outputs = (outputs,)
    outputs = tuple(outputs)
    if len(outputs) != k or not all(isinstance(o, str) and o for o in outputs):
        raise InvalidParameterError(
            "outputs", outputs, f"must be {k} non-empty name(s), one per output column"
        )
    if len(set(outputs)) != k:
        raise InvalidParameterError("outputs", outputs, "must be distinct")
    return outputs


def _shaped(name: str, values, rows: int) -> np.ndarray:
    """``values`` as a float array (rows, k), else raise naming ``name`` (NaN allowed)."""
    try:
        y = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError(
            name, type(values).__name__, "must return numbers, one row per input row"
        ) from None
    if y.ndim not in (1, 2) or y.shape[0] != rows or (y.ndim == 2 and y.shape[1] < 1):
        raise InvalidParameterError(
            name,
            f"an output of shape {y.shape}",
            f"must return shape ({rows},) or ({rows}, k): one value per input row",
        )
    return y.reshape(rows, -1)


def _finite(name: str, y: np.ndarray) -> np.ndarray:
    """``y`` (rows, k) if every value is finite, else raise counting the rows that are not."""
    bad = ~np.isfinite(y).all(axis=1)
    if bad.any():
        raise InvalidParameterError(
            name,
            f"{int(bad.sum())} of {len(y)} rows not finite",
            "must return finite values on every row: Saltelli's design cannot drop rows",
        )
    return y


# -- the indices ------------------------------------------------------------------------------


def _indices(problem, y, *, n, seed, second_order, confidence, resamples, outputs, substituted):
    _, analyze = _salib()
    d = problem["num_vars"]
    k = y.shape[1]
    s1, s1c, st, stc = (np.full((k, d), np.nan) for _ in range(4))
    s2 = np.full((k, d, d), np.nan) if second_order else None
    s2c = np.full((k, d, d), np.nan) if second_order else None
    # the base matrices A and B are the first and last row of each block of the design
    block = 2 * d + 2 if second_order else d + 2
    base = np.concatenate([y[0::block], y[block - 1 :: block]])
    mean, variance = base.mean(axis=0), base.var(axis=0)
    for j in range(k):
        if not np.ptp(y[:, j]) > 0:  # no variance to apportion: NaN, SALib would warn
            continue
        # SALib ignores a bootstrap seed of 0 (it draws from the global state): seed + 1
        out = analyze.analyze(
            problem,
            y[:, j],
            calc_second_order=second_order,
            num_resamples=resamples,
            conf_level=confidence,
            seed=seed + 1,
        )
        s1[j], s1c[j], st[j], stc[j] = out["S1"], out["S1_conf"], out["ST"], out["ST_conf"]
        if second_order:
            s2[j], s2c[j] = out["S2"], out["S2_conf"]
    for a in (s1, s1c, st, stc, s2, s2c, mean, variance):
        if a is not None:
            a.setflags(write=False)
    return SobolIndices(
        names=tuple(problem["names"]),
        outputs=outputs,
        s1=s1,
        s1_conf=s1c,
        st=st,
        st_conf=stc,
        s2=s2,
        s2_conf=s2c,
        mean=mean,
        variance=variance,
        n=n,
        evaluations=y.shape[0],
        confidence=confidence,
        resamples=resamples,
        seed=seed,
        substituted=substituted,
    )


def _design(names, limits, n, seed, second_order) -> tuple[dict, np.ndarray]:
    sample, _ = _salib()
    problem = {"num_vars": len(names), "names": list(names), "bounds": limits}
    points = sample.sample(problem, n, calc_second_order=second_order, scramble=True, seed=seed)
    return problem, points


def sobol_indices(
    function: Callable[[np.ndarray], np.ndarray],
    names: Sequence[str],
    *,
    n: int,
    seed: int,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    second_order: bool = False,
    confidence: float = 0.95,
    resamples: int = 100,
    outputs: Sequence[str] | None = None,
) -> SobolIndices:
    """Sobol' indices of a vectorised function of independent uniform inputs.

    Parameters
    ----------
    function : callable
        ``function(X)``, ``X`` of shape ``(N, d)`` (one row per point, columns in the order
        of ``names``), returning shape ``(N,)`` or ``(N, k)`` for ``k`` outputs; called once
        on every row of the design.
    names : sequence of str
        The inputs' names, distinct, ``d >= 1`` of them.
    n : int
        Keyword: rows of each base matrix, a power of 2 (>= 2); the function is evaluated on
        ``n (d + 2)`` rows (``n (2 d + 2)`` with ``second_order``). The estimators' errors
        fall about as ``1 / n``.
    seed : int
        Keyword: seed (>= 0) of the scrambled Sobol' points; the bootstrap uses ``seed + 1``.
    bounds : mapping of str to (low, high), optional
        Each input uniform on ``[low, high]``; inputs not named are uniform on [0, 1].
    second_order : bool, default False
        Also estimate the second-order indices (about twice the evaluations).
    confidence : float, default 0.95
        Level of the confidence half-widths, strictly between 0 and 1.
    resamples : int, default 100
        Bootstrap resamples behind the half-widths (>= 2).
    outputs : sequence of str, optional
        Names of the output columns; default ``"y"`` for one, ``"y0", "y1", ...`` else.

    Returns
    -------
    SobolIndices

    Raises
    ------
    InvalidParameterError
        Before any evaluation: a function that is not callable; names that are not distinct
        non-empty strings; ``n`` not a power of 2 of at least 2; a seed not a whole number
        >= 0; bounds naming an unknown input or not ``low < high`` finite numbers; a
        confidence outside (0, 1); ``resamples < 2``. After it: a function whose output is
        not of shape ``(N,)`` or ``(N, k)`` with ``k`` matching ``outputs``, or holds a value
        that is not finite (the rows of Saltelli's design cannot be dropped).
    ImportError
        Without SALib (``pip install ccm_opt[safety]``).

    Notes
    -----
    The module notes give the indices and their estimators. The design is SALib's
    ``sample.sobol.sample`` (a scrambled Sobol' sequence of dimension ``2 d``, its two halves
    ``A`` and ``B``, and the cross-sampled ``A_B^(i)``), the estimates SALib's
    ``analyze.sobol.analyze`` per output column. A discrete input (a flag drawn from a
    uniform) is as legitimate as a continuous one: the indices need only independence.

    Examples
    --------
    The Ishigami function, ``sin x1 + 7 sin^2 x2 + 0.1 x3^4 sin x1`` on ``[-pi, pi]^3``:

    >>> import numpy as np
    >>> from ccm_opt.studies.safety.sensitivity import sobol_indices
    >>> def ishigami(x):
    ...     x1, x2, x3 = x.T
    ...     return np.sin(x1) + 7 * np.sin(x2) ** 2 + 0.1 * x3**4 * np.sin(x1)
    >>> box = {name: (-np.pi, np.pi) for name in ("x1", "x2", "x3")}
    >>> res = sobol_indices(ishigami, ("x1", "x2", "x3"), n=4096, seed=0, bounds=box)
    >>> np.round(res.st[0], 1).tolist()
    [0.6, 0.4, 0.2]
    """
    if not callable(function):
        raise InvalidParameterError("function", function, "must be callable")
    names = _check_names(names)
    limits = _check_bounds(bounds, names)
    n, seed, confidence, resamples = _check_design(n, seed, second_order, confidence, resamples)
    if outputs is not None:
        _check_outputs(outputs, 1 if isinstance(outputs, str) else len(tuple(outputs)))
    problem, points = _design(names, limits, n, seed, second_order)
    points.setflags(write=False)
    y = _finite("function", _shaped("function", function(points), len(points)))
    return _indices(
        problem,
        y,
        n=n,
        seed=seed,
        second_order=second_order,
        confidence=confidence,
        resamples=resamples,
        outputs=_check_outputs(outputs, y.shape[1]),
        substituted=0,
    )


# -- encounters -------------------------------------------------------------------------------


def encounter_sensitivity(
    model: EncounterModel,
    outcome: Callable[[EncounterModel, EncounterSample], np.ndarray],
    *,
    n: int,
    seed: int,
    invalid: float | None = None,
    second_order: bool = False,
    confidence: float = 0.95,
    resamples: int = 100,
    outputs: Sequence[str] | None = None,
) -> SobolIndices:
    """Sobol' indices of an encounter outcome over the sampled parameters of a model.

    Parameters
    ----------
    model : EncounterModel
        The encounters; the indices are over :attr:`~.EncounterModel.parameters` (at least
        one), each with its nominal marginal.
    outcome : callable
        ``outcome(model, sample)``, ``sample`` an :class:`~.encounter_model.EncounterSample`
        of ``N`` rows, returning shape ``(N,)`` (or ``(N, k)``): e.g.
        :func:`unmitigated_miss_distance`, :func:`unmitigated_violation`, or a function of
        ``sample.parameters`` or of ``model.scenarios(sample)``.
    n : int
        Keyword: rows of each base matrix, a power of 2 (>= 2): ``n (d + 2)`` encounters
        (``n (2 d + 2)`` with ``second_order``).
    seed : int
        Keyword: seed (>= 0) of the design; the bootstrap uses ``seed + 1``.
    invalid : float, optional
        The outcome given to the encounters of the design that are not valid (status not
        ``"ok"``, e.g. an intruder that starts within the detection distance), whatever
        ``outcome`` returned for them. Default None: such encounters are refused, with an
        error that counts them, before ``outcome`` is called.
    second_order, confidence, resamples, outputs
        As :func:`sobol_indices` (``outputs`` defaults to the outcome's ``__name__``).

    Returns
    -------
    SobolIndices
        Over ``model.parameters``; ``substituted`` counts the encounters given ``invalid``.

    Raises
    ------
    InvalidParameterError
        Before any work: a model that is not an :class:`~.encounter_model.EncounterModel`
        or samples no parameter, an outcome that is not callable, ``invalid`` not a finite
        number, and as :func:`sobol_indices` does. After the design is drawn, before
        ``outcome`` is called: encounters that are not valid with ``invalid=None``. After
        it: an outcome not of shape ``(N,)`` or ``(N, k)``, or not finite on a valid
        encounter.
    ImportError
        Without SALib (``pip install ccm_opt[safety]``).

    Notes
    -----
    The Saltelli points ``p`` lie in the unit hypercube; each maps to standard normals
    ``u_k = Phi^{-1}(p_k)`` and :meth:`~.EncounterModel.from_unit_normal` maps these to
    ``x_k = F_k^{-1}(Phi(u_k)) = F_k^{-1}(p_k)``: the inputs have the model's nominal
    marginals, independent, as the indices assume (a maneuver flag ``p_k < p`` is true with
    its probability ``p``). Saltelli's estimators pair rows across the matrices ``A``, ``B``
    and ``A_B^(i)``, so that no row may be dropped: an encounter that is not valid must be
    given an outcome (``invalid``), and its share of the variance then belongs to the
    parameters that make encounters invalid (read ``substituted``, and prefer a model whose
    encounters are all valid, or a value that means what the study needs, e.g. the
    indicator's 0 for "no violation").

    Examples
    --------
    Head-on, level, no maneuver: the miss distance is ``sqrt(hmd**2 + vmd**2)`` whatever the
    speeds, the course and ``t_cpa``.

    >>> import math
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> from ccm_opt.studies.safety.sensitivity import (
    ...     encounter_sensitivity, unmitigated_miss_distance)
    >>> fixed = ("own_vertical_rate", "intruder_vertical_rate", "turn_probability", "turn_rate",
    ...          "turn_start", "vertical_change_probability", "vertical_rate_change",
    ...          "vertical_change_start")
    >>> model = EncounterModel(relative_course=math.pi, **dict.fromkeys(fixed, 0.0))
    >>> model.parameters
    ('own_speed', 'intruder_speed', 'own_course', 'hmd', 'vmd', 't_cpa')
    >>> res = encounter_sensitivity(model, unmitigated_miss_distance, n=256, seed=0)
    >>> res.names[int(res.st[0].argmax())], round(float(res.st[0, 2]), 6)
    ('hmd', 0.0)
    """
    check_instance("model", model, EncounterModel, "an EncounterModel")
    names = model.parameters
    if not names:
        raise InvalidParameterError("model", model, "samples no parameter (all are fixed)")
    if not callable(outcome):
        raise InvalidParameterError("outcome", outcome, "must be callable")
    substitute = real_number("invalid", invalid, allow_none=True)
    n, seed, confidence, resamples = _check_design(n, seed, second_order, confidence, resamples)
    if outputs is None:
        outputs = getattr(outcome, "__name__", "outcome")
        if not outputs.isidentifier():  # a lambda's "<lambda>"
            outputs = "outcome"
    else:
        _check_outputs(outputs, 1 if isinstance(outputs, str) else len(tuple(outputs)))
    limits = [[0.0, 1.0] for _ in names]
    problem, points = _design(names, limits, n, seed, second_order)
    u = special.ndtri(np.clip(points, _EDGE, 1.0 - _EDGE))
    sample = model.from_unit_normal(u)
    bad = ~sample.valid
    if bad.any() and substitute is None:
        counts = pd.Series(sample.status[bad]).value_counts()
        shown = ", ".join(f"{count} {status}" for status, count in counts.items())
        raise InvalidParameterError(
            "invalid",
            None,
            f"{int(bad.sum())} of {len(bad)} encounters of the design are not valid ({shown}): "
            "Saltelli's design cannot drop them; give them an outcome with invalid=<value>, "
            "or narrow the model's marginals",
        )
    y = _shaped("outcome", outcome(model, sample), len(bad))
    if bad.any():
        y[bad] = substitute
    y = _finite("outcome", y)
    return _indices(
        problem,
        y,
        n=n,
        seed=seed,
        second_order=second_order,
        confidence=confidence,
        resamples=resamples,
        outputs=_check_outputs(outputs, y.shape[1]),
        substituted=int(bad.sum()),
    )


# -- ready outcomes ---------------------------------------------------------------------------


def _check_pair(model, sample) -> None:
    check_instance("model", model, EncounterModel, "an EncounterModel")
    check_instance("sample", sample, EncounterSample, "an EncounterSample")


def unmitigated_miss_distance(model: EncounterModel, sample: EncounterSample) -> np.ndarray:
    """The least 3-D distance of each encounter's straight (unmitigated) flights [m].

    Parameters
    ----------
    model : EncounterModel
        The model the sample was drawn from.
    sample : EncounterSample
        Its encounters.

    Returns
    -------
    ndarray, shape (N,)
        The least distance between the own vehicle and the intruder's centre, both flying
        on without avoidance; NaN for an encounter that is not valid (status not ``"ok"``).

    Raises
    ------
    InvalidParameterError
        For a model or sample of the wrong type, or a sample that lacks the model's columns
        (as :meth:`~.EncounterModel.scenarios`).

    Notes
    -----
    A non-maneuvering intruder (a :class:`~ccm_opt.sim.obstacles.ConstantVelocity`
    obstacle) in closed form: with the relative position ``r(t) = c0 + w t``, ``c0`` the
    intruder's start (the own vehicle starts at the origin) and ``w = u - v`` the relative
    velocity (the encounter model's placement),

    ``t* = max(0, -(c0 . w) / |w|**2)`` and ``d = |c0 + w t*|``,

    the vertex of the convex parabola ``|r(t)|**2`` clipped to the future. The straight
    flight's horizon (:func:`~ccm_opt.sim.replay.default_t_final`, at least ``2 t*``)
    contains ``t*``, so ``d`` is also the flight's ``min_distance``. With equal vertical rates
    the 3-D and horizontal closest approaches coincide and ``d = sqrt(hmd**2 + vmd**2)``. A
    maneuvering intruder (a :class:`~ccm_opt.sim.obstacles.Track`, straight between its
    waypoints): ``min_distance`` of :func:`~.measurement.encounter_metrics` on
    :func:`~.measurement.unmitigated_flight` (sampled every 5 s and at every
    waypoint time, exact as the relative motion is straight between samples), about
    0.05 s per encounter.

    Examples
    --------
    >>> import numpy as np
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> from ccm_opt.studies.safety.sensitivity import unmitigated_miss_distance
    >>> model = EncounterModel(relative_course=np.pi, own_vertical_rate=0.0,
    ...     intruder_vertical_rate=0.0, turn_probability=0.0, vertical_change_probability=0.0)
    >>> sample = model.sample(4, seed=0)
    >>> hmd, vmd = sample.parameters["hmd"], sample.parameters["vmd"]
    >>> bool(np.allclose(unmitigated_miss_distance(model, sample), np.hypot(hmd, vmd)))
    True
    """
    _check_pair(model, sample)
    table = sample.parameters
    valid = sample.valid
    maneuvering = (table["turn"].to_numpy() | table["vertical_change"].to_numpy()) & valid
    straight = valid & ~maneuvering
    out = np.full(len(table), np.nan)
    if straight.any():
        v, u, c0 = model._placement(table[straight])
        w = u - v
        with np.errstate(invalid="ignore", divide="ignore"):
            t_star = np.maximum(0.0, -np.einsum("ij,ij->i", c0, w) / np.einsum("ij,ij->i", w, w))
        gap = c0 + w * t_star[:, None]
        out[straight] = np.sqrt(np.einsum("ij,ij->i", gap, gap))
    rows = np.flatnonzero(maneuvering)
    if rows.size:
        part = EncounterSample(
            table.iloc[rows], sample.weights[rows], sample.unit_normal[rows], proposal=None
        )
        for k, scenario in zip(rows, model.scenarios(part), strict=True):
            flight = unmitigated_flight(scenario, dt=_FLIGHT_DT)
            out[k] = encounter_metrics(scenario, flight).min_distance
    return out


def unmitigated_violation(model: EncounterModel, sample: EncounterSample) -> np.ndarray:
    """Whether each encounter's straight flight enters the avoidance sphere: 1.0 or 0.0.

    Parameters
    ----------
    model : EncounterModel
        The model the sample was drawn from (its ``r_sphere``).
    sample : EncounterSample
        Its encounters.

    Returns
    -------
    ndarray, shape (N,)
        ``1[d < r_sphere (1 - CONTACT_TOL)]`` with ``d`` the
        :func:`unmitigated_miss_distance`, the test of
        :attr:`~.measurement.EncounterMetrics.sphere_violated`
        (:data:`~ccm_opt.sim.trajectory.CONTACT_TOL` the replay's contact tolerance); NaN
        for an encounter that is not valid.

    Raises
    ------
    InvalidParameterError
        As :func:`unmitigated_miss_distance`.

    Notes
    -----
    The Sobol' indices of an indicator apportion the variance ``P (1 - P)`` of the
    violation: ``S1_i`` is how much of it knowing ``x_i`` alone removes.

    Examples
    --------
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> from ccm_opt.studies.safety.sensitivity import unmitigated_violation
    >>> model = EncounterModel(relative_course=3.0, hmd=0.0, vmd=0.0, turn_probability=0.0,
    ...                        vertical_change_probability=0.0)
    >>> unmitigated_violation(model, model.sample(3, seed=0)).tolist()
    [1.0, 1.0, 1.0]
    """
    d = unmitigated_miss_distance(model, sample)
    hit = (d < model.r_sphere * (1.0 - CONTACT_TOL)).astype(float)
    return np.where(np.isnan(d), np.nan, hit)
