"""A one-line progress bar on stderr: simulated time, steps per second, ETA.

Drawn only when stderr is a terminal and not silenced; otherwise nothing.
"""
from __future__ import annotations

import sys
import time
from typing import TextIO

WIDTH = 28
MIN_REDRAW_S = 0.1  # redraw at most ten times a second


class Progress:
    """Call :meth:`update` with the simulated time and step; :meth:`close` at the end."""

    def __init__(self, label: str, t_end: float, enabled: bool = True,
                 stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stderr
        self.enabled = enabled and self.stream.isatty()
        self.label, self.t_end = label, t_end
        self._start = time.perf_counter()
        self._first_step: int | None = None
        self._last_draw = 0.0

    def update(self, t: float, step: int) -> None:
        """Redraw for simulated time ``t`` (s) at ``step``."""
        if not self.enabled:
            return
        now = time.perf_counter()
        if self._first_step is None:
            self._first_step, self._start = step, now
            return
        if now - self._last_draw < MIN_REDRAW_S and t < self.t_end:
            return
        self._last_draw = now
        elapsed = max(now - self._start, 1e-9)
        rate = (step - self._first_step) / elapsed
        frac = min(max(t / self.t_end, 0.0), 1.0)
        eta = elapsed * (1 - frac) / max(frac, 1e-9)
        bar = "#" * int(WIDTH * frac) + "-" * (WIDTH - int(WIDTH * frac))
        self.stream.write(f"\r{self.label} [{bar}] t = {t:.3f}/{self.t_end:g} s  "
                          f"{rate:,.0f} steps/s  ETA {eta:.1f} s ")
        self.stream.flush()

    def close(self) -> None:
        """End the line."""
        if self.enabled and self._first_step is not None:
            self.stream.write("\n")
            self.stream.flush()
