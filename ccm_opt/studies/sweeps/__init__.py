"""Sweeps: a grid of cases solved (KKT) or flown (direct experimentation), at scale.

- :mod:`~ccm_opt.studies.sweeps.run`: :func:`sweep`, :func:`load_sweep` and
  :class:`SweepResult`.
- :mod:`~ccm_opt.studies.sweeps.chunks`: the spec of a sweep (:class:`SweepSpec`, over
  :data:`AXES`) and the computation of one of its chunks.
- :mod:`~ccm_opt.studies.sweeps.store`: the checkpoint store, a manifest and one Parquet
  file per finished chunk.
- :mod:`~ccm_opt.studies.sweeps.executors`: the executors (serial, local processes, Dask).
"""

from ...errors import SweepIncompleteError
from .chunks import AXES
from .run import MODES, SweepResult, load_sweep, sweep

__all__ = ["AXES", "MODES", "SweepIncompleteError", "SweepResult", "load_sweep", "sweep"]
