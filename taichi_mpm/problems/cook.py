"""Cook's membrane as data: the tapered panel A(0, 0), B(48, 44), C(48, 60), D(0, 44), clamped at
x = 0 (a wall), a uniformly distributed vertical shear on BC, run to static equilibrium.

Two variants (dimensionless units, thickness 1):

- ``cooks-membrane``: plane stress, E = 1, nu = 1/3, benchmark load F = 1 (Cook 1974; the
  classic one);
- ``cooks-membrane-plane-strain``: plane strain near the incompressible limit, E = 250,
  benchmark load F = 100, nu = :data:`NU_PLANE_STRAIN` (the literature's 0.4999 relaxed to what
  explicit time stepping affords: the step follows the dilatational wave speed, the settling
  time the shear one, and their ratio sqrt((1 - nu) / (1/2 - nu)) sets the number of steps).

The MPM runs are updated-Lagrangian (the points move), so at the benchmark load (u_C / 48 ~ 0.5)
they would carry a large geometric nonlinearity that the linear benchmark does not have: the
applied load is :data:`LOAD_FACTOR` times the benchmark's, and the measures divide the
displacements by it (linear scaling) to quote them at the benchmark load.

Quasi-static loading: the traction rises as a half cosine over ``RAMP_PERIODS`` first-mode
periods and is then held, with mass-proportional damping alpha = 2 zeta omega_1, zeta = 1 for the
first mode (omega_1 from the Rayleigh quotient of the FE static shape, :func:`first_frequency`);
the run lasts ``END_PERIODS`` periods. Density 1: the number of steps does not depend on it
(dt ~ h sqrt(rho / M), T_1 ~ sqrt(rho)).
"""
from __future__ import annotations

import math

import numpy as np

from ..config import Config, Plane
from ..references.cook_fe import CookFE
from .expression import Expression
from .problem import Scenario
from .setup import Body, BodyForce, Fix, Setup, Shape, Traction

CORNERS = ((0.0, 0.0), (48.0, 44.0), (48.0, 60.0), (0.0, 44.0))
CORNER_C = (48.0, 60.0)  # the measured point
MID_EDGE = (48.0, 52.0)  # mid-point of BC
EDGE = ((48.0, 44.0), (48.0, 60.0))
EDGE_LENGTH = 16.0
LOAD_FACTOR = 1.0e-3  # applied load / benchmark load
NU_PLANE_STRAIN = 0.499  # the literature's 0.4999, relaxed (see the module docstring, README)
CELL_SIZE = 2.0  # 24 cells along x, 2 x 2 points per cell
RAMP_PERIODS = 1.0
END_PERIODS = 3.0
DENSITY = 1.0
# the benchmark load F of each plane's variant (total force on BC, per unit thickness)
BENCHMARK = {"stress": dict(youngs_modulus=1.0, poisson_ratio=1.0 / 3.0, load=1.0),
             "strain": dict(youngs_modulus=250.0, poisson_ratio=NU_PLANE_STRAIN, load=100.0)}


def first_frequency(youngs_modulus: float, poisson_ratio: float, plane: str,
                    density: float = DENSITY) -> float:
    """omega_1 (rad/s) by the Rayleigh quotient of the static shape under the edge load (Q9/P1,
    8 x 8 elements, lumped nodal areas): omega^2 = F.u / (rho int |u|^2)."""
    fe = CookFE(8, "q9", "bbar", youngs_modulus, poisson_ratio, plane, 1.0)
    u = fe.solve()
    xy = fe.nodes()
    m = 2 * fe.n + 1
    # trapezoidal weights on the (xi, eta) grid times the map's Jacobian 48 (44 - 28 xi)
    w1 = np.full(m, 1.0 / (m - 1))
    w1[[0, -1]] *= 0.5
    xi = np.linspace(0.0, 1.0, m)
    wa = (w1[None, :] * w1[:, None] * 48.0 * (44.0 - 28.0 * xi)[None, :]).ravel()
    edge = np.arange(m) * m + (m - 1)
    work = float(np.sum(u[edge, 1] * w1 * EDGE_LENGTH) / EDGE_LENGTH)  # F = 1, uniform traction
    return math.sqrt(work / (density * float(np.sum(wa * (u ** 2).sum(1)))))


def cook_config(plane: str = "stress", poisson_ratio: float | None = None,
                cell_size: float = CELL_SIZE, points_per_cell: int = 2) -> Config:
    """The Config of Cook's membrane in ``plane`` (stress or strain) at ``cell_size``."""
    bench = dict(BENCHMARK[plane])
    nu = bench["poisson_ratio"] if poisson_ratio is None else poisson_ratio
    E = bench["youngs_modulus"]
    omega = first_frequency(E, nu, plane)
    period = 2 * math.pi / omega
    ramp = RAMP_PERIODS * period
    traction = LOAD_FACTOR * bench["load"] / EDGE_LENGTH
    setup = Setup(
        bodies=(Body(Shape("polygon", vertices=CORNERS)),),
        boundaries=(Fix("xy", xmax=0.0),),
        tractions=(Traction(0, EDGE[0], EDGE[1], (0.0, traction)),),
        body_force=BodyForce("expression", Expression("0.0", "body_force.x"),
                             Expression("0.0", "body_force.y")),
        traction_ramp=Expression(f"0.5 * (1 - cos({math.pi / ramp:.9g} * min(t, {ramp:.9g})))",
                                 "setup.traction_ramp"),
        reference="cooks-membrane", probe=CORNER_C, margin=3 * cell_size)
    t_end = END_PERIODS * period
    output = t_end / 150
    return Config(density=DENSITY, youngs_modulus=E, poisson_ratio=nu,
                  plane=Plane.STRESS if plane == "stress" else Plane.STRAIN, damping=2.0 * omega,
                  cell_size=cell_size, points_per_cell=points_per_cell, t_end=t_end, output_interval=output,
                  frame_interval=output * 50, setup=setup)


def _scenarios() -> list:
    return [Scenario("cooks-membrane",
                     "Cook's membrane: tapered panel (0,0)-(48,44)-(48,60)-(0,44) clamped at x = 0, "
                     "uniform vertical shear on x = 48 (1e-3 of F = 1, quoted at F = 1), plane "
                     "stress, E = 1, nu = 1/3, damped to static equilibrium (FE reference)",
                     cook_config("stress")),
            Scenario("cooks-membrane-plane-strain",
                     "Cook's membrane in plane strain near incompressibility: E = 250, "
                     f"nu = {NU_PLANE_STRAIN}, 1e-3 of F = 100 (quoted at F = 100), damped to "
                     "static equilibrium (FE reference)", cook_config("strain"))]
