"""A user's own material, registered without editing the package.

Hooke's law with its own modulus formula: the Young's modulus the law uses is SOFTENING times
the configuration's ``youngs_modulus`` (Poisson's ratio kept), so it is the built-in
``elastic`` material of the softened modulus. Everything else (the elastic predictor, the
Jaumann rate under finite kinematics, the strain energy) is inherited from
:class:`taichi_mpm.material.LinearElastic`. Run it:

    taichi-mpm run cantilever-elastic --plugin demos/plugin_soft_material.py \
        --set material=soft-elastic --out out/soft

The time step still follows the configuration's (stiffer) modulus, which is on the safe side.
"""
from dataclasses import dataclass

from taichi_mpm.material import LinearElastic
from taichi_mpm.method.plugins import register

SOFTENING = 0.5  # the law's E over the configuration's youngs_modulus


@dataclass(frozen=True)
class SoftElastic(LinearElastic):
    """Linear elasticity with E = SOFTENING x youngs_modulus."""

    def bind(self, config):
        return super().bind(config).with_moduli(SOFTENING * config.youngs_modulus,
                                                config.poisson_ratio)

    def words(self, config):
        return f"soft elastic, E = {SOFTENING * config.youngs_modulus:.6g} Pa"


register(SoftElastic("soft-elastic", "Hooke's law with half the configuration's Young's modulus "
                     "(demos/plugin_soft_material.py)"))
