"""Linear (bilinear, 4-node) shape functions on a square background grid.

Written once, used by every transfer. A point at ``x`` lies in the cell whose
lower-left node is ``base``; ``fx`` in [0, 1)^2 is its position inside that
cell in cell units. Node ``(a, b)``, a, b in {0, 1}, of that cell has
``Phi = w_a(fx_0) w_b(fx_1)`` with ``w_0(s) = 1 - s``, ``w_1(s) = s``.
"""

import taichi as ti

STENCIL = 2  # nodes per direction that a point talks to

CELL_CENTRE = (0.5, 0.5)  # fx of the cell centre, where G_ic is taken


@ti.func
def locate(x, origin, inv_h):
    """Lower-left node index of the cell holding ``x`` and the local coordinate fx."""
    X = (x - origin) * inv_h
    base = ti.floor(X, ti.i32)
    return base, X - base


@ti.func
def weight_and_gradient(fx, a, b, inv_h):
    """Phi_i and grad Phi_i (1/m) of node (a, b), a, b in {0, 1}, of the cell at local
    coordinate fx: w_a(s) = a s + (1 - a)(1 - s), w_a'(s) = 2a - 1 (folds to constants
    when a, b are compile-time)."""
    wx = a * fx[0] + (1 - a) * (1.0 - fx[0])
    wy = b * fx[1] + (1 - b) * (1.0 - fx[1])
    return wx * wy, ti.Vector([(2 * a - 1) * wy, wx * (2 * b - 1)]) * inv_h
