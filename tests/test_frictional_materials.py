"""The frictional returns as materials of a run: drucker-prager and mohr-coulomb, their
parameters (friction_angle, cohesion, dilatancy_angle), and the phi = 0 check against von Mises
on the paper's plastic beam."""
import json
import math

import pytest

from taichi_mpm import build_solver, get_scenario
from taichi_mpm.cli import main
from taichi_mpm.config import ConfigError, Material
from taichi_mpm.method import parse_method

PLASTIC = get_scenario("cantilever-plastic").config  # von Mises, sigma_0 = 4 kPa
C_MATCHED = PLASTIC.yield_stress / math.sqrt(3.0)  # plane strain: sqrt(J2) = k = c at phi = 0


def _tip(config, steps):
    solver = build_solver(config, parse_method("selective"))
    solver.advance(steps)
    return solver.measure(), solver.snapshot()


def test_drucker_prager_at_phi_0_is_the_von_mises_beam():
    # the issue asks 0.5 %; the cone at phi = 0 is the von Mises cylinder, sqrt(3) k = sigma_0, and
    # its return the radial one to round-off (tests/test_frictional.py), so the beam agrees to
    # round-off too (measured over the whole run: 2e-15 relative)
    dp = PLASTIC.replace(material=Material("drucker-prager"), yield_stress=math.inf, cohesion=C_MATCHED)
    steps = PLASTIC.total_steps // 2  # t = 0.5 s: the load fully on, the beam yielded
    (a, sa), (b, sb) = _tip(PLASTIC, steps), _tip(dp, steps)
    assert a.plastic_dissipation > 1.0  # it yielded
    assert b.probe == pytest.approx(a.probe, rel=1e-9)
    assert b.plastic_dissipation == pytest.approx(a.plastic_dissipation, rel=1e-9)
    assert abs(sb.stress - sa.stress).max() < 1e-9 * abs(sa.stress).max()


def test_friction_makes_the_tension_fibre_yield_first_and_mohr_coulomb_runs():
    # the cantilever under gravity: the top fibre near the clamp in tension (p > 0), the bottom in
    # compression. The cylinder (phi = 0) yields both alike (measured at t = 0.5 s: 0.01311 and
    # 0.01311 summed plastic strain over x < 2 m); the cone (phi = 20 deg) is weaker in tension and
    # stronger in compression (0.0497 against 0.0115)
    base = dict(material=Material("drucker-prager"), yield_stress=math.inf, cohesion=C_MATCHED)
    steps = PLASTIC.total_steps // 2
    split = {}
    for phi in (0.0, 20.0):
        _, snap = _tip(PLASTIC.replace(**base, friction_angle=phi), steps)
        top, near = snap.x0[:, 1] > PLASTIC.height / 2, snap.x0[:, 0] < 2.0
        split[phi] = snap.plastic_strain[top & near].sum(), snap.plastic_strain[~top & near].sum()
    tension, compression = split[0.0]
    assert tension == pytest.approx(compression, rel=0.05)
    tension, compression = split[20.0]
    assert tension > 2.0 * compression > 0.0
    mc, snap = _tip(PLASTIC.replace(**{**base, "material": Material("mohr-coulomb")}), steps)
    assert math.isfinite(mc.probe) and mc.plastic_dissipation > 0.0 and snap.plastic_strain.max() > 0.0


@pytest.mark.parametrize("changes, fragment", [
    (dict(friction_angle=10.0), "parameter 'friction_angle' = 10.0 applies only to the frictional"),
    (dict(material="drucker-prager", cohesion=10.0), "parameter 'yield_stress' = 4000.0 is out of range"),
    (dict(material="drucker-prager", yield_stress=math.inf), "parameter 'cohesion' = 0.0 is out of range"),
    (dict(material="mohr-coulomb", yield_stress=math.inf, cohesion=1.0, friction_angle=95.0),
     "parameter 'friction_angle' = 95.0 is out of range"),
    (dict(material="drucker-prager", yield_stress=math.inf, cohesion=1.0, friction_angle=10.0,
          dilatancy_angle=20.0), "parameter 'dilatancy_angle' = 20.0 is out of range"),
    (dict(material="drucker-prager", yield_stress=math.inf, cohesion=1.0, plane="stress"),
     "parameter 'plane' = 'stress' is not supported with material 'drucker-prager'"),
])
def test_bad_frictional_input_is_one_line(changes, fragment):
    changes = {k: (Material(v) if k == "material" else v) for k, v in changes.items()}
    if "plane" in changes:
        from taichi_mpm.config import Plane
        changes["plane"] = Plane.STRESS
    with pytest.raises(ConfigError, match="^" + fragment.replace("(", r"\(").replace(")", r"\)")) as exc:
        PLASTIC.replace(**changes)
    assert "\n" not in str(exc.value)


def test_a_run_lists_the_frictional_parameters_only_when_it_reads_them(tmp_path):
    out = tmp_path / "dp"
    assert main(["run", "cantilever-plastic", "--no-frames", "-q", "--set", "t_end=0.05",
                 "--set", "material=drucker-prager", "--set", "yield_stress=inf",
                 "--set", f"cohesion={C_MATCHED}", "--set", "friction_angle=15",
                 "--out", str(out)]) == 0
    params = json.loads((out / "summary.json").read_text())["parameters"]
    assert params["material"] == "drucker-prager" and params["friction_angle"] == 15.0
    assert params["cohesion"] == pytest.approx(C_MATCHED) and params["dilatancy_angle"] == 0.0
    assert "friction_angle" not in PLASTIC.to_dict()
