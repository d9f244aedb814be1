"""A griffe extension for the API reference: a symbolic function's signature is its inputs.

``@symbolic(["heading"], ...)`` turns an SX builder ``def rotation_heading(chi)`` into a
``SymbolicFunction`` called by the names it declares (``rotation_heading(heading=...)``), and
its docstring documents those names. Read statically, the builder's own arguments would be
shown instead and every documented input reported as unknown. This extension asks the
imported object for its declared inputs and defaults and gives the function those.
"""

from __future__ import annotations

import ast
import importlib

import griffe

from ccm_opt import SymbolicFunction


class SymbolicSignatures(griffe.Extension):
    """Parameters of the package's symbolic functions from their declared inputs."""

    def on_function_instance(self, *, node, func, agent, **kwargs) -> None:
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) or not node.decorator_list:
            return
        try:
            live = getattr(importlib.import_module(func.module.path), func.name, None)
        except ImportError:
            return
        if not isinstance(live, SymbolicFunction):
            return
        func.parameters = griffe.Parameters(
            *(
                griffe.Parameter(
                    name,
                    kind=griffe.ParameterKind.positional_or_keyword,
                    default=repr(live.defaults[name]) if name in live.defaults else None,
                )
                for name in live.input_names
            )
        )
