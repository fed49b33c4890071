"""Study ``convergence``: the quasi-static cantilever at each cell size and method against the
static references (the 2-D FE model and Timoshenko's beam), with the fitted orders."""
from __future__ import annotations

import logging
import math
from collections.abc import Sequence

import numpy as np

from ..config import Config
from ..measures.diagnostics import profile_errors, within_cell_scatter, wrong_signed_shear
from ..measures.rates import fitted_order
from ..method import Method, parse_method
from ..parallel import map_cases
from ..problems.registry import get_scenario
from ..references.cantilever import Cantilever
from ..references.fem import PlaneModel
from .runs import rules, run_to_end as _run
from .study import Study, fmt, rows_table

log = logging.getLogger(__name__)


CONVERGENCE_CELL_SIZES = (0.5, 0.25, 0.125)


def _convergence_case(case: tuple[Config, str, float, float]) -> dict:
    """One row of :func:`convergence`: method ``label`` at cell size ``h``."""
    base, label, h, fe_tip = case
    beam = Cantilever.from_config(base)
    run = _run(base.replace(cell_size=h), parse_method(label))
    snap, tot = run["snapshot"], run["totals"]
    stable = run["failure"] is None
    row = {"method": label, "cell_size": h, "n_points": run["n_points"],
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
    log.info("convergence %s h=%g: %s", label, h, row)
    return row


def convergence(cell_sizes: Sequence[float] = CONVERGENCE_CELL_SIZES,
                methods: Sequence[Method] | None = None,
                base: Config | None = None, workers: int | None = 1, scheduler=None) -> dict:
    """Quasi-static cantilever at each cell size and method against the static references."""
    base = base or get_scenario("cantilever-quasistatic").config
    beam = Cantilever.from_config(base)
    fe_tip = PlaneModel(base).tip_deflection_static()
    rows = map_cases(_convergence_case, [(base, m.label, h, fe_tip) for m in methods or rules()
                                         for h in cell_sizes],
                     workers=workers, scheduler=scheduler, desc="study convergence")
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


def _orders_lines(result: dict) -> list[str]:
    """The fitted orders under the rows."""
    lines = ["", "Fitted orders (slope of log error against log h):", "",
             "| method | tip deflection vs FE | shear profile | bending profile |",
             "|---|---|---|---|"]
    for label, o in result["orders"].items():
        lines.append(f"| {label} | {fmt(o['tip_error_fe'])} | {fmt(o['shear_profile_error'])} "
                     f"| {fmt(o['bending_profile_error'])} |")
    return lines


def convergence_markdown(result: dict) -> str:
    """The rows and the fitted orders."""
    return rows_table(result, sections=_orders_lines(result))


def convergence_figure(result: dict, path) -> None:
    """Log-log errors against h: the tip against FE, the shear and bending profiles."""
    import matplotlib  # deferred: matplotlib is loaded only when this runs
    import matplotlib.pyplot as plt  # deferred: matplotlib is loaded only when this runs

    from ..io.render import DPI, SCHEME_STYLES, save_figure  # deferred: matplotlib is loaded only when this runs

    rows = result["rows"]
    schemes = list(dict.fromkeys(r["method"] for r in rows if "method" in r))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), layout="constrained", dpi=DPI)
    panels = (("tip_error_fe", "|tip deflection error| vs 2-D FE"),
              ("shear_profile_error", r"$\sigma_{xy}$ profile error at mid-span (rel. L2)"),
              ("bending_profile_error", r"$\sigma_{xx}$ profile error at mid-span (rel. L2)"))
    for ax, (key, title) in zip(axes, panels):
        for s, scheme in enumerate(schemes):
            mine = [r for r in rows if r["method"] == scheme and r["stable"]]
            h = np.array([r["cell_size"] for r in mine])
            e = np.abs([r[key] for r in mine])
            order = result["orders"][scheme][key]
            ax.loglog(h, e, "o" + SCHEME_STYLES[s % 4], label=f"{scheme} (order {order:.2f})")
        hs = np.array(sorted({r["cell_size"] for r in rows}))
        for p, ls in ((1, ":"), (2, "--")):
            ref = [r for r in rows if r["stable"]]
            if ref:
                e0 = np.nanmax(np.abs([r[key] for r in ref]))
                ax.loglog(hs, e0 * (hs / hs.max()) ** p, ls, color="0.6", lw=0.8,
                          label=f"slope {p}")
        ax.set_xticks(hs, [f"{h:g}" for h in hs])
        ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        ax.set_xlabel("cell size h (m)")
        ax.set_ylabel("relative error (-)")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Convergence, quasi-static elastic cantilever (t = 1.5 s, damped); "
                 "unstable runs left out")
    save_figure(fig, path)


STUDY = Study("convergence", "quasi-static cantilever at each cell size against the FE and beam references, with fitted orders",
              convergence, convergence_markdown, convergence_figure, cell_sizes="0.5,0.25,0.125")
