"""Every basis: partition of unity, zero gradient sum, linear reproduction, the reduced
(cell-centre) gradient, and the folded walls that make a clamp exact."""
import numpy as np
import pytest
import taichi as ti

from taichi_mpm.method.basis import BASES, GIMP, LINEAR, NO_WALL, tabulate
from taichi_mpm.method.integration import SELECTIVE_CONSISTENT

LHAT = 0.25  # GIMP half-width of 2 points per cell
WALL = 5  # node index of the wall in the walled cases


def _evaluate(basis, X, lo=NO_WALL):
    """N (n, S, S), grad N (n, S, S, 2), G_ic (n, S, S, 2) and node coordinates (n, S, S, 2)
    in grid units (h = 1) at grid coordinates X (n, 2); wall at node ``lo`` on axis 0."""
    n, S = len(X), basis.stencil
    xf = ti.Vector.field(2, float, n)
    first = ti.Vector.field(2, ti.i32, n)
    W = ti.Matrix.field(8, S, float, n)
    xf.from_numpy(X)
    walls = ((lo, NO_WALL), (NO_WALL, NO_WALL))
    has_wall = (lo != NO_WALL, False)

    @ti.kernel
    def run():
        for p in range(n):
            first[p], W[p] = tabulate(basis, SELECTIVE_CONSISTENT, xf[p], LHAT, walls, has_wall)

    run()
    w, base = W.to_numpy(), first.to_numpy()
    N = np.einsum("pa,pb->pab", w[:, 0], w[:, 2])
    G = np.stack([np.einsum("pa,pb->pab", w[:, 1], w[:, 2]),
                  np.einsum("pa,pb->pab", w[:, 0], w[:, 3])], axis=-1)
    Gc = np.stack([np.einsum("pa,pb->pab", w[:, 5], w[:, 6]),
                   np.einsum("pa,pb->pab", w[:, 4], w[:, 7])], axis=-1)
    k = np.arange(S)
    xi = np.stack(np.broadcast_arrays(base[:, 0, None, None] + k[None, :, None],
                                      base[:, 1, None, None] + k[None, None, :]), axis=-1)
    return N, G, Gc, xi.astype(float)


def _reproduction(N, G, Gc, xi, X):
    np.testing.assert_allclose(N.sum(axis=(1, 2)), 1.0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(G.sum(axis=(1, 2)), 0.0, rtol=0, atol=1e-13)
    np.testing.assert_allclose(Gc.sum(axis=(1, 2)), 0.0, rtol=0, atol=1e-13)
    # sum_i N_i x_i = x and sum_i x_i (x) grad N_i = I, for G and for G_ic
    np.testing.assert_allclose(np.einsum("pab,pabd->pd", N, xi), X, rtol=0, atol=1e-12)
    eye = np.broadcast_to(np.eye(2), (len(X), 2, 2))
    np.testing.assert_allclose(np.einsum("pabi,pabj->pij", xi, G), eye, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("pabi,pabj->pij", xi, Gc), eye, rtol=0, atol=1e-12)


@pytest.mark.parametrize("basis", list(BASES), ids=lambda b: b.label)
def test_partition_of_unity_and_linear_reproduction(basis):
    X = np.random.default_rng(1).uniform(3.0, 12.0, size=(400, 2))
    N, G, Gc, xi = _evaluate(basis, X)
    assert np.all(N >= -1e-15)
    _reproduction(N, G, Gc, xi, X)


@pytest.mark.parametrize("basis", list(BASES), ids=lambda b: b.label)
def test_the_folded_wall_keeps_reproduction_and_clamps_exactly(basis):
    # points on the material side of a wall at node 5, right up to it
    rng = np.random.default_rng(2)
    X = np.stack([WALL + rng.uniform(0.0, 2.5, 400), rng.uniform(3.0, 9.0, 400)], axis=1)
    N, G, Gc, xi = _evaluate(basis, X, lo=WALL)
    assert np.all(N >= -1e-15)  # the fold keeps the functions non-negative on this side
    assert np.all(N[xi[..., 0] < WALL] == 0.0)  # ghost nodes carry nothing
    _reproduction(N, G, Gc, xi, X)
    # on the wall only the wall node's functions are non-zero: a fixed wall node makes the
    # velocity there zero, whatever the stencil width (N_j - N_mirror(j) = 0 up to the
    # round-off of evaluating the two equal values by different polynomial pieces)
    on_wall = np.stack([np.full(50, float(WALL)), rng.uniform(3.0, 9.0, 50)], axis=1)
    N, _, _, xi = _evaluate(basis, on_wall, lo=WALL)
    assert np.abs(N[xi[..., 0] != WALL]).max() < 1e-15


def test_weights_agree_with_the_piecewise_kernels():
    # the closed forms used in the kernels against the basis's own piecewise functions ('at')
    X = np.random.default_rng(3).uniform(3.0, 12.0, size=(300, 2))
    for basis in BASES:
        n, S = len(X), basis.stencil
        xf = ti.field(float, n)
        out = ti.Vector.field(4 * S, float, n)
        xf.from_numpy(X[:, 0])

        @ti.kernel
        def run():
            for p in range(n):
                b, w, dw = basis.weights(xf[p], LHAT)
                w2, dw2 = basis.at(xf[p], b, LHAT)
                for k in ti.static(range(S)):
                    out[p][k], out[p][S + k] = w[k], dw[k]
                    out[p][2 * S + k], out[p][3 * S + k] = w2[k], dw2[k]

        run()
        v = out.to_numpy()
        np.testing.assert_allclose(v[:, :2 * S], v[:, 2 * S:], rtol=0, atol=1e-14,
                                   err_msg=basis.label)


def test_reduced_gradients_are_defined_per_basis():
    h = 1.0
    # linear: the paper's G_ic = (+-1/2h, +-1/2h) of the host cell, wherever the point lies in it
    X = np.array([[4.1, 7.2], [4.9, 7.9]])
    _, _, Gc, _ = _evaluate(LINEAR, X)
    expected = 0.5 / h * np.array([[[-1, -1], [-1, 1]], [[1, -1], [1, 1]]])
    for p in range(2):
        np.testing.assert_allclose(Gc[p], expected, rtol=1e-14)
    # GIMP: a particle domain inside one cell has the linear G_ic of that cell (GeoTaichi's
    # centre factor is 1/2 there); one straddling a cell edge blends the two cells
    X = np.array([[4.5, 7.5]])
    _, _, Gc_gimp, xi = _evaluate(GIMP, X)
    lin = {(a, b): 0.5 * np.array([2 * a - 1, 2 * b - 1]) for a in (0, 1) for b in (0, 1)}
    for a in range(3):
        for b in range(3):
            key = (int(xi[0, a, b, 0]) - 4, int(xi[0, a, b, 1]) - 7)
            np.testing.assert_allclose(Gc_gimp[0, a, b], lin.get(key, np.zeros(2)), atol=1e-14)
    _, _, Gc_edge, _ = _evaluate(GIMP, np.array([[5.1, 7.5]]))
    assert np.count_nonzero(np.abs(Gc_edge[0]).sum(-1) > 1e-14) == 6  # both cells' nodes
    # B-splines: the gradient at the nearest point of the span's reduced Gauss rule
    gauss = {"bspline2": (lambda x: np.floor(x + 0.5) + np.where(x >= np.floor(x + 0.5), 1, -1)
                          * 0.5 / np.sqrt(3)),
             "bspline3": (lambda x: np.floor(x) + 0.5 + np.clip(
                 np.round((x - np.floor(x) - 0.5) / (0.5 * np.sqrt(0.6))), -1, 1) * 0.5 * np.sqrt(0.6))}
    X = np.random.default_rng(4).uniform(3.0, 12.0, size=(100, 2))
    for label, point in gauss.items():
        basis = BASES.from_label(label)
        _, _, Gc, _ = _evaluate(basis, X)
        _, G_at, _, _ = _evaluate(basis, point(X))  # the gradient evaluated at that point
        # (same stencil: the Gauss point lies in the particle's span)
        np.testing.assert_allclose(Gc, G_at, rtol=0, atol=1e-13, err_msg=label)
