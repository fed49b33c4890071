"""Straightforward atomic-add MUSL for every basis, the benchmark's yardstick (not used by the package).

The physics of taichi_mpm's default method (MUSL with remap, FLIP, standard integration,
lumped mass, small-strain elasticity with the plane-strain radial return, gravity ramped
linearly over ``ramp_time``) for the bases ``linear``, ``gimp``, ``bspline2`` and ``bspline3``,
written the plain way of Taichi's mpm88 example: one parallel kernel per phase, every point
scattering to its S x S nodes with floating-point atomic adds, the point's 1-D weights and
their derivatives computed once per point per kernel from its fractional position (interior
formulas only: no wall folding; a clamped support just zeroes the nodes x <= 0).

Points ``x`` (N, 2) are given relative to the grid origin (node (0, 0) at x = 0); the grid has
nx x ny nodes with spacing h.
"""
import taichi as ti

STENCIL = {"linear": 2, "gimp": 3, "bspline2": 3, "bspline3": 4}


@ti.data_oriented
class AtomicMUSL:
    """One MUSL/FLIP/standard step of ``basis`` per :meth:`step`, atomic-add scatter."""

    def __init__(self, basis, x, mass, volume, nx, ny, h, E, nu, sigma_0, gravity, ramp_time, dt,
                 clamp_column=None, lhat=0.25):
        if basis not in STENCIL:
            raise ValueError(f"unknown basis '{basis}': one of {', '.join(STENCIL)}")
        n = len(x)
        self.basis, self.S = basis, STENCIL[basis]
        self.n, self.nx, self.ny, self.h, self.inv_h, self.dt = n, nx, ny, h, 1.0 / h, dt
        self.mu = E / (2 * (1 + nu))
        self.lam = E * nu / ((1 + nu) * (1 - 2 * nu))
        self.sigma_0, self.g, self.ramp = sigma_0, gravity, ramp_time
        self.clamp = -(1 << 30) if clamp_column is None else clamp_column
        self.lhat = lhat  # GIMP particle half-width, cells
        self.n_steps = 0
        self.x = ti.Vector.field(2, float, n)
        self.v = ti.Vector.field(2, float, n)
        self.s = ti.Vector.field(4, float, n)  # stress xx, yy, zz, xy
        self.M = ti.field(float, n)
        self.V = ti.field(float, n)
        self.m = ti.field(float, (nx, ny))
        self.mv = ti.Vector.field(2, float, (nx, ny))
        self.f = ti.Vector.field(2, float, (nx, ny))  # force, then acceleration
        self.vi = ti.Vector.field(2, float, (nx, ny))
        self.x.from_numpy(x)
        self.M.from_numpy(mass)
        self.V.from_numpy(volume)

    # ----- the 1-D weights of one point, mpm88 style -----
    @ti.func
    def weights(self, p):
        """First node, weights w[k, d] and derivatives dw[k, d] (per cell) of point p."""
        X = self.x[p] * self.inv_h
        if ti.static(self.basis == "linear"):
            base = ti.floor(X, ti.i32)
            fx = X - base
            w = ti.Matrix.rows([1.0 - fx, fx])
            dw = ti.Matrix([[-1.0, -1.0], [1.0, 1.0]])
            return base, w, dw
        elif ti.static(self.basis == "bspline2"):
            base = ti.floor(X - 0.5, ti.i32)
            fx = X - base
            w = ti.Matrix.rows([0.5 * (1.5 - fx) ** 2, 0.75 - (fx - 1.0) ** 2, 0.5 * (fx - 0.5) ** 2])
            dw = ti.Matrix.rows([fx - 1.5, -2.0 * (fx - 1.0), fx - 0.5])
            return base, w, dw
        elif ti.static(self.basis == "bspline3"):
            base = ti.floor(X, ti.i32) - 1
            fx = X - base  # distances fx, fx - 1, 2 - fx, 3 - fx to the four nodes
            d1 = fx - 1.0
            d2 = 2.0 - fx
            w = ti.Matrix.rows([(2.0 - fx) ** 3 / 6.0, 0.5 * d1 ** 3 - d1 * d1 + 2.0 / 3.0,
                                0.5 * d2 ** 3 - d2 * d2 + 2.0 / 3.0, (fx - 1.0) ** 3 / 6.0])
            dw = ti.Matrix.rows([-0.5 * (2.0 - fx) ** 2, (1.5 * d1 - 2.0) * d1, -(1.5 * d2 - 2.0) * d2,
                                 0.5 * (fx - 1.0) ** 2])
            return base, w, dw
        else:  # uGIMP, half-width lhat cells
            base = ti.floor(X + 0.5, ti.i32) - 1
            l = self.lhat
            w = ti.Matrix.zero(float, 3, 2)
            dw = ti.Matrix.zero(float, 3, 2)
            for k in ti.static(range(3)):
                xi = X - (base + k)
                for d in ti.static(range(2)):
                    a = ti.abs(xi[d])
                    if a < l:
                        w[k, d] = 1.0 - (xi[d] * xi[d] + l * l) / (2.0 * l)
                        dw[k, d] = -xi[d] / l
                    elif a < 1.0 - l:
                        w[k, d] = 1.0 - a
                        dw[k, d] = -ti.math.sign(xi[d])
                    elif a < 1.0 + l:
                        r = 1.0 + l - a
                        w[k, d] = r * r / (4.0 * l)
                        dw[k, d] = -ti.math.sign(xi[d]) * r / (2.0 * l)
            return base, w, dw

    @ti.func
    def shape(self, w, dw, i: ti.template(), j: ti.template()):
        return w[i, 0] * w[j, 1], ti.Vector([dw[i, 0] * w[j, 1], w[i, 0] * dw[j, 1]]) * self.inv_h

    # ----- one kernel per phase -----
    @ti.kernel
    def clear(self):
        for I in ti.grouped(self.m):
            self.m[I] = 0.0
            self.mv[I] = ti.Vector.zero(float, 2)
            self.f[I] = ti.Vector.zero(float, 2)

    @ti.kernel
    def p2g(self, t: float):
        ramp = 1.0
        if ti.static(self.ramp > 0.0):
            ramp = ti.min(t / self.ramp, 1.0)
        b = ti.Vector([0.0, -self.g * ramp])
        for p in range(self.n):
            base, w, dw = self.weights(p)
            s = self.s[p]
            for i, j in ti.static(ti.ndrange(self.S, self.S)):
                N, G = self.shape(w, dw, i, j)
                I = base + ti.Vector([i, j])
                self.m[I] += N * self.M[p]
                self.f[I] += -self.V[p] * ti.Vector([s[0] * G[0] + s[3] * G[1], s[3] * G[0] + s[1] * G[1]]) \
                    + N * self.M[p] * b

    @ti.kernel
    def grid_acc(self):
        for I in ti.grouped(self.m):
            if self.m[I] > 0:
                self.f[I] /= self.m[I]
            if I[0] <= self.clamp:
                self.f[I] = ti.Vector.zero(float, 2)

    @ti.kernel
    def g2p_remap(self):
        for p in range(self.n):
            base, w, dw = self.weights(p)
            dv = ti.Vector.zero(float, 2)
            for i, j in ti.static(ti.ndrange(self.S, self.S)):
                N, _ = self.shape(w, dw, i, j)
                dv += N * self.f[base + ti.Vector([i, j])]
            v = self.v[p] + self.dt * dv
            self.v[p] = v
            for i, j in ti.static(ti.ndrange(self.S, self.S)):
                N, _ = self.shape(w, dw, i, j)
                self.mv[base + ti.Vector([i, j])] += N * self.M[p] * v

    @ti.kernel
    def grid_vel(self):
        for I in ti.grouped(self.m):
            self.vi[I] = ti.Vector.zero(float, 2)
            if self.m[I] > 0 and I[0] > self.clamp:
                self.vi[I] = self.mv[I] / self.m[I]

    @ti.kernel
    def update(self):
        for p in range(self.n):
            base, w, dw = self.weights(p)
            de = ti.Vector.zero(float, 4)
            dx = ti.Vector.zero(float, 2)
            for i, j in ti.static(ti.ndrange(self.S, self.S)):
                N, G = self.shape(w, dw, i, j)
                v = self.vi[base + ti.Vector([i, j])]
                dx += N * v
                de += ti.Vector([G[0] * v[0], G[1] * v[1], 0.0, 0.5 * (G[1] * v[0] + G[0] * v[1])])
            de *= self.dt
            tr = de[0] + de[1]
            s = self.s[p] + ti.Vector([self.lam * tr + 2 * self.mu * de[0], self.lam * tr + 2 * self.mu * de[1],
                                       self.lam * tr, 2 * self.mu * de[3]])
            q = ti.sqrt(0.5 * ((s[0] - s[1]) ** 2 + (s[1] - s[2]) ** 2 + (s[2] - s[0]) ** 2) + 3 * s[3] ** 2)
            if q > self.sigma_0:
                pm = (s[0] + s[1] + s[2]) / 3
                k = self.sigma_0 / q
                s = ti.Vector([pm + (s[0] - pm) * k, pm + (s[1] - pm) * k, pm + (s[2] - pm) * k, s[3] * k])
            self.s[p] = s
            self.x[p] += self.dt * dx
            self.V[p] *= 1 + tr

    def step(self):
        self.clear()
        self.p2g(self.n_steps * self.dt)
        self.grid_acc()
        self.g2p_remap()
        self.grid_vel()
        self.update()
        self.n_steps += 1


def from_config(basis: str, cfg, solver) -> AtomicMUSL:
    """The reference for the points and grid of ``cfg`` as taichi_mpm seeds them, with the
    solver's time step; clamped support: nodes x <= 0 fixed."""
    from taichi_mpm.config import Support
    from taichi_mpm.problems.registry import grid_spec, seed_points

    grid = grid_spec(cfg)
    pts = seed_points(cfg)
    clamp = round(-grid.origin[0] / cfg.cell_size) if cfg.support is Support.CLAMPED_LEFT else None
    return AtomicMUSL(basis, pts["x"] - grid.origin, pts["mass"], pts["volume"], *grid.shape,
                      cfg.cell_size, cfg.youngs_modulus, cfg.poisson_ratio, cfg.yield_stress,
                      cfg.gravity, cfg.ramp_time, solver.dt, clamp_column=clamp,
                      lhat=0.5 / cfg.points_per_cell)
