"""What the verification studies establish (issue: convergence, stability, time step).

Theory for linear shape functions: displacements converge at second order in h,
stresses (piecewise-constant gradients) at first order. Fast cases run by
default; the full refinement and the time-step bisection are marked slow
(``pytest -m slow``).
"""
import numpy as np
import pytest

from taichi_mpm import Config, Method
from taichi_mpm.method import parse_method
from taichi_mpm.references.fem import PlaneModel
from taichi_mpm.references.cantilever import Cantilever
from taichi_mpm.problems.registry import get_scenario
from taichi_mpm.measures.rates import fitted_order
from taichi_mpm.studies.convergence import convergence
from taichi_mpm.studies.stability import is_stable, stability
from taichi_mpm.studies.timestep import timestep
from taichi_mpm.method.integration import (INTEGRATIONS, SELECTIVE, SELECTIVE_CONSISTENT, STANDARD,
                                           dilatation_patch)

SCHEMES = list(INTEGRATIONS)
# the default run checks the paper's rules, B-bar, fbar (the cell patch on this linear beam) and
# the nodal F-bar; the other F-bar variants share their passes and run under -m slow
_SLOW_RULES = {"selective-fbar", "fbar-cell", "fbar-nodal", "selective-fbar-nodal", "selective-fbar-cell"}
PARAMS = [pytest.param(r, marks=pytest.mark.slow) if r.label in _SLOW_RULES else r for r in SCHEMES]


def test_fitted_order_recovers_a_power_law():
    h = np.array([0.5, 0.25, 0.125])
    assert fitted_order(h, 3.0 * h ** 2) == pytest.approx(2.0)
    assert np.isnan(fitted_order([0.5], [0.1]))


def test_finite_element_reference_is_converged_and_agrees_with_timoshenko():
    coarse, fine = PlaneModel(Config()), PlaneModel(Config(), elements=(64, 16))
    assert coarse.tip_deflection_static() == pytest.approx(fine.tip_deflection_static(), rel=2e-5)
    assert coarse.frequencies()[0] == pytest.approx(fine.frequencies()[0], rel=2e-5)
    assert coarse.tip_deflection_dynamic(1.0)[0] == pytest.approx(
        fine.tip_deflection_dynamic(1.0)[0], rel=2e-5)
    beam = Cantilever.from_config(Config())
    # 2-D elasticity vs the Timoshenko beam (kappa = 5/6): measured 0.04 % static, 0.02 % in
    # the first frequency; beam theory is not exact near the clamp, allow 0.5 %
    assert coarse.tip_deflection_static() == pytest.approx(beam.tip_deflection_timoshenko(), rel=5e-3)
    assert coarse.frequencies()[0] == pytest.approx(beam.frequencies()[0], rel=5e-3)
    assert coarse.tip_deflection_dynamic(1.0)[0] == pytest.approx(
        beam.tip_deflection_dynamic(1.0)[0], rel=5e-3)


@pytest.fixture(scope="module")
def two_levels():
    # every rule, the F-bar ones too (the study's default set leaves them out, studies.rules())
    return convergence(methods=[Method(integration=r) for r in SCHEMES if r.label not in _SLOW_RULES],
                       cell_sizes=(0.5, 0.25))


def _with(two_levels, scheme):
    """The module's two levels, or (a slow rule outside them) the same study for that rule."""
    if scheme.label in two_levels["orders"]:
        return two_levels
    return convergence(methods=[Method(integration=scheme)], cell_sizes=(0.5, 0.25))


@pytest.mark.parametrize("scheme", PARAMS, ids=lambda s: s.label)
def test_quasi_static_tip_deflection_converges_at_second_order(two_levels, scheme):
    two_levels = _with(two_levels, scheme)
    rows = {r["cell_size"]: r for r in two_levels["rows"] if r["method"] == scheme.label}
    assert all(r["stable"] for r in rows.values())
    if scheme in (STANDARD, SELECTIVE, SELECTIVE_CONSISTENT):
        # measured at h = 0.5: -0.98 % (standard), +1.30 % (selective variants) against the FE
        assert abs(rows[0.5]["tip_error_fe"]) < 0.015
    assert abs(rows[0.25]["tip_error_fe"]) < abs(rows[0.5]["tip_error_fe"])
    # theory: order 2 for displacements; measured 1.98-2.03 over 0.5 -> 0.25 -> 0.125 for all
    # five schemes (bbar +1.30 %, selective-bbar +3.70 % at h = 0.5)
    assert 1.7 < two_levels["orders"][scheme.label]["tip_error_fe"] < 2.3
    assert rows[0.25]["energy_balance_error"] < 1e-3


@pytest.mark.parametrize("scheme", PARAMS, ids=lambda s: s.label)
def test_shear_profile_error_converges_at_first_order(two_levels, scheme):
    two_levels = _with(two_levels, scheme)
    order = two_levels["orders"][scheme.label]["shear_profile_error"]
    # theory: order 1 for stresses from linear shape functions; measured 0.97-1.01
    assert 0.8 < order < 1.2


def test_selective_halves_the_shear_profile_error(two_levels):
    by = {(r["method"], r["cell_size"]): r for r in two_levels["rows"]}
    for h in (0.5, 0.25):
        std = by[("standard", h)]["shear_profile_error"]
        for s in ("selective", "selective-consistent"):
            # measured ratio 0.53-0.54 at both cell sizes
            assert by[(s, h)]["shear_profile_error"] < 0.6 * std
            assert by[(s, h)]["within_cell_scatter"] < 1e-9  # one shear value per cell
        assert by[("standard", h)]["within_cell_scatter"] > 0.2


def _stability_verdicts(labels=None):
    methods = None if labels is None else [parse_method(m) for m in labels]
    result = stability(cell_sizes=(0.25,), methods=methods, include_plastic=False)
    return {r["method"]: r for r in result["rows"]}


def test_stability_at_h_025_to_three_seconds():
    # the paper's non-symmetric selective scheme blows up (measured at t = 1.04 s);
    # the standard and the consistent selective schemes stay bounded (the B-bar pair: slow)
    verdict = _stability_verdicts(["standard", "selective", "selective-consistent"])
    assert not verdict["selective"]["bounded"]
    assert "energy blow-up" in verdict["selective"]["failure"]
    assert verdict["standard"]["bounded"] and verdict["selective-consistent"]["bounded"]
    assert verdict["standard"]["energy_error_max"] < 2e-3


@pytest.mark.slow
def test_stability_of_the_bbar_rules_at_h_025_to_three_seconds():
    verdict = _stability_verdicts(["bbar", "selective-bbar"])
    assert verdict["bbar"]["bounded"] and verdict["selective-bbar"]["bounded"]


@pytest.mark.parametrize("scheme", PARAMS, ids=lambda s: s.label)
def test_stable_at_the_critical_step_and_unstable_at_twice_it(scheme):
    # the bisection finds 1.727 h/c for every scheme at h = 0.5 (slow test below)
    base = get_scenario("cantilever-elastic").config
    if dilatation_patch(Method(integration=scheme)) == "nodes":
        # the nodal F-bar's energy balance does not close by construction (docs/fbar.md: the
        # stored energy is that of the projected strain, the internal force works on the
        # point's own; measured -5.5 % of the gravity work at 0.25, 1.0 and 1.7 h/c alike), so
        # its stability is judged by the run: to t_end at h/c, an energy blow-up at 2 h/c
        from taichi_mpm.studies.runs import _run

        assert _run(base, scheme, dt=1.0 * base.critical_dt)["failure"] is None
        assert _run(base, scheme, dt=2.0 * base.critical_dt)["failure"] is not None
        return
    assert is_stable(base, scheme, 1.0)
    assert not is_stable(base, scheme, 2.0)


@pytest.mark.slow
def test_full_convergence_and_selective_instability_on_the_finest_grid():
    result = convergence()
    by = {(r["method"], r["cell_size"]): r for r in result["rows"]}
    assert not by[("selective", 0.125)]["stable"]
    for s in ("standard", "selective-consistent"):
        assert 1.8 < result["orders"][s]["tip_error_fe"] < 2.2
        assert 0.85 < result["orders"][s]["shear_profile_error"] < 1.15
        assert abs(by[(s, 0.125)]["tip_error_fe"]) < 1.5e-3


@pytest.mark.slow
def test_largest_stable_time_step():
    result = timestep()
    for row in result["rows"]:
        # measured 1.727 (first unstable 1.733) for all three schemes
        assert 1.0 < row["largest_stable_fraction"] < 2.0
