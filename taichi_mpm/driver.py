"""Time loop of one run: advance a solver output interval by output interval and
yield what the output layer needs. No I/O here.

Each yielded :class:`Record` carries the history row; every ``outputs_per_frame``
records (and at the end) it also carries a :class:`~taichi_mpm.state.Snapshot`
for a frame. If the solver reports a failure (non-finite values, a point off
the grid) the loop stops after the interval in which it happened and the last
record has ``failure`` set; no record after the failure step is emitted.
"""
from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass

from .solver import Solver, Totals
from .state import Snapshot


@dataclass
class Record:
    """One history row, optionally with a snapshot for a frame."""

    t: float  # s
    step: int
    totals: Totals
    snapshot: Snapshot | None = None
    failure: tuple[int, str] | None = None  # (step, reason) when the run went bad
    wall_time_s: float = 0.0  # stepping wall time so far


def simulate(solver: Solver, frames: bool = True) -> Iterator[Record]:
    """Run ``solver`` to ``config.t_end``, yielding a record at every output interval
    (including t = 0)."""
    cfg = solver.config
    total = cfg.total_steps
    every = cfg.steps_per_output
    wall = 0.0
    yield Record(solver.time, solver.step_count, solver.measure(),
                 solver.snapshot() if frames else None)
    outputs = 0
    while solver.step_count < total:
        n = min(every, total - solver.step_count)
        start = time.perf_counter()
        solver.advance(n)
        solver.sync()
        wall += time.perf_counter() - start
        outputs += 1
        failure = solver.failure()
        if failure is not None:
            yield Record(solver.time, solver.step_count, solver.measure(), None, failure, wall)
            return
        last = solver.step_count >= total
        want_frame = frames and (last or outputs % cfg.outputs_per_frame == 0)
        yield Record(solver.time, solver.step_count, solver.measure(),
                     solver.snapshot() if want_frame else None, None, wall)
