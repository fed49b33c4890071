"""Integration schemes: only what differs between them.

A scheme is a set of switches read with ``ti.static`` inside the kernels, so
Taichi compiles one lean kernel per scheme. The shape-function gradient of node
i is ``G_ip`` at the material point and ``G_ic`` at the centre of the cell that
holds the point.

- ``standard``: Scheme 1 of Andersen, Andersen & Damkilde (NSCM-22, 2009), the
  usual MPM (Sulsky et al. 1994): every strain-increment and internal-force
  component uses ``G_ip``.
- ``selective``: Scheme 2 of that paper as written: the shear strain increment
  uses ``G_ic`` (the bilinear cell's parasitic bending shear vanishes at the
  centre); the normal increments and the whole internal force keep ``G_ip``,
  so the discrete operator is no longer symmetric.
- ``selective-consistent``: as ``selective`` and also the shear part of the
  internal force uses ``G_ic`` (the transpose of the strain operator), as
  selective integration does in FEM; METHOD.md section 3.
- ``bbar``: the volumetric companion (B-bar, Hughes 1980): the in-plane dilatation
  increment is taken from ``G_ic``, the deviatoric part from ``G_ip``
  (``deps_xx += (theta_c - theta_p)/2``, same for yy, so eps_zz = 0 stays exact in
  plane strain); the internal force is its transpose, ``-V (sigma . G_ip +
  (sigma_xx + sigma_yy)/2 (G_ic - G_ip))``. Aimed at volumetric locking of isochoric
  plastic flow in plane strain.
- ``selective-bbar``: ``selective-consistent`` and ``bbar`` together.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass


@dataclass(frozen=True)
class SchemeSpec:
    """Compile-time switches of the strain and force operators."""

    shear_strain_at_centre: bool  # delta eps_xy from G_ic instead of G_ip
    shear_force_at_centre: bool  # sigma_xy part of f_int from G_ic instead of G_ip
    volumetric_at_centre: bool = False  # in-plane dilatation (strain and force) from G_ic


class Scheme(enum.Enum):
    """Named integration schemes; pass a member as a ``ti.template()`` argument."""

    STANDARD = SchemeSpec(shear_strain_at_centre=False, shear_force_at_centre=False)
    SELECTIVE = SchemeSpec(shear_strain_at_centre=True, shear_force_at_centre=False)
    SELECTIVE_CONSISTENT = SchemeSpec(shear_strain_at_centre=True, shear_force_at_centre=True)
    BBAR = SchemeSpec(shear_strain_at_centre=False, shear_force_at_centre=False,
                      volumetric_at_centre=True)
    SELECTIVE_BBAR = SchemeSpec(shear_strain_at_centre=True, shear_force_at_centre=True,
                                volumetric_at_centre=True)

    @property
    def label(self) -> str:
        """The name used on the command line and in outputs."""
        return self.name.lower().replace("_", "-")

    @classmethod
    def from_label(cls, label: str) -> "Scheme":
        """The member named ``label`` (e.g. ``"selective-consistent"``)."""
        for member in cls:
            if member.label == label:
                return member
        from ..config import suggest

        valid = [m.label for m in cls]
        raise ValueError(f"unknown scheme '{label}'{suggest(label, valid)}: must be one of "
                         f"{', '.join(valid)}")


SCHEME_HELP: dict[Scheme, str] = {
    Scheme.STANDARD: "paper's Scheme 1: all strain and force components at the point (G_ip)",
    Scheme.SELECTIVE: "paper's Scheme 2: shear strain increment from cell-centre gradients (G_ic)",
    Scheme.SELECTIVE_CONSISTENT: "Scheme 2 plus the shear part of the internal force from G_ic",
    Scheme.BBAR: "B-bar: in-plane dilatation (strain and force) from G_ic, deviator from G_ip",
    Scheme.SELECTIVE_BBAR: "selective-consistent and bbar together",
}
