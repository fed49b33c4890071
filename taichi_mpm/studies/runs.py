"""What the paper-beam studies share: one run to its end, the default methods, the stability
criterion and the six Fig. 2 extremes of a snapshot."""
from __future__ import annotations

import dataclasses
import time

from ..config import Config
from ..engine.driver import simulate
from ..measures.diagnostics import stress_extremes
from ..method import Method
from ..method.integration import INTEGRATIONS
from ..problems.registry import build_solver
from ..references.paper import EXTREMES

STABLE_ENERGY_ERROR = 0.01  # |balance error| / work of gravity that a stable run stays under


def run_to_end(config: Config, method: Method, dt: float | None = None) -> dict:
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
    """The default study methods: every integration rule on the default axes, except the F-bar
    rules (``projects_dilatation``): they aim at near-incompressibility, and the nodal
    projection's energy balance does not close by construction (docs/fbar.md), which these
    studies read as instability; name them with ``methods`` to include them."""
    return tuple(Method(integration=rule) for rule in INTEGRATIONS if not rule.projects_dilatation)


def extremes(snap) -> dict[str, float]:
    """The six extremes of Fig. 2 (EXTREMES), from :func:`stress_extremes`."""
    ext = stress_extremes(snap)
    return dict(zip(EXTREMES, (*ext["sxx"], *ext["sxy"], *ext["mises"])))


_run = run_to_end  # the older private name (tests)
_extremes = extremes
