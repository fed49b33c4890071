"""Body forces b(x, t) per unit mass, compiled into the kernels as ``@ti.func value(x, t)``."""
import taichi as ti


import math


@ti.data_oriented
class GravityRamp:
    """Gravity in -y, ramped from 0 over ``ramp_time`` (0 = sudden), then held: linearly
    (``cosine=False``) or as the half cosine g0 (1 - cos(pi t / ramp_time)) / 2."""

    def __init__(self, gravity: float, ramp_time: float, cosine: bool = False) -> None:
        self.gravity = gravity  # m/s^2
        self.ramp_time = ramp_time  # s
        self.cosine = cosine

    @ti.func
    def value(self, x, t):
        ramp = 1.0
        if ti.static(self.ramp_time > 0.0):
            if ti.static(self.cosine):
                ramp = 0.5 * (1.0 - ti.cos(math.pi * ti.min(t / self.ramp_time, 1.0)))
            else:
                ramp = ti.min(t / self.ramp_time, 1.0)
        return ti.Vector([0.0, -self.gravity * ramp])
