"""The frictional return mappings (taichi_mpm/material/frictional.py, docs/granular.md).

Drucker-Prager and Mohr-Coulomb in plane strain, perfectly plastic, tension positive, stress
(xx, yy, zz, xy). The Taichi returns run in small kernels over batches of trial stresses and are
checked against

- the numpy reference (taichi_mpm/references/frictional.py: candidate active sets and the
  Kuhn-Tucker conditions, a separate derivation) on random batches;
- the yield conditions themselves (on the surface to round-off, inside everywhere);
- states built backwards from a point on the surface (sigma* = sigma + sum dl_i C : m_i,
  dl_i > 0: the return must give sigma back), for every region: cone, cut-off, corner, the
  apex; Mohr-Coulomb's plane, both edges, the apex;
- closed forms of loading paths: the oedometer (triaxial-compression edge) and the plane-strain
  biaxial test at constant lateral stress (passive limit);
- von Mises's radial return for phi = 0 (also in tension: no cut-off at p = 0);
- the flow rule: psi = 0 flows at constant volume, sin psi = (e1 + e3) / (e1 - e3) on Mohr-Coulomb's
  plane; psi = phi returns to the closest point in the energy norm.

Round-off: the returns and the reference agree to about 5e-15 of the stress scale (measured); the
tolerance used for "to round-off" is 1e-12 of the scale.
"""

import math

import numpy as np
import pytest
import taichi as ti

from taichi_mpm.config import ConfigError
from taichi_mpm.material import frictional as fr
from taichi_mpm.material.laws import compliance, contract, elastic_increment, radial_return
from taichi_mpm.references import frictional as ref

# the aluminium-rod column's elastic constants (Bui et al. 2008)
E, NU = 0.84e6, 0.3
G = E / (2.0 * (1.0 + NU))
K = E / (3.0 * (1.0 - 2.0 * NU))
LAM = K - 2.0 * G / 3.0
ROUND = 1e-12  # "to round-off", relative to the stress scale (measured errors: ~5e-15)

# (name, friction_angle, cohesion, dilatancy_angle, tensile_strength)
CASES = [
    ("sand", 30.0, 0.0, 0.0, math.inf),
    ("associated", 30.0, 1.0e4, 30.0, math.inf),
    ("bui", 19.8, 0.0, 0.0, math.inf),
    ("tresca", 0.0, 1.0e4, 0.0, math.inf),
    ("cutoff", 40.0, 5.0e3, 10.0, 5.0e3),
    ("cutoff-zero", 30.0, 1.0e4, 15.0, 0.0),
]
IDS = [c[0] for c in CASES]


# ----- kernels over batches (one compile each) -----
@ti.kernel
def _dp_kernel(trial: ti.types.ndarray(), out: ti.types.ndarray(), region: ti.types.ndarray(),
               work: ti.types.ndarray(), bulk: float, shear: float, alpha: float, k: float,
               beta: float, p_t: float):
    for i in range(trial.shape[0]):
        t = ti.Vector([trial[i, 0], trial[i, 1], trial[i, 2], trial[i, 3]])
        new, r, de, w = fr.drucker_prager_update(t, bulk, shear, alpha, k, beta, p_t)
        for j in ti.static(range(4)):
            out[i, j] = new[j]
        region[i] = r
        work[i, 0] = w
        work[i, 1] = fr.equivalent_plastic_strain(de)


@ti.kernel
def _mc_kernel(trial: ti.types.ndarray(), out: ti.types.ndarray(), region: ti.types.ndarray(),
               work: ti.types.ndarray(), bulk: float, shear: float, sin_phi: float,
               cos_phi: float, sin_psi: float, cohesion: float):
    for i in range(trial.shape[0]):
        t = ti.Vector([trial[i, 0], trial[i, 1], trial[i, 2], trial[i, 3]])
        new, r, de, w = fr.mohr_coulomb_update(t, bulk, shear, sin_phi, cos_phi, sin_psi, cohesion)
        for j in ti.static(range(4)):
            out[i, j] = new[j]
        region[i] = r
        work[i, 0] = w
        work[i, 1] = fr.equivalent_plastic_strain(de)


@ti.kernel
def _mises_kernel(trial: ti.types.ndarray(), out: ti.types.ndarray(), work: ti.types.ndarray(),
                  sigma_0: float):
    for i in range(trial.shape[0]):
        t = ti.Vector([trial[i, 0], trial[i, 1], trial[i, 2], trial[i, 3]])
        new = radial_return(t, sigma_0)
        de = compliance(t - new, E, NU)
        for j in ti.static(range(4)):
            out[i, j] = new[j]
        work[i, 0] = contract(new, de)
        work[i, 1] = work[i, 0] / sigma_0  # the engine's equivalent plastic strain (von Mises)


def constants(case, matching="plane-strain"):
    _, phi, c, psi, ts = case
    return fr.frictional_constants(phi, c, psi, ts, matching)


def run_dp(trial, C):
    trial = np.ascontiguousarray(trial, dtype=np.float64)
    out, region, work = np.zeros_like(trial), np.zeros(len(trial), np.int32), np.zeros((len(trial), 2))
    _dp_kernel(trial, out, region, work, K, G, C.alpha, C.k, C.beta, C.p_t)
    return out, region, work


def run_mc(trial, C):
    trial = np.ascontiguousarray(trial, dtype=np.float64)
    out, region, work = np.zeros_like(trial), np.zeros(len(trial), np.int32), np.zeros((len(trial), 2))
    _mc_kernel(trial, out, region, work, K, G, C.sin_phi, C.cos_phi, C.sin_psi, C.cohesion)
    return out, region, work


# ----- numpy helpers: the yield functions and the elasticity, written for the tests -----
def mean(s):
    return (s[:, 0] + s[:, 1] + s[:, 2]) / 3.0


def j2_root(s):
    p = mean(s)
    return np.sqrt(0.5 * ((s[:, 0] - p) ** 2 + (s[:, 1] - p) ** 2 + (s[:, 2] - p) ** 2)
                   + s[:, 3] ** 2)


def f_dp(s, C):
    return j2_root(s) + 3.0 * C.alpha * mean(s) - C.k


def principal(s):
    """Principal stresses, descending: the in-plane pair and sigma_zz."""
    m, r = 0.5 * (s[:, 0] + s[:, 1]), np.hypot(0.5 * (s[:, 0] - s[:, 1]), s[:, 3])
    return -np.sort(-np.stack([m + r, m - r, s[:, 2]], axis=1), axis=1)


def f_mc(s, C):
    w = principal(s)
    return (w[:, 0] - w[:, 2]) + (w[:, 0] + w[:, 2]) * C.sin_phi - 2.0 * C.cohesion * C.cos_phi


def inv_c(s):
    """C^-1 s for rows (xx, yy, zz, xy), tensor shear strain."""
    tr = s[:, :3].sum(axis=1, keepdims=True)
    e = ((1.0 + NU) * s - NU * tr * np.array([1.0, 1.0, 1.0, 0.0])) / E
    return e


def energy_dot(a, b):
    """a : C^-1 : b, row by row or as a matrix of all pairs (a (n, 4), b (m, 4))."""
    eb = inv_c(b)
    w = np.array([1.0, 1.0, 1.0, 2.0])
    return (a * w) @ eb.T


def c_times(e):
    """C : e for rows (xx, yy, zz, xy) with tensor shear."""
    tr = e[:, :3].sum(axis=1, keepdims=True)
    return LAM * tr * np.array([1.0, 1.0, 1.0, 0.0]) + 2.0 * G * e


def random_trials(case, n=400, seed=7):
    """Trial stresses around the material's strength: deviators up to a few times the scale,
    mean stresses from -3 to +1 scales, and rows with ties (sigma_xx = sigma_zz, xy = 0) and
    with no deviator."""
    scale = max(case[2], 1.0e4)
    rng = np.random.default_rng(seed)
    s = rng.normal(size=(n, 4)) * scale * np.array([2.0, 2.0, 2.0, 1.0])
    s[:, :3] += rng.uniform(-3.0, 1.0, size=(n, 1)) * scale
    s[: n // 10, 2] = s[: n // 10, 0]
    s[: n // 10, 3] = 0.0
    s[n // 10: n // 5, :3] = s[n // 10: n // 5, :1]
    s[n // 10: n // 5, 3] = 0.0
    return s, scale


def rotate_in_plane(s, angles):
    """Rows (xx, yy, zz, xy) rotated in the plane by the angles (radians)."""
    c, d = np.cos(angles), np.sin(angles)
    xx, yy, xy = s[:, 0], s[:, 1], s[:, 3]
    return np.stack([c * c * xx + d * d * yy - 2 * c * d * xy, d * d * xx + c * c * yy + 2 * c * d * xy,
                     s[:, 2], c * d * (xx - yy) + (c * c - d * d) * xy], axis=1)


def from_principal(w, slots, angles):
    """Stress rows with principal stresses w (n, 3) put on (in-plane major, in-plane minor,
    zz) by the permutation ``slots`` and rotated in the plane."""
    v = w[:, slots]
    a, b = np.maximum(v[:, 0], v[:, 1]), np.minimum(v[:, 0], v[:, 1])
    return rotate_in_plane(np.stack([a, b, v[:, 2], np.zeros(len(w))], axis=1), angles)


# ----- the constants -----
def test_matchings():
    for phi in (5.0, 19.8, 30.0, 45.0):
        t = math.tan(math.radians(phi))
        std = fr.frictional_constants(phi, 1.0e4, phi)
        flow = fr.frictional_constants(phi, 1.0e4, phi, matching="plane-strain-flow")
        # the tangent form (the material) and the sine form (the reference) of the same matching
        a, k, b = ref.plane_strain_match(phi, 1.0e4, phi)
        assert (std.alpha, std.k, std.beta) == pytest.approx((a, k, b), rel=1e-14)
        assert std.alpha == pytest.approx(t / math.sqrt(9 + 12 * t * t), rel=1e-15)
        # with psi = phi the flow matching is the usual one
        assert (flow.alpha, flow.k) == pytest.approx((std.alpha, std.k), rel=1e-14)
        # psi = 0: alpha = sin(phi)/3, k = c cos(phi)
        zero = fr.frictional_constants(phi, 1.0e4, 0.0, matching="plane-strain-flow")
        sp = math.sin(math.radians(phi))
        assert (zero.alpha, zero.k, zero.beta) == pytest.approx(
            (sp / 3, 1.0e4 * math.cos(math.radians(phi)), 0.0), rel=1e-14)
        # both cones share Mohr-Coulomb's apex c cot(phi)
        for C in (std, flow, zero):
            assert C.k / (3 * C.alpha) == pytest.approx(1.0e4 / math.tan(math.radians(phi)), rel=1e-13)
            assert C.apex == pytest.approx(1.0e4 / math.tan(math.radians(phi)), rel=1e-14)
    vm = fr.frictional_constants(0.0, 1.0e4)
    assert (vm.alpha, vm.k, vm.beta, vm.p_t, vm.apex) == (0.0, 1.0e4, 0.0, math.inf, math.inf)
    assert vm.von_mises_yield_stress == pytest.approx(math.sqrt(3) * 1.0e4, rel=1e-15)
    assert fr.frictional_constants(30.0, 1.0e4, tensile_strength=2.0e3).p_t == 2.0e3
    assert fr.frictional_constants(30.0, 0.0).p_t == 0.0  # cohesionless: the apex is p = 0


@pytest.mark.parametrize("kwargs, name", [
    (dict(friction_angle=-1.0, cohesion=1.0), "friction_angle"),
    (dict(friction_angle=90.0, cohesion=1.0), "friction_angle"),
    (dict(friction_angle=math.nan, cohesion=1.0), "friction_angle"),
    (dict(friction_angle=30.0, cohesion=-1.0), "cohesion"),
    (dict(friction_angle=30.0, cohesion=math.inf), "cohesion"),
    (dict(friction_angle=0.0, cohesion=0.0), "cohesion"),
    (dict(friction_angle=30.0, cohesion=1.0, dilatancy_angle=31.0), "dilatancy_angle"),
    (dict(friction_angle=30.0, cohesion=1.0, dilatancy_angle=-5.0), "dilatancy_angle"),
    (dict(friction_angle=30.0, cohesion=1.0, tensile_strength=-1.0), "tensile_strength"),
    (dict(friction_angle=30.0, cohesion=1.0, tensile_strength=math.nan), "tensile_strength"),
    (dict(friction_angle=30.0, cohesion=1.0, matching="circumscribed"), "matching"),
])
def test_bad_parameters(kwargs, name):
    with pytest.raises(ConfigError) as err:
        fr.frictional_constants(**kwargs)
    text = str(err.value)
    assert "\n" not in text and f"parameter '{name}'" in text
    assert repr(kwargs[name]) in text


# ----- random batches: the reference, the surfaces, elastic states -----
@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_drucker_prager_batch(case):
    trial, scale = random_trials(case)
    C = constants(case)
    out, region, work = run_dp(trial, C)
    expect, labels = ref.drucker_prager(trial, K, G, case[1], case[2], case[3], case[4])
    assert [ref.DP_REGIONS[r] for r in region] == labels
    assert np.abs(out - expect).max() <= ROUND * scale
    elastic = region == fr.ELASTIC
    assert np.array_equal(out[elastic], trial[elastic])  # untouched, bit for bit
    assert elastic.any() and (~elastic).sum() > len(trial) // 2
    # inside or on everywhere, on the active surface for every plastic row
    f, ft = f_dp(out, C), mean(out) - C.p_t
    assert np.all(f <= ROUND * scale) and np.all(ft <= ROUND * scale)
    active = np.where(region == fr.DP_TENSION, ft, np.where(region == fr.DP_CONE, f,
                                                             np.maximum(np.abs(f), np.abs(ft))))
    assert np.all(np.abs(active[~elastic]) <= ROUND * scale)
    assert np.all(work[:, 0] >= -ROUND * scale * scale / E)  # the plastic work is not negative
    assert np.all(work[elastic] == 0.0)


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_mohr_coulomb_batch(case):
    trial, scale = random_trials(case)
    C = constants(case)
    out, region, work = run_mc(trial, C)
    expect, labels = ref.mohr_coulomb(trial, K, G, case[1], case[2], case[3])
    assert [ref.MC_REGIONS[r] for r in region] == labels
    assert np.abs(out - expect).max() <= ROUND * scale
    elastic = region == fr.ELASTIC
    assert np.array_equal(out[elastic], trial[elastic])
    f = f_mc(out, C)
    assert np.all(f <= ROUND * scale)
    assert np.all(np.abs(f[~elastic]) <= ROUND * scale)
    w = principal(out)
    edge = w[:, 0] - w[:, 1], w[:, 1] - w[:, 2]
    assert np.all(np.abs(edge[0][region == fr.MC_EDGE_COMPRESSION]) <= ROUND * scale)
    assert np.all(np.abs(edge[1][region == fr.MC_EDGE_EXTENSION]) <= ROUND * scale)
    assert np.all(work[:, 0] >= -ROUND * scale * scale / E)
    seen = set(region.tolist())
    assert {fr.ELASTIC, fr.MC_PLANE, fr.MC_EDGE_COMPRESSION, fr.MC_EDGE_EXTENSION} <= seen


# ----- states built backwards from the surface: every region -----
def _dp_surface_states(C, n, rng, where):
    """Points of the cone (``cone``), the cut-off (``tension``) or the corner, and the trial
    states that return to them: sigma* = sigma + C : (dl_s m_s + dl_t I/3)."""
    scale = max(C.cohesion, 1.0e4)
    tau_c = C.k - 3.0 * C.alpha * C.p_t if math.isfinite(C.p_t) else math.inf
    dev = rng.normal(size=(n, 4))
    dev[:, :3] -= dev[:, :3].mean(axis=1, keepdims=True)
    dev /= np.sqrt(0.5 * (dev[:, :3] ** 2).sum(axis=1) + dev[:, 3] ** 2)[:, None]  # sqrt(J2) = 1
    if where == "cone":
        top = min(C.p_t, 0.0) if math.isfinite(C.p_t) else 0.0
        p = top - rng.uniform(0.0, 3.0, n) * scale
        tau = C.k - 3.0 * C.alpha * p
    elif where == "tension":
        p = np.full(n, C.p_t)
        tau = rng.uniform(0.0, 1.0, n) * tau_c
    else:
        p, tau = np.full(n, C.p_t), np.full(n, tau_c)
    sigma = p[:, None] * np.array([1.0, 1.0, 1.0, 0.0]) + tau[:, None] * dev
    m_s = dev / 2.0 + C.beta * np.array([1.0, 1.0, 1.0, 0.0])
    m_t = np.tile(np.array([1.0, 1.0, 1.0, 0.0]) / 3.0, (n, 1))
    dl_s = rng.uniform(0.1, 2.0, n)[:, None] * scale / G if where != "tension" else 0.0
    dl_t = rng.uniform(0.1, 2.0, n)[:, None] * scale / K if where != "cone" else 0.0
    return sigma, sigma + c_times(dl_s * m_s + dl_t * m_t), scale


@pytest.mark.parametrize("phi, c, psi, ts, where", [
    (30.0, 1.0e4, 0.0, math.inf, "cone"), (30.0, 1.0e4, 30.0, math.inf, "cone"),
    (30.0, 1.0e4, 0.0, math.inf, "corner"), (30.0, 1.0e4, 30.0, math.inf, "corner"),
    (19.8, 0.0, 0.0, math.inf, "corner"),
    (40.0, 5.0e3, 10.0, 2.0e3, "cone"), (40.0, 5.0e3, 10.0, 2.0e3, "tension"),
    (40.0, 5.0e3, 10.0, 2.0e3, "corner"), (0.0, 1.0e4, 0.0, 5.0e3, "tension"),
    (0.0, 1.0e4, 0.0, 5.0e3, "corner"),
], ids=lambda v: str(v))
def test_drucker_prager_returns_to_the_point_it_came_from(phi, c, psi, ts, where):
    """The apex is the corner when the cut-off is the cone's own apex (ts = inf, phi > 0)."""
    C = fr.frictional_constants(phi, c, psi, ts)
    sigma, trial, scale = _dp_surface_states(C, 200, np.random.default_rng(3), where)
    out, region, _ = run_dp(trial, C)
    code = {"cone": fr.DP_CONE, "tension": fr.DP_TENSION, "corner": fr.DP_CORNER}[where]
    assert np.all(region == code)
    assert np.abs(out - sigma).max() <= ROUND * scale
    if where == "corner" and not math.isfinite(ts):
        assert np.abs(out - C.apex * np.array([1.0, 1.0, 1.0, 0.0])).max() <= ROUND * scale


MC_PLANES = [(0, 2), (1, 2), (0, 1)]  # (major, minor) of the main plane and the edges' partners


def _mc_surface_states(C, n, rng, where):
    """Ordered principal stresses on the main plane, an edge or the apex, and the trial states
    that return to them (sigma* = sigma + D sum dl_i n_i, with the volumetric direction added
    at the apex), put on random slots (zz any of the three) and in-plane angles."""
    sp, cp, sq = C.sin_phi, C.cos_phi, C.sin_psi
    scale = max(C.cohesion, 1.0e4)
    apex = C.apex if sp > 0 else 0.0
    depth = rng.uniform(0.2, 3.0, n) * scale  # below the apex along the mean stress

    def n_vec(i, j, s):
        v = np.zeros(3)
        v[i], v[j] = 1.0 + s, -(1.0 - s)
        return v

    # a point of the main plane: s3 from s1, s2 between them
    if where == "apex":
        w = np.full((n, 3), apex)
        flows = [n_vec(i, j, sq) for i in range(3) for j in range(3) if i != j] + [np.ones(3)]
    else:
        s1 = (apex if sp > 0 else 0.0) - depth
        s3 = ((1.0 + sp) * s1 - 2.0 * C.cohesion * cp) / (1.0 - sp)
        if where == "plane":
            s2 = s3 + rng.uniform(0.05, 0.95, n) * (s1 - s3)
            flows = [n_vec(0, 2, sq)]
        elif where == "edge-compression":
            s2 = s1
            flows = [n_vec(0, 2, sq), n_vec(1, 2, sq)]
        else:
            s2 = s3
            flows = [n_vec(0, 2, sq), n_vec(0, 1, sq)]
        w = np.stack([s1, s2, s3], axis=1)
    D = LAM * np.ones((3, 3)) + 2.0 * G * np.eye(3)
    dl = rng.uniform(0.1, 2.0, (n, len(flows))) * scale / G
    wt = w + dl @ (np.array(flows) @ D)
    slots = [[0, 1, 2], [0, 2, 1], [1, 2, 0], [2, 0, 1], [1, 0, 2], [2, 1, 0]]
    pick = rng.integers(0, 6, n)
    angles = rng.uniform(0, np.pi, n)
    sig = np.empty((n, 4))
    tri = np.empty((n, 4))
    for q, slot in enumerate(slots):
        rows = pick == q
        sig[rows] = from_principal(w[rows], slot, angles[rows])
        tri[rows] = from_principal(wt[rows], slot, angles[rows])
    return sig, tri, scale


@pytest.mark.parametrize("phi, c, psi", [(30.0, 1.0e4, 0.0), (30.0, 1.0e4, 30.0), (19.8, 0.0, 0.0),
                                         (45.0, 2.0e3, 20.0), (0.0, 1.0e4, 0.0)],
                         ids=["30-0", "30-30", "bui", "45-20", "tresca"])
@pytest.mark.parametrize("where", ["plane", "edge-compression", "edge-extension", "apex"])
def test_mohr_coulomb_returns_to_the_point_it_came_from(phi, c, psi, where):
    if where == "apex" and phi == 0.0:
        pytest.skip("Tresca has no apex")
    C = fr.frictional_constants(phi, c, psi)
    sigma, trial, scale = _mc_surface_states(C, 200, np.random.default_rng(5), where)
    # the trial's ordering keeps the point's (D n keeps it for positive multipliers), so the
    # principal directions are the same and the return must give sigma back
    out, region, _ = run_mc(trial, C)
    assert np.all(region == ref.MC_REGIONS.index(where))
    assert np.abs(out - sigma).max() <= ROUND * scale


# ----- closed forms of loading paths -----
# (the constants go in as an ndarray: an annotation ti.types.vector(6, float) is resolved when
# this module is imported, before the session's ti.init, and so would be f32)
@ti.kernel
def _oedometer(law: ti.template(), cc: ti.types.ndarray(), dey: float, out: ti.types.ndarray(),
               region: ti.types.ndarray()):
    """Uniaxial strain steps (0, dey, 0, 0) from zero stress, in one thread."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        c = ti.Vector([cc[0], cc[1], cc[2], cc[3], cc[4], cc[5]])
        sig = ti.Vector.zero(float, 4)
        for n in range(out.shape[0]):
            trial = sig + elastic_increment(ti.Vector([0.0, dey, 0.0, 0.0]), LAM, G, True)
            new, r = _ret(law, trial, c)
            sig = new
            for j in ti.static(range(4)):
                out[n, j] = sig[j]
            region[n] = r


@ti.func
def _ret(law: ti.template(), trial, c):
    new = trial
    r = 0
    if ti.static(law == 0):
        new, r = fr.drucker_prager_return(trial, c[0], c[1], c[2], c[3], c[4], c[5])
    else:
        new, r = fr.mohr_coulomb_return(trial, c[0], c[1], c[2], c[3], c[4], c[5])
    return new, r


def _args(law, C):
    if law == 0:
        return np.array([K, G, C.alpha, C.k, C.beta, C.p_t])
    return np.array([K, G, C.sin_phi, C.cos_phi, C.sin_psi, C.cohesion])


@pytest.mark.parametrize("phi, c, psi", [(19.8, 0.0, 0.0), (15.0, 2.0e3, 5.0), (20.0, 1.0e3, 20.0)])
def test_oedometer_on_the_compression_edge(phi, c, psi):
    """Uniaxial compression in y (eps_xx = eps_zz = 0): sigma_xx = sigma_zz by symmetry, elastic
    sigma_xx / sigma_yy = nu / (1 - nu) until the first yield at
    eps_y = 2 c cos(phi) / ((1 + sin phi) lambda - (1 - sin phi)(lambda + 2 G)) (Mohr-Coulomb);
    (Drucker-Prager: eps_y = k / (3 K alpha - 2 G / sqrt(3))); then the stress stays on the
    triaxial-compression edge: Mohr-Coulomb (1 + sin phi) sigma_xx - (1 - sin phi) sigma_yy =
    2 c cos(phi), Drucker-Prager (sigma_xx - sigma_yy) / sqrt(3) + alpha (2 sigma_xx + sigma_yy) = k.
    Yielding at all needs nu / (1 - nu) < (1 - sin phi) / (1 + sin phi): phi < 23.6 deg at nu = 0.3
    (with c = 0 the first step yields)."""
    C = fr.frictional_constants(phi, c, psi)
    sp, cp = C.sin_phi, C.cos_phi
    dey, n = -1.0e-3, 400
    eps = dey * np.arange(1, n + 1)
    for law in (0, 1):
        out = np.zeros((n, 4))
        region = np.zeros(n, np.int32)
        _oedometer(law, _args(law, C), dey, out, region)
        xx, yy, zz = out[:, 0], out[:, 1], out[:, 2]
        scale = np.abs(yy).max()
        el = region == fr.ELASTIC
        assert np.array_equal(xx[el], zz[el]) and np.all(out[:, 3] == 0.0)
        assert np.abs(xx - zz).max() <= ROUND * scale
        assert el[0] == (c > 0) and not el[-1]
        assert np.all(np.diff(el.astype(int)) <= 0)  # yields once and stays plastic
        np.testing.assert_allclose(xx[el], NU / (1 - NU) * yy[el], rtol=1e-13)
        np.testing.assert_allclose(yy[el], (LAM + 2 * G) * eps[el], rtol=1e-13)
        first = np.argmax(~el)
        if law == 1:
            ey = 2 * c * cp / ((1 + sp) * LAM - (1 - sp) * (LAM + 2 * G))
        else:
            ey = C.k / (3 * K * C.alpha - 2 * G / math.sqrt(3))
        assert eps[first] <= ey and (first == 0 or eps[first - 1] > ey)
        if law == 1:
            assert np.all(region[~el] == fr.MC_EDGE_COMPRESSION)
            expect = (2 * c * cp + (1 - sp) * yy[~el]) / (1 + sp)
        else:
            assert np.all(region[~el] == fr.DP_CONE)
            r3 = 1 / math.sqrt(3)
            expect = (C.k + yy[~el] * (r3 - C.alpha)) / (r3 + 2 * C.alpha)
        assert np.abs(xx[~el] - expect).max() <= ROUND * scale


@ti.kernel
def _biaxial(law: ti.template(), cc: ti.types.ndarray(), p0: float, dey: float,
             out: ti.types.ndarray(), region: ti.types.ndarray(), worst: ti.types.ndarray()):
    """Plane-strain biaxial compression: steps with eps_yy += dey and the eps_xx increment that
    keeps sigma_xx = -p0 (secant iterations on the returned stress), from sigma = -p0 I.
    worst[0]: the largest |sigma_xx + p0| / p0 left."""
    ti.loop_config(serialize=True)
    for _ in range(1):
        c = ti.Vector([cc[0], cc[1], cc[2], cc[3], cc[4], cc[5]])
        worst[0] = 0.0
        sig = ti.Vector([-p0, -p0, -p0, 0.0])
        for n in range(out.shape[0]):
            x0 = -LAM * dey / (LAM + 2.0 * G)  # the elastic answer
            s0, r0 = _ret(law, sig + elastic_increment(ti.Vector([x0, dey, 0.0, 0.0]), LAM, G, True), c)
            g0 = s0[0] + p0
            new, r = s0, r0
            x1 = x0 - g0 / (LAM + 2.0 * G)
            g1 = g0
            for _it in range(50):
                if ti.abs(g0) <= 1e-13 * p0:
                    break
                s1, r1 = _ret(law, sig + elastic_increment(ti.Vector([x1, dey, 0.0, 0.0]), LAM, G, True), c)
                g1 = s1[0] + p0
                new, r = s1, r1
                if ti.abs(g1) <= 1e-13 * p0 or g1 == g0:
                    break
                x2 = x1 - g1 * (x1 - x0) / (g1 - g0)
                x0, g0, x1 = x1, g1, x2
            worst[0] = ti.max(worst[0], ti.abs(new[0] + p0) / p0)
            sig = new
            for j in ti.static(range(4)):
                out[n, j] = sig[j]
            region[n] = r


def dp_biaxial_limit(C, p0):
    """Drucker-Prager's steady plane-strain state at sigma_xx = -p0: deps_p_zz = 0 makes the
    deviatoric s_zz = -2 beta sqrt(J2), so the in-plane radius t and mean m satisfy
    t (1 - 3 alpha beta) / S + 3 alpha m = k, S = sqrt(1 - 3 beta^2); with m + t = -p0:
    sigma_yy = m - t."""
    g = math.sqrt(1 - 3 * C.beta ** 2) / (1 - 3 * C.alpha * C.beta)
    m = (-p0 - C.k * g) / (1 - 3 * C.alpha * g)
    return 2 * m + p0


@pytest.mark.parametrize("phi, c, psi, matching", [
    (30.0, 0.0, 30.0, "plane-strain"), (30.0, 2.0e3, 30.0, "plane-strain"),
    (30.0, 2.0e3, 0.0, "plane-strain-flow"), (19.8, 0.0, 0.0, "plane-strain-flow"),
    (30.0, 2.0e3, 0.0, "plane-strain"), (19.8, 0.0, 0.0, "plane-strain"),
])
def test_biaxial_passive_limit(phi, c, psi, matching):
    """Mohr-Coulomb's limit sigma_yy = -(p0 Kp + 2 c sqrt(Kp)), Kp = (1 + sin phi)/(1 - sin phi),
    from the first plastic step on; Drucker-Prager's steady state (dp_biaxial_limit) is reached
    as the elastic sigma_zz settles (geometrically in the strain: after the unit strain run here
    it is there to round-off, 1e-15 measured) and equals Mohr-Coulomb's when the matching holds for this
    psi (plane-strain with psi = phi, plane-strain-flow for any psi), not otherwise."""
    C = fr.frictional_constants(phi, c, psi, matching=matching)
    p0 = 1.0e4
    kp = (1 + C.sin_phi) / (1 - C.sin_phi)
    mc_limit = -(p0 * kp + 2 * c * math.sqrt(kp))
    n = 2500
    for law, dey in ((1, -2.0e-5), (0, -4.0e-4)):
        out = np.zeros((n, 4))
        region = np.zeros(n, np.int32)
        worst = np.zeros(1)
        _biaxial(law, _args(law, C), p0, dey, out, region, worst)
        assert worst[0] <= 1e-12  # the lateral stress held (iterated to 1e-13)
        plastic = region != fr.ELASTIC
        assert plastic[-1] and not plastic[0]
        if law == 1:
            assert np.all(region[plastic] == fr.MC_PLANE)
            assert np.abs(out[plastic, 1] / mc_limit - 1).max() <= ROUND
            w = principal(out[plastic])
            assert np.all((w[:, 1] == out[plastic, 2]))  # sigma_zz the intermediate stress
        else:
            limit = dp_biaxial_limit(C, p0)
            assert abs(out[-1, 1] / limit - 1) <= ROUND
            agrees = matching == "plane-strain-flow" or psi == phi
            assert (abs(limit / mc_limit - 1) <= ROUND) == agrees
            if psi == phi:  # the associated cone lies inside Mohr-Coulomb: never past the limit
                assert np.abs(out[:, 1]).max() <= abs(limit) * (1 + ROUND)


# ----- von Mises: phi = 0 -----
def test_phi_zero_is_von_mises_radial_return():
    """phi = 0: the cone is the von Mises cylinder sigma_0 = sqrt(3) c, with no tension cut-off
    (mean stresses up to +10 c return radially like compressive ones); with a finite tensile
    strength the cut-off acts, and only above it."""
    c = 1.0e4
    C = fr.frictional_constants(0.0, c)
    rng = np.random.default_rng(11)
    trial = rng.normal(size=(600, 4)) * c * np.array([2.0, 2.0, 2.0, 1.0])
    trial[:, :3] += rng.uniform(-5.0, 10.0, size=(600, 1)) * c
    out, region, work = run_dp(trial, C)
    vm, vm_work = np.zeros_like(trial), np.zeros((600, 2))
    _mises_kernel(trial, vm, vm_work, C.von_mises_yield_stress)
    assert set(region.tolist()) == {fr.ELASTIC, fr.DP_CONE}
    tension = mean(trial) > 0.0
    assert np.sum(tension & (region == fr.DP_CONE)) > 100  # many yield in tension
    assert np.abs(out - vm).max() <= ROUND * c
    for col in (0, 1):  # the plastic work; the equivalent plastic strain (the engine's d / sigma_0)
        assert np.abs(work[:, col] - vm_work[:, col]).max() <= ROUND * np.abs(vm_work[:, col]).max()
    np.testing.assert_array_equal(out[region == fr.ELASTIC], trial[region == fr.ELASTIC])
    # a finite tensile strength: the cut-off at p = 2 c, von Mises below it
    cut = fr.frictional_constants(0.0, c, tensile_strength=2.0 * c)
    out2, region2, _ = run_dp(trial, cut)
    below = mean(trial) <= 2.0 * c
    assert np.abs(out2[below] - vm[below]).max() <= ROUND * c
    assert np.all(region2[~below] >= fr.DP_TENSION)
    assert np.abs(mean(out2[~below]) - 2.0 * c).max() <= ROUND * c


# ----- the flow rule -----
def _batch_plastic_strain(trial, out):
    return inv_c(trial - out)


@pytest.mark.parametrize("phi, c", [(30.0, 1.0e4), (19.8, 0.0), (0.0, 1.0e4)])
def test_psi_zero_flows_at_constant_volume(phi, c):
    case = ("x", phi, c, 0.0, math.inf)
    trial, scale = random_trials(case, seed=13)
    C = constants(case)
    for run, smooth in ((run_dp, (fr.DP_CONE,)),
                        (run_mc, (fr.MC_PLANE, fr.MC_EDGE_COMPRESSION, fr.MC_EDGE_EXTENSION))):
        out, region, work = run(trial, C)
        de = _batch_plastic_strain(trial, out)
        rows = np.isin(region, smooth)
        assert rows.sum() > 100
        size = np.abs(de[rows]).max(axis=1)
        assert np.all(np.abs(de[rows, :3].sum(axis=1)) <= ROUND * size)
        # the apex (phi > 0) opens: its volumetric plastic strain is positive
        apex = region == (fr.DP_CORNER if run is run_dp else fr.MC_APEX)
        if phi > 0:
            assert apex.any() and np.all(de[apex, :3].sum(axis=1) > 0)


@pytest.mark.parametrize("phi, psi", [(30.0, 30.0), (30.0, 10.0), (45.0, 20.0)])
def test_dilatancy_angle(phi, psi):
    """Drucker-Prager's cone: tr(deps_p) / |dev deps_p| = 3 sqrt(2) beta; Mohr-Coulomb's plane:
    principal plastic strains e1 >= 0 = e2 >= e3 with (e1 + e3) / (e1 - e3) = sin(psi)."""
    case = ("x", phi, 1.0e4, psi, math.inf)
    trial, scale = random_trials(case, seed=17)
    C = constants(case)
    out, region, _ = run_dp(trial, C)
    de = _batch_plastic_strain(trial, out)
    rows = region == fr.DP_CONE
    tr = de[rows, :3].sum(axis=1)
    dev = de[rows] - tr[:, None] / 3 * np.array([1.0, 1.0, 1.0, 0.0])
    norm = np.sqrt((dev[:, :3] ** 2).sum(axis=1) + 2 * dev[:, 3] ** 2)
    np.testing.assert_allclose(tr / norm, 3 * math.sqrt(2) * C.beta, rtol=1e-11)
    out, region, _ = run_mc(trial, C)
    de = _batch_plastic_strain(trial, out)
    rows = region == fr.MC_PLANE
    e = principal(de[rows])  # the same function orders a strain's principal values
    size = e[:, 0] - e[:, 2]
    assert np.all(np.abs(e[:, 1]) <= ROUND * size)
    np.testing.assert_allclose((e[:, 0] + e[:, 2]) / size, C.sin_psi, rtol=1e-11)


@pytest.mark.parametrize("law", ["drucker-prager", "mohr-coulomb"])
@pytest.mark.parametrize("ts", [math.inf, 2.0e3])
def test_associated_return_is_the_closest_point(law, ts):
    """psi = phi (and the associated cut-off): sigma is the closest admissible point to the trial
    in the energy norm, so (sigma* - sigma) : C^-1 : (tau - sigma) <= 0 for every admissible tau
    (here: every returned stress of the batch and the apex). With psi = 0 it is not: the same
    check fails (so the check can fail)."""
    if law == "mohr-coulomb" and math.isfinite(ts):
        pytest.skip("Mohr-Coulomb has no separate cut-off")
    results = {}
    for psi in (30.0, 0.0):
        case = ("x", 30.0, 1.0e4, psi, ts)
        trial, scale = random_trials(case, n=300, seed=19)
        C = constants(case)
        out, region, _ = (run_dp if law == "drucker-prager" else run_mc)(trial, C)
        admissible = np.vstack([out, [[C.p_t if law == "drucker-prager" else C.apex] * 3 + [0.0]]])
        gram = energy_dot(trial - out, admissible) - np.sum(
            (trial - out) * np.array([1.0, 1.0, 1.0, 2.0]) * inv_c(out), axis=1)[:, None]
        results[psi] = gram.max() / (scale * scale / E)
    assert results[30.0] <= ROUND
    assert results[0.0] > 1e-3


# ----- Drucker-Prager and Mohr-Coulomb where they must agree -----
@pytest.mark.parametrize("phi, c, psi, matching", [
    (30.0, 1.0e4, 30.0, "plane-strain"), (19.8, 0.0, 19.8, "plane-strain"),
    (30.0, 1.0e4, 0.0, "plane-strain-flow"), (19.8, 0.0, 0.0, "plane-strain-flow"),
    (40.0, 3.0e3, 15.0, "plane-strain-flow"),
])
def test_dp_touches_mc_in_the_plane_strain_flow_state(phi, c, psi, matching):
    """Trial states whose deviatoric s_zz = -2 beta sqrt(J2) (the return keeps that ratio, so the
    plastic eps_zz increment is 0): the plane-strain-matched cone returns them exactly where
    Mohr-Coulomb does. And every stress inside the cone with sigma_zz the intermediate stress is
    inside Mohr-Coulomb (for the associated matching: f_DP >= S f_MC / 2, S = sqrt(1 - 3 alpha^2),
    f_MC = (s1 - s3) + (s1 + s3) sin(phi) - 2 c cos(phi): the cone's least value over sigma_zz at
    a fixed in-plane stress, reached at the flow state)."""
    C = fr.frictional_constants(phi, c, psi, matching=matching)
    rng = np.random.default_rng(23)
    n = 300
    scale = max(c, 1.0e4)
    s = math.sqrt(1 - 3 * C.beta ** 2)
    m = -rng.uniform(0.5, 3.0, n) * scale
    t = rng.uniform(1.0, 2.0, n) * (c * C.cos_phi - m * C.sin_phi)  # outside, up to twice
    d = -3 * C.beta * t / s
    trial = rotate_in_plane(np.stack([m + t, m - t, m + d, np.zeros(n)], axis=1),
                            rng.uniform(0, np.pi, n))
    dp, rdp, _ = run_dp(trial, C)
    mc, rmc, _ = run_mc(trial, C)
    assert np.all(rdp == fr.DP_CONE) and np.all(rmc == fr.MC_PLANE)
    assert np.abs(dp - mc).max() <= ROUND * scale
    de = _batch_plastic_strain(trial, dp)
    assert np.abs(de[:, 2]).max() <= ROUND * np.abs(de).max()
    if matching == "plane-strain" and psi == phi:
        trial, _ = random_trials(("x", phi, c, psi, math.inf), seed=29)
        sa = math.sqrt(1 - 3 * C.alpha ** 2)
        mid = principal(trial)[:, 1] == trial[:, 2]
        assert mid.sum() > 100
        gap = f_dp(trial[mid], C) - 0.5 * sa * f_mc(trial[mid], C)
        assert gap.min() >= -ROUND * scale


# ----- the engine's bookkeeping -----
def test_plastic_work_is_the_engines_dissipation():
    """From a stress sigma and a plane-strain strain increment deps (zz = 0): the engine books
    sigma_new : (deps - C^-1 (sigma_new - sigma)) (C^-1 from E and nu); the updates' plastic work
    new : deps_p, deps_p = C^-1 (trial - new) from K and G, is the same number."""
    case = CASES[1]
    C = constants(case)
    rng = np.random.default_rng(31)
    sig = -np.abs(rng.normal(size=(200, 4))) * 1.0e4
    de = rng.normal(size=(200, 4)) * 2.0e-2
    de[:, 2] = 0.0
    trial = sig + c_times(de)
    for run in (run_dp, run_mc):
        out, region, work = run(trial, C)
        engine = np.sum(out * np.array([1.0, 1.0, 1.0, 2.0]) * (de - inv_c(out - sig)), axis=1)
        assert np.abs(work[:, 0] - engine).max() <= ROUND * np.abs(engine).max()
        assert (region != fr.ELASTIC).sum() > 100
