"""Study ``large-deflection-cantilever``: the total-Lagrangian FE reference (its mesh and time-step
convergence and its small-load check against the linear models), then the MPM tip history of
every basis and integration rule at each cell size against it.

``taichi-mpm study large-deflection-cantilever --out DIR`` writes
``large-deflection-cantilever.{json,md,png}`` (committed under ``docs/studies/``).

Measures (:mod:`taichi_mpm.measures.large_deflection`): the vertical displacement of the probe point
(the material point nearest (4, 0.5)) against the FE reference (Q9 32 x 8) at the same material
point; RMS and max of the difference relative to the reference's max |u_y|, over the first swing
(0-1.2 s, where the reference is converged) and over the full 3 s (where it is not: see the
reference table); the first minimum's time and value.
"""
from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from ..method import Method, parse_method
from ..measures.large_deflection import (FIRST_SWING_END, LargeDeflectionMeasures, REFERENCE_ELEMENTS,
                                         compare, reference)
from ..references.tlfe import TLCantilever, first_minimum, history_difference
from ..problems.registry import get_scenario, build_solver
from ..engine.driver import simulate
from ..config import Config
from ..references.fem import PlaneModel
from ..references.cantilever import Cantilever
from ..parallel import map_cases
from .study import Study

NAME = "large-deflection-cantilever"
BASES = ("linear", "gimp", "bspline2", "bspline3")
RULES = ("standard", "selective", "selective-consistent", "bbar", "selective-bbar")
CELL_SIZES = (0.5, 0.25, 0.125)
# points per cell of the study's levels: the problem's 2 x 2, and 3 x 3 from h = 0.125 down.
# At 2 x 2 the top fibre next to the clamp (stretched 1.6-2.0 by the FE reference) is sampled by
# points nearly a cell apart and tears for linear, gimp and cpgimp, and the B-splines slide off
# the grid clamp; 3 x 3 runs every basis to 3 s (docs/large-deflection.md).
FINE_CELL_SIZE, FINE_POINTS_PER_CELL = 0.125, 3
EXTRA_METHODS = ("cpgimp",)  # contiguous-particle GIMP, the standard rule
FE_LEVELS = ((8, 2), (16, 4), (32, 8), (64, 16))  # Q9 elements; the last is the finest
SMALL_LOAD = 1.0e-3  # gravity scale of the small-load check


def default_methods() -> tuple[str, ...]:
    """Every basis with every integration rule, then every basis with total-Lagrangian MPM, then
    contiguous-particle GIMP."""
    return (tuple(b if r == "standard" else (r if b == "linear" else f"{b}+{r}")
                  for b in BASES for r in RULES)
            + tuple("tlmpm" if b == "linear" else f"{b}+tlmpm" for b in BASES) + EXTRA_METHODS)


def _rule(row: dict) -> str:
    """The row's integration rule, prefixed by its update order where that is not the default
    (``tlmpm+standard``)."""
    update = row.get("update", "musl")
    return row["integration"] if update == "musl" else f"{update}+{row['integration']}"


def _config(cell_size: float):
    """The problem at ``cell_size`` as the study runs it: 3 x 3 points per cell from
    h = FINE_CELL_SIZE down (the problem's own 2 x 2 above)."""
    config = get_scenario(NAME).config
    config = config.replace(cell_size=cell_size, grid_margin=max(config.margin_for(1), 3 * cell_size))
    if cell_size <= FINE_CELL_SIZE * (1 + 1e-9):
        config = config.replace(points_per_cell=max(config.points_per_cell, FINE_POINTS_PER_CELL))
    return config


def run_mpm(method_label: str, cell_size: float, t_end: float | None = None,
            points_per_cell: int | None = None) -> dict:
    """One MPM run of the problem: a row of measures plus the probe's history
    (``points_per_cell``: instead of the study's number at that cell size)."""
    method = parse_method(method_label)
    config = _config(cell_size)
    if t_end is not None:
        config = config.replace(t_end=t_end)
    if points_per_cell is not None:
        config = config.replace(points_per_cell=points_per_cell)
    solver = build_solver(config, method)
    solver.compile()
    measures = LargeDeflectionMeasures(config, solver.dt, method)
    start = time.perf_counter()
    failure = None
    slip = {}
    for record in simulate(solver):
        if record.failure is not None:
            failure = record.failure
            break
        measures.observe(record)
        s = record.snapshot
        root = s.x0[:, 0] < config.cell_size / config.points_per_cell  # first column of points
        slip["end"] = float(np.max(np.linalg.norm(s.x[root] - s.x0[root], axis=1)))
        if record.t <= FIRST_SWING_END + 1e-9:
            slip["first_swing"] = slip["end"]
    wall = time.perf_counter() - start
    row = {"method": method.label, "basis": method.basis.label,
           "integration": method.integration.label, "update": method.update.label,
           "cell_size": cell_size, "points_per_cell": config.points_per_cell,
           "n_points": solver.state.n_points, "dt": solver.dt, "stable": failure is None,
           "wall_time_s": wall, "root_slip_first_swing": slip.get("first_swing", math.nan),
           "root_slip_end": slip.get("end", math.nan)}
    t, tip = measures.history()
    if failure is not None:
        row["failure_t"] = failure[0] * solver.dt
        row["failure"] = failure[1]
    if len(t) > 2 and t[-1] >= FIRST_SWING_END - 1e-9:
        res = measures.result()
        row["probe_X"] = res["probe_X"]
        for window in ("first_swing", "full"):
            for key, value in res[window].items():
                row[f"{window}_{key}"] = value
        row.update({k: v for k, v in res.items() if k.startswith(("first_minimum", "reference_first"))})
    return {"row": row, "t": t, "tip": tip}


def reference_study(levels: Sequence[tuple[int, int]] = FE_LEVELS) -> dict:
    """The FE reference: tip (4, 0.5) history per mesh level, differences to the finest level
    over the first swing and the full history, a time-step halving, and the small-load check."""
    base = _config(0.25)
    sols = {el: TLCantilever.from_config(base, elements=el).solve() for el in levels}
    finest = sols[levels[-1]]
    k1 = int(round(FIRST_SWING_END / base.output_interval)) + 1
    rows = []
    for el, s in sols.items():
        tip = s.tip()
        tm, um = first_minimum(s.t, tip)
        row = {"elements": f"{el[0]} x {el[1]}", "nodes": s.model.nodes[0] * s.model.nodes[1],
               "dt": s.dt, "first_minimum_t": tm, "first_minimum_value": um,
               "min_jacobian": float(s.min_jacobian.min()),
               "energy_error": s.energy_error, "wall_time_s": s.wall_time_s}
        if el != levels[-1]:
            first = history_difference(tip[:k1], finest.tip()[:k1])
            full = history_difference(tip, finest.tip())
            row.update(first_swing_rms_vs_finest=first["rms"], first_swing_max_vs_finest=first["max"],
                       full_rms_vs_finest=full["rms"], full_max_vs_finest=full["max"])
        rows.append(row)
    # the time step: the measures' level at half the step
    el = REFERENCE_ELEMENTS
    half = TLCantilever.from_config(base, elements=el, dt_fraction=0.125).solve()
    ref = sols[el] if el in sols else reference(base)
    dt_check = {"elements": f"{el[0]} x {el[1]}", "dt": ref.dt, "dt_half": half.dt,
                "first_swing": history_difference(ref.tip()[:k1], half.tip()[:k1]),
                "full": history_difference(ref.tip(), half.tip())}
    # small load: g / 1000, the response divided by the scale, against the linear models
    small = base.replace(gravity=base.gravity * SMALL_LOAD)
    checks = []
    for el in levels[:2]:
        s = TLCantilever.from_config(small, elements=el).solve()
        lin = Config(length=small.length, height=small.height, density=small.density,
                     youngs_modulus=small.youngs_modulus, poisson_ratio=small.poisson_ratio,
                     gravity=small.gravity, ramp_time=0.0, cell_size=0.25)
        same = PlaneModel(lin, elements=el, n_modes=30).tip_deflection_dynamic(s.t)
        fine = PlaneModel(lin, elements=(32, 8), n_modes=30).tip_deflection_dynamic(s.t)
        nu = small.poisson_ratio  # the plane-strain beam: E' = E / (1 - nu^2), G unchanged
        beam = Cantilever(small.length, small.height, small.density,
                          small.youngs_modulus / (1 - nu ** 2), nu / (1 - nu), small.gravity, 0.0)
        checks.append({"elements": f"{el[0]} x {el[1]}",
                       "vs_linear_fe_same_mesh": history_difference(s.tip(), same),
                       "vs_linear_fe_32x8": history_difference(s.tip(), fine),
                       "vs_timoshenko_plane_strain": history_difference(s.tip(), beam.tip_deflection_dynamic(s.t)),
                       "tip_min_scaled": float(s.tip().min() / SMALL_LOAD),
                       "linear_fe_tip_min_scaled": float(fine.min() / SMALL_LOAD),
                       "timoshenko_tip_min_scaled": float(beam.tip_deflection_dynamic(s.t).min() / SMALL_LOAD)})
    histories = {f"{el[0]} x {el[1]}": s.tip().tolist() for el, s in sols.items()}
    return {"levels": rows, "time_step": dt_check, "small_load": checks, "t": finest.t.tolist(),
            "histories": histories, "small_load_scale": SMALL_LOAD}


def ldc_case(item: tuple) -> dict:
    """:func:`run_mpm` of ``(method label, h)``: the case that
    :func:`taichi_mpm.parallel.map_cases` runs, here or in a worker process."""
    return run_mpm(*item)


def history_key(row: dict) -> str:
    """The key of a row's probe history: ``method@h``, with ``/Nppc`` where the row's points
    per cell are not the problem's 2 (so that 2 x 2 and 3 x 3 rows at one h can sit together)."""
    key = f"{row['method']}@{row['cell_size']:g}"
    ppc = row.get("points_per_cell", 2)
    return key if ppc == 2 else f"{key}/{ppc}ppc"


def large_deflection_cantilever(methods: Sequence[Method] | None = None,
                                cell_sizes: Sequence[float] = CELL_SIZES,
                                workers: int | None = 1, scheduler=None,
                                cases: Sequence[tuple] | None = None) -> dict:
    """The study: the reference, then every method at every cell size (``cases``: instead,
    these arguments of :func:`run_mpm`, e.g. ``(label, h, None, points_per_cell)``)."""
    labels = [m.label for m in methods] if methods is not None else list(default_methods())
    start = time.perf_counter()
    ref = reference_study()
    items = list(cases) if cases is not None else [(label, h) for h in cell_sizes for label in labels]
    runs = map_cases(ldc_case, items,
                     workers=workers, scheduler=scheduler, desc="study large-deflection-cantilever")
    base = _config(0.25)
    fe = reference(base)
    probes = {}
    for run in runs:
        X = run["row"].get("probe_X")
        if X is not None:
            probes.setdefault(tuple(X), fe.displacement(X)[:, 1].tolist())
    return {"study": NAME, "problem": NAME, "t_end": base.t_end,
            "first_swing_end": FIRST_SWING_END,
            "reference_elements": f"{REFERENCE_ELEMENTS[0]} x {REFERENCE_ELEMENTS[1]}",
            "reference": ref, "rows": [r["row"] for r in runs],
            "histories": {history_key(r["row"]): r["tip"].tolist() for r in runs},
            "t": max((r["t"].tolist() for r in runs), key=len) if runs else ref["t"],
            "reference_at_probes": {f"{X[0]:g},{X[1]:g}": u for X, u in probes.items()},
            "wall_time_s": time.perf_counter() - start,
            "note": "probe u_y (material point nearest (4, 0.5)) against the total-Lagrangian FE "
                    "reference at the same material point; errors relative to the reference's "
                    "max |u_y| over the window; first_swing = 0-1.2 s (reference converged), "
                    "full = 0-3 s (reference not converged after ~1.2 s: the root folds); "
                    f"{FINE_POINTS_PER_CELL} x {FINE_POINTS_PER_CELL} points per cell from "
                    f"h = {FINE_CELL_SIZE:g} m down, the problem's 2 x 2 above "
                    "(docs/large-deflection.md)"}


def merge_results(first: dict, *more: dict) -> dict:
    """One study result from several (the first's reference and header): their rows in order,
    a later row replacing an earlier one of the same method, cell size and points per cell."""
    out = dict(first)
    rows, histories = {}, {}
    probes = dict(first.get("reference_at_probes", {}))
    for result in (first,) + more:
        for row in result["rows"]:
            key = history_key(row)
            rows[key] = row
            tip = result["histories"].get(f"{row['method']}@{row['cell_size']:g}"
                                          if key not in result["histories"] else key)
            if tip is not None:
                histories[key] = tip
        probes.update(result.get("reference_at_probes", {}))
    out.update(rows=list(rows.values()), histories=histories, reference_at_probes=probes,
               t=max((r["t"] for r in (first,) + more), key=len),
               wall_time_s=sum(r.get("wall_time_s", 0.0) for r in (first,) + more))
    return out




def _fmt(v: object, spec: str = ".4g") -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else format(v, spec)
    return "-" if v is None else str(v)


def ldc_markdown(result: dict) -> str:
    """The reference's tables, then the MPM error table per cell size, basis and rule."""
    ref = result["reference"]
    lines = [f"# {result['problem']}: tip deflection 0-{result['t_end']:g} s", "",
             "## Reference: total-Lagrangian FE (Q9, plane strain, neo-Hookean, explicit "
             "central difference, lumped mass)", "",
             "Tip u_y at (4, 0.5). Differences to the finest level, relative to its max |u_y|, over "
             f"the first swing (0-{result['first_swing_end']:g} s) and the full history.", "",
             "| elements | nodes | dt (s) | first min t (s) | first min u_y (m) | min J | "
             "RMS diff 0-1.2 s | max diff 0-1.2 s | RMS diff 0-3 s | max diff 0-3 s | "
             "energy error | wall (s) |", "|" + "---|" * 12]
    for r in ref["levels"]:
        lines.append("| " + " | ".join(_fmt(r.get(k)) for k in (
            "elements", "nodes", "dt", "first_minimum_t", "first_minimum_value", "min_jacobian",
            "first_swing_rms_vs_finest", "first_swing_max_vs_finest", "full_rms_vs_finest",
            "full_max_vs_finest", "energy_error", "wall_time_s")) + " |")
    ts = ref["time_step"]
    lines += ["", f"Time step ({ts['elements']}): dt = {ts['dt']:.4g} s against {ts['dt_half']:.4g} s: "
              f"RMS {ts['first_swing']['rms']:.2e} / max {ts['first_swing']['max']:.2e} over 0-1.2 s, "
              f"RMS {ts['full']['rms']:.2e} / max {ts['full']['max']:.2e} over 0-3 s.", "",
              f"Small load (g x {ref['small_load_scale']:g}, response / scale) against the linear "
              "small-strain models (RMS / max difference relative to max |u_y|):", "",
              "| TL-FE elements | vs linear Q9 same mesh (modal, exact in time) | vs linear Q9 32 x 8 | "
              "vs Timoshenko beam (plane strain) | TL-FE min u_y / scale (m) | linear Q9 32 x 8 | "
              "Timoshenko |", "|" + "---|" * 7]
    for c in ref["small_load"]:
        cells = [c["elements"]] + [f"{c[k]['rms']:.2e} / {c[k]['max']:.2e}" for k in (
            "vs_linear_fe_same_mesh", "vs_linear_fe_32x8", "vs_timoshenko_plane_strain")]
        cells += [_fmt(c[k]) for k in ("tip_min_scaled", "linear_fe_tip_min_scaled",
                                       "timoshenko_tip_min_scaled")]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", f"## MPM against the reference (Q9 {result['reference_elements']}, at each run's "
              "probe point)", "",
              "| h (m) | points/cell | basis | rule | stable | RMS err 0-1.2 s | max err 0-1.2 s | first min t (s) "
              "| t error (s) | first min u_y (m) | u_y error (rel.) | RMS err 0-3 s | max err 0-3 s "
              "| u_y at the end (m) | root slip 0-1.2 s (m) | root slip at the end (m) | failed at t (s) "
              "| wall (s) |", "|" + "---|" * 18]
    for r in result["rows"]:
        lines.append("| " + " | ".join([
            _fmt(r["cell_size"], "g"), str(r.get("points_per_cell", 2)), r["basis"], _rule(r),
            str(r["stable"]),
            _fmt(r.get("first_swing_rms_error"), ".3f"), _fmt(r.get("first_swing_max_error"), ".3f"),
            _fmt(r.get("first_minimum_t"), ".3f"), _fmt(r.get("first_minimum_t_error"), "+.3f"),
            _fmt(r.get("first_minimum_value"), ".3f"),
            _fmt(r.get("first_minimum_value_error"), "+.3f"),
            _to_failure(r, "full_rms_error"), _to_failure(r, "full_max_error"),
            _fmt(_final(result, r), ".3f"), _fmt(r.get("root_slip_first_swing"), ".3f"),
            _fmt(r.get("root_slip_end"), ".3f"),
            _fmt(r.get("failure_t"), ".2f") if not r["stable"] else "-", _fmt(r["wall_time_s"], ".1f")])
            + " |")
    lines += ["", f"Measures: {result['note']}. Values in parentheses: a failed run's, over its "
              "history up to the failure. Root slip: the largest displacement of the "
              "points of the first column (X < h / points per cell), which a clamp holding the "
              "material would keep at zero; the grid clamp fixes nodes only.", ""]
    return "\n".join(lines) + "\n"


def _to_failure(row: dict, key: str) -> str:
    """A full-history value; in parentheses for a failed run (its history ends at the failure)."""
    text = _fmt(row.get(key), ".3f")
    return text if row["stable"] else f"({text})"


def _final(result: dict, row: dict) -> float:
    tip = result["histories"].get(history_key(row))
    return float(tip[-1]) if tip is not None and len(tip) else math.nan


def _ppc(row: dict) -> int:
    return row.get("points_per_cell", 2)


def ldc_figure(result: dict, path) -> None:
    """Tip history of each method against the reference, one panel per cell size and basis;
    the reference's mesh levels; the first-swing error per method."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is loaded only when this runs

    from ..io.render import DPI  # deferred: PIL is loaded only when this runs

    rows = result["rows"]
    sizes = sorted({(r["cell_size"], _ppc(r)) for r in rows}, key=lambda lv: (-lv[0], lv[1]))
    bases = list(dict.fromkeys(r["basis"] for r in rows))
    rules = list(dict.fromkeys(_rule(r) for r in rows))
    ncol = max(len(bases), 3)
    fig, axes = plt.subplots(len(sizes) + 1, ncol, squeeze=False, dpi=DPI, sharex=False,
                             figsize=(4.2 * ncol, 3.2 * (len(sizes) + 1)), layout="constrained")
    t_ref = np.asarray(result["reference"]["t"])
    fe = {tuple(float(v) for v in k.split(",")): np.asarray(u)
          for k, u in result["reference_at_probes"].items()}
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (h, n) in enumerate(sizes):
        for j, basis in enumerate(bases):
            ax = axes[i, j]
            mine = [r for r in rows if r["cell_size"] == h and _ppc(r) == n and r["basis"] == basis]
            X = next((tuple(r["probe_X"]) for r in mine if "probe_X" in r), None)
            if X is not None and X in fe:
                ax.plot(t_ref, fe[X], "k-", lw=2.2, alpha=0.35,
                        label=f"FE Q9 {result['reference_elements']}")
            for r in mine:
                tip = np.asarray(result["histories"][history_key(r)])
                t = np.asarray(result["t"])[:len(tip)]
                e = r.get("first_swing_rms_error")
                ax.plot(t, tip, lw=0.9, color=colours[rules.index(_rule(r)) % len(colours)],
                        label=f"{_rule(r)} ({'failed' if not r['stable'] else f'{e:.3f}'})")
            ax.axvspan(0.0, result["first_swing_end"], color="0.9", zorder=-1)
            ax.set_title(f"{basis}, h = {h:g} m, {n} x {n} points per cell", fontsize=9)
            ax.set_xlabel("time t (s)")
            ax.set_ylabel("probe u_y (m)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=6, title="rule (RMS err 0-1.2 s)", title_fontsize=6, loc="lower left")
        for j in range(len(bases), ncol):
            axes[i, j].axis("off")
    ax = axes[-1, 0]
    for k, (label, tip) in enumerate(result["reference"]["histories"].items()):
        ax.plot(t_ref, tip, lw=1.0 + 0.4 * k, label=f"Q9 {label}")
    ax.axvspan(0.0, result["first_swing_end"], color="0.9", zorder=-1)
    ax.set_title("FE reference: tip (4, 0.5) per mesh level", fontsize=9)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("tip u_y (m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    for a, window, title in ((axes[-1, 1], "first_swing", "RMS error 0-1.2 s"),
                             (axes[-1, 2], "full", "RMS error 0-3 s, runs that finished (reference not converged)")):
        width = 0.8 / max(len(rules), 1)
        for k, rule in enumerate(rules):
            for m, (h, n) in enumerate(sizes):
                vals = [next((r.get(f"{window}_rms_error", math.nan)
                              if r["stable"] or window == "first_swing" else math.nan for r in rows
                              if r["basis"] == b and _rule(r) == rule and r["cell_size"] == h
                              and _ppc(r) == n),
                             math.nan) for b in bases]
                x = np.arange(len(bases)) * (len(sizes) + 0.5) + m
                a.bar(x + (k - (len(rules) - 1) / 2) * width, vals, width,
                      color=colours[k % len(colours)], label=rule if m == 0 else None)
        a.set_xticks([j * (len(sizes) + 0.5) + m for j in range(len(bases)) for m in range(len(sizes))],
                     [f"{b}\nh={h:g}/{n}" for b in bases for h, n in sizes], fontsize=5)
        a.set_ylabel("RMS error / max |u_ref| (-)")
        a.set_yscale("log")
        a.set_title(title, fontsize=9)
        a.grid(alpha=0.3, axis="y")
        a.legend(fontsize=6)
    for j in range(3, ncol):
        axes[-1, j].axis("off")
    fig.suptitle(f"{result['problem']}: probe u_y (material point nearest (4, 0.5)), t = 0 to "
                 f"{result['t_end']:g} s, MPM against the total-Lagrangian FE reference\n"
                 f"(shaded: the first swing, 0-{result['first_swing_end']:g} s, where the "
                 "reference is converged)")
    fig.savefig(path)
    plt.close(fig)


STUDY = Study(NAME, "the large-deflection cantilever's tip history against the "
              "total-Lagrangian FE reference at each cell size", large_deflection_cantilever,
              ldc_markdown, ldc_figure, cell_sizes="0.5,0.25,0.125")
