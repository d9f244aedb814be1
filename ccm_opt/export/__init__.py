"""From study to flight: the guidance law and the radius sizing as dependency-free C.

- :mod:`~ccm_opt.export.c_library`: :func:`export_c` writes the C99 library (a header, the
  CasADi-generated formulas, the hand-written step and sizing, a Makefile and a
  CMakeLists.txt).
- :mod:`~ccm_opt.export.loop`: the software-in-the-loop check: :func:`build_library`
  compiles an exported folder with the system C compiler, :class:`ExportedLibrary` calls it
  through ctypes, and :func:`fly_sampled` flies a law at a guidance rate (the exported one or
  ccm_opt's own, :func:`python_law`, stepped alike) so that the two can be compared step by
  step.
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
    MANEUVER_CODES,
    OBJECTIVE_CODES,
    STATUS_CODES,
    STRICT_FLAGS,
    TRANSITION_CODES,
    ExportedLaw,
    ExportedLibrary,
    SampledFlight,
    SizingAnswer,
    build_library,
    c_compiler,
    fly_sampled,
    law_parameters,
    python_law,
)

__all__ = [
    "GENERATED",
    "LAWS",
    "MANEUVER_CODES",
    "OBJECTIVE_CODES",
    "STATUS_CODES",
    "STRICT_FLAGS",
    "TRANSITION_CODES",
    "ExportedFiles",
    "ExportedLaw",
    "ExportedLibrary",
    "SampledFlight",
    "SizingAnswer",
    "build_library",
    "c_compiler",
    "export_c",
    "fly_sampled",
    "generated_source",
    "law_parameters",
    "planar_signal_rates",
    "python_law",
]
