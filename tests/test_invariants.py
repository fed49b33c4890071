"""Invariants of the discrete scheme, for every scheme and both kernel paths."""
import numpy as np
import pytest

from taichi_mpm import build_solver, get_scenario
from taichi_mpm.engine.solver import KernelPath
from taichi_mpm.method.integration import INTEGRATIONS, SELECTIVE, SELECTIVE_CONSISTENT, STANDARD

SCHEMES = list(INTEGRATIONS)
FREE = get_scenario("free-block").config  # no supports, no gravity, uniform velocity (1, -0.5)


@pytest.mark.parametrize("scheme", SCHEMES, ids=lambda s: s.label)
def test_rigid_translation_stays_stress_free(scheme):
    solver = build_solver(FREE, scheme)
    solver.advance(FREE.total_steps)
    snap = solver.snapshot()
    # uniform v_p remaps to uniform v_i (partition of unity), whose gradient sums vanish:
    # only round-off of E * dt * |v| / h * 1e-16 per step can appear
    assert np.abs(snap.stress).max() < 1e-6
    expected = snap.x0 + np.array([FREE.initial_velocity_x, FREE.initial_velocity_y]) * solver.time
    np.testing.assert_allclose(snap.x, expected, atol=1e-12)
    np.testing.assert_allclose(snap.volume, FREE.cell_size ** 2 / 4, rtol=1e-12)


@pytest.mark.parametrize("path", list(KernelPath), ids=lambda p: p.value)
@pytest.mark.parametrize("scheme", SCHEMES, ids=lambda s: s.label)
def test_momentum_and_mass_conserved_without_supports_or_load(scheme, path):
    solver = build_solver(FREE, scheme, path=path)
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


@pytest.mark.parametrize("scenario", ["cantilever-elastic", "cantilever-plastic"])
@pytest.mark.parametrize("scheme", SCHEMES, ids=lambda s: s.label)
def test_kernel_paths_agree(scenario, scheme):
    # the plastic run is taken past first yield (t = 0.3 s) so the return mapping is exercised
    cfg = get_scenario(scenario).config
    solvers = {path: build_solver(cfg, scheme, path=path) for path in KernelPath}
    for s in solvers.values():
        s.advance(2400)
    a = solvers[KernelPath.FUSED].snapshot()
    for path in (KernelPath.SCATTER, KernelPath.COLOURED):
        b = solvers[path].snapshot()
        # same arithmetic, different order of the nodal sums: round-off relative to the scale
        scale = np.abs(a.stress).max()
        np.testing.assert_allclose(b.stress, a.stress, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.v, a.v, rtol=0, atol=1e-10 * np.abs(a.v).max())
