"""Suite-wide set-up."""

import compileall
import time
from pathlib import Path

import mimic


def pytest_configure(config):
    """Byte-compile the package once. The CLI tests start some hundreds of ``python -m mimic``
    subprocesses; where ``PYTHONDONTWRITEBYTECODE`` is set (CI machines often set it) each of
    them would compile mimic's sources again, 0.3 s a process. compileall writes the caches
    whatever that variable says, and skips those already up to date.

    Then, once per suite (in the controller, before any xdist worker starts), the compiled
    engine: the first run of a machine compiles and caches it (about a minute), and every
    worker and subprocess after loads it from the cache instead of compiling it again."""
    compileall.compile_dir(str(Path(mimic.__file__).parent), quiet=2)
    if hasattr(config, "workerinput"):  # an xdist worker: the controller has done it
        return
    from mimic.integrate.kernel import jit

    if jit.compiled_before():
        return
    began = time.perf_counter()
    mimic.loads("X = INT(-X, 1.0)\nFIN(T, 1.0)\nOUT(X)\nEND\n").simulate()
    config._mimic_engine_compile_s = time.perf_counter() - began


def pytest_report_header(config):
    seconds = getattr(config, "_mimic_engine_compile_s", None)
    if seconds is not None:
        return f"mimic: compiled the engine (once, cached) in {seconds:.0f} s"
    return None
