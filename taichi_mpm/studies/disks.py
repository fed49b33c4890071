"""``taichi-mpm study colliding-disks``: the update orders and velocity transfers on the two
colliding disks (:mod:`taichi_mpm.problems.disks`): energy lost through the impact, first contact
against the geometric contact time, and the rebound, with the energy histories in one figure."""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..method import Method
from .exact import run_cases
from .study import Study

DISKS_METHODS = ("standard", "pic", "blend", "usl", "usl+pic", "usl+blend", "usf", "usf+pic",
                 "usf+blend", "bspline2", "bspline2+apic", "bspline2+pic")
COLUMNS = ("method", "stable", "energy_loss", "energy_loss_max", "kinetic_min_fraction",
           "contact_time", "contact_time_geometric", "rebound_ratio", "wall_time_s")


def colliding_disks(methods: Sequence[Method] | None = None, cell_sizes: Sequence[float] | None = None,
                    workers: int | None = 1, scheduler=None) -> dict:
    """Every method on the disks at h = 0.05 m (or the one cell size given)."""
    labels = [m.label for m in methods] if methods is not None else list(DISKS_METHODS)
    h = cell_sizes[0] if cell_sizes else 0.05
    rows = run_cases([("colliding-disks", label, h) for label in labels], workers, scheduler,
                     "study colliding-disks")
    return {"study": "colliding-disks", "rows": rows, "cell_size": h,
            "note": "energy = kinetic + strain of the points; energy_loss = 1 - E(3 s) / E(0); "
                    "energy_loss_max = 1 - min E / E(0) (during the impact); first contact = "
                    "first output with strain energy > 1e-4 E(0); rebound = each disk's mean "
                    "velocity along the line of centres at 3 s over its initial one (-1: elastic)"}


def disks_markdown(result: dict) -> str:
    def fmt(v: object) -> str:
        if isinstance(v, float):
            return "nan" if math.isnan(v) else f"{v:.4g}"
        if isinstance(v, list):
            return " / ".join(fmt(x) for x in v)
        return str(v)

    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(fmt(r.get(k, "")) for k in COLUMNS) + " |" for r in result["rows"]]
    lines += ["", f"h = {result['cell_size']:g} m, 2 x 2 points per cell, dt = h / c / 4. "
              f"Measures: {result['note']}."]
    return "\n".join(lines) + "\n"


def disks_figure(result: dict, path) -> None:
    import matplotlib.pyplot as plt  # deferred: matplotlib is loaded only when this runs

    from ..io.render import DPI  # deferred: matplotlib is loaded only when this runs

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4), layout="constrained", dpi=DPI)
    for k, r in enumerate(result["rows"]):
        if not r["stable"]:  # a blow-up would set the scale; it is in the table
            continue
        t = np.array(r["history_t"])
        kin, strain = np.array(r["history_kinetic"]), np.array(r["history_strain"])
        e0 = kin[0] + strain[0]
        style = dict(lw=1.0, ls="-" if k < 10 else "--", label=r["method"])
        axes[0].plot(t, (kin + strain) / e0, **style)
        axes[1].plot(t, kin / e0, **style)
        axes[2].plot(t, strain / e0, **style)
    for ax, title in zip(axes, ("total energy", "kinetic energy", "strain energy")):
        ax.axvline(result["rows"][0]["contact_time_geometric"], color="0.5", ls=":", lw=0.8,
                   label="geometric contact")
        ax.set_xlabel("time t (s)")
        ax.set_ylabel("energy / initial energy (-)")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6, ncol=2)
    unstable = [r["method"] for r in result["rows"] if not r["stable"]]
    fig.suptitle(f"Colliding elastic disks (Sulsky et al. 1994), h = {result['cell_size']:g} m, "
                 "t = 0 to 3 s: update orders and velocity transfers"
                 + (f" (unstable, not drawn: {', '.join(unstable)})" if unstable else ""))
    fig.savefig(path)
    plt.close(fig)


STUDY = Study("colliding-disks", "two elastic disks colliding (Sulsky et al. 1994): energy "
              "and momentum through the impact", colliding_disks, disks_markdown, disks_figure)
