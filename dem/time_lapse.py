"""A drying run as a time lapse: the frames kept in memory, drawn by a fixed camera.

A micrograph of the dried packing cannot show which neighbours held a capillary bridge
before drying (``benchmarks/results/observable_truth.md``), and the crack rule decides
from those bonds. A time lapse can: the wet frame's contacts are the bonds, and the
beads followed to the dried frame show which of them still touch.
:class:`FrameRecorder` keeps a run's frames (an ``observer`` for :func:`dem.simulate`);
:func:`render_time_lapse` draws them as a microscope would, one camera for all frames
(same pixel size and field of view), each frame with its own noise.

>>> import dem
>>> rec = dem.FrameRecorder(every=10)                                  # doctest: +SKIP
>>> result = dem.simulate(dem.Params(phi=2, delta_hat=0.1, friction=0.01,
...                                  disk_radius=8), observer=rec)    # doctest: +SKIP
>>> lapse = dem.render_time_lapse(rec.frames, px_per_wet_radius=12,
...                               wet_radius_um=35)                    # doctest: +SKIP
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

__all__ = ["FrameRecorder", "TimeLapse", "render_time_lapse", "write_time_lapse",
           "truth_path"]


class FrameRecorder:
    """Keep every ``every``-th frame of a drying run in memory (an ``observer``).

    The wet frame (step 0) and the last frame are always kept. Each kept frame is a dict
    ``step``, ``rho`` (radius over the wet radius), ``positions (M, 2)``, ``radii (M,)``,
    ``bonds (B0, 2)`` and ``intact (B0,)`` [R_wet], copied.

    Parameters
    ----------
    every : int
        Keep every ``every``-th drying increment.
    """

    def __init__(self, every: int = 1):
        if isinstance(every, bool) or int(every) != every or every < 1:
            raise ValueError(f"every must be a positive integer, got {every!r}")
        self.every = int(every)
        self.frames: list[dict] = []
        self._last = None

    def __call__(self, frame: dict) -> None:
        copy = {k: frame[k].copy() if isinstance(frame[k], np.ndarray) else frame[k]
                for k in ("step", "rho", "positions", "radii", "bonds", "intact")}
        if not self.frames or int(frame["step"]) % self.every == 0:
            self.frames.append(copy)
            self._last = None
        else:
            self._last = copy

    def finish(self) -> list[dict]:
        """The kept frames, with the run's last frame appended if it was skipped."""
        if self._last is not None:
            self.frames.append(self._last)
            self._last = None
        return self.frames


@dataclass(frozen=True)
class TimeLapse:
    """Frames of one run drawn by one camera.

    Attributes
    ----------
    images : (F, H, W) uint16
        The micrographs, wet first.
    steps : (F,) int
        Drying increment of each frame.
    centres_px : (F, M, 2) float
        Exact bead centres ``(x, y)`` in each frame [px] (the truth a tracker is
        measured against).
    radii_px : (F, M) float
        Bead radii in each frame [px].
    pixel_um : float
        Pixel size [um].
    truth : dict or None
        The last frame's crack network by the default rule (when the frames carry
        ``bonds`` and ``intact``): ``N_cells``, ``n_clusters``, ``M``,
        ``crack_length_px``, ``interior_crack_length_px``, ``boundary_length_px`` and
        the same lengths in um.
    """

    images: np.ndarray
    steps: np.ndarray
    centres_px: np.ndarray
    radii_px: np.ndarray
    pixel_um: float
    truth: dict | None = None

    def save(self, path) -> Path:
        """Write :func:`write_time_lapse` (``path``: ``LAPSE.tif``)."""
        return write_time_lapse(self, path)


def render_time_lapse(frames, *, px_per_wet_radius: float = 12.0,
                      wet_radius_um: float = 35.0, seed: int = 0, **look) -> TimeLapse:
    """Draw the frames of a run with one camera.

    Parameters
    ----------
    frames : sequence of dict
        :class:`FrameRecorder` frames (or any states with ``positions`` and ``radii``
        in R_wet), wet first.
    px_per_wet_radius : float
        Pixels per wet bead radius; the camera's pixel size is ``wet_radius_um`` over it
        for every frame, so dried beads are drawn ``rho`` times as large.
    wet_radius_um : float
        ``R_wet`` [um].
    seed : int
        Frame ``k`` is drawn with seed ``seed + k`` (its own camera noise).
    **look
        :func:`dem.render` options of the optics and camera (``photons``,
        ``read_noise``, ``blur_px``, ``texture``, ``bead_contrast_spread``,
        ``gradient``, ``vignetting``, ``margin``).

    Returns
    -------
    TimeLapse
    """
    from dem.rendering import _check_options, _draw, _frame, _positive

    frames = list(frames)
    if not frames:
        raise ValueError("render_time_lapse needs at least one frame")
    px_per_wet_radius = _positive("px_per_wet_radius", px_per_wet_radius)
    wet_radius_um = _positive("wet_radius_um", wet_radius_um)
    known = {"photons", "read_noise", "blur_px", "texture", "bead_contrast_spread",
             "gradient", "vignetting", "margin"}
    unknown = set(look) - known
    if unknown:
        raise TypeError(f"unknown option(s): {', '.join(sorted(unknown))}")
    opts = {**dict(photons=2000.0, read_noise=5.0, blur_px=0.8, texture=0.08,
                   bead_contrast_spread=0.04, gradient=0.15, vignetting=0.2, margin=0.06),
            **look}
    margin = opts.pop("margin")
    _check_options(margin=margin, **opts)
    states = []
    for f in frames:
        pos = np.asarray(f["positions"], float)
        rad = np.asarray(f["radii"], float)
        if pos.ndim != 2 or pos.shape[1] != 2 or rad.shape != (len(pos),) or len(pos) == 0:
            raise ValueError("each frame needs positions (M, 2) and radii (M,), M >= 1")
        if states and len(pos) != len(states[0][0]):
            raise ValueError("every frame must hold the same beads")
        states.append((pos, rad))
    # The camera: set by the wet frame (the packing only shrinks, so it stays in view;
    # the extent is taken over all frames in case a bead slides outward).
    lo = np.min([(p - r[:, None]).min(axis=0) for p, r in states], axis=0)
    hi = np.max([(p + r[:, None]).max(axis=0) for p, r in states], axis=0)
    view = SimpleNamespace(positions=np.array([lo, hi]), radii=np.zeros(2))
    shape, to_px = _frame(view, px_per_wet_radius, px_per_wet_radius, margin, None)
    images = np.empty((len(states),) + tuple(shape), np.uint16)
    centres = np.empty((len(states), len(states[0][0]), 2))
    radii = np.empty((len(states), len(states[0][0])))
    for k, (pos, rad) in enumerate(states):
        cx, cy = to_px(pos)
        rpx = np.ascontiguousarray(rad * px_per_wet_radius)
        images[k] = _draw(shape, cx, cy, rpx, float(rpx.mean()), seed=seed + k, **opts)[0]
        centres[k] = np.column_stack([cx, cy])
        radii[k] = rpx
    steps = np.array([int(f.get("step", k)) for k, f in enumerate(frames)], np.int64)
    pixel_um = wet_radius_um / px_per_wet_radius
    truth = None
    if "bonds" in frames[-1] and "intact" in frames[-1]:
        truth = _last_frame_truth(frames[-1], px_per_wet_radius, pixel_um)
    return TimeLapse(images=images, steps=steps, centres_px=centres, radii_px=radii,
                     pixel_um=pixel_um, truth=truth)


def _last_frame_truth(frame, px_per_unit, pixel_um) -> dict:
    from dem.crack_size import crack_network, crack_size
    from dem.result import cluster_labels

    pos, radii = np.asarray(frame["positions"], float), np.asarray(frame["radii"], float)
    bonds = np.asarray(frame["bonds"], np.int64).reshape(-1, 2)
    intact = np.asarray(frame["intact"], bool)
    labels = cluster_labels(len(pos), bonds, intact)
    geo = crack_network(pos, radii, labels, bonds, intact)
    size = crack_size(geo, radii)
    out = {"M": int(len(pos)), "n_clusters": int(labels.max() + 1), "N_cells": size["N_cells"]}
    for name, value in (("interior_crack_length", geo["medial_interior_length"]),
                        ("boundary_length", geo["boundary_length"]),
                        ("crack_length", geo["medial_interior_length"] + geo["boundary_length"])):
        out[f"{name}_px"] = float(value) * px_per_unit
        out[f"{name}_um"] = float(value) * px_per_unit * pixel_um
    return out


def truth_path(lapse_path) -> Path:
    """``LAPSE.truth.json`` beside ``LAPSE.tif``."""
    path = Path(lapse_path)
    return path.with_name(path.stem + ".truth.json")


def write_time_lapse(lapse: TimeLapse, path) -> Path:
    """Write a time lapse as one 16-bit OME-TIFF stack (axes ``TYX``) with its pixel
    size, and the last frame's truth (if any) as ``LAPSE.truth.json``, each atomically.

    ``crackscale beads LAPSE.tif`` and :func:`compare.drying_reading.read_drying` read
    it back; ImageJ and Fiji open it as a time series.

    Returns
    -------
    Path
        The stack's path.
    """
    import tifffile

    from dem._fileio import atomic_output, write_json_atomic

    path = Path(path)
    if path.suffix.lower() not in (".tif", ".tiff"):
        raise ValueError(f"time lapse path must end in .tif or .tiff, got {path.name}")
    px = lapse.pixel_um
    metadata = {"axes": "TYX", "PhysicalSizeX": px, "PhysicalSizeXUnit": "µm",
                "PhysicalSizeY": px, "PhysicalSizeYUnit": "µm"}
    with atomic_output(path) as tmp:
        tifffile.imwrite(tmp, lapse.images, ome=True, metadata=metadata,
                         photometric="minisblack", resolution=(1e4 / px, 1e4 / px),
                         resolutionunit="CENTIMETER", compression="zlib", predictor=True)
    if lapse.truth is not None:
        write_json_atomic(truth_path(path), {"pixel_size_um": px,
                                             "steps": lapse.steps.tolist(), **lapse.truth},
                          indent=1)
    return path
