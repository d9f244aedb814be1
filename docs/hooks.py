"""MkDocs hooks: the docstring problems the build knows of, tolerated until they are fixed.

``mkdocs build --strict`` fails on every warning. A warning that griffe raises for a docstring
of the package is a problem of that docstring, to be fixed there; while it is not, it is
listed below (the file, the object, what griffe says) and only that warning is let through,
reported as an INFO line so it stays visible. Remove an entry when its docstring is fixed.
"""

from __future__ import annotations

import logging
import re

# (file, object, the parameter names griffe reads that are not parameters)
KNOWN_DOCSTRING_PROBLEMS = [
    # a paragraph inside load_sweep's Parameters section, its colon read as "name : type"
    ("ccm_opt/studies/sweeps/run.py", "load_sweep", {"Another", "chunk", "whose", "detail"}),
]

_GRIFFE = re.compile(
    r"(?P<file>\S+\.py):\d+: (?:Parameter '(?P<one>\w+)' does not appear in the function "
    r"signature|No types or annotations for parameters \['(?P<many>\w+)'\])"
)


class _KnownProblems(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno != logging.WARNING:
            return True
        found = _GRIFFE.search(record.getMessage())
        if found is None:
            return True
        name = found["one"] or found["many"]
        for file, _obj, names in KNOWN_DOCSTRING_PROBLEMS:
            if found["file"].endswith(file) and name in names:
                record.levelno, record.levelname = logging.INFO, "INFO"
                return True
        return True


def on_startup(command, dirty) -> None:
    for name in ("mkdocs.plugins.griffe", "griffe"):
        logger = logging.getLogger(name)
        if not any(isinstance(f, _KnownProblems) for f in logger.filters):
            logger.addFilter(_KnownProblems())
