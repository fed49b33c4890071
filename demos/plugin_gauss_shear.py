"""A user's own integration rule, registered without editing the package.

Shear strain (and its force) from the nearest of the host cell's 2x2 Gauss points instead of
its centre. Run it against the built-ins:

    taichi-mpm compare cantilever-elastic --plugin demos/plugin_gauss_shear.py \
        --methods standard,selective-consistent,gauss-shear --out out/gauss
"""
import taichi as ti

from taichi_mpm.method.plugins import Integration, register

OFFSET = 0.5 / 3 ** 0.5  # the 2-point Gauss points sit this far from the cell centre, in cells


@ti.func
def nearest_gauss_point(X, base):
    """Grid coordinate of the host cell's Gauss point nearest the particle at X."""
    centre = ti.floor(X) + 0.5
    return centre + ti.select(X >= centre, OFFSET, -OFFSET)


register(Integration("gauss-shear", "shear strain and force at the nearest 2x2 Gauss point",
                     shear_strain_at_centre=True, shear_force_at_centre=True,
                     reduced_point=nearest_gauss_point))
