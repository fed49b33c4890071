"""Study ``stability``: the undamped elastic cantilever run long (does each method stay bounded?),
and the elastoplastic beam past t = 1 s under the default reading and the paper's."""
from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import numpy as np

from ..config import Config
from ..method import Method, parse_method
from ..parallel import map_cases
from ..problems.registry import PAPER_READING, build_solver
from ..problems.registry import get_scenario
from .readings import READING_DTS
from .runs import STABLE_ENERGY_ERROR, extremes as _extremes, rules, run_to_end as _run
from .study import Study, fmt, rows_table

log = logging.getLogger(__name__)


STABILITY_CELL_SIZES = (0.5, 0.25)
STABILITY_END = 3.0  # s


def _stability_case(case: tuple) -> dict:
    """One case of :func:`stability`: ("elastic", base, label, h) is a row; the others are
    the parts of :func:`plastic_stability`."""
    if case[0] != "elastic":
        return _plastic_case(case)
    _, base, label, h = case
    run = _run(base.replace(cell_size=h), parse_method(label))
    recs = run["records"]
    work = max(max(r.totals.gravity_work for r in recs), 1e-30)
    err = np.array([abs(r.totals.balance_error) / work for r in recs[1:]])
    snap = run["snapshot"]
    bounded = run["failure"] is None and float(err.max()) < STABLE_ENERGY_ERROR
    row = {"method": label, "cell_size": h, "t_end": base.t_end,
           "t_reached": recs[-1].t, "bounded": bounded,
           "failure": run["failure"][1] if run["failure"] else None,
           "max_abs_stress": float(np.abs(snap.stress).max()),
           "energy_error_max": float(err.max()),
           "energy_error_end": float(err[-1]),
           "points_off_grid": bool(run["failure"] and "left the grid" in run["failure"][1]),
           "wall_time_s": run["wall_time_s"]}
    log.info("stability %s h=%g: %s", label, h, row)
    return row


def stability(cell_sizes: Sequence[float] = STABILITY_CELL_SIZES,
              methods: Sequence[Method] | None = None, t_end: float = STABILITY_END,
              base: Config | None = None, include_plastic: bool = True,
              workers: int | None = 1, scheduler=None) -> dict:
    """Undamped elastic cantilever run long: does each method stay bounded? With
    ``include_plastic``, also :func:`plastic_stability` (the elastoplastic beam to 1.6 s)."""
    base = (base or get_scenario("cantilever-elastic").config).replace(t_end=t_end)
    cases = [("elastic", base, m.label, h) for m in methods or rules() for h in cell_sizes]
    extra = _plastic_cases() if include_plastic else []
    out = map_cases(_stability_case, cases + extra, workers=workers, scheduler=scheduler,
                    desc="study stability")
    rows = out[:len(cases)]
    plastic = _plastic_result(out[len(cases):]) if include_plastic else None
    return {"study": "stability", "scenario": "cantilever-elastic", "rows": rows, "plastic": plastic,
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

PLASTIC_STABILITY_END = 1.6  # s
PLASTIC_STABILITY_METHODS = ("standard", "selective", "selective-consistent", "usl+selective")


def _plastic_cases(t_end: float = PLASTIC_STABILITY_END,
                   dts: Sequence[float] = READING_DTS) -> list[tuple]:
    """The cases of :func:`plastic_stability`: a series per reading and method, then the dts."""
    cases: list[tuple] = [("series", reading, label, t_end) for reading in ("default", "paper")
                          for label in PLASTIC_STABILITY_METHODS]
    return cases + [("dt", dt) for dt in dts]


def _plastic_case(case: tuple) -> dict:
    """One series (sigma_xy max and tip against time) or one dt row of :func:`plastic_stability`."""
    if case[0] == "dt":
        dt = case[1]
        cfg = get_scenario("cantilever-plastic-paper").config.replace(dt=dt)
        ext = _extremes(_run(cfg, parse_method("selective"))["snapshot"])
        return {"dt": dt, "selective_sxy_max_at_1s": ext["sxy_max"],
                "selective_mises_min_at_1s": ext["mises_min"]}
    _, reading, label, t_end = case
    cfg = get_scenario("cantilever-plastic").config.replace(t_end=t_end)
    if reading == "paper":
        cfg = cfg.replace(**PAPER_READING)
    solver = build_solver(cfg, parse_method(label))
    solver.compile()
    every = cfg.steps_per_output
    t, sxy_max, tip = [], [], []
    failure = None
    for _ in range(round(t_end / cfg.output_interval)):
        solver.advance(every)
        failure = solver.failure()
        if failure is not None:
            break
        snap = solver.snapshot()
        t.append(solver.time)
        sxy_max.append(float(snap.stress[:, 3].max()))
        tip.append(solver.measure().probe)
    onset = next((ti_ for ti_, s in zip(t, sxy_max) if s > 100.0 and ti_ > 0.3), None)
    at_one = sxy_max[int(np.argmin(np.abs(np.array(t) - 1.0)))] if t else math.nan
    return {"reading": reading, "method": label, "t": t, "sxy_max": sxy_max,
            "tip": tip, "failure": failure[1] if failure else None,
            "failure_t": failure[0] * solver.dt if failure else None,
            "sxy_max_at_1s": at_one, "sxy_max_end": sxy_max[-1] if t else math.nan,
            "onset_t": onset}


def _plastic_result(parts: list[dict], t_end: float = PLASTIC_STABILITY_END) -> dict:
    return {"series": [p for p in parts if "reading" in p],
            "dt_table": [p for p in parts if "reading" not in p], "t_end": t_end}


def plastic_stability(t_end: float = PLASTIC_STABILITY_END, dts: Sequence[float] = READING_DTS,
                      workers: int | None = 1, scheduler=None) -> dict:
    """The undamped elastoplastic beam (h = 0.5) past t = 1 s under the default reading and the
    paper's: sigma_xy max and the tip against time per method, the time at which sigma_xy max
    first exceeds +100 Pa (wrong-signed shear growing), and the selective sigma_xy max at
    t = 1 s against dt under the paper's reading."""
    parts = map_cases(_plastic_case, _plastic_cases(t_end, dts), workers=workers,
                      scheduler=scheduler, desc="plastic stability")

def _plastic_lines(result: dict) -> list[str]:
    """The elastoplastic beam's series and dt table under the rows."""
    if not result.get("plastic"):
        return []
    pl = result["plastic"]
    lines = ["", f"Elastoplastic beam, h = 0.5 m, undamped, to t = {pl['t_end']:g} s "
              "(default reading and the paper's, README):", "",
              "| reading | method | sxy max at 1 s (Pa) | sxy max at the end (Pa) | "
              "sxy max first > +100 Pa at t (s) | failure at t (s) | tip at the end (m) |",
              "|---|---|---|---|---|---|---|"]
    for s in pl["series"]:
        lines.append(f"| {s['reading']} | {s['method']} | {fmt(s['sxy_max_at_1s'])} | "
                     f"{fmt(s['sxy_max_end'])} | {fmt(s['onset_t']) if s['onset_t'] else 'never'} | "
                     f"{fmt(s['failure_t']) if s['failure_t'] else '-'} | "
                     f"{fmt(s['tip'][-1]) if s['tip'] else '-'} |")
    lines += ["", "Selective (Scheme 2), paper's reading, at t = 1 s against dt:", "",
              "| dt (s) | sxy max (Pa) | Mises min (Pa) |", "|---|---|---|"]
    lines += [f"| {r['dt']:g} | {fmt(r['selective_sxy_max_at_1s'])} | "
              f"{fmt(r['selective_mises_min_at_1s'])} |" for r in pl["dt_table"]]
    return lines


def stability_markdown(result: dict) -> str:
    """The rows, the elastoplastic beam's tables and the criterion."""
    return rows_table(result, sections=_plastic_lines(result))


def stability_figure(result: dict, path) -> None:
    """Energy errors per method and cell size; the elastoplastic series beside them."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is loaded only when this runs

    from ..io.render import DPI, save_figure  # deferred: matplotlib is loaded only when this runs

    rows = result["rows"]
    schemes = list(dict.fromkeys(r["method"] for r in rows if "method" in r))
    fig, axes = plt.subplots(1, 3 if result.get("plastic") else 1,
                             figsize=(17, 4.4) if result.get("plastic") else (7.5, 4.2),
                             layout="constrained", dpi=DPI, squeeze=False)
    ax = axes[0, 0]
    labels = [f"{r['method']}\nh = {r['cell_size']:g} m" for r in rows]
    values = [max(r["energy_error_max"], 1e-8) for r in rows]
    colours = ["tab:green" if r["bounded"] else "tab:red" for r in rows]
    ax.bar(range(len(rows)), values, color=colours)
    ax.set_yscale("log")
    ax.axhline(0.01, color="k", ls="--", lw=0.8, label="stability criterion")
    ax.set_xticks(range(len(rows)), labels, fontsize=7)
    ax.set_ylabel("max |energy balance error| / work of gravity (-)")
    ax.set_title(f"Stability, undamped elastic cantilever to t = {rows[0]['t_end']:g} s "
                 "(green: bounded, red: not)", fontsize=10)
    ax.legend(fontsize=8)
    if result.get("plastic"):
        for s in result["plastic"]["series"]:
            style = "-" if s["reading"] == "default" else "--"
            label = f"{s['method']} ({s['reading']} reading)"
            axes[0, 1].plot(s["t"], s["sxy_max"], style, lw=1.0, label=label)
            axes[0, 2].plot(s["t"], s["tip"], style, lw=1.0, label=label)
        axes[0, 1].axhline(0.0, color="k", lw=0.6)
        axes[0, 1].set_xlabel("time t (s)")
        axes[0, 1].set_ylabel(r"largest $\sigma_{xy}$ (Pa; > 0 is wrong-signed)")
        axes[0, 1].set_title("Elastoplastic beam, h = 0.5 m, undamped", fontsize=10)
        axes[0, 2].set_xlabel("time t (s)")
        axes[0, 2].set_ylabel("tip deflection (m)")
        axes[0, 2].set_title("Elastoplastic beam: tip deflection", fontsize=10)
        for a in axes[0, 1:]:
            a.grid(alpha=0.3)
            a.legend(fontsize=6)
    save_figure(fig, path)


STUDY = Study("stability", "undamped elastic cantilever run long, and the elastoplastic beam past 1 s",
              stability, stability_markdown, stability_figure, cell_sizes="0.5,0.25")
