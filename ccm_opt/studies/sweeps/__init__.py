"""Sweeps: a grid of cases solved (KKT) or flown (direct experimentation), at scale.

- :mod:`~ccm_opt.studies.sweeps.run`: :func:`sweep`, :func:`sweep_fields` (random obstacle
  fields, a seed per case), :func:`load_sweep` and :class:`SweepResult`.
- :mod:`~ccm_opt.studies.sweeps.chunks`: the spec of a sweep (:class:`SweepSpec`, over
  :data:`AXES`) and the computation of one of its chunks.
- :mod:`~ccm_opt.studies.sweeps.store`: the checkpoint store, a manifest and one Parquet
  file per finished chunk.
- :mod:`~ccm_opt.studies.sweeps.executors`: the executors (serial, local processes, Dask).
"""

from ...errors import StoreLockedError, SweepIncompleteError
from .chunks import AXES, FIELD_AXES
from .run import MAX_CASES, MODES, SweepResult, check_grid_size, load_sweep, sweep, sweep_fields

__all__ = [
    "AXES",
    "FIELD_AXES",
    "MAX_CASES",
    "MODES",
    "StoreLockedError",
    "SweepIncompleteError",
    "SweepResult",
    "check_grid_size",
    "load_sweep",
    "sweep",
    "sweep_fields",
]
