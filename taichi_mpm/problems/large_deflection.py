"""The large-deflection cantilever (Sadeghirad, Brannon & Burghardt 2011, IJNME 86:1435, the CPDI
paper): a 4 m x 1 m neo-Hookean beam, E = 1 MPa, nu = 0.3,
rho = 1050 kg/m^3, clamped at x = 0 (every grid node on x <= 0 fixed), gravity 10 m/s^2 applied
suddenly at t = 0, plane strain, finite strain, 3 s. The tip drops by about 3.8 m within 1.1 s,
so the points cross many cells. The probe is the material point nearest (4, 0.5), the free end
at mid-height; its reference is the total-Lagrangian FE model :mod:`taichi_mpm.references.tlfe` at
the same material point (measures ``large-deflection-cantilever``).

The grid covers the swept region (the FE reference's points stay inside x in [-0.1, 4.2],
y in [-3.5, 1.05]) with ``domain`` and three cells of margin at h = 0.25 m.
"""
from __future__ import annotations

from ..config import Config, Kinematics, Material, Plane
from .setup import Body, BodyForce, Fix, Setup, Shape
from .problem import Scenario

NAME = "large-deflection-cantilever"
LENGTH, HEIGHT = 4.0, 1.0

LARGE_DEFLECTION_CANTILEVER = Config(
    length=LENGTH, height=HEIGHT, density=1050.0, youngs_modulus=1.0e6, poisson_ratio=0.3,
    material=Material.NEO_HOOKEAN, kinematics=Kinematics.FINITE, plane=Plane.STRAIN,
    gravity=10.0, ramp_time=0.0, cell_size=0.25, points_per_cell=2, t_end=3.0, output_interval=0.01, frame_interval=0.1,
    setup=Setup(bodies=(Body(Shape("rectangle", lo=(0.0, 0.0), hi=(LENGTH, HEIGHT))),),
                boundaries=(Fix("xy", xmax=0.0),), body_force=BodyForce("gravity"),
                reference=NAME, probe=(LENGTH, 0.5 * HEIGHT), domain=(0.0, 4.5, -4.5, 1.0),
                parameters=("length", "height"), margin=0.75))


def scenario():
    return Scenario(NAME, "large-deflection cantilever (Sadeghirad et al. 2011): 4 m x 1 m, "
                    "neo-Hookean E = 1 MPa, nu = 0.3, rho = 1050, gravity 10 m/s^2 applied "
                    "suddenly, finite strain, tip history to 3 s against a total-Lagrangian FE "
                    "reference", LARGE_DEFLECTION_CANTILEVER)
