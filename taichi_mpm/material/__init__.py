"""Materials as members (:mod:`.members`: linear elastic, von Mises, neo-Hookean and the
objective stress rate, each an object with ``@ti.func`` methods registered under its
``material`` label) built on the constitutive laws as pure Taichi functions (:mod:`.laws`).
Importing this package makes materials registrable from a plugin
(:func:`taichi_mpm.method.plugins.register`)."""
from .members import (ELASTIC, JAUMANN, MATERIALS, NEO_HOOKEAN, RATES, VON_MISES, Jaumann,
                      LinearElastic, MaterialLaw, NeoHookean, ObjectiveRate, VonMises, material_of)

__all__ = ["ELASTIC", "JAUMANN", "MATERIALS", "NEO_HOOKEAN", "RATES", "VON_MISES", "Jaumann",
           "LinearElastic", "MaterialLaw", "NeoHookean", "ObjectiveRate", "VonMises", "material_of"]
