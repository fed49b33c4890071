"""Measures computed from a run's point data (numpy only, no kernels)."""
from __future__ import annotations

import numpy as np

from .state import Snapshot

STRESS_COMPONENTS = ("sxx", "syy", "szz", "sxy")


def mises(stress: np.ndarray) -> np.ndarray:
    """Von Mises stress sqrt(3 J2) of (N, 4) stresses (xx, yy, zz, xy), Pa."""
    sxx, syy, szz, sxy = stress.T
    return np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3.0 * sxy ** 2)


def stress_field(snapshot: Snapshot, name: str) -> np.ndarray:
    """One of sxx, syy, szz, sxy, mises per point, Pa."""
    if name == "mises":
        return mises(snapshot.stress)
    return snapshot.stress[:, STRESS_COMPONENTS.index(name)]


def stress_extremes(snapshot: Snapshot) -> dict[str, list[float]]:
    """``{component: [min, max]}`` over all points, Pa."""
    out = {}
    for name in STRESS_COMPONENTS + ("mises",):
        values = stress_field(snapshot, name)
        out[name] = [float(values.min()), float(values.max())]
    return out


def wrong_signed_shear(snapshot: Snapshot) -> dict[str, float]:
    """Parasitic shear of a downward-loaded cantilever: sigma_xy > 0 is wrong-signed.

    Returns the fraction of points and of volume with sigma_xy > 0, and the
    largest positive sigma_xy (Pa, 0 if none).
    """
    sxy = snapshot.stress[:, 3]
    wrong = sxy > 0.0
    return {"point_fraction": float(wrong.mean()),
            "volume_fraction": float(snapshot.volume[wrong].sum() / snapshot.volume.sum()),
            "max_positive": float(max(sxy.max(), 0.0))}
