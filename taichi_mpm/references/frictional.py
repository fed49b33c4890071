"""Reference returns of the frictional materials (numpy only), written apart from the Taichi ones
(:mod:`taichi_mpm.material.frictional`) so that the tests compare two derivations.

Both returns here enumerate the candidate active sets of perfect plasticity and keep the one that
satisfies the Kuhn-Tucker conditions (Koiter's rule for the corners): the stress
sigma = sigma* - sum_i dl_i C : m_i with m_i the flow direction of surface i, f_i(sigma) = 0 on
the active set, dl_i >= 0, and every f_j(sigma) <= 0. The multipliers come from a linear solve
with the Jacobian built from the surfaces' gradients (both surfaces are linear along the return:
the deviator keeps its direction, the principal axes stay). Stresses are ``(N, 4)`` arrays
``(xx, yy, zz, xy)`` (tension positive) or 3x3 tensors inside.

- Drucker-Prager, written with I1 and the sine form of the plane-strain matching:
  alpha = sin(phi) / sqrt(9 + 3 sin^2 phi) (= tan(phi) / sqrt(9 + 12 tan^2 phi)); the surfaces are
  the cone sqrt(J2) + alpha I1 - k and the cut-off I1/3 - p_t, the cut-off's flow volumetric.
- Mohr-Coulomb, in the principal stresses of the full 3x3 tensor (``numpy.linalg.eigh``): the six
  planes (s_i - s_j) + (s_i + s_j) sin(phi) - 2 c cos(phi), i != j, every single plane and every
  pair tried, then the apex c cot(phi), whose flow is any non-negative combination of the six
  potentials and the volumetric direction (found by non-negative least squares).
"""
from __future__ import annotations

import itertools
import math

import numpy as np
from scipy.optimize import nnls

I3 = np.eye(3)

# the region labels (the Taichi returns' codes are the positions in these tuples)
DP_REGIONS = ("elastic", "cone", "tension", "corner")
MC_REGIONS = ("elastic", "plane", "edge-compression", "edge-extension", "apex")


def tensor(s: np.ndarray) -> np.ndarray:
    """(xx, yy, zz, xy) -> the 3x3 stress (or strain with tensor shear)."""
    return np.array([[s[0], s[3], 0.0], [s[3], s[1], 0.0], [0.0, 0.0, s[2]]])


def vector(t: np.ndarray) -> np.ndarray:
    return np.array([t[0, 0], t[1, 1], t[2, 2], 0.5 * (t[0, 1] + t[1, 0])])


def stiffness(eps: np.ndarray, bulk: float, shear: float) -> np.ndarray:
    """C : eps for a 3x3 tensor."""
    return bulk * np.trace(eps) * I3 + 2.0 * shear * (eps - np.trace(eps) / 3.0 * I3)


def plane_strain_match(phi_deg: float, c: float, psi_deg: float,
                       matching: str = "plane-strain") -> tuple[float, float, float]:
    """(alpha, k, beta) of the Drucker-Prager cone sqrt(J2) + alpha I1 - k, from the sines.

    ``plane-strain``: alpha = sin phi / R(phi), k = 3 c cos phi / R(phi), R = sqrt(9 + 3 sin^2);
    ``plane-strain-flow``: alpha, k such that the plane-strain flow state of the potential
    (deps_zz^p = 0, deviatoric s_zz = -2 beta sqrt(J2)) lies on Mohr-Coulomb."""
    sp, cp = math.sin(math.radians(phi_deg)), math.cos(math.radians(phi_deg))
    sq = math.sin(math.radians(psi_deg))
    beta = sq / math.sqrt(9.0 + 3.0 * sq * sq)
    if matching == "plane-strain":
        r = math.sqrt(9.0 + 3.0 * sp * sp)
        return sp / r, 3.0 * c * cp / r, beta
    # in-plane radius t, in-plane mean m: sqrt(J2) = t / S and the zz offset -3 beta t / S at the
    # flow state, S = sqrt(1 - 3 beta^2); the cone reads t (1 - 3 alpha beta) / S + 3 alpha m = k,
    # Mohr-Coulomb reads t + m sin(phi) = c cos(phi): match the two lines
    s = math.sqrt(1.0 - 3.0 * beta * beta)
    # 3 alpha S / (1 - 3 alpha beta) = sin(phi)  ->  alpha (3 S + 3 beta sin phi) = sin phi
    alpha = sp / (3.0 * s + 3.0 * beta * sp)
    return alpha, c * cp * (1.0 - 3.0 * alpha * beta) / s, beta


def _j2_root(t: np.ndarray) -> float:
    d = t - np.trace(t) / 3.0 * I3
    return math.sqrt(0.5 * np.sum(d * d))


def drucker_prager(trial: np.ndarray, bulk: float, shear: float, phi_deg: float, c: float,
                   psi_deg: float, tensile_strength: float = math.inf,
                   matching: str = "plane-strain", tol: float = 1e-10):
    """The reference Drucker-Prager return of each row of ``trial``: (stress, region labels)."""
    alpha, k, beta = plane_strain_match(phi_deg, c, psi_deg, matching)
    apex = k / (3.0 * alpha) if alpha > 0.0 else math.inf
    p_t = min(tensile_strength, apex)
    out = np.empty_like(trial)
    labels = []
    for row, s in enumerate(trial):
        T = tensor(s)
        scale = max(np.abs(T).max(), k, 1.0)
        dev = T - np.trace(T) / 3.0 * I3
        r = _j2_root(T)
        n_dev = dev / (2.0 * r) if r > 0.0 else np.zeros((3, 3))

        def surfaces(X):
            return np.array([_j2_root(X) + alpha * np.trace(X) - k, np.trace(X) / 3.0 - p_t])

        flows = [n_dev + beta * I3, I3 / 3.0]  # d g / d sigma of the cone and the cut-off
        found = None
        for active in ((), (0,), (1,), (0, 1)):
            if any(not math.isfinite(p_t) and i == 1 for i in active):
                continue
            steps = [stiffness(flows[i], bulk, shear) for i in active]
            dl = np.zeros(len(active))
            if active:
                f0 = surfaces(T)[list(active)]
                # the surfaces' gradients: linear along the return while the deviator keeps
                # its direction (checked below), so the solve is exact
                grads = [n_dev + alpha * I3, I3 / 3.0]
                jac = np.array([[np.sum(grads[i] * steps[j]) for j in range(len(active))]
                                for i in active])
                try:
                    dl = np.linalg.solve(jac, f0)
                except np.linalg.LinAlgError:
                    continue
            X = T - sum((d * st for d, st in zip(dl, steps)), np.zeros((3, 3)))
            Xdev = X - np.trace(X) / 3.0 * I3
            if np.sum(Xdev * dev) < -tol * scale * max(r, 1e-300):  # the deviator went through 0
                continue
            f = surfaces(X)
            if np.all(dl >= -tol) and np.all(f[np.isfinite(f)] <= tol * scale) and \
                    all(abs(f[i]) <= tol * scale for i in active):
                found = X, active
                break
        if found is None:
            raise ArithmeticError(f"no Kuhn-Tucker point for trial row {row}: {s}")
        X, active = found
        out[row] = vector(X)
        label = {(): "elastic", (0,): "cone", (1,): "tension", (0, 1): "corner"}[active]
        if active and math.isfinite(p_t) and abs(np.trace(X) / 3.0 - p_t) <= tol * scale and \
                abs(_j2_root(X) - (k - 3.0 * alpha * p_t)) <= tol * scale:
            label = "corner"  # the corner point, however it was reached (the apex: any region)
        labels.append(label)
    return out, labels


def _principal(T: np.ndarray):
    w, v = np.linalg.eigh(T)
    return w, v


def mohr_coulomb(trial: np.ndarray, bulk: float, shear: float, phi_deg: float, c: float,
                 psi_deg: float, tol: float = 1e-10):
    """The reference Mohr-Coulomb return of each row of ``trial``: (stress, region labels)."""
    sp, cp = math.sin(math.radians(phi_deg)), math.cos(math.radians(phi_deg))
    sq = math.sin(math.radians(psi_deg))
    pairs = [(i, j) for i in range(3) for j in range(3) if i != j]  # (major, minor)
    D = bulk * np.ones((3, 3)) + 2.0 * shear * (I3 - np.ones((3, 3)) / 3.0)

    def grad(i, j, s):
        g = np.zeros(3)
        g[i], g[j] = 1.0 + s, -(1.0 - s)
        return g

    N = np.array([grad(i, j, sp) for i, j in pairs])  # yield gradients
    n = np.array([grad(i, j, sq) for i, j in pairs])  # potential gradients

    def planes(w):
        return N @ w - 2.0 * c * cp

    out = np.empty_like(trial)
    labels = []
    for row, s in enumerate(trial):
        T = tensor(s)
        w, v = _principal(T)
        scale = max(np.abs(w).max(), c, 1.0)
        found = None
        for active in itertools.chain([()], itertools.combinations(range(6), 1),
                                      itertools.combinations(range(6), 2)):
            a = list(active)
            dl = np.zeros(len(a))
            if a:
                jac = N[a] @ D @ n[a].T
                if abs(np.linalg.det(jac)) < 1e-12 * np.abs(jac).max() ** len(a):
                    continue
                dl = np.linalg.solve(jac, planes(w)[a])
            x = w - (D @ n[a].T @ dl if a else 0.0)
            f = planes(x)
            if np.all(dl >= -tol) and np.all(f <= tol * scale):
                found = x, active
                break
        if found is None and sp > 0.0:
            x = np.full(3, c * cp / sp)
            eps_p = np.linalg.solve(D, w - x)
            gens = np.vstack([n, np.ones(3)]).T
            coef, res = nnls(gens, eps_p)
            if res <= tol * max(np.abs(eps_p).max(), 1e-300) * 10.0:
                found = x, "apex"
        if found is None:
            raise ArithmeticError(f"no Kuhn-Tucker point for trial row {row}: {s}")
        x, active = found
        out[row] = vector(v @ np.diag(x) @ v.T)
        if active == "apex":
            labels.append("apex")
        elif len(active) == 0:
            labels.append("elastic")
        elif len(active) == 1:
            labels.append("plane")
        else:
            (i1, j1), (i2, j2) = pairs[active[0]], pairs[active[1]]
            # the two planes share their minor stress: the two majors equal (triaxial compression)
            labels.append("edge-compression" if j1 == j2 else "edge-extension" if i1 == i2 else
                          "other")
    return out, labels
