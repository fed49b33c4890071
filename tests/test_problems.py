"""Problems as data, finite strain and the exact-answer benchmarks (issue: problems as data)."""
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import taichi as ti

from taichi_mpm import build_solver, get_scenario
from taichi_mpm.cli import main
from taichi_mpm.config import ConfigError, Config, Kinematics, Material
from taichi_mpm.io.config_file import case_text, load_case
from taichi_mpm.method import parse_method
from taichi_mpm.material.laws import elastic_increment, neo_hookean, rotate_stress
from taichi_mpm.problems.registry import SCENARIOS
from taichi_mpm.problems.setup import REFERENCES, setup_from_dict
from taichi_mpm.measures.problems import MEASURES

README = Path(__file__).resolve().parents[1] / "README.md"


def _run(name, tmp_path, *args):
    out = tmp_path / name
    assert main(["run", name, "--out", str(out), "--no-frames", "-q", *args]) == 0
    return json.loads((out / "summary.json").read_text()), out


# ----- problems as data -----
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_show_prints_a_complete_case_file_of_every_problem(name, tmp_path):
    path = tmp_path / f"{name}.toml"
    path.write_text(case_text(name, get_scenario(name).config))
    label, config = load_case(path)
    assert label == name and config == get_scenario(name).config


def test_every_reference_has_its_measures():
    assert set(REFERENCES) == set(MEASURES)


def test_the_readme_case_file_defines_a_new_problem_that_runs(tmp_path):
    """The README's case file (a tapered panel under an end traction, no Python) runs; its
    traction forces add up to traction x edge length."""
    text = README.read_text()
    block = re.search(r"```toml\n(# tapered-panel\.toml.*?)```", text, re.S).group(1)
    path = tmp_path / "tapered-panel.toml"
    path.write_text(block)
    label, config = load_case(path)
    setup = config.setup
    forces = setup.seed(config)["traction_force"]
    tr = setup.tractions[0]
    assert forces.sum(axis=0) == pytest.approx(np.array(tr.value) * tr.length, rel=1e-12)
    out = tmp_path / "panel"
    assert main(["run", str(path), "--out", str(out), "--no-frames", "-q"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["tip_deflection"] < 0.0


def test_a_traction_pushes_a_free_block_with_exactly_its_force():
    """A free block pulled by a constant traction: total momentum = force x time (the internal
    forces cancel and the grid update conserves momentum), to round-off."""
    setup = setup_from_dict({"bodies": [{"shape": "rectangle", "lo": [0, 0], "hi": [2, 1]}],
                             "tractions": [{"body": 0, "edge": [[2, 0], [2, 1]], "value": [100.0, 0.0]}],
                             "body_force": {"kind": "expression", "x": 0, "y": 0}})
    cfg = Config(setup=setup, gravity=0.0, cell_size=0.25, grid_margin=1.0, t_end=0.02)
    solver = build_solver(cfg, parse_method("standard"))
    solver.advance(40)
    snap = solver.snapshot()
    momentum = (snap.mass[:, None] * snap.v).sum(axis=0)
    assert momentum == pytest.approx([100.0 * 1.0 * solver.time, 0.0], abs=1e-9)


# ----- the vibrating bars -----
def test_one_point_bar_follows_the_closed_form_of_the_discrete_update(tmp_path):
    """One point in one cell: the engine's velocity and stress equal the closed form of the
    MUSL recurrence to round-off, and the continuous oscillator to the recurrence's phase error
    (omega dt)^2 / 24 per radian, over 2 s = 20 rad with omega dt = 0.025 (bound 0.03 + the
    half-step stagger of v, omega dt / 2 = 0.0125)."""
    summary, _ = _run("one-point-bar", tmp_path)
    m = summary["measures"]
    assert m["discrete_velocity_error"] < 1e-12 and m["discrete_stress_error"] < 1e-12
    wdt = m["omega"] * summary["dt"]
    bound = wdt ** 2 / 24 * m["omega"] * summary["t_end"] + wdt / 2
    assert m["continuous_velocity_error"] < bound
    assert m["continuous_stress_error"] < bound


def test_vibrating_bar_period_and_energy(tmp_path):
    """The continuum bar (h = 1, linear basis, MUSL, FLIP): period within 1e-3 of 4L/c
    (the lumped linear-element dispersion alone is (kh)^2/24 = 1.6e-4; measured 5.6e-4 with
    2 points per cell), total energy within 1 % over three periods (measured 0.9 %)."""
    summary, _ = _run("vibrating-bar", tmp_path)
    m = summary["measures"]
    assert m["mode_residual"] < 1e-12 and m["v0"] == pytest.approx(0.1)
    assert abs(m["period_error"]) < 1e-3
    assert m["energy_drift"]["max_abs"] < 0.01


# ----- finite strain -----
@ti.kernel
def _material(F: ti.types.matrix(2, 2, ti.f64), lam: float, mu: float) -> ti.types.vector(8, ti.f64):
    eps = 0.5 * (F + F.transpose()) - ti.Matrix.identity(float, 2)
    nh = neo_hookean(F, lam, mu)
    lin = elastic_increment(ti.Vector([eps[0, 0], eps[1, 1], 0.0, eps[0, 1]]), lam, mu, True)
    return ti.Vector([nh[0], nh[1], nh[2], nh[3], lin[0], lin[1], lin[2], lin[3]])


@pytest.mark.parametrize("size", [1e-3, 1e-5])
def test_neo_hookean_reduces_to_hookes_law_at_small_strain(size):
    """sigma_NH - C : eps = O(|eps|^2): the relative difference falls with the strain."""
    G = np.array([[0.3, -0.7], [0.4, 0.5]])
    out = _material(np.eye(2) + size * G, 5.0e6, 3.0e6).to_numpy()
    nh, lin = out[:4], out[4:]
    assert np.abs(nh - lin).max() / np.abs(lin).max() < 10 * size


def test_finite_strain_with_zero_velocity_gradient_keeps_f():
    """A free block in uniform motion under finite kinematics: F stays I (to round-off)."""
    cfg = get_scenario("free-block").config.replace(kinematics=Kinematics.FINITE,
                                                    material=Material.NEO_HOOKEAN)
    solver = build_solver(cfg, parse_method("standard"))
    solver.advance(100)
    F = solver.snapshot().deformation_gradient
    assert np.abs(F - [1.0, 0.0, 0.0, 1.0]).max() < 1e-12


@ti.kernel
def _spin(s0: ti.types.vector(4, ti.f64), w: float, n: int) -> ti.types.vector(4, ti.f64):
    s = s0
    for _ in range(n):
        s = rotate_stress(s, w)
    return s


def test_objectivity_of_the_finite_strain_stress_rate():
    """A stressed point spun through 90 degrees: the Jaumann rate (Hughes-Winget) keeps the
    invariants to round-off and turns the stress with the body; the small-strain update sees
    no strain in a pure spin and leaves the stress where it was, an error of the stress's
    deviator size (here |sigma_xx - sigma_yy| = 3 kPa in every component that turned)."""
    s0 = np.array([2000.0, -1000.0, 300.0, 500.0])
    n = 400
    w = 2.0 * math.tan(0.5 * (0.5 * math.pi) / n)  # Hughes-Winget turns by 2 atan(w/2) per step
    s = _spin(s0, w, n).to_numpy()
    tr = lambda v: v[0] + v[1]
    det = lambda v: v[0] * v[1] - v[3] ** 2
    assert tr(s) == pytest.approx(tr(s0), rel=1e-12) and det(s) == pytest.approx(det(s0), rel=1e-10)
    assert s[2] == s0[2]
    # turned by -90 degrees about z (W = [[0, w], [-w, 0]] is a clockwise spin): xx <-> yy, xy -> -xy
    assert s == pytest.approx([s0[1], s0[0], s0[2], -s0[3]], abs=1e-8)
    small_strain_error = np.abs(s0 - s).max()  # what the small-strain switch leaves behind
    assert small_strain_error == pytest.approx(3000.0)


# ----- the manufactured solutions -----
def test_mms_axis_aligned_runs_with_its_measures(tmp_path):
    """``taichi-mpm run mms-axis-aligned --basis bspline2`` (finite strain and neo-Hookean are
    the problem's defaults) writes the space-time errors into summary.json."""
    summary, out = _run("mms-axis-aligned", tmp_path, "--basis", "bspline2", "--set", "cell_size=0.125")
    assert summary["parameters"]["kinematics"] == "finite"
    assert summary["parameters"]["material"] == "neo-hookean"
    m = summary["measures"]
    assert 0.0 < m["displacement_relative_l2"] < 1.0 and 0.0 < m["stress_relative_l2"] < 1.0
    points = np.load(out / "points_final.npz")
    assert points["J"].shape == points["mass"].shape and np.all(points["J"] > 0.5)


# ----- bad input -----
BAD_SETUPS = [
    ({"bodies": [{"shape": "polygon", "vertices": [[0, 0], [1, 0]]}]}, "does not close"),
    ({"bodies": [{"shape": "polygon", "vertices": [[0, 0], [1, 1], [1, 0], [0, 1]]}]}, "crosses itself"),
    ({"bodies": [{"shape": "disk", "centre": [0, 0], "radius": 1.0}], "domain": [0, 5, 0, 5]},
     "outside the grid"),
    ({"bodies": [{"shape": "disk", "centre": [0, 0], "radius": 1.0},
                 {"shape": "disk", "centre": [1.5, 0], "radius": 1.0}]}, "overlap"),
    ({"bodies": [{"shape": "rectangle", "lo": [0, 0], "hi": [2, 1]}],
      "tractions": [{"body": 0, "edge": [[1, 0.5], [1, 1]], "value": [0, -1]}]}, "not on the boundary"),
    ({"bodies": [{"shape": "rectangle", "lo": [0, 0], "hi": [2, 1]}],
      "body_force": {"kind": "expression", "x": "1 / (x - 1)", "y": 0}}, "not finite"),
    ({"bodies": [{"shape": "rectangle", "lo": [0, 0], "hi": [2, 1]}],
      "body_force": {"kind": "expression", "x": "__import__('os')", "y": 0}}, "not a known function"),
    ({"bodies": [{"shape": "rectangle", "lo": [0, 0], "hi": [2, 1]}],
      "body_force": {"kind": "expression", "x": "x.__class__", "y": 0}}, "is not allowed"),
]


@pytest.mark.parametrize("setup, words", BAD_SETUPS)
def test_a_bad_setup_is_one_line_exit_2_nothing_written(setup, words, tmp_path, capsys):
    import tomllib  # noqa: F401  (python >= 3.11; the case file is written as TOML below)

    path = tmp_path / "bad.toml"
    path.write_text(_toml({"parameters": {"gravity": 0.0}, "setup": setup}))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("name, value", [("material", "mooney"), ("kinematics", "large")])
def test_unknown_material_or_kinematics_is_one_line(name, value, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "cantilever-elastic", "--set", f"{name}={value}", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"'{name}'" in err and value in err
    assert not out.exists()


def test_neo_hookean_needs_finite_kinematics():
    with pytest.raises(ConfigError, match="needs kinematics = 'finite'"):
        Config(material=Material.NEO_HOOKEAN)


def _toml(data: dict, prefix: str = "") -> str:
    """A small TOML writer for the nested test tables (tables, arrays of tables, values)."""
    def value(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines, tables = [], []
    for k, v in data.items():
        if isinstance(v, dict):
            tables.append(f"\n[{prefix}{k}]\n" + _toml(v, f"{prefix}{k}."))
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            tables += [f"\n[[{prefix}{k}]]\n" + _toml(t, f"{prefix}{k}.") for t in v]
        else:
            lines.append(f"{k} = {value(v)}")
    return "\n".join(lines) + "\n" + "".join(tables)


# ----- colliding disks -----
def test_colliding_disks_energy_contact_and_rebound(tmp_path):
    """Two elastic disks at h = 0.05 m. MUSL-FLIP keeps the energy within 2 % through the impact
    (measured 0.47 % lost at 3 s, 6.9 % at the deepest point of the impact), PIC's smoothing
    loses a large part (measured 45 %); the grid makes contact when the stencils of the two
    surfaces overlap, up to 2.5 cells before the geometric contact (gap / closing speed), never
    after it; FLIP rebounds with most of the impact velocity (measured -0.93)."""
    from taichi_mpm.problems.disks import CONTACT_TIME, SPEED

    flip, _ = _run("colliding-disks", tmp_path)
    pic, _ = _run("colliding-disks", tmp_path / "pic", "--method", "pic")
    m = flip["measures"]
    assert abs(m["energy_loss"]) < 0.02 and pic["measures"]["energy_loss"] > 0.2
    early = 2.5 * 0.05 / (2 * SPEED * math.sqrt(2))
    assert CONTACT_TIME - early <= m["contact_time"] <= CONTACT_TIME
    assert all(-1.0 <= r <= -0.8 for r in m["rebound_ratio"])


def test_mms_error_falls_with_h_on_a_smooth_basis_and_stalls_on_linear():
    """Axis-aligned MMS, h = 1/8 -> 1/16 (docs/walls.md). With the rollers folded per component
    bspline2's space-time displacement error falls at the measured local order 1.93 (1.75 between
    1/16 and 1/32; 1.12 before, when the rollers were not walls); the band 1.93 +- 0.36 is twice
    that spread. Linear MPM's does not fall (measured -0.02: grid crossing), so its order stays
    below 0.3."""
    from taichi_mpm.studies.exact import run_exact_case

    def order(method):
        coarse = run_exact_case("mms-axis-aligned", method, 1 / 8)["displacement_relative_l2"]
        fine = run_exact_case("mms-axis-aligned", method, 1 / 16)["displacement_relative_l2"]
        return math.log2(coarse / fine)

    assert 1.57 < order("bspline2") < 2.29
    assert order("standard") < 0.3


def test_the_api_runs_a_problem_defined_in_python():
    import taichi_mpm

    setup = setup_from_dict({"bodies": [{"shape": "disk", "centre": [0, 0], "radius": 0.5,
                                         "velocity": [0.1, 0.0]}],
                             "body_force": {"kind": "expression", "x": 0, "y": 0}})
    result = taichi_mpm.run(Config(setup=setup, gravity=0.0, cell_size=0.25, grid_margin=1.0),
                            t_end=0.05)
    assert result.summary["status"] == "ok" and result.summary["scenario"] == "custom"
    assert result.points["v"][:, 0] == pytest.approx(0.1)


def test_every_study_takes_what_the_cli_passes():
    """`taichi-mpm study NAME` calls the study with methods, cell sizes, workers and scheduler."""
    import inspect

    from taichi_mpm.studies.catalogue import STUDIES

    for name, study in STUDIES.items():
        params = inspect.signature(study.run).parameters
        assert {"methods", "workers", "scheduler"} <= set(params), name


def test_cell_sizes_for_a_study_without_them_is_one_line(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["study", "readings", "--cell-sizes", "0.5", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--cell-sizes does not apply" in err
    assert not out.exists()


def test_study_colliding_disks_through_the_cli(tmp_path):
    out = tmp_path / "disks"
    assert main(["study", "colliding-disks", "--methods", "standard", "--out", str(out), "-q"]) == 0
    result = json.loads((out / "colliding-disks.json").read_text())
    assert [r["method"] for r in result["rows"]] == ["standard"] and result["rows"][0]["stable"]
    assert (out / "colliding-disks.png").stat().st_size > 10_000
