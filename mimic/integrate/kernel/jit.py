"""How the engine's kernel is compiled: numba ``nopython``, cached on disk per mimic version.

Every function of :mod:`mimic.integrate.kernel` is decorated with :data:`kernel`
(``numba.njit`` with ``cache=True``, ``nogil=True`` and IEEE float semantics:
``x/0.0`` is inf, never an exception). The compiled code is cached in
:func:`cache_dir` (``$MIMIC_CACHE_DIR``, else the user's cache directory,
``~/.cache/mimic``), in a folder named by :func:`engine_version`: mimic's version and a
hash of the kernel's own source files, so that a changed kernel (or a new numba) never
loads stale machine code, which numba's own cache can do when only a callee in another
file changed. A deck's generated functions are cached in the same folder, keyed by the
hash of their source (:mod:`mimic.compile.kernelgen`).

``NUMBA_DISABLE_JIT=1`` runs the same source as plain Python (for debugging and
teaching): nothing else changes.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from pathlib import Path

import numba
import numpy as np
from numba.core import caching, config, types
from numba.core.errors import NumbaExperimentalFeatureWarning

# The deck's functions reach the kernel as first-class functions (numba's FunctionType):
# the kernel is compiled once for their signature, not once per deck.
warnings.filterwarnings("ignore", category=NumbaExperimentalFeatureWarning)

KERNEL_DIR = Path(__file__).resolve().parent
PACKAGE_DIR = KERNEL_DIR.parents[1]
#: Besides the kernel, the sources its compiled code depends on (inlined into it): the
#: event rules (mimic/integrate/rules.py), which the kernel compiles as they are, and the
#: tableaux (mimic/integrate/tableau.py), whose arrays it holds as constants.
_SOURCES = sorted(KERNEL_DIR.glob("*.py")) + [PACKAGE_DIR / "integrate" / n for n in ("rules.py", "tableau.py")]

DISABLED = bool(config.DISABLE_JIT)


def engine_version() -> str:
    """mimic's version, numba's, and a hash of the kernel's sources (16 hex digits)."""
    global _VERSION
    if _VERSION is None:
        from mimic import __version__

        digest = hashlib.sha256(f"{__version__}|{numba.__version__}".encode())
        for path in _SOURCES:
            digest.update(path.name.encode())
            digest.update(path.read_bytes())
        _VERSION = f"{__version__}-{digest.hexdigest()[:16]}"
    return _VERSION


_VERSION: str | None = None


def cache_dir() -> Path:
    """The folder of this mimic version's compiled code (created on first use)."""
    root = os.environ.get("MIMIC_CACHE_DIR")
    if _CACHE_DIR and _CACHE_DIR[0] == root:
        return _CACHE_DIR[1]
    if root:
        base = Path(root)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "mimic"
    path = base / engine_version()
    path.mkdir(parents=True, exist_ok=True)
    _CACHE_DIR[:] = [root, path]
    return path


_CACHE_DIR: list = []


class _KernelLocator(caching.UserProvidedCacheLocator):
    """numba's cache locator for mimic's own sources: the versioned :func:`cache_dir`,
    with the engine version as the source stamp (any change of a kernel file, or of
    mimic's version, makes every entry stale)."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_dir() / "kernel" / Path(py_file).stem)

    def get_source_stamp(self):
        return engine_version()

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            inside = Path(py_file).resolve().is_relative_to(PACKAGE_DIR)
        except (OSError, ValueError):
            return None
        if not inside:
            return None
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:  # a read-only home: numba's other locators (or no cache)
            return None
        return self


if _KernelLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, _KernelLocator)

_OPTIONS = dict(cache=True, nogil=True, error_model="numpy")


def compiled_before() -> bool:
    """Has this mimic version's kernel been compiled (and cached) on this machine?"""
    if not _COMPILED:
        _COMPILED.append(True) if (cache_dir() / "kernel.ok").exists() else None
    return bool(_COMPILED)


_COMPILED: list = []


def mark_compiled(seconds: float) -> None:
    (cache_dir() / "kernel.ok").write_text(f"{seconds:.1f}\n")
    _COMPILED[:] = [True]


def kernel(fn):
    """A function of the engine's kernel: compiled by numba in nopython mode, cached.

    Called from compiled code with a constant integer (an index, a code), numba would
    compile one specialisation per value (``Literal[int]`` types): dozens of copies of a
    small accessor, each linked and compiled again. Its argument types are taken without
    their literal values instead, so each function compiles once per real signature."""
    dispatcher = numba.njit(**_OPTIONS)(fn)
    if DISABLED:
        return dispatcher
    resolve = dispatcher.get_call_template

    def get_call_template(args, kws):
        return resolve(tuple(types.unliteral(a) for a in args), {k: types.unliteral(v) for k, v in kws.items()})

    dispatcher.get_call_template = get_call_template
    return dispatcher


def kernel_inline(fn):
    """A part of one function of the kernel, compiled into it (numba ``inline="always"``):
    the loop's iteration, which would otherwise be compiled with all it calls once more."""
    if DISABLED:
        return numba.njit(fn)
    return numba.njit(inline="always", nogil=True, error_model="numpy")(fn)


def entry(dispatcher, args):
    """The compiled function itself (numba's entry point for ``args``' types), past the
    dispatcher's typing of the arguments on every call; the dispatcher under
    NUMBA_DISABLE_JIT. Compiled (or loaded from the cache) once a process for each kind of
    arguments (arrays by dtype, dimensions and layout)."""
    if DISABLED:
        return dispatcher
    key = (id(dispatcher),) + tuple(_kind(a) for a in args)
    found = _ENTRIES.get(key)
    if found is None:
        found = _ENTRIES[key] = dispatcher.compile(tuple(dispatcher.typeof_pyval(a) for a in args))
    return found


def _kind(a):
    """What the entry's types depend on; a tuple's arrays (a batch's, made C-contiguous by
    the driver) by dtype and dimensions only."""
    if isinstance(a, np.ndarray):
        return a.dtype.num, a.ndim, a.flags.c_contiguous
    if isinstance(a, tuple):
        return tuple((v.dtype.num, v.ndim) if isinstance(v, np.ndarray) else type(v) for v in a)
    return type(a)


_ENTRIES: dict = {}
