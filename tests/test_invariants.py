"""Invariants of the discrete method: the kernel paths agree, momentum is conserved.

The invariants of every method combination on the free block are in test_methods.py."""
import numpy as np
import pytest

from taichi_mpm import build_solver, get_scenario, parse_method
from taichi_mpm.engine.solver import KernelPath

FREE = get_scenario("free-block").config  # no supports, no gravity, uniform velocity (1, -0.5)
# with -m slow: every basis, update order and transfer at least once, and the centre-reading rules
# one in the default run (bspline2, USF, APIC); the others compile longest (bspline3: 32 s on
# this machine) and run under -m slow
PATH_METHODS = [pytest.param("musl-unremapped+blend+selective-bbar", marks=pytest.mark.slow),
                pytest.param("gimp+selective-consistent", marks=pytest.mark.slow),
                "bspline2+usf+apic",
                pytest.param("bspline3+usl+pic+selective", marks=pytest.mark.slow)]


@pytest.mark.parametrize("path", list(KernelPath), ids=lambda p: p.value)
def test_momentum_and_mass_conserved_on_every_path(path):
    solver = build_solver(FREE, parse_method("selective-consistent"), path=path)
    snap = solver.snapshot()
    rng = np.random.default_rng(4)
    v = rng.normal(size=snap.v.shape)  # a non-uniform velocity field: the body deforms
    solver.state.v_p.from_numpy(v)
    p0 = (snap.mass[:, None] * v).sum(0)
    solver.advance(200)
    after = solver.snapshot()
    assert np.abs(after.stress).max() > 1e3  # it really deformed
    p1 = (after.mass[:, None] * after.v).sum(0)
    # internal forces sum to zero node by node (sum_i G_ip = sum_i G_ic = 0): round-off only
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12 * np.abs(snap.mass).sum())
    np.testing.assert_array_equal(after.mass, snap.mass)
    nodal_mass = solver.state.m_i.to_numpy().sum()
    np.testing.assert_allclose(nodal_mass, snap.mass.sum(), rtol=1e-13)


@pytest.mark.parametrize("method", PATH_METHODS)
def test_kernel_paths_agree(method):
    # a lower yield stress (0.6 kPa) makes the beam yield within the 800 steps (t = 0.1 s, a
    # fifth of the load; PIC lags most: Mises 930 Pa there), so the return mapping is exercised
    cfg = get_scenario("cantilever-plastic").config.replace(yield_stress=600.0)
    solvers = {path: build_solver(cfg, parse_method(method), path=path) for path in KernelPath}
    for s in solvers.values():
        s.advance(800)
    a = solvers[KernelPath.FUSED].snapshot()
    assert a.plastic_strain.max() > 0.0  # it yielded
    for path in (KernelPath.SCATTER, KernelPath.COLOURED, KernelPath.PRIVATE):
        b = solvers[path].snapshot()
        # same arithmetic, different order of the nodal sums: round-off relative to the scale
        scale = np.abs(a.stress).max()
        np.testing.assert_allclose(b.stress, a.stress, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-10 * np.abs(a.v).max())
        np.testing.assert_allclose(b.affine, a.affine, rtol=0,
                                   atol=1e-10 * max(np.abs(a.affine).max(), 1e-300))
