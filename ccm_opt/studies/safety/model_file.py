"""Encounter models kept in TOML files: read (model and proposal) and written back.

A study's encounter model is a handful of marginals and constants; a TOML file keeps it beside
the study, readable and diffable. The layout, in SI units (m, s, m/s, rad, rad/s, m/s^2), with
the names of :class:`~ccm_opt.studies.safety.encounter_model.EncounterModel`::

    # scalar fields (each optional: the model's default where absent)
    turn_probability = 0.2
    vertical_change_probability = 0.2
    turn_duration = 10.0           # s
    turn_step = 1.0                # s
    wind = [0.0, 0.0, 0.0]         # m/s, NED velocity of the air mass over the ground
    obstacle_radius = 10.0         # m
    r_sphere = 152.4               # m
    detection_distance = 600.0     # m
    a_max = 9.80665                # m/s^2 (inf is written inf)
    t_cpa = 50.0                   # a marginal held fixed: a bare number

    [own_speed]                    # a marginal: one table per sampled parameter
    distribution = "truncnorm"
    loc = 25.0
    scale = 5.0
    low = 12.0
    high = 40.0

    [hmd]
    distribution = "uniform"
    low = -457.2
    high = 457.2

    [proposal.hmd]                 # importance sampling: the marginals drawn instead
    distribution = "normal"
    loc = 0.0
    scale = 150.0

Each marginal (a name of
:data:`~ccm_opt.studies.safety.encounter_model.CONTINUOUS_PARAMETERS`) is either a number,
which holds it fixed, or a table whose ``distribution`` is one of :data:`DISTRIBUTIONS`:

- ``"uniform"``: ``low``, ``high`` (``low < high``), the density ``1 / (high - low)`` on
  ``[low, high]``;
- ``"normal"``: ``loc`` (the mean) and ``scale`` (the standard deviation, positive);
- ``"truncnorm"``: ``loc``, ``scale``, and the bounds ``low < high`` *in the parameter's
  unit* (not scipy's standardised ``a, b``; either bound may be ``-inf`` or ``inf``);
- ``"lognorm"``: ``s`` (the standard deviation of the logarithm, positive), ``scale``
  (``exp`` of the logarithm's mean, positive) and ``loc`` (a shift, default 0): the parameter
  is ``loc + scale exp(s Z)``, ``Z`` standard normal.

A marginal not given keeps the model's default. ``[proposal]`` holds one such table per
replaced marginal (distributions only, no numbers). There are no aviation units in the file:
a key is the model's SI field, so that one name means one quantity (a speed of 50 kt is
``25.72`` m/s, written so).

Every key is checked before the model is made: an unknown key or table, an unknown
distribution, a missing or extra parameter of one, or a bad value raises
:class:`~ccm_opt.errors.InvalidParameterError` whose parameter is the key as a dotted path
(``hmd.scale``, ``proposal.vmd.distribution``) and whose message names the file and the
table; the model's own checks (a support below a parameter's lowest value, ``r_sphere``
not above ``obstacle_radius``) are reported with the file named too.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import NoReturn

import tomli_w
from scipy import stats

from ..._validation import check_output_path, path_value, real_number, vector3
from ...errors import InvalidParameterError
from .encounter_model import CONTINUOUS_PARAMETERS, EncounterModel, Proposal

__all__ = ["DISTRIBUTIONS", "SCALAR_FIELDS", "read_model", "read_proposal", "write_model"]

DISTRIBUTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "uniform": (("low", "high"), ()),
    "normal": (("loc", "scale"), ()),
    "truncnorm": (("loc", "scale", "low", "high"), ()),
    "lognorm": (("s", "scale"), ("loc",)),
}
"""The distributions of a marginal's table: ``{name: (required keys, optional keys)}``."""

SCALAR_FIELDS = (
    "turn_probability",
    "vertical_change_probability",
    "turn_duration",
    "turn_step",
    "wind",
    "obstacle_radius",
    "r_sphere",
    "detection_distance",
    "a_max",
)
"""The model's fields that are numbers (``wind`` three numbers), not marginals."""

_INFINITE_OK = {"a_max"}  # the scalar fields that may be inf


class _Where:
    """The file being read: raises naming the key, the table and the file."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, value, reason: str, table: str | None = None) -> NoReturn:
        where = f"table [{table}] of {self.path}" if table else str(self.path)
        raise InvalidParameterError(key, value, f"{reason} (in {where})")

    def number(self, key: str, value, table: str | None = None, **rules) -> float:
        try:
            return real_number(key, value, **rules)
        except InvalidParameterError as err:
            self.fail(key, value, err.reason, table)


def _distribution(where: _Where, name: str, spec, owner: str = ""):
    """The frozen scipy distribution of a marginal's table ``spec`` (``owner`` prefixes the
    table's name, ``"proposal."`` for a proposal's)."""
    table = f"{owner}{name}"
    if "distribution" not in spec:
        where.fail(f"{table}.distribution", None, f"missing: one of {list(DISTRIBUTIONS)}", table)
    kind = spec["distribution"]
    if not isinstance(kind, str) or kind not in DISTRIBUTIONS:
        where.fail(
            f"{table}.distribution",
            kind,
            f"unknown distribution; one of {list(DISTRIBUTIONS)}",
            table,
        )
    required, optional = DISTRIBUTIONS[kind]
    for key in spec:
        if key != "distribution" and key not in (*required, *optional):
            where.fail(
                f"{table}.{key}",
                spec[key],
                f"unknown key for a {kind} distribution; its keys are "
                f"{list(required) + list(optional)}",
                table,
            )
    for key in required:
        if key not in spec:
            where.fail(f"{table}.{key}", None, f"missing: a {kind} distribution needs it", table)

    def num(key: str, **rules) -> float:
        return where.number(f"{table}.{key}", spec[key], table, **rules)

    if kind == "uniform":
        low, high = num("low"), num("high")
        if not low < high:
            where.fail(f"{table}.high", spec["high"], f"must exceed low={low:g}", table)
        return stats.uniform(loc=low, scale=high - low)
    if kind == "normal":
        return stats.norm(loc=num("loc"), scale=num("scale", positive=True))
    if kind == "truncnorm":
        loc, scale = num("loc"), num("scale", positive=True)
        low, high = num("low", allow_inf=True), num("high", allow_inf=True)
        if not low < high:
            where.fail(f"{table}.high", spec["high"], f"must exceed low={low:g}", table)
        return stats.truncnorm((low - loc) / scale, (high - loc) / scale, loc=loc, scale=scale)
    loc = num("loc") if "loc" in spec else 0.0
    return stats.lognorm(num("s", positive=True), loc=loc, scale=num("scale", positive=True))


def _parse(path) -> tuple[EncounterModel, Proposal | None]:
    """The model and proposal of the TOML file ``path`` (module notes), every key checked."""
    p = path_value("path", path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise InvalidParameterError("path", str(p), f"cannot be read: {err}") from None
    except UnicodeDecodeError as err:
        raise InvalidParameterError(
            "path", str(p), f"is not UTF-8 text, as TOML must be: {err.reason}"
        ) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InvalidParameterError("path", str(p), f"is not valid TOML: {err}") from None
    where = _Where(p)
    known = (*SCALAR_FIELDS, *CONTINUOUS_PARAMETERS, "proposal")
    for key in data:
        if key not in known:
            where.fail(key, data[key], "unknown key; the keys are " + ", ".join(known))
    fields: dict = {}
    for key in SCALAR_FIELDS:
        if key not in data:
            continue
        value = data[key]
        if key == "wind":
            try:
                fields[key] = vector3("wind", value)
            except InvalidParameterError as err:
                where.fail(key, value, err.reason)
        else:
            fields[key] = where.number(key, value, allow_inf=key in _INFINITE_OK)
    for name in CONTINUOUS_PARAMETERS:
        if name not in data:
            continue
        value = data[name]
        if isinstance(value, dict):
            fields[name] = _distribution(where, name, value)
        elif isinstance(value, int | float) and not isinstance(value, bool):
            fields[name] = where.number(name, value)
        else:
            where.fail(name, value, "must be a number (held fixed) or a table of a distribution")
    proposal = None
    if "proposal" in data:
        spec = data["proposal"]
        if not isinstance(spec, dict) or not spec:
            where.fail("proposal", spec, "must be a table of at least one marginal's table")
        marginals = {}
        for name, value in spec.items():
            if name not in CONTINUOUS_PARAMETERS:
                where.fail(
                    f"proposal.{name}",
                    value,
                    f"unknown parameter; one of {list(CONTINUOUS_PARAMETERS)}",
                    "proposal",
                )
            if not isinstance(value, dict):
                where.fail(
                    f"proposal.{name}", value, "must be a table of a distribution", "proposal"
                )
            marginals[name] = _distribution(where, name, value, "proposal.")
        proposal = marginals
    try:
        model = EncounterModel(**fields)
        if proposal is not None:
            proposal = Proposal(**proposal)
            model._check_proposal(proposal)
    except InvalidParameterError as err:
        raise InvalidParameterError(err.parameter, err.value, f"{err.reason} (in {p})") from None
    return model, proposal


def read_model(path) -> EncounterModel:
    """The encounter model of a TOML file (the layout of the module notes).

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    EncounterModel
        Its marginals and fields, the model's defaults for those the file does not give.
        The whole file is checked, its ``[proposal]`` too (:func:`read_proposal` returns it).

    Raises
    ------
    InvalidParameterError
        For a file that cannot be read or is not TOML (naming ``path``), an unknown key,
        table or distribution, a missing or bad value (naming the key as a dotted path, the
        table and the file), and as :class:`EncounterModel` and :class:`Proposal` refuse
        their values (the file named).

    Notes
    -----
    A truncated normal of mean ``loc``, deviation ``scale`` on ``[low, high]`` is scipy's
    ``truncnorm((low - loc) / scale, (high - loc) / scale, loc, scale)``: its density is
    ``phi((x - loc) / scale) / (scale (Phi(b) - Phi(a)))`` on the bounds. A uniform on
    ``[low, high]`` is ``uniform(loc=low, scale=high - low)``; a log-normal
    ``lognorm(s, loc, scale)`` has the density
    ``exp(-(ln((x - loc) / scale))^2 / (2 s^2)) / ((x - loc) s sqrt(2 pi))`` for ``x > loc``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from ccm_opt.studies.safety.model_file import read_model
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "model.toml"
    >>> _ = path.write_text('t_cpa = 30.0\\n[hmd]\\ndistribution = "normal"\\nloc = 0\\n'
    ...                     'scale = 250\\n')
    >>> model = read_model(path)
    >>> model.t_cpa, model.marginals().loc["hmd", "marginal"]
    (30.0, 'norm(loc=0, scale=250)')
    >>> _ = path.write_text('[hmd]\\ndistribution = "normal"\\nloc = 0\\nscale = -1\\n')
    >>> read_model(path)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: hmd.scale=-1: must be positive (in table [hmd] of ...)
    """
    return _parse(path)[0]


def read_proposal(path) -> Proposal | None:
    """The importance-sampling proposal of a model's TOML file, None without ``[proposal]``.

    Parameters
    ----------
    path : str or os.PathLike
        The file (the layout of the module notes).

    Returns
    -------
    Proposal or None
        The marginals of ``[proposal]``, checked against the file's model (they replace
        sampled marginals and cover their support).

    Raises
    ------
    InvalidParameterError
        As :func:`read_model` (the whole file is checked).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from ccm_opt.studies.safety.model_file import read_proposal
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "model.toml"
    >>> _ = path.write_text('[proposal.vmd]\\ndistribution = "normal"\\nloc = 0\\nscale = 30\\n')
    >>> read_proposal(path).names
    ('vmd',)
    """
    return _parse(path)[1]


def _spec(name: str, marginal) -> dict:
    """The TOML table of a frozen scipy marginal (the families of :data:`DISTRIBUTIONS`)."""
    dist = marginal.dist.name
    args, kwds = marginal.args, dict(marginal.kwds)
    shapes = {"uniform": 0, "norm": 0, "truncnorm": 2, "lognorm": 1}
    if dist not in shapes or len(args) > shapes[dist] + 2:
        raise InvalidParameterError(
            name, f"{dist} distribution", f"has no TOML form; one of {list(DISTRIBUTIONS)}"
        )
    # scipy takes shapes, then loc, then scale, positionally or by name
    names = ("a", "b")[: shapes[dist]] if dist == "truncnorm" else ("s",)[: shapes[dist]]
    values = dict(zip((*names, "loc", "scale"), args, strict=False)) | kwds
    loc, scale = float(values.get("loc", 0.0)), float(values.get("scale", 1.0))
    if dist == "uniform":
        return {"distribution": "uniform", "low": loc, "high": loc + scale}
    if dist == "norm":
        return {"distribution": "normal", "loc": loc, "scale": scale}
    if dist == "truncnorm":
        low, high = float(values["a"]) * scale + loc, float(values["b"]) * scale + loc
        return {"distribution": "truncnorm", "loc": loc, "scale": scale, "low": low, "high": high}
    return {"distribution": "lognorm", "s": float(values["s"]), "scale": scale, "loc": loc}


def write_model(model: EncounterModel, path, *, proposal: Proposal | None = None) -> Path:
    """Write an encounter model (and a proposal) to a TOML file that :func:`read_model` reads.

    Parameters
    ----------
    model : EncounterModel
        Its marginals must be numbers or uniform, normal, truncated normal or log-normal
        scipy distributions.
    path : str or os.PathLike
        The file to write, ending in ``.toml``.
    proposal : Proposal, optional
        Written as ``[proposal]``.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    InvalidParameterError
        Before writing: a model or proposal of the wrong type, a marginal of another family
        (naming it), a path that is not a writable ``.toml`` file.

    Notes
    -----
    Every field is written, the defaults too, so that the file says the whole model. A
    truncated normal ``truncnorm(a, b, loc, scale)`` is written with its bounds in the
    parameter's unit, ``low = loc + a scale`` and ``high = loc + b scale``.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from ccm_opt.studies.safety.encounter_model import EncounterModel
    >>> from ccm_opt.studies.safety.model_file import read_model, write_model
    >>> model = EncounterModel(t_cpa=30.0)
    >>> path = write_model(model, pathlib.Path(tempfile.mkdtemp()) / "model.toml")
    >>> repr(read_model(path)) == repr(model)
    True
    """
    if not isinstance(model, EncounterModel):
        raise InvalidParameterError("model", model, "must be an EncounterModel")
    if proposal is not None:
        proposal = model._check_proposal(proposal)
    out = check_output_path("path", path, [".toml"])
    data: dict = {}
    for key in SCALAR_FIELDS:
        value = getattr(model, key)
        data[key] = list(value) if key == "wind" else float(value)
    tables = {}
    for name in CONTINUOUS_PARAMETERS:
        value = getattr(model, name)
        if isinstance(value, float):
            data[name] = value
        else:
            tables[name] = _spec(name, value)
    data |= tables
    if proposal is not None:
        data["proposal"] = {name: _spec(f"proposal.{name}", q) for name, q in proposal.marginals}
    text = tomli_w.dumps(data)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as err:
        raise InvalidParameterError("path", str(out), f"cannot be written: {err}") from None
    return out
