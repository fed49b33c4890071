"""Study ``bases``: the paper's elastic A/B (cantilever-elastic, t = 1 s) on every basis."""
from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from ..measures.diagnostics import run_diagnostics
from ..method import AXES
from ..method import Method, parse_method
from ..method.integration import PAPER_RULES
from ..parallel import map_cases
from ..problems.registry import get_scenario
from .runs import run_to_end as _run
from .study import Study, rows_table

log = logging.getLogger(__name__)


def bases_methods() -> tuple[Method, ...]:
    """Every basis with the paper's three integration rules."""
    return tuple(Method(basis=b, integration=r) for b in AXES["basis"] for r in PAPER_RULES)


def _bases_case(case: tuple[str, float]) -> dict:
    """One row of :func:`bases`: method ``label`` at cell size ``h``."""
    label, h = case
    method = parse_method(label)
    cfg = get_scenario("cantilever-elastic").config.replace(cell_size=h)
    run = _run(cfg, method)
    snap, tot = run["snapshot"], run["totals"]
    row = {"method": label, "basis": method.basis.label,
           "scheme": method.integration.label, "cell_size": h,
           "stable": run["failure"] is None, "n_points": run["n_points"]}
    if row["stable"]:
        d = run_diagnostics(cfg, snap, tot.probe)
        row.update({"tip_deflection": tot.probe, "tip_error_fe": d["tip_error"],
                    "sxy_min": float(snap.stress[:, 3].min()),
                    "sxy_max": float(snap.stress[:, 3].max()),
                    "wrong_signed_volume": d["wrong_signed_shear"]["volume_fraction"],
                    "shear_profile_error": d["shear_profile_error"],
                    "bending_profile_error": d["bending_profile_error"],
                    "within_cell_scatter": d["within_cell_scatter"]})
    row["wall_time_s"] = run["wall_time_s"]
    log.info("bases %s: %s", label, row)
    return row


def bases(methods: Sequence[Method] | None = None, cell_sizes: Sequence[float] = (0.5,),
          workers: int | None = 1, scheduler=None) -> dict:
    """The paper's elastic A/B (cantilever-elastic, t = 1 s) for every basis: the tip against
    the 2-D FE reference, the sign and smoothness of the shear field, and the stepping time."""
    methods = tuple(methods or bases_methods())
    rows = map_cases(_bases_case, [(m.label, h) for h in cell_sizes for m in methods],
                     workers=workers, scheduler=scheduler, desc="study bases")
    return {"study": "bases", "scenario": "cantilever-elastic", "rows": rows,
            "criterion": "tip error against the undamped 2-D FE reference at t = 1 s; "
                         "sigma_xy > 0 is wrong-signed (load down, y up)"}

def bases_figure(result: dict, path) -> None:
    """Tip error, largest shear and wall time per method (colour: basis)."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is loaded only when this runs

    from ..io.render import DPI, save_figure  # deferred: matplotlib is loaded only when this runs

    rows = result["rows"]
    schemes = list(dict.fromkeys(r["method"] for r in rows if "method" in r))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), layout="constrained", dpi=DPI)
    ok = [r for r in rows if r["stable"]]
    x = np.arange(len(ok))
    labels = [r["method"] for r in ok]
    colours = [f"C{sorted({q['basis'] for q in ok}).index(r['basis'])}" for r in ok]
    panels = (("tip_error_fe", "tip error against 2-D FE at t = 1 s (%)", 100.0),
              ("sxy_max", r"largest $\sigma_{xy}$ (Pa; > 0 is wrong-signed)", 1.0),
              ("wall_time_s", "wall time of the run loop, shared machine (s)", 1.0))
    for ax, (key, title, scale) in zip(axes, panels):
        ax.bar(x, [scale * r[key] for r in ok], color=colours)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xticks(x, labels, rotation=60, ha="right", fontsize=7)
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel("%")
    axes[1].set_ylabel("Pa")
    axes[2].set_ylabel("s")
    fig.suptitle("The paper's elastic cantilever A/B on every basis, h = "
                 f"{rows[0]['cell_size']:g} m, t = 1 s (colour: basis)")
    save_figure(fig, path)


STUDY = Study("bases", "the paper's elastic A/B on every basis",
              bases, rows_table, bases_figure, cell_sizes="0.5")
