"""The sweep's progress on stderr: runs done, runs under way, runs per second, time left.

On a terminal one line redrawn in place; otherwise (a log file, a CI job) a plain line
each time another tenth of the runs is done. :func:`render` is pure.
"""

from __future__ import annotations

import math
import sys
import threading
import time

BAR_WIDTH = 30
MIN_INTERVAL_S = 0.2


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def render(done: int, total: int, elapsed: float, skipped: int = 0, running: float = 0.0) -> str:
    """``[#########     ] 3,000/10,000 runs (+412 under way)  512 runs/s  0:14 left``.

    ``running``: the runs of the chunks under way, counted by the part of each chunk done
    (its slowest run's time over the end time); they move the bar, the rate and the time
    left, not the count of runs done. The rate counts only runs made in this session
    (``done - skipped``: a resumed sweep's runs already on disk took no time now).
    """
    total = max(int(total), 1)
    reached = done + running
    fraction = min(max(reached / total, 0.0), 1.0)
    filled = int(round(fraction * BAR_WIDTH))
    made = reached - skipped
    rate = made / elapsed if elapsed > 0 and made > 0 else math.nan
    left = (total - reached) / rate if rate > 0 else math.nan
    rate_text = "-" if not math.isfinite(rate) else f"{rate:,.0f}" if rate >= 10 else f"{rate:.2g}"
    under_way = f" (+{running:,.0f} under way)" if running >= 0.5 and done < total else ""
    return (f"[{'#' * filled}{' ' * (BAR_WIDTH - filled)}] {done:,}/{total:,} runs{under_way}  "
            f"{rate_text} runs/s  {_duration(left) if done < total else _duration(elapsed)} "
            f"{'left' if done < total else 'taken'}")


class SweepProgress:
    """``update(done, running)`` as chunks finish and report; ``close()`` at the end. Silent
    when not ``enabled``. Safe to call from the Dask client's event thread."""

    def __init__(self, total: int, skipped: int = 0, enabled: bool = True, stream=None, clock=time.monotonic):
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.clock = clock
        self.began = clock()
        self._last_draw = -math.inf
        self._last_tenth = -1
        self._drawn = False
        self._lock = threading.Lock()

    def update(self, done: int, running: float = 0.0) -> None:
        if not self.enabled:
            return
        with self._lock:
            self._update(done, running)

    def _update(self, done: int, running: float) -> None:
        now = self.clock()
        finished = done >= self.total
        text = render(done, self.total, now - self.began, self.skipped, running)
        if self.tty:
            if now - self._last_draw < MIN_INTERVAL_S and not finished:
                return
            self.stream.write("\r" + text)
            self._drawn = True
        else:
            tenth = int(10 * (done + running) / max(self.total, 1))
            if tenth == self._last_tenth:
                return
            self._last_tenth = tenth
            self.stream.write(text + "\n")
        self._last_draw = now
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
