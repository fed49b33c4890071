"""Named problems: each is a :class:`~taichi_mpm.config.Config` (parameters, plus for problems
defined as data a :class:`~taichi_mpm.problems.setup.Setup`); one builder turns any config and
method into a ready :class:`~taichi_mpm.engine.solver.Solver`.

Without a setup (the paper's cantilever family) the body is the rectangle [0, length] x
[0, height], seeded with ``points_per_cell`` x ``points_per_cell`` points per cell at the regular
sub-cell centres (the quarter points for 2 x 2, as in the paper), under the gravity ramp, with
``support``. The grid extends ``grid_margin`` beyond the bodies on every side. The registry is
the one list that the CLI, the demos and the tests use.
"""
from __future__ import annotations

import math

import numpy as np

from ..config import Config, ConfigError, Kinematics, Material, Plane, RampShape, Support, suggest
from ..engine.limits import check_memory
from ..engine.solver import KernelPath, Solver
from ..engine.state import GridSpec, State
from ..method import Method
from ..method.integration import Integration
from . import cook, disks, kernel_paths, large_deflection, manufactured  # manufactured also registers the fields of its problems
from .expression import Expression
from .loads import FormulaLoad, FormulaRamp, GravityRamp
from .problem import Scenario
from .setup import BODY_FORCES, Body, BodyForce, Fix, Setup, Shape


PAPER_PLASTIC_YIELD_STRESS = 4.0e3  # Pa, sigma_0 of the paper's elastoplastic case
# quasi-static loading: alpha = 2 zeta omega_1 with zeta ~ 1 for omega_1 = 30.5 rad/s; the
# first-mode transient then decays as exp(-alpha t / 2), below 1e-9 within the hold phase
QUASISTATIC_RAMP = 0.75  # s
QUASISTATIC_DAMPING = 60.0  # 1/s
QUASISTATIC_END = 1.5  # s

# the reading of the paper's text that reproduces its Fig. 2 (study readings, README): a half-cosine
# load ramp, constant point volumes V_p = M_p / rho0, dt = 1e-4 s, body force at mid-step
PAPER_READING = dict(ramp_shape=RampShape.COSINE, volume_update=False, dt=1.0e-4, load_time=0.5)

# Axially vibrating bar (Bardenhagen 2002, de Vaucorbeil et al. 2020): L = 25 m,
# E = 100 Pa, rho = 1 kg/m^3, nu = 0, v0 = 0.1 m/s in the first mode; c = 10 m/s, w1 = pi c / 2L,
# period 4 L / c = 10 s; three periods. One cell of height; fixed (a wall) at x = 0.
BAR_LENGTH, BAR_V0 = 25.0, 0.1
BAR = Config(length=BAR_LENGTH, height=1.0, density=1.0, youngs_modulus=100.0, poisson_ratio=0.0,
             gravity=0.0, ramp_time=0.0, cell_size=1.0, grid_margin=3.0, t_end=30.0,
             output_interval=0.1, frame_interval=2.0, support=Support.FREE,
             setup=Setup(bodies=(Body(Shape("rectangle", lo=(0.0, 0.0), hi=(BAR_LENGTH, 1.0)),
                                      velocity=(Expression(f"{BAR_V0} * sin(pi * x / {2 * BAR_LENGTH})",
                                                           "velocity[0]"),
                                                Expression("0.0", "velocity[1]"))),),
                         boundaries=(Fix("xy", xmax=0.0),), body_force=BodyForce("expression",
                         Expression("0.0", "body_force.x"), Expression("0.0", "body_force.y")),
                         reference="vibrating-bar"))
# One material point in one linear cell, fixed at x = 0 (closed-form trajectory)
ONE_POINT_BAR = Config(length=1.0, height=1.0, density=1.0, youngs_modulus=100.0, poisson_ratio=0.0,
                       gravity=0.0, ramp_time=0.0, cell_size=1.0, points_per_cell=1,
                       grid_margin=3.0, t_end=2.0, output_interval=0.01, frame_interval=0.5,
                       volume_update=False, support=Support.FREE,
                       setup=Setup(bodies=(Body(Shape("rectangle", lo=(0.0, 0.0), hi=(1.0, 1.0)),
                                                velocity=(Expression("0.1", "velocity[0]"),
                                                          Expression("0.0", "velocity[1]"))),),
                                   boundaries=(Fix("xy", xmax=0.0),),
                                   body_force=BodyForce("expression", Expression("0.0", "body_force.x"),
                                                        Expression("0.0", "body_force.y")),
                                   reference="one-point-bar"))

SCENARIOS: dict[str, Scenario] = {s.name: s for s in [
    Scenario("cantilever-elastic",
             "paper's beam: 8 m x 2 m, h = 0.5 m, 2x2 points/cell, E = 10 MPa, nu = 0, "
             "gravity ramped to 10 m/s^2 over 0.5 s, t = 1 s", Config()),
    Scenario("cantilever-plastic",
             "paper's beam with von Mises perfect plasticity, sigma_0 = 4 kPa",
             Config(yield_stress=PAPER_PLASTIC_YIELD_STRESS)),
    Scenario("cantilever-elastic-paper",
             "paper's elastic beam under the reading that reproduces its Fig. 2: half-cosine "
             "ramp, constant point volume, dt = 1e-4 s, body force at mid-step",
             Config(**PAPER_READING)),
    Scenario("cantilever-plastic-paper",
             "paper's elastoplastic beam (sigma_0 = 4 kPa) under the reading that reproduces "
             "its Fig. 2 to the pascal", Config(yield_stress=PAPER_PLASTIC_YIELD_STRESS, **PAPER_READING)),
    Scenario("cantilever-quasistatic",
             "paper's elastic beam loaded quasi-statically: ramp over 0.75 s, mass-proportional "
             "damping 60 1/s (about critical for the first mode), t = 1.5 s",
             Config(ramp_time=QUASISTATIC_RAMP, damping=QUASISTATIC_DAMPING, t_end=QUASISTATIC_END)),
    Scenario("deep-cantilever",
             "short deep cantilever 4 m x 2 m (L/H = 2, shear dominated), elastic",
             Config(length=4.0, height=2.0)),
    Scenario("free-block",
             "unsupported 2 m x 1 m block, no gravity, uniform initial velocity (invariant checks)",
             Config(length=2.0, height=1.0, support=Support.FREE, gravity=0.0,
                    initial_velocity_x=1.0, initial_velocity_y=-0.5, t_end=0.1)),
    Scenario("vibrating-bar",
             "axially vibrating bar, L = 25 m, E = 100 Pa, rho = 1, nu = 0, fixed at x = 0, "
             "first-mode initial velocity v0 = 0.1 m/s, three periods (exact solution)", BAR),
    Scenario("one-point-bar",
             "one material point in one linear cell, fixed at x = 0, initial velocity 0.1 m/s "
             "(closed-form trajectory of the discrete update)", ONE_POINT_BAR),
] + manufactured._scenarios() + disks.scenarios() + cook._scenarios() + [large_deflection.scenario()]}
PROBLEMS = SCENARIOS  # the same registry under the name the problems-as-data issue uses


def get_problem(name: str) -> Scenario:
    """The registered problem ``name`` (the same as :func:`get_scenario`)."""
    return get_scenario(name)


def get_scenario(name: str) -> Scenario:
    """The registered scenario ``name``; a clear error with a suggestion otherwise."""
    if name not in SCENARIOS:
        raise ConfigError(f"unknown scenario '{name}'{suggest(name, SCENARIOS)}: must be one of "
                          f"{', '.join(SCENARIOS)}")
    return SCENARIOS[name]


def grid_spec(config: Config) -> GridSpec:
    """Background grid covering the body plus ``grid_margin`` on every side; a clamped left
    edge is a wall at x = 0 (node index ``margin_cells``)."""
    h = config.cell_size
    margin_cells = math.ceil(config.grid_margin / h - 1e-9)
    cells_x = round(config.length / h) + 2 * margin_cells
    cells_y = round(config.height / h) + 2 * margin_cells
    walls = ((margin_cells if config.support is Support.CLAMPED_LEFT else None, None), (None, None))
    return GridSpec(origin=(-margin_cells * h, -margin_cells * h), cell_size=h,
                    shape=(cells_x + 1, cells_y + 1), walls=walls)


def seed_points(config: Config) -> dict[str, np.ndarray]:
    """Initial point arrays: x0, x, v, mass, volume, probe_weight (the tip deflection)."""
    h = config.cell_size
    n = config.points_per_cell
    cx, cy = round(config.length / h), round(config.height / h)
    sub = (np.arange(n) + 0.5) / n
    # cell-major order (cell x, cell y, then the points inside the cell): neighbours in
    # memory are neighbours in space, which the gather kernels' cell binning relies on
    ci, cj, si, sj = np.meshgrid(np.arange(cx), np.arange(cy), sub, sub, indexing="ij")
    x0 = np.stack([(ci + si).ravel(), (cj + sj).ravel()], axis=1) * h
    volume = np.full(len(x0), (h / n) ** 2)
    v = np.tile([config.initial_velocity_x, config.initial_velocity_y], (len(x0), 1))
    return {"x0": x0, "x": x0.copy(), "v": v.astype(float), "mass": config.density * volume,
            "volume": volume, "probe_weight": tip_weights(x0, config)}


def tip_weights(x0: np.ndarray, config: Config) -> np.ndarray:
    """Weights w_p with tip deflection = sum_p w_p (y_p - y0_p).

    The points of the last cell column (the last two for one point per cell)
    lying within h/2 of mid-height are fitted by a straight line u_y(x0) in
    least squares, and the line is evaluated at the free end x = length. The
    bending moment vanishes at the free end, so the straight-line extrapolation
    over a cell is accurate to second order.
    """
    h = config.cell_size
    reach = h * max(1.0, 2.0 / config.points_per_cell)
    tol = 1e-9 * h
    sel = (x0[:, 0] >= config.length - reach - tol) & \
          (np.abs(x0[:, 1] - 0.5 * config.height) <= 0.5 * h + tol)
    xs = x0[sel, 0]
    w = np.zeros(len(x0))
    dx = xs - xs.mean()
    sxx = float(np.sum(dx ** 2))
    w[sel] = 1.0 / len(xs) + ((config.length - xs.mean()) * dx / sxx if sxx > 0 else 0.0)
    return w


def free_dofs(config: Config, grid: GridSpec) -> np.ndarray:
    """(nx, ny, 2) array, 1 where a nodal dof is free and 0 where it is fixed."""
    free = np.ones(grid.shape + (2,))
    if config.support is Support.CLAMPED_LEFT:
        xs = grid.origin[0] + grid.cell_size * np.arange(grid.shape[0])
        free[xs <= 1e-9 * grid.cell_size, :, :] = 0.0
    return free


def check_method(config: Config, method: Method) -> None:
    """One-line :class:`ConfigError` when ``config`` cannot carry ``method`` (or the method
    is not a supported combination)."""
    if method.unsupported():
        raise ConfigError(f"method '{method.label}': {method.unsupported()}")
    if method.integration.projects_dilatation and config.plane is Plane.STRESS:
        raise ConfigError(f"parameter 'plane' = 'stress' is not supported with integration "
                          f"'{method.integration.label}': plane stress does not lock (the free "
                          "out-of-plane strain absorbs the volume change); use plane = strain "
                          "or another rule")
    if getattr(method.update, "total_lagrangian", False):
        check_total_lagrangian(config, method)
    if getattr(method.basis, "deformed_domain", False) and not config.is_finite_strain:
        raise ConfigError(f"basis '{method.basis.label}' needs kinematics = 'finite' (got "
                          f"'{config.kinematics.value}'): its particle domains follow F, which "
                          "small kinematics does not carry; use basis 'gimp'")
    need = method.basis.margin_cells * config.cell_size
    if config.grid_margin < need - 1e-12 * need:
        raise ConfigError(f"parameter 'grid_margin' = {config.grid_margin!r} is out of range for "
                          f"basis '{method.basis.label}': must be >= {method.basis.margin_cells} "
                          f"cells = {need!r} m so every point's stencil stays on the grid")


def check_total_lagrangian(config: Config, method: Method) -> None:
    """One-line :class:`ConfigError` for a problem a total-Lagrangian update cannot run: small
    kinematics (it needs F), or more than one body (bodies that meet need the current
    configuration's grid to interact, which the reference grid of tlmpm never is)."""
    label = method.update.label
    if not config.is_finite_strain:
        raise ConfigError(f"update '{label}' needs kinematics = 'finite' (got "
                          f"'{config.kinematics.value}'): it carries F and the first Piola stress")
    bodies = 1 if config.setup is None else len(config.setup.bodies)
    if bodies > 1:
        raise ConfigError(f"update '{label}' cannot run a problem with {bodies} bodies: its shape "
                          "functions stay on the reference configuration, so bodies that meet "
                          "never share grid nodes (no contact) and neighbours on the reference grid "
                          "stay tied; use one body or an updated-Lagrangian update (musl, usl, usf)")


def build_solver(config: Config, method: Method | Integration | None = None, path: KernelPath | None = None,
                 dt: float | None = None) -> Solver:
    """Allocate fields for ``config``, seed the points and return a solver of ``method``
    (default: the all-default method) at t = 0.

    ``path`` forces the kernel path (None: automatic); ``dt`` overrides the validated time
    step, for stability studies only. Requires ``ti.init`` to have been called.
    """
    if method is None:
        method = Method()
    elif isinstance(method, Integration):  # an integration rule alone: the default other axes
        method = Method(integration=method)
    check_method(config, method)

    check_memory(config)  # before anything is allocated, on every path that builds a solver
    setup = config.setup
    ramp = None
    holds = ()
    if setup is None:
        grid = grid_spec(config)
        points = seed_points(config)
        free = free_dofs(config, grid)
        load = GravityRamp(config.gravity, config.ramp_time, config.ramp_shape is RampShape.COSINE)
    else:
        grid = setup.grid(config)
        points = setup.seed(config)
        free = setup.free_dofs(config, grid)
        load = body_force(config)
        if setup.tractions:
            ramp = FormulaRamp(setup.traction_ramp)
        holds = setup.holds(config, points["x0"])
    if path is None:
        path = kernel_paths.choose(method.basis.label, len(points["x0"]),
                                   lambda n, p: build_solver(calibration_config(n, method), Method(basis=method.basis), p))
    state = State(len(points["x0"]), grid)
    # the solver declares its fields before state.load launches the first kernel, so the model
    # and its solver share one SNode tree (see State)
    solver = Solver(config, method, state, load, path=path, dt=dt, traction_ramp=ramp,
                    **({"holds": holds} if holds else {}))
    state.load(points, free)
    return solver


def calibration_config(n_points: int, method: Method) -> Config:
    """The problem the kernel paths are timed on (:mod:`.kernel_paths`): the paper's elastic
    cantilever refined to about ``n_points`` points (256 at h = 0.5 m), under the kinematics
    the basis needs."""
    config = SCENARIOS["cantilever-elastic"].config.replace(cell_size=8.0 / math.sqrt(max(n_points, 1)))
    if getattr(method.basis, "deformed_domain", False):
        config = config.replace(kinematics=Kinematics.FINITE)
    return config


def body_force(config: Config):
    """The load object (``@ti.func value(X, x, t)``) of a setup's body force."""
    bf = config.setup.body_force
    if bf.kind == "gravity":
        return GravityRamp.from_config(config)
    if bf.kind == "expression":
        return FormulaLoad(bf.x, bf.y)
    return BODY_FORCES[bf.kind](config)
