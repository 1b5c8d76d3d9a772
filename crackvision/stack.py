"""Image stacks in TIFF files: which axis holds the frames, their times, one frame at a time.

A TIFF may hold more than one plane: a time-lapse filmed while a packing dries, but
also a z-stack or several channels. tifffile names the axes of its first series
(``series.axes``, e.g. ``"TYX"``, ``"ZYX"``, ``"TCYX"``, ``"IYX"``); this module reads
that layout, never the pixels, and then single frames on demand, so a long stack is
never held in memory at once.

Frame axes taken as a time series without being named: ``T`` (time: ImageJ frames,
OME ``SizeT``) and ``I`` / ``Q`` (a plain multi-page TIFF without axis metadata, or
tifffile's own "shaped" files: the usual export of a time-lapse). Any other axis
(``Z`` depth, ``C`` channel, ...) is refused unless the caller names it, because
analysing a z-stack plane by plane as if it were a time series gives numbers that
mean nothing. A stack with two axes of more than one plane (say ``T`` and ``C``) is
refused in any case: split it first.

Times [s] come from the metadata where present: ImageJ ``finterval`` (with its
``tunit``), OME ``Plane/@DeltaT`` per ``TheT`` (with ``DeltaTUnit``), else OME
``Pixels/@TimeIncrement`` (with ``TimeIncrementUnit``); otherwise they are unknown.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

#: Axes read as a time series without being named (module docstring).
TIME_AXES = "TIQ"
#: Axes of one plane: rows, columns, colour samples.
PLANE_AXES = "YXS"
#: Words for tifffile's axis letters, for messages.
AXIS_WORDS = {"T": "time", "Z": "depth (a z-stack)", "C": "channel", "I": "image sequence",
              "Q": "unknown", "E": "wavelength", "R": "tile/rotation", "H": "lifetime",
              "A": "angle", "P": "phase", "L": "exposure", "V": "view", "M": "mosaic"}
#: Seconds per time unit (lower-cased spellings found in ImageJ and OME metadata).
_TIME_UNIT_S = {"s": 1.0, "sec": 1.0, "second": 1.0, "seconds": 1.0,
                "ms": 1e-3, "msec": 1e-3, "millisecond": 1e-3, "milliseconds": 1e-3,
                "us": 1e-6, "µs": 1e-6, "microsecond": 1e-6, "microseconds": 1e-6,
                "min": 60.0, "minute": 60.0, "minutes": 60.0,
                "h": 3600.0, "hr": 3600.0, "hour": 3600.0, "hours": 3600.0}


class StackRefused(ValueError):
    """A stack that is not read as a time series without more information (the
    message says what to name), or has no such axis."""


@dataclasses.dataclass(frozen=True)
class StackLayout:
    """What a TIFF holds, read from its metadata (no pixels).

    Attributes
    ----------
    name : str
        File name.
    axes : str
        tifffile's axes of the first series (``"TYX"``, ``"YX"``, ...); ``"IYX"`` for a
        file of several same-shaped 2-D series (one per page).
    shape : tuple of int
        Its shape.
    axis : str or None
        The frame axis (a letter of ``axes``); None for a single image.
    n_frames : int
        Planes along ``axis`` (1 for a single image).
    times_s : (n_frames,) ndarray of float or None
        Time of each frame [s] from the metadata, None when not given.
    time_source : str
        ``"imagej"``, ``"ome"`` or ``"none"``.

    The pixel size is crackvision.io's business (``_tiff_pixel_size``): this module
    reads only the stack's shape and times, so that crackvision.io can use it.
    """

    name: str
    axes: str
    shape: tuple
    axis: str | None
    n_frames: int
    times_s: np.ndarray | None
    time_source: str
    _multi_series: bool = False

    @property
    def is_stack(self) -> bool:
        """True when there is more than one frame."""
        return self.n_frames > 1


def _stack_axes(axes: str, shape) -> list[tuple[str, int]]:
    return [(a, int(n)) for a, n in zip(axes, shape) if a not in PLANE_AXES and n > 1]


def read_layout(tif, name: str, *, axis: str | None = None) -> StackLayout:
    """The :class:`StackLayout` of an open ``tifffile.TiffFile``.

    Parameters
    ----------
    tif : tifffile.TiffFile
    name : str
        File name for messages.
    axis : str, optional
        The frame axis the caller names (one letter of the file's axes, e.g. ``"Z"``);
        default: the file's time-like axis (``T``, ``I`` or ``Q``), if any.

    Raises
    ------
    StackRefused (a ValueError)
        The stack is not a time series and ``axis`` is not given, ``axis`` is not one
        of the file's axes, or more than one axis has several planes.
    """
    series = tif.series
    s0 = series[0]
    axes, shape = str(s0.axes), tuple(s0.shape)
    multi = (len(series) > 1 and all(len(s.shape) == 2 and s.shape == s0.shape
                                     for s in series))
    if multi:  # tifffile's shaped files written page by page: one 2-D series each
        axes, shape = "I" + axes, (len(series), *shape)
    stacked = _stack_axes(axes, shape)
    what = ", ".join(f"{a}={n} ({AXIS_WORDS.get(a, 'axis ' + a)})" for a, n in stacked)
    if axis is not None:
        axis = str(axis).strip().upper()
        if len(axis) != 1 or axis not in axes or axis in PLANE_AXES:
            raise StackRefused(f"{name} has no stack axis {axis!r}: its axes are {axes} "
                             f"(shape {shape})")
        others = [(a, n) for a, n in stacked if a != axis]
        if others:
            raise StackRefused(f"{name} has more planes along {', '.join(a for a, _ in others)} "
                             f"as well as {axis} (axes {axes}, shape {shape}); split it into "
                             f"single-axis stacks first")
    elif len(stacked) > 1:
        raise StackRefused(f"{name} has several stack axes ({what}; axes {axes}); split it into "
                         "one time series per channel or plane first")
    elif stacked and stacked[0][0] not in TIME_AXES:
        a, n = stacked[0]
        raise StackRefused(f"{name} is a stack of {n} planes along {a} "
                         f"({AXIS_WORDS.get(a, 'axis ' + a)}, axes {axes}), not a time series; "
                         f"name the axis to analyse its planes one by one "
                         f"(stack_axis='{a}', --stack-axis {a})")
    elif stacked:
        axis = stacked[0][0]
    n = shape[axes.index(axis)] if axis is not None else 1
    times, tsource = (_times(tif, axis, n) if axis == "T" else (None, "none"))
    return StackLayout(name=name, axes=axes, shape=shape, axis=axis if n > 1 else None,
                       n_frames=int(n), times_s=times, time_source=tsource,
                       _multi_series=multi)


def stack_layout(path, *, axis: str | None = None) -> StackLayout:
    """The :class:`StackLayout` of a TIFF file (see :func:`read_layout`).

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not a TIFF file, or a stack refused by :func:`read_layout`.
    """
    path = _existing(path)
    try:
        with open_tiff(path) as tif:
            return read_layout(tif, path.name, axis=axis)
    except (IndexError, KeyError) as exc:
        raise ValueError(f"{path.name} is not a readable TIFF image ({exc})") from None


def is_tiff(path) -> bool:
    """True when ``path`` is a file starting with a TIFF signature."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(4)
    except OSError:
        return False
    return head in (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")


def iter_frames(path, frames=None, *, axis: str | None = None):
    """Yield ``(index, pixels)`` for the chosen frames of a stack, one at a time.

    Parameters
    ----------
    path : str or Path
        TIFF file.
    frames : sequence of int, optional
        Frame indices (default all); negative ones count from the end.
    axis : str, optional
        Frame axis (see :func:`read_layout`).

    Yields
    ------
    index : int
    pixels : ndarray
        The plane as stored, (H, W) or (H, W, samples) (:func:`crackvision.analyze`
        and :func:`crackvision.io.to_gray` take either).
    """
    with open_tiff(path) as tif:
        layout = read_layout(tif, Path(path).name, axis=axis)
        for i in select_frames(frames, layout.n_frames, name=layout.name):
            yield i, read_frame(tif, layout, i)


def open_tiff(path):
    """``tifffile.TiffFile(path)`` with this package's errors (use as a context manager).

    Raises
    ------
    FileNotFoundError, ValueError
        No such file; not a TIFF file.
    """
    import tifffile

    path = _existing(path)
    try:
        with quiet_tifffile():
            return tifffile.TiffFile(path)
    except tifffile.TiffFileError as exc:
        raise ValueError(f"{path.name} is not a readable TIFF image ({exc})") from None


@contextlib.contextmanager
def quiet_tifffile():
    """Silence tifffile's log warnings about a malformed file while opening it: the
    file is then refused with one error line of ours, or read as it is."""
    log = logging.getLogger("tifffile")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


def read_frame(tif, layout: StackLayout, index: int) -> np.ndarray:
    """Frame ``index`` (0-based, along ``layout.axis``) of an open TIFF, as stored.

    Returns
    -------
    ndarray, (H, W) or (H, W, samples)
    """
    if layout._multi_series:
        data = tif.series[index].asarray()
    elif layout.n_frames > 1:
        data = tif.series[0].asarray(key=index)
    else:
        data = tif.series[0].asarray()
    return data


def select_frames(frames, n_frames: int, *, name: str = "stack") -> list[int]:
    """Validated frame indices: ``frames`` (ints, negative from the end) or all of them.

    Raises
    ------
    ValueError
        An index outside ``[-n_frames, n_frames)``, or none at all.
    """
    if frames is None:
        return list(range(n_frames))
    out = []
    for f in frames:
        if isinstance(f, bool) or int(f) != f:
            raise ValueError(f"frame indices must be integers, got {f!r}")
        i = int(f)
        if not -n_frames <= i < n_frames:
            raise ValueError(f"frame {i} is outside {name}, which has {n_frames} frame(s) "
                             f"(0 to {n_frames - 1})")
        out.append(i % n_frames)
    if not out:
        raise ValueError("no frames chosen")
    return out


def parse_frames(spec: str) -> list[int]:
    """Frame indices from text: ``"0,5,10"``, ranges ``"0:20"`` / ``"0:100:10"`` (stop excluded).

    Raises
    ------
    ValueError
        Text that is not such a list.
    """
    out = []
    for part in str(spec).split(","):
        part = part.strip()
        if not part:
            continue
        try:
            if ":" in part:
                bits = [int(b) for b in part.split(":")]
                if len(bits) not in (2, 3) or (len(bits) == 3 and bits[2] <= 0):
                    raise ValueError
                out.extend(range(*bits))
            else:
                out.append(int(part))
        except ValueError:
            raise ValueError(f"frames must be integers or ranges like 0,5,10 or 0:100:10, "
                             f"got {spec!r}") from None
    if not out:
        raise ValueError(f"no frames in {spec!r}")
    return out


# ----------------------------------------------------------------------------- times

def _time_unit_s(unit, default: float = 1.0) -> float:
    if unit is None or str(unit).strip() == "":
        return default
    key = str(unit).strip().lower()
    if key not in _TIME_UNIT_S:
        raise ValueError(f"unknown time unit {unit!r} in the image metadata")
    return _TIME_UNIT_S[key]


def _times(tif, axis: str, n: int):
    """Frame times [s] along ``axis`` from ImageJ or OME metadata, or (None, "none")
    (also for a time unit we do not know: the frames are still read)."""
    try:
        return _metadata_times(tif, n)
    except (ValueError, TypeError):
        return None, "none"


def _metadata_times(tif, n: int):
    if tif.is_ome and tif.ome_metadata:
        t = _ome_times(tif.ome_metadata, n)
        if t is not None:
            return t, "ome"
    if tif.is_imagej and tif.imagej_metadata:
        md = tif.imagej_metadata
        dt = md.get("finterval")
        if dt is not None and float(dt) > 0:
            return np.arange(n) * float(dt) * _time_unit_s(md.get("tunit"), 1.0), "imagej"
    return None, "none"


def _ome_times(xml: str, n: int):
    try:
        root = ET.fromstring(xml)
    except ET.ParseError:
        return None
    pixels = next((el for el in root.iter() if _tag(el) == "Pixels"), None)
    if pixels is None:
        return None
    delta = {}
    for el in pixels:
        if _tag(el) == "Plane" and el.get("DeltaT") is not None:
            t = int(el.get("TheT", 0))
            delta.setdefault(t, float(el.get("DeltaT")) * _time_unit_s(el.get("DeltaTUnit")))
    if delta and all(t in delta for t in range(n)):
        return np.array([delta[t] for t in range(n)], float)
    inc = pixels.get("TimeIncrement")
    if inc is not None and float(inc) > 0:
        return np.arange(n) * float(inc) * _time_unit_s(pixels.get("TimeIncrementUnit"))
    return None


def _tag(el) -> str:
    return re.sub(r"^\{.*\}", "", el.tag)


def _existing(path) -> Path:
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such image file: {path}")
    if path.is_dir():
        raise ValueError(f"{path} is a folder, not an image file")
    return path
