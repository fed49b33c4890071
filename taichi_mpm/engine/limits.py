"""Resource estimates of a run, checked before anything is allocated or written.

A run is refused (one line giving the estimate and the limit) when

- its points, grid and kept frame snapshots need more memory than is available
  (``MemAvailable``, or the cgroup limit when lower);
- its step count would overflow the 32-bit step counter of the kernels;
- it would write an absurd number of history rows or PNG frames (more than
  :data:`MAX_OUTPUTS` rows or :data:`MAX_FRAMES` frames), unless the user says they mean it
  (``--allow-many-outputs``).

Runs above :data:`NOTE_STEPS` steps or :data:`NOTE_BYTES` of memory get a one-line note with
the estimate.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from ..config import Config, ConfigError, _arithmetic_text

INT32_MAX = 2**31 - 1
MAX_STEPS = INT32_MAX - 1  # the kernels count steps in i32 (first_bad_step starts at INT32_MAX)
MAX_OUTPUTS = 100_000  # history rows
MAX_FRAMES = 2_000  # snapshots drawn as PNG frames (3 PNGs each)
MAX_LABEL = 200  # characters of a scenario label (it is drawn in every frame's title)
NOTE_STEPS = 10_000_000
NOTE_BYTES = 1 << 30

# bytes per material point: 17 Taichi fields (f64, one i32), the packed copy used for
# snapshots, two live snapshots (the current record and the last good one) and the seeding
# arrays; plus one snapshot per kept frame. Per grid node: 9 f64 fields, the free-dof array
# and the cell binning of the coloured path.
BYTES_PER_POINT = 140 + 136 + 2 * 132 + 100
BYTES_PER_FRAME_POINT = 132
BYTES_PER_NODE = 72 + 16 + 12


class ResourceError(ConfigError):
    """A run would exceed a resource limit (one line: the estimate and the limit)."""


@dataclass(frozen=True)
class Estimate:
    """What a run of a configuration will need."""

    n_points: int
    n_nodes: int
    steps: int
    outputs: int  # history rows, t = 0 included
    frames: int  # snapshots drawn (0 without frames)
    memory_bytes: int


def estimate(config: Config, frames: bool = True, margin_cells: int = 1) -> Estimate:
    """The points, nodes, steps, outputs, frames and memory of a run of ``config`` (with a basis
    that needs ``margin_cells`` cells of grid margin)."""
    h = config.cell_size
    margin = math.ceil(config.margin_for(margin_cells) / h - 1e-9)
    # the setup's cells and points before any point is seeded (a setup as data: its bodies' area)
    cells_x, cells_y, n_points = config.setup.footprint(config)
    n_nodes = (cells_x + 2 * margin + 1) * (cells_y + 2 * margin + 1)
    dt = config.time_step
    steps = max(1, math.ceil(config.t_end / dt - 1e-9))
    every = max(1, round(config.output_interval / dt))
    outputs = 1 + math.ceil(steps / every)
    n_frames = 1 + math.ceil(steps / (every * config.outputs_per_frame)) if frames else 0
    memory = (n_points * (BYTES_PER_POINT + n_frames * BYTES_PER_FRAME_POINT)
              + n_nodes * BYTES_PER_NODE)
    return Estimate(n_points, n_nodes, steps, outputs, n_frames, memory)


def available_memory() -> int | None:
    """Bytes of memory available to this process (None if unknown)."""
    values = []
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                values.append(int(line.split()[1]) * 1024)
    except (OSError, ValueError, IndexError):
        try:
            values.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            pass
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(path).read_text().strip()
        except OSError:
            continue
        if text.isdigit() and int(text) < 1 << 60:
            values.append(int(text))
    return min(values) if values else None


def gib(n_bytes: float) -> str:
    """``n_bytes`` in GiB, e.g. '6.1 GiB'."""
    return f"{n_bytes / 2**30:.3g} GiB"


def check_resources(config: Config, frames: bool = True, allow_many_outputs: bool = False,
                    memory: int | None = None) -> Estimate:
    """The run's :class:`Estimate`; ResourceError when it exceeds a limit (see module doc).

    ``memory``: bytes available (default: :func:`available_memory`)."""
    try:
        est = estimate(config, frames)
    except (OverflowError, ZeroDivisionError) as exc:  # counts beyond any double: one line

        raise ResourceError(_arithmetic_text(config, exc)) from None
    if est.n_points > INT32_MAX or est.n_nodes > INT32_MAX:
        raise ResourceError(f"the run has {est.n_points:,} points and {est.n_nodes:,} grid nodes: "
                            f"each must be at most {INT32_MAX:,} (32-bit indices); raise cell_size "
                            f"= {config.cell_size!r} or lower grid_margin = {config.grid_margin!r}")
    if est.steps > MAX_STEPS:
        raise ResourceError(f"t_end = {config.t_end!r} with dt = {config.time_step:.4g} s needs "
                            f"{est.steps:,} steps: the kernels' 32-bit step counter allows at most "
                            f"{MAX_STEPS:,}; lower t_end or raise dt")
    available = available_memory() if memory is None else memory
    if available is not None and est.memory_bytes > available:
        kept = f" and {est.frames:,} frame snapshots" if est.frames else ""
        raise ResourceError(
            f"the run needs about {gib(est.memory_bytes)} ({est.n_points:,} points, "
            f"{est.n_nodes:,} grid nodes{kept}) but {gib(available)} of memory is available; "
            f"raise cell_size = {config.cell_size!r}, lower grid_margin = {config.grid_margin!r}"
            + (" or frames (frame_interval, --no-frames)" if est.frames else ""))
    if not allow_many_outputs and (est.outputs > MAX_OUTPUTS or est.frames > MAX_FRAMES):
        target = config.dt_fraction * config.critical_dt
        shrunk = (f"; dt shrunk to {config.time_step:.3g} s (from {target:.3g} s) to fit "
                  "output_interval" if config.dt == 0 and config.time_step < 0.5 * target else "")
        raise ResourceError(
            f"output_interval = {config.output_interval!r} and frame_interval = "
            f"{config.frame_interval!r} give {est.outputs:,} history rows and {est.frames:,} "
            f"frames over {est.steps:,} steps (limits {MAX_OUTPUTS:,} rows, {MAX_FRAMES:,} "
            f"frames){shrunk}; raise the intervals, use --no-frames, or pass "
            "--allow-many-outputs if you mean it")
    return est


MAX_CASES = 10_000  # cases of one sweep
# the smallest body of any study (the two colliding disks, 2 pi 0.2^2 m^2) at one point per cell:
# a lower bound of the points of a study's run at a cell size, checked before its folder is claimed
MIN_STUDY_AREA = 0.25  # m^2


def check_seeding(config: Config) -> None:
    """Seed a problem defined as data once (numpy only, after the memory check), so that every
    check the seeding makes (a body that holds no point, a traction edge with no point next to
    it, bodies that overlap at a point, a non-finite initial velocity) fails before the output
    folder is claimed, in one line."""
    try:  # every setup seeds with numpy alone (the beam's is the paper's lattice)
        config.setup.seed(config)
    except (OverflowError, ZeroDivisionError, MemoryError) as exc:
        raise ResourceError(_arithmetic_text(config, exc)) from None


def check_memory(config: Config, margin_cells: int = 1) -> Estimate:
    """ResourceError when the points and grid of ``config`` (no frames) exceed the available
    memory: the check :func:`taichi_mpm.problems.registry.build_solver` makes before it
    allocates anything, so that every path (CLI, API, sweeps, studies) is bounded."""
    try:
        est = estimate(config, frames=False, margin_cells=margin_cells)
    except (OverflowError, ZeroDivisionError) as exc:
        raise ResourceError(_arithmetic_text(config, exc)) from None
    available = available_memory()
    if est.n_points > INT32_MAX or est.n_nodes > INT32_MAX or \
            (available is not None and est.memory_bytes > available):
        raise ResourceError(
            f"the run needs about {gib(est.memory_bytes)} ({est.n_points:,} points, "
            f"{est.n_nodes:,} grid nodes) but {gib(available or 0)} of memory is available; raise "
            f"cell_size = {config.cell_size!r} or lower grid_margin = {config.grid_margin!r}")
    return est


def check_study_cell_sizes(sizes, memory: int | None = None) -> None:
    """ResourceError for a study cell size whose smallest run would not fit in memory (a lower
    bound: :data:`MIN_STUDY_AREA` at one point per cell)."""
    available = available_memory() if memory is None else memory
    for h in sizes:
        points = MIN_STUDY_AREA / h ** 2
        need = points * BYTES_PER_POINT
        if points > INT32_MAX or (available is not None and need > available):
            raise ResourceError(f"--cell-sizes {h!r} is out of range: even the smallest study "
                                f"problem would need {points:,.0f} points (about {gib(need)}, "
                                f"{gib(available or 0)} available); use larger cells")


def check_case_count(n: int, where: str) -> None:
    """ResourceError for a sweep of more than :data:`MAX_CASES` cases."""
    if n > MAX_CASES:
        raise ResourceError(f"{where}: the axes give {n:,} cases: at most {MAX_CASES:,} per sweep "
                            "(split it into several specs)")


# point-updates per second of one core, the slow end of what benchmarks/ measures (bspline3 at
# 262k points: 5-6 M/s; linear 17.7 M/s); small runs are slower per point (fixed cost per step)
POINT_UPDATES_PER_S = 5.0e6


def stepping_time(point_updates: float) -> str:
    """'about N min of stepping on one core' for ``point_updates`` points x steps, compiles and
    start-up not included: an order of magnitude, said up front by sweeps."""
    seconds = point_updates / POINT_UPDATES_PER_S
    if seconds < 90:
        told = f"{max(1, round(seconds))} s"
    elif seconds < 5400:
        told = f"{round(seconds / 60)} min"
    else:
        told = f"{seconds / 3600:,.1f} h"
    return f"about {told} of stepping on one core"


def note(config: Config, est: Estimate) -> str | None:
    """A one-line note with the estimate for a large run, else None."""
    if est.steps < NOTE_STEPS and est.memory_bytes < NOTE_BYTES:
        return None
    return (f"taichi-mpm: note: {est.steps:,} steps, {est.outputs:,} history rows, "
            f"{est.frames:,} frames, {est.n_points:,} points, about {gib(est.memory_bytes)} "
            "of memory")


def check_label(label: str) -> None:
    """A scenario label is drawn in every frame's title: at most :data:`MAX_LABEL` characters."""
    if len(label) > MAX_LABEL:
        raise ResourceError(f"scenario label of {len(label):,} characters is too long: "
                            f"must be at most {MAX_LABEL}")
