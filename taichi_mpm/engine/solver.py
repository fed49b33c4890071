"""The explicit MUSL step of Andersen, Andersen & Damkilde (NSCM-22, 2009), Eqs. 2-4.

One step, in the order of METHOD.md section 2 (node i, point p):

1. point to grid: m_i = sum_p M_p Phi_ip;
   f_i = -sum_p V_p sigma_p . G_ip + sum_p M_p b(t) Phi_ip
2. grid: a_i = f_i / m_i, zero on fixed dofs
3. grid to point: v_p += dt sum_i a_i Phi_ip
4. remap: m_i v_i = sum_p M_p v_p Phi_ip, zero on fixed dofs
5. strain increment: deps_p = dt/2 sum_i (G_ip (x) v_i + v_i (x) G_ip); the
   scheme may take the shear part from G_ic (see :mod:`taichi_mpm.method.integration`)
6. stress update by the material (:mod:`taichi_mpm.method.materials`)
7. x_p += dt sum_i v_i Phi_ip and V_p *= 1 + tr deps_p, with the *remapped*
   v_i of step 4 (Sulsky et al. 1995 move points with the unremapped grid
   velocity instead; we follow METHOD.md literally, which also makes the P2G
   momentum of step 1 unnecessary: nothing reads it).

Glossary: x_p, v_p, M_p, V_p, sigma_p: point position, velocity, mass, volume,
stress (xx, yy, zz, xy); m_i, v_i, f_i: nodal mass, velocity, force;
Phi_ip = Phi_i(x_p), G_ip = grad Phi_i(x_p), G_ic = grad Phi_i at the centre of
the cell holding p; b(t): body force per unit mass; dt: time step.

Energy bookkeeping per point: wg_p += M_p b(t) . dx_p (work of gravity) and
diss_p += V_p sigma_new : (deps - C^-1 dsigma) (plastic dissipation), so that
kinetic + strain + dissipation - gravity work is the balance error.

Every phase is a ``@ti.func`` of one point or one node, and the two transfers to
the grid are written once as the contribution of one point to one node. Three
kernel paths (:class:`KernelPath`) call them:

- ``FUSED``: many steps inside one kernel launch with serial loops, the CPU default on
  one thread and up to 65,536 points: the launch cost of a parallel loop (~0.1 ms) would
  dominate small problems, and serial loops compile without atomics (about 20 M
  point-updates/s on one thread at every size measured, benchmarks/README.md);
- ``SCATTER``: one parallel kernel per phase, points scatter to nodes with atomic adds
  (the straightforward MPM; the right choice on a GPU);
- ``COLOURED``: large problems on the CPU bin the points by cell every step (a counting
  sort with a cell-to-point index) and transfer to the grid cell by cell in four colours
  (cells two apart share no node), so the transfers need no floating-point atomics and
  every point is visited once per transfer.
"""

import enum
import logging
from dataclasses import dataclass

import taichi as ti

from ..config import Config, Plane
from ..method.materials import (compliance, contract, elastic_increment, plane_stress_return,
                        radial_return)
from ..method.integration import Scheme
from ..method.basis import CELL_CENTRE, locate, weight_and_gradient
from .state import Snapshot, State

log = logging.getLogger(__name__)

# On the CPU the fused serial kernel is the fastest single-thread path at every size measured
# (about 20 M point-updates/s from 256 to 1M points, benchmarks/README.md); with more threads
# the coloured parallel path overtakes it once launch costs are amortised.
FUSED_MAX_POINTS = 65536


class KernelPath(enum.Enum):
    """How one step is launched (results agree to round-off)."""

    FUSED = "fused"
    SCATTER = "scatter"
    COLOURED = "coloured"


def default_path(n_points: int) -> KernelPath:
    """On the CPU: FUSED on one thread or up to FUSED_MAX_POINTS, else COLOURED.
    On a GPU: SCATTER (hardware atomics, thousands of threads)."""
    cfg = ti.lang.impl.current_cfg()
    if cfg.arch not in (ti.x64, ti.arm64):
        return KernelPath.SCATTER
    if cfg.cpu_max_num_threads == 1 or n_points <= FUSED_MAX_POINTS:
        return KernelPath.FUSED
    return KernelPath.COLOURED
MAX_STEPS_PER_LAUNCH = 1 << 20
# Parallel point loops hand each thread blocks of this many points run as an inner serial
# loop: the CPU backend calls the parallel body once per index through a pointer, which
# costs more than the body itself for MPM's short per-point work.
POINT_BLOCK = 256

BAD_NONFINITE = 1
BAD_LEFT_GRID = 2


@dataclass(frozen=True)
class Totals:
    """Global measures of the current state."""

    kinetic: float  # J
    strain: float  # J, elastic strain energy 1/2 sigma : C^-1 sigma V
    gravity_work: float  # J, work done by the body force so far
    plastic_dissipation: float  # J
    damping_dissipation: float  # J, kinetic energy removed by the (optional) damping
    tip_deflection: float  # m, see scenarios.tip_weights

    @property
    def balance_error(self) -> float:
        """kinetic + strain + dissipation (plastic and damping) - gravity work, J."""
        return (self.kinetic + self.strain + self.plastic_dissipation + self.damping_dissipation
                - self.gravity_work)


@ti.data_oriented
class Solver:
    """Owns a :class:`State` and the kernels of one step for one scheme."""

    def __init__(self, config: Config, scheme: Scheme, state: State,
                 path: KernelPath | None = None, dt: float | None = None) -> None:
        self.config = config
        self.scheme = scheme
        self.state = state
        # dt overrides config.time_step, unchecked: only for stability studies past h / c
        self.dt = config.time_step if dt is None else dt
        self.step_count = 0
        self.path = default_path(state.n_points) if path is None else path
        nx, ny = state.grid.shape
        self._n_cells = (nx - 1) * (ny - 1)
        self._bin_in_update = self.path is KernelPath.COLOURED
        if self._bin_in_update:
            self._cell_count = ti.field(ti.i32, self._n_cells)  # points per cell
            self._cell_start = ti.field(ti.i32, self._n_cells + 1)  # first slot of each cell
            self._cell_p = ti.field(ti.i32, state.n_points)  # cell of each point
            self._slot_p = ti.field(ti.i32, state.n_points)  # rank of the point in its cell
            self._order = ti.field(ti.i32, state.n_points)  # point indices sorted by cell
        self._totals = ti.field(float, 6)
        # compile-time constants of the kernels
        g = state.grid
        self._origin = g.origin
        self._inv_h = 1.0 / g.cell_size
        self._nodes = g.shape
        self._lam = config.lame_lambda
        self._mu = config.shear_modulus
        self._plane_strain = config.plane is Plane.STRAIN
        self._plastic = config.is_plastic
        self._sigma_0 = config.yield_stress if config.is_plastic else 0.0

    @property
    def time(self) -> float:
        """Simulated time reached, s."""
        return self.step_count * self.dt

    # ----- Python scope -----
    def advance(self, n_steps: int) -> None:
        """Run ``n_steps`` explicit steps."""
        while n_steps > 0:
            n = min(n_steps, MAX_STEPS_PER_LAUNCH)
            if self.path is KernelPath.FUSED:
                self._advance_fused(n, self.step_count, self.scheme)
            else:
                if self.path is KernelPath.COLOURED:
                    self._count_points(self.state.n_points, self._n_cells)
                for k in range(n):
                    self._step_parallel(self.step_count + k)
            self.step_count += n
            n_steps -= n

    def _step_parallel(self, step: int, n_points: int | None = None, n_rows: int | None = None) -> None:
        n_p = self.state.n_points if n_points is None else n_points
        n_x = self._nodes[0] if n_rows is None else n_rows
        if self.path is KernelPath.COLOURED:
            self._sort_points(n_p, 0 if n_points == 0 else self._n_cells)
            self._p2g_coloured(n_x, step, self.scheme)
            self._g2p(n_p)
            self._remap_coloured(n_x)
        else:
            self._clear_grid(n_x)
            self._p2g(n_p, step, self.scheme)
            self._grid_acceleration(n_x)
            self._g2p_remap(n_p)
            self._grid_velocity(n_x)
        self._update_points(n_p, step, self.scheme)

    def compile(self) -> None:
        """Compile every kernel of this solver by launching each on no work."""
        if self.path is KernelPath.FUSED:
            self._advance_fused(0, self.step_count, self.scheme)
        else:
            if self.path is KernelPath.COLOURED:
                self._count_points(0, 0)
            self._step_parallel(self.step_count, 0, 0)
        self._measure()
        ti.sync()

    def sync(self) -> None:
        """Wait for launched kernels (for honest wall-clock timing)."""
        ti.sync()

    def measure(self) -> Totals:
        """Energies and tip deflection of the current state."""
        self._measure()
        k, u, w, d, dd, tip = (float(v) for v in self._totals.to_numpy())
        return Totals(kinetic=k, strain=u, gravity_work=w, plastic_dissipation=d,
                      damping_dissipation=dd, tip_deflection=tip)

    def failure(self) -> tuple[int, str] | None:
        """``(step, reason)`` of the first step that went bad, or None."""
        reason = int(self.state.bad_reason[None])
        if reason == 0:
            return None
        words = []
        if reason & BAD_NONFINITE:
            words.append("non-finite stress, velocity or position")
        if reason & BAD_LEFT_GRID:
            words.append("a material point left the grid")
        return int(self.state.first_bad_step[None]) + 1, " and ".join(words)

    def snapshot(self) -> Snapshot:
        """Numpy copy of the point state at the current time."""
        return self.state.snapshot(self.time, self.step_count)

    def restore(self, snap: Snapshot) -> None:
        """Continue from ``snap`` (a snapshot of this model taken at step ``snap.step``)."""
        self.state.restore(snap)
        self.step_count = snap.step

    # ----- phase functions: one point or one node -----
    @ti.func
    def _time(self, step):
        return step * self.dt

    @ti.func
    def _body_force(self, step):
        """b(t): gravity in -y, ramped linearly over ramp_time, then held."""
        ramp = 1.0
        if ti.static(self.config.ramp_time > 0.0):
            ramp = ti.min(self._time(step) / self.config.ramp_time, 1.0)
        return ti.Vector([0.0, -self.config.gravity * ramp])

    @ti.func
    def _cell(self, x):
        """Base node and local coordinate of x, base clamped into the grid."""
        base, fx = locate(x, ti.Vector(self._origin), self._inv_h)
        hi = ti.Vector([self._nodes[0] - 2, self._nodes[1] - 2])
        return ti.max(ti.min(base, hi), 0), fx

    @ti.func
    def _clear_node(self, I):
        s = self.state
        s.m_i[I] = 0.0
        s.mv_i[I] = ti.Vector.zero(float, 2)
        s.f_i[I] = ti.Vector.zero(float, 2)

    @ti.func
    def _p2g_contribution(self, p, fx, a, c, b, scheme: ti.template()):
        """Mass N M_p and force -V_p sigma_p . G + N M_p b that point p gives node (a, c) of
        its cell (the shear part of the stress paired with G_ic when the scheme says so)."""
        s = self.state
        sig = s.sigma_p[p]
        N, G = weight_and_gradient(fx, a, c, self._inv_h)
        Gc = weight_and_gradient(ti.Vector(CELL_CENTRE), a, c, self._inv_h)[1]
        Gs = G  # gradient paired with the shear stress
        if ti.static(scheme.value.shear_force_at_centre):
            Gs = Gc
        f_int = -s.V_p[p] * ti.Vector([sig[0] * G[0] + sig[3] * Gs[1], sig[3] * Gs[0] + sig[1] * G[1]])
        if ti.static(scheme.value.volumetric_at_centre):
            # transpose of the B-bar dilatation swap: the in-plane mean stress pairs with G_ic
            f_int -= s.V_p[p] * 0.5 * (sig[0] + sig[1]) * (Gc - G)
        return N * s.M_p[p], f_int + N * s.M_p[p] * b

    @ti.func
    def _p2g_point(self, p, step, scheme: ti.template()):
        s = self.state
        base, fx = self._cell(s.x_p[p])
        b = self._body_force(step)
        for a, c in ti.static(ti.ndrange(2, 2)):
            m, f = self._p2g_contribution(p, fx, a, c, b, scheme)
            I = base + ti.Vector([a, c])
            s.m_i[I] += m
            s.f_i[I] += f

    @ti.func
    def _node_acceleration(self, I):
        s = self.state
        a = ti.Vector.zero(float, 2)
        if s.m_i[I] > 0.0:
            a = s.f_i[I] / s.m_i[I] * s.free_i[I]
        s.f_i[I] = a  # f_i now holds a_i
        s.mv_i[I] = ti.Vector.zero(float, 2)

    @ti.func
    def _g2p_point(self, p):
        """v_p += dt sum_i a_i Phi_ip (f_i holds a_i), then the optional damping."""
        s = self.state
        base, fx = self._cell(s.x_p[p])
        dv = ti.Vector.zero(float, 2)
        for a, c in ti.static(ti.ndrange(2, 2)):
            N, _ = weight_and_gradient(fx, a, c, self._inv_h)
            dv += N * s.f_i[base + ti.Vector([a, c])]
        v = s.v_p[p] + self.dt * dv
        if ti.static(self.config.damping > 0.0):
            # implicit mass-proportional damping dv/dt = -alpha v, unconditionally stable
            damped = v / (1.0 + self.config.damping * self.dt)
            s.wd_p[p] += 0.5 * s.M_p[p] * (v.norm_sqr() - damped.norm_sqr())
            v = damped
        s.v_p[p] = v
        return base, fx, v

    @ti.func
    def _g2p_remap_point(self, p):
        s = self.state
        base, fx, v = self._g2p_point(p)
        for a, c in ti.static(ti.ndrange(2, 2)):
            N, _ = weight_and_gradient(fx, a, c, self._inv_h)
            s.mv_i[base + ti.Vector([a, c])] += N * s.M_p[p] * v

    # ----- coloured path: points binned by cell, cells of one colour share no node -----
    @ti.func
    def _cell_id(self, base):
        return base[0] * (self._nodes[1] - 1) + base[1]

    @ti.func
    def _cell_transfer(self, cx, cy, step, scheme: ti.template(), remap: ti.template()):
        """Add the contributions of the points of cell (cx, cy) to its four nodes: mass and
        force for P2G, momentum for the remap. Plain (non-atomic) adds: within one colour no
        other cell touches these nodes."""
        s = self.state
        m = ti.Vector.zero(float, 4)
        acc = ti.Matrix.zero(float, 4, 2)
        b = self._body_force(step)
        cid = self._cell_id(ti.Vector([cx, cy]))
        for k in range(self._cell_start[cid], self._cell_start[cid + 1]):
            p = self._order[k]
            fx = self._cell(s.x_p[p])[1]
            for a, c in ti.static(ti.ndrange(2, 2)):
                if ti.static(remap):
                    N = weight_and_gradient(fx, a, c, self._inv_h)[0]
                    mv = N * s.M_p[p] * s.v_p[p]
                    acc[2 * a + c, 0] += mv[0]
                    acc[2 * a + c, 1] += mv[1]
                else:
                    dm, df = self._p2g_contribution(p, fx, a, c, b, scheme)
                    m[2 * a + c] += dm
                    acc[2 * a + c, 0] += df[0]
                    acc[2 * a + c, 1] += df[1]
        for a, c in ti.static(ti.ndrange(2, 2)):
            I = ti.Vector([cx + a, cy + c])
            row = ti.Vector([acc[2 * a + c, 0], acc[2 * a + c, 1]])
            if ti.static(remap):
                s.mv_i[I] = s.mv_i[I] + row
            else:
                s.m_i[I] = s.m_i[I] + m[2 * a + c]
                s.f_i[I] = s.f_i[I] + row

    @ti.func
    def _node_velocity(self, I):
        s = self.state
        v = ti.Vector.zero(float, 2)
        if s.m_i[I] > 0.0:
            v = s.mv_i[I] / s.m_i[I] * s.free_i[I]
        s.v_i[I] = v

    @ti.func
    def _return_map(self, trial):
        """Plastic corrector of an elastic trial stress (identity for an elastic material)."""
        new = trial
        if ti.static(self._plastic):
            if ti.static(self._plane_strain):
                new = radial_return(trial, self._sigma_0)
            else:
                new = plane_stress_return(trial, self.config.youngs_modulus,
                                          self.config.poisson_ratio, self._mu, self._sigma_0)
        return new

    @ti.func
    def _update_point(self, p, step, scheme: ti.template()):
        s = self.state
        base, fx = self._cell(s.x_p[p])
        de = ti.Vector.zero(float, 4)
        dx = ti.Vector.zero(float, 2)
        theta_c = 0.0  # in-plane dilatation rate from the cell-centre gradients
        for a, c in ti.static(ti.ndrange(2, 2)):
            N, G = weight_and_gradient(fx, a, c, self._inv_h)
            Gc = weight_and_gradient(ti.Vector(CELL_CENTRE), a, c, self._inv_h)[1]
            Gs = G  # gradient of the shear strain increment
            if ti.static(scheme.value.shear_strain_at_centre):
                Gs = Gc
            v = s.v_i[base + ti.Vector([a, c])]
            dx += N * v
            de += ti.Vector([G[0] * v[0], G[1] * v[1], 0.0, 0.5 * (Gs[1] * v[0] + Gs[0] * v[1])])
            theta_c += Gc.dot(v)
        if ti.static(scheme.value.volumetric_at_centre):
            swap = 0.5 * (theta_c - de[0] - de[1])  # B-bar: dilatation from G_ic, deviator kept
            de[0] += swap
            de[1] += swap
        de *= self.dt
        dx *= self.dt
        sig = s.sigma_p[p]
        trial = sig + elastic_increment(de, self._lam, self._mu, self._plane_strain)
        new = self._return_map(trial)
        V = s.V_p[p]
        if ti.static(self._plastic):
            yielded = (new - trial).norm_sqr() > 0.0
            s.yield_p[p] = 1 if yielded else 0
            if yielded:  # an elastic step dissipates nothing (skip its round-off and writes)
                # V sigma_new : (deps - C^-1 dsigma) >= 0 for the closest-point return
                d = V * contract(new, de - compliance(new - sig, self.config.youngs_modulus,
                                                      self.config.poisson_ratio))
                s.diss_p[p] += d
                s.epsp_p[p] += d / (V * self._sigma_0)
        s.sigma_p[p] = new
        s.wg_p[p] += s.M_p[p] * self._body_force(step).dot(dx)
        x = s.x_p[p] + dx
        s.x_p[p] = x
        s.V_p[p] = V * (1.0 + de[0] + de[1])
        check = ti.abs(x).sum() + ti.abs(new).sum() + ti.abs(s.v_p[p]).sum()
        reason = 0
        if not check < 1e300:  # false for nan and inf
            reason = BAD_NONFINITE
        X = (x - ti.Vector(self._origin)) * self._inv_h
        if (X[0] < 0.0 or X[1] < 0.0 or X[0] >= self._nodes[0] - 1.0
                or X[1] >= self._nodes[1] - 1.0):
            reason |= BAD_LEFT_GRID
        if reason != 0:
            ti.atomic_min(s.first_bad_step[None], step)
            ti.atomic_or(s.bad_reason[None], reason)
        if ti.static(self._bin_in_update):
            self._count_point(p, x)  # bin for the next step while x is at hand

    # ----- kernels: fused small-problem path -----
    @ti.kernel
    def _advance_fused(self, n: ti.i32, step0: ti.i32, scheme: ti.template()):
        nx, ny = ti.static(self._nodes)
        ti.loop_config(serialize=True)
        for k in range(n):
            step = step0 + k
            for i, j in ti.ndrange(nx, ny):
                self._clear_node(ti.Vector([i, j]))
            for p in range(self.state.n_points):
                self._p2g_point(p, step, scheme)
            for i, j in ti.ndrange(nx, ny):
                self._node_acceleration(ti.Vector([i, j]))
            for p in range(self.state.n_points):
                self._g2p_remap_point(p)
            for i, j in ti.ndrange(nx, ny):
                self._node_velocity(ti.Vector([i, j]))
            for p in range(self.state.n_points):
                self._update_point(p, step, scheme)

    # ----- kernels: parallel path, one launch per phase -----
    # (loop sizes are arguments so that compile() can launch each kernel on no work)
    @ti.kernel
    def _clear_grid(self, n_x: ti.i32):
        for i, j in ti.ndrange(n_x, self._nodes[1]):
            self._clear_node(ti.Vector([i, j]))

    @ti.kernel
    def _p2g(self, n_p: ti.i32, step: ti.i32, scheme: ti.template()):
        for p in range(n_p):
            self._p2g_point(p, step, scheme)

    @ti.kernel
    def _grid_acceleration(self, n_x: ti.i32):
        for i, j in ti.ndrange(n_x, self._nodes[1]):
            self._node_acceleration(ti.Vector([i, j]))

    @ti.kernel
    def _g2p_remap(self, n_p: ti.i32):
        for p in range(n_p):
            self._g2p_remap_point(p)

    @ti.kernel
    def _grid_velocity(self, n_x: ti.i32):
        for i, j in ti.ndrange(n_x, self._nodes[1]):
            self._node_velocity(ti.Vector([i, j]))

    @ti.kernel
    def _update_points(self, n_p: ti.i32, step: ti.i32, scheme: ti.template()):
        for blk in range((n_p + POINT_BLOCK - 1) // POINT_BLOCK):
            for p in range(blk * POINT_BLOCK, ti.min((blk + 1) * POINT_BLOCK, n_p)):
                self._update_point(p, step, scheme)

    @ti.func
    def _count_point(self, p, x):
        """Record the cell of point p at x and its rank among the cell's points."""
        base, _ = self._cell(x)
        cid = self._cell_id(base)
        self._cell_p[p] = cid
        self._slot_p[p] = ti.atomic_add(self._cell_count[cid], 1)

    @ti.kernel
    def _count_points(self, n_p: ti.i32, n_c: ti.i32):
        """Bin every point by cell from scratch (the update keeps the bins afterwards)."""
        for c in range(n_c):
            self._cell_count[c] = 0
        for p in range(n_p):
            self._count_point(p, self.state.x_p[p])

    @ti.kernel
    def _sort_points(self, n_p: ti.i32, n_c: ti.i32):
        """Counting sort from the bins: exclusive scan of the counts, fill the cell-to-point
        index, clear the counts for the update to refill."""
        total = 0
        ti.loop_config(serialize=True)
        for c in range(n_c):
            self._cell_start[c] = total
            total += self._cell_count[c]
        self._cell_start[n_c] = total
        for p in range(n_p):
            self._order[self._cell_start[self._cell_p[p]] + self._slot_p[p]] = p
        for c in range(n_c):
            self._cell_count[c] = 0

    @ti.kernel
    def _p2g_coloured(self, n_x: ti.i32, step: ti.i32, scheme: ti.template()):
        ncx, ncy = ti.static(self._nodes[0] - 1, self._nodes[1] - 1)
        for i, j in ti.ndrange(n_x, self._nodes[1]):
            self._clear_node(ti.Vector([i, j]))
        for ox, oy in ti.static(ti.ndrange(2, 2)):
            for i, j in ti.ndrange((ti.min(n_x, ncx) - ox + 1) // 2, (ncy - oy + 1) // 2):
                self._cell_transfer(2 * i + ox, 2 * j + oy, step, scheme, False)
        for i, j in ti.ndrange(n_x, self._nodes[1]):
            self._node_acceleration(ti.Vector([i, j]))

    @ti.kernel
    def _g2p(self, n_p: ti.i32):
        for blk in range((n_p + POINT_BLOCK - 1) // POINT_BLOCK):
            for p in range(blk * POINT_BLOCK, ti.min((blk + 1) * POINT_BLOCK, n_p)):
                self._g2p_point(p)

    @ti.kernel
    def _remap_coloured(self, n_x: ti.i32):
        ncx, ncy = ti.static(self._nodes[0] - 1, self._nodes[1] - 1)
        for ox, oy in ti.static(ti.ndrange(2, 2)):
            for i, j in ti.ndrange((ti.min(n_x, ncx) - ox + 1) // 2, (ncy - oy + 1) // 2):
                self._cell_transfer(2 * i + ox, 2 * j + oy, 0, self.scheme, True)
        for i, j in ti.ndrange(n_x, self._nodes[1]):
            self._node_velocity(ti.Vector([i, j]))

    @ti.kernel
    def _measure(self):
        s = self.state
        for k in range(6):
            self._totals[k] = 0.0
        for p in range(s.n_points):
            sig = s.sigma_p[p]
            self._totals[0] += 0.5 * s.M_p[p] * s.v_p[p].norm_sqr()
            self._totals[1] += 0.5 * s.V_p[p] * contract(
                sig, compliance(sig, self.config.youngs_modulus, self.config.poisson_ratio))
            self._totals[2] += s.wg_p[p]
            self._totals[3] += s.diss_p[p]
            self._totals[4] += s.wd_p[p]
            self._totals[5] += s.tipw_p[p] * (s.x_p[p][1] - s.x0_p[p][1])

