"""Time loop of one run: advance a solver output interval by output interval and
yield what the output layer needs. No I/O here.

Each yielded :class:`Record` carries the history row and a
:class:`~taichi_mpm.engine.state.Snapshot` of that moment; ``frame`` marks the records
due for a PNG frame (every ``frame_interval`` and at the end). If the solver
reports a failure (non-finite values, a point off the grid) or the energy
balance shows a blow-up, the loop yields one last record with ``failure`` set
(its state is the bad one) and stops.
"""
from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass

from ..config import steps_per_interval, steps_to_reach
from .solver import Solver, Totals
from .state import Snapshot

# An energy balance error above this fraction of the energy put in (work of gravity, or the
# initial energy) is an instability. A stable run of the paper's beam stays near 1e-3 of it
# once loaded, but in the first output intervals the first-order bookkeeping error is of
# order dt / t (9 % at t = 0.01 s with dt = 1.7 h/c); an instability grows exponentially
# and crosses one half within a few periods of the unstable mode.
ENERGY_BLOWUP_FRACTION = 0.5
ENERGY_FLOOR = 1e-12  # J: below this nothing meaningful was put in


@dataclass
class Record:
    """One history row with the state at that time."""

    t: float  # s
    step: int
    totals: Totals
    snapshot: Snapshot | None = None
    frame: bool = False  # due for a PNG frame
    failure: tuple[int, str] | None = None  # (step, reason) when the run went bad
    wall_time_s: float = 0.0  # stepping wall time of this simulate() call so far


def simulate(solver: Solver, initial_record: bool = True,
             energy_in: float | None = None) -> Iterator[Record]:
    """Run ``solver`` from its current step to ``config.t_end``, yielding a record at every
    output interval (and at the current time first, if ``initial_record``).

    ``energy_in`` is the kinetic plus strain energy at t = 0, the blow-up check's floor;
    by default the current one (pass the stored value when resuming).
    """
    cfg = solver.config
    total = steps_to_reach(cfg.t_end, solver.dt)
    every = steps_per_interval(cfg.output_interval, solver.dt)
    frame_every = every * cfg.outputs_per_frame
    wall = 0.0
    if energy_in is None or initial_record:
        first = solver.measure()
        energy_in = first.kinetic + first.strain if energy_in is None else energy_in
        if initial_record:
            yield Record(solver.time, solver.step_count, first, solver.snapshot(), frame=True)
    while solver.step_count < total:
        n = min(every - solver.step_count % every, total - solver.step_count)
        start = time.perf_counter()
        solver.advance(n)
        solver.sync()
        wall += time.perf_counter() - start
        totals = solver.measure()
        failure = solver.failure() or energy_blowup(totals, energy_in, solver.step_count)
        if failure is not None:
            yield Record(solver.time, solver.step_count, totals, None, False, failure, wall)
            return
        frame = solver.step_count % frame_every == 0 or solver.step_count >= total
        yield Record(solver.time, solver.step_count, totals, solver.snapshot(), frame, None, wall)


def energy_blowup(totals: Totals, energy_in: float, step: int) -> tuple[int, str] | None:
    """``(step, reason)`` when the energy balance error shows an instability, else None."""
    reference = max(totals.gravity_work, energy_in)
    error = totals.balance_error
    if abs(error) > ENERGY_FLOOR and abs(error) > ENERGY_BLOWUP_FRACTION * max(reference, ENERGY_FLOOR):
        return step, (f"energy blow-up: balance error {error:.3g} J exceeds "
                      f"{ENERGY_BLOWUP_FRACTION:g} of the energy put in ({reference:.3g} J)")
    return None
