"""Materials as members: each constitutive model is a frozen, hashable object with ``@ti.func``
methods, registered under the label that the ``material`` parameter names (docs/materials.md).

=============  ==========================================================  ==============
member         stress update                                               config value
=============  ==========================================================  ==============
elastic        Hooke's law, sigma += C : deps (hypo-elastic under finite    ``elastic``
               kinematics, through the objective rate)
von-mises      the elastic predictor, then the closest-point return:        ``von-mises``
               radial (plane strain) or Simo & Taylor's (plane stress)
neo-hookean    sigma(F) of the compressible neo-Hookean solid (finite only)  ``neo-hookean``
=============  ==========================================================  ==============

The engine holds one member per solver, bound to the run's constants (:meth:`MaterialLaw.bind`:
the Lame constants, E, nu, sigma_0 and the plane as Python numbers, so the kernels see them as
compile-time constants, exactly as they saw the same numbers before), and reads its flags with
``ti.static``. The member's contract, what the engine calls for point p:

- ``hyperelastic``: True when the stress is a function of F (:meth:`from_deformation`), no
  objective rate; else the rate form: :meth:`trial` adds the increment of the strain increment
  deps to the stress carried from the last step (rotated by :attr:`rate` first under finite
  kinematics);
- :meth:`correct`: the plastic corrector of the trial stress (identity when not ``plastic``);
- ``plastic``: True when the corrector can move the stress: the engine then flags yielded
  points and books :meth:`dissipation` and :meth:`plastic_strain`;
- :meth:`energy`: the stored energy of a point for the energy balance (``_measure``).

Stress and strain are 4-vectors ``(xx, yy, zz, xy)`` with the tensor shear strain
(:mod:`.laws`, whose pure functions the members call).

The objective stress rate is a member too (:class:`ObjectiveRate`, registry :data:`RATES`):
the rate-form materials carry the Jaumann rate through the Hughes-Winget rotation
(:func:`.laws.rotate_stress`); a hyperelastic member has none (``rate = None``).

A plugin adds a material by subclassing a member and registering it with
:func:`taichi_mpm.method.plugins.register` (``demos/plugin_soft_material.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import taichi as ti

from ..config import Config, ConfigError, Kinematics, Material, Plane, add_material
from ..method.axis import Axis
from ..method.plugins import add_member_type
from .frictional import (drucker_prager_return, equivalent_plastic_strain, frictional_constants,
                         mohr_coulomb_return, plastic_strain_increment)
from .laws import (compliance, contract, elastic_increment, neo_hookean, neo_hookean_energy,
                   plane_stress_return, radial_return, rotate_stress)


# ----- the objective stress rate -----
@dataclass(frozen=True)
class ObjectiveRate:
    """How a rate-form material carries its stress through the rotation of a finite step."""

    label: str
    help: str

    @ti.func
    def rotate(self, s, w):
        """The stress s carried through the spin increment w = dt (dv_x/dy - dv_y/dx) / 2."""
        return s


@dataclass(frozen=True)
class Jaumann(ObjectiveRate):
    """The Jaumann rate, integrated with the Hughes-Winget rotation (orthogonal exactly)."""

    @ti.func
    def rotate(self, s, w):
        return rotate_stress(s, w)


RATES: Axis[ObjectiveRate] = Axis("objective rate", method_axis=False)
JAUMANN = RATES.register(Jaumann(
    "jaumann", "Jaumann rate through the Hughes-Winget rotation Q = (I - W/2)^-1 (I + W/2)"))


# ----- the materials -----
class MaterialRegistry(Axis):
    """The material members; registering a label that is not yet a value of the ``material``
    parameter adds it there (:func:`taichi_mpm.config.add_material`) with the member's
    :meth:`~MaterialLaw.check`."""

    def register(self, member):
        if member.label in self:
            raise ValueError(f"material '{member.label}' is already registered; labels must be "
                             "unique")
        if member.label not in Material._value2member_map_:
            add_material(member.label, member.check)
        return super().register(member)


MATERIALS: MaterialRegistry = MaterialRegistry("material", method_axis=False)


@dataclass(frozen=True)
class MaterialLaw:
    """A constitutive model (see the module docstring for the contract). The fields after
    ``help`` are what the engine reads with ``ti.static``; the constants below them are the
    run's, filled by :meth:`bind` (0 in the registered, unbound member)."""

    label: str
    help: str
    hyperelastic: bool = False  # stress from F (finite kinematics only), no objective rate
    plastic: bool = False  # the corrector can move the stress: yield flags, dissipation
    rate: ObjectiveRate | None = JAUMANN  # the rate-form stress under finite kinematics
    plane_stress: bool = True  # sigma_zz = 0 supported
    # the run's constants
    lam: float = 0.0  # Pa, Lame's first constant (3-D value)
    mu: float = 0.0  # Pa, shear modulus
    youngs: float = 0.0  # Pa
    nu: float = 0.0  # -
    sigma_0: float = 0.0  # Pa, yield stress (plastic members)
    plane_strain: bool = True

    # ----- Python scope -----
    @property
    def has_rate(self) -> bool:
        """True when the stress is carried through an objective rate (finite kinematics)."""
        return self.rate is not None

    def bind(self, config: Config) -> MaterialLaw:
        """This member with the constants of ``config``."""
        return replace(self, lam=config.lame_lambda, mu=config.shear_modulus,
                       youngs=config.youngs_modulus, nu=config.poisson_ratio,
                       plane_strain=config.plane is Plane.STRAIN)

    def with_moduli(self, youngs: float, nu: float) -> MaterialLaw:
        """This member with the elastic moduli ``youngs`` and ``nu`` and the Lame constants of
        the same formulas as the configuration's (for a member with its own modulus formula:
        ``return super().bind(config).with_moduli(...)``)."""
        return replace(self, youngs=youngs, nu=nu, mu=youngs / (2.0 * (1.0 + nu)),
                       lam=youngs * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)))

    def check(self, config: Config) -> str | None:
        """Why ``config`` cannot run this material (one line naming the parameter), or None.
        Called by :class:`~taichi_mpm.config.Config` for the members registered from plugins
        (the built-in values keep the configuration's own checks, the same rules)."""
        if self.hyperelastic and config.kinematics is not Kinematics.FINITE:
            return (f"parameter 'material' = '{self.label}' needs kinematics = 'finite' "
                    f"(got '{config.kinematics.value}')")
        if self.plastic != math.isfinite(config.yield_stress):
            if self.plastic:
                return (f"parameter 'material' = '{self.label}' needs a finite yield_stress "
                        "(got inf): set yield_stress > 0")
            why = "hyperelastic" if self.hyperelastic else "no yield surface"
            return (f"parameter 'yield_stress' = {config.yield_stress!r} is out of range for "
                    f"material '{self.label}' ({why}): must be inf")
        if not self.plane_stress and config.plane is Plane.STRESS:
            return (f"parameter 'plane' = 'stress' is not supported with material "
                    f"'{self.label}': must be 'strain'")
        return None

    def words(self, config: Config) -> str:
        """The model in words, as figure titles name it."""
        return self.label

    # ----- Taichi scope: what the engine calls -----
    @ti.func
    def trial(self, s, de):
        """Rate form: the trial stress of the increment de from the stress s."""
        return s + elastic_increment(de, self.lam, self.mu, self.plane_strain)

    @ti.func
    def from_deformation(self, F):
        """Hyperelastic: the Cauchy stress of the deformation gradient F."""
        return ti.Vector.zero(float, 4)

    @ti.func
    def correct(self, trial):
        """The plastic corrector (the identity for an elastic material)."""
        return trial

    @ti.func
    def dissipation(self, new, s, de, V):
        """Plastic work of the step, J: V sigma_new : (deps - C^-1 (sigma_new - sigma))."""
        return V * contract(new, de - compliance(new - s, self.youngs, self.nu))

    @ti.func
    def plastic_strain(self, d, V, trial, new):
        """The equivalent plastic strain increment of the step, -, from its dissipation d (J),
        the volume V and the trial and returned stresses."""
        return 0.0

    @ti.func
    def energy(self, s, F, V):
        """The stored elastic energy of a point of volume V, J: 1/2 sigma : C^-1 sigma V."""
        return 0.5 * V * contract(s, compliance(s, self.youngs, self.nu))


@dataclass(frozen=True)
class LinearElastic(MaterialLaw):
    """Hooke's law in the rate form (the paper's material)."""


@dataclass(frozen=True)
class VonMises(LinearElastic):
    """Elastic-perfectly plastic with the von Mises yield surface f = sqrt(3 J2) - sigma_0 on
    the full 3-D stress; the closest-point return of Simo & Hughes (1998, sec. 3.4)."""

    plastic: bool = True

    def bind(self, config: Config) -> MaterialLaw:
        return replace(super().bind(config), sigma_0=config.yield_stress)

    def words(self, config: Config) -> str:
        return f"von Mises, sigma_0 = {config.yield_stress:.6g} Pa"

    @ti.func
    def correct(self, trial):
        new = trial
        if ti.static(self.plane_strain):
            new = radial_return(trial, self.sigma_0)
        else:
            new = plane_stress_return(trial, self.youngs, self.nu, self.mu, self.sigma_0)
        return new

    @ti.func
    def plastic_strain(self, d, V, trial, new):
        return d / (V * self.sigma_0)  # perfect plasticity: d = V sigma_0 deps_p


@dataclass(frozen=True)
class NeoHookean(MaterialLaw):
    """The compressible neo-Hookean solid in plane strain (finite kinematics only)."""

    hyperelastic: bool = True
    rate: ObjectiveRate | None = None
    plane_stress: bool = False

    def words(self, config: Config) -> str:
        return "neo-Hookean"

    @ti.func
    def from_deformation(self, F):
        return neo_hookean(F, self.lam, self.mu)

    @ti.func
    def energy(self, s, F, V):
        """V0 psi(F), V0 = V / J."""
        return V / F.determinant() * neo_hookean_energy(F, self.lam, self.mu)


@dataclass(frozen=True)
class Frictional(LinearElastic):
    """Elastic-perfectly plastic with a pressure-dependent surface (docs/granular.md): the
    returns of :mod:`.frictional` in plane strain, with the constants of
    :func:`~.frictional.frictional_constants` from ``friction_angle``, ``cohesion`` and
    ``dilatancy_angle`` (the plane-strain matching; the cone's apex is its tension limit)."""

    plastic: bool = True
    plane_stress: bool = False
    bulk: float = 0.0  # Pa, K = lambda + 2 mu / 3
    alpha: float = 0.0
    k: float = 0.0  # Pa
    beta: float = 0.0
    p_t: float = 0.0  # Pa
    sin_phi: float = 0.0
    cos_phi: float = 1.0
    sin_psi: float = 0.0
    cohesion: float = 0.0  # Pa

    def bind(self, config: Config) -> MaterialLaw:
        c = frictional_constants(config.friction_angle, config.cohesion, config.dilatancy_angle)
        base = super().bind(config)
        return replace(base, bulk=base.lam + 2.0 * base.mu / 3.0, alpha=c.alpha, k=c.k,
                       beta=c.beta, p_t=c.p_t, sin_phi=c.sin_phi, cos_phi=c.cos_phi,
                       sin_psi=c.sin_psi, cohesion=c.cohesion)

    def check(self, config: Config) -> str | None:
        if math.isfinite(config.yield_stress):
            return (f"parameter 'yield_stress' = {config.yield_stress!r} is out of range for "
                    f"material '{self.label}' (its strength is friction_angle and cohesion): "
                    "must be inf")
        if config.plane is Plane.STRESS:
            return (f"parameter 'plane' = 'stress' is not supported with material "
                    f"'{self.label}': must be 'strain'")
        try:
            frictional_constants(config.friction_angle, config.cohesion, config.dilatancy_angle)
        except ConfigError as exc:
            return str(exc)
        return None

    def words(self, config: Config) -> str:
        return (f"{self.label}, phi = {config.friction_angle:g} deg, c = {config.cohesion:.6g} Pa, "
                f"psi = {config.dilatancy_angle:g} deg")

    @ti.func
    def plastic_strain(self, d, V, trial, new):
        return equivalent_plastic_strain(plastic_strain_increment(trial, new, self.bulk, self.mu))


@dataclass(frozen=True)
class DruckerPrager(Frictional):
    """The Drucker-Prager cone matched to Mohr-Coulomb in plane strain, non-associated flow."""

    @ti.func
    def correct(self, trial):
        new, _ = drucker_prager_return(trial, self.bulk, self.mu, self.alpha, self.k, self.beta,
                                       self.p_t)
        return new


@dataclass(frozen=True)
class MohrCoulomb(Frictional):
    """Mohr-Coulomb, the multi-surface return in principal stresses (sigma_zz included)."""

    @ti.func
    def correct(self, trial):
        new, _ = mohr_coulomb_return(trial, self.bulk, self.mu, self.sin_phi, self.cos_phi,
                                     self.sin_psi, self.cohesion)
        return new


# registration order is Material's order; the first is the default
ELASTIC = MATERIALS.register(LinearElastic(
    Material.ELASTIC.value, "Hooke's law (hypo-elastic through the Jaumann rate under finite "
    "kinematics)"))
VON_MISES = MATERIALS.register(VonMises(
    Material.VON_MISES.value, "elastic-perfectly plastic, von Mises yield stress yield_stress: "
    "radial return (plane strain), Simo & Taylor's return (plane stress)"))
NEO_HOOKEAN = MATERIALS.register(NeoHookean(
    Material.NEO_HOOKEAN.value, "compressible neo-Hookean, sigma = (mu (F F^T - I) + lambda ln J "
    "I) / J; finite kinematics, plane strain"))

DRUCKER_PRAGER = MATERIALS.register(DruckerPrager(
    "drucker-prager", "Drucker-Prager cone matched to Mohr-Coulomb in plane strain: "
    "friction_angle, cohesion, dilatancy_angle; the apex return (plane strain)"))
MOHR_COULOMB = MATERIALS.register(MohrCoulomb(
    "mohr-coulomb", "Mohr-Coulomb, multi-surface return in principal stresses: friction_angle, "
    "cohesion, dilatancy_angle (plane strain)"))

add_member_type(MaterialLaw, MATERIALS)  # plugins.register(a material) lands here
add_member_type(ObjectiveRate, RATES)


def material_of(config: Config) -> MaterialLaw:
    """The member that ``config.material`` names, bound to the configuration's constants."""
    return MATERIALS.from_label(Material(config.material).value).bind(config)
