"""The material clamp (issue 18, item 4): boundary kind ``hold`` (problems.setup.Hold), points
whose domain meets a box keep zero velocity and their place. Numbers from docs/clamp.md."""
import dataclasses
import json

import numpy as np
import pytest

from taichi_mpm import build_solver, get_scenario
from taichi_mpm.cli import main
from taichi_mpm.config import ConfigError
from taichi_mpm.engine.driver import simulate
from taichi_mpm.io.config_file import case_text, load_case
from taichi_mpm.method import parse_method
from taichi_mpm.problems.setup import Fix, Hold, setup_from_dict

LDC = "large-deflection-cantilever"
RECT = {"shape": "rectangle", "lo": [0, 0], "hi": [2, 1]}


def _held_ldc(cell_size: float, **changes):
    """The cantilever with the material clamp beside its grid clamp (docs/clamp.md)."""
    c = get_scenario(LDC).config
    c = c.replace(cell_size=cell_size, grid_margin=max(c.margin_for(1), 3 * cell_size), **changes)
    return c.replace(setup=dataclasses.replace(
        c.setup, boundaries=(Fix("xy", xmax=0.0), Hold("xy", xmax=0.0))))


def test_hold_is_data_and_round_trips_through_a_case_file(tmp_path):
    s = setup_from_dict({"bodies": [RECT], "boundaries": [{"fix": "xy", "xmax": 0},
                                                          {"hold": "x", "xmax": 0, "ymin": 0.5}]})
    assert s.boundaries == (Fix("xy", xmax=0.0), Hold("x", xmax=0.0, ymin=0.5))
    assert s.to_dict()["boundaries"][1] == {"hold": "x", "xmax": 0.0, "ymin": 0.5}
    config = _held_ldc(0.5)
    path = tmp_path / "held.toml"
    path.write_text(case_text("held", config))
    assert "hold = " in path.read_text()
    assert load_case(path)[1] == config


def test_hold_changes_neither_the_grid_nor_its_fixed_dofs():
    plain = get_scenario(LDC).config
    held = _held_ldc(plain.cell_size)
    assert held.setup.grid(held) == plain.setup.grid(plain)
    g = plain.setup.grid(plain)
    assert np.array_equal(held.setup.free_dofs(held, g), plain.setup.free_dofs(plain, g))


def test_hold_reaches_the_layer_of_points_next_to_the_clamped_face():
    """x <= 0 grown by half a point spacing: the first column of points at every h."""
    for h in (0.5, 0.25, 0.125):
        c = _held_ldc(h)
        x0 = c.setup.seed(c)["x0"]
        (free, reach), = c.setup.holds(c, x0)
        held = Hold("xy", xmax=0.0).mask(x0, h / c.points_per_cell)
        assert free == (0.0, 0.0) and np.allclose(x0[held, 0], 0.25 * h)
        assert held.sum() == round(1.0 / (h / 2))  # one column of points over the height


BAD = [({"hold": "z", "xmax": 0}, "hold = 'z' is not valid"),
       ({"hold": "xy", "fix": "xy", "xmax": 0}, "either 'fix'"),
       ({"hold": "xy", "xmax": -1.0}, "meets no body"),
       ({"hold": "xy", "xmx": 0}, "unknown key 'xmx'")]


@pytest.mark.parametrize("table, words", BAD)
def test_a_bad_hold_is_one_line(table, words, tmp_path, capsys):
    from tests.test_problems import _toml

    path = tmp_path / "bad.toml"
    path.write_text(_toml({"parameters": {"gravity": 0.0}, "setup": {
        "bodies": [RECT], "boundaries": [{"fix": "xy", "xmax": 0}, table]}}))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err and "Traceback" not in err
    assert not out.exists()


def test_a_box_that_holds_no_seeded_point_is_refused():
    """Within half a spacing of the bounding box but of no point (a disk's corner region)."""
    s = setup_from_dict({"bodies": [{"shape": "disk", "centre": [1, 1], "radius": 1.0}],
                         "boundaries": [{"hold": "xy", "xmax": 0.05, "ymax": 0.05}]})
    c = get_scenario(LDC).config.replace(setup=s)
    with pytest.raises(ConfigError, match="holds no material point"):
        s.holds(c, s.seed(c)["x0"])


@pytest.mark.parametrize("label", ["linear", "bspline2+apic"])
def test_held_points_stay_put_with_zero_velocity_and_the_rest_moves(label):
    """0.3 s of the cantilever at h = 0.5: the held column does not move at all (exactly), the
    rest of the beam falls; without the hold the same column slips (the grid clamp fixes
    nodes, not material: the study measured up to 0.1 m of root slip at h = 0.5)."""
    method = parse_method(label)
    slips = {}
    for held in (True, False):
        c = _held_ldc(0.5, t_end=0.3) if held else get_scenario(LDC).config.replace(
            cell_size=0.5, t_end=0.3, grid_margin=1.5)
        solver = build_solver(c, method)
        for record in simulate(solver):
            assert record.failure is None
        s = solver.snapshot()
        root = s.x0[:, 0] < 0.5 * c.cell_size / c.points_per_cell + 1e-9
        slips[held] = float(np.abs(s.x[root] - s.x0[root]).max())
        if held:
            assert np.array_equal(s.x[root], s.x0[root]) and not s.v[root].any()
            assert (s.x[~root, 1] - s.x0[~root, 1]).min() < -0.3
            assert (s.stress[root] != 0).any()  # the held points still carry stress
    assert slips[True] == 0.0 and slips[False] > 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("label, band", [("bspline2", 0.003), ("bspline3", 0.004)])
def test_the_held_beam_runs_to_3_s_at_h_0125(label, band, tmp_path):
    """h = 0.125: with the grid clamp alone bspline2 and bspline3 tear off at the root at about
    1.9-2.0 s (committed study); with the material clamp both run to 3 s, first-swing RMS error
    1.5e-3 and 2.1e-3 (docs/clamp.md; band: twice the measured value, rounded up)."""
    from taichi_mpm.studies import large_deflection as ldc_study

    config = _held_ldc(0.125)
    original = ldc_study._config
    ldc_study._config = lambda h: config
    try:
        row = ldc_study.run_mpm(label, 0.125)["row"]
    finally:
        ldc_study._config = original
    assert row["stable"] and row["root_slip_end"] == 0.0
    assert row["first_swing_rms_error"] < band


def test_the_cli_runs_a_case_file_with_a_hold(tmp_path):
    path = tmp_path / "held.toml"
    path.write_text(case_text("held", _held_ldc(0.5, t_end=0.05)))
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--no-frames", "-q"]) == 0
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"


@pytest.mark.slow
@pytest.mark.parametrize("label, band", [("linear", 0.011), ("gimp", 0.002), ("bspline2", 0.003),
                                         ("bspline3", 0.0042)])
def test_three_points_per_cell_run_every_basis_to_3_s_at_h_0125(label, band):
    """h = 0.125 with 3 x 3 points per cell and the grid clamp alone: every basis runs to 3 s
    (with 2 x 2 the smooth bases tear off beside the root); first-swing RMS error measured 5.4e-3,
    1.0e-3, 1.5e-3 and 2.1e-3 (docs/clamp.md; band: twice the measured value)."""
    from taichi_mpm.studies import large_deflection as ldc_study

    original = ldc_study._config
    ldc_study._config = lambda h: original(h).replace(points_per_cell=3)
    try:
        row = ldc_study.run_mpm(label, 0.125)["row"]
    finally:
        ldc_study._config = original
    assert row["stable"] and row["first_swing_rms_error"] < band
