"""Suite-wide set-up."""

import compileall
from pathlib import Path

import mimic


def pytest_configure(config):
    """Byte-compile the package once. The CLI tests start some hundreds of ``python -m mimic``
    subprocesses; where ``PYTHONDONTWRITEBYTECODE`` is set (CI machines often set it) each of
    them would compile mimic's sources again, 0.3 s a process. compileall writes the caches
    whatever that variable says, and skips those already up to date."""
    compileall.compile_dir(str(Path(mimic.__file__).parent), quiet=2)
