"""Every core, every basis: the kernel paths' throughput against the thread count, the path the
package chooses by default, and the cold compile time of every basis and path.

    python benchmarks/threads.py --out benchmarks/results                     # 1 and 2 threads
    python benchmarks/threads.py --threads 1,2,4,8,16 --out /tmp/scaling      # a bigger machine
    python benchmarks/threads.py --quick --out /tmp/threads                   # a smoke run

Each (thread count, basis, size) runs in a fresh worker process (the thread count is fixed per
process) with its own empty kernel-path cache, so the default path is chosen by the package's
calibration there and then (its time is reported). In the worker, every path is built on the
paper's elastic cantilever refined to the size (the calibration's problem: 256
points at h = 0.5 m, 2 x 2 points per cell, MUSL, FLIP, standard integration, f64), compiled,
and timed: point-updates per second, median of ``--repeats`` launches of about 0.3 s each.
Speed-ups are ratios of medians measured in the same run: the default path on T threads over
the default path on 1 thread (the fused path there).

Cold compile: a fresh process per (basis, path) with Taichi's offline cache off, timing
``Solver.compile()`` (every kernel a run of that path launches) on the paper's problem.
Writes threads.json and threads.md to ``--out``.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
# the checkout measured (TAICHI_MPM_BENCH_ROOT: e.g. a `git archive` export of an older commit,
# for the one-thread "before" of the same run)
ROOT = Path(os.environ.get("TAICHI_MPM_BENCH_ROOT", HERE.parent)).resolve()
BASES = ("linear", "gimp", "bspline2", "bspline3")
PATHS = ("fused", "private", "scatter", "coloured")
SIZES = (262144, 1048576)
QUICK_SIZES = (65536,)


def _init(threads: int, offline_cache: bool = True):
    sys.path.insert(0, str(ROOT))
    import taichi as ti

    ti.init(arch=ti.cpu, default_fp=ti.f64, log_level=ti.WARN, cpu_max_num_threads=threads,
            offline_cache=offline_cache)
    return ti


def beam(n_points: int):
    """The paper's elastic cantilever refined to about ``n_points`` points (256 at h = 0.5 m;
    the problem the package's calibration times, problems.registry.calibration_config)."""
    from taichi_mpm import get_scenario

    return get_scenario("cantilever-elastic").config.replace(cell_size=8.0 / n_points ** 0.5)


def _rate(solver, repeats: int, target_s: float) -> dict:
    n = solver.state.n_points
    start = time.perf_counter()
    solver.advance(2)
    solver.sync()
    per = max((time.perf_counter() - start) / 2, 1e-7)
    steps = max(2, int(target_s / per))
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        solver.advance(steps)
        solver.sync()
        times.append(time.perf_counter() - start)
    return {"steps": steps, "times_s": times, "updates_per_s": [n * steps / t for t in times]}


def worker_throughput(threads: int, basis: str, n_points: int, paths: list[str], repeats: int,
                      target_s: float) -> dict:
    ti = _init(threads)
    from taichi_mpm import build_solver
    from taichi_mpm.engine.solver import KernelPath
    from taichi_mpm.method import Method, parse_method

    method = parse_method(basis)
    cfg = beam(n_points)
    out = {"threads": threads, "basis": basis, "paths": {}, "root": str(ROOT)}
    paths = [p for p in paths if p in {k.value for k in KernelPath}]  # an older checkout has fewer
    for name in paths:
        solver = build_solver(cfg, Method(basis=method.basis), path=KernelPath(name))
        start = time.perf_counter()
        solver.compile()
        block = _rate(solver, repeats, target_s)
        block["compile_s"] = time.perf_counter() - start - sum(block["times_s"])
        out["paths"][name] = block
        out["n_points"] = solver.state.n_points
        del solver
    start = time.perf_counter()
    default = build_solver(cfg, Method(basis=method.basis))  # the calibration runs here
    out["default_path"] = default.path.value
    out["choose_s"] = time.perf_counter() - start
    if default.path.value not in out["paths"]:
        default.compile()
        out["paths"][default.path.value] = _rate(default, repeats, target_s)
    return out


def worker_compile(threads: int, basis: str, path: str) -> dict:
    _init(threads, offline_cache=False)
    from taichi_mpm import build_solver
    from taichi_mpm.engine.solver import KernelPath
    from taichi_mpm.method import Method, parse_method

    method = parse_method(basis)
    solver = build_solver(beam(256), Method(basis=method.basis), path=KernelPath(path))
    start = time.perf_counter()
    solver.compile()
    return {"threads": threads, "basis": basis, "path": path, "compile_s": time.perf_counter() - start}


WORKERS = {"throughput": worker_throughput, "compile": worker_compile}


def run_worker(task: str, cache: str, **kwargs) -> dict:
    env = dict(os.environ, TAICHI_MPM_CACHE_DIR=cache,
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", task, "--kwargs", json.dumps(kwargs)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"worker {task} {kwargs} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def med(values: list[float]) -> float:
    return statistics.median(values)


def markdown(r: dict) -> str:
    lines = ["# Threads, paths and compile times", "",
             f"Command: `{r['command']}` ({r['wall_s'] / 60:.1f} min); {r['machine']}. "
             "Million point-updates per second, median (min-max) over the repeats; the paper's "
             "elastic cantilever refined to the size, MUSL, FLIP, standard integration, f64.", ""]
    header = "| basis | points | threads | " + " | ".join(PATHS) + " | default path | default vs 1 thread |"
    lines += [header, "|" + "---|" * (len(PATHS) + 5)]
    one = {(b["basis"], b["n_points"]): b for b in r["throughput"] if b["threads"] == 1}
    for b in r["throughput"]:
        cells = []
        for p in PATHS:
            if p in b["paths"]:
                u = [x / 1e6 for x in b["paths"][p]["updates_per_s"]]
                cells.append(f"{med(u):.2f} ({min(u):.2f}-{max(u):.2f})")
            else:
                cells.append("-")
        d = b["default_path"]
        ratio = "-"
        base = one.get((b["basis"], b["n_points"]))
        if base is not None:
            ratio = (f"{med(b['paths'][d]['updates_per_s']) / med(base['paths'][base['default_path']]['updates_per_s']):.2f}x")
        lines.append(f"| {b['basis']} | {b['n_points']:,} | {b['threads']} | " + " | ".join(cells)
                     + f" | {d} (chosen in {b['choose_s']:.1f} s) | {ratio} |")
    lines += ["", "## Cold compile (offline cache off), s", "",
              "| basis | threads | " + " | ".join(PATHS) + " |", "|" + "---|" * (len(PATHS) + 2)]
    rows: dict[tuple, dict] = {}
    for c in r["compile"]:
        rows.setdefault((c["basis"], c["threads"]), {})[c["path"]] = c["compile_s"]
    for (basis, threads), by_path in rows.items():
        lines.append(f"| {basis} | {threads} | "
                     + " | ".join(f"{by_path[p]:.1f}" if p in by_path else "-" for p in PATHS) + " |")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "results")
    parser.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    parser.add_argument("--sizes", default=None, help="comma-separated point counts")
    parser.add_argument("--bases", default=",".join(BASES))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="65,536 points, no cold compiles but linear's")
    parser.add_argument("--no-compile", action="store_true", help="skip the cold compiles")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--kwargs", default="{}", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(WORKERS[args.worker](**json.loads(args.kwargs))))
        return 0
    threads = [int(t) for t in args.threads.split(",")]
    sizes = [int(s) for s in args.sizes.split(",")] if args.sizes else list(QUICK_SIZES if args.quick else SIZES)
    bases = args.bases.split(",")
    start = time.perf_counter()
    result = {"command": " ".join(sys.argv), "machine": f"{os.cpu_count()} CPUs, load {os.getloadavg()}",
              "throughput": [], "compile": []}

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - start:6.0f} s] {msg}", file=sys.stderr, flush=True)

    for basis in bases:
        for n in sizes:
            for t in threads:
                with tempfile.TemporaryDirectory() as cache:
                    log(f"{basis}, {n:,} points, {t} threads")
                    result["throughput"].append(run_worker(
                        "throughput", cache, threads=t, basis=basis, n_points=n,
                        paths=list(PATHS), repeats=args.repeats, target_s=0.1 if args.quick else 0.3))
    if not args.no_compile:
        for basis in (bases[:1] if args.quick else bases):
            for path in PATHS:
                with tempfile.TemporaryDirectory() as cache:
                    log(f"cold compile {basis} {path}")
                    result["compile"].append(run_worker("compile", cache, threads=max(threads),
                                                        basis=basis, path=path))
    result["wall_s"] = time.perf_counter() - start
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "threads.json").write_text(json.dumps(result, indent=1) + "\n")
    text = markdown(result)
    (args.out / "threads.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
