"""A one-line progress bar with rate (tasks/s) and ETA, drawn on a terminal only."""

import sys
import time
from typing import Optional, TextIO


class Progress:
    """``update(n)`` after n more tasks finished; ``close()`` ends the line. Silent unless
    ``enabled`` (default: the stream is a terminal)."""

    def __init__(
        self,
        total: int,
        done: int = 0,
        stream: Optional[TextIO] = None,
        enabled: Optional[bool] = None,
        width: int = 30,
    ) -> None:
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.total, self.done, self.start_done = total, done, done
        self.t0 = time.monotonic()
        self.width = width
        self._last = 0.0

    @property
    def rate(self) -> float:
        """Tasks per second solved in this run (not counting resumed ones)."""
        dt = time.monotonic() - self.t0
        return (self.done - self.start_done) / dt if dt > 0 else 0.0

    def line(self) -> str:
        frac = self.done / self.total if self.total else 1.0
        fill = int(round(frac * self.width))
        rate = self.rate
        left = (self.total - self.done) / rate if rate > 0 else float("inf")
        eta = "--:--" if left == float("inf") else f"{int(left // 60):02d}:{int(left % 60):02d}"
        return (
            f"[{'#' * fill}{'.' * (self.width - fill)}] {self.done}/{self.total} "
            f"{100 * frac:5.1f}%  {rate:6.1f} tasks/s  ETA {eta}"
        )

    def update(self, n: int) -> None:
        self.done += n
        now = time.monotonic()
        if self.enabled and (now - self._last > 0.2 or self.done >= self.total):
            self._last = now
            self.stream.write("\r" + self.line())
            self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\r" + self.line() + "\n")
            self.stream.flush()
