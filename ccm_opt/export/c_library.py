"""The exported C library: the law and the sizing as dependency-free C99 (issue: from study
to flight).

:func:`export_c` writes a folder a flight computer's build can take as it is:

* ``ccm.h``, the one header a caller includes: the types, the units and ranges of every
  input, the status codes;
* ``ccm_generated.c`` and ``ccm_generated.h``, written by CasADi's code generator from the
  very :class:`~ccm_opt._casadi.SymbolicFunction` objects the package evaluates
  (:data:`GENERATED`), so each formula still has one source;
* ``ccm_sizing.c`` (the radius sizing), ``ccm_planar.c`` (the planar law's discrete
  step), ``ccm_3d.c`` (the geometric 3D law, which chooses its plane in flight and steps
  the planar law there) and ``ccm_intruder.c`` (the law against an intruder at constant
  velocity, its planner included), the hand-written sequence around those formulas;
* a ``Makefile`` and a ``CMakeLists.txt``.

The library allocates nothing, keeps no global mutable state (the law's state is a struct the
caller owns, so every function is reentrant), needs only the C standard library and libm,
and compiles warning-free with ``-std=c99 -Wall -Wextra -Wpedantic -Werror``.
"""

from __future__ import annotations

import math
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from .._casadi import SymbolicFunction, symbolic
from .._validation import check_flag, check_output_folder, path_value, real_number
from .._version import __version__
from ..errors import InvalidParameterError
from ..models.cone import collision_cone
from ..models.frames import ZERO_ANGLE_TOL, thesis_rates
from ..models.geometry import (
    cone_angles,
    maneuver,
    r2,
    radius_bounds,
    sharp_maneuver,
    sharp_turn_point,
    three_arc_point,
    turn_rate,
)
from ..models.kinematics import (
    angle_between,
    body_to_ned,
    heading_elevation,
    range_rate,
    rotate_about_axis,
)
from ..models.objectives import CLOSED_FORM_RATIO
from ..optimize.radius import INPUT_RANGE
from ..sim.guidance.base import DETECTION_RTOL, TANGENT_TOL
from ..sim.guidance.intruder import clocked_turn_command, intruder_signals
from ..sim.guidance.planar import ON_PATH_TOL, PLANAR_PARAMETERS, planar_signals, turn_command
from ..sim.guidance.signals import SIGNALS

__all__ = [
    "GENERATED",
    "LAWS",
    "ExportedFiles",
    "export_c",
    "generated_source",
    "planar_signal_rates",
]

LAWS = ("planar", "3d", "intruder")
"""The laws :func:`export_c` writes: ``"planar"``, the CCM of Ch. 4 as a discrete step (the
three-arc curvature maneuver or the sharp turn of Eq. 4.1, the heading or the distance
transition rule of Sec. 5.1, anticipation of a lead) in a plane given before the flight
(``ccm_law_params.side``); ``"3d"``, the geometric 3D form (Ch. 5, Table 3): the same step
in the plane of the velocity and an avoidance direction the law chooses itself at detection,
from the measured velocity and the obstacle estimate (``ccm_law3d_*``, built on the planar
step, whose source it brings along); ``"intruder"``, the law against an obstacle at constant
velocity (:class:`~ccm_opt.sim.guidance.intruder.IntruderGuidance`): at detection the plan of
:func:`~ccm_opt.sim.guidance.intruder.plan_intruder` (a virtual obstacle at the intruder's
passage point, its planning radius and side searched so that the path keeps ``r_sphere``
from the moving intruder), then the three arcs about it (``ccm_intruder_*``, on its own)."""

_NO_TURN_TOL = 1e-9
"""Relative turn rate below which the thesis's Eqs. 5.2-5.3 give no direction, and the 3D
law's ``"away"`` choice turns up (the value :mod:`ccm_opt.models.frames` uses)."""
_PARALLEL_TOL = 1e-9
"""Relative size of an avoidance vector's part perpendicular to the velocity below which it
names no plane (the value :func:`~ccm_opt.models.frames.avoidance_direction` uses)."""
_INTRUDER_SCAN = 20
"""Planning radii the intruder law's planner scans on each side, from ``r_sphere`` to the
range at detection (the value :mod:`ccm_opt.sim.guidance.intruder` scans)."""
_INTRUDER_PER_REGION = 48
"""Intervals of each region of a candidate path on which its clearance is bounded (the
planner's)."""
_INTRUDER_FIXED_POINT_TOL = 1e-12
"""Relative change of the passage point that ends its fixed-point iteration (the planner's)."""
_INTRUDER_FIXED_POINT_MAX = 60
"""Iterations of that fixed point at the most (the planner's)."""


@symbolic(
    [("state", 6), ("parameters", PLANAR_PARAMETERS.size), ("acceleration", 3)], list(SIGNALS)
)
def planar_signal_rates(x, q, a):
    """Time derivatives of the planar law's switching signals along the flight (Sec. 4.2).

    The rates an anticipating law needs (Sec. 7.1): it ends a region when the signal a lead
    ``L`` ahead, ``g + L dg/dt``, crosses 0. They are the derivatives of
    :data:`~ccm_opt.sim.guidance.planar.planar_signals` itself (CasADi's ``jtimes``), along
    ``dp/dt = v`` and the measured ``dv/dt``.

    Parameters
    ----------
    state : array_like, shape (..., 6)
        ``[position, velocity]`` [m, m/s].
    parameters : array_like, shape (..., 11)
        As in :data:`~ccm_opt.sim.guidance.planar.planar_signals`.
    acceleration : array_like, shape (..., 3)
        The vehicle's acceleration ``dv/dt`` [m/s^2].

    Returns
    -------
    detection, range_rate, path_offset, heading_offset : float or ndarray
        ``dg/dt`` of each signal (Eq. 4.16 for the range rate's own rate) [m/s, m/s^2, m/s,
        1/s].

    Examples
    --------
    >>> from ccm_opt.export.c_library import planar_signal_rates
    >>> q = [100, 0, 0, 75.0, 0, 0, 0, 0, 1, 0, 4.0]
    >>> rates = planar_signal_rates([0, 10, 0, 30, 0, 0], q, [0, 0, 0])
    >>> [round(float(r), 4) for r in rates]  # straight flight: the offset does not change
    [-29.8511, 0.0887, 0.0, 0.0]
    """
    flow = ca.vertcat(x[3:6], a)
    return [ca.jtimes(g, x, flow) for g in planar_signals.casadi(x, q)]


GENERATED = {
    "sizing": (radius_bounds, r2),
    "planar": (
        cone_angles,
        maneuver,
        sharp_maneuver,
        turn_rate,
        planar_signals,
        planar_signal_rates,
        turn_command,
        rotate_about_axis,
        angle_between,
    ),
    "3d": (heading_elevation, body_to_ned, thesis_rates),
    "intruder": (
        collision_cone,
        maneuver,
        sharp_maneuver,
        three_arc_point,
        sharp_turn_point,
        turn_rate,
        range_rate,
        intruder_signals(0),
        clocked_turn_command,
        rotate_about_axis,
        angle_between,
    ),
}
"""The symbolic functions each part of the library calls, generated as C by CasADi under the
names ``ccm_gen_<name>`` (the same expressions: each is called on its own symbols; a
function two parts call is generated once)."""

_PREFIX = "ccm_gen_"
_OPTIONS = {
    "with_header": True,
    "with_export": False,  # no visibility macro: plain C99 declarations
    "casadi_real": "double",
    "casadi_int": "int",
    "prefix": _PREFIX,
}
"""CasADi's code-generation options of the library (``CodeGenerator``)."""
_SOURCES = Path(__file__).with_name("c_sources")

# The signature CasADi gives every generated function; the parameters a function does not
# use are marked used, so that -Wextra's unused-parameter warning has nothing to say.
_BODY = re.compile(
    r"^((?:static )?int \w+\(const casadi_real\*\* arg, casadi_real\*\* res, "
    r"casadi_int\* iw, casadi_real\* w, int mem\) ?\{)$",
    re.MULTILINE,
)
_RELEASE = re.compile(r"^(void \w+_release\(int mem\) ?\{)$", re.MULTILINE)


@dataclass(frozen=True)
class ExportedFiles:
    """The files :func:`export_c` wrote.

    Attributes
    ----------
    directory : pathlib.Path
        The folder.
    header : pathlib.Path
        ``ccm.h``, the header a caller includes.
    sources : tuple of pathlib.Path
        The C sources to compile (generated first).
    build : tuple of pathlib.Path
        The ``Makefile`` and the ``CMakeLists.txt``.
    functions : tuple of str
        The generated functions' C names.
    """

    directory: Path
    header: Path
    sources: tuple[Path, ...]
    build: tuple[Path, ...]
    functions: tuple[str, ...]


def _wrapped(fn: SymbolicFunction) -> ca.Function:
    """``fn``'s CasADi function under its C name: its expressions on its own symbols."""
    f = fn.casadi
    syms = f.sx_in()
    return ca.Function(
        _PREFIX + fn.name, syms, f.call(syms), list(f.name_in()), list(f.name_out())
    )


def generated_source(functions) -> tuple[str, str]:
    """The C source and header CasADi writes for symbolic functions, warning-free.

    Parameters
    ----------
    functions : sequence of SymbolicFunction
        The formulas, each generated as ``ccm_gen_<name>``.

    Returns
    -------
    source : str
        ``ccm_generated.c``: the functions, their sparsity tables (``static const``) and
        CasADi's entry points, each unused parameter marked used (``(void)iw;``).
    header : str
        ``ccm_generated.h``: their declarations and work sizes (``ccm_gen_<name>_SZ_W``...).

    Raises
    ------
    RuntimeError
        If CasADi's output no longer has the shape the unused-parameter marks expect (a new
        CasADi): better loud than a library that no longer compiles under ``-Werror``.

    Examples
    --------
    >>> from ccm_opt.models.geometry import r2
    >>> source, header = generated_source([r2])
    >>> "int ccm_gen_r2(const casadi_real** arg" in header
    True
    >>> "(void)iw;" in source
    True
    """
    gen = ca.CodeGenerator(
        "ccm_generated.c",
        _OPTIONS,
    )
    for fn in functions:
        gen.add(_wrapped(fn))
    source = gen.dump()
    header = _header_of(functions)
    used = r"\1\n  (void)arg; (void)res; (void)iw; (void)w; (void)mem;"
    marked, count = _BODY.subn(used, source)
    marked, released = _RELEASE.subn(r"\1\n  (void)mem;", marked)
    want = 2 * len(functions)
    if count != want or released != len(functions):
        raise RuntimeError(
            f"CasADi {ca.__version__} wrote {count} function bodies and {released} release "
            f"functions where {want} and {len(functions)} were expected"
        )
    return '#include "ccm_generated.h"\n' + marked, header


def _header_of(functions) -> str:
    """The header CasADi writes beside its source, generated on its own (same options)."""
    gen = ca.CodeGenerator(
        "ccm_generated",
        _OPTIONS,
    )
    for fn in functions:
        gen.add(_wrapped(fn))
    with tempfile.TemporaryDirectory(prefix="ccm_generated_") as scratch:
        gen.generate(scratch + "/")
        text = (Path(scratch) / "ccm_generated.h").read_text()
    guard = "CCM_GENERATED_H"
    return f"#ifndef {guard}\n#define {guard}\n{text}\n#endif /* {guard} */\n"


def _check(directory, laws, sizing, lead) -> tuple[Path, tuple[str, ...], bool, float]:
    """Every input checked before a file is written."""
    path_value("directory", directory, "folder")
    if isinstance(laws, str):
        laws = (laws,)
    try:
        laws = tuple(laws)
    except TypeError:
        raise InvalidParameterError("laws", laws, f"must be a sequence of {list(LAWS)}") from None
    for law in laws:
        if not isinstance(law, str) or law not in LAWS:
            raise InvalidParameterError("laws", law, f"must be one of {list(LAWS)}")
    if len(set(laws)) != len(laws):
        raise InvalidParameterError("laws", laws, "names a law twice")
    sizing = bool(check_flag("sizing", sizing))
    if not laws and not sizing:
        raise InvalidParameterError("laws", laws, "is empty and sizing=False: nothing to export")
    lead = real_number("lead", lead, nonneg=True)
    folder = check_output_folder("directory", directory)
    return folder, laws, sizing, lead


def _fill(text: str, sources: list[str], lead: float = 0.0) -> str:
    values = {
        "@VERSION@": __version__,
        "@THESIS_RATIO@": repr(float(CLOSED_FORM_RATIO["thesis"])),
        "@INPUT_MIN@": repr(float(INPUT_RANGE[0])),
        "@INPUT_MAX@": repr(float(INPUT_RANGE[1])),
        "@DETECTION_RTOL@": repr(float(DETECTION_RTOL)),
        "@TANGENT_TOL@": repr(float(TANGENT_TOL)),
        "@ON_PATH_TOL@": repr(float(ON_PATH_TOL)),
        "@LEAD@": repr(float(lead)),
        "@ZERO_ANGLE_TOL@": repr(float(ZERO_ANGLE_TOL)),
        "@NO_TURN_TOL@": repr(_NO_TURN_TOL),
        "@PARALLEL_TOL@": repr(_PARALLEL_TOL),
        "@TWO_PI@": repr(2 * math.pi),
        "@INTRUDER_SCAN@": repr(_INTRUDER_SCAN),
        "@INTRUDER_PER_REGION@": repr(_INTRUDER_PER_REGION),
        "@INTRUDER_FIXED_POINT_TOL@": repr(_INTRUDER_FIXED_POINT_TOL),
        "@INTRUDER_FIXED_POINT_MAX@": repr(_INTRUDER_FIXED_POINT_MAX),
        "@SOURCES@": " ".join(sources),
    }
    for key, value in values.items():
        text = text.replace(key, value)
    return text


def export_c(directory, laws=("planar",), sizing: bool = True, lead: float = 0.0) -> ExportedFiles:
    """Write the guidance law and the radius sizing as a self-contained C99 library.

    Parameters
    ----------
    directory : str or os.PathLike
        The folder to write (created if needed); files of the same names are replaced.
    laws : sequence of str, default ("planar",)
        The laws to export, names of :data:`LAWS` (may be empty with ``sizing=True``);
        ``"3d"`` brings the planar law's source along (it steps it); ``"intruder"`` stands
        alone.
    sizing : bool, default True
        Export the radius sizing ``ccm_size_radius`` (Sec. 6.4.1).
    lead : float, default 0
        The lead [s] the law is exported for, >= 0: the header's ``CCM_DEFAULT_LEAD``, the
        value to give ``ccm_law_params.lead`` (a law with a lead is stepped by
        ``ccm_law_step_measured``, with the vehicle's acceleration). The sizing takes its
        lead per case.

    Returns
    -------
    ExportedFiles
        The header, the sources, the build files and the generated functions' names.

    Raises
    ------
    InvalidParameterError
        Before any file is written: for a directory that is not a path or cannot be
        created or written, an unknown law, a law named twice, nothing to export, a
        ``sizing`` that is not a bool, or a negative or non-finite ``lead``.

    Notes
    -----
    The generated part is CasADi's code of :data:`GENERATED`: the radius bounds of Eqs.
    6.9-6.13 and R2 of Eq. 4.8 for the sizing; the collision-cone angles, the three-arc
    geometry (Eqs. 4.8, 4.17-4.19), the turn rate V / radius (Eq. 4.7), the switching
    signals (Sec. 4.2, Eq. 4.16), their rates along the flight (:data:`planar_signal_rates`,
    for anticipation), the command ``omega x v`` (Eq. 3.6), the sharp turn's geometry
    (``alpha = asin(R_sphere / dd) - atan2(h, d)``, Eq. 4.1), the rotation of a velocity
    about the plane normal (Rodrigues' formula, the sharp turn's jumps) and the angle
    between two vectors (the settling of Sec. 5.1) for the planar law; for the 3D law the
    heading and elevation of a velocity (Eqs. 3.4-3.5), the DCM of Eq. 4.14 (whose body y
    and minus z axes are the right and the up side of the flight) and the thesis's rates
    (Eqs. 5.2-5.3, the ``"away"`` choice's turn for an obstacle on the path); for the
    intruder law the collision cone in relative motion
    (:data:`~ccm_opt.models.cone.collision_cone`), the three-arc and sharp-turn geometry and
    the points of their paths (:data:`~ccm_opt.models.geometry.three_arc_point`,
    :data:`~ccm_opt.models.geometry.sharp_turn_point`), the range rate, the intruder's
    switching signals (:func:`~ccm_opt.sim.guidance.intruder.intruder_signals` of a constant
    velocity) and its command (:data:`~ccm_opt.sim.guidance.intruder.clocked_turn_command`).

    The intruder law's planner (:func:`~ccm_opt.sim.guidance.intruder.plan_intruder`) is
    hand-written around those formulas with the package's constants and decisions, in
    ccm_opt's order of operations: a power ``x**k`` of a Python or NumPy scalar is C's
    ``pow``, the square of a NumPy array a product, each sample of the path's clearance is
    the same sum in the same order, and the samples are streamed (one interval at a time,
    the least bound kept) instead of held in arrays. With ``-ffp-contract=off`` the
    planner's numbers then round as ccm_opt's do, so that its decisions (a candidate that
    keeps the sphere or not, the Illinois steps, the side) are the same even where a
    candidate's clearance is within rounding of ``r_sphere``, the very boundary the
    refinement converges to.

    The 3D law chooses the avoidance direction ``n`` at detection from the measured
    velocity ``v`` (``t = v / |v|``, the commanded direction in cruise) and the obstacle's
    centre ``c``: for ``"away"``, with ``r = c - o`` (``o`` the commanded path's origin) and
    its offset from the commanded line ``r_perp = r - (r . t) t``, ``n = -r_perp /
    |r_perp|`` when ``|r_perp| > CCM_ON_PATH_TOL |r|``, else ``phi_dot up + mu_dot cos(gamma)
    right`` normalized (Eqs. 5.2-5.3 at unit curvature), up when that is below
    ``CCM_NO_TURN_TOL V``; for a named plane the right, the up side, ``cos(theta) up +
    sin(theta) right`` or a vector's part perpendicular to ``v``: the plane
    :func:`~ccm_opt.sim.guidance.planar.plane_frame` takes from the scenario, here from the
    measured velocity and obstacle. The offset is measured from the path's origin, as the
    scenario's ``"away"`` is defined: from the vehicle it is the same in exact arithmetic,
    but the direction of a nearly on-path obstacle's offset is ill-conditioned (``r_perp``
    cancels), and its rounding would differ.

    The maneuver (``ccm_law_params.maneuver``: the curvature maneuver or the sharp turn) and
    the transition rule (``ccm_law_params.transition``: heading or distance) are chosen per
    flight, at run time, not here: each is a branch of the same state machine over the same
    generated formulas, so one library flies all four, a flight computer can switch variant
    without a new build, and every variant the library holds is the one the tests fly. A
    velocity jump (the sharp turn's two, the distance rule's settling) is returned in the
    command (``velocity_reset``, ``velocity``, ``velocity_jump``): the step cannot move the
    vehicle, so the caller applies it.
    The sizing clips the objective's stationary point (``CCM_THESIS_RATIO dd`` for the
    thesis cost, 0 for the energy integral) to ``[R_min, R_max]``; with a lead the
    obstacle's bound is the root of the lagged constraint, found by the safeguarded Newton
    iteration of :func:`~ccm_opt.optimize.radius.optimize_radius` (at most 100 steps, a
    convergence flag in the result). The law's step tests the current region's end on the
    measured state, as the replay's discrete guidance loop does at a guidance rate; with a
    lead, on the signal a lead ahead (:data:`planar_signal_rates`), after planning from the
    point a lead ahead, as :class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance` anticipates.

    Examples
    --------
    >>> import tempfile
    >>> from ccm_opt.export import export_c
    >>> files = export_c(tempfile.mkdtemp())
    >>> files.header.name, [p.name for p in files.sources]
    ('ccm.h', ['ccm_generated.c', 'ccm_sizing.c', 'ccm_planar.c'])
    >>> files.functions[:2]
    ('ccm_gen_radius_bounds', 'ccm_gen_r2')
    >>> [p.name for p in export_c(tempfile.mkdtemp(), laws=["3d"], sizing=False).sources]
    ['ccm_generated.c', 'ccm_planar.c', 'ccm_3d.c']
    >>> [p.name for p in export_c(tempfile.mkdtemp(), laws=["intruder"], sizing=False).sources]
    ['ccm_generated.c', 'ccm_intruder.c']
    >>> export_c(tempfile.mkdtemp(), laws=["4d"])
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: laws='4d': must be one of ['planar', '3d', 'intruder']
    """
    folder, laws, sizing, lead = _check(directory, laws, sizing, lead)
    # the 3D law steps the planar law: its source comes along
    flown = [law for law in LAWS if law in laws or (law == "planar" and "3d" in laws)]
    parts = (["sizing"] if sizing else []) + flown
    functions = list({fn.name: fn for part in parts for fn in GENERATED[part]}.values())
    source, header = generated_source(functions)
    hand = [f"ccm_{part}.c" for part in parts]
    names = ["ccm_generated.c", *hand]
    written = {
        "ccm_generated.c": source,
        "ccm_generated.h": header,
        "ccm.h": _fill((_SOURCES / "ccm.h").read_text(), names, lead),
        "Makefile": _fill((_SOURCES / "Makefile").read_text(), names),
        "CMakeLists.txt": _fill((_SOURCES / "CMakeLists.txt").read_text(), names),
    }
    for name in hand:
        written[name] = _fill((_SOURCES / name).read_text(), names)
    for name, text in written.items():
        (folder / name).write_text(text)
    return ExportedFiles(
        directory=folder,
        header=folder / "ccm.h",
        sources=tuple(folder / n for n in names),
        build=(folder / "Makefile", folder / "CMakeLists.txt"),
        functions=tuple(_PREFIX + fn.name for fn in functions),
    )


__test__ = {"planar_signal_rates": planar_signal_rates.__doc__}  # its own, not the imported
