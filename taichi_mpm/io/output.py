"""Files of a run: summary.json, history.csv, points_final.npz (no kernels, no plots).

Every file is written to a temporary name in the same folder and renamed into
place, so an interrupted run never leaves a truncated file; history.csv grows by whole
appended lines (:class:`HistoryFile`).
"""
from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np

from ..engine.driver import Record
from ..engine.state import Snapshot

_UMASK = os.umask(0)
os.umask(_UMASK)

HISTORY_COLUMNS = ("t", "tip_deflection", "kinetic", "strain", "gravity_work", "plastic_dissipation",
                   "damping_dissipation")


def atomic_write(path: Path, write: Callable[[io.BufferedWriter], None]) -> None:
    """Call ``write(file)`` on a temporary file beside ``path``, then rename it to ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename is None:
            exc.filename = str(path)  # one-line errors name the file
        raise


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[str]:
    """A temporary file name beside ``path`` for a writer that takes a file name (meshio,
    ffmpeg); renamed to ``path`` when the block ends without error, removed otherwise."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def json_safe(value: object) -> object:
    """Replace non-finite floats by strings so the JSON stays strict."""
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else ("-inf" if value < 0 else "nan")
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


NON_FINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


def from_json_safe(value: object) -> object:
    """The inverse of :func:`json_safe`: the strings it wrote back to non-finite floats."""
    if isinstance(value, str):
        return NON_FINITE.get(value, value)
    if isinstance(value, dict):
        return {k: from_json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [from_json_safe(v) for v in value]
    return value


def write_json(path: Path, data: object) -> None:
    """Atomically write ``data`` as indented JSON."""
    text = json.dumps(data, indent=2, allow_nan=True) + "\n"
    atomic_write(path, lambda f: f.write(text.encode()))


def history_rows(records: Iterable[Record]) -> list[list[float]]:
    """History rows, one per record, in the order of :data:`HISTORY_COLUMNS`."""
    return [[r.t, r.totals.probe, r.totals.kinetic, r.totals.strain,
             r.totals.gravity_work, r.totals.plastic_dissipation, r.totals.damping_dissipation]
            for r in records]


def write_history(path: Path, records: Iterable[Record]) -> None:
    """Atomically write history.csv."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(HISTORY_COLUMNS)
    for row in history_rows(records):
        writer.writerow([f"{v:.10g}" for v in row])
    atomic_write(path, lambda f: f.write(buf.getvalue().encode()))


class HistoryFile:
    """history.csv kept by appending: :meth:`start` writes the header and the rows so far
    atomically, :meth:`append` adds one row with a single ``write`` of the whole line to the
    end of the file (O(1) per row instead of rewriting it).

    A kill at any moment leaves a valid file: the line is complete or absent (a failed write
    is truncated back). Rows reach the disk with ``fsync`` at most every
    :attr:`FSYNC_EVERY_S` seconds and at :meth:`sync` (checkpoints, the end of the run);
    rows not yet synced survive a killed process, only a power loss can take them.
    """

    FSYNC_EVERY_S = 1.0

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._fd = -1
        self._last_sync = 0.0

    def start(self, records: Iterable[Record]) -> None:
        """(Re)write the file with ``records`` (a resume drops rows past the checkpoint)."""
        write_history(self.path, records)
        self.close()
        self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        self._last_sync = time.monotonic()

    def append(self, record: Record) -> None:
        """Add the row of ``record``."""
        line = ",".join(f"{v:.10g}" for v in history_rows([record])[0]) + "\n"
        size = os.fstat(self._fd).st_size
        try:
            written = os.write(self._fd, line.encode())
            if written != len(line):
                raise OSError(errno.ENOSPC, "short write (disk full?)", str(self.path))
        except OSError as exc:
            try:
                os.ftruncate(self._fd, size)
            except OSError:
                pass
            if exc.filename is None:
                exc.filename = str(self.path)
            raise
        if time.monotonic() - self._last_sync > self.FSYNC_EVERY_S:
            self.sync()

    def sync(self) -> None:
        """Flush the rows to the disk."""
        if self._fd >= 0:
            os.fsync(self._fd)
            self._last_sync = time.monotonic()

    def close(self) -> None:
        """Sync and close."""
        if self._fd >= 0:
            try:
                os.fsync(self._fd)
            finally:
                os.close(self._fd)
                self._fd = -1


def write_points(path: Path, snapshot: Snapshot) -> None:
    """Atomically write points_final.npz (x0, x, v, stress, mass, volume, plastic history,
    deformation gradient F (xx, xy, yx, yy) and J = det F (identity and 1 under small
    kinematics), body index)."""
    arrays = dict(x0=snapshot.x0, x=snapshot.x, v=snapshot.v, stress=snapshot.stress,
                  mass=snapshot.mass, volume=snapshot.volume,
                  plastic_strain=snapshot.plastic_strain,
                  plastic_dissipation=snapshot.plastic_dissipation,
                  gravity_work=snapshot.gravity_work,
                  damping_dissipation=snapshot.damping_dissipation,
                  deformation_gradient=snapshot.deformation_gradient, J=snapshot.jacobian,
                  body=snapshot.body, t=np.array(snapshot.t),
                  step=np.array(snapshot.step))
    atomic_write(path, lambda f: np.savez_compressed(f, **arrays))


def read_history(path: Path) -> dict[str, np.ndarray]:
    """history.csv as ``{column: array}``."""
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(HISTORY_COLUMNS)}
