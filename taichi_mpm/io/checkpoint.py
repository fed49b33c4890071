"""Checkpoints: everything needed to continue a run, in one atomically written NPZ.

A checkpoint holds the point state, the history so far, the snapshots kept for
PNG frames (their colour range is fixed over the whole run, so they are drawn at
the end), the energy put in at t = 0 (for the blow-up check) and the stepping
wall time so far. The grid holds no state between steps, so nothing of it is saved.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from ..engine.driver import Record
from .output import atomic_write
from ..engine.solver import Totals
from ..engine.state import Snapshot

CHECKPOINT_NAME = "checkpoint.npz"
TOTALS_FIELDS = [f.name for f in fields(Totals)]
SNAPSHOT_ARRAYS = [f.name for f in fields(Snapshot) if f.name not in ("t", "step")]


@dataclass
class Checkpoint:
    """A run's state at one output time."""

    state: Snapshot
    records: list[Record]  # history rows (without snapshots)
    frames: list[Snapshot]
    energy_in: float  # J, kinetic + strain at t = 0
    wall_time_s: float


def _pack(prefix: str, snap: Snapshot) -> dict[str, np.ndarray]:
    out = {f"{prefix}{name}": getattr(snap, name) for name in SNAPSHOT_ARRAYS}
    out[f"{prefix}t"] = np.array(snap.t)
    out[f"{prefix}step"] = np.array(snap.step)
    return out


def _unpack(prefix: str, data: dict) -> Snapshot:
    kwargs = {name: data[f"{prefix}{name}"] for name in SNAPSHOT_ARRAYS}
    return Snapshot(t=float(data[f"{prefix}t"]), step=int(data[f"{prefix}step"]), **kwargs)


def write_checkpoint(folder: Path, ckpt: Checkpoint) -> Path:
    """Write ``folder/checkpoint.npz`` atomically and return its path."""
    arrays = _pack("state_", ckpt.state)
    arrays["history_t"] = np.array([r.t for r in ckpt.records])
    arrays["history_step"] = np.array([r.step for r in ckpt.records])
    for name in TOTALS_FIELDS:
        arrays[f"history_{name}"] = np.array([getattr(r.totals, name) for r in ckpt.records])
    arrays["n_frames"] = np.array(len(ckpt.frames))
    for k, snap in enumerate(ckpt.frames):
        arrays.update(_pack(f"frame{k}_", snap))
    arrays["energy_in"] = np.array(ckpt.energy_in)
    arrays["wall_time_s"] = np.array(ckpt.wall_time_s)
    path = Path(folder) / CHECKPOINT_NAME
    atomic_write(path, lambda f: np.savez(f, **arrays))
    return path


def read_checkpoint(folder: Path) -> Checkpoint:
    """Read ``folder/checkpoint.npz``."""
    with np.load(Path(folder) / CHECKPOINT_NAME) as npz:
        data = {k: npz[k] for k in npz.files}
    records = []
    for k in range(len(data["history_t"])):
        totals = Totals(**{name: float(data[f"history_{name}"][k]) for name in TOTALS_FIELDS})
        records.append(Record(float(data["history_t"][k]), int(data["history_step"][k]), totals))
    frames = [_unpack(f"frame{k}_", data) for k in range(int(data["n_frames"]))]
    return Checkpoint(state=_unpack("state_", data), records=records, frames=frames,
                      energy_in=float(data["energy_in"]), wall_time_s=float(data["wall_time_s"]))
