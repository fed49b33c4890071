"""A straightforward atomic-add MUSL step, the benchmark's yardstick (not used by the package).

The same physics as taichi_mpm's solver (linear shape functions, lumped mass, MUSL with
remap, small-strain elasticity with a plane-strain radial return, the scheme's shear
switches), written the plain way of Taichi's MPM examples: one parallel kernel per phase,
every point scattering to its four nodes with floating-point atomic adds, per-point
weights recomputed in each phase.
"""
import taichi as ti


@ti.data_oriented
class AtomicMUSL:
    """Points x (N, 2) seeded on a grid of nx x ny nodes with spacing h (origin 0)."""

    def __init__(self, x, mass, volume, nx, ny, h, E, nu, sigma_0, gravity, dt,
                 shear_strain_at_centre=False, shear_force_at_centre=False, clamp_column=0):
        n = len(x)
        self.n, self.nx, self.ny, self.h, self.dt = n, nx, ny, h, dt
        self.mu = E / (2 * (1 + nu))
        self.lam = E * nu / ((1 + nu) * (1 - 2 * nu))
        self.sigma_0, self.g = sigma_0, gravity
        self.ssc, self.sfc, self.clamp = shear_strain_at_centre, shear_force_at_centre, clamp_column
        self.x = ti.Vector.field(2, float, n)
        self.v = ti.Vector.field(2, float, n)
        self.s = ti.Vector.field(4, float, n)
        self.M = ti.field(float, n)
        self.V = ti.field(float, n)
        self.m = ti.field(float, (nx, ny))
        self.mv = ti.Vector.field(2, float, (nx, ny))
        self.f = ti.Vector.field(2, float, (nx, ny))
        self.vi = ti.Vector.field(2, float, (nx, ny))
        self.x.from_numpy(x)
        self.M.from_numpy(mass)
        self.V.from_numpy(volume)

    @ti.func
    def stencil(self, p, a, b, centre: ti.template()):
        X = self.x[p] / self.h
        base = ti.floor(X, ti.i32)
        fx = X - base
        if ti.static(centre):
            fx = ti.Vector([0.5, 0.5])
        wx = a * fx[0] + (1 - a) * (1.0 - fx[0])
        wy = b * fx[1] + (1 - b) * (1.0 - fx[1])
        return base + ti.Vector([a, b]), wx * wy, ti.Vector([(2 * a - 1) * wy, wx * (2 * b - 1)]) / self.h

    @ti.kernel
    def clear(self):
        for I in ti.grouped(self.m):
            self.m[I] = 0.0
            self.mv[I] = ti.Vector.zero(float, 2)
            self.f[I] = ti.Vector.zero(float, 2)

    @ti.kernel
    def p2g(self):
        for p in range(self.n):
            s = self.s[p]
            for a, b in ti.static(ti.ndrange(2, 2)):
                I, N, G = self.stencil(p, a, b, False)
                _, _, Gc = self.stencil(p, a, b, True)
                Gs = Gc if ti.static(self.sfc) else G
                self.m[I] += N * self.M[p]
                self.f[I] += -self.V[p] * ti.Vector([s[0] * G[0] + s[3] * Gs[1], s[3] * Gs[0] + s[1] * G[1]]) \
                    + N * self.M[p] * ti.Vector([0.0, -self.g])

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
            dv = ti.Vector.zero(float, 2)
            for a, b in ti.static(ti.ndrange(2, 2)):
                I, N, _ = self.stencil(p, a, b, False)
                dv += N * self.f[I]
            self.v[p] += self.dt * dv
            for a, b in ti.static(ti.ndrange(2, 2)):
                I, N, _ = self.stencil(p, a, b, False)
                self.mv[I] += N * self.M[p] * self.v[p]

    @ti.kernel
    def grid_vel(self):
        for I in ti.grouped(self.m):
            self.vi[I] = ti.Vector.zero(float, 2)
            if self.m[I] > 0 and I[0] > self.clamp:
                self.vi[I] = self.mv[I] / self.m[I]

    @ti.kernel
    def update(self):
        for p in range(self.n):
            de = ti.Vector.zero(float, 4)
            dx = ti.Vector.zero(float, 2)
            for a, b in ti.static(ti.ndrange(2, 2)):
                I, N, G = self.stencil(p, a, b, False)
                _, _, Gc = self.stencil(p, a, b, True)
                Gs = Gc if ti.static(self.ssc) else G
                v = self.vi[I]
                dx += N * v
                de += ti.Vector([G[0] * v[0], G[1] * v[1], 0.0, 0.5 * (Gs[1] * v[0] + Gs[0] * v[1])])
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
        self.p2g()
        self.grid_acc()
        self.g2p_remap()
        self.grid_vel()
        self.update()
