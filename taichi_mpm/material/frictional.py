"""Frictional plasticity: the Drucker-Prager and Mohr-Coulomb return mappings (docs/granular.md).

Pure ``@ti.func`` building blocks, perfectly plastic, for the plane-strain stress 4-vector
``(xx, yy, zz, xy)`` of :mod:`.laws` (tension positive; sigma_zz is a full member of the 3-D
stress, as in :func:`.laws.radial_return`). Each return takes the elastic trial stress and the
3-D bulk and shear moduli K, G and gives the returned stress and a region code. The plastic
strain increment of the step is ``C^-1 (trial - new)`` (:func:`plastic_strain_increment`, zz
component included: the total eps_zz stays 0 in plane strain, the plastic one need not), the
plastic work per unit volume ``new : deps_p`` (:func:`plastic_work`) is what the engine's
``V sigma_new : (deps - C^-1 (sigma_new - sigma))`` books for a von Mises point;
:func:`drucker_prager_update` and :func:`mohr_coulomb_update` return the four together.

Parameters (Python numbers, checked by :func:`frictional_constants`): ``friction_angle`` phi and
``dilatancy_angle`` psi in degrees (0 <= psi <= phi < 90), ``cohesion`` c >= 0 (Pa, > 0 when
phi = 0) and a tensile strength ``tensile_strength`` on the mean stress (Pa, >= 0; inf, the
default, leaves only the cone's own apex).

- **Drucker-Prager**: f = sqrt(J2) + 3 alpha p - k <= 0, p = tr(sigma)/3, with the plastic potential
  g = sqrt(J2) + 3 beta p, and a tension cut-off p - p_t <= 0 with p_t = min(tensile_strength,
  k / (3 alpha)) (associated: its flow is volumetric). The cone is matched to Mohr-Coulomb in
  plane strain (``matching``):

  * ``plane-strain`` (default; the usual plane-strain fit, as used by Bui et al. 2008 for the
    aluminium-rod column [from memory]):
    alpha = tan(phi) / sqrt(9 + 12 tan^2 phi), k = 3 c / sqrt(9 + 12 tan^2 phi),
    beta = tan(psi) / sqrt(9 + 12 tan^2 psi). Exact for the plane-strain flow state when psi = phi.
  * ``plane-strain-flow``: the same beta, and alpha, k that make the plane-strain flow state of
    the potential (deps_p_zz = 0) lie on Mohr-Coulomb for every psi:
    alpha = sin(phi) / (3 (S + beta sin phi)), k = c cos(phi) (1 - 3 alpha beta) / S,
    S = sqrt(1 - 3 beta^2). Equal to ``plane-strain`` when psi = phi; alpha = sin(phi)/3,
    k = c cos(phi) when psi = 0.

  phi = 0 gives alpha = beta = 0, k = c: von Mises with sigma_0 = sqrt(3) c (its radial return),
  and no cut-off unless a finite tensile strength is asked for.
- **Mohr-Coulomb**: f = (sigma_1 - sigma_3) + (sigma_1 + sigma_3) sin(phi) - 2 c cos(phi) <= 0 for the
  ordered principal stresses sigma_1 >= sigma_2 >= sigma_3 (one of them sigma_zz), potential with
  psi in place of phi, the multi-surface return in principal stresses (as in de Souza Neto,
  Peric & Owen, Computational Methods for Plasticity, 2008 [from memory]): the main plane, the
  edges sigma_1 = sigma_2 (triaxial compression) and sigma_2 = sigma_3 (triaxial extension), the
  apex c cot(phi).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import taichi as ti

from ..config import ConfigError
from .laws import contract

MATCHINGS = ("plane-strain", "plane-strain-flow")

# region codes of the returns
ELASTIC = 0
DP_CONE = 1  # the cone's smooth part
DP_TENSION = 2  # the tension cut-off plane p = p_t, deviator kept
DP_CORNER = 3  # cone and cut-off together; the apex when p_t is the cone's apex
MC_PLANE = 1  # the main plane (sigma_1, sigma_3)
MC_EDGE_COMPRESSION = 2  # sigma_1 = sigma_2 (triaxial compression)
MC_EDGE_EXTENSION = 3  # sigma_2 = sigma_3 (triaxial extension)
MC_APEX = 4


@dataclass(frozen=True)
class FrictionalConstants:
    """The constants of the frictional returns for one material, from :func:`frictional_constants`.

    ``alpha``, ``k``, ``beta``: the Drucker-Prager cone and potential; ``p_t``: the mean stress of
    the cut-off (inf: none); ``apex``: the common apex c cot(phi) of both surfaces (inf when
    phi = 0); ``sin_phi``, ``cos_phi``, ``sin_psi``: Mohr-Coulomb's."""

    friction_angle: float  # degrees
    cohesion: float  # Pa
    dilatancy_angle: float  # degrees
    tensile_strength: float  # Pa, on the mean stress; inf = the apex only
    matching: str
    alpha: float
    k: float  # Pa
    beta: float
    p_t: float  # Pa
    apex: float  # Pa
    sin_phi: float
    cos_phi: float
    sin_psi: float

    @property
    def von_mises_yield_stress(self) -> float:
        """sigma_0 = sqrt(3) k, the von Mises cylinder that the phi = 0 cone is, Pa."""
        return math.sqrt(3.0) * self.k


def _out_of_range(name: str, value, valid: str) -> ConfigError:
    return ConfigError(f"parameter '{name}' = {value!r} is out of range: {valid}")


def frictional_constants(friction_angle: float, cohesion: float, dilatancy_angle: float = 0.0,
                         tensile_strength: float = math.inf,
                         matching: str = "plane-strain") -> FrictionalConstants:
    """The checked constants of a frictional material (angles in degrees, stresses in Pa).

    Raises :class:`~taichi_mpm.config.ConfigError` (one line naming the parameter, its value
    and the valid range) for a parameter out of range."""
    phi, c, psi, ts = friction_angle, cohesion, dilatancy_angle, tensile_strength
    if not (isinstance(phi, (int, float)) and 0.0 <= phi < 90.0):
        raise _out_of_range("friction_angle", phi, "must be in [0, 90) degrees")
    if not (isinstance(psi, (int, float)) and 0.0 <= psi <= phi):
        raise _out_of_range("dilatancy_angle", psi,
                            f"must be in [0, friction_angle = {phi!r}] degrees")
    if not (isinstance(c, (int, float)) and math.isfinite(c) and c >= 0.0):
        raise _out_of_range("cohesion", c, "must be finite and >= 0 Pa")
    if phi == 0.0 and c == 0.0:
        raise _out_of_range("cohesion", c, "must be > 0 Pa when friction_angle = 0 (no strength)")
    if not (isinstance(ts, (int, float)) and ts >= 0.0):  # nan fails here too
        raise _out_of_range("tensile_strength", ts, "must be >= 0 Pa (inf: no cut-off but the apex)")
    if matching not in MATCHINGS:
        raise ConfigError(f"parameter 'matching' = {matching!r} is not one of {', '.join(MATCHINGS)}")
    tp, tq = math.tan(math.radians(phi)), math.tan(math.radians(psi))
    sp, cp = math.sin(math.radians(phi)), math.cos(math.radians(phi))
    beta = tq / math.sqrt(9.0 + 12.0 * tq * tq)
    if matching == "plane-strain":
        root = math.sqrt(9.0 + 12.0 * tp * tp)
        alpha, k = tp / root, 3.0 * c / root
    else:
        s = math.sqrt(1.0 - 3.0 * beta * beta)
        alpha = sp / (3.0 * (s + beta * sp))
        k = c * cp * (1.0 - 3.0 * alpha * beta) / s
    apex = c * cp / sp if sp > 0.0 else math.inf
    return FrictionalConstants(phi, c, psi, ts, matching, alpha, k, beta, min(ts, apex), apex,
                               sp, cp, math.sin(math.radians(psi)))


# ----- Taichi scope -----
@ti.func
def plastic_strain_increment(trial, new, bulk, shear):
    """deps_p = C^-1 (trial - new) = tr(ds) / (9 K) I + dev(ds) / (2 G), ds = trial - new
    (tensor shear, zz included)."""
    ds = trial - new
    m = (ds[0] + ds[1] + ds[2]) / 3.0
    v = m / (3.0 * bulk)
    return ti.Vector([v + (ds[0] - m) / (2.0 * shear), v + (ds[1] - m) / (2.0 * shear),
                      v + (ds[2] - m) / (2.0 * shear), ds[3] / (2.0 * shear)])


@ti.func
def plastic_work(new, deps_p):
    """sigma_new : deps_p, the plastic work of the step per unit volume, J/m^3."""
    return contract(new, deps_p)


@ti.func
def equivalent_plastic_strain(deps_p):
    """sqrt(2/3 e_p : e_p) of the deviator e_p of deps_p (for a von Mises return it is the
    plastic work over sigma_0)."""
    m = (deps_p[0] + deps_p[1] + deps_p[2]) / 3.0
    return ti.sqrt(2.0 / 3.0 * ((deps_p[0] - m) ** 2 + (deps_p[1] - m) ** 2 + (deps_p[2] - m) ** 2
                                + 2.0 * deps_p[3] ** 2))


@ti.func
def drucker_prager_return(trial, bulk, shear, alpha, k, beta, p_t):
    """Return of the trial stress to the Drucker-Prager cone with its tension cut-off.

    ``p_t`` = min(tensile_strength, k / (3 alpha)) (inf: no cut-off; pass
    :attr:`FrictionalConstants.p_t`). Returns ``(new, region)``; region is one of ELASTIC,
    DP_CONE, DP_TENSION, DP_CORNER. In the (p, sqrt J2) plane the deviator keeps its direction:

    - cone: dl = f / (G + 9 K alpha beta), p = p* - 3 K beta dl, sqrt J2 = sqrt J2* - G dl,
      when that p <= p_t;
    - else the cut-off: p = p_t with the trial deviator when sqrt J2* <= k - 3 alpha p_t, or the
      corner (p_t, k - 3 alpha p_t), the apex when p_t = k / (3 alpha).
    """
    p = (trial[0] + trial[1] + trial[2]) / 3.0
    s = ti.Vector([trial[0] - p, trial[1] - p, trial[2] - p, trial[3]])
    tau = ti.sqrt(0.5 * (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]) + s[3] * s[3])
    f = tau + 3.0 * alpha * p - k
    new = trial
    region = ELASTIC
    if f > 0.0 or p > p_t:
        new_p = p
        new_tau = tau
        region = DP_CONE
        if f > 0.0:
            dl = f / (shear + 9.0 * bulk * alpha * beta)
            new_p = p - 3.0 * bulk * beta * dl
            new_tau = tau - shear * dl
        if new_p > p_t:  # p_t is finite here
            tau_c = k - 3.0 * alpha * p_t  # the cone's radius at the cut-off
            new_p = p_t
            if tau < tau_c:
                region = DP_TENSION
                new_tau = tau
            else:
                region = DP_CORNER
                new_tau = tau_c
        scale = 0.0
        if tau > 0.0:
            scale = new_tau / tau
        new = ti.Vector([new_p + s[0] * scale, new_p + s[1] * scale, new_p + s[2] * scale,
                         s[3] * scale])
    return new, region


@ti.func
def _mc_yield(a, b, sin_phi, cos_phi, cohesion):
    """(a - b) + (a + b) sin(phi) - 2 c cos(phi): a Mohr-Coulomb plane, a the major stress."""
    return (1.0 + sin_phi) * a - (1.0 - sin_phi) * b - 2.0 * cohesion * cos_phi


@ti.func
def _two_planes(st, fa, fb, Na, Nb, da, db):
    """The return to the edge of two active planes (yield gradients Na, Nb, flow directions
    da, db, trial values fa, fb): the 2x2 system [N_i . d_j] [dg_j] = [f_i] for the
    multipliers, then st - dg_a da - dg_b db."""
    a11, a12, a21, a22 = Na.dot(da), Na.dot(db), Nb.dot(da), Nb.dot(db)
    det = a11 * a22 - a12 * a21
    ga = (a22 * fa - a12 * fb) / det
    gb = (a11 * fb - a21 * fa) / det
    return st - ga * da - gb * db


@ti.func
def mohr_coulomb_principal(s1, s2, s3, bulk, shear, sin_phi, cos_phi, sin_psi, cohesion):
    """The return of ordered principal trial stresses s1 >= s2 >= s3: ``(t1, t2, t3, region)``.

    Main plane: dg = f / a, a = 4 G (1 + sin phi sin psi / 3) + 4 K sin phi sin psi, the stress
    moving along -D n, n = (1 + sin psi, 0, -(1 - sin psi)). When that breaks the order, the edge
    that breaks first ((1 - sin psi) s1 - 2 s2 + (1 + sin psi) s3 < 0: s1 = s2, else s2 = s3): two
    planes active, a 2x2 linear system for their multipliers. When the edge's point breaks the
    order too, the apex c cot(phi) (phi > 0)."""
    lam = bulk - 2.0 * shear / 3.0
    # the potential's gradients of the three planes in play and D n = lam tr(n) 1 + 2 G n
    na = ti.Vector([1.0 + sin_psi, 0.0, -(1.0 - sin_psi)])  # (s1, s3): the main plane
    nb = ti.Vector([0.0, 1.0 + sin_psi, -(1.0 - sin_psi)])  # (s2, s3): with s1 = s2
    nc = ti.Vector([1.0 + sin_psi, -(1.0 - sin_psi), 0.0])  # (s1, s2): with s2 = s3
    one = ti.Vector([1.0, 1.0, 1.0])
    da = lam * (2.0 * sin_psi) * one + 2.0 * shear * na
    db = lam * (2.0 * sin_psi) * one + 2.0 * shear * nb
    dc = lam * (2.0 * sin_psi) * one + 2.0 * shear * nc
    Na = ti.Vector([1.0 + sin_phi, 0.0, -(1.0 - sin_phi)])  # the yield planes' gradients
    Nb = ti.Vector([0.0, 1.0 + sin_phi, -(1.0 - sin_phi)])
    Nc = ti.Vector([1.0 + sin_phi, -(1.0 - sin_phi), 0.0])
    st = ti.Vector([s1, s2, s3])
    out = st
    region = ELASTIC
    fa = _mc_yield(s1, s3, sin_phi, cos_phi, cohesion)
    if fa > 0.0:
        region = MC_PLANE
        out = st - fa / Na.dot(da) * da
        if not (out[0] >= out[1] and out[1] >= out[2]):
            edge_ok = True
            if (1.0 - sin_psi) * s1 - 2.0 * s2 + (1.0 + sin_psi) * s3 < 0.0:
                region = MC_EDGE_COMPRESSION
                out = _two_planes(st, fa, _mc_yield(s2, s3, sin_phi, cos_phi, cohesion), Na, Nb, da, db)
                edge_ok = out[1] >= out[2]
            else:
                region = MC_EDGE_EXTENSION
                out = _two_planes(st, fa, _mc_yield(s1, s2, sin_phi, cos_phi, cohesion), Na, Nc, da, dc)
                edge_ok = out[0] >= out[1]
            if not edge_ok and sin_phi > 0.0:
                region = MC_APEX
                out = cohesion * cos_phi / sin_phi * one
    return out[0], out[1], out[2], region


@ti.func
def mohr_coulomb_return(trial, bulk, shear, sin_phi, cos_phi, sin_psi, cohesion):
    """Return of the plane-strain trial stress (xx, yy, zz, xy) to the Mohr-Coulomb pyramid.

    The in-plane principal stresses sm +- t (sm = (xx + yy)/2, t the in-plane radius) and sigma_zz
    are ordered, returned by :func:`mohr_coulomb_principal` and put back on the trial's principal
    axes (an isotropic return keeps them). Returns ``(new, region)``."""
    sm = 0.5 * (trial[0] + trial[1])
    dx = 0.5 * (trial[0] - trial[1])
    t = ti.sqrt(dx * dx + trial[3] * trial[3])
    a = sm + t  # in-plane major
    b = sm - t  # in-plane minor
    z = trial[2]
    # order (a, b, z) knowing a >= b; iz = the rank of z
    s1, s2, s3 = a, b, z
    iz = 2
    if z > a:
        s1, s2, s3 = z, a, b
        iz = 0
    elif z > b:
        s1, s2, s3 = a, z, b
        iz = 1
    t1, t2, t3, region = mohr_coulomb_principal(s1, s2, s3, bulk, shear, sin_phi, cos_phi,
                                                sin_psi, cohesion)
    new = trial
    if region != ELASTIC:
        na, nb, nz = t1, t2, t3
        if iz == 0:
            nz, na, nb = t1, t2, t3
        elif iz == 1:
            na, nz, nb = t1, t2, t3
        cx, cy = 1.0, 0.0  # cos 2theta, sin 2theta of the major in-plane axis
        if t > 0.0:
            cx, cy = dx / t, trial[3] / t
        nm = 0.5 * (na + nb)
        nt = 0.5 * (na - nb)
        new = ti.Vector([nm + nt * cx, nm - nt * cx, nz, nt * cy])
    return new, region


@ti.func
def drucker_prager_update(trial, bulk, shear, alpha, k, beta, p_t):
    """:func:`drucker_prager_return` with its plastic strain increment and plastic work per unit
    volume: ``(new, region, deps_p, work)``."""
    new, region = drucker_prager_return(trial, bulk, shear, alpha, k, beta, p_t)
    deps_p = plastic_strain_increment(trial, new, bulk, shear)
    return new, region, deps_p, plastic_work(new, deps_p)


@ti.func
def mohr_coulomb_update(trial, bulk, shear, sin_phi, cos_phi, sin_psi, cohesion):
    """:func:`mohr_coulomb_return` with its plastic strain increment and plastic work per unit
    volume: ``(new, region, deps_p, work)``."""
    new, region = mohr_coulomb_return(trial, bulk, shear, sin_phi, cos_phi, sin_psi, cohesion)
    deps_p = plastic_strain_increment(trial, new, bulk, shear)
    return new, region, deps_p, plastic_work(new, deps_p)
