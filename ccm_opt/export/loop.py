"""Software in the loop: the exported C library compiled, loaded and flown beside ccm_opt's law.

* :func:`c_compiler` finds the system C compiler, :func:`build_library` compiles an exported
  folder (:func:`~ccm_opt.export.c_library.export_c`) into a shared library with the flags
  the library promises to compile under (:data:`STRICT_FLAGS`);
* :class:`ExportedLibrary` calls it through :mod:`ctypes`: ``size_radius`` (the sizing),
  ``law`` (an :class:`ExportedLaw`, whose ``step`` is ``ccm_law_step``), ``law3d`` (an
  :class:`ExportedLaw3d`, the geometric 3D law's ``ccm_law3d_step``) and ``intruder`` (an
  :class:`ExportedIntruderLaw`, the intruder law's ``ccm_intruder_step``);
* :func:`law_parameters` and :func:`law3d_parameters` are the C laws' parameters for a
  scenario (the maneuver, the transition rule and, in 3D, the choice of the avoidance
  plane among them), and :func:`python_law` steps ccm_opt's own
  :class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance` the way the replay's discrete
  guidance loop does (the region's signal tested on each sample);
  :func:`intruder_law_parameters` and :func:`python_intruder_law` are the same for the
  intruder law (:class:`~ccm_opt.sim.guidance.intruder.IntruderGuidance`);
* :func:`fly_sampled` flies either at a guidance rate: the command held over each period,
  the point mass moved along the exact arc of a constant turn-rate vector, a velocity jump
  the law asks for (the sharp turn's, the distance rule's settling) applied at its step, so
  that two laws fed the same samples can be compared step by step, and against the replay
  itself (:func:`~ccm_opt.sim.replay.simulate` with ``guidance_rate``).
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from .._casadi import scalar_call
from .._validation import path_value, real_number
from ..errors import InvalidParameterError
from ..sim.guidance.base import TRANSITIONS
from ..sim.guidance.intruder import IntruderGuidance
from ..sim.guidance.planar import (
    MANEUVERS,
    ReactiveGuidance,
    planar_signals,
    plane_frame,
    turn_command,
)
from ..sim.obstacles import ConstantVelocity, Static, is_moving
from ..sim.replay import default_t_final
from ..sim.scenario import resolve_radius
from .c_library import planar_signal_rates

__all__ = [
    "AVOIDANCE_CODES",
    "MANEUVER_CODES",
    "OBJECTIVE_CODES",
    "STATUS_CODES",
    "STRICT_FLAGS",
    "TRANSITION_CODES",
    "ExportedIntruderLaw",
    "ExportedLaw",
    "ExportedLaw3d",
    "ExportedLibrary",
    "SampledFlight",
    "SizingAnswer",
    "build_library",
    "c_compiler",
    "fly_sampled",
    "intruder_law_parameters",
    "law3d_parameters",
    "law_parameters",
    "python_intruder_law",
    "python_law",
]

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
"""The warnings the exported library compiles without, every one an error."""

STATUS_CODES = {
    0: "CCM_OK",
    1: "CCM_INFEASIBLE",
    2: "CCM_NOT_CONVERGED",
    3: "CCM_CANNOT_AVOID",
    4: "CCM_CANNOT_KEEP_SPHERE",
    -1: "CCM_ERR_NULL",
    -2: "CCM_ERR_NONFINITE",
    -3: "CCM_ERR_RANGE",
    -4: "CCM_ERR_SPEED",
    -5: "CCM_ERR_DETECTION",
    -6: "CCM_ERR_STATE",
}
"""The C library's status codes (``ccm_status`` of ``ccm.h``) and their names."""

OBJECTIVE_CODES = {"thesis": 0, "energy": 1}
"""The sizing's objectives by name, as ``ccm_objective`` numbers them."""

MANEUVER_CODES = {"curvature": 0, "sharp": 1}
"""The law's maneuvers by name (:data:`~ccm_opt.sim.guidance.planar.MANEUVERS`), as
``ccm_maneuver`` numbers them."""

TRANSITION_CODES = {"heading": 0, "distance": 1}
"""The transition rules by name (:data:`~ccm_opt.sim.guidance.base.TRANSITIONS`), as
``ccm_transition`` numbers them."""

AVOIDANCE_CODES = {"away": 0, "horizontal": 1, "vertical": 2, "angle": 3, "vector": 4}
"""The 3D law's choices of the avoidance direction by name, as ``ccm_avoidance`` numbers
them (a scenario's ``avoidance``: a name, an angle about the velocity or a NED vector)."""

_ACTIVE = ("interior", "lower", "upper", "infeasible")  # ccm_active, in order


class _Case(ctypes.Structure):
    _fields_ = [
        ("speed", ctypes.c_double),
        ("detection_distance", ctypes.c_double),
        ("obstacle_radius", ctypes.c_double),
        ("a_max", ctypes.c_double),
        ("lead", ctypes.c_double),
        ("objective", ctypes.c_int),
    ]


class _Result(ctypes.Structure):
    _fields_ = [
        ("r_sphere", ctypes.c_double),
        ("r2", ctypes.c_double),
        ("r_min", ctypes.c_double),
        ("r_max", ctypes.c_double),
        ("obstacle_bound", ctypes.c_double),
        ("active", ctypes.c_int),
        ("converged", ctypes.c_int),
        ("iterations", ctypes.c_int),
    ]


_Vec3 = ctypes.c_double * 3


class _Params(ctypes.Structure):
    _fields_ = [
        ("r_sphere", ctypes.c_double),
        ("detection_distance", ctypes.c_double),
        ("path_origin", _Vec3),
        ("side", _Vec3),
        ("turn", ctypes.c_int),
        ("speed_min", ctypes.c_double),
        ("lead", ctypes.c_double),
        ("maneuver", ctypes.c_int),
        ("transition", ctypes.c_int),
    ]


class _State(ctypes.Structure):
    _fields_ = [
        ("magic", ctypes.c_ulong),
        ("params", _Params),
        ("steps", ctypes.c_ulong),
        ("region", ctypes.c_int),
        ("decided", ctypes.c_int),
        ("status", ctypes.c_int),
        ("detection_time", ctypes.c_double),
        ("detection_point", _Vec3),
        ("tangent", _Vec3),
        ("avoid_direction", _Vec3),
        ("normal", _Vec3),
        ("r2", ctypes.c_double),
        ("r_effective", ctypes.c_double),
        ("ell", ctypes.c_double),
        ("turn_rate", _Vec3 * 3),
        ("detection_range", ctypes.c_double),
        ("alpha", ctypes.c_double),
    ]


class _Params3d(ctypes.Structure):
    _fields_ = [
        ("r_sphere", ctypes.c_double),
        ("detection_distance", ctypes.c_double),
        ("path_origin", _Vec3),
        ("avoidance", ctypes.c_int),
        ("angle", ctypes.c_double),
        ("direction", _Vec3),
        ("turn", ctypes.c_int),
        ("speed_min", ctypes.c_double),
        ("lead", ctypes.c_double),
        ("maneuver", ctypes.c_int),
        ("transition", ctypes.c_int),
    ]


class _State3d(ctypes.Structure):
    _fields_ = [
        ("magic", ctypes.c_ulong),
        ("params", _Params3d),
        ("side", _Vec3),
        ("planar", _State),
    ]


class _IntruderParams(ctypes.Structure):
    _fields_ = [
        ("r_sphere", ctypes.c_double),
        ("detection_distance", ctypes.c_double),
        ("path_origin", _Vec3),
        ("side", _Vec3),
        ("turn", ctypes.c_int),
        ("a_max", ctypes.c_double),
        ("speed_min", ctypes.c_double),
        ("maneuver", ctypes.c_int),
        ("transition", ctypes.c_int),
    ]


class _IntruderState(ctypes.Structure):
    _fields_ = [
        ("magic", ctypes.c_ulong),
        ("params", _IntruderParams),
        ("steps", ctypes.c_ulong),
        ("region", ctypes.c_int),
        ("decided", ctypes.c_int),
        ("status", ctypes.c_int),
        ("feasible", ctypes.c_int),
        ("detection_time", ctypes.c_double),
        ("detection_point", _Vec3),
        ("detection_range", ctypes.c_double),
        ("miss_distance", ctypes.c_double),
        ("tangent", _Vec3),
        ("avoid_direction", _Vec3),
        ("normal", _Vec3),
        ("passage_point", _Vec3),
        ("passage_time", ctypes.c_double),
        ("planning_radius", ctypes.c_double),
        ("predicted_distance", ctypes.c_double),
        ("rejoin_distance", ctypes.c_double),
        ("r2", ctypes.c_double),
        ("r_effective", ctypes.c_double),
        ("ell", ctypes.c_double),
        ("alpha", ctypes.c_double),
        ("turn_rate", _Vec3 * 3),
    ]


class _Command(ctypes.Structure):
    _fields_ = [
        ("turn_rate", _Vec3),
        ("acceleration", _Vec3),
        ("region", ctypes.c_int),
        ("velocity_reset", ctypes.c_int),
        ("velocity", _Vec3),
        ("velocity_jump", ctypes.c_double),
    ]


def c_compiler(names=("gcc", "cc")) -> str | None:
    """The system C compiler: the first of ``names`` on the path (``gcc``, else ``cc``).

    Parameters
    ----------
    names : sequence of str, default ("gcc", "cc")
        The compilers to look for, in order.

    Returns
    -------
    str or None
        Its path, or None when none is found (the compile tests then skip, naming why).

    Examples
    --------
    >>> c_compiler() is None or c_compiler().endswith(("gcc", "cc"))
    True
    """
    return next((found for name in names if (found := shutil.which(name))), None)


def build_library(directory, output=None, flags=("-O2",), compiler=None) -> Path:
    """Compile an exported folder into a shared library, under :data:`STRICT_FLAGS`.

    Parameters
    ----------
    directory : str or os.PathLike
        A folder :func:`~ccm_opt.export.c_library.export_c` wrote.
    output : str or os.PathLike, optional
        The library to write; default ``libccm.so`` in ``directory``.
    flags : sequence of str, default ("-O2",)
        Flags besides the strict ones, ``-fPIC -shared`` and ``-ffp-contract=off`` (no
        fused multiply-add, so the library rounds as CasADi's functions do), e.g.
        ``("-O2", "-fsanitize=address,undefined")``.
    compiler : str, optional
        The compiler; default :func:`c_compiler`.

    Returns
    -------
    pathlib.Path
        The shared library.

    Raises
    ------
    InvalidParameterError
        For a folder without the exported sources.
    RuntimeError
        When no compiler is found, or it fails or warns (its output in the message).

    Examples
    --------
    >>> import tempfile
    >>> from ccm_opt.export import export_c
    >>> from ccm_opt.export.loop import build_library, c_compiler
    >>> folder = export_c(tempfile.mkdtemp()).directory
    >>> c_compiler() is None or build_library(folder).name == "libccm.so"
    True
    """
    folder = path_value("directory", directory, "folder")
    sources = sorted(folder.glob("ccm_*.c"))
    if not (folder / "ccm.h").is_file() or not sources:
        raise InvalidParameterError("directory", str(folder), "holds no exported library")
    cc = compiler or c_compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (gcc or cc on the path)")
    target = folder / "libccm.so" if output is None else Path(output)
    command = [
        cc,
        *STRICT_FLAGS,
        *flags,
        "-ffp-contract=off",
        "-fPIC",
        "-shared",
        "-o",
        str(target),
        *map(str, sources),
        "-lm",
    ]
    done = subprocess.run(command, capture_output=True, text=True, check=False, timeout=600)
    if done.returncode != 0 or done.stderr.strip():
        raise RuntimeError(f"{' '.join(command)} failed:\n{done.stderr}")
    return target


@dataclass(frozen=True)
class SizingAnswer:
    """What ``ccm_size_radius`` returned for one case.

    Attributes
    ----------
    status : str
        A name of :data:`STATUS_CODES` (``"CCM_OK"``, ``"CCM_INFEASIBLE"``, ...).
    r_sphere, r2, r_min, r_max, obstacle_bound : float
        The radius and R2 [m] (NaN when infeasible), the admissible interval, and the
        obstacle's (lagged) lower bound [m].
    active : str
        ``"interior"``, ``"lower"``, ``"upper"`` or ``"infeasible"``.
    converged : bool
        Whether the lagged bound's iteration converged (True without a lead).
    iterations : int
        Its Newton iterations.
    """

    status: str
    r_sphere: float
    r2: float
    r_min: float
    r_max: float
    obstacle_bound: float
    active: str
    converged: bool
    iterations: int


def _code(name: str, value, codes: dict) -> int:
    """A variant's C number: a name of ``codes``, or a number that reaches C unchecked (for
    the tests of C's own check)."""
    if isinstance(value, str):
        if value not in codes:
            raise InvalidParameterError(name, value, f"must be one of {list(codes)}")
        return codes[value]
    return int(value)


class ExportedLaw:
    """One flight of the exported law: a ``ccm_law_state`` this object owns.

    Parameters
    ----------
    library : ExportedLibrary
        The loaded library.
    params : dict
        The fields of ``ccm_law_params`` (:func:`law_parameters`); ``maneuver`` and
        ``transition`` by name (:data:`MANEUVER_CODES`, :data:`TRANSITION_CODES`).

    Raises
    ------
    InvalidParameterError
        For a library exported without the law, a maneuver or transition rule of unknown
        name, or when ``ccm_law_init`` refuses the parameters (its status named).
    """

    _prefix = "ccm_law"

    def __init__(self, library: ExportedLibrary, params: dict) -> None:
        self._lib = library
        if not hasattr(library.cdll, self._prefix + "_init"):
            raise InvalidParameterError(
                "library", str(library.path), f"was exported without {self._prefix}_init"
            )
        self.state, p = self._structs(params)
        init = getattr(library.cdll, self._prefix + "_init")
        code = init(ctypes.byref(self.state), ctypes.byref(p))
        if code != 0:
            said = STATUS_CODES[code]
            raise InvalidParameterError("params", params, f"{self._prefix}_init says {said}")
        self._step = getattr(library.cdll, self._prefix + "_step_measured")

    @staticmethod
    def _structs(params: dict) -> tuple:
        """A zeroed state and the parameters' C struct."""
        p = _Params(
            r_sphere=params["r_sphere"],
            detection_distance=params["detection_distance"],
            path_origin=_Vec3(*params["path_origin"]),
            side=_Vec3(*params["side"]),
            turn=int(params["turn"]),
            speed_min=params["speed_min"],
            lead=params.get("lead", 0.0),
            **_variant_codes(params),
        )
        return _State(), p

    def step(self, t, position, velocity, obstacle, acceleration=None) -> tuple:
        """``ccm_law_step`` (``ccm_law_step_measured`` with an acceleration) at one sample.

        Parameters
        ----------
        t : float
            Time [s].
        position, velocity : array_like (3,)
            The vehicle's position [m] and velocity [m/s].
        obstacle : array_like (3,)
            The obstacle's centre [m].
        acceleration : array_like (3,), optional
            The vehicle's acceleration ``dv/dt`` [m/s^2] (needed with a lead).

        Returns
        -------
        status : str
            A name of :data:`STATUS_CODES`.
        region : int
            The region after the step.
        turn_rate, acceleration : ndarray (3,)
            The command [rad/s], [m/s^2] (the acceleration of the velocity after a jump).
        velocity : ndarray (3,) or None
            The velocity the law jumps the vehicle to at this step (``velocity_reset``), or
            None.
        jump : float
            The jump's angle [rad], positive towards the avoidance direction (0 without).
        """
        out = _Command()
        acc = None if acceleration is None else _Vec3(*map(float, acceleration))
        code = self._step(
            ctypes.byref(self.state),
            ctypes.c_double(t),
            _Vec3(*map(float, position)),
            _Vec3(*map(float, velocity)),
            acc,
            _Vec3(*map(float, obstacle)),
            ctypes.byref(out),
        )
        return _answer(code, out)

    def __call__(self, t, position, velocity, obstacle, acceleration=None) -> tuple:
        """The step as :func:`fly_sampled` calls it: ``(region, turn_rate, velocity, jump)``.

        Parameters
        ----------
        t, position, velocity, obstacle, acceleration
            As in :meth:`step`.

        Returns
        -------
        tuple
            :meth:`step`'s region, turn rate, velocity after a jump (or None) and jump.
        """
        _, region, omega, _, after, jump = self.step(t, position, velocity, obstacle, acceleration)
        return region, omega, after, jump


def _answer(code: int, out: _Command) -> tuple:
    """A step's status name, region, turn rate, acceleration, velocity after a jump (or
    None) and jump angle, from its return code and command."""
    return (
        STATUS_CODES[code],
        int(out.region),
        np.array(out.turn_rate[:]),
        np.array(out.acceleration[:]),
        np.array(out.velocity[:]) if out.velocity_reset else None,
        float(out.velocity_jump),
    )


def _variant_codes(params: dict) -> dict:
    return {
        "maneuver": _code("maneuver", params.get("maneuver", "curvature"), MANEUVER_CODES),
        "transition": _code("transition", params.get("transition", "heading"), TRANSITION_CODES),
    }


class ExportedLaw3d(ExportedLaw):
    """One flight of the exported geometric 3D law: a ``ccm_law3d_state`` this object owns.

    The same steps as :class:`ExportedLaw` (``step`` is ``ccm_law3d_step_measured``,
    called alike); the law chooses the plane of its maneuver at detection.

    Parameters
    ----------
    library : ExportedLibrary
        The loaded library (exported with the ``"3d"`` law).
    params : dict
        The fields of ``ccm_law3d_params`` (:func:`law3d_parameters`); ``avoidance``,
        ``maneuver`` and ``transition`` by name (:data:`AVOIDANCE_CODES`, ...).

    Raises
    ------
    InvalidParameterError
        For a library exported without the 3D law, an avoidance, maneuver or transition rule
        of unknown name, or when ``ccm_law3d_init`` refuses the parameters (its status
        named).
    """

    _prefix = "ccm_law3d"

    @staticmethod
    def _structs(params: dict) -> tuple:
        p = _Params3d(
            r_sphere=params["r_sphere"],
            detection_distance=params["detection_distance"],
            path_origin=_Vec3(*params["path_origin"]),
            avoidance=_code("avoidance", params.get("avoidance", "away"), AVOIDANCE_CODES),
            angle=params.get("angle", 0.0),
            direction=_Vec3(*params.get("direction", (0.0, 0.0, 0.0))),
            turn=int(params["turn"]),
            speed_min=params["speed_min"],
            lead=params.get("lead", 0.0),
            **_variant_codes(params),
        )
        return _State3d(), p

    @property
    def side(self) -> np.ndarray:
        """The avoidance direction the law chose its plane with (``state.side``)."""
        return np.array(self.state.side[:])


class ExportedIntruderLaw:
    """One flight of the exported intruder law: a ``ccm_intruder_state`` this object owns.

    Parameters
    ----------
    library : ExportedLibrary
        The loaded library (exported with the ``"intruder"`` law).
    params : dict
        The fields of ``ccm_intruder_params`` (:func:`intruder_law_parameters`);
        ``maneuver`` and ``transition`` by name.

    Raises
    ------
    InvalidParameterError
        For a library exported without the intruder law, a maneuver or transition rule of
        unknown name, or when ``ccm_intruder_init`` refuses the parameters (its status
        named).
    """

    def __init__(self, library: ExportedLibrary, params: dict) -> None:
        if not hasattr(library.cdll, "ccm_intruder_init"):
            raise InvalidParameterError(
                "library", str(library.path), "was exported without ccm_intruder_init"
            )
        p = _IntruderParams(
            r_sphere=params["r_sphere"],
            detection_distance=params["detection_distance"],
            path_origin=_Vec3(*params["path_origin"]),
            side=_Vec3(*params["side"]),
            turn=int(params["turn"]),
            a_max=params["a_max"],
            speed_min=params["speed_min"],
            **_variant_codes(params),
        )
        self.state = _IntruderState()
        code = library.cdll.ccm_intruder_init(ctypes.byref(self.state), ctypes.byref(p))
        if code != 0:
            said = STATUS_CODES[code]
            raise InvalidParameterError("params", params, f"ccm_intruder_init says {said}")
        self._step = library.cdll.ccm_intruder_step

    def step(self, t, position, velocity, intruder_position, intruder_velocity) -> tuple:
        """``ccm_intruder_step`` at one sample.

        Parameters
        ----------
        t : float
            Time [s].
        position, velocity : array_like (3,)
            The vehicle's position [m] and velocity [m/s].
        intruder_position, intruder_velocity : array_like (3,)
            The intruder's estimated centre at ``t`` [m] and velocity [m/s].

        Returns
        -------
        status : str
            A name of :data:`STATUS_CODES`.
        region : int
            The region after the step.
        turn_rate, acceleration : ndarray (3,)
            The command [rad/s], [m/s^2] (the acceleration of the velocity after a jump).
        velocity : ndarray (3,) or None
            The velocity the law jumps the vehicle to at this step, or None.
        jump : float
            The jump's angle [rad], positive towards the avoidance direction (0 without).
        """
        out = _Command()
        code = self._step(
            ctypes.byref(self.state),
            ctypes.c_double(t),
            _Vec3(*map(float, position)),
            _Vec3(*map(float, velocity)),
            _Vec3(*map(float, intruder_position)),
            _Vec3(*map(float, intruder_velocity)),
            ctypes.byref(out),
        )
        return _answer(code, out)

    def __call__(self, t, position, velocity, obstacle, acceleration=None, obstacle_velocity=None):
        """The step as :func:`fly_sampled` calls it: ``(region, turn_rate, velocity, jump)``.

        Parameters
        ----------
        t, position, velocity : float, array_like (3,)
            As in :meth:`step`.
        obstacle, obstacle_velocity : array_like (3,)
            The intruder's estimated centre [m] and velocity [m/s] (None: at rest).
        acceleration : array_like (3,), optional
            Not read (the law has no lead).

        Returns
        -------
        tuple
            :meth:`step`'s region, turn rate, velocity after a jump (or None) and jump.
        """
        del acceleration
        u = np.zeros(3) if obstacle_velocity is None else obstacle_velocity
        _, region, omega, _, after, jump = self.step(t, position, velocity, obstacle, u)
        return region, omega, after, jump

    @property
    def plan(self) -> dict:
        """The plan the C law made at detection: ``feasible``, ``planning_radius``,
        ``passage_point``, ``passage_time``, ``predicted_distance``, ``avoid_direction`` and
        ``status`` (a name of :data:`STATUS_CODES`), read from its state."""
        st = self.state
        return {
            "status": STATUS_CODES[int(st.status)],
            "feasible": bool(st.feasible),
            "planning_radius": float(st.planning_radius),
            "passage_point": np.array(st.passage_point[:]),
            "passage_time": float(st.passage_time),
            "predicted_distance": float(st.predicted_distance),
            "avoid_direction": np.array(st.avoid_direction[:]),
        }


class ExportedLibrary:
    """The exported C library, loaded through :mod:`ctypes`.

    Parameters
    ----------
    path : str or os.PathLike
        The shared library (:func:`build_library`).
    """

    def __init__(self, path) -> None:
        self.path = path_value("path", path)
        self.cdll = ctypes.CDLL(str(self.path))
        # a library exported without the sizing, or without a law, lacks its functions
        if hasattr(self.cdll, "ccm_size_radius"):
            self.cdll.ccm_size_radius.argtypes = [ctypes.POINTER(_Case), ctypes.POINTER(_Result)]
            self.cdll.ccm_size_radius.restype = ctypes.c_int
        if hasattr(self.cdll, "ccm_law_step"):
            self.cdll.ccm_law_init.argtypes = [ctypes.POINTER(_State), ctypes.POINTER(_Params)]
            self.cdll.ccm_law_init.restype = ctypes.c_int
            self.cdll.ccm_law_step.argtypes = [
                ctypes.POINTER(_State),
                ctypes.c_double,
                _Vec3,
                _Vec3,
                _Vec3,
                ctypes.POINTER(_Command),
            ]
            self.cdll.ccm_law_step.restype = ctypes.c_int
            self.cdll.ccm_law_step_measured.argtypes = [
                ctypes.POINTER(_State),
                ctypes.c_double,
                _Vec3,
                _Vec3,
                ctypes.POINTER(ctypes.c_double),
                _Vec3,
                ctypes.POINTER(_Command),
            ]
            self.cdll.ccm_law_step_measured.restype = ctypes.c_int
        if hasattr(self.cdll, "ccm_law3d_step"):
            self.cdll.ccm_law3d_init.argtypes = [
                ctypes.POINTER(_State3d),
                ctypes.POINTER(_Params3d),
            ]
            self.cdll.ccm_law3d_init.restype = ctypes.c_int
            self.cdll.ccm_law3d_step_measured.argtypes = [
                ctypes.POINTER(_State3d),
                ctypes.c_double,
                _Vec3,
                _Vec3,
                ctypes.POINTER(ctypes.c_double),
                _Vec3,
                ctypes.POINTER(_Command),
            ]
            self.cdll.ccm_law3d_step_measured.restype = ctypes.c_int
        if hasattr(self.cdll, "ccm_intruder_step"):
            self.cdll.ccm_intruder_init.argtypes = [
                ctypes.POINTER(_IntruderState),
                ctypes.POINTER(_IntruderParams),
            ]
            self.cdll.ccm_intruder_init.restype = ctypes.c_int
            self.cdll.ccm_intruder_step.argtypes = [
                ctypes.POINTER(_IntruderState),
                ctypes.c_double,
                _Vec3,
                _Vec3,
                _Vec3,
                _Vec3,
                ctypes.POINTER(_Command),
            ]
            self.cdll.ccm_intruder_step.restype = ctypes.c_int

    def size_radius(
        self, speed, detection_distance, obstacle_radius, a_max, lead=0.0, objective="thesis"
    ) -> SizingAnswer:
        """``ccm_size_radius`` for one case.

        Parameters
        ----------
        speed, detection_distance, obstacle_radius, a_max : float
            V [m/s], dd [m], r_obstacle [m], a_max [m/s^2].
        lead : float, default 0
            The vehicle's effective delay [s].
        objective : {"thesis", "energy"}, default "thesis"
            A name of :data:`OBJECTIVE_CODES` (any other number reaches C unchecked here,
            for the tests of its own check).

        Returns
        -------
        SizingAnswer
        """
        code = OBJECTIVE_CODES.get(objective, objective)
        case = _Case(speed, detection_distance, obstacle_radius, a_max, lead, int(code))
        res = _Result()
        status = self.cdll.ccm_size_radius(ctypes.byref(case), ctypes.byref(res))
        return SizingAnswer(
            status=STATUS_CODES[status],
            r_sphere=res.r_sphere,
            r2=res.r2,
            r_min=res.r_min,
            r_max=res.r_max,
            obstacle_bound=res.obstacle_bound,
            active=_ACTIVE[res.active] if status >= 0 else "",
            converged=bool(res.converged),
            iterations=int(res.iterations),
        )

    def law(self, params: dict) -> ExportedLaw:
        """A new flight of the law (``ccm_law_init``).

        Parameters
        ----------
        params : dict
            The fields of ``ccm_law_params`` (:func:`law_parameters`).

        Returns
        -------
        ExportedLaw
        """
        return ExportedLaw(self, params)

    def law3d(self, params: dict) -> ExportedLaw3d:
        """A new flight of the geometric 3D law (``ccm_law3d_init``).

        Parameters
        ----------
        params : dict
            The fields of ``ccm_law3d_params`` (:func:`law3d_parameters`).

        Returns
        -------
        ExportedLaw3d
        """
        return ExportedLaw3d(self, params)

    def intruder(self, params: dict) -> ExportedIntruderLaw:
        """A new flight of the intruder law (``ccm_intruder_init``).

        Parameters
        ----------
        params : dict
            The fields of ``ccm_intruder_params`` (:func:`intruder_law_parameters`).

        Returns
        -------
        ExportedIntruderLaw
        """
        return ExportedIntruderLaw(self, params)


def law_parameters(
    scenario,
    speed_min: float = 1.0,
    lead: float = 0.0,
    maneuver: str = "curvature",
    transition: str = "heading",
) -> dict:
    """The C law's parameters (``ccm_law_params``) for a scenario of one static obstacle.

    Parameters
    ----------
    scenario : Scenario
        The encounter (its radius resolved if it is to be optimized).
    speed_min : float, default 1
        The least speed the law accepts [m/s].
    lead : float, default 0
        The lead the law anticipates [s] (a vehicle model's ``lead``).
    maneuver : {"curvature", "sharp"}, default "curvature"
        The maneuver (``ccm_law_params.maneuver``): the three arcs or the sharp turn of
        Eq. 4.1.
    transition : {"heading", "distance"}, default "heading"
        How region 3 ends (``ccm_law_params.transition``, Sec. 5.1).

    Returns
    -------
    dict
        ``r_sphere``, ``detection_distance``, ``path_origin`` (the start), ``side`` (the
        plane's reference side, :func:`~ccm_opt.sim.guidance.planar.plane_frame`), ``turn``
        (-1 for a ``"left"`` or ``"down"`` turn, else +1), ``speed_min``, ``lead``,
        ``maneuver`` and ``transition``.

    Raises
    ------
    InvalidParameterError
        For a non-positive ``speed_min``, a negative ``lead``, or an unknown ``maneuver``
        or ``transition``.

    Notes
    -----
    The variant is a parameter of the flight, not of the export: the library holds every
    maneuver and transition rule (:func:`~ccm_opt.export.c_library.export_c`).

    Examples
    --------
    >>> from ccm_opt.studies.thesis import scenario
    >>> p = law_parameters(scenario(1))
    >>> p["r_sphere"], p["detection_distance"], p["turn"], p["maneuver"]
    (50.0, 75.0, 1, 'curvature')
    >>> law_parameters(scenario(1), maneuver="instant")
    Traceback (most recent call last):
    ...
    ccm_opt.errors.InvalidParameterError: maneuver='instant': must be one of ['curvature', 'sharp']
    """
    _check_variant(maneuver, transition)
    s = resolve_radius(scenario)
    return {
        "r_sphere": float(s.r_sphere),
        "detection_distance": float(s.detection_distance),
        "path_origin": [float(x) for x in s.start],
        "side": [float(x) for x in plane_frame(s)[1]],
        "turn": -1 if s.turn in ("left", "down") else 1,
        "speed_min": real_number("speed_min", speed_min, positive=True),
        "lead": real_number("lead", lead, nonneg=True),
        "maneuver": maneuver,
        "transition": transition,
    }


def law3d_parameters(
    scenario,
    speed_min: float = 1.0,
    lead: float = 0.0,
    maneuver: str = "curvature",
    transition: str = "heading",
) -> dict:
    """The 3D law's parameters (``ccm_law3d_params``) for a scenario of one static obstacle.

    Parameters
    ----------
    scenario : Scenario
        The encounter: ``plane="3d"`` with any ``avoidance`` but ``"optimal"``, or a
        horizontal or vertical one (flown as the avoidance ``"horizontal"`` or
        ``"vertical"``).
    speed_min, lead, maneuver, transition
        As in :func:`law_parameters`.

    Returns
    -------
    dict
        ``r_sphere``, ``detection_distance``, ``path_origin`` (the start), ``avoidance`` (a
        name of :data:`AVOIDANCE_CODES`: the scenario's name, ``"angle"`` for an angle about
        the velocity, ``"vector"`` for a NED vector), ``angle`` [rad] and ``direction`` (0
        and zeros unless named), ``turn`` (-1 for a ``"left"`` or ``"down"`` turn, else +1),
        ``speed_min``, ``lead``, ``maneuver`` and ``transition``.

    Raises
    ------
    InvalidParameterError
        For ``avoidance="optimal"`` (the plane of least energy is an NLP the exported law
        does not solve: give its direction as a vector), a scenario of several obstacles,
        and as :func:`law_parameters`.

    Notes
    -----
    Unlike :func:`law_parameters` no plane is given: the C law chooses the avoidance
    direction from the velocity and the obstacle at detection (``ccm_avoidance``,
    :func:`~ccm_opt.export.c_library.export_c`'s Notes), which for a vehicle cruising on its
    commanded line is the plane :func:`~ccm_opt.sim.guidance.planar.plane_frame` takes.

    Examples
    --------
    >>> from ccm_opt.studies.thesis import scenario
    >>> p = law3d_parameters(scenario(3))
    >>> p["avoidance"], p["turn"], p["r_sphere"]
    ('away', 1, 50.0)
    >>> law3d_parameters(scenario(1))["avoidance"]
    'horizontal'
    """
    _check_variant(maneuver, transition)
    s = resolve_radius(scenario)
    s.single_obstacle("the exported 3D law")
    spec = s.plane if s.plane != "3d" else s.avoidance
    if spec == "optimal":
        raise InvalidParameterError(
            "avoidance",
            spec,
            "the plane of least energy is Ipopt's, not the exported law's: give its "
            "direction as a vector",
        )
    angle, direction = 0.0, (0.0, 0.0, 0.0)
    if isinstance(spec, float):
        spec, angle = "angle", spec
    elif isinstance(spec, tuple):
        spec, direction = "vector", spec
    return {
        "r_sphere": float(s.r_sphere),
        "detection_distance": float(s.detection_distance),
        "path_origin": [float(x) for x in s.start],
        "avoidance": spec,
        "angle": float(angle),
        "direction": [float(x) for x in direction],
        "turn": -1 if s.turn in ("left", "down") else 1,
        "speed_min": real_number("speed_min", speed_min, positive=True),
        "lead": real_number("lead", lead, nonneg=True),
        "maneuver": maneuver,
        "transition": transition,
    }


def _check_variant(maneuver, transition) -> None:
    for name, value, names in (
        ("maneuver", maneuver, MANEUVERS),
        ("transition", transition, TRANSITIONS),
    ):
        if not isinstance(value, str) or value not in names:
            raise InvalidParameterError(name, value, f"must be one of {list(names)}")


def python_law(
    scenario,
    dynamics=None,
    anticipate: bool = False,
    maneuver: str = "curvature",
    transition: str = "heading",
):
    """ccm_opt's planar law stepped as the replay's discrete guidance loop steps it.

    Parameters
    ----------
    scenario : Scenario
        The encounter.
    dynamics : VehicleDynamics, optional
        The vehicle model the law commands (default the scenario's).
    anticipate : bool, default False
        Anticipate the model's ``lead`` (:class:`~ccm_opt.sim.guidance.planar.ReactiveGuidance`).
    maneuver : {"curvature", "sharp"}, default "curvature"
        The law's maneuver.
    transition : {"heading", "distance"}, default "heading"
        The law's transition rule (Sec. 5.1).

    Returns
    -------
    callable
        ``step(t, position, velocity, obstacle, acceleration=None) -> (region, turn_rate,
        velocity, jump)``: at the first call the law's detection test (``detects``, within
        dd and closing); after it, the current region's signal on the sample, a lead ahead
        if the law anticipates (``g + lead dg/dt``, the rate from ``acceleration``,
        :data:`~ccm_opt.export.c_library.planar_signal_rates`), ``direction * value >= 0``
        ending the region (:meth:`~ccm_opt.sim.guidance.planar.ReactiveGuidance.switch`).
        ``velocity`` is the velocity the switch jumped the state to (the sharp turn's jumps,
        the distance rule's settling), None when the step left it, and ``jump`` the
        switch's ``heading_jump`` [rad] (0 without a switch).

    Raises
    ------
    InvalidParameterError
        For an unknown ``maneuver`` or ``transition``.

    Examples
    --------
    >>> from ccm_opt.studies.thesis import scenario
    >>> step = python_law(scenario(1))
    >>> step(0.0, [0, 0, 10], [30, 30, 0], [150, 150, 10])[0]
    0
    """
    _check_variant(maneuver, transition)
    guidance = ReactiveGuidance(
        resolve_radius(scenario),
        maneuver=maneuver,
        dynamics=dynamics,
        transition=transition,
        anticipate=anticipate,
    )
    size = guidance.dynamics.state_size
    first = [True]

    def step(t, position, velocity, obstacle, acceleration=None):
        del obstacle  # the law reads its obstacle from the scenario
        x = np.zeros(size)  # the law reads the position and velocity of the state only
        x[0:3], x[3:6] = position, velocity
        switch = False
        if first[0]:
            first[0] = False
            switch = guidance.detects(x)
        else:
            law = guidance.law()
            if law.signal is not None:
                q = guidance.signal_parameters()
                value = scalar_call(planar_signals, x[:6], q)[law.signal]
                if law.lead:
                    rate = scalar_call(planar_signal_rates, x[:6], q, acceleration)
                    value = value + law.lead * rate[law.signal]
                switch = law.direction * value >= 0
        after, jump = None, 0.0
        if switch:
            event, state = guidance.switch(float(t), x)
            jump = float(event.heading_jump)
            if not np.array_equal(state[3:6], x[3:6]):
                after = np.array(state[3:6], dtype=float)
        omega = np.asarray(guidance.law().turn_rate, dtype=float)
        return int(guidance.region), omega, after, jump

    return step


def intruder_law_parameters(
    scenario, speed_min: float = 1.0, maneuver: str = "curvature", transition: str = "heading"
) -> dict:
    """The C intruder law's parameters (``ccm_intruder_params``) for a scenario.

    Parameters
    ----------
    scenario : Scenario
        The encounter: one obstacle (at constant velocity, or at rest), a numeric
        ``r_sphere``.
    speed_min : float, default 1
        The least speed the law accepts [m/s].
    maneuver : {"curvature", "sharp"}, default "curvature"
        The maneuver flown about the virtual obstacle.
    transition : {"heading", "distance"}, default "heading"
        The transition rule (Sec. 5.1).

    Returns
    -------
    dict
        ``r_sphere``, ``detection_distance``, ``path_origin`` (the start), ``side`` (the
        scenario's plane, :func:`~ccm_opt.sim.guidance.planar.plane_frame`), ``turn`` (-1
        for a ``"left"`` or ``"down"`` turn, else +1), ``a_max`` (the vehicle's),
        ``speed_min``, ``maneuver`` and ``transition``.

    Raises
    ------
    InvalidParameterError
        For a non-positive ``speed_min``, an unknown ``maneuver`` or ``transition``, a
        scenario of several obstacles.

    Examples
    --------
    >>> from ccm_opt.studies.encounters import intruder_scenario
    >>> p = intruder_law_parameters(intruder_scenario("head-on", 25.0))
    >>> p["r_sphere"], p["a_max"] > 49, [round(x, 12) + 0.0 for x in p["side"]]
    (150.0, True, [0.0, 1.0, 0.0])
    """
    p = law_parameters(scenario, speed_min, 0.0, maneuver, transition)
    del p["lead"]
    p["a_max"] = float(resolve_radius(scenario).vehicle.a_max)
    return p


def python_intruder_law(scenario, maneuver: str = "curvature", transition: str = "heading"):
    """ccm_opt's intruder law stepped as the replay's discrete guidance loop steps it.

    Parameters
    ----------
    scenario : Scenario
        The encounter, its obstacle at constant velocity (or at rest).
    maneuver : {"curvature", "sharp"}, default "curvature"
        The law's maneuver.
    transition : {"heading", "distance"}, default "heading"
        The law's transition rule.

    Returns
    -------
    callable
        ``step(t, position, velocity, obstacle, acceleration=None, obstacle_velocity=None)
        -> (region, turn_rate, velocity, jump)``, as :func:`python_law`'s: at the first call
        :meth:`~ccm_opt.sim.guidance.intruder.IntruderGuidance.detects`, after it the current
        region's signal of :func:`~ccm_opt.sim.guidance.intruder.intruder_signals` on the
        sample and its time, ``direction * value >= 0`` ending the region. The law reads the
        obstacle from the scenario (the estimates given are not read).

    Raises
    ------
    InvalidParameterError
        For an unknown ``maneuver`` or ``transition``, or an obstacle neither
        :class:`~ccm_opt.sim.obstacles.ConstantVelocity` nor
        :class:`~ccm_opt.sim.obstacles.Static` (a track or a user's motion model: the law
        would re-plan where its velocity changes, which this loop does not fly).

    Examples
    --------
    >>> from ccm_opt.studies.encounters import intruder_scenario
    >>> step = python_intruder_law(intruder_scenario("head-on", 25.0))
    >>> step(0.0, [0, 0, 0], [75, 0, 0], None)[0]
    0
    """
    _check_variant(maneuver, transition)
    s = resolve_radius(scenario)
    guidance = IntruderGuidance(s, maneuver=maneuver, transition=transition)
    if not isinstance(s.obstacle.motion, ConstantVelocity | Static):
        raise InvalidParameterError(
            "scenario", scenario, "the loop flies an obstacle at constant velocity"
        )
    first = [True]

    def step(t, position, velocity, obstacle, acceleration=None, obstacle_velocity=None):
        del obstacle, acceleration, obstacle_velocity  # read from the scenario
        x = np.zeros(7)  # the state and the clock
        x[0:3], x[3:6], x[6] = position, velocity, t
        switch = False
        if first[0]:
            first[0] = False
            switch = guidance.detects(x[:6])
        else:
            law = guidance.law()
            if law.signal is not None:
                value = guidance.signals.named(x, guidance.signal_parameters())[law.signal]
                switch = law.direction * float(value) >= 0
        after, jump = None, 0.0
        if switch:
            event, state = guidance.switch(float(t), x[:6])
            jump = float(event.heading_jump)
            if not np.array_equal(state[3:6], x[3:6]):
                after = np.array(state[3:6], dtype=float)
        omega = np.asarray(guidance.law().turn_rate, dtype=float)
        return int(guidance.region), omega, after, jump

    step.guidance = guidance
    return step


@dataclass(frozen=True)
class SampledFlight:
    """A flight at a guidance rate (:func:`fly_sampled`), one row per guidance step.

    Attributes
    ----------
    t : ndarray (N,)
        The steps' times [s].
    position, velocity : ndarray (N, 3)
        The state each step was given [m, m/s].
    region : ndarray (N,) of int
        The region after each step.
    turn_rate : ndarray (N, 3)
        The command of each step [rad/s], held until the next.
    reset : ndarray (N,) of bool
        Whether the step jumped the velocity (the sharp turn's jumps, the distance rule's
        settling); ``velocity`` is the one the step was given, before the jump.
    jump : ndarray (N,)
        The jump's angle [rad], positive towards the avoidance direction (0 without).
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    region: np.ndarray
    turn_rate: np.ndarray
    reset: np.ndarray
    jump: np.ndarray

    def least_distance(self, center) -> float:
        """The least distance of the steps' positions from a centre [m].

        Parameters
        ----------
        center : array_like (3,)
            The obstacle's centre [m].

        Returns
        -------
        float
        """
        return float(np.min(np.linalg.norm(self.position - np.asarray(center), axis=1)))


def _cross(a, b) -> np.ndarray:
    """``a x b`` of two 3-vectors: :func:`numpy.cross`'s products and differences, without
    its per-call overhead (the loop's bottleneck)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _arc(position, velocity, omega, tau):
    """The point mass after ``tau`` seconds of a constant turn-rate vector: exact."""
    rate = float(np.linalg.norm(omega))
    if rate == 0.0:
        return position + tau * velocity, velocity.copy()
    k = omega / rate
    along = k * float(k @ velocity)
    perp = velocity - along
    side = _cross(k, perp)
    a = rate * tau
    pos = position + tau * along + (math.sin(a) * perp + (1.0 - math.cos(a)) * side) / rate
    vel = along + math.cos(a) * perp + math.sin(a) * side
    return pos, vel


def fly_sampled(
    step, scenario, rate: float, t_final: float | None = None, dynamics=None
) -> SampledFlight:
    """Fly a law at a guidance rate: steps at ``k / rate``, the command held in between.

    Parameters
    ----------
    step : callable
        ``step(t, position, velocity, obstacle, acceleration) -> (region, turn_rate,
        velocity, jump)``, as :func:`python_law` and an :class:`ExportedLaw` give it:
        ``velocity`` the velocity the law jumps the vehicle to at the step (None for none),
        ``jump`` its angle [rad]; a law without jumps may return ``(region, turn_rate)``.
        Against a moving obstacle (:func:`~ccm_opt.sim.obstacles.is_moving`) ``obstacle``
        is its centre at ``t`` and its velocity then is given as the keyword
        ``obstacle_velocity`` (a perfect estimate), as :func:`python_intruder_law` and an
        :class:`ExportedIntruderLaw` take it.
    scenario : Scenario
        The encounter (start, commanded velocity, one obstacle).
    rate : float
        The guidance rate [Hz], > 0.
    t_final : float, optional
        End time [s]; default the replay's (:func:`~ccm_opt.sim.replay.default_t_final`).
    dynamics : VehicleDynamics, optional
        A vehicle model that does not fly the command exactly (a lag): integrated between
        steps by CVODES at 1e-12 tolerances, commanded ``omega x v``, its acceleration
        ``dynamics.acceleration`` given to each step. Default: the ideal point mass, flown
        on exact arcs.

    Returns
    -------
    SampledFlight

    Notes
    -----
    For the point mass, between steps the velocity turns about the held turn-rate vector at
    ``|omega|`` and the position is its integral in closed form, so the flight has no
    integration error at all: two laws that agree step by step fly the same positions to
    rounding (its acceleration given to a step is ``omega x v`` of the command held before
    it). A velocity jump is applied at its step, the position kept, as the replay applies
    the state :meth:`~ccm_opt.sim.guidance.planar.ReactiveGuidance.switch` returns; the
    period is then flown from the new velocity (for a vehicle model, its velocity states
    ``[3:6]`` are set, the others kept).

    Examples
    --------
    >>> from ccm_opt.studies.thesis import scenario
    >>> flight = fly_sampled(python_law(scenario(1)), scenario(1), 50.0)
    >>> sorted(set(flight.region.tolist()))
    [0, 1, 2, 3, 4]
    >>> round(flight.least_distance([150, 150, 10]), 2)
    50.0
    """
    rate = real_number("rate", rate, positive=True)
    s = resolve_radius(scenario)
    t_end = default_t_final(s) if t_final is None else real_number("t_final", t_final)
    center = np.asarray(s.obstacle.position(0.0), dtype=float)
    moving = is_moving(s.obstacle)
    n = math.floor(t_end * rate + 1e-9) + 1
    period = 1.0 / rate
    if dynamics is None:
        state = np.concatenate([np.asarray(s.start, float), np.asarray(s.velocity, float)])
        advance = None
    else:
        state = np.asarray(dynamics.initial_state(s.start, s.velocity), dtype=float)
        advance = _period(dynamics, period)
    omega = np.zeros(3)
    ts, ps, vs, rs, ws, resets, jumps = [], [], [], [], [], [], []
    for k in range(n):
        t = k / rate
        pos, vel = state[0:3].copy(), state[3:6].copy()
        if advance is None:
            acc = _cross(omega, vel)
        else:
            acc = np.asarray(dynamics.acceleration(state), dtype=float)
        if moving:  # the intruder's estimate: its true position and velocity now
            here = np.asarray(s.obstacle.position(t), dtype=float)
            u = np.asarray(s.obstacle.velocity(t), dtype=float)
            region, omega, *more = step(t, pos, vel, here, acc, obstacle_velocity=u)
        else:
            region, omega, *more = step(t, pos, vel, center, acc)
        after, jump = more if more else (None, 0.0)
        omega = np.asarray(omega, dtype=float)
        ts.append(t)
        ps.append(pos)
        vs.append(vel)
        rs.append(int(region))
        ws.append(omega)
        resets.append(after is not None)
        jumps.append(float(jump))
        if after is not None:
            state = state.copy()
            state[3:6] = after
        if advance is None:
            state = np.concatenate(_arc(pos, state[3:6], omega, period))
        else:
            state = np.asarray(advance(x0=state, p=omega)["xf"]).ravel()
    return SampledFlight(
        t=np.array(ts),
        position=np.array(ps),
        velocity=np.array(vs),
        region=np.array(rs, dtype=int),
        turn_rate=np.array(ws),
        reset=np.array(resets, dtype=bool),
        jump=np.array(jumps),
    )


def _period(dynamics, period: float):
    """One guidance period of a vehicle model under a held turn-rate vector (CVODES)."""
    x = ca.SX.sym("x", dynamics.state_size)
    omega = ca.SX.sym("omega", 3)
    rhs = dynamics.rhs(x, turn_command.casadi(x[0:6], omega))
    options = {"abstol": 1e-12, "reltol": 1e-12}
    return ca.integrator(
        "period", "cvodes", {"x": x, "p": omega, "ode": rhs}, 0.0, period, options
    )
