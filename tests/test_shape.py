"""Linear shape functions: partition of unity, zero gradient sum, linear reproduction."""
import numpy as np
import taichi as ti

from taichi_mpm.method.basis import CELL_CENTRE, locate, weight_and_gradient

H = 0.37


def _evaluate(points: np.ndarray, origin=(-1.0, -2.0)):
    n = len(points)
    x = ti.Vector.field(2, float, n)
    N = ti.field(float, (n, 4))
    G = ti.Vector.field(2, float, (n, 4))
    Gc = ti.Vector.field(2, float, (n, 4))
    xi = ti.Vector.field(2, float, (n, 4))
    x.from_numpy(points)

    @ti.kernel
    def run():
        for p in range(n):
            base, fx = locate(x[p], ti.Vector(origin), 1.0 / H)
            for a, b in ti.static(ti.ndrange(2, 2)):
                k = a * 2 + b
                N[p, k], G[p, k] = weight_and_gradient(fx, a, b, 1.0 / H)
                _, Gc[p, k] = weight_and_gradient(ti.Vector(CELL_CENTRE), a, b, 1.0 / H)
                xi[p, k] = ti.Vector(origin) + (base + ti.Vector([a, b])) * H

    run()
    return N.to_numpy(), G.to_numpy(), Gc.to_numpy(), xi.to_numpy()


def test_partition_of_unity_and_linear_reproduction():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-0.9, 3.0, size=(200, 2))
    N, G, _, xi = _evaluate(pts)
    assert np.all(N >= 0.0)
    np.testing.assert_allclose(N.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    np.testing.assert_allclose(G.sum(axis=1), 0.0, rtol=0, atol=1e-12)
    # sum_i Phi_i x_i = x and sum_i x_i (x) G_i = identity
    np.testing.assert_allclose((N[:, :, None] * xi).sum(axis=1), pts, atol=1e-12)
    grad_x = np.einsum("pki,pkj->pij", xi, G)
    np.testing.assert_allclose(grad_x, np.broadcast_to(np.eye(2), grad_x.shape), atol=1e-12)


def test_centre_gradients():
    N, G, Gc, _ = _evaluate(np.array([[0.1, 0.2], [2.0, -1.5]]))
    # node order (a, b) = (0,0), (0,1), (1,0), (1,1): gradient (+-1/2h, +-1/2h)
    expected = 0.5 / H * np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]])
    for p in range(2):
        np.testing.assert_allclose(Gc[p], expected, rtol=1e-14)
