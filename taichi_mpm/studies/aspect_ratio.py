"""``taichi-mpm study aspect-ratio``: does selective integration matter when shear dominates?

The paper (Andersen, Andersen & Damkilde, NSCM-22, 2009) closes with an untested claim: where
shear stresses dominate, selective integration "may be necessary in order to have a physically
sound transition from elastic into plastic response". This study loads von Mises cantilevers of
depth H = 2 m and L/H = 0.5 ... 8 (the paper's E = 10 MPa, nu = 0, rho = 10 kg/m^3,
sigma_0 = 4 kPa) quasi-statically to collapse, for every integration rule on the linear and the
quadratic B-spline basis, in plane stress and plane strain, and compares the collapse loads and
plastic zones with limit analysis (:mod:`taichi_mpm.references.limit_analysis`) and with finer runs.

Loading (load control with damping). A uniform vertical shear traction on the right edge grows
linearly, P(t) = P_ref t / T (force per unit thickness, P_ref the upper limit-analysis estimate
min(M_p / L, V_p) of the plane), with mass-proportional damping alpha = 2 omega_1 (critical for
the first mode, omega_1 from the converged 2-D FE model, :mod:`taichi_mpm.references.fem`) and
T = ``RAMP_PERIODS`` / omega_1. Load control cannot hold a collapse load, so the run stops once
the tip has moved ``STOP_FACTOR`` times the elastic tip deflection at P_ref (or at t = END_LOAD T,
the load 2 P_ref). The time step is a fraction of h / c (``DT_FRACTIONS``) and at most
``DAMPING_STEP`` / alpha (the short beams' damping is stiff).

Collapse criterion (the plateau). The structure's own, quasi-static load is read from the energy
balance: with the work-conjugate deflection d(delta_bar) = dW_ext / P of the traction (the mean
downward motion of the loaded points),

    P_int = d(W_ext - K - D) / d(delta_bar)   (K kinetic energy, D damping dissipation),

the load that the internal forces carry (their work rate over the conjugate velocity: the inertia
and damping share of the applied load removed exactly in the energy sense). For an
energy-consistent rule W_ext - K - D = U_e + W_p (strain energy plus plastic work; the balance
error is reported); the paper's Scheme 2 (``selective``) is not energy-consistent (its force is
not the transpose of its strain operator), which is why the work of the forces is used.
Quasi-statically P_int = P; once a mechanism forms U_e stops changing and P_int = dW_p /
d(delta_bar), the mechanism's own (kinematic, upper-bound-like) collapse load, whatever the
damping. The collapse load is the plateau: the mean of P_int over the last ``PLATEAU_WINDOW`` of
the tip's travel. Its bias: a dynamic mechanism may differ from the static one (slightly high),
and the curves still rise slowly at the stop (the spread over the window, reported, 0.03-1 %).
A run whose rule does not keep the energy balance (:data:`ENERGY_CONSISTENT`) has no meaningful
P_int; :func:`finish_row` then takes the compliance criterion's load below.

Also reported, for comparison: the applied load at which the tangent compliance d(delta)/dP of
the applied-load curve first exceeds ``COMPLIANCE_RATIO`` times the elastic one. In beam theory
that is 0.991 P_bend (:func:`~taichi_mpm.references.limit_analysis.compliance_criterion_bias`,
0.9 % early); under a ramp it is late by the damping lag (about P_ref 2 / (omega_1 T)).
"""
from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from ..config import Config, Plane
from ..method import Method, parse_method
from ..problems.expression import Expression
from ..problems.registry import build_solver
from ..problems.setup import Body, BodyForce, Fix, Setup, Shape, Traction
from ..references import limit_analysis as la
from ..references.fem import PlaneModel
from ..parallel import map_cases
from .study import Study

HEIGHT = 2.0  # m
RATIOS = (0.5, 1.0, 2.0, 4.0, 8.0)  # L / H
YIELD_STRESS = 4.0e3  # Pa, the paper's sigma_0
YOUNGS_MODULUS = 10.0e6  # Pa
DENSITY = 10.0  # kg/m^3
RULES = ("standard", "selective", "selective-consistent", "bbar", "selective-bbar")
BASES = ("linear", "bspline2")
PLANES = ("stress", "strain")
CELL_SIZE = 0.25  # m: 8 cells through the depth
RAMP_PERIODS = 30.0  # T omega_1: the ramp to P_ref lasts this many first-mode radians
END_LOAD = 2.0  # the ramp runs on to this many P_ref (t_end = END_LOAD T) unless the tip stops it
DAMPING_RATIO = 1.0  # alpha = 2 zeta omega_1
STOP_FACTOR = 4.0  # stop when the tip has moved this many elastic deflections at P_ref
DT_FRACTIONS = {"linear": 0.8}  # of h / c (the linear basis is stable to 1.7, docs/studies/timestep)
DT_FRACTION = 0.5  # every other basis
DAMPING_STEP = 0.05  # alpha dt at most this (short beams' stiff damping; quasi-static accuracy)
OUTPUTS = 100  # history rows over the ramp time T
PLATEAU_WINDOW = 0.25  # last share of the tip travel averaged for the plateau
COMPLIANCE_RATIO = 10.0
COARSE_SIZE = 0.5  # m: the tests' level (4 cells through the depth)
COARSE_RATIOS = (8.0, 0.5)
# the converged references: (L / H, cell size, method, plane) at the finest practical h
REFERENCES = tuple((0.5, 0.0625, m, p) for m in RULES + ("bspline2+standard", "bspline2+selective-bbar")
                   for p in PLANES) + \
    tuple((0.5, 0.03125, m, p) for m in ("standard", "selective-bbar") for p in PLANES) + \
    ((8.0, 0.125, "selective-bbar", "stress"), (8.0, 0.125, "selective-bbar", "strain"),
     (8.0, 0.125, "standard", "strain"))


def first_frequency(length: float, plane: str) -> float:
    """omega_1 of the elastic cantilever from the Q9 FE model (rad/s)."""
    cfg = Config(length=length, height=HEIGHT, density=DENSITY, youngs_modulus=YOUNGS_MODULUS,
                 poisson_ratio=0.0, plane=Plane(plane), cell_size=HEIGHT / 8)
    ex = max(4, int(round(8 * length / HEIGHT)))
    return float(PlaneModel(cfg, elements=(ex, 8), n_modes=3).frequencies()[0])


def elastic_tip(load: float, length: float) -> float:
    """Timoshenko tip deflection of the elastic cantilever under end load P, m (nu = 0)."""
    inertia = HEIGHT ** 3 / 12.0
    g = YOUNGS_MODULUS / 2.0
    return load * length ** 3 / (3.0 * YOUNGS_MODULUS * inertia) + load * length / (5.0 / 6.0 * g * HEIGHT)


def case_config(ratio: float, plane: str, cell_size: float) -> tuple[Config, dict]:
    """The run's config and its loading parameters (P_ref, T, alpha, omega_1)."""
    length = ratio * HEIGHT
    bounds = la.collapse_bounds(length, HEIGHT, YIELD_STRESS, plane)
    p_ref = bounds["upper"]
    omega = first_frequency(length, plane)
    ramp = RAMP_PERIODS / omega
    alpha = 2.0 * DAMPING_RATIO * omega
    setup = Setup(
        bodies=(Body(Shape("rectangle", lo=(0.0, 0.0), hi=(length, HEIGHT))),),
        boundaries=(Fix("xy", xmax=0.0),),
        tractions=(Traction(0, (length, 0.0), (length, HEIGHT), (0.0, -p_ref / HEIGHT)),),
        traction_ramp=Expression(f"t / {ramp!r}", "setup.traction_ramp"),
        body_force=BodyForce("expression", Expression("0.0", "body_force.x"),
                             Expression("0.0", "body_force.y")),
        probe=(length, 0.5 * HEIGHT), parameters=("length", "height"))  # the study reads them
    out = ramp / OUTPUTS
    cfg = Config(length=length, height=HEIGHT, density=DENSITY, youngs_modulus=YOUNGS_MODULUS,
                 poisson_ratio=0.0, yield_stress=YIELD_STRESS, plane=Plane(plane), gravity=0.0,
                 ramp_time=0.0, damping=alpha, cell_size=cell_size, points_per_cell=2,
                 grid_margin=max(4 * cell_size, 0.5), t_end=END_LOAD * ramp, dt_fraction=DT_FRACTION,
                 output_interval=out, frame_interval=out, setup=setup)
    return cfg, {"p_ref": p_ref, "ramp_time": ramp, "damping": alpha, "omega_1": omega,
                 "bounds": bounds}


def _zone(snap, cell_size: float, length: float) -> dict:
    """Plastic-zone measures of a snapshot: yielded volume fraction, x-extent, active share."""
    yielded = snap.plastic_strain > 0.0
    active = snap.yielding > 0
    v = snap.volume
    return {"yielded_fraction": float(v[yielded].sum() / v.sum()),
            "active_fraction": float(v[active].sum() / v.sum()),
            "extent_x": float(snap.x0[yielded, 0].max() + 0.25 * cell_size) if yielded.any() else 0.0,
            "extent_x_over_L": (float(snap.x0[yielded, 0].max() + 0.25 * cell_size) / length
                                if yielded.any() else 0.0),
            "max_plastic_strain": float(snap.plastic_strain.max())}


def _cell_map(snap, cell_size: float, length: float) -> list[list[float]]:
    """Cell-averaged accumulated plastic strain on the initial cells, [row y][column x]."""
    nx, ny = int(round(length / cell_size)), int(round(HEIGHT / cell_size))
    ix = np.clip((snap.x0[:, 0] / cell_size).astype(int), 0, nx - 1)
    iy = np.clip((snap.x0[:, 1] / cell_size).astype(int), 0, ny - 1)
    s = np.zeros((ny, nx))
    c = np.zeros((ny, nx))
    np.add.at(s, (iy, ix), snap.plastic_strain)
    np.add.at(c, (iy, ix), 1.0)
    return [[float(f"{x:.4g}") for x in row] for row in (s / np.maximum(c, 1.0))]


def run_aspect_case(ratio: float, plane: str, method_label: str, cell_size: float = CELL_SIZE) -> dict:
    """One cantilever loaded to collapse: history, collapse loads, plastic zones. A top-level
    function of plain arguments (parallel engines can run it in another process)."""
    method = parse_method(method_label)
    cfg, load = case_config(ratio, plane, cell_size)
    cfg = cfg.replace(dt_fraction=DT_FRACTIONS.get(method.basis.label, DT_FRACTION))
    if DAMPING_STEP / load["damping"] < cfg.time_step:
        cfg = cfg.replace(dt=cfg.output_interval / math.ceil(cfg.output_interval * load["damping"]
                                                             / DAMPING_STEP))
    if method.basis.margin_cells * cell_size > cfg.grid_margin:
        cfg = cfg.replace(grid_margin=method.basis.margin_cells * cell_size)
    length = cfg.length
    solver = build_solver(cfg, method)
    start = time.perf_counter()
    solver.compile()
    compile_s = time.perf_counter() - start
    p_ref, ramp = load["p_ref"], load["ramp_time"]
    stop = STOP_FACTOR * elastic_tip(p_ref, length)
    every = cfg.steps_per_output
    t, P, tip, work, internal, stored, plastic = [0.0], [0.0], [0.0], [0.0], [0.0], [0.0], [0.0]
    zones, maps = [], []
    failure = None
    start = time.perf_counter()
    while solver.time < cfg.t_end - 1e-12:
        solver.advance(every)
        failure = solver.failure()
        if failure is not None:
            break
        tot = solver.measure()
        snap = solver.snapshot()
        t.append(solver.time)
        P.append(p_ref * min(solver.time, cfg.t_end) / ramp)
        tip.append(-tot.probe)
        work.append(tot.gravity_work)
        internal.append(tot.gravity_work - tot.kinetic - tot.damping_dissipation)
        stored.append(tot.strain + tot.plastic_dissipation)
        plastic.append(tot.plastic_dissipation)
        zones.append(_zone(snap, cell_size, length))
        maps.append(snap)
        if -tot.probe > stop:
            break
    wall = time.perf_counter() - start
    row = {"ratio": ratio, "length": length, "plane": plane, "method": method.label,
           "basis": method.basis.label, "rule": method.integration.label, "cell_size": cell_size,
           "n_points": solver.state.n_points, "dt": solver.dt, "steps": solver.step_count,
           "stable": failure is None, "wall_time_s": wall, "compile_s": compile_s,
           "stop_tip": stop, **{k: v for k, v in load.items() if k != "bounds"},
           **{f"bound_{k}": v for k, v in load["bounds"].items()}}
    if failure is not None:
        row["failure"] = failure[1]
        row["failure_t"] = failure[0] * solver.dt
    row["energy_balance_error"] = ((stored[-1] - internal[-1]) / work[-1]) if work[-1] > 0 else math.nan
    row.update(_collapse(np.array(t), np.array(P), np.array(tip), np.array(work),
                         np.array(internal), zones, load["bounds"]["upper"], length))
    row["history_work"] = work
    row["history_stored"] = stored
    row["history_internal_work"] = internal
    k_fy, k_c = row.pop("_first_yield_index"), row.pop("_collapse_index")
    row["zone_first_yield"] = zones[k_fy] if k_fy is not None else None
    row["zone_collapse"] = zones[k_c] if k_c is not None else None
    row["zone_end"] = zones[-1] if zones else None
    row["map_collapse"] = _cell_map(maps[k_c], cell_size, length) if k_c is not None else None
    row["map_first_yield"] = _cell_map(maps[k_fy], cell_size, length) if k_fy is not None else None
    row["t_collapse"] = t[k_c + 1] if k_c is not None else math.nan
    return row


def _collapse(t, P, tip, work, internal, zones, p_upper, length) -> dict:
    """Collapse loads from the history (see the module docstring)."""
    n = len(t)
    out: dict = {"history_t": t.tolist(), "history_load": P.tolist(), "history_tip": tip.tolist()}
    if n < 8:
        out.update(collapse_load=math.nan, _first_yield_index=None, _collapse_index=None)
        return out
    p_mid = 0.5 * (P[1:] + P[:-1])
    dbar = np.diff(work) / np.maximum(p_mid, 1e-30)
    with np.errstate(divide="ignore", invalid="ignore"):
        p_int = np.where(dbar > 0, np.diff(internal) / dbar, np.nan)
    out["history_internal_load"] = [float(x) for x in np.concatenate([[0.0], p_int])]
    # plateau: mean over the outputs in the last PLATEAU_WINDOW of the tip travel
    tip_mid = 0.5 * (tip[1:] + tip[:-1])
    window = (tip_mid >= (1.0 - PLATEAU_WINDOW) * tip[-1]) & np.isfinite(p_int)
    plateau = p_int[window]
    out["collapse_load"] = float(plateau.mean()) if plateau.size else math.nan
    out["collapse_load_spread"] = float(plateau.std() / plateau.mean()) if plateau.size > 1 else math.nan
    out["plateau_outputs"] = int(plateau.size)
    out["peak_internal_load"] = float(np.nanmax(p_int))
    # collapse reached: first output where P_int is within 2 % of the plateau
    ok = np.flatnonzero(p_int >= 0.98 * out["collapse_load"])
    out["_collapse_index"] = int(ok[0]) if ok.size else None
    # first yield: first output with any plastic strain; its load read from P_int
    fy = next((k for k, z in enumerate(zones) if z["yielded_fraction"] > 0), None)
    out["_first_yield_index"] = fy
    out["first_yield_load_applied"] = float(P[fy + 1]) if fy is not None else math.nan
    out["first_yield_load"] = float(p_int[fy]) if fy is not None else math.nan
    # tangent compliance of the applied-load curve against the elastic one
    elastic = (P > 0) & (P < 0.4 * p_upper)
    c_el = float(np.polyfit(P[elastic], tip[elastic], 1)[0]) if elastic.sum() >= 3 else math.nan
    comp = np.gradient(tip, P)
    above = np.flatnonzero((comp > COMPLIANCE_RATIO * c_el) & (P > 0.4 * p_upper))
    out["elastic_compliance"] = c_el
    out["collapse_load_compliance"] = float(P[above[0]]) if above.size else math.nan
    out["tip_end"] = float(tip[-1])
    return out


def _summary_rows(rows: list[dict]) -> list[dict]:
    keep = ("ratio", "plane", "basis", "rule", "cell_size", "stable", "collapse_load",
            "collapse_load_spread", "collapse_load_compliance", "first_yield_load", "bound_upper",
            "bound_interaction_lower", "bound_interaction_drucker", "bound_bending", "bound_shear",
            "wall_time_s")
    return [{k: r.get(k) for k in keep} for r in rows]


def aspect_ratio(methods: Sequence[Method] | None = None, cell_sizes: Sequence[float] | None = None,
                 ratios: Sequence[float] = RATIOS, planes: Sequence[str] = PLANES,
                 references: Sequence[tuple] | None = REFERENCES,
                 coarse: Sequence[float] = COARSE_RATIOS, workers: int | None = 1,
                 scheduler=None) -> dict:
    """Every rule and basis (or ``methods``), plane and L/H at one cell size (default 0.25 m),
    then the converged references ``(L/H, h, method, plane)`` and the coarse level
    (``COARSE_SIZE``, the tests' level) at the L/H in ``coarse``; collapse loads against the
    limit-analysis estimates."""
    start = time.perf_counter()
    main = study_cases(methods, cell_sizes, ratios, planes)
    labels = list(dict.fromkeys(case[2] for case in main))
    ref_cases = [(ratio, plane, label, rh) for ratio, rh, label, plane in (references or ())]
    low_cases = [(ratio, plane, label, COARSE_SIZE) for ratio in coarse for label in labels
                 for plane in planes]
    out = map_cases(aspect_case, main + ref_cases + low_cases, workers=workers,
                    scheduler=scheduler, desc="study aspect-ratio")
    rows = out[:len(main)]
    refs = [dict(r, reference=True) for r in out[len(main):len(main) + len(ref_cases)]]
    low = [dict(r, coarse=True) for r in out[len(main) + len(ref_cases):]]
    return assemble(rows, refs, cell_sizes[0] if cell_sizes else CELL_SIZE,
                    time.perf_counter() - start, low)


def aspect_case(item: tuple) -> dict:
    """:func:`run_aspect_case` of ``(L/H, plane, method label, h)``: the case that
    :func:`taichi_mpm.parallel.map_cases` runs, here or in a worker process."""
    return run_aspect_case(*item)


def study_cases(methods: Sequence[Method] | None = None, cell_sizes: Sequence[float] | None = None,
                ratios: Sequence[float] = RATIOS, planes: Sequence[str] = PLANES) -> list[tuple]:
    """``(L/H, plane, method, h)`` of the study's main grid, basis by basis."""
    labels = ([m.label for m in methods] if methods is not None
              else [r if b == "linear" else f"{b}+{r}" for b in BASES for r in RULES])
    h = cell_sizes[0] if cell_sizes else CELL_SIZE
    return [(ratio, plane, label, h) for label in labels for plane in planes for ratio in ratios]


def assemble(rows: list[dict], refs: list[dict], cell_size: float, wall: float,
             coarse: Sequence[dict] = ()) -> dict:
    """The study's result from its case rows, reference rows and coarse-level rows."""
    rows, refs, coarse = ([_compact(finish_row(r)) for r in group] for group in (rows, refs, coarse))
    result = {"study": "aspect-ratio", "rows": rows, "references": refs, "coarse": coarse,
              "cell_size": cell_size, "height": HEIGHT, "yield_stress": YIELD_STRESS,
              "youngs_modulus": YOUNGS_MODULUS, "density": DENSITY, "poisson_ratio": 0.0,
              "ramp_periods": RAMP_PERIODS, "end_load": END_LOAD, "damping_ratio": DAMPING_RATIO,
              "stop_factor": STOP_FACTOR, "compliance_ratio": COMPLIANCE_RATIO,
              "plateau_window": PLATEAU_WINDOW,
              "compliance_bias_beam_theory": la.compliance_criterion_bias(COMPLIANCE_RATIO),
              "total_wall_time_s": wall}
    result["spread"] = rule_spread(rows) + rule_spread(refs) + rule_spread(coarse)
    result["note"] = ("collapse load = plateau of P_int = d(W_ext - K - D)/d(delta_bar) (the load the "
                      f"internal forces carry) over the last {PLATEAU_WINDOW:g} of the tip travel; "
                      "bounds from limit_analysis")
    return result


HISTORY_POINTS = 40
MAP_RATIOS = (0.5, 2.0, 8.0)  # L/H whose collapse maps are kept (the zones figure's)
HISTORIES = ("history_t", "history_load", "history_tip", "history_internal_load")


def _compact(row: dict) -> dict:
    """The row as committed: the load-deflection histories at most ``HISTORY_POINTS`` outputs
    (and the last) to 5 significant digits, the energy histories (used by :func:`finish_row`)
    and the first-yield map dropped, the collapse map kept at the study's main cell size."""
    row = {k: v for k, v in row.items()
           if k not in ("history_work", "history_stored", "history_internal_work", "map_first_yield")}
    if row.get("reference") or row.get("coarse") or row["ratio"] not in MAP_RATIOS:
        row.pop("map_collapse", None)
    n = len(row.get("history_t", []))
    keep = sorted(set(range(0, n, max(1, math.ceil(n / HISTORY_POINTS)))) | {n - 1}) if n else []
    for key in HISTORIES:
        if key in row:
            row[key] = [float(f"{row[key][k]:.5g}") if isinstance(row[key][k], float)
                        and math.isfinite(row[key][k]) else row[key][k] for k in keep]
    return row


def rule_spread(rows: list[dict]) -> list[dict]:
    """Per L/H, plane and basis (at the finest h present): the largest relative difference of
    the collapse load and of the yielded volume fraction at collapse between the rules, over all
    rules and over the energy-consistent ones (the paper's Scheme 2 left out where it does not
    keep the energy balance)."""
    out = []
    keys = sorted({(r["ratio"], r["plane"], r["basis"]) for r in rows})
    for ratio, plane, basis in keys:
        mine = [r for r in rows if (r["ratio"], r["plane"], r["basis"]) == (ratio, plane, basis)
                and r["stable"] and np.isfinite(r["collapse_used"])]
        if mine:
            finest = min(r["cell_size"] for r in mine)
            mine = [r for r in mine if r["cell_size"] == finest]
        if len(mine) < 2:
            continue
        entry = {"ratio": ratio, "plane": plane, "basis": basis, "cell_size": mine[0]["cell_size"]}
        for tag, group in (("", mine), ("_consistent", [r for r in mine if r["energy_consistent"]])):
            loads = {r["rule"]: r["collapse_used"] for r in group}
            zones = [z for z in ((r["zone_collapse"] or {}).get("yielded_fraction", math.nan)
                                 for r in group) if np.isfinite(z)]
            ends = [z for z in ((r["zone_end"] or {}).get("yielded_fraction", math.nan)
                                for r in group) if np.isfinite(z)]
            if len(loads) < 2:
                entry.update({f"load_spread{tag}": math.nan, f"lowest{tag}": "-", f"highest{tag}": "-",
                              f"zone_spread{tag}": math.nan, f"zone_end_spread{tag}": math.nan})
                continue
            lo, hi = min(loads.values()), max(loads.values())
            entry.update({f"load_spread{tag}": (hi - lo) / lo, f"lowest{tag}": min(loads, key=loads.get),
                          f"highest{tag}": max(loads, key=loads.get),
                          f"zone_spread{tag}": ((max(zones) - min(zones)) / max(min(zones), 1e-12)
                                                if len(zones) > 1 else math.nan),
                          f"zone_end_spread{tag}": ((max(ends) - min(ends)) / max(min(ends), 1e-12)
                                                    if len(ends) > 1 else math.nan)})
        out.append(entry)
    return out


ENERGY_CONSISTENT = 0.02  # |balance error| / W_ext below which the work of the forces is U_e + W_p
# (the symmetric rules stay below 0.009 in every case of the study)


def finish_row(row: dict) -> dict:
    """Derived fields of a case row: whether its rule kept the energy balance, the collapse load
    used (the plateau, or for a rule that does not keep the balance the compliance criterion's
    load, its P_int meaningless), its ratio to the bounds, and the plateau of d(U_e + W_p) /
    d(delta_bar) (the stresses' own work; equal to P_int for a consistent rule)."""
    row = dict(row)
    bal = row.get("energy_balance_error", math.nan)
    row["energy_consistent"] = bool(np.isfinite(bal) and abs(bal) < ENERGY_CONSISTENT)
    used = row["collapse_load"] if row["energy_consistent"] else row.get("collapse_load_compliance", math.nan)
    row["collapse_criterion"] = "plateau" if row["energy_consistent"] else "compliance"
    row["collapse_used"] = used
    if not row["energy_consistent"]:  # P_int is not the load of the stresses: use the applied
        row["first_yield_load"] = row.get("first_yield_load_applied", math.nan)
        row["zone_collapse"] = None  # taken where P_int met its (meaningless) plateau
        row["map_collapse"] = None
        row["t_collapse"] = math.nan
    row["collapse_over_upper"] = used / row["bound_upper"]
    row["collapse_over_bending"] = used / row["bound_bending"]
    if "history_stored" in row and len(row["history_stored"]) > 8:
        P, tip = np.array(row["history_load"]), np.array(row["history_tip"])
        dbar = np.diff(row["history_work"]) / np.maximum(0.5 * (P[1:] + P[:-1]), 1e-30)
        with np.errstate(divide="ignore", invalid="ignore"):
            p_st = np.where(dbar > 0, np.diff(row["history_stored"]) / dbar, np.nan)
        tip_mid = 0.5 * (tip[1:] + tip[:-1])
        window = (tip_mid >= (1.0 - PLATEAU_WINDOW) * tip[-1]) & np.isfinite(p_st)
        row["collapse_load_stored"] = float(p_st[window].mean()) if window.any() else math.nan
    return row


def _fmt(v: object, digits: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.{digits}g}"
    return str(v)


def aspect_markdown(result: dict) -> str:
    """The study's tables: collapse loads per L/H, plane, basis and rule with the bounds; the
    converged references; the plastic zones; the spread between rules."""
    rows = [finish_row(r) for r in result["rows"]]
    refs = [finish_row(r) for r in result.get("references", [])]
    coarse = [finish_row(r) for r in result.get("coarse", [])]
    rules = list(dict.fromkeys(r["rule"] for r in rows))
    h = result["cell_size"]
    lines = [f"Cantilevers H = {result['height']:g} m, E = {result['youngs_modulus']:.3g} Pa, nu = 0, "
             f"rho = {result['density']:g} kg/m^3, von Mises sigma_0 = {result['yield_stress']:g} Pa; "
             f"end shear ramped to 2 P_ref over {2 * result['ramp_periods']:g} / omega_1 with damping "
             f"alpha = 2 omega_1; 2 x 2 points per cell.", "",
             f"### Collapse load P_c (N/m) and P_c / P_upper, h = {h:g} m", "",
             "P_upper = min(M_p / L, V_p); lower: m + v^2 = 1; Drucker: m + v^4 = 1 (limit_analysis). "
             "Plateau of P_int unless marked *: a rule that does not keep the energy balance "
             f"(|error| > {ENERGY_CONSISTENT:g} W_ext), given the load where d(delta)/dP exceeds "
             f"{result['compliance_ratio']:g} x the elastic compliance.", "",
             "| L/H | plane | basis | " + " | ".join(rules) + " | lower | Drucker | upper | spread (consistent rules) |",
             "|" + "---|" * (len(rules) + 7)]
    for key in sorted({(r["ratio"], r["plane"], r["basis"]) for r in rows},
                      key=lambda k: (k[2] != "linear", k[1] != "stress", k[0])):
        mine = {r["rule"]: r for r in rows if (r["ratio"], r["plane"], r["basis"]) == key}
        any_row = next(iter(mine.values()))
        cells = []
        for rule in rules:
            r = mine.get(rule)
            if r is None:
                cells.append("-")
                continue
            mark = "" if r["energy_consistent"] else "*"
            cells.append(f"{_fmt(r['collapse_used'])}{mark} ({_fmt(r['collapse_over_upper'], 3)})")
        ok = [r["collapse_used"] for r in mine.values() if r["energy_consistent"]
              and np.isfinite(r["collapse_used"])]
        spread = (max(ok) - min(ok)) / min(ok) if len(ok) > 1 else math.nan
        lines.append(f"| {key[0]:g} | {key[1]} | {key[2]} | " + " | ".join(cells) +
                     f" | {_fmt(any_row['bound_interaction_lower'])} | "
                     f"{_fmt(any_row['bound_interaction_drucker'])} | {_fmt(any_row['bound_upper'])} | "
                     f"{_fmt(100 * spread, 3)} % |")
    for title, group in (("Converged references (finer h)", refs), ("Coarse level, h = 0.5 m", coarse)):
        if not group:
            continue
        lines += ["", f"### {title}", "",
                  "| L/H | plane | method | h (m) | P_c (N/m) | P_c / P_upper | P_c / (M_p/L) | "
                  "plateau of d(U+W_p)/d(delta_bar) | criterion | balance error | yielded fraction at collapse | steps | wall (s) |",
                  "|" + "---|" * 13]
        for r in sorted(group, key=lambda r: (r["ratio"], r["plane"], r["method"], r["cell_size"])):
            z = r.get("zone_collapse") or {}
            lines.append(f"| {r['ratio']:g} | {r['plane']} | {r['method']} | {r['cell_size']:g} | "
                         f"{_fmt(r['collapse_used'])} | {_fmt(r['collapse_over_upper'], 3)} | "
                         f"{_fmt(r['collapse_over_bending'], 3)} | {_fmt(r.get('collapse_load_stored'))} | "
                         f"{r['collapse_criterion']} | {_fmt(r['energy_balance_error'], 2)} | "
                         f"{_fmt(z.get('yielded_fraction'), 3)} | {r['steps']} | {_fmt(r['wall_time_s'], 3)} |")
    lines += ["", f"### Plastic zone at first yield and at collapse, h = {h:g} m", "",
              "First yield: the first output with plastic strain (load read from P_int). Collapse: the "
              "first output with P_int within 2 % of the plateau. Yielded: share of the volume with "
              "accumulated plastic strain > 0; extent: largest x of a yielded point over L; active: "
              "share yielding in the last step.", "",
              "| L/H | plane | basis | rule | P_first yield (N/m) | P_c plateau (N/m) | P_c compliance "
              "(applied, N/m) | yielded at first yield | yielded at collapse | extent x/L at collapse | "
              "active at collapse | t_collapse (s) |",
              "|" + "---|" * 12]
    for r in sorted(rows, key=lambda r: (r["basis"] != "linear", r["plane"] != "stress", r["ratio"])):
        zf, zc = r.get("zone_first_yield") or {}, r.get("zone_collapse") or {}
        lines.append(f"| {r['ratio']:g} | {r['plane']} | {r['basis']} | {r['rule']} | "
                     f"{_fmt(r['first_yield_load'])} | {_fmt(r['collapse_load'])} | "
                     f"{_fmt(r['collapse_load_compliance'])} | {_fmt(zf.get('yielded_fraction'), 3)} | "
                     f"{_fmt(zc.get('yielded_fraction'), 3)} | {_fmt(zc.get('extent_x_over_L'), 3)} | "
                     f"{_fmt(zc.get('active_fraction'), 3)} | {_fmt(r.get('t_collapse'), 3)} |")
    lines += ["", "### Spread between the rules", "",
              "(max - min) / min over the rules at each L/H, plane and basis (finest h of the group); "
              "consistent: the rules that keep the energy balance.", "",
              "| L/H | plane | basis | h (m) | load spread, all | load spread, consistent | lowest | "
              "highest | yielded-fraction spread at collapse, all / consistent | same at the stop "
              "(tip at 4 elastic deflections), all / consistent |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for s in result["spread"]:
        lines.append(f"| {s['ratio']:g} | {s['plane']} | {s['basis']} | {s['cell_size']:g} | "
                     f"{_fmt(100 * s['load_spread'], 3)} % | {_fmt(100 * s['load_spread_consistent'], 3)} % | "
                     f"{s['lowest_consistent']} | {s['highest_consistent']} | "
                     f"{_fmt(100 * s['zone_spread'], 3)} % / {_fmt(100 * s['zone_spread_consistent'], 3)} % | "
                     f"{_fmt(100 * s['zone_end_spread'], 3)} % / {_fmt(100 * s['zone_end_spread_consistent'], 3)} % |")
    lines += ["", f"Criterion: {result['note']}. Beam theory puts the compliance criterion "
              f"({result['compliance_ratio']:g} x elastic) at {result['compliance_bias_beam_theory']:.4f} "
              f"M_p / L (quasi-static); under the ramp it is late by the damping lag. Study wall time "
              f"{result['total_wall_time_s']:.0f} s."]
    return "\n".join(lines) + "\n"


RULE_COLOURS = {"standard": "tab:red", "selective": "tab:orange", "selective-consistent": "tab:green",
                "bbar": "tab:blue", "selective-bbar": "tab:purple"}
BASIS_STYLES = {"linear": ("-", "o"), "bspline2": ("--", "s")}


def aspect_figure(result: dict, path) -> None:
    """``aspect-ratio.png``: collapse load / P_upper against L/H per rule and basis with the
    bounds and the references (per plane), and the load-deflection curves of the shortest and the
    most slender beam; plus ``aspect-ratio-zones.png`` beside it: the plastic zones at collapse."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is loaded only when this runs

    from ..io.render import DPI  # deferred: matplotlib is loaded only when this runs

    rows = [finish_row(r) for r in result["rows"]]
    refs = [finish_row(r) for r in result.get("references", [])]
    ratios = sorted({r["ratio"] for r in rows})
    planes = [p for p in PLANES if any(r["plane"] == p for r in rows)]
    fig, axes = plt.subplots(len(planes), 3, figsize=(17, 5.0 * len(planes)), dpi=DPI,
                             layout="constrained", squeeze=False)
    fine = np.geomspace(min(ratios), max(ratios), 200)
    for i, plane in enumerate(planes):
        ax = axes[i, 0]
        b = [la.collapse_bounds(q * HEIGHT, HEIGHT, YIELD_STRESS, plane) for q in fine]
        up = np.array([x["upper"] for x in b])
        ax.plot(fine, [x["interaction_lower"] for x in b] / up, color="0.3", ls=":", lw=1.2,
                label="lower: m + v$^2$ = 1")
        ax.plot(fine, [x["interaction_drucker"] for x in b] / up, color="0.3", ls="-.", lw=1.2,
                label="Drucker: m + v$^4$ = 1")
        ax.plot(fine, [x["shear"] for x in b] / up, color="0.5", ls="--", lw=0.8, label="shear V$_p$")
        ax.plot(fine, [x["bending"] for x in b] / up, color="0.5", ls="-", lw=0.8, label="bending M$_p$/L")
        for label in dict.fromkeys(r["method"] for r in rows):
            mine = sorted((r for r in rows if r["method"] == label and r["plane"] == plane),
                          key=lambda r: r["ratio"])
            if not mine:
                continue
            ls, marker = BASIS_STYLES.get(mine[0]["basis"], ("-.", "^"))
            ax.plot([r["ratio"] for r in mine], [r["collapse_over_upper"] for r in mine], ls=ls,
                    marker=marker, ms=4, lw=1.0, color=RULE_COLOURS.get(mine[0]["rule"], "k"),
                    label=label, mfc="none" if not all(r["energy_consistent"] for r in mine) else None)
        for r in (r for r in refs if r["plane"] == plane):
            ax.plot(r["ratio"], r["collapse_over_upper"], marker="*", ms=9, ls="none",
                    color=RULE_COLOURS.get(r["rule"], "k"), mec="k", mew=0.5)
        ax.plot([], [], marker="*", ms=9, ls="none", color="w", mec="k", label="finer h (colour: rule)")
        ax.set_xscale("log")
        ax.set_xticks(ratios, [f"{q:g}" for q in ratios])
        ax.xaxis.set_minor_formatter(plt.NullFormatter())
        ax.set_ylim(0.3, 1.5)
        ax.set_xlabel("aspect ratio L/H (-)")
        ax.set_ylabel("collapse load / min(M$_p$/L, V$_p$) (-)")
        ax.set_title(f"plane {plane}: collapse load, h = {result['cell_size']:g} m "
                     "(open: compliance criterion)", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6, ncol=2)
        for j, ratio in enumerate((min(ratios), max(ratios))):
            ax = axes[i, j + 1]
            for r in (r for r in rows if r["plane"] == plane and r["ratio"] == ratio):
                ls, _ = BASIS_STYLES.get(r["basis"], ("-.", "^"))
                tip = np.array(r["history_tip"]) * 1e3
                colour = RULE_COLOURS.get(r["rule"], "k")
                ax.plot(tip, np.array(r["history_internal_load"]) / r["bound_upper"], ls=ls, color=colour,
                        lw=1.0, label=f"{r['method']}: P$_{{int}}$")
                if r["basis"] == "linear":
                    ax.plot(tip, np.array(r["history_load"]) / r["bound_upper"], ls=":", color=colour,
                            lw=0.7)
            any_row = next(r for r in rows if r["plane"] == plane and r["ratio"] == ratio)
            for key, style in (("interaction_lower", ":"), ("interaction_drucker", "-."), ("upper", "-")):
                ax.axhline(any_row[f"bound_{key}"] / any_row["bound_upper"], color="0.4", ls=style, lw=0.8)
            ax.plot([], [], ls=":", color="0.2", lw=0.7, label="applied P (linear basis)")
            ax.set_ylim(0.0, 1.6)
            ax.set_xlim(0.0, 1.05e3 * max(r["stop_tip"] for r in rows if r["ratio"] == ratio))
            ax.set_xlabel("tip deflection (mm)")
            ax.set_ylabel("load / min(M$_p$/L, V$_p$) (-)")
            ax.set_title(f"plane {plane}, L/H = {ratio:g}: load-deflection, t = 0 to "
                         f"{2 * any_row['ramp_time']:.3g} s (bounds: grey)", fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=5.5, ncol=2)
    fig.suptitle("Does selective integration matter when shear dominates? Von Mises cantilevers "
                 f"(H = {HEIGHT:g} m, sigma_0 = {YIELD_STRESS:g} Pa) loaded to collapse")
    fig.savefig(path)
    plt.close(fig)
    zones_figure(result, path.with_name(path.stem + "-zones.png"))
    zones_figure(result, path.with_name(path.stem + "-zones-bspline2.png"), basis="bspline2")


def zones_figure(result: dict, path, ratios: Sequence[float] = MAP_RATIOS,
                 basis: str = "linear", window: float = 4.0) -> None:
    """The accumulated plastic strain at collapse, cell by cell, on ``basis``: one column per
    rule, one row per L/H and plane (the first ``window`` H of the beam from the root)."""
    import matplotlib.pyplot as plt  # deferred: matplotlib is loaded only when this runs

    from ..io.render import DPI  # deferred: matplotlib is loaded only when this runs

    rows = [finish_row(r) for r in result["rows"] if r["basis"] == basis]
    rules = list(dict.fromkeys(r["rule"] for r in rows))
    lines = [(q, p) for p in PLANES for q in ratios if any(r["ratio"] == q and r["plane"] == p for r in rows)]
    if not rules or not lines:
        return
    spans = [min(q, window) for q, _ in lines]  # shown length / H
    width = 2.7
    fig, axes = plt.subplots(len(lines), len(rules), dpi=DPI, squeeze=False, layout="constrained",
                             figsize=(width * len(rules) + 1.0, sum(width / s + 0.55 for s in spans) + 0.6),
                             gridspec_kw={"height_ratios": [width / s + 0.55 for s in spans]})
    for i, (ratio, plane) in enumerate(lines):
        mine = [r for r in rows if r["ratio"] == ratio and r["plane"] == plane and r.get("map_collapse")]
        vmax = 1e3 * max((np.max(r["map_collapse"]) for r in mine), default=1.0) or 1.0
        image = None
        for j, rule in enumerate(rules):
            ax = axes[i, j]
            r = next((r for r in rows if r["ratio"] == ratio and r["plane"] == plane
                      and r["rule"] == rule), None)
            if r is None:
                ax.axis("off")
                continue
            if not r.get("map_collapse"):
                ax.text(0.5, 0.5, f"{basis}+{rule}, plane {plane}, L/H = {ratio:g}:\nno collapse state "
                        "(the rule does not keep\nthe energy balance; premature\ncollapse at "
                        f"P = {r['collapse_used']:.4g} N/m)", ha="center", va="center", fontsize=6,
                        transform=ax.transAxes)
                ax.set_xticks([])
                ax.set_yticks([])
                continue
            image = ax.imshow(1e3 * np.array(r["map_collapse"]), origin="lower", cmap="magma_r",
                              extent=(0, r["length"], 0, HEIGHT), vmin=0.0, vmax=vmax,
                              aspect="equal", interpolation="nearest")
            ax.set_xlim(0.0, min(r["length"], window * HEIGHT))
            star = "" if r["energy_consistent"] else " (energy not kept)"
            ax.set_title(f"{basis}+{rule}, plane {plane}, L/H = {ratio:g}\n"
                         f"t = {r['t_collapse']:.3g} s, P = {r['collapse_used']:.4g} N/m{star}", fontsize=6)
            ax.tick_params(labelsize=5)
            ax.set_xlabel("x (m)", fontsize=6)
            if j == 0:
                ax.set_ylabel("y (m)", fontsize=6)
        if image is not None:
            bar = fig.colorbar(image, ax=axes[i, :], shrink=0.9, pad=0.01, aspect=12)
            bar.set_label("plastic strain (1e-3)", fontsize=6)
            bar.ax.tick_params(labelsize=5)
    fig.suptitle(f"Plastic zones at collapse ({basis} basis, h = {result['cell_size']:g} m): cell "
                 f"averages of the accumulated plastic strain; L/H = 8 shown to x = {window * HEIGHT:g} m",
                 fontsize=9)
    fig.savefig(path)
    plt.close(fig)


STUDY = Study("aspect-ratio", "shear-dominated collapse: cantilevers of several aspect "
              "ratios loaded to collapse against limit analysis", aspect_ratio, aspect_markdown,
              aspect_figure)
