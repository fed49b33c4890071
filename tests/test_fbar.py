"""F-bar (integration rules ``fbar`` and ``selective-fbar`` with each basis's published patch,
``fbar-nodal``/``selective-fbar-nodal`` and ``fbar-cell``/``selective-fbar-cell`` with a named
one): the rules and their passes, every basis, update order and kernel path, the plane-stress
refusal, and the locking of Cook's membrane in plane strain near incompressibility
(docs/fbar.md)."""
import dataclasses

import numpy as np
import pytest

from taichi_mpm import AXES, Method, build_solver, get_scenario, parse_method
from taichi_mpm.config import ConfigError, Kinematics
from taichi_mpm.engine.solver import KernelPath, plan
from taichi_mpm.method.integration import (FBAR, FBAR_CELL, FBAR_NODAL, INTEGRATIONS, SELECTIVE_FBAR,
                                           SELECTIVE_FBAR_CELL, SELECTIVE_FBAR_NODAL,
                                           dilatation_patch)
from taichi_mpm.problems.cook import cook_config

from test_methods import FREE, test_every_axis_translates_rigidly_and_conserves_momentum as _rigid

B, U, T = (list(AXES[a]) for a in ("basis", "update", "transfer"))
BEAM = get_scenario("cantilever-elastic").config  # plane strain, nu = 0.3


def test_the_rules_are_registered_and_spelled():
    assert INTEGRATIONS.from_label("fbar") is FBAR
    assert INTEGRATIONS.from_label("selective-fbar") is SELECTIVE_FBAR
    m = parse_method("bspline2+usf+selective-fbar")
    assert (m.basis.label, m.update.label, m.integration.label) == ("bspline2", "usf", "selective-fbar")
    assert SELECTIVE_FBAR.shear_strain_at_centre and SELECTIVE_FBAR.shear_force_at_centre
    assert not FBAR.uses_centre and not FBAR.volumetric_at_centre


def test_fbar_takes_each_basis_published_patch_and_the_named_patches_stay():
    """``fbar`` and ``selective-fbar``: the cell of Coombs et al. (2018) on linear, the nodal
    projection of Zhao et al. (2023) on the smooth bases; ``-nodal`` and ``-cell`` name a patch on
    every basis, so linear with the nodal projection can still be asked for."""
    published = {"linear": "cell", "gimp": "nodes", "bspline2": "nodes", "bspline3": "nodes",
                 "cpgimp": "nodes"}  # cpgimp (merged beside this rule): a GIMP, the smooth-basis patch
    for basis in B:
        for rule in ("fbar", "selective-fbar"):
            m = parse_method(rule if basis.label == "linear" else f"{basis.label}+{rule}")
            assert dilatation_patch(m) == published[basis.label], m.label
        for rule, patch in ((FBAR_NODAL, "nodes"), (SELECTIVE_FBAR_NODAL, "nodes"),
                            (FBAR_CELL, "cell"), (SELECTIVE_FBAR_CELL, "cell")):
            assert dilatation_patch(Method(basis=basis, integration=rule)) == patch
    assert dilatation_patch(Method()) == ""
    for label in ("fbar-nodal", "selective-fbar-nodal", "fbar-cell", "selective-fbar-cell"):
        assert INTEGRATIONS.from_label(label).label == label
    assert SELECTIVE_FBAR_NODAL.shear_strain_at_centre and SELECTIVE_FBAR_CELL.shear_force_at_centre
    assert parse_method("fbar").label == "fbar"  # the name stays what the user wrote


@pytest.mark.parametrize("update", U, ids=lambda u: u.label)
def test_the_plan_splits_only_the_fbar_strain_pass(update):
    std, fbar = plan(Method(update=update)), plan(Method(update=update, integration=FBAR))
    assert not any(p.increment or p.dilatation or p.averages_dilatation for p in std)
    # the F-bar plan is the standard one with the strain pass replaced by increment + scatter,
    # node average, stress update (+ what followed the strain in its pass)
    k = next(i for i, p in enumerate(std) if p.strain)
    assert fbar[:k] == std[:k] and fbar[k + 3:] == std[k + 1:]
    first, node, second = fbar[k:k + 3]
    assert first.increment and first.dilatation and not first.strain and first.g2p == std[k].g2p
    assert node.averages_dilatation
    assert second.strain and (second.force, second.move) == (std[k].force, std[k].move)


@pytest.mark.parametrize("method", [
    Method(B[0], U[0], T[0], FBAR), Method(B[1], U[1], T[1], SELECTIVE_FBAR),
    Method(B[2], U[2], T[3], FBAR), Method(B[3], U[3], T[2], SELECTIVE_FBAR),
    Method(B[2], U[3], T[0], SELECTIVE_FBAR), Method(B[1], U[2], T[1], FBAR),
    Method(B[0], U[2], T[2], FBAR_CELL)],
    ids=lambda m: m.label)
def test_every_basis_and_order_translates_rigidly_and_conserves_momentum(method):
    assert FREE.plane.value == "strain"
    _rigid(method)


def _run(config, label, path, steps=60):
    solver = build_solver(config, parse_method(label), path=path)
    solver.advance(steps)
    return solver.snapshot()


# linear fbar is the cell patch and bspline2+fbar the nodal one: both patches in the default run;
# the same patches on linear+nodal and under USF compile as long again and run under -m slow
@pytest.mark.parametrize("label", ["fbar", "bspline2+fbar",
                                   pytest.param("fbar-nodal", marks=pytest.mark.slow),
                                   pytest.param("usf+fbar-cell", marks=pytest.mark.slow)] + [
    pytest.param(m, marks=pytest.mark.slow)
    for m in ("musl-unremapped+fbar", "usl+selective-fbar", "usf+fbar")])
def test_the_three_kernel_paths_agree(label):
    """The beam under gravity, 60 steps: the scatter, private and coloured paths add in another
    order (atomics, per-chunk grids, bins), so they agree to round-off only; the F-bar change itself (against the
    standard rule) is far above it."""
    paths = [KernelPath.FUSED, KernelPath.SCATTER, KernelPath.PRIVATE] + (
        [KernelPath.COLOURED] if not label.startswith("bspline2") else [])
    snaps = [_run(BEAM, label, p) for p in paths]
    scale = np.abs(snaps[0].stress).max()
    for other in snaps[1:]:
        assert np.abs(other.stress - snaps[0].stress).max() < 1e-9 * scale
        assert np.abs(other.x - snaps[0].x).max() < 1e-12
    std = _run(BEAM, label.replace("selective-fbar", "selective-consistent").replace(
        "fbar-cell", "standard").replace("fbar-nodal", "standard").replace("fbar", "standard"),
        KernelPath.FUSED)
    assert np.abs(std.stress - snaps[0].stress).max() > 1e-4 * scale


def test_finite_and_small_kinematics_agree_at_small_load():
    """Cook's membrane runs at 1e-3 of the benchmark load: the finite F-bar (increment scaled
    by (dJ_bar/dJ)^(1/2)) and the small one (volumetric increment replaced) must agree to the
    geometric nonlinearity of that load."""
    cfg = cook_config("strain", 0.4999, cell_size=8.0)
    small = build_solver(cfg, parse_method("fbar"))
    finite = build_solver(dataclasses.replace(cfg, kinematics=Kinematics.FINITE), parse_method("fbar"))
    n = small.config.total_steps // 6
    small.advance(n)
    finite.advance(n)
    a, b = small.snapshot(), finite.snapshot()
    u = np.abs(a.x - a.x0).max()
    assert u > 0
    assert np.abs((b.x - b.x0) - (a.x - a.x0)).max() < 1e-2 * u


@pytest.mark.parametrize("label", ["fbar", "gimp+selective-fbar"])
def test_plane_stress_is_refused_in_one_line(label):
    with pytest.raises(ConfigError) as err:
        build_solver(cook_config("stress"), parse_method(label))
    text = str(err.value)
    assert "'plane' = 'stress'" in text and f"integration '{parse_method(label).integration.label}'" in text
    assert "\n" not in text


def test_cooks_membrane_locks_with_standard_and_not_with_fbar_at_h8():
    """The cheap locking check: nu = 0.4999 at h = 8 (6 cells along x, 25 500 steps): measured
    -61.6 % (standard), -14.3 % (fbar: the cell patch on linear) and -20.1 % (fbar-nodal, the
    nodal projection on linear) against the FE 7.771 (docs/fbar.md). Bands +/- 1 point (serial,
    deterministic runs; round-off of the compile options only); the two patches sit 5.8 points
    apart, so before fbar took the cell patch on linear this failed."""
    from taichi_mpm.studies.cook import run_cook_case

    std = run_cook_case("strain", 0.4999, "standard", 8.0)
    fbar = run_cook_case("strain", 0.4999, "fbar", 8.0)
    nodal = run_cook_case("strain", 0.4999, "fbar-nodal", 8.0)
    assert std["stable"] and fbar["stable"] and nodal["stable"]
    assert (fbar["patch"], nodal["patch"]) == ("cell", "nodes")
    assert -0.626 < std["corner_fit_error"] < -0.606
    assert -0.153 < fbar["corner_fit_error"] < -0.133
    assert -0.211 < nodal["corner_fit_error"] < -0.191


@pytest.mark.slow  # two plane-strain runs of 50 850 steps at h = 4 (about 2 min)
def test_cooks_membrane_does_not_lock_at_h4():
    """nu = 0.4999, h = 4 (docs/fbar.md): measured -7.95 % (fbar: the cell patch on linear) and
    -7.7 % (bspline2+fbar, the nodal projection) against the FE 7.771, where standard gives
    -48.8 % and -15.6 %; the issue's target is 10 %. Bands of +/- 0.5 points around the measured
    values (the runs are serial and deterministic; the update orders spread by 0.07 points, the
    locked standard rule sits 38 points away)."""
    from taichi_mpm.studies.cook import run_cook_case

    lin = run_cook_case("strain", 0.4999, "fbar", 4.0)
    bsp = run_cook_case("strain", 0.4999, "bspline2+fbar", 4.0)
    assert lin["stable"] and bsp["stable"]
    assert -0.085 < lin["corner_fit_error"] < -0.075
    assert -0.082 < bsp["corner_fit_error"] < -0.072
