"""Suite-wide set-up."""

import compileall
import subprocess
import sys
from pathlib import Path

import mimic

def pytest_configure(config):
    """Byte-compile the package once. The CLI tests start some hundreds of ``python -m mimic``
    subprocesses; where ``PYTHONDONTWRITEBYTECODE`` is set (CI machines often set it) each of
    them would compile mimic's sources again, 0.3 s a process. compileall writes the caches
    whatever that variable says, and skips those already up to date.

    Then, in the controller of an xdist run that finds this mimic version's compiled engine
    not yet cached (a clean machine: about two minutes of CPU), one process of its own
    compiles it (:func:`mimic.integrate.engine.compile_engine`), holding the compile lock:
    the workers start at once, run the tests that do not need it, and a run that needs it
    waits for that one compile and loads its cache (never one compile per worker)."""
    compileall.compile_dir(str(Path(mimic.__file__).parent), quiet=2)
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return  # an xdist worker (the controller does it), or one process (compiles on first use)
    from mimic.integrate.kernel import jit

    if jit.DISABLED or jit.compiled_before():
        return
    code = ("from mimic.integrate import engine\n"
            "s = engine.compile_engine(on_lock=lambda: print('locked', flush=True))\n"
            "print(f'compiled {s:.1f}', flush=True)\n")
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    line = process.stdout.readline()  # "locked" (or "compiled": another process had done it)
    config._mimic_compiler = (process, line.strip())


def pytest_unconfigure(config):
    compiler = getattr(config, "_mimic_compiler", None)
    if compiler is not None and compiler[0].poll() is None:
        compiler[0].terminate()  # no test needed it: the next run compiles it


def pytest_terminal_summary(terminalreporter, config):
    compiler = getattr(config, "_mimic_compiler", None)
    if compiler is not None and compiler[0].poll() is not None:
        said = compiler[0].stdout.read().strip()
        if said.startswith("compiled"):
            terminalreporter.write_line(f"mimic: the engine was {said} s (cold cache, one process, beside the tests)")


def pytest_report_header(config):
    compiler = getattr(config, "_mimic_compiler", None)
    if compiler is not None:
        return "mimic: compiling the engine (once, cached) in a process of its own while the tests start"
    return None
