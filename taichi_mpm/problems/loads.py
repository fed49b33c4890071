"""Body forces b(x, t) per unit mass, compiled into the kernels as ``@ti.func value(x, t)``."""
import taichi as ti


@ti.data_oriented
class GravityRamp:
    """Gravity in -y, ramped linearly from 0 over ``ramp_time`` (0 = sudden), then held."""

    def __init__(self, gravity: float, ramp_time: float) -> None:
        self.gravity = gravity  # m/s^2
        self.ramp_time = ramp_time  # s

    @ti.func
    def value(self, x, t):
        ramp = 1.0
        if ti.static(self.ramp_time > 0.0):
            ramp = ti.min(t / self.ramp_time, 1.0)
        return ti.Vector([0.0, -self.gravity * ramp])
