"""Study ``grid-crossing``: stress noise of points crossing cells, against an exact solution (a
free-free axial mode carried across the grid)."""
from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence

import numpy as np

from ..measures.diagnostics import within_cell_scatter
from ..method import AXES
from ..method import Method, parse_method
from ..parallel import map_cases
from ..problems.registry import build_solver
from ..problems.registry import get_scenario
from .study import Study, rows_table

log = logging.getLogger(__name__)


# grid crossing: an axially vibrating free-free bar (nu = 0) carried across the grid
CROSSING_CELL_SIZE = 0.125  # m: 16 x 8 cells, 2048 points
CROSSING_SPEEDS = (0.0, 25.0)  # m/s of rigid translation: 0 and 10 cells in 0.05 s
CROSSING_END = 0.05  # s: 12.5 periods of the first axial mode
CROSSING_AMPLITUDE = 0.1  # m/s, V0 of the mode: strain amplitude V0 / c = 1e-4 (small strain)
CROSSING_OUTPUTS = 50


def crossing_methods() -> tuple[Method, ...]:
    """Every basis under every update order (FLIP, standard integration), the linear basis
    with selective-consistent and B-bar integration and with PIC and the FLIP/PIC blend, and
    the B-splines with APIC."""
    out = [Method(basis=b, update=u) for b in AXES["basis"] for u in AXES["update"]]
    out += [parse_method(m) for m in ("selective-consistent", "bbar", "bspline2+bbar", "pic",
                                      "blend", "bspline2+apic", "bspline3+apic")]
    return tuple(out)


def grid_crossing(methods: Sequence[Method] | None = None,
                  cell_sizes: Sequence[float] = (CROSSING_CELL_SIZE,),
                  speeds: Sequence[float] = CROSSING_SPEEDS, t_end: float = CROSSING_END,
                  workers: int | None = 1, scheduler=None) -> dict:
    """Stress noise of points crossing cells, against an exact solution.

    The free 2 m x 1 m block (nu = 0, no load) starts with v = (U + V0 cos(pi X / L), 0): a rigid
    translation U carrying the first free-free axial mode. Exactly, sigma_xx(X, t) =
    -rho c V0 sin(pi X / L) sin(omega t) with omega = pi c / L in the material coordinate X,
    whatever U, and sigma_yy = sigma_xy = 0. With U = 25 m/s the points cross ten cells, which
    is where the linear basis's gradient jumps; U = 0 is the same problem without crossings.
    Measures over all points and outputs, relative to the amplitude rho c V0:
    ``sxx_error`` (RMS of sigma_xx minus exact), ``sxx_noise`` (RMS of what is left after the
    best fit a(t) sin(pi X / L) at each output: the non-smooth part, the crossing noise),
    ``shear_noise`` and ``syy_noise`` (RMS of the stresses that should vanish), and
    ``amplitude_error`` (RMS of a(t) against the exact amplitude: dispersion and damping).
    """
    methods = tuple(methods or crossing_methods())
    rows = map_cases(_crossing_case, [(m.label, h, U, t_end) for h in cell_sizes for m in methods
                                      for U in speeds],
                     workers=workers, scheduler=scheduler, desc="study grid-crossing")
    return {"study": "grid-crossing", "scenario": "free-block, translating axial mode",
            "t_end": t_end, "amplitude_Pa": None, "rows": rows,
            "criterion": "RMS over all points and outputs, relative to rho c V0; exact: "
                         "sigma_xx = -rho c V0 sin(pi X/L) sin(pi c t/L), sigma_yy = sigma_xy = 0"}


def _crossing_case(case: tuple[str, float, float, float]) -> dict:
    """One row of :func:`grid_crossing`: method ``label``, cell size ``h``, speed ``U``."""
    label, h, U, t_end = case
    method = parse_method(label)
    base = get_scenario("free-block").config.replace(
        cell_size=h, t_end=t_end, initial_velocity_x=0.0, initial_velocity_y=0.0,
        output_interval=t_end / CROSSING_OUTPUTS, frame_interval=t_end / CROSSING_OUTPUTS)
    c = base.wave_speed
    omega = math.pi * c / base.length
    amp = base.density * c * CROSSING_AMPLITUDE
    solver = build_solver(base, method)
    solver.compile()
    snap = solver.snapshot()
    mode = np.sin(math.pi * snap.x0[:, 0] / base.length)
    v = np.zeros_like(snap.v)
    v[:, 0] = U + CROSSING_AMPLITUDE * np.cos(math.pi * snap.x0[:, 0] / base.length)
    solver.state.v_p.from_numpy(v)
    every = base.steps_per_output
    err, noise, shear, syy, aerr = [], [], [], [], []
    failure = None
    start = time.perf_counter()
    for _ in range(CROSSING_OUTPUTS):
        solver.advance(every)
        failure = solver.failure()
        if failure is not None:
            break
        s = solver.snapshot()
        exact_a = -amp * math.sin(omega * solver.time)
        sxx = s.stress[:, 0]
        a = float(sxx @ mode / (mode @ mode))
        err.append(np.mean((sxx - exact_a * mode) ** 2))
        noise.append(np.mean((sxx - a * mode) ** 2))
        shear.append(np.mean(s.stress[:, 3] ** 2))
        syy.append(np.mean(s.stress[:, 1] ** 2))
        aerr.append((a - exact_a) ** 2)
    wall = time.perf_counter() - start
    last = solver.snapshot()
    row = {"method": label, "basis": method.basis.label,
           "update": method.update.label, "cell_size": h, "speed": U,
           "cells_crossed": U * t_end / h, "stable": failure is None,
           "wall_time_s": wall}
    if failure is None:
        row.update({key: float(np.sqrt(np.mean(vals)) / amp) for key, vals in (
            ("sxx_error", err), ("sxx_noise", noise), ("shear_noise", shear),
            ("syy_noise", syy), ("amplitude_error", aerr))})
        row["within_cell_scatter_sxx"] = within_cell_scatter(last, h, "sxx")
    else:
        row["failure"] = failure[1]
    log.info("grid crossing %s U=%g: %s", label, U, row)
    return row

def grid_crossing_figure(result: dict, path) -> None:
    """Noise and error per method, one bar per speed."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is loaded only when this runs

    from ..io.render import DPI, save_figure  # deferred: matplotlib is loaded only when this runs

    rows = result["rows"]
    schemes = list(dict.fromkeys(r["method"] for r in rows if "method" in r))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), layout="constrained", dpi=DPI)
    speeds = sorted({r["speed"] for r in rows})
    panels = (("sxx_noise", r"$\sigma_{xx}$ noise: RMS off the mode shape"),
              ("shear_noise", r"spurious $\sigma_{xy}$ (exact: 0), RMS"),
              ("sxx_error", r"$\sigma_{xx}$ error against the exact field, RMS"))
    x = np.arange(len(schemes))
    width = 0.8 / len(speeds)
    for ax, (key, title) in zip(axes, panels):
        for k, U in enumerate(speeds):
            vals = [next((r.get(key, np.nan) for r in rows
                          if r["method"] == m and r["speed"] == U), np.nan) for m in schemes]
            crossed = next(r["cells_crossed"] for r in rows if r["speed"] == U)
            ax.bar(x + (k - (len(speeds) - 1) / 2) * width, np.maximum(vals, 1e-12), width,
                   label=f"U = {U:g} m/s ({crossed:g} cells crossed)")
        ax.set_yscale("log")
        ax.set_xticks(x, schemes, rotation=60, ha="right", fontsize=7)
        ax.set_ylabel(r"relative to $\rho c V_0$ (-)")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, axis="y", which="both")
        ax.legend(fontsize=7)
    fig.suptitle(f"Grid crossing: free-free axial mode carried across the grid, h = "
                 f"{rows[0]['cell_size']:g} m, t = 0 to {result['t_end']:g} s")
    save_figure(fig, path)


STUDY = Study("grid-crossing", "stress noise of points crossing cells against an exact translating axial mode",
              grid_crossing, rows_table, grid_crossing_figure, cell_sizes="0.125")
