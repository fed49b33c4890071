"""Verification studies: convergence, stability, largest stable time step.

Each study runs the solver over a set of cases, returns a plain dict of numbers
and, through :func:`write_study`, leaves ``<name>.json``, ``<name>.md`` (a
table) and ``<name>.png`` (a plot) in an output folder. References come from
:mod:`taichi_mpm.verify.reference` (beam theory) and :mod:`taichi_mpm.verify.fem` (the 2-D
finite-element model), never from the MPM code.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..config import Config
from .diagnostics import profile_errors, within_cell_scatter, wrong_signed_shear
from ..engine.driver import simulate
from .fem import PlaneModel
from .reference import Cantilever
from ..problems.registry import build_solver, get_scenario
from ..method import Method
from ..method.integration import INTEGRATIONS

log = logging.getLogger(__name__)

CONVERGENCE_CELL_SIZES = (0.5, 0.25, 0.125)
STABILITY_CELL_SIZES = (0.5, 0.25)
STABILITY_END = 3.0  # s
TIMESTEP_BRACKET = (0.25, 2.0)  # fractions of h / c searched
TIMESTEP_TOLERANCE = 0.01  # bisection stops when the bracket is this narrow
STABLE_ENERGY_ERROR = 0.01  # |balance error| / work of gravity that a stable run stays under


def _run(config: Config, method: Method, dt: float | None = None) -> dict:
    """Run to t_end; the final totals, snapshot, failure and the history."""
    solver = build_solver(config, method, dt=dt)
    solver.compile()
    start = time.perf_counter()
    records = [dataclasses.replace(r, snapshot=None) for r in simulate(solver)]
    wall = time.perf_counter() - start
    last = records[-1]
    return {"records": records, "totals": last.totals, "failure": last.failure,
            "snapshot": solver.snapshot(), "wall_time_s": wall, "n_points": solver.state.n_points,
            "dt": solver.dt}


def rules() -> tuple[Method, ...]:
    """The default study methods: every integration rule on the default axes."""
    return tuple(Method(integration=rule) for rule in INTEGRATIONS)


def fitted_order(h: Sequence[float], err: Sequence[float]) -> float:
    """Slope of log(err) against log(h) in least squares (nan with fewer than 2 points)."""
    h, err = np.asarray(h, float), np.abs(np.asarray(err, float))
    ok = np.isfinite(err) & (err > 0)
    if ok.sum() < 2:
        return math.nan
    return float(np.polyfit(np.log(h[ok]), np.log(err[ok]), 1)[0])


def convergence(cell_sizes: Sequence[float] = CONVERGENCE_CELL_SIZES,
                methods: Sequence[Method] | None = None,
                base: Config | None = None) -> dict:
    """Quasi-static cantilever at each cell size and method against the static references."""
    base = base or get_scenario("cantilever-quasistatic").config
    beam = Cantilever.from_config(base)
    fe_tip = PlaneModel(base).tip_deflection_static()
    rows = []
    for method in methods or rules():
        for h in cell_sizes:
            run = _run(base.replace(cell_size=h), method)
            snap, tot = run["snapshot"], run["totals"]
            stable = run["failure"] is None
            row = {"method": method.label, "cell_size": h, "n_points": run["n_points"],
                   "stable": stable, "wall_time_s": run["wall_time_s"],
                   "tip_deflection": tot.probe if stable else math.nan,
                   "tip_error_fe": (tot.probe / fe_tip - 1) if stable else math.nan,
                   "tip_error_timoshenko": ((tot.probe / beam.tip_deflection_timoshenko() - 1)
                                            if stable else math.nan)}
            if stable:
                row.update(profile_errors(snap, beam, h))
                row["wrong_signed_volume"] = wrong_signed_shear(snap)["volume_fraction"]
                row["within_cell_scatter"] = within_cell_scatter(snap, h)
                row["energy_balance_error"] = tot.balance_error / tot.gravity_work
            else:
                row["failure"] = run["failure"][1]
                row["failure_t"] = run["failure"][0] * run["dt"]
            log.info("convergence %s h=%g: %s", method.label, h, row)
            rows.append(row)
    orders = {}
    for method in methods or rules():
        mine = [r for r in rows if r["method"] == method.label and r["stable"]]
        hs = [r["cell_size"] for r in mine]
        orders[method.label] = {
            key: fitted_order(hs, [r[key] for r in mine])
            for key in ("tip_error_fe", "shear_profile_error", "bending_profile_error")}
    return {"study": "convergence", "scenario": "cantilever-quasistatic",
            "reference_tip_fe": fe_tip, "reference_tip_timoshenko": beam.tip_deflection_timoshenko(),
            "rows": rows, "orders": orders}


def stability(cell_sizes: Sequence[float] = STABILITY_CELL_SIZES,
              methods: Sequence[Method] | None = None, t_end: float = STABILITY_END,
              base: Config | None = None) -> dict:
    """Undamped elastic cantilever run long: does each method stay bounded?"""
    base = (base or get_scenario("cantilever-elastic").config).replace(t_end=t_end)
    rows = []
    for method in methods or rules():
        for h in cell_sizes:
            run = _run(base.replace(cell_size=h), method)
            recs = run["records"]
            work = max(max(r.totals.gravity_work for r in recs), 1e-30)
            err = np.array([abs(r.totals.balance_error) / work for r in recs[1:]])
            snap = run["snapshot"]
            bounded = run["failure"] is None and float(err.max()) < STABLE_ENERGY_ERROR
            rows.append({"method": method.label, "cell_size": h, "t_end": t_end,
                         "t_reached": recs[-1].t, "bounded": bounded,
                         "failure": run["failure"][1] if run["failure"] else None,
                         "max_abs_stress": float(np.abs(snap.stress).max()),
                         "energy_error_max": float(err.max()),
                         "energy_error_end": float(err[-1]),
                         "points_off_grid": bool(run["failure"] and "left the grid" in run["failure"][1]),
                         "wall_time_s": run["wall_time_s"]})
            log.info("stability %s h=%g: %s", method.label, h, rows[-1])
    return {"study": "stability", "scenario": "cantilever-elastic", "rows": rows,
            "criterion": f"no failure and |balance error| < {STABLE_ENERGY_ERROR:g} of the "
                         f"largest work of gravity at every output up to t = {t_end:g} s"}


def is_stable(config: Config, method: Method, fraction: float) -> bool:
    """Does ``method`` run ``config`` to t_end with dt = fraction * h/c without failure and
    with |balance error| below STABLE_ENERGY_ERROR of the work of gravity?"""
    run = _run(config, method, dt=fraction * config.critical_dt)
    if run["failure"] is not None:
        return False
    tot = run["totals"]
    return abs(tot.balance_error) < STABLE_ENERGY_ERROR * tot.gravity_work


def timestep(methods: Sequence[Method] | None = None, cell_size: float = 0.5,
             base: Config | None = None, bracket: tuple[float, float] = TIMESTEP_BRACKET) -> dict:
    """Largest stable dt / (h/c) per method, by bisection on the undamped paper problem."""
    base = (base or get_scenario("cantilever-elastic").config).replace(cell_size=cell_size)
    rows = []
    for method in methods or rules():
        lo, hi = bracket
        if not is_stable(base, method, lo):
            rows.append({"method": method.label, "largest_stable_fraction": None,
                         "note": f"unstable already at {lo}"})
            continue
        if is_stable(base, method, hi):
            rows.append({"method": method.label, "largest_stable_fraction": hi,
                         "note": f"stable at the top of the bracket ({hi})"})
            continue
        while hi - lo > TIMESTEP_TOLERANCE:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if is_stable(base, method, mid) else (lo, mid)
        rows.append({"method": method.label, "largest_stable_fraction": lo,
                     "first_unstable_fraction": hi})
        log.info("timestep %s: %s", method.label, rows[-1])
    return {"study": "timestep", "scenario": "cantilever-elastic", "cell_size": cell_size,
            "t_end": base.t_end, "rows": rows,
            "criterion": f"no failure and |balance error| < {STABLE_ENERGY_ERROR:g} of the work "
                         f"of gravity at t = {base.t_end:g} s"}


STUDIES = {"convergence": convergence, "stability": stability, "timestep": timestep}


def markdown(result: dict) -> str:
    """A Markdown table of a study's rows (and the fitted orders for convergence)."""
    rows = result["rows"]
    keys = list(dict.fromkeys(k for r in rows for k in r))
    def fmt(v: object) -> str:
        if isinstance(v, float):
            return "nan" if math.isnan(v) else f"{v:.4g}"
        return str(v)
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r.get(k, "")) for k in keys) + " |" for r in rows]
    if "orders" in result:
        lines += ["", "Fitted orders (slope of log error against log h):", "",
                  "| method | tip deflection vs FE | shear profile | bending profile |",
                  "|---|---|---|---|"]
        for label, o in result["orders"].items():
            lines.append(f"| {label} | {fmt(o['tip_error_fe'])} | {fmt(o['shear_profile_error'])} "
                         f"| {fmt(o['bending_profile_error'])} |")
    if "criterion" in result:
        lines += ["", f"Criterion: {result['criterion']}."]
    return "\n".join(lines) + "\n"


def write_study(result: dict, folder: Path) -> list[Path]:
    """``<study>.json``, ``<study>.md`` and ``<study>.png`` into ``folder``."""
    from ..app import json_safe
    from ..io.output import atomic_write, write_json
    from ..io.render import study_figure

    folder = Path(folder)
    name = result["study"]
    paths = [folder / f"{name}.json", folder / f"{name}.md", folder / f"{name}.png"]
    write_json(paths[0], json_safe(result))
    text = markdown(result)
    atomic_write(paths[1], lambda f: f.write(text.encode()))
    study_figure(result, paths[2])
    return paths
