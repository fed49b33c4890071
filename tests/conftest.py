"""Shared fixtures: one ``ti.init`` (CPU, f64) for the whole session."""
import pytest
import taichi as ti

from taichi_mpm.cli import init_taichi


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    """Initialise Taichi once; every solver is built after this and dies with the session.
    Kernels are compiled without Taichi's advanced IR optimisation (about twice as fast to
    compile; results differ from the optimised build in round-off only)."""
    init_taichi("cpu", "f64", fast_compile=True)
    yield ti
