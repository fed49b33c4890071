"""Which kernel path a solver runs: forced by the user, or chosen by measurement.

On a GPU the scatter path (hardware atomics) is the only sensible one. On the CPU the choice
depends on the basis, the thread count and the problem size, and on the machine: so it is
measured, once per (arch, precision, basis, dimension, thread count, size class), on the
paper's cantilever refined to that size, and cached in ``kernel_paths.json`` in the package's
cache folder (beside Taichi's own cache: ``~/.cache/taichi_mpm``, or ``$TAICHI_MPM_CACHE_DIR``;
an empty value keeps the measurements in memory only).

- One thread, or fewer than :data:`CALIBRATE_MIN_POINTS` points: the fused path, unmeasured.
  On one thread every parallel path runs the fused path's point work plus per-step launches
  (and, for private, the gather), so it cannot win; below the threshold a run is shorter
  than a calibration (benchmarks/README.md gives the measurements behind both).
- Otherwise each candidate (fused, private, scatter, coloured) is built, compiled (not
  timed) and stepped: :data:`REPEATS` interleaved rounds of one launch of about
  :data:`TARGET_S` per candidate, the best launch of each (noise on a shared machine only
  ever slows a launch down). The fastest is kept. The calibration prints one line (a logging
  warning: the CLI shows it unless ``-q``); its cost is the compiles (seconds each, then in
  Taichi's offline cache) and about a second of stepping per candidate.
- A missing, unreadable or corrupt cache file is measured again and rewritten (atomically);
  an unwritable folder only costs the measurement.

``--path fused|scatter|coloured|private`` (the CLI, every command that runs cases) forces a
path for the whole process; :func:`force_path` is the library's way.
"""
from __future__ import annotations

import json
import logging
import math
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import taichi as ti

from ..engine.cpus import kernel_threads
from ..engine.solver import KernelPath, Solver, default_path
from ..references.cache import cache_dir

log = logging.getLogger(__name__)

CALIBRATE_MIN_POINTS = 32768
CANDIDATES = (KernelPath.FUSED, KernelPath.PRIVATE, KernelPath.SCATTER, KernelPath.COLOURED)
REPEATS = 3
TARGET_S = 0.1  # s of stepping per timed launch
FILE = "kernel_paths.json"
FORMAT = 1

KERNEL_PATHS = ("auto",) + tuple(p.value for p in KernelPath)  # the choices of --path

_forced: KernelPath | None = None
_memory: dict[str, dict] = {}  # measurements of this process (also when the disk cache is off)


def force_path(path: KernelPath | str | None) -> None:
    """Run every solver built from now on with ``path`` (None or "auto": choose)."""
    global _forced
    _forced = None if path in (None, "auto") else KernelPath(path)


def forced_path() -> KernelPath | None:
    return _forced


def size_class(n_points: int) -> int:
    """The power of 4 at or above ``n_points`` (4,096, 16,384, 65,536, 262,144, 1,048,576, ...)."""
    return 4 ** max(0, math.ceil(math.log(max(n_points, 1), 4) - 1e-9))


def threads() -> int:
    """The CPU threads the kernels run on (:func:`~taichi_mpm.engine.cpus.kernel_threads`)."""
    return kernel_threads()


def on_cpu() -> bool:
    return ti.lang.impl.current_cfg().arch in (ti.x64, ti.arm64)


def cache_key(basis: str, n_points: int, dim: int = 2) -> str:
    cfg = ti.lang.impl.current_cfg()
    fp = "f64" if cfg.default_fp == ti.f64 else "f32"
    version = ".".join(map(str, ti.__version__))
    return (f"{str(cfg.arch).split('.')[-1]}/{fp}/taichi-{version}/{basis}/{dim}d/"
            f"{threads()}t/{size_class(n_points)}")


def choose(basis: str, n_points: int, build: Callable[[int, KernelPath], Solver]) -> KernelPath:
    """The kernel path for a solver of ``basis`` with ``n_points`` points. ``build(n, path)``
    builds the calibration problem (about n points) on a forced path."""
    if _forced is not None:
        return _forced
    if not on_cpu() or threads() == 1 or n_points < CALIBRATE_MIN_POINTS:
        return default_path(n_points)  # unmeasured: scatter on a GPU, else fused
    key = cache_key(basis, n_points)
    entry = _memory.get(key) or _read_cache().get(key)
    if entry is None or entry.get("path") not in {p.value for p in CANDIDATES}:
        entry = _calibrate(basis, size_class(n_points), build)
        _memory[key] = entry
        _write_cache(key, entry)
    return KernelPath(entry["path"])


def _calibrate(basis: str, n: int, build: Callable[[int, KernelPath], Solver]) -> dict:
    # shown by default (the CLI logs warnings, -q hides it): the first run of a size waits for it
    log.warning("taichi-mpm: choosing the kernel path of %s on %d threads for about %s points: "
                "timing %s once (seconds; cached in %s)", basis, threads(), f"{n:,}",
                ", ".join(p.value for p in CANDIDATES), _cache_file() or "memory")
    solvers = {}
    for path in CANDIDATES:
        solvers[path.value] = build(n, path)
        solvers[path.value].compile()
    # interleaved rounds, the best of each: a shared machine's noise only ever slows a launch
    steps = {name: _steps_for(solver) for name, solver in solvers.items()}
    rates = {name: 0.0 for name in solvers}
    for _ in range(REPEATS):
        for name, solver in solvers.items():
            rates[name] = max(rates[name], _rate(solver, steps[name]))
    best = max(rates, key=rates.get)
    log.debug("kernel paths (point-updates/s): %s", rates)
    return {"path": best, "point_updates_per_s": rates, "n_points": n,
            "measured": time.strftime("%Y-%m-%dT%H:%M:%S")}


def _steps_for(solver: Solver, target_s: float = TARGET_S) -> int:
    """Steps of ``solver`` (compiled) lasting about ``target_s`` (two timed to find out)."""
    start = time.perf_counter()
    solver.advance(2)
    solver.sync()
    return max(1, int(target_s / max((time.perf_counter() - start) / 2, 1e-7)))


def _rate(solver: Solver, steps: int) -> float:
    start = time.perf_counter()
    solver.advance(steps)
    solver.sync()
    return solver.state.n_points * steps / max(time.perf_counter() - start, 1e-9)


def _cache_file() -> Path | None:
    folder = cache_dir()
    return None if folder is None else folder / FILE


def _read_cache() -> dict:
    path = _cache_file()
    if path is None or not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("paths"), dict):
            raise ValueError("not a kernel-path cache")
        return data["paths"]
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        log.warning("kernel-path cache %s is unreadable (%s): measuring again", path, exc)
        return {}


def _write_cache(key: str, entry: dict) -> None:
    path = _cache_file()
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        paths = _read_cache()
        paths[key] = entry
        fd, tmp = tempfile.mkstemp(prefix=".kernel_paths-", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "w") as f:
                json.dump({"format": FORMAT, "paths": paths}, f, indent=1, sort_keys=True)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError as exc:  # the cache never fails a run
        log.warning("kernel-path cache %s not written (%s)", path, exc)
