"""Total-Lagrangian MPM (update ``tlmpm``): every basis and kernel path, rigid motions exact,
momentum conserved, the refusals, and the vortex at the source's 1 rad (docs/tlmpm.md)."""
import math

import numpy as np
import pytest

from taichi_mpm import ConfigError, MethodError, build_solver, get_scenario, parse_method
from taichi_mpm.config import Kinematics, Material
from taichi_mpm.engine.solver import KernelPath
from taichi_mpm.references.mms import neo_hookean_cauchy

# the free block (2 m x 1 m, no supports, no gravity, v = (1, -0.5)) as a neo-Hookean solid
FREE = get_scenario("free-block").config.replace(
    kinematics=Kinematics.FINITE, material=Material.NEO_HOOKEAN, poisson_ratio=0.3)
BASES = ("linear", "gimp", "bspline2", "bspline3")
# every basis on the fused path, the parallel paths with linear (and scatter with bspline2), PIC
# and APIC once: the rest (every basis on every path, every transfer) is slow (the coloured
# kernels of the wide stencils take a minute or more to compile)
CASES = ([(f"{b}+tlmpm", KernelPath.FUSED) for b in BASES]
         + [("linear+tlmpm", KernelPath.SCATTER), ("linear+tlmpm", KernelPath.COLOURED),
            ("bspline2+tlmpm", KernelPath.SCATTER)]
         + [("tlmpm+pic", KernelPath.FUSED), ("bspline3+tlmpm+apic", KernelPath.FUSED)])
SLOW_CASES = [c for c in [(f"{b}+tlmpm", p) for b in BASES for p in KernelPath]
              + [(f"{b}+tlmpm+{t}", p) for b in BASES for t in ("pic", "blend", "apic")
                 for p in KernelPath if not (t == "apic" and b in ("linear", "gimp"))]
              if c not in CASES]


def _rotation(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def _set_state(snap, F, v):
    """The snapshot set to deformation gradients F (N, 2, 2) with positions F (x0 - c) + c
    about the body's centroid c, the neo-Hookean stress of F, volume J V0, velocities v."""
    out = snap
    c = snap.x0.mean(axis=0)
    out.x[:] = c + np.einsum("nij,nj->ni", F, snap.x0 - c)
    out.deformation_gradient[:] = F.reshape(-1, 4)
    out.stress[:] = np.stack(neo_hookean_cauchy(np, F[:, 0, 0], F[:, 0, 1], F[:, 1, 0], F[:, 1, 1],
                                                FREE.shear_modulus, FREE.lame_lambda), axis=1)
    out.volume[:] = snap.volume * np.linalg.det(F)
    out.v[:] = v
    return out


@pytest.mark.parametrize("label, path", CASES, ids=lambda c: getattr(c, "value", c))
def test_tlmpm_translates_rigidly_and_conserves_momentum(label, path):
    solver = build_solver(FREE, parse_method(label), path=path)
    start = solver.snapshot()
    solver.advance(FREE.total_steps)
    snap = solver.snapshot()
    # uniform v_p: uniform nodal velocities, sum_i v (x) G0_ip = 0, F = I, no stress (round-off)
    assert np.abs(snap.stress).max() < 1e-6
    np.testing.assert_allclose(snap.deformation_gradient, np.tile([1.0, 0, 0, 1.0], (len(snap.x), 1)),
                               rtol=0, atol=1e-13)
    v = np.array([FREE.initial_velocity_x, FREE.initial_velocity_y])
    np.testing.assert_allclose(snap.x, snap.x0 + v * solver.time, rtol=0, atol=1e-12)
    # a deforming start (smooth shear and stretch plus noise): linear momentum stays, since
    # sum_i G0_ip = 0 makes the internal forces of each point sum to zero
    rng = np.random.default_rng(4)
    x, y = start.x0.T
    start.v[:] = (np.stack([np.sin(np.pi * y / FREE.height), 0.5 * np.cos(np.pi * x / FREE.length)], 1)
                  + 0.1 * rng.normal(size=start.v.shape))
    solver.restore(start)
    p0 = (start.mass[:, None] * start.v).sum(0)
    solver.advance(200)
    after = solver.snapshot()
    assert np.abs(after.v - start.v).max() > 0.1 and np.abs(after.stress).max() > 1e-3
    # it really deformed: a rigid motion keeps |J - 1| at round-off (1e-15); PIC damps most
    # (measured 5e-7 left on linear)
    assert np.abs(after.jacobian - 1).max() > 1e-9
    p1 = (after.mass[:, None] * after.v).sum(0)
    np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-12 * start.mass.sum())


@pytest.mark.slow
@pytest.mark.parametrize("label, path", SLOW_CASES, ids=lambda c: getattr(c, "value", c))
def test_tlmpm_every_basis_transfer_and_path(label, path):
    test_tlmpm_translates_rigidly_and_conserves_momentum(label, path)


@pytest.mark.parametrize("label", ["tlmpm", pytest.param("bspline2+tlmpm+apic",
                                                         marks=pytest.mark.slow)])
def test_tlmpm_kernel_paths_agree(label):
    solvers = {p: build_solver(FREE, parse_method(label), path=p) for p in KernelPath}
    v0 = None
    for s in solvers.values():
        snap = s.snapshot()
        if v0 is None:
            v0 = np.random.default_rng(7).normal(size=snap.v.shape)
        snap.v[:] = v0
        s.restore(snap)
        s.advance(300)
    a = solvers[KernelPath.FUSED].snapshot()
    assert np.abs(a.jacobian - 1).max() > 1e-5  # it deformed (APIC filters the noise most)
    for p in (KernelPath.SCATTER, KernelPath.COLOURED, KernelPath.PRIVATE):
        b = solvers[p].snapshot()
        # the same arithmetic, nodal sums in another order: round-off relative to the scales
        np.testing.assert_allclose(b.stress, a.stress, rtol=0, atol=1e-9 * np.abs(a.stress).max())
        np.testing.assert_allclose(b.deformation_gradient, a.deformation_gradient, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.x, a.x, rtol=0, atol=1e-12)


@pytest.mark.parametrize("label", ["tlmpm", pytest.param("bspline2+tlmpm+apic", marks=pytest.mark.slow)])
def test_tlmpm_is_exactly_objective_under_a_large_rotation(label):
    # A state (F, v) and the same state turned rigidly by R = 1 rad (R F, R v, R x): the
    # total-Lagrangian equations are equivariant (P(R F) = R P(F), the grid is the reference
    # one), so the two runs stay rotated copies to round-off for any number of steps. (An
    # updated-Lagrangian step is not: its grid does not turn with the body.)
    method = parse_method(label)
    a, b = build_solver(FREE, method), build_solver(FREE, method)
    snap = a.snapshot()
    X, Y = snap.x0.T
    n = len(X)
    U = np.empty((n, 2, 2))
    U[:, 0, 0] = 1.0 + 0.1 * np.sin(np.pi * X / 2)
    U[:, 0, 1] = 0.05 * np.cos(np.pi * Y)
    U[:, 1, 0] = 0.05 * np.sin(np.pi * X)
    U[:, 1, 1] = 1.0 - 0.08 * np.cos(np.pi * Y)
    v = np.stack([0.2 * np.sin(np.pi * Y), 0.1 * np.cos(np.pi * X / 2)], axis=1)
    R = _rotation(1.0)
    a.restore(_set_state(snap, U, v))
    snap = b.snapshot()
    b.restore(_set_state(snap, np.einsum("ij,njk->nik", R, U), v @ R.T))
    # APIC's affine velocity: zero in both, rotated consistently
    for s in (a, b):
        s.advance(400)
    sa, sb = a.snapshot(), b.snapshot()
    assert np.abs(sa.v - v).max() > 1e-2  # it moved and deformed
    Fa = sa.deformation_gradient.reshape(-1, 2, 2)
    Fb = sb.deformation_gradient.reshape(-1, 2, 2)
    # round-off only: the rotated run does the same arithmetic in another basis (1e-16 per
    # operation, grown over 400 steps: measured 2e-12 of the velocity scale); a grid that does
    # not turn with the body would differ at order one
    def close(got, want):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())
    close(Fb, np.einsum("ij,njk->nik", R, Fa))
    close(sb.v, sa.v @ R.T)
    c = sa.x0.mean(axis=0)
    close(sb.x - c, (sa.x - c) @ R.T)
    close(sb.jacobian, sa.jacobian)
    # a rigid rotation of the undeformed body is stress-free and stays at rest
    c0 = build_solver(FREE, method)
    snap = c0.snapshot()
    c0.restore(_set_state(snap, np.tile(R, (n, 1, 1)), np.zeros((n, 2))))
    c0.advance(200)
    s = c0.snapshot()
    # P(R) = mu (R - R^-T) + lambda ln(det R) R^-T: round-off of 1e-16 mu = 4e-10 Pa
    assert np.abs(s.stress).max() < 1e-6
    assert np.abs(s.v).max() < 1e-12


def test_tlmpm_refusals_are_one_line():
    small = FREE.replace(kinematics=Kinematics.SMALL, material=Material.ELASTIC)
    with pytest.raises(ConfigError) as err:
        build_solver(small, parse_method("tlmpm"))
    assert "kinematics = 'finite'" in str(err.value) and "\n" not in str(err.value)
    disks = get_scenario("colliding-disks").config.replace(kinematics=Kinematics.FINITE)
    with pytest.raises(ConfigError) as err:
        build_solver(disks, parse_method("tlmpm"))
    assert "2 bodies" in str(err.value) and "contact" in str(err.value)
    assert "\n" not in str(err.value)
    for rule in ("selective", "selective-consistent", "bbar", "selective-bbar"):
        with pytest.raises(MethodError) as err:
            parse_method(f"tlmpm+{rule}")
        assert "integration 'standard'" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(MethodError):  # APIC on linear/GIMP: refused as for every update
        parse_method("tlmpm+apic")


def test_tlmpm_runs_the_vortex_at_one_radian():
    # the source's peak rotation (1 rad, shear strains up to 7): every updated-Lagrangian basis
    # blows up at t = 0.2-0.7 s (study mms: standard at h = 1/16 at 0.38 s); tlmpm runs to the
    # end at h = 1/16
    from taichi_mpm.studies.exact import run_measured

    config = get_scenario("mms-vortex").config.replace(amplitude=1.0,
        cell_size=1 / 16, grid_margin=3 / 16)
    row, measures = run_measured(config, parse_method("tlmpm"))
    assert row["stable"] and measures is not None
    # measured 0.146 (0.0617 at h = 1/32; 0.157 and 0.065 before the vortex's covered-area
    # seeding, docs/mms-vortex.md): a regression guard with headroom, far below the
    # order-one error of a run that went wrong but stayed finite
    assert measures["displacement_relative_l2"] < 0.25
