"""Sweeps: a grid of cases solved (KKT) or flown (direct experimentation), at scale.

- :mod:`~ccm_opt.studies.sweeps.run`: :func:`sweep`, :func:`load_sweep` and
  :class:`SweepResult`.
- :mod:`~ccm_opt.studies.sweeps.engine`: the chunks, the checkpointed Parquet store and the
  executors (serial, local processes, Dask).
"""

from ...errors import SweepIncompleteError
from .engine import AXES
from .run import MODES, SweepResult, load_sweep, sweep

__all__ = ["AXES", "MODES", "SweepIncompleteError", "SweepResult", "load_sweep", "sweep"]
