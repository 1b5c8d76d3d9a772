"""Drying trajectories as HOOMD-schema GSD files (open in OVITO, ``gsd.hoomd``, HOOMD-blue).

:class:`TrajectoryWriter` is an ``observer`` for :func:`dem.simulate`::

    with TrajectoryWriter("drying.gsd", every=5) as traj:
        result = dem.simulate(params, observer=traj)

Each frame holds, in reduced units [R_wet]:

- ``configuration``: ``step`` (drying increment), a 2D box (``dimensions = 2``,
  ``Lz = 0``) centred on the origin and holding the whole packing;
- ``particles``: ``N``, ``position`` (``z = 0``), ``diameter`` (``2 * radius``), one
  type ``"bead"``;
- ``bonds``: the intact capillary bonds (``N``, ``group``, one type ``"capillary"``),
  so broken bonds disappear from the frame in which they broke;
- ``log/dem/u`` (missing bonds ``3*M - B``), ``log/dem/rho`` (bead radius ratio
  ``R/R_wet``), ``log/dem/events`` (bonds broken so far), ``log/dem/bonds_intact``.

``gsd`` is an optional dependency (``pip install 'crackscale[gsd]'``), imported only
when a writer is created.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from dem._fileio import make_readable

__all__ = ["TrajectoryWriter"]

# Extra room around the packing in the box, as a fraction of its half width: OVITO
# draws the box, and beads on the edge should not touch it.
_BOX_MARGIN = 0.05

def _import_gsd_hoomd():
    try:
        import gsd.hoomd
    except ImportError:
        raise ImportError("writing a trajectory needs the optional gsd package: "
                          "pip install 'crackscale[gsd]' (or pip install gsd)") from None
    return gsd.hoomd


class TrajectoryWriter:
    """Write the frames of a drying run to a GSD file; use as ``observer=``.

    Parameters
    ----------
    path : str or Path
        Output ``.gsd`` file. It is written under a temporary name and renamed into
        place by :meth:`close`, so an interrupted run leaves no partial file.
    every : int
        Keep every ``every``-th drying increment (step 0, the wet packing, and the last
        frame are always kept).

    Raises
    ------
    ImportError
        ``gsd`` is not installed.
    ValueError
        ``every`` is not a positive integer.
    """

    def __init__(self, path, *, every: int = 1):
        if isinstance(every, bool) or int(every) != every or every < 1:
            raise ValueError(f"every must be a positive integer, got {every!r}")
        self._hoomd = _import_gsd_hoomd()
        self.path = Path(path)
        self.every = int(every)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".gsd",
                                   dir=self.path.parent)
        os.close(fd)
        self._tmp = Path(tmp)
        self._file = self._hoomd.open(self._tmp, mode="w")
        self._half_box = None
        self._pending = None  # the last frame seen, if it was not written
        self.frames_written = 0

    # -- observer ---------------------------------------------------------------
    def __call__(self, frame: dict) -> None:
        """Record one observer frame (every ``every``-th one; see the class docstring)."""
        if self._file is None:
            raise ValueError(f"trajectory {self.path} is already closed")
        if self.frames_written == 0 or int(frame["step"]) % self.every == 0:
            self._write(frame)
            self._pending = None
        else:
            self._pending = {k: np.array(v, copy=True) if isinstance(v, np.ndarray) else v
                             for k, v in frame.items()}

    def _box(self, positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
        extent = float(np.max(np.abs(positions), initial=0.0) + np.max(radii, initial=1.0))
        if self._half_box is None or extent > self._half_box:
            # The packing only shrinks, so the first box usually holds every frame.
            self._half_box = extent * (1.0 + _BOX_MARGIN)
        side = 2.0 * self._half_box
        return np.array([side, side, 0.0, 0.0, 0.0, 0.0])

    def _write(self, frame: dict) -> None:
        positions = np.asarray(frame["positions"], dtype=np.float64).reshape(-1, 2)
        radii = np.asarray(frame["radii"], dtype=np.float64).reshape(-1)
        bonds = np.asarray(frame["bonds"], dtype=np.int64).reshape(-1, 2)
        intact = np.asarray(frame["intact"], dtype=bool).reshape(-1)
        n = len(positions)
        f = self._hoomd.Frame()
        f.configuration.step = int(frame["step"])
        f.configuration.box = self._box(positions, radii)
        f.configuration.dimensions = 2
        f.particles.N = n
        f.particles.types = ["bead"]
        f.particles.typeid = np.zeros(n, dtype=np.uint32)
        f.particles.position = np.column_stack([positions, np.zeros(n)])
        f.particles.diameter = 2.0 * radii
        kept = bonds[intact]
        f.bonds.N = len(kept)
        f.bonds.types = ["capillary"]
        f.bonds.typeid = np.zeros(len(kept), dtype=np.uint32)
        f.bonds.group = kept.astype(np.uint32).reshape(-1, 2)
        f.log["dem/u"] = np.array([float(frame["u"])])
        f.log["dem/rho"] = np.array([float(frame["rho"])])
        f.log["dem/events"] = np.array([int(frame.get("events_so_far", 0))], dtype=np.int64)
        f.log["dem/bonds_intact"] = np.array([len(kept)], dtype=np.int64)
        self._file.append(f)
        self.frames_written += 1

    # -- lifetime ---------------------------------------------------------------
    def close(self, *, discard: bool = False) -> None:
        """Write the last frame if it was skipped, and move the file into place.

        ``discard=True`` deletes the partial file instead (a failed run).
        """
        if self._file is None:
            return
        try:
            if self._pending is not None and not discard:
                self._write(self._pending)
            self._pending = None
            self._file.close()
        finally:
            self._file = None
        if discard or self.frames_written == 0:
            self._tmp.unlink(missing_ok=True)
        else:
            make_readable(self._tmp)
            os.replace(self._tmp, self.path)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close(discard=exc_type is not None)
        return False

    def __del__(self):  # an unclosed writer leaves no stray temporary file
        if getattr(self, "_file", None) is not None:
            try:
                self.close(discard=True)
            except Exception:
                pass
