"""Two colliding elastic disks (Sulsky, Chen & Schreyer 1994, CMAME 118:179), as data.

Disks of radius 0.2 m centred at (-0.3, -0.3) and (0.3, 0.3) move towards each other at
+(0.1, 0.1) and -(0.1, 0.1) m/s in the box [-1, 1]^2 (rollers on its walls), E = 1000 Pa,
nu = 0.3, rho = 1000 kg/m^3, h = 0.05 m, 2 x 2 points per cell, t = 0 to 3 s (the setup of
MaterialPointSolver.jl's ``2d_disk.jl``). They touch geometrically at t = (0.6 sqrt 2 - 0.4) /
(0.2 sqrt 2) = 1.5858 s and bounce apart through the grid's single velocity field (no contact
algorithm): a regression of energy conservation across update orders and transfers.
"""
from __future__ import annotations

import math

from ..config import Config
from .expression import Expression
from .problem import Scenario
from .setup import Body, BodyForce, Fix, Setup, Shape

RADIUS, CENTRE, SPEED = 0.2, 0.3, 0.1  # m, m, m/s (each velocity component)
CONTACT_TIME = (CENTRE * 2 * math.sqrt(2) - 2 * RADIUS) / (2 * SPEED * math.sqrt(2))  # s


def _disk(sign: float, name: str) -> Body:
    v = Expression(repr(sign * SPEED), "velocity")
    return Body(Shape("disk", centre=(sign * -CENTRE, sign * -CENTRE), radius=RADIUS), name=name,
                velocity=(v, v))


DISKS = Config(
    density=1000.0, youngs_modulus=1000.0, poisson_ratio=0.3, cell_size=0.05, t_end=3.0,
    output_interval=0.01, frame_interval=0.25,
    setup=Setup(bodies=(_disk(1.0, "lower-left"), _disk(-1.0, "upper-right")),
                boundaries=(Fix("x", xmax=-1.0), Fix("x", xmin=1.0), Fix("y", ymax=-1.0),
                            Fix("y", ymin=1.0)),
                body_force=BodyForce("expression", Expression("0.0", "body_force.x"),
                                     Expression("0.0", "body_force.y")),
                reference="colliding-disks", domain=(-1.0, 1.0, -1.0, 1.0),
                margin=0.15))


def scenarios() -> list:
    """The registry entries of this module."""
    return [Scenario("colliding-disks",
                     "two elastic disks (r = 0.2 m, E = 1 kPa, nu = 0.3, rho = 1000) colliding at "
                     "0.1 sqrt(2) m/s each in a 2 m box, h = 0.05 m, t = 3 s (Sulsky et al. 1994)",
                     DISKS)]
