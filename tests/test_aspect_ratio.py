"""The aspect-ratio study (does selective integration matter when shear dominates?): the
limit-analysis references, and the collapse loads of a slender and a short cantilever."""
import math

import numpy as np
import pytest

from taichi_mpm.references import limit_analysis as la

H, SIGMA_0 = 2.0, 4.0e3


def test_plastic_moment_and_shear_capacity_of_the_rectangular_section():
    """M_p = sigma_0 H^2 / 4 (plane stress), 2/sqrt(3) of it in plane strain; V_p = sigma_0 H /
    sqrt(3) in both; the paper's beam (H = 2 m, sigma_0 = 4 kPa): 4000 and 4619 N m/m."""
    assert la.plastic_moment(H, SIGMA_0, "stress") == pytest.approx(4000.0, rel=1e-12)
    assert la.plastic_moment(H, SIGMA_0, "strain") == pytest.approx(4618.802, rel=1e-6)
    assert la.shear_capacity(H, SIGMA_0) == pytest.approx(4618.802, rel=1e-6)
    assert la.bending_collapse_load(16.0, H, SIGMA_0) == pytest.approx(250.0, rel=1e-12)
    with pytest.raises(ValueError):
        la.plastic_moment(H, SIGMA_0, "axisymmetric")


@pytest.mark.parametrize("kind", ["lower", "drucker"])
def test_interaction_curve_limits(kind):
    """m(v): full moment without shear (v -> 0), none at the full shear (v -> 1), decreasing."""
    assert la.interaction_moment(0.0, kind) == 1.0
    assert la.interaction_moment(1.0, kind) == 0.0
    v = np.linspace(0.0, 1.0, 101)
    assert np.all(np.diff(la.interaction_moment(v, kind)) <= 0.0)
    assert la.interaction_moment(0.5, kind) == pytest.approx(0.75 if kind == "lower" else 0.9375)


@pytest.mark.parametrize("plane", ["stress", "strain"])
@pytest.mark.parametrize("kind", ["lower", "drucker"])
def test_interaction_collapse_load_tends_to_bending_and_to_shear(plane, kind):
    """A slender beam (V -> 0 at collapse) collapses at M_p / L, a very short one (M -> 0) at V_p."""
    mp = la.plastic_moment(H, SIGMA_0, plane)
    long_ = la.interaction_collapse_load(1000.0, H, SIGMA_0, plane, kind)
    assert long_ == pytest.approx(mp / 1000.0, rel=1e-5)
    short = la.interaction_collapse_load(1e-5, H, SIGMA_0, plane, kind)
    assert short == pytest.approx(la.shear_capacity(H, SIGMA_0), rel=1e-3)


def test_bounds_are_ordered_for_every_aspect_ratio():
    """lower (m + v^2 = 1) <= Drucker (m + v^4 = 1) <= upper = min(M_p/L, V_p), and the interaction
    matters only for short beams: at L/H = 0.5 the lower bound is 2/3 of the upper."""
    for ratio in (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0):
        for plane in ("stress", "strain"):
            b = la.collapse_bounds(ratio * H, H, SIGMA_0, plane)
            assert b["interaction_lower"] <= b["interaction_drucker"] <= b["upper"] * (1 + 1e-12)
            assert b["upper"] == min(b["bending"], b["shear"])
    b = la.collapse_bounds(1.0, H, SIGMA_0, "stress")
    assert b["interaction_lower"] / b["upper"] == pytest.approx(2.0 / 3.0, rel=1e-9)


def test_elastic_plastic_beam_curve():
    """Elastic below first yield (2/3 P_bend): the Timoshenko tip; the tangent compliance reaches
    10 x the elastic one at 0.9915 P_bend (the compliance criterion's bias in beam theory)."""
    L, E = 16.0, 10.0e6
    pb = la.bending_collapse_load(L, H, SIGMA_0)
    p = np.array([0.1, 0.6]) * pb
    elastic = p * L ** 3 / (3 * E * H ** 3 / 12) + p * L / (5 / 6 * E / 2 * H)
    np.testing.assert_allclose(la.elastic_plastic_tip(p, L, H, E, SIGMA_0), elastic, rtol=1e-5)
    beyond = la.elastic_plastic_tip(np.array([0.9 * pb]), L, H, E, SIGMA_0)[0]
    assert beyond > 0.9 / 0.6 * elastic[1]  # softer than elastic once yielded
    assert la.compliance_criterion_bias(10.0) == pytest.approx(0.9915, abs=1e-3)
    assert la.compliance_criterion_bias(3.0) < la.compliance_criterion_bias(10.0) < 1.0


def test_the_study_is_registered_with_the_cli():
    """``taichi-mpm study aspect-ratio --out DIR`` parses and names the study's function."""
    from taichi_mpm.cli import build_parser
    from taichi_mpm.studies.aspect_ratio import aspect_figure, aspect_markdown, aspect_ratio
    from taichi_mpm.studies.catalogue import STUDIES

    args = build_parser().parse_args(["study", "aspect-ratio", "--out", "somewhere"])
    assert args.name == "aspect-ratio"
    record = STUDIES["aspect-ratio"]
    assert (record.run, record.table, record.figure) == (aspect_ratio, aspect_markdown, aspect_figure)


# The slender beam at the coarse level h = 0.5 m (4 cells through the depth). Tolerance, from
# the study (docs/studies/aspect-ratio.md): the converged 2-D collapse load is 1.048 M_p / L
# (selective-bbar, h = 0.125 m: the clamped root is stronger than beam theory); at h = 0.5 the
# energy-consistent rules read 1.064 (bspline2+selective-bbar) to 1.111 (standard) M_p / L; the
# plateau criterion reads up to 1 % high (its spread). Band: 1.00 to 1.12 M_p / L.
SLENDER_BAND = (1.00, 1.12)


@pytest.mark.parametrize("method", ["standard", "selective-bbar"])
def test_slender_beam_collapses_near_the_plastic_hinge_load(method):
    """L/H = 8, plane stress, h = 0.5 m: the plateau of the internal load within SLENDER_BAND of
    M_p / L = 250 N/m, first yield near 2/3 of it, and the energy balance kept."""
    from taichi_mpm.studies.aspect_ratio import finish_row, run_aspect_case

    row = finish_row(run_aspect_case(8.0, "stress", method, 0.5))
    assert row["stable"] and row["energy_consistent"]
    ratio = row["collapse_load"] / la.bending_collapse_load(16.0, H, SIGMA_0)
    assert SLENDER_BAND[0] <= ratio <= SLENDER_BAND[1], ratio
    assert row["collapse_load_spread"] < 0.01  # a plateau
    # first yield: beam theory 2/3 M_p/L at the surface; the outermost points sit h/4 inside
    assert 0.6 < row["first_yield_load"] / row["bound_bending"] < 0.9
    assert (row["zone_collapse"] or {}).get("extent_x_over_L", 1.0) < 0.6  # a hinge at the root


def test_the_papers_scheme_2_does_not_keep_the_energy_balance_on_the_slender_beam():
    """The paper's selective rule (non-symmetric) on the slender plastic beam: the energy balance
    error exceeds the work put in (the study: 7 x at h = 0.5, 60 x at h = 0.25), so its internal
    load is meaningless and the study reads its collapse from the compliance criterion."""
    from taichi_mpm.studies.aspect_ratio import finish_row, run_aspect_case

    row = finish_row(run_aspect_case(8.0, "stress", "selective", 0.5))
    assert row["energy_balance_error"] > 1.0
    assert not row["energy_consistent"] and row["collapse_criterion"] == "compliance"


@pytest.mark.parametrize("plane", ["stress", "strain"])
@pytest.mark.parametrize("method", ["standard", "selective"])
def test_short_beam_collapses_between_the_interaction_bound_and_the_shear_bound(plane, method):
    """L/H = 0.5, h = 0.25 m: the collapse load lies between the moment-shear interaction lower
    bound (m + v^2 = 1: 2667 N/m in plane stress, 2855 in plane strain) and the shear bound
    V_p = 4619 N/m (a strict upper bound: sliding along the wall); the study reads 3746 and 4144."""
    from taichi_mpm.studies.aspect_ratio import finish_row, run_aspect_case

    row = finish_row(run_aspect_case(0.5, plane, method, 0.25))
    assert row["stable"] and row["energy_consistent"]
    b = la.collapse_bounds(1.0, H, SIGMA_0, plane)
    assert b["interaction_lower"] < row["collapse_load"] < b["shear"]
    assert row["collapse_load"] == pytest.approx(3746.0 if plane == "stress" else 4144.0, rel=0.02)
    assert row["zone_collapse"]["extent_x_over_L"] == 1.0  # the whole short beam yields
