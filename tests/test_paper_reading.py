"""The reading of the paper's text that reproduces its Fig. 2, and what its selective numbers
are (issue: reproduce Fig. 2 to the pascal).

Tolerances come from the readings study (docs/studies/readings.md), explained at each assertion."""
import numpy as np
import pytest

from taichi_mpm import ConfigError, build_solver, get_scenario, parse_method
from taichi_mpm.config import RampShape, with_overrides
from taichi_mpm.references.paper import EXTREMES, PAPER_FIG2
from taichi_mpm.studies.readings import ROBUST, _extremes

PAPER = get_scenario("cantilever-plastic-paper").config
# The paper prints whole pascals (rounding +-0.5 Pa). Under this reading the eight robust
# extremes (sxx min/max, sxy min, Mises max of both schemes) land within 0.5 Pa of them; the
# readings study shows that the same extremes move by up to 1.9 % (tens of pascals) when only dt
# changes within 5e-5 .. 1.25e-4 s, so a 1 Pa band tells this reading from its neighbours.
ROBUST_TOLERANCE_PA = 1.0
# sxy max and Mises min: the selective ones are a snapshot of a mode that grows from about
# 0.9 s; the study measures them moving by 20-33 % for the same dt range (by 2 % for standard).
# Measured here: +2.2 % (selective sxy max, 250.5 against 245 Pa) and within 1.8 % for the rest.
FRAGILE_TOLERANCE = 0.05


@pytest.fixture(scope="module")
def paper_runs():
    out = {}
    for rule in PAPER_FIG2:
        solver = build_solver(PAPER, parse_method(rule))
        solver.advance(PAPER.total_steps)
        out[rule] = _extremes(solver.snapshot())
    return out


def test_the_paper_scenarios_are_the_reading():
    for name in ("cantilever-elastic-paper", "cantilever-plastic-paper"):
        cfg = get_scenario(name).config
        assert (cfg.ramp_shape, cfg.volume_update, cfg.dt, cfg.load_time) == (
            RampShape.COSINE, False, 1e-4, 0.5)
    assert PAPER.total_steps == 10000 and PAPER.yield_stress == 4e3


@pytest.mark.parametrize("rule", list(PAPER_FIG2))
def test_fig2_robust_extremes(paper_runs, rule):
    got = paper_runs[rule]
    for key, paper in zip(EXTREMES, PAPER_FIG2[rule]):
        if key in ROBUST:
            assert abs(got[key] - paper) < ROBUST_TOLERANCE_PA, (key, got[key], paper)


@pytest.mark.parametrize("rule", list(PAPER_FIG2))
def test_fig2_fragile_extremes(paper_runs, rule):
    got = paper_runs[rule]
    fragile = [k for k in EXTREMES if k not in ROBUST]
    for key in fragile:
        paper = PAPER_FIG2[rule][EXTREMES.index(key)]
        assert abs(got[key] / paper - 1) < FRAGILE_TOLERANCE, (key, got[key], paper)


def test_consistent_selective_shear_stays_right_signed_to_1_6_s():
    cfg = PAPER.replace(t_end=1.6)
    solver = build_solver(cfg, parse_method("selective-consistent"))
    early = late = -np.inf
    for k in range(160):
        solver.advance(cfg.steps_per_output)
        top = float(solver.state.sigma_p.to_numpy()[:, 3].max())
        if solver.time < 0.1 - 1e-9:
            early = max(early, top)
        else:
            late = max(late, top)
    assert solver.failure() is None
    # y up, load down: once the beam bends (t >= 0.1 s) sigma_xy < 0 everywhere at every
    # output up to 1.6 s; before that the first stress waves of the starting load carry a few
    # pascals of either sign (measured +0.59 Pa at 0.04 s), 0.04 % of the 1.6 kPa peak shear
    assert late < 0.0
    assert early < 1e-3 * 1600.0


def test_selective_as_written_grows_wrong_signed_shear_after_1_s():
    cfg = PAPER.replace(t_end=1.6)
    solver = build_solver(cfg, parse_method("selective"))
    solver.advance(round(1.0 / cfg.dt))
    at_one = float(solver.state.sigma_p.to_numpy()[:, 3].max())
    solver.advance(round(0.3 / cfg.dt))
    later = float(solver.state.sigma_p.to_numpy()[:, 3].max())
    # the paper's +245 Pa is a snapshot of a growing mode: by t = 1.3 s it has grown past it
    assert 0.0 < at_one < later


@pytest.mark.parametrize("name, value, fragment", [
    ("load_time", "1.5", "'load_time' = 1.5 is out of range"),
    ("volume_update", "maybe", "'volume_update' = 'maybe' is not valid: must be true or false"),
    ("ramp_shape", "quadratic", "'ramp_shape' = 'quadratic' is not valid: must be one of linear, cosine"),
])
def test_bad_reading_knobs(name, value, fragment):
    with pytest.raises(ConfigError) as err:
        with_overrides(PAPER, {name: value})
    assert fragment in str(err.value)


def test_knob_parsing():
    cfg = with_overrides(get_scenario("cantilever-plastic").config,
                         {"ramp_shape": "cosine", "volume_update": "false", "load_time": "0.5"})
    assert (cfg.ramp_shape, cfg.volume_update, cfg.load_time) == (RampShape.COSINE, False, 0.5)
