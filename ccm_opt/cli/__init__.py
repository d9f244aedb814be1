"""``ccm-opt``, the command line: one module per sub-command, a thin layer over the API.

``optimize`` (:mod:`~ccm_opt.cli.optimize`), ``reproduce``, ``simulate``, ``sweep``,
``compare``, ``figures``, ``export`` and ``assess``; :func:`main` is the entry point.
"""

from .command import main

__all__ = ["main"]
