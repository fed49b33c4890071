"""taichi_mpm benchmark: one run measures everything, writes JSON, Markdown and a PNG.

    python benchmarks/bench.py --out benchmarks/results          # full (about 23 minutes cold)
    python benchmarks/bench.py --out /tmp/bench --quick          # a smoke run (about 2 minutes warm)

Measured, each in fresh worker processes (the thread count and the offline cache
are per process):

- the check of the atomic-add references of ``reference_bases.py`` against the package
  (every basis, problems without walls, a few hundred steps): the largest differences;
- throughput (point-updates per second: points x steps / stepping time) for every basis
  (linear, gimp, bspline2, bspline3; MUSL, FLIP, standard integration, f64) at 262,144 and
  1,048,576 points on 1 CPU thread, for the package's fused, scatter and coloured paths and
  the atomic-add reference measured in the same worker, and on 2 threads at 262,144 points
  for the fused and coloured paths and the reference;
- the paper's problem (256 points, 1 s, 8000 steps): stepping time for every basis crossed
  with every integration rule, and for every update order and transfer on the linear and
  bspline2 bases, median of repeats, with the compile time beside it;
- the single-thread memory bandwidth (a STREAM-like triad kernel) and the
  resulting ceiling for the linear MUSL step's counted traffic per point-update;
- whole-process startup (`taichi-mpm run cantilever-elastic --no-frames`) with a
  cold and a warm offline cache, and `taichi-mpm compare cantilever-plastic
  --schemes standard,selective --no-frames` warm;
- PNG frames written per second for the paper's problem;
- peak memory per point at 1M points;
- the f32 error against f64 on the paper's problem (linear basis, the five rules).

Timings are medians over repeats; spreads are given as min-max. The machine is shared
and noisy: compare ratios measured in the same run (the same worker).
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent  # the checkout whose taichi_mpm is measured (put first on sys.path)
SCHEMES = ("standard", "selective", "selective-consistent", "bbar", "selective-bbar")
BASES = ("linear", "gimp", "bspline2", "bspline3")
UPDATES = ("musl", "musl-unremapped", "usl", "usf")
TRANSFERS = ("flip", "pic", "blend", "apic")
PATHS = ("fused", "scatter", "coloured", "private")
FULL_CELLS = (128, 256)  # cells through the depth; N = 16 n^2 points: 262,144 and 1,048,576
QUICK_CELLS = (16,)  # 4096 points
PAPER_TARGET_S = 0.25
RATIO_TARGET = 2.0
# bytes moved per point-update by one linear MUSL step if every point field is streamed once
# per phase, counted from the kernels' field accesses (f64): P2G 64, G2P 48, remap 40, point
# update 172, binning 20, grid ~20
MUSL_BYTES_PER_POINT_UPDATE = 364


def paper_methods(quick: bool = False) -> list[str]:
    """Every basis x every integration rule (default update and transfer), then every other
    update order and transfer on the linear and bspline2 bases."""
    if quick:
        return [f"{b}+standard" for b in BASES]
    out = [f"{b}+{r}" for b in BASES for r in SCHEMES]
    for b in ("linear", "bspline2"):
        out += [f"{b}+{u}" for u in UPDATES[1:]] + [f"{b}+{t}" for t in TRANSFERS[1:]]
    return out


# ----------------------------------------------------------------------------- workers
def _init(threads: int, precision: str = "f64"):
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(HERE))
    import taichi as ti

    ti.init(arch=ti.cpu, default_fp=ti.f64 if precision == "f64" else ti.f32,
            log_level=ti.WARN, cpu_max_num_threads=threads)
    return ti


def _timed_steps(step, sync, target_s: float, repeats: int) -> tuple[int, list[float]]:
    """Choose a step count lasting about target_s, then time it ``repeats`` times."""
    start = time.perf_counter()
    step(2)
    sync()
    per = max((time.perf_counter() - start) / 2, 1e-7)
    n = max(2, int(target_s / per))
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        step(n)
        sync()
        times.append(time.perf_counter() - start)
    return n, times


def beam_config(cells: int):
    """The plastic cantilever scaled up: 4:1 beam, h = 0.5 m, 2 x 2 points per cell."""
    from taichi_mpm import Config

    h = 0.5
    return Config(length=4 * cells * h, height=cells * h, yield_stress=4.0e3, t_end=1e9)


def worker_throughput(threads: int, cells: int, basis: str, paths: list[str], repeats: int,
                      target_s: float) -> dict:
    """Every path in ``paths`` and the atomic-add reference, one basis, one size, same worker."""
    ti = _init(threads)
    from reference_bases import from_config

    from taichi_mpm import build_solver, parse_method
    from taichi_mpm.engine.solver import KernelPath

    cfg = beam_config(cells)
    method = parse_method(f"{basis}+standard")
    out = {"threads": threads, "cells_through_depth": cells, "basis": basis, "paths": {}}
    for name in paths:
        solver = build_solver(cfg, method, path=KernelPath(name))
        start = time.perf_counter()
        solver.compile()
        compile_s = time.perf_counter() - start
        n, times = _timed_steps(solver.advance, ti.sync, target_s, repeats)
        npts = solver.state.n_points
        out["paths"][name] = {"steps": n, "times_s": times, "compile_s": compile_s,
                              "updates_per_s": [npts * n / t for t in times]}
    ref = from_config(basis, cfg, solver)
    start = time.perf_counter()
    ref.step()
    ti.sync()
    compile_s = time.perf_counter() - start

    def ref_steps(k: int) -> None:
        for _ in range(k):
            ref.step()

    n_ref, times_ref = _timed_steps(ref_steps, ti.sync, target_s, repeats)
    out["n_points"] = npts
    with tempfile.TemporaryDirectory() as cache:  # the package's own choice, measured afresh
        os.environ["TAICHI_MPM_CACHE_DIR"] = cache
        out["default_path"] = build_solver(cfg, method).path.value
    out["reference"] = {"steps": n_ref, "times_s": times_ref, "compile_and_step_s": compile_s,
                        "updates_per_s": [npts * n_ref / t for t in times_ref]}
    return out


def worker_verify(steps: int, quick: bool = False) -> dict:
    """Package (default path, and scatter) against the atomic-add reference, no walls."""
    ti = _init(1)
    import numpy as np
    from reference_bases import from_config

    from taichi_mpm import build_solver, get_scenario, parse_method
    from taichi_mpm.config import Support
    from taichi_mpm.engine.solver import KernelPath
    from taichi_mpm.problems.registry import grid_spec

    cases = {
        # free block, h = 0.125 m (512 points), no gravity, yield 2 kPa
        "free-block": get_scenario("free-block").config.replace(cell_size=0.125, yield_stress=2.0e3),
        # the paper's plastic beam with the clamp removed (256 points), ramped gravity
        "cantilever-plastic, support free": get_scenario("cantilever-plastic").config.replace(
            support=Support.FREE),
    }
    if quick:
        del cases["cantilever-plastic, support free"]
    out = {"steps": steps, "results": []}
    for case, cfg in cases.items():
        for basis in BASES:
            for path in ("fused",) if quick or case != "free-block" else ("fused", "scatter"):
                solver = build_solver(cfg, parse_method(basis), path=KernelPath(path))
                x0 = solver.state.x_p.to_numpy()
                ref = from_config(basis, cfg, solver)
                # a sheared, non-uniform initial velocity (m/s), so that the points strain and yield
                v0 = np.stack([1.0 + 0.8 * np.sin(2.0 * x0[:, 1]),
                               -0.5 + 0.6 * np.cos(3.0 * x0[:, 0])], axis=1)
                solver.state.v_p.from_numpy(v0)
                ref.v.from_numpy(v0)
                solver.advance(steps)
                for _ in range(steps):
                    ref.step()
                ti.sync()
                org = np.array(grid_spec(cfg).origin)
                xs, xr = solver.state.x_p.to_numpy(), ref.x.to_numpy() + org
                vs, vr = solver.state.v_p.to_numpy(), ref.v.to_numpy()
                ss, sr = solver.state.sigma_p.to_numpy(), ref.s.to_numpy()
                out["results"].append({
                    "case": case, "basis": basis, "path": path, "n_points": len(xs),
                    "max_displacement_m": float(np.abs(xs - x0).max()),
                    "max_dx_m": float(np.abs(xs - xr).max()),
                    "max_v_mps": float(np.abs(vs).max()), "max_dv_mps": float(np.abs(vs - vr).max()),
                    "max_stress_pa": float(np.abs(ss).max()), "max_dstress_pa": float(np.abs(ss - sr).max()),
                    "yielding_fraction": float(solver.state.yield_p.to_numpy().mean())})
    return out


def worker_paper(threads: int, repeats: int, precision: str, methods: list[str]) -> dict:
    """Stepping time of the paper's problem per method: build and compile once, then
    ``repeats`` times restore the initial state and time advance(total_steps) + sync."""
    ti = _init(threads, precision)
    from taichi_mpm import AXES, build_solver, get_scenario, parse_method
    from taichi_mpm.measures.diagnostics import stress_extremes

    out = {"precision": precision, "results": []}
    cfg = get_scenario("cantilever-plastic").config
    for label in methods:
        try:
            method = parse_method(label)
            solver = build_solver(cfg, method)
        except ValueError as exc:  # a combination the package refuses (MethodError, ConfigError)
            axes = {name: axis.default.label for name, axis in AXES.items()}
            for part in label.split("+"):
                axes.update({name: part for name, axis in AXES.items() if part in axis.labels()})
            out["results"].append({"method": label, "axes": axes, "refused": str(exc)})
            continue
        start = time.perf_counter()
        solver.compile()
        compile_s = time.perf_counter() - start
        initial = solver.snapshot()
        times = []
        for _ in range(repeats):
            solver.restore(initial)
            start = time.perf_counter()
            solver.advance(cfg.total_steps)
            solver.sync()
            times.append(time.perf_counter() - start)
        snap = solver.snapshot()
        out["results"].append({"method": label, "axes": method.axes(), "steps": cfg.total_steps,
                               "simulated_s": cfg.t_end, "times_s": times, "compile_s": compile_s,
                               "tip_deflection": solver.measure().probe,
                               "stress_extremes": stress_extremes(snap),
                               "kernel_path": solver.path.value})
    return out


def worker_frames(n_frames: int) -> dict:
    _init(1)
    from taichi_mpm import build_solver, get_scenario, parse_method
    from taichi_mpm.io.render import write_frames

    cfg = get_scenario("cantilever-plastic").config
    solver = build_solver(cfg, parse_method("selective"))
    snaps = []
    for _ in range(n_frames):
        solver.advance(cfg.total_steps // n_frames)
        snaps.append(solver.snapshot())
    with tempfile.TemporaryDirectory() as tmp:
        write_frames(snaps[:2], Path(tmp) / "warm", "warm-up", 0.25)  # fonts, caches
        start = time.perf_counter()
        written = write_frames(snaps, Path(tmp) / "frames", "selective, cantilever-plastic", 0.25)
        elapsed = time.perf_counter() - start
    return {"frames": len(written), "seconds": elapsed, "frames_per_s": len(written) / elapsed}


def _rss_bytes() -> int:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def worker_memory(cells: int) -> dict:
    ti = _init(1)
    from taichi_mpm import build_solver

    cfg = beam_config(cells)
    before = _rss_bytes()
    solver = build_solver(cfg)
    solver.advance(1)
    ti.sync()
    after = _rss_bytes()
    return {"n_points": solver.state.n_points, "peak_rss_growth_bytes": after - before,
            "bytes_per_point": (after - before) / solver.state.n_points}


def worker_bandwidth(threads: int, repeats: int) -> dict:
    ti = _init(threads)
    n = 1 << 25  # 32 M doubles per array, 256 MiB each: far beyond the caches
    a, b, c = (ti.field(ti.f64, n) for _ in range(3))

    @ti.kernel
    def fill():
        for i in range(n):
            a[i] = 1.0
            b[i] = 2.0

    @ti.kernel
    def triad(s: ti.f64):
        for i in range(n):
            c[i] = a[i] + s * b[i]

    fill()
    triad(3.0)
    ti.sync()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        triad(3.0)
        ti.sync()
        times.append(time.perf_counter() - start)
    return {"threads": threads, "bytes_per_pass": 3 * 8 * n, "times_s": times,
            "gb_per_s": [3 * 8 * n / t / 1e9 for t in times]}


WORKERS = {"throughput": worker_throughput, "verify": worker_verify, "paper": worker_paper,
           "frames": worker_frames, "memory": worker_memory, "bandwidth": worker_bandwidth}


# ------------------------------------------------------------------------ orchestration
def run_worker(task: str, **kwargs) -> dict:
    """Run one worker in a fresh process and return its JSON."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", task,
           "--kwargs", json.dumps(kwargs)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env=_env())
    if proc.returncode != 0:
        raise RuntimeError(f"worker {task} {kwargs} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _env(**extra: str) -> dict:
    """The environment of the workers: this checkout's taichi_mpm first on the path."""
    path = os.environ.get("PYTHONPATH")
    return dict(os.environ, PYTHONPATH=str(ROOT) + (os.pathsep + path if path else ""), **extra)


def whole_process(argv: list[str], cache_dir: str, repeats: int) -> list[float]:
    """Wall time of ``taichi-mpm argv`` as a fresh process, with the given offline cache."""
    env = _env(TI_OFFLINE_CACHE_FILE_PATH=cache_dir)
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "taichi_mpm", *argv, "--out", f"{tmp}/o", "-q"],
                           env=env, check=True, capture_output=True)
            times.append(time.perf_counter() - start)
    return times


def med(values: list[float]) -> float:
    return statistics.median(values)


def spread(values: list[float], fmt: str = "{:.3g}") -> str:
    return f"{fmt.format(min(values))}-{fmt.format(max(values))}"


def machine() -> dict:
    import taichi as ti

    info = {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "python": platform.python_version(),
            "taichi": ".".join(map(str, ti.__version__)), "arch": "cpu (x64 LLVM)",
            "loadavg_at_start": os.getloadavg()}
    if os.environ.get("TAICHI_MPM_BENCH_SOURCE"):  # e.g. a `git archive` export of a commit
        info["commit"] = os.environ["TAICHI_MPM_BENCH_SOURCE"]
        return info
    try:  # which package was measured: the commit and whether the tree had local changes
        git = ["git", "-C", str(ROOT)]
        info["commit"] = subprocess.run(git + ["rev-parse", "--short", "HEAD"], capture_output=True,
                                        text=True, check=True).stdout.strip()
        dirty = subprocess.run(git + ["status", "--porcelain", "--", "taichi_mpm"], capture_output=True,
                               text=True, check=True).stdout.strip()
        info["package_changes"] = dirty.splitlines()
    except (OSError, subprocess.CalledProcessError):
        pass
    return info


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--out", type=Path, default=HERE / "results", help="output folder")
    parser.add_argument("--quick", action="store_true", help="small sizes, few repeats")
    parser.add_argument("--replot", action="store_true",
                        help="redraw scaling.png and bench.md from an existing bench.json")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--kwargs", default="{}", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(WORKERS[args.worker](**json.loads(args.kwargs))))
        return 0

    if args.replot:
        result = json.loads((args.out / "bench.json").read_text())
        (args.out / "bench.md").write_text(markdown(result))
        scaling_plot(result, args.out / "scaling.png")
        return 0
    quick = args.quick
    repeats = 1 if quick else 3
    cells_list = QUICK_CELLS if quick else FULL_CELLS
    target_s = 0.05 if quick else 0.3
    args.out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    result: dict = {"machine": machine(), "quick": quick, "command": " ".join(sys.argv)}

    def log(msg: str) -> None:
        print(f"[{time.perf_counter() - t_start:6.0f} s] {msg}", file=sys.stderr, flush=True)

    log("reference check ...")
    result["verify"] = run_worker("verify", steps=100 if quick else 400, quick=quick)
    log("throughput ...")
    result["throughput"] = []
    for basis in BASES:
        for cells in cells_list:
            paths = list(PATHS)
            log(f"  1 thread, {basis}, N={16 * cells * cells}")
            result["throughput"].append(run_worker("throughput", threads=1, cells=cells, basis=basis,
                                                   paths=paths, repeats=3, target_s=target_s))
    for basis in BASES:
        if quick and basis != "linear":
            continue
        cells = cells_list[0]
        log(f"  2 threads, {basis}, N={16 * cells * cells}")
        result["throughput"].append(run_worker("throughput", threads=2, cells=cells, basis=basis,
                                               paths=list(PATHS), repeats=3, target_s=target_s))
    log("paper problem ...")
    methods = paper_methods(quick)
    result["paper"] = {"precision": "f64", "results": []}
    for basis in BASES:  # one worker per basis
        chunk = [m for m in methods if m.split("+")[0] == basis]
        result["paper"]["results"] += run_worker("paper", threads=1, repeats=repeats, precision="f64",
                                                 methods=chunk)["results"]
    linear_rules = [f"linear+{r}" for r in SCHEMES]
    if not quick:
        result["paper_f32"] = run_worker("paper", threads=1, repeats=1, precision="f32",
                                         methods=linear_rules)
    log("bandwidth ...")
    result["bandwidth"] = [run_worker("bandwidth", threads=t, repeats=3) for t in (1, 2)]
    log("startup ...")
    run_args = ["run", "cantilever-elastic", "--no-frames"]
    cmp_args = ["compare", "cantilever-plastic", "--schemes", "standard,selective", "--no-frames"]
    cold = []
    for _ in range(1 if quick else 3):
        with tempfile.TemporaryDirectory() as cache:
            cold += whole_process(run_args, cache, 1)
    with tempfile.TemporaryDirectory() as cache:
        whole_process(run_args + ["--scheme", "standard"], cache, 1)
        whole_process(cmp_args, cache, 1)
        warm = whole_process(run_args, cache, 1 if quick else 3)
        warm_cmp = whole_process(cmp_args, cache, 1 if quick else 3)
    result["startup"] = {"run_cold_s": cold, "run_warm_s": warm, "compare_plastic_warm_s": warm_cmp}
    log("frames ...")
    result["frames"] = run_worker("frames", n_frames=10 if quick else 30)
    log("memory ...")
    result["memory"] = run_worker("memory", cells=64 if quick else 256)
    result["wall_s"] = time.perf_counter() - t_start
    result["machine"]["loadavg_at_end"] = os.getloadavg()
    log("done")

    (args.out / "bench.json").write_text(json.dumps(result, indent=2) + "\n")
    (args.out / "bench.md").write_text(markdown(result))
    scaling_plot(result, args.out / "scaling.png")
    print(markdown(result))
    return 0


def _mups(values: list[float]) -> list[float]:
    return [v / 1e6 for v in values]


def _rec(block: dict) -> str:
    """The fastest package path of a throughput block (by median)."""
    return max(block["paths"], key=lambda p: med(block["paths"][p]["updates_per_s"]))


def markdown(r: dict) -> str:
    m = r["machine"]
    changes = m.get("package_changes")
    lines = ["# Benchmark results", "",
             f"Machine: {m['processor']}, {m['cpus']} CPUs, {m['platform']}; Python {m['python']}, "
             f"Taichi {m['taichi']}, {m['arch']}. Package: commit {m.get('commit', '?')}"
             + (f" with local changes ({'; '.join(changes)})" if changes else "")
             + f". Command: `{r['command']}`" + (f", {r['wall_s'] / 60:.1f} min" if "wall_s" in r else "")
             + (f"; load average (1, 5, 15 min) {', '.join(f'{x:.2f}' for x in m['loadavg_at_start'])} at the "
                f"start, {', '.join(f'{x:.2f}' for x in m['loadavg_at_end'])} at the end"
                if "loadavg_at_end" in m else "") + ".", ""]

    v = r["verify"]
    lines += [f"## Atomic-add references against the package ({v['steps']} steps, f64, 1 thread)", "",
              "`reference_bases.py` (mpm88-style, interior weights, no walls) against "
              "`build_solver(cfg, Method(basis=...))`. free-block: h = 0.125 m, yield 2 kPa, "
              "initial velocity (1 + 0.8 sin 2y, -0.5 + 0.6 cos 3x) m/s; cantilever: the paper's "
              "plastic beam with `support=free` (ramped gravity), the same initial velocity. Relative "
              "differences: the largest difference over the largest value (all points, all components).", "",
              "| problem | basis | package path | points | max displacement (m) | max position diff. (m) "
              "| velocity diff. (rel.) | max stress (Pa) | stress diff. (rel.) | yielding now |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for row in v["results"]:
        lines.append(f"| {row['case']} | {row['basis']} | {row['path']} | {row['n_points']} | "
                     f"{row['max_displacement_m']:.3g} | {row['max_dx_m']:.2e} | "
                     f"{row['max_dv_mps'] / row['max_v_mps']:.2e} | {row['max_stress_pa']:.4g} | "
                     f"{row['max_dstress_pa'] / row['max_stress_pa']:.2e} | "
                     f"{100 * row['yielding_fraction']:.0f} % |")

    one = [b for b in r["throughput"] if b["threads"] == 1]
    two = [b for b in r["throughput"] if b["threads"] == 2]
    lines += ["", "## Throughput, 1 thread (million point-updates per second; median, min-max over 3 repeats)", "",
              "Plastic cantilever scaled up (h = 0.5 m, 2x2 points per cell, N = 16 n^2), MUSL, FLIP, "
              "standard integration, f64. `fused`: serial multi-step kernel; `scatter`: one launch "
              "per step, atomic adds; `coloured`: binned by stencil, S x S colours, no float "
              "atomics; `private`: a grid per thread, gathered; reference: `reference_bases.py`, "
              "same worker. Ratios against the reference. Default path: the package's measured "
              "choice (problems/kernel_paths.py).", "",
              "| basis | points | fused | scatter | coloured | private | reference | default path | default / ref. "
              "| fastest path | fastest / ref. |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for b in one:
        cells = []
        for p in PATHS:
            if p in b["paths"]:
                u = _mups(b["paths"][p]["updates_per_s"])
                cells.append(f"{med(u):.2f} ({spread(u)})")
            else:
                cells.append("-")
        ru = _mups(b["reference"]["updates_per_s"])
        d = b["default_path"]
        best = _rec(b)
        rmed = med(ru)
        dcell = f"{med(b['paths'][d]['updates_per_s']) / 1e6 / rmed:.2f}" if d in b["paths"] else "-"
        lines.append(f"| {b['basis']} | {b['n_points']} | " + " | ".join(cells)
                     + f" | {rmed:.2f} ({spread(ru)}) | {d} | {dcell} | {best} | "
                     f"{med(b['paths'][best]['updates_per_s']) / 1e6 / rmed:.2f} |")
    if two:
        lines += ["", "## Throughput, 2 threads (the second vCPU is shared: read the spreads)", "",
                  "| basis | points | " + " | ".join(PATHS) + " | reference | default path | default / ref. "
                  "| fastest path | fastest / ref. |",
                  "|" + "---|" * (len(PATHS) + 7)]
        for b in two:
            cells = []
            for p in PATHS:
                if p not in b["paths"]:
                    cells.append("-")
                    continue
                u = _mups(b["paths"][p]["updates_per_s"])
                cells.append(f"{med(u):.2f} ({spread(u)})")
            ru = _mups(b["reference"]["updates_per_s"])
            d, best, rmed = b["default_path"], _rec(b), med(ru)
            lines.append(f"| {b['basis']} | {b['n_points']} | " + " | ".join(cells)
                         + f" | {rmed:.2f} ({spread(ru)}) | {d} | "
                         f"{med(b['paths'][d]['updates_per_s']) / 1e6 / rmed:.2f} | {best} | "
                         f"{med(b['paths'][best]['updates_per_s']) / 1e6 / rmed:.2f} |")
    lines += ["", "## Compile times of the throughput kernels (s, first launch in a worker, "
              "warm or cold offline cache as found)", "",
              "| threads | basis | points | " + " | ".join(PATHS) + " | reference (compile + 1 step) |",
              "|" + "---|" * (len(PATHS) + 4)]
    for b in r["throughput"]:
        cells = [f"{b['paths'][p]['compile_s']:.1f}" if p in b["paths"] else "-" for p in PATHS]
        lines.append(f"| {b['threads']} | {b['basis']} | {b['n_points']} | " + " | ".join(cells)
                     + f" | {b['reference']['compile_and_step_s']:.1f} |")

    lines += ["", "## The paper's problem (cantilever-plastic, 256 points, 8000 steps to t = 1 s, f64, 1 thread)", "",
              f"Time of `solver.advance(cfg.total_steps); solver.sync()` after `solver.compile()`, median "
              f"of the repeats (target <= {PAPER_TARGET_S} s); compile: `solver.compile()` in the worker.", "",
              "| method | basis | update | transfer | integration | path | stepping time (s) | spread "
              "| faster than real time | compile (s) | tip deflection (m) |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in r["paper"]["results"]:
        a = row["axes"]
        if "refused" in row:
            lines.append(f"| {row['method']} | {a['basis']} | {a['update']} | {a['transfer']} | "
                         f"{a['integration']} | refused: {row['refused']} | - | - | - | - | - |")
            continue
        t = med(row["times_s"])
        flag = "" if t <= PAPER_TARGET_S else " (over target)"
        lines.append(f"| {row['method']} | {a['basis']} | {a['update']} | {a['transfer']} | "
                     f"{a['integration']} | {row['kernel_path']} | {t:.3f}{flag} | {spread(row['times_s'])} | "
                     f"{row['simulated_s'] / t:.1f}x | {row['compile_s']:.1f} | {row['tip_deflection']:.5g} |")
    if "paper_f32" in r:
        lines += ["", "## f32 against f64 on the paper's problem (linear basis)", "",
                  "| method | tip f64 (m) | tip f32 (m) | rel. diff. | sxx max f64 (Pa) | sxx max f32 (Pa) | rel. diff. |",
                  "|---|---|---|---|---|---|---|"]
        f64 = {row["method"]: row for row in r["paper"]["results"]}
        for b in r["paper_f32"]["results"]:
            a = f64[b["method"]]
            s64, s32 = a["stress_extremes"]["sxx"][1], b["stress_extremes"]["sxx"][1]
            lines.append(f"| {a['method']} | {a['tip_deflection']:.6g} | {b['tip_deflection']:.6g} | "
                         f"{abs(b['tip_deflection'] / a['tip_deflection'] - 1):.2e} | {s64:.6g} | {s32:.6g} | "
                         f"{abs(s32 / s64 - 1):.2e} |")
    bw = {b["threads"]: b for b in r["bandwidth"]}
    bw1 = med(bw[1]["gb_per_s"])
    lines += ["", "## Memory bandwidth and the ceiling it sets", "",
              f"Triad kernel (3 x 256 MiB, f64): {bw1:.2f} GB/s on 1 thread "
              f"(spread {spread(bw[1]['gb_per_s'])}), {med(bw[2]['gb_per_s']):.2f} GB/s on 2 "
              f"(spread {spread(bw[2]['gb_per_s'])}).",
              f"One linear MUSL step streams about {MUSL_BYTES_PER_POINT_UPDATE} bytes per point-update "
              f"(counted from the kernels' field accesses), so the single-thread ceiling is about "
              f"{bw1 * 1e9 / MUSL_BYTES_PER_POINT_UPDATE / 1e6:.1f} million point-updates per second."]
    s = r["startup"]
    lines += ["", "## Startup and whole-process times (s; median, spread)", "",
              "| what | median | spread |", "|---|---|---|",
              f"| `taichi-mpm run cantilever-elastic --no-frames`, cold cache | {med(s['run_cold_s']):.2f} | {spread(s['run_cold_s'])} |",
              f"| same, warm cache | {med(s['run_warm_s']):.2f} | {spread(s['run_warm_s'])} |",
              f"| `taichi-mpm compare cantilever-plastic --schemes standard,selective --no-frames`, warm | "
              f"{med(s['compare_plastic_warm_s']):.2f} | {spread(s['compare_plastic_warm_s'])} |"]
    f = r["frames"]
    mem = r["memory"]
    lines += ["", "## Frames and memory", "",
              f"PNG frames (paper problem, 3 fields): {f['frames']} in {f['seconds']:.2f} s = "
              f"{f['frames_per_s']:.1f} frames per second.",
              f"Peak memory growth building and stepping {mem['n_points']} points: "
              f"{mem['peak_rss_growth_bytes'] / 2**20:.0f} MiB = {mem['bytes_per_point']:.0f} bytes per point.", ""]
    return "\n".join(lines)


def scaling_plot(r: dict, path: Path) -> None:
    """Grouped bars: throughput per basis, point count and thread count, every path and the
    reference."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = [(b["threads"], b["n_points"]) for b in r["throughput"]]
    groups = sorted(set(groups))
    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 4.2), layout="constrained",
                             dpi=110, squeeze=False, sharey=True)
    colours = {"fused": "tab:blue", "scatter": "tab:green", "coloured": "tab:orange", "private": "tab:red",
               "reference": "tab:gray"}
    width = 0.16
    for ax, (threads, npts) in zip(axes[0], groups):
        blocks = {b["basis"]: b for b in r["throughput"] if (b["threads"], b["n_points"]) == (threads, npts)}
        names = [b for b in BASES if b in blocks]
        for k, series in enumerate((*PATHS, "reference")):
            xs, ys, lo, hi = [], [], [], []
            for i, basis in enumerate(names):
                b = blocks[basis]
                rec = b["reference"] if series == "reference" else b["paths"].get(series)
                if rec is None:
                    continue
                u = _mups(rec["updates_per_s"])
                xs.append(i + (k - 2) * width)
                ys.append(med(u))
                lo.append(med(u) - min(u))
                hi.append(max(u) - med(u))
            ax.bar(xs, ys, width, yerr=[lo, hi], color=colours[series], label=series, capsize=2)
        ax.set_xticks(range(len(names)), names)
        ax.set_title(f"{npts:,} points, {threads} thread{'s' if threads > 1 else ''}", fontsize=10)
        ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("million point-updates per second")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"MUSL/FLIP/standard throughput per basis, plastic cantilever, f64, "
                 f"Taichi {r['machine']['taichi']} CPU", fontsize=10)
    fig.savefig(path)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
