"""Study ``readings``: the details the paper's text leaves open (ramp shape, point-volume update,
load time, time step, update order), each reading's Fig. 2 extremes against the paper's."""
from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from ..config import RampShape
from ..method import Method, parse_method
from ..parallel import map_cases
from ..problems.registry import get_scenario
from ..references.paper import EXTREMES, PAPER_FIG2
from .runs import extremes as _extremes, run_to_end as _run
from .study import Study, rows_table

log = logging.getLogger(__name__)


ROBUST = ("sxx_min", "sxx_max", "sxy_min", "mises_max")  # the four that do not swing with dt
READING_DTS = (5e-5, 1e-4, 1.25e-4, 2e-4)

def _reading_case(case: tuple) -> dict:
    """One row of :func:`readings`: one reading under every rule."""
    ramp, volume, theta, dt, update, rules = case
    cfg = get_scenario("cantilever-plastic").config.replace(
        ramp_shape=RampShape(ramp), volume_update=volume, load_time=theta, dt=dt)
    row = {"ramp_shape": ramp, "volume_update": volume,
           "load_time": theta, "dt": dt, "update": update}
    worst = worst_robust = 0.0
    for rule in rules:
        method = parse_method(rule if update == "musl" else f"{update}+{rule}")
        run = _run(cfg, method)
        ext = _extremes(run["snapshot"])
        for key, value in ext.items():
            row[f"{rule}_{key}"] = value
        if rule in PAPER_FIG2:
            dist = {k: abs(ext[k] / p - 1) for k, p in zip(EXTREMES, PAPER_FIG2[rule])}
            worst = max(worst, max(dist.values()))
            worst_robust = max(worst_robust, max(dist[k] for k in ROBUST))
    row["max_distance"] = worst
    row["max_distance_robust"] = worst_robust
    log.info("readings %s", row)
    return row


def readings(methods: Sequence[Method] | None = None, dts: Sequence[float] = READING_DTS,
             updates: Sequence[str] = ("musl", "usl"), workers: int | None = 1,
             scheduler=None) -> dict:
    """The details the paper's text leaves open, against its Fig. 2.

    For every combination of ramp shape (linear, cosine), point-volume update (on, off), load
    time (start, middle of the step), time step and update order, the standard and selective
    schemes run the elastoplastic beam to t = 1 s; each reading's six extremes per scheme and its
    largest relative distance to the paper's values (over all twelve, and over the eight robust
    ones: sxx min/max, sxy min, Mises max)."""
    rules = tuple(m.integration.label for m in methods) if methods else tuple(PAPER_FIG2)
    cases = [(ramp.value, volume, theta, dt, update, rules)
             for ramp in (RampShape.LINEAR, RampShape.COSINE) for volume in (True, False)
             for theta in (0.0, 0.5) for dt in dts for update in updates]
    rows = map_cases(_reading_case, cases, workers=workers, scheduler=scheduler,
                     desc="study readings")
    rows.sort(key=lambda r: r["max_distance"])
    return {"study": "readings", "scenario": "cantilever-plastic", "paper": PAPER_FIG2,
            "rows": rows,
            "criterion": "largest relative distance to the paper's Fig. 2 extremes at t = 1 s "
                         "(all twelve; robust: sxx min/max, sxy min, Mises max of both schemes)"}


READINGS_KEYS = ["ramp_shape", "volume_update", "load_time", "dt", "update", "max_distance",
                 "max_distance_robust"]


def readings_markdown(result: dict) -> str:
    """Settings, distances, then the twelve extremes."""
    keys = list(dict.fromkeys(k for r in result["rows"] for k in r))
    return rows_table(result, keys=READINGS_KEYS + [k for k in keys if k.startswith(("standard_", "selective_"))])


def readings_figure(result: dict, path) -> None:
    """Each reading's largest distance to Fig. 2, best first."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is loaded only when this runs

    from ..io.render import DPI, save_figure  # deferred: matplotlib is loaded only when this runs

    rows = result["rows"]
    schemes = list(dict.fromkeys(r["method"] for r in rows if "method" in r))
    fig, ax = plt.subplots(figsize=(13, 5.0), layout="constrained", dpi=DPI)
    labels = [f"{r['ramp_shape']}, V {'upd' if r['volume_update'] else 'const'}, "
              f"theta {r['load_time']:g}, dt {r['dt']:g}, {r['update']}" for r in rows]
    x = np.arange(len(rows))
    ax.bar(x - 0.2, [100 * r["max_distance"] for r in rows], 0.4, label="all twelve extremes")
    ax.bar(x + 0.2, [100 * r["max_distance_robust"] for r in rows], 0.4,
           label="the eight robust ones")
    ax.set_yscale("log")
    ax.set_xticks(x, labels, rotation=90, fontsize=5.5)
    ax.set_ylabel("largest relative distance to Fig. 2 (%)")
    ax.grid(alpha=0.3, axis="y", which="both")
    ax.legend(fontsize=8)
    ax.set_title("Readings of the paper's text against its Fig. 2 (elastoplastic beam, t = 1 s; "
                 "standard and selective), best first", fontsize=10)
    save_figure(fig, path)


STUDY = Study("readings", "the paper's open details (ramp, volume update, load time, dt, update) against its Fig. 2",
              readings, readings_markdown, readings_figure)
