"""Materials as members (taichi_mpm.material, docs/materials.md): the built-in members behind
the ``material`` values, their binding to a run's constants, and a user's own material from a
plugin file, run and checked like a built-in."""
import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from taichi_mpm import build_solver, get_scenario
from taichi_mpm.cli import list_text, main
from taichi_mpm.config import ConfigError, Kinematics, Material, Plane, with_overrides
from taichi_mpm.material import (ELASTIC, JAUMANN, MATERIALS, NEO_HOOKEAN, RATES, VON_MISES,
                                 LinearElastic, NeoHookean, material_of)
from taichi_mpm.method.plugins import load_plugin, register
from taichi_mpm.problems.parameters import config_from_dict

PLUGIN = Path(__file__).resolve().parents[1] / "demos" / "plugin_soft_material.py"
BUILT_IN = ("elastic", "von-mises", "neo-hookean", "drucker-prager", "mohr-coulomb")


def test_every_material_value_has_its_member_in_order():
    assert MATERIALS.labels()[:5] == [m.value for m in Material][:5] == list(BUILT_IN)
    assert MATERIALS.default is ELASTIC and RATES.labels()[0] == "jaumann"
    assert (ELASTIC.rate, VON_MISES.rate, NEO_HOOKEAN.rate) == (JAUMANN, JAUMANN, None)
    assert [m.plastic for m in (ELASTIC, VON_MISES, NEO_HOOKEAN)] == [False, True, False]
    assert [m.hyperelastic for m in (ELASTIC, VON_MISES, NEO_HOOKEAN)] == [False, False, True]
    # every problem's material is the member its value names, bound to its own constants
    # (the same Python floats the kernels read before the members existed: bit for bit)
    for name in ("cantilever-elastic", "cantilever-plastic", "cooks-membrane",
                 "large-deflection-cantilever"):
        cfg = get_scenario(name).config
        law = material_of(cfg)
        assert law.label == cfg.material.value
        assert (law.lam, law.mu, law.youngs, law.nu) == (cfg.lame_lambda, cfg.shear_modulus,
                                                         cfg.youngs_modulus, cfg.poisson_ratio)
        assert law.plane_strain == (cfg.plane is Plane.STRAIN)
        assert law.sigma_0 == (cfg.yield_stress if law.plastic else 0.0)
    # hashable and equal by value: one compiled kernel per distinct member
    assert material_of(get_scenario("cantilever-plastic").config) == material_of(
        get_scenario("cantilever-plastic").config)


def test_the_members_refuse_what_the_configuration_refuses():
    # the configuration checks the built-in values itself (it sits below the members); a
    # plugin's member is checked by its own check(), which must say the same for the same rules
    from types import SimpleNamespace
    ok = dict(kinematics=Kinematics.FINITE, yield_stress=math.inf, plane=Plane.STRAIN)
    cases = [(VON_MISES, {}), (NEO_HOOKEAN, {"kinematics": Kinematics.SMALL}),
             (NEO_HOOKEAN, {"yield_stress": 4000.0}), (NEO_HOOKEAN, {"plane": Plane.STRESS})]
    for member, bad in cases:
        with pytest.raises(ConfigError) as err:
            get_scenario("cantilever-elastic").config.replace(material=Material(member.label),
                                                              **{**ok, **bad})
        assert member.check(SimpleNamespace(**{**ok, **bad})) == str(err.value)
    for member in (ELASTIC, NEO_HOOKEAN):
        assert member.check(SimpleNamespace(**ok)) is None
    assert VON_MISES.check(SimpleNamespace(**{**ok, "yield_stress": 4000.0})) is None


def test_a_material_registered_twice_is_refused():
    with pytest.raises(ValueError, match="already registered"):
        register(LinearElastic("elastic", "again"))
    with pytest.raises(ValueError, match="already a value of parameter 'material'"):
        register(LinearElastic("Elastic", "a label spelling a built-in's name"))
    assert Material("elastic") is Material.ELASTIC and MATERIALS.labels()[0] == "elastic"
    # materials are not a method axis: their labels do not enter method strings
    from taichi_mpm.method import MethodError, parse_method
    with pytest.raises(MethodError, match="unknown label 'elastic'"):
        parse_method("elastic")


@pytest.fixture(scope="module")
def soft():
    load_plugin(PLUGIN)  # once per process (load_plugin remembers the file)
    return MATERIALS.from_label("soft-elastic")


def test_a_plugin_material_runs_as_the_built_in_of_its_modulus(soft, tmp_path):
    base = get_scenario("cantilever-elastic").config
    dt = base.time_step  # the same step for both (the softer beam's own would be longer)
    mine = with_overrides(base, {"material": "soft-elastic", "dt": dt})
    same = with_overrides(base, {"youngs_modulus": 0.5 * base.youngs_modulus, "dt": dt})
    assert mine.material is Material("soft-elastic") and material_of(mine).youngs == same.youngs_modulus
    runs = {}
    for key, cfg in (("soft", mine), ("E/2", same), ("E", base.replace(dt=dt))):
        solver = build_solver(cfg)
        solver.advance(800)  # 0.1 s of the ramp
        runs[key] = (solver.snapshot(), solver.measure())
    # the member's modulus formula is the whole difference: the same operations on the same
    # numbers as the built-in elastic run of E/2 (fused path, serial loops)
    for field in ("x", "v", "stress"):
        np.testing.assert_array_equal(getattr(runs["soft"][0], field), getattr(runs["E/2"][0], field))
    assert runs["soft"][1].strain == runs["E/2"][1].strain
    # and it is not the configuration's E: the softer beam deflects further under the same ramp
    # (measured at 0.1 s: -3.86 against -3.09 mm; the static ratio 2 is not reached this early)
    assert runs["soft"][1].probe < runs["E"][1].probe < 0.0

    # through the command line: --plugin and --set material=... with today's names
    out = tmp_path / "soft"
    assert main(["run", "cantilever-elastic", "--plugin", str(PLUGIN), "--set",
                 "material=soft-elastic", "--set", "t_end=0.02", "--no-frames", "-q",
                 "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["parameters"]["material"] == "soft-elastic"
    # and read back from it (resume, comparisons and sweeps read configurations this way)
    assert config_from_dict(summary["parameters"]).material is Material("soft-elastic")
    assert pickle.loads(pickle.dumps(Material("soft-elastic"))) is Material("soft-elastic")


def test_a_plugin_material_is_checked_by_its_member(soft):
    base = get_scenario("cantilever-elastic").config
    with pytest.raises(ConfigError) as err:
        with_overrides(base, {"material": "soft-elastic", "yield_stress": 4000.0})
    assert str(err.value) == ("parameter 'yield_stress' = 4000.0 is out of range for material "
                              "'soft-elastic' (no yield surface): must be inf")
    with pytest.raises(ConfigError, match="must be one of elastic, von-mises, neo-hookean, "
                                          "drucker-prager, mohr-coulomb, soft-elastic"):
        with_overrides(base, {"material": "soft-elastics"})
    # 'taichi-mpm list' names it beside the built-ins
    listed = list_text().split("\n\nmaterial (--set material=NAME; default elastic):\n")[1]
    assert [line.split()[0] for line in listed.split("\n\n")[0].splitlines()][:6] == [
        *BUILT_IN, "soft-elastic"]


def test_a_plugin_hyperelastic_material_needs_finite_kinematics(soft):
    register(NeoHookean("test-neo", "the neo-Hookean member under a second label"))
    base = get_scenario("large-deflection-cantilever").config
    assert with_overrides(base, {"material": "test-neo"}).kinematics is Kinematics.FINITE
    for changes, text in (({"kinematics": "small"}, "parameter 'material' = 'test-neo' needs "
                           "kinematics = 'finite' (got 'small')"),
                          ({"plane": "stress"}, "parameter 'plane' = 'stress' is not supported "
                           "with material 'test-neo': must be 'strain'")):
        with pytest.raises(ConfigError) as err:
            with_overrides(base, {"material": "test-neo", **changes})
        assert str(err.value) == text and "\n" not in text
    assert math.isinf(with_overrides(base, {"material": "test-neo"}).yield_stress)
