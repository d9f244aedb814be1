"""Compiled C libraries of CasADi functions, built once per machine and kept in a user cache.

CasADi writes any of its functions as C source; compiled by the system C compiler into a shared
library, the function runs several times faster than CasADi's own virtual machine evaluates it.
This module keeps such libraries in one directory per user, so that a machine compiles each
once and every later process loads it in a millisecond:

* the directory is :func:`cache_dir` (the environment variable ``CCM_OPT_CACHE_DIR``, else
  ``$XDG_CACHE_HOME/ccm_opt``, else ``~/.cache/ccm_opt``), with one subdirectory per CasADi
  and ccm_opt version (:func:`library_dir`);
* a library is named by the caller and a hash of the text that determines it (the generated
  source, or a shorter text that fixes it) and of the compiler's flags;
* it is written atomically (compiled to a temporary name, then renamed), with the SHA-256 of
  its bytes beside it; a library whose bytes do not match, or that does not load, is never
  trusted: it is deleted, with a warning, and rebuilt when building is allowed;
* a library that does not hold the functions its caller loads from it (``symbols``) is
  treated as corrupt, so a wrong library falls back like a damaged one;
* a missing compiler, or one that fails, gives a warning and ``None``: the caller evaluates
  its functions uncompiled, never an error. A missing compiler is said once per process
  (and per ``CC`` and ``PATH``), not once per library:
  :func:`ccm_opt.optimize.radius.compile_radius_nlps` asks for some two hundred.

Compiling is only ever done when a caller asks for it (``build=True``); looking up a library
never compiles.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
import threading
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import casadi as ca

from ._version import __version__

__all__ = ["FLAGS", "CacheWarning", "cache_dir", "cached_library", "library_dir"]

FLAGS = ("-O2", "-ffp-contract=off", "-fPIC", "-shared")
"""The C compiler's flags. ``-ffp-contract=off`` keeps the compiler from fusing a multiply and
an add into one rounding (as it may on processors with FMA), so a compiled function rounds as
CasADi's virtual machine does."""

_COMPILE_TIMEOUT = 600.0  # seconds: a compiler that hangs is a compiler that fails
_UNFOUND: set[tuple[str, str]] = set()  # (CC, PATH) already warned to name no compiler
_UNFOUND_LOCK = threading.Lock()


class CacheWarning(RuntimeWarning):
    """A compiled library could not be built or was found corrupt: the uncompiled path is used."""


def cache_dir() -> Path:
    """The user's cache directory of ccm_opt.

    Returns
    -------
    pathlib.Path
        ``$CCM_OPT_CACHE_DIR`` when set (and not empty), else ``$XDG_CACHE_HOME/ccm_opt``,
        else ``~/.cache/ccm_opt``. It need not exist yet.

    Notes
    -----
    The XDG base directory convention, as pip and matplotlib follow it on Linux.

    Examples
    --------
    >>> import os
    >>> saved = os.environ.get("CCM_OPT_CACHE_DIR")
    >>> os.environ["CCM_OPT_CACHE_DIR"] = "/tmp/somewhere"
    >>> str(cache_dir())
    '/tmp/somewhere'
    >>> _ = os.environ.pop("CCM_OPT_CACHE_DIR") if saved is None else os.environ.update(
    ...     CCM_OPT_CACHE_DIR=saved)
    """
    override = os.environ.get("CCM_OPT_CACHE_DIR")
    if override:
        return Path(override).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "ccm_opt"


def library_dir() -> Path:
    """The subdirectory of :func:`cache_dir` for this CasADi and this ccm_opt.

    Returns
    -------
    pathlib.Path
        ``cache_dir() / "casadi-<version>_ccm_opt-<version>"``: a new version of either starts
        an empty directory, so no library built by another version is ever loaded. A caller
        may test whether it exists before generating any source to look up.

    Examples
    --------
    >>> library_dir().name.startswith("casadi-")
    True
    """
    return cache_dir() / f"casadi-{ca.__version__}_ccm_opt-{__version__}"


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _compiler() -> list[str] | None:
    """The C compiler's command: ``$CC`` when set, else the first of cc, gcc and clang on the
    path. ``$CC`` is a command line, as ``make`` reads it (``"gcc -m64"``, ``"ccache cc"``):
    its first word is the program, looked up on the path, the others its first arguments."""
    given = os.environ.get("CC", "").strip()
    if given:
        try:
            words = shlex.split(given)
        except ValueError:  # an unbalanced quote: no command
            return None
        found = shutil.which(words[0]) if words else None
        return [found, *words[1:]] if found else None
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return [found]
    return None


def _warn_no_compiler() -> None:
    """Say once per process, and per ``CC`` and ``PATH``, that no C compiler is found."""
    given = os.environ.get("CC", "")
    setting = (given, os.environ.get("PATH", ""))
    with _UNFOUND_LOCK:
        if setting in _UNFOUND:
            return
        _UNFOUND.add(setting)
    where = (
        f"CC={given!r} names no program on the path"
        if given.strip()
        else ("set CC, or install cc, gcc or clang")
    )
    warnings.warn(
        f"no C compiler found ({where}): the functions that would be compiled run "
        "uncompiled (said once per process)",
        CacheWarning,
        stacklevel=3,
    )


def _trusted(path: Path, sidecar: Path, symbols: Sequence[str] = ()) -> str | None:
    """None when the library at ``path`` matches its recorded digest, loads and holds every
    one of ``symbols``, else why not."""
    try:
        recorded = sidecar.read_text().strip()
        actual = _digest(path.read_bytes())
    except OSError as err:
        return f"it cannot be read ({err})"
    if recorded != actual:
        return "its bytes do not match the digest recorded when it was built"
    try:
        library = ctypes.CDLL(str(path))
    except OSError as err:
        return f"it does not load ({err})"
    missing = [symbol for symbol in symbols if not hasattr(library, symbol)]
    if missing:
        return f"it does not hold {', '.join(missing)}, which its caller loads"
    return None


def _discard(*paths: Path) -> str | None:
    """Delete ``paths`` (those that exist); None when done, else why one could not be."""
    why = None
    for p in paths:
        try:
            p.unlink()
        except FileNotFoundError:
            pass
        except OSError as err:
            why = why or f"{err.strerror} in {str(p.parent)!r}"
    return why


def cached_library(
    name: str,
    source: str | Callable[[], str],
    *,
    key: str | None = None,
    build: bool = True,
    symbols: Sequence[str] = (),
) -> Path | None:
    """The compiled library of a C source, from the cache, compiled there first if asked.

    Parameters
    ----------
    name : str
        The library's name (letters, digits, ``_`` and ``-``), e.g. the CasADi function's.
    source : str or callable
        The C source (CasADi's generated code), or a function returning it, called only when
        the library must be compiled (generating a large source can cost more than loading).
    key : str, optional
        The text that determines the source, hashed to name the library (default: the source
        itself). A caller whose source is slow to generate passes a short text that fixes it
        (the generated code of its parts and the recipe that assembles them).
    build : bool, default True
        Compile the library when it is not in the cache. With False, only look it up.
    symbols : sequence of str, optional
        The functions the caller loads from the library (``"map1024_r2"``, ``"nlp_f"``): a
        library without one of them is not used (as a corrupt one), however it came there.

    Returns
    -------
    pathlib.Path or None
        The library's path, or None when it is not cached and ``build`` is False, or when it
        could not be compiled (with a :class:`CacheWarning`; without a compiler, one such
        warning per process).

    Raises
    ------
    ValueError
        For a name with other characters (a programming error, not user input).

    Notes
    -----
    The file is ``library_dir() / f"{name}-{h}.so"`` with ``h`` the first 24 hex digits of the
    SHA-256 of ``key`` and :data:`FLAGS`; beside it ``.sha256`` holds the SHA-256 of the
    library's bytes. A cached library is used only if its bytes match that digest, it loads
    and it holds ``symbols``; else it is deleted with a warning and, with ``build``, compiled
    again (in a cache that cannot be written it stays, unused, and the warning says so). A
    missing compiler is found before any source is generated. A new library is
    compiled to a temporary file in the same directory and renamed into place, so a reader in
    another process sees either no library or a whole one.

    Examples
    --------
    >>> import os, tempfile, casadi as ca
    >>> saved = os.environ.get("CCM_OPT_CACHE_DIR")
    >>> os.environ["CCM_OPT_CACHE_DIR"] = tempfile.mkdtemp()
    >>> x = ca.SX.sym("x")
    >>> gen = ca.CodeGenerator("twice", {"with_header": False})
    >>> gen.add(ca.Function("twice", [x], [2 * x]))
    >>> src = gen.dump()
    >>> cached_library("twice", src, build=False) is None  # not compiled yet
    True
    >>> path = cached_library("twice", src)  # compiled once per machine
    >>> path is None or float(ca.external("twice", str(path))(21.0)) == 42.0
    True
    >>> _ = os.environ.pop("CCM_OPT_CACHE_DIR") if saved is None else os.environ.update(
    ...     CCM_OPT_CACHE_DIR=saved)
    """
    if not name or not all(ch.isalnum() or ch in "_-" for ch in name):
        raise ValueError(f"library name {name!r}: letters, digits, '_' and '-' only")
    text = source if key is None else key
    if key is None and not isinstance(source, str):
        text = source()
    h = _digest("\0".join([text, *FLAGS]).encode())[:24]
    folder = library_dir()
    path = folder / f"{name}-{h}.so"
    sidecar = folder / f"{name}-{h}.sha256"
    if path.exists() or sidecar.exists():
        why = _trusted(path, sidecar, symbols)
        if why is None:
            return path
        kept = _discard(path, sidecar)  # said as it is: a read-only cache keeps the file
        if kept is not None:
            fate = f"it cannot be deleted ({kept}): it stays, unused, and the functions run "
            fate += "uncompiled"
        elif build:
            fate = "it is deleted and rebuilt"
        else:
            fate = "it is deleted, and the functions run uncompiled"
        warnings.warn(
            f"the cached library {path} is not used: {why}; {fate}", CacheWarning, stacklevel=2
        )
        if kept is not None:
            return None
    if not build:
        return None
    cc = _compiler()
    if cc is None:  # before the source is generated: that can cost more than the compile
        _warn_no_compiler()
        return None
    text = source if isinstance(source, str) else source()
    return _build(name, text, path, sidecar, cc, symbols)


def _build(
    name: str, source: str, path: Path, sidecar: Path, cc: list[str], symbols: Sequence[str]
) -> Path | None:
    """Compile ``source`` with the command ``cc`` to ``path`` atomically, with its digest;
    None (warned) on failure."""
    shown = shlex.join(cc)
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as tmp:
            src = Path(tmp) / f"{name}.c"
            src.write_text(source)
            out = Path(tmp) / f"{name}.so"
            done = subprocess.run(
                [*cc, *FLAGS, str(src), "-o", str(out), "-lm"],
                capture_output=True,
                text=True,
                timeout=_COMPILE_TIMEOUT,
                check=False,
            )
            if done.returncode != 0 or not out.exists():
                tail = " ".join((done.stderr or done.stdout).strip().splitlines()[-3:])
                warnings.warn(
                    f"compiling {name} failed ({shown} exited {done.returncode}: {tail[:300]}): "
                    "it runs uncompiled",
                    CacheWarning,
                    stacklevel=3,
                )
                return None
            data = out.read_bytes()
            digest = Path(tmp) / "digest"
            digest.write_text(_digest(data) + "\n")
            os.replace(out, path)
            os.replace(digest, sidecar)
    except (OSError, subprocess.SubprocessError) as err:
        warnings.warn(
            f"compiling {name} failed ({err}): it runs uncompiled", CacheWarning, stacklevel=3
        )
        return None
    why = _trusted(path, sidecar, symbols)
    if why is not None:
        warnings.warn(
            f"the library built for {name} is not used: {why}", CacheWarning, stacklevel=3
        )
        _discard(path, sidecar)
        return None
    return path
