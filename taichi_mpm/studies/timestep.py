"""Study ``timestep``: the largest stable dt / (h/c) per method, by bisection on the undamped
paper problem."""
from __future__ import annotations

import logging
from collections.abc import Sequence

from ..config import Config
from ..method import Method, parse_method
from ..parallel import map_cases
from ..problems.registry import get_scenario
from .runs import STABLE_ENERGY_ERROR, rules
from .stability import is_stable
from .study import Study, rows_table

log = logging.getLogger(__name__)


TIMESTEP_BRACKET = (0.25, 2.0)  # fractions of h / c searched
TIMESTEP_TOLERANCE = 0.01  # bisection stops when the bracket is this narrow


def _timestep_case(case: tuple[Config, str, tuple[float, float]]) -> dict:
    """One row of :func:`timestep`: the bisection for method ``label``."""
    base, label, (lo, hi) = case
    method = parse_method(label)
    if not is_stable(base, method, lo):
        return {"method": label, "largest_stable_fraction": None,
                "note": f"unstable already at {lo}"}
    if is_stable(base, method, hi):
        return {"method": label, "largest_stable_fraction": hi,
                "note": f"stable at the top of the bracket ({hi})"}
    while hi - lo > TIMESTEP_TOLERANCE:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if is_stable(base, method, mid) else (lo, mid)
    row = {"method": label, "largest_stable_fraction": lo, "first_unstable_fraction": hi}
    log.info("timestep %s: %s", label, row)
    return row


def timestep(methods: Sequence[Method] | None = None, cell_size: float = 0.5,
             base: Config | None = None, bracket: tuple[float, float] = TIMESTEP_BRACKET,
             workers: int | None = 1, scheduler=None) -> dict:
    """Largest stable dt / (h/c) per method, by bisection on the undamped paper problem."""
    base = (base or get_scenario("cantilever-elastic").config).replace(cell_size=cell_size)
    rows = map_cases(_timestep_case, [(base, m.label, tuple(bracket)) for m in methods or rules()],
                     workers=workers, scheduler=scheduler, desc="study timestep")
    return {"study": "timestep", "scenario": "cantilever-elastic", "cell_size": cell_size,
            "t_end": base.t_end, "rows": rows,
            "criterion": f"no failure and |balance error| < {STABLE_ENERGY_ERROR:g} of the work "
                         f"of gravity at t = {base.t_end:g} s"}

def timestep_figure(result: dict, path) -> None:
    """The largest stable fraction of h / c per method."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is loaded only when this runs

    from ..io.render import DPI, save_figure  # deferred: matplotlib is loaded only when this runs

    rows = result["rows"]
    schemes = list(dict.fromkeys(r["method"] for r in rows if "method" in r))
    fig, ax = plt.subplots(figsize=(6.5, 4.0), layout="constrained", dpi=DPI)
    values = [r["largest_stable_fraction"] or 0.0 for r in rows]
    ax.bar(range(len(rows)), values, color="tab:blue")
    ax.axhline(1.0, color="k", ls="--", lw=0.8, label="h / c")
    ax.set_xticks(range(len(rows)), [r["method"] for r in rows])
    ax.set_ylabel("largest stable dt / (h / c) (-)")
    ax.set_title(f"Largest stable time step, h = {result['cell_size']:g} m, "
                 f"t = 0 to {result['t_end']:g} s", fontsize=10)
    ax.legend(fontsize=8)
    save_figure(fig, path)


STUDY = Study("timestep", "largest stable time step per method (bisection, undamped paper beam)",
              timestep, rows_table, timestep_figure, cell_sizes="0.5")
