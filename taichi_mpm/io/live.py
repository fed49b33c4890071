"""A live view of a run in a Taichi window (``--gui``), where a display exists.

Points are drawn as discs coloured by the chosen stress field with the same colour
maps as the PNG frames; the colour range grows with the largest magnitude seen so
far. Headless runs never import this module.
"""
from __future__ import annotations

import os
import sys

import numpy as np

from ..verify.diagnostics import stress_field
from ..engine.state import Snapshot

WINDOW_PIXELS = 960  # width


def display_available() -> bool:
    """True when a window can be opened (an X11/Wayland display on Linux; assumed elsewhere)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def pack_colours(values: np.ndarray, lo: float, hi: float, cmap_name: str) -> np.ndarray:
    """0xRRGGBB integers of ``values`` mapped through a matplotlib colour map on [lo, hi]."""
    from matplotlib import colormaps

    span = hi - lo if hi > lo else 1.0
    rgb = colormaps[cmap_name](np.clip((values - lo) / span, 0.0, 1.0))[:, :3]
    rgb8 = np.round(rgb * 255).astype(np.uint32)
    return (rgb8[:, 0] << 16) | (rgb8[:, 1] << 8) | rgb8[:, 2]


class LiveView:
    """A Taichi GUI window showing ``field`` over the box [xmin, xmax] x [ymin, ymax] (m)."""

    def __init__(self, title: str, field: str, box: tuple[float, float, float, float],
                 spacing: float) -> None:
        import taichi as ti

        from .render import DIVERGING, SEQUENTIAL

        self.field = field
        self.cmap = SEQUENTIAL if field == "mises" else DIVERGING
        self.box = box
        width = box[1] - box[0]
        height = box[3] - box[2]
        self.res = (WINDOW_PIXELS, max(120, int(WINDOW_PIXELS * height / width)))
        self.radius = max(1.0, 0.5 * spacing / width * WINDOW_PIXELS)
        self.gui = ti.GUI(title, res=self.res, background_color=0xFFFFFF)
        self.top = 0.0
        self.open = True

    def update(self, snap: Snapshot) -> None:
        """Draw ``snap``; a closed window stays closed and later updates do nothing."""
        if not self.open or not self.gui.running:
            self.open = False
            return
        values = stress_field(snap, self.field)
        self.top = max(self.top, float(np.abs(values).max()) or 1.0)
        lo, hi = (0.0, self.top) if self.field == "mises" else (-self.top, self.top)
        xmin, xmax, ymin, ymax = self.box
        pos = np.stack([(snap.x[:, 0] - xmin) / (xmax - xmin), (snap.x[:, 1] - ymin) / (ymax - ymin)], 1)
        self.gui.circles(pos, radius=self.radius, color=pack_colours(values, lo, hi, self.cmap))
        self.gui.text(f"{self.field}  t = {snap.t:.3f} s  range [{lo:.4g}, {hi:.4g}] Pa",
                      pos=(0.01, 0.98), color=0x000000, font_size=18)
        self.gui.show()

    def close(self) -> None:
        """Close the window."""
        if self.open:
            self.gui.close()
        self.open = False
