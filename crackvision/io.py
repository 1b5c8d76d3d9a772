"""Reading micrographs: pixels as a 2-D float array and the pixel size from metadata.

TIFF (8/16-bit integer and float, via tifffile), PNG and JPEG (via Pillow) are read;
colour is converted to luminance. The pixel size [um] is looked up, in this order, in

1. OME-TIFF ``Pixels/@PhysicalSizeX`` with ``PhysicalSizeXUnit`` (default um),
2. ImageJ TIFF: ``XResolution`` (pixels per ``unit``) with the ImageJ ``unit`` string,
3. plain TIFF: ``XResolution``/``YResolution`` with ``ResolutionUnit`` inch or cm.

A TIFF whose ``ResolutionUnit`` is "none" and has no ImageJ unit, and any PNG/JPEG
(whose dots-per-inch are a printing hint, not a property of the microscope), carry no
pixel size: results are then in pixels only. So does a plain TIFF whose tags are an
image editor's default, 72 or 96 dots per inch (352.8 or 264.6 um per pixel, never a
micrograph's scale): it is read with a warning (``Micrograph.warnings``) unless the
caller trusts the tags (``trust_resolution_tags=True``) or gives the pixel size.
"""

from __future__ import annotations

import dataclasses
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

# Length of one unit in micrometres, for the unit spellings found in OME, ImageJ and
# TIFF metadata. Lower-cased keys.
_UNIT_UM = {
    "m": 1e6, "meter": 1e6, "metre": 1e6,
    "cm": 1e4, "centimeter": 1e4, "centimetre": 1e4,
    "mm": 1e3, "millimeter": 1e3, "millimetre": 1e3,
    "um": 1.0, "µm": 1.0, "μm": 1.0, "micron": 1.0, "microns": 1.0,
    "micrometer": 1.0, "micrometre": 1.0, "\\u00b5m": 1.0,
    "nm": 1e-3, "nanometer": 1e-3, "nanometre": 1e-3,
    "å": 1e-4, "angstrom": 1e-4, "a": 1e-4,
    "in": 25400.0, "inch": 25400.0, "pm": 1e-6,
}

#: Resolution [dots per inch] that image editors write when they know no scale.
EDITOR_DPI = (72.0, 96.0)

# Pixel sizes along x and y may differ by this relative amount before we refuse.
_ANISOTROPY_TOL = 1e-3


@dataclasses.dataclass(frozen=True)
class Micrograph:
    """A gray-level micrograph and what is known about its scale.

    Attributes
    ----------
    pixels : (H, W) ndarray of float32
        Gray levels, in the file's own units (not rescaled).
    pixel_size_um : float or None
        Side of one (square) pixel [um]; None when unknown.
    pixel_size_source : str
        Where the pixel size came from: ``"argument"``, ``"ome"``, ``"imagej"``,
        ``"tiff"`` or ``"none"``.
    name : str
        File name, or ``"<array>"`` for an in-memory image.
    dtype : str
        Data type of the stored pixels (``"uint16"``, ...).
    warnings : tuple of str
        One-line caveats about the reading (e.g. resolution tags ignored).
    """

    pixels: np.ndarray
    pixel_size_um: float | None
    pixel_size_source: str
    name: str
    dtype: str
    warnings: tuple = ()


def unit_to_um(unit: str) -> float:
    """Length of one ``unit`` in micrometres.

    Raises
    ------
    ValueError
        For a unit that is not a length we know.
    """
    key = str(unit).strip().lower().replace("\\u00b5", "µ")
    if key in _UNIT_UM:
        return _UNIT_UM[key]
    raise ValueError(f"unknown length unit {unit!r} in the image metadata")


def to_gray(array) -> np.ndarray:
    """Convert an image array to a 2-D float32 gray image.

    Parameters
    ----------
    array : array_like, shape (H, W), (H, W, 3|4), (1, H, W) or (H, W, 1)
        Gray or RGB(A) pixels; alpha is dropped, RGB is combined with the Rec. 709
        luminance weights (0.2126, 0.7152, 0.0722).

    Returns
    -------
    (H, W) ndarray of float32

    Raises
    ------
    ValueError
        If the array is not one 2-D image, is smaller than 3 x 3, or holds NaN or
        infinite values.
    """
    a = np.asarray(array)
    if a.dtype == bool:
        a = a.astype(np.uint8)
    if not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)):
        raise ValueError(f"image pixels of type {a.dtype} are not supported")
    while a.ndim > 2 and a.shape[0] == 1:  # (1, H, W) pages
        a = a[0]
    if a.ndim == 3 and a.shape[-1] == 1:
        a = a[..., 0]
    if a.ndim == 3 and a.shape[-1] in (3, 4):
        a = a[..., :3].astype(np.float32) @ np.array([0.2126, 0.7152, 0.0722], np.float32)
    elif a.ndim == 3 and a.shape[0] in (3, 4) and a.shape[-1] > 4:
        # planar RGB (channels first), as some TIFF writers store it
        a = np.tensordot(np.array([0.2126, 0.7152, 0.0722], np.float32),
                         a[:3].astype(np.float32), axes=1)
    if a.ndim != 2:
        raise ValueError(f"expected one 2-D gray or colour image, got an array of shape "
                         f"{np.shape(array)} (stacks and volumes are not supported)")
    if min(a.shape) < 3:
        raise ValueError(f"image of {a.shape[0]} x {a.shape[1]} pixels is too small to analyse")
    a = a.astype(np.float32, copy=False)
    if not np.all(np.isfinite(a)):
        bad = int(np.count_nonzero(~np.isfinite(a)))
        raise ValueError(f"image holds {bad} NaN or infinite pixel values")
    return a


def read_image(path, *, pixel_size_um: float | None = None,
               trust_resolution_tags: bool = False) -> Micrograph:
    """Read a micrograph from a TIFF, PNG or JPEG file.

    Parameters
    ----------
    path : str or Path
        Image file.
    pixel_size_um : float, optional
        Pixel size [um]; overrides any metadata.
    trust_resolution_tags : bool
        Take plain TIFF resolution tags of 72 or 96 dots per inch (``EDITOR_DPI``) as
        the pixel size; by default they are an image editor's default and mean "no
        pixel size" (with a warning).

    Returns
    -------
    Micrograph

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If the file is not a readable image, or its metadata give a non-square pixel.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such image file: {path}")
    if path.is_dir():
        raise ValueError(f"{path} is a folder, not an image file")
    with open(path, "rb") as fh:
        head = fh.read(8)
    if head[:4] in (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+"):
        data, size, source, dtype = _read_tiff(path)
    else:
        data, dtype = _read_pillow(path)
        size, source = None, "none"
    notes = ()
    if pixel_size_um is not None:
        size, source = check_pixel_size(pixel_size_um), "argument"
    else:
        size, source, notes = editor_dpi_rule(size, source, trust=trust_resolution_tags)
    return Micrograph(pixels=to_gray(data), pixel_size_um=size, pixel_size_source=source,
                      name=path.name, dtype=dtype, warnings=notes)


def editor_dpi_rule(size, source: str, *, trust: bool = False):
    """Apply the editor-default dpi rule to ``_tiff_pixel_size``'s answer.

    Returns
    -------
    size : float or None
    source : str
        ``"tiff-dpi"`` becomes ``"tiff"`` (trusted) or ``"none"``.
    notes : tuple of str
        The one-line warning when the tags were set aside.
    """
    if source != "tiff-dpi":
        return size, source, ()
    if trust:
        return size, "tiff", ()
    return None, "none", (f"resolution tags of {25400.0 / size:g} dpi are an image editor's "
                          "default, not a scale: results in pixels (give --pixel-size UM, "
                          "or --trust-resolution-tags to use them)",)


def check_pixel_size(value) -> float:
    """Validate a pixel size [um]: a finite positive number."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"pixel size must be a number of micrometres, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"pixel size must be a positive number of micrometres, got {value!r}")
    return v


def _read_pillow(path: Path):
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            im.load()
            if im.mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                data = np.array(im)
            else:
                data = np.array(im.convert("RGB") if im.mode not in ("L", "RGB") else im)
    except UnidentifiedImageError:
        raise ValueError(f"{path.name} is not a readable image (TIFF, PNG or JPEG)") from None
    except OSError as exc:
        raise ValueError(f"{path.name} could not be decoded as an image ({exc})") from None
    return data, str(data.dtype)


def _read_tiff(path: Path):
    import tifffile

    from .stack import quiet_tifffile, read_layout

    try:
        with quiet_tifffile(), tifffile.TiffFile(path) as tif:
            try:
                layout = read_layout(tif, path.name)
            except ValueError as exc:  # a z-stack, several channels, ...
                stack = str(exc)
            else:
                stack = None if layout.n_frames == 1 else (
                    f"{path.name} is a stack of {layout.n_frames} frames (axes "
                    f"{layout.axes}); analyse it frame by frame with "
                    "crackvision.analyze_stack or crackscale analyze --stack")
            if stack is None:
                data = tif.series[0].asarray()
                size, source = _tiff_pixel_size(tif)
    except (tifffile.TiffFileError, ValueError, IndexError, KeyError) as exc:
        raise ValueError(f"{path.name} is not a readable TIFF image ({exc})") from None
    if stack is not None:  # not one image: never analyse one plane of it silently
        raise ValueError(stack)
    return data, size, source, str(data.dtype)


def _tiff_pixel_size(tif) -> tuple[float | None, str]:
    """Pixel size [um] and its source from an open ``tifffile.TiffFile``."""
    if tif.is_ome and tif.ome_metadata:
        size = _ome_pixel_size(tif.ome_metadata)
        if size is not None:
            return size, "ome"
    page = tif.pages[0]
    tags = page.tags
    xres = _rational(tags.get("XResolution"))
    yres = _rational(tags.get("YResolution"))
    if tif.is_imagej and tif.imagej_metadata and xres:
        unit = tif.imagej_metadata.get("unit")
        if unit and str(unit).lower() not in ("pixel", "pixels", "none", ""):
            sx = unit_to_um(unit) / xres
            sy = unit_to_um(unit) / yres if yres else sx
            return _square(sx, sy), "imagej"
    runit = tags.get("ResolutionUnit")
    runit = int(runit.value) if runit is not None else 2  # TIFF default is inch
    per = {2: 25400.0, 3: 1e4}.get(runit)
    if xres and per:
        sx = per / xres
        sy = per / yres if yres else sx
        # an editor's default dpi: read_image decides whether to trust it
        default = runit == 2 and any(abs(xres - d) < 1e-6 * d for d in EDITOR_DPI)
        return _square(sx, sy), "tiff-dpi" if default else "tiff"
    return None, "none"


def _ome_pixel_size(xml: str) -> float | None:
    try:
        root = ET.fromstring(xml)
    except ET.ParseError:
        return None
    for el in root.iter():
        if re.sub(r"^\{.*\}", "", el.tag) == "Pixels":
            sx = el.get("PhysicalSizeX")
            if sx is None:
                return None
            sy = el.get("PhysicalSizeY", sx)
            ux = el.get("PhysicalSizeXUnit", "µm")
            uy = el.get("PhysicalSizeYUnit", ux)
            return _square(float(sx) * unit_to_um(ux), float(sy) * unit_to_um(uy))
    return None


def _rational(tag) -> float | None:
    if tag is None:
        return None
    v = tag.value
    if isinstance(v, tuple):
        num, den = v[0], v[1] if len(v) > 1 else 1
        v = num / den if den else 0.0
    v = float(v)
    return v if np.isfinite(v) and v > 0 else None


def _square(sx: float, sy: float) -> float:
    if not (np.isfinite(sx) and sx > 0):
        raise ValueError(f"image metadata give an invalid pixel size {sx!r} um")
    if abs(sx - sy) > _ANISOTROPY_TOL * max(sx, sy):
        raise ValueError(f"image pixels are not square ({sx:g} x {sy:g} um); anisotropic "
                         "pixels are not supported, resample the image first")
    return float(sx)
