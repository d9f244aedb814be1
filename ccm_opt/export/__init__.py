"""From study to flight: the guidance law and the radius sizing as dependency-free C.

- :mod:`~ccm_opt.export.c_library`: :func:`export_c` writes the C99 library (a header, the
  CasADi-generated formulas, the hand-written step and sizing, a Makefile and a
  CMakeLists.txt).
- :mod:`~ccm_opt.export.loop`: the software-in-the-loop check: :func:`build_library`
  compiles an exported folder with the system C compiler, :class:`ExportedLibrary` calls it
  through ctypes (the planar law as :class:`ExportedLaw`, the geometric 3D law, which
  chooses its plane in flight, as :class:`ExportedLaw3d`, the intruder law as
  :class:`ExportedIntruderLaw`), and :func:`fly_sampled` flies a
  law at a guidance rate (the exported one or ccm_opt's own, :func:`python_law`, stepped
  alike) so that the two can be compared step by step.
"""

from .c_library import (
    GENERATED,
    LAWS,
    ExportedFiles,
    export_c,
    generated_source,
    planar_signal_rates,
)
from .loop import (
    AVOIDANCE_CODES,
    MANEUVER_CODES,
    OBJECTIVE_CODES,
    STATUS_CODES,
    STRICT_FLAGS,
    TRANSITION_CODES,
    ExportedIntruderLaw,
    ExportedLaw,
    ExportedLaw3d,
    ExportedLibrary,
    SampledFlight,
    SizingAnswer,
    build_library,
    c_compiler,
    fly_sampled,
    intruder_law_parameters,
    law3d_parameters,
    law_parameters,
    python_intruder_law,
    python_law,
)

__all__ = [
    "AVOIDANCE_CODES",
    "GENERATED",
    "LAWS",
    "MANEUVER_CODES",
    "OBJECTIVE_CODES",
    "STATUS_CODES",
    "STRICT_FLAGS",
    "TRANSITION_CODES",
    "ExportedFiles",
    "ExportedIntruderLaw",
    "ExportedLaw",
    "ExportedLaw3d",
    "ExportedLibrary",
    "SampledFlight",
    "SizingAnswer",
    "build_library",
    "c_compiler",
    "export_c",
    "fly_sampled",
    "generated_source",
    "intruder_law_parameters",
    "law3d_parameters",
    "law_parameters",
    "planar_signal_rates",
    "python_intruder_law",
    "python_law",
]
