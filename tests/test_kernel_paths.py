"""The kernel path: forced with --path (every command that runs cases, every Dask worker),
otherwise chosen by a measured calibration cached on disk (problems/kernel_paths.py)."""
import json
import time
from types import SimpleNamespace

import pytest

from taichi_mpm import build_solver, get_scenario
from taichi_mpm.cli import build_parser, main
from taichi_mpm.engine.solver import KernelPath
from taichi_mpm.method import Method, parse_method
from taichi_mpm.parallel import Runtime
from taichi_mpm.problems import kernel_paths
from taichi_mpm.problems.registry import calibration_config


@pytest.fixture(autouse=True)
def auto_path():
    kernel_paths.force_path(None)
    kernel_paths._memory.clear()
    yield
    kernel_paths.force_path(None)
    kernel_paths._memory.clear()


@pytest.fixture
def calibrating(monkeypatch, tmp_path):
    """A calibration on two threads from the first point on, cached in tmp_path; the builder
    counts its builds."""
    monkeypatch.setenv("TAICHI_MPM_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(kernel_paths, "CALIBRATE_MIN_POINTS", 0)
    monkeypatch.setattr(kernel_paths, "threads", lambda: 2)
    monkeypatch.setattr(kernel_paths, "TARGET_S", 0.005)
    built = []

    def build(n, path):
        built.append(path)
        return build_solver(calibration_config(n, parse_method("linear")), Method(), path)

    return built, build, tmp_path / kernel_paths.FILE


class FakeSolver:
    """Steps that take a known time: private twice as fast as the others."""

    def __init__(self, path):
        self.path = path
        self.state = SimpleNamespace(n_points=1000)
        self.per_step = 1e-4 if path is KernelPath.PRIVATE else 2e-4

    def compile(self):
        pass

    def advance(self, n):
        time.sleep(n * self.per_step)

    def sync(self):
        pass


@pytest.fixture
def fake(calibrating):
    built, _, cache = calibrating

    def build(n, path):
        built.append(path)
        return FakeSolver(path)

    return built, build, cache


def test_the_papers_problem_runs_fused_without_a_calibration():
    solver = build_solver(get_scenario("cantilever-plastic").config, parse_method("selective"))
    assert solver.path is KernelPath.FUSED  # 256 points: below CALIBRATE_MIN_POINTS


def test_calibration_measures_every_candidate_once_and_caches_the_fastest(calibrating):
    built, build, cache = calibrating
    chosen = kernel_paths.choose("linear", 300, build)
    assert sorted(p.value for p in built) == sorted(p.value for p in kernel_paths.CANDIDATES)
    data = json.loads(cache.read_text())
    (key, entry), = data["paths"].items()
    assert key == kernel_paths.cache_key("linear", 300) and "/2t/" in key and key.endswith("/1024")
    rates = entry["point_updates_per_s"]
    assert set(rates) == {p.value for p in kernel_paths.CANDIDATES} and min(rates.values()) > 0
    assert chosen.value == entry["path"] == max(rates, key=rates.get)
    # another process (the memory emptied) reads the disk, in the same size class: no rebuild
    kernel_paths._memory.clear()
    built.clear()
    assert kernel_paths.choose("linear", 1000, build) is chosen and built == []
    # another size class or basis is measured afresh
    kernel_paths.choose("linear", 1100, build)
    assert len(built) == len(kernel_paths.CANDIDATES)


def test_the_fastest_candidate_is_chosen(fake):
    built, build, cache = fake
    assert kernel_paths.choose("bspline2", 300, build) is KernelPath.PRIVATE
    rates = json.loads(cache.read_text())["paths"][kernel_paths.cache_key("bspline2", 300)]["point_updates_per_s"]
    # 1000 points per 1e-4 s: 1e7 point-updates/s at most (sleep only ever overshoots)
    assert 5e6 < rates["private"] <= 1e7 and 2.5e6 < rates["fused"] <= 5e6


def test_a_corrupt_cache_is_measured_again_and_rewritten(fake, caplog):
    built, build, cache = fake
    cache.write_text("{not json")
    chosen = kernel_paths.choose("linear", 300, build)
    assert len(built) == len(kernel_paths.CANDIDATES)
    assert "unreadable" in caplog.text
    assert json.loads(cache.read_text())["paths"][kernel_paths.cache_key("linear", 300)]["path"] == chosen.value


def test_an_unwritable_cache_folder_costs_only_the_measurement(fake, monkeypatch, tmp_path):
    built, build, _ = fake
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("TAICHI_MPM_CACHE_DIR", str(blocker / "sub"))  # a folder under a file
    assert kernel_paths.choose("linear", 300, build) in kernel_paths.CANDIDATES


def test_a_forced_path_wins_over_the_calibration(calibrating):
    built, build, cache = calibrating
    kernel_paths.force_path("coloured")
    assert kernel_paths.choose("linear", 300, build) is KernelPath.COLOURED
    assert built == [] and not cache.exists()


@pytest.mark.parametrize("command", ["run", "compare", "study", "sweep", "resume"])
def test_path_is_a_flag_of_every_command_that_runs_cases(command):
    argv = {"run": ["run", "cantilever-elastic", "--out", "o"],
            "compare": ["compare", "cantilever-elastic", "--out", "o"],
            "study": ["study", "convergence", "--out", "o"],
            "sweep": ["sweep", "spec.toml", "--out", "o"],
            "resume": ["resume", "o"]}[command]
    assert build_parser().parse_args(argv + ["--path", "private"]).path == "private"
    assert build_parser().parse_args(argv).path == "auto"
    with pytest.raises(SystemExit):
        build_parser().parse_args(argv + ["--path", "gpu"])


def test_run_records_the_forced_path(tmp_path):
    out = tmp_path / "o"
    assert main(["run", "cantilever-elastic", "--no-frames", "-q", "--path", "private",
                 "--set", "t_end=0.05", "--out", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["kernel_path"] == "private"


def test_workers_force_the_callers_path():
    kernel_paths.force_path("scatter")
    runtime = Runtime.current()
    assert runtime.kernel_path == "scatter"
    kernel_paths.force_path(None)
    runtime.ensure(threads=None)  # what a worker does before its first case
    assert kernel_paths.forced_path() is KernelPath.SCATTER
