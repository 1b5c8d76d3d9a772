"""Reading micrographs: bit depths, colour, pixel size from OME, ImageJ and TIFF tags."""

import numpy as np
import pytest
import tifffile
from PIL import Image

from crackvision.io import read_image, to_gray, unit_to_um


@pytest.fixture
def pattern():
    rng = np.random.default_rng(0)
    return rng.integers(0, 60000, (40, 50)).astype(np.uint16)


def test_plain_tiff_16bit_without_resolution_has_no_pixel_size(tmp_path, pattern):
    p = tmp_path / "a.tif"
    tifffile.imwrite(p, pattern)
    mg = read_image(p)
    assert mg.pixels.shape == (40, 50) and mg.dtype == "uint16"
    assert np.array_equal(mg.pixels, pattern.astype(np.float32))
    # tifffile writes no XResolution by default: nothing to convert
    assert mg.pixel_size_um is None and mg.pixel_size_source == "none"


def test_tiff_resolution_in_centimetres(tmp_path, pattern):
    p = tmp_path / "cm.tif"
    tifffile.imwrite(p, pattern, resolution=(4000.0, 4000.0), resolutionunit="CENTIMETER")
    mg = read_image(p)
    assert mg.pixel_size_um == pytest.approx(1e4 / 4000.0)  # 2.5 um
    assert mg.pixel_size_source == "tiff"


def test_tiff_resolution_in_inches(tmp_path, pattern):
    p = tmp_path / "in.tif"
    tifffile.imwrite(p, pattern, resolution=(12700.0, 12700.0), resolutionunit="INCH")
    assert read_image(p).pixel_size_um == pytest.approx(2.0)  # 25400 um / 12700


def test_tiff_resolution_unit_none_is_no_pixel_size(tmp_path, pattern):
    p = tmp_path / "none.tif"
    tifffile.imwrite(p, pattern, resolution=(3.0, 3.0), resolutionunit="NONE")
    assert read_image(p).pixel_size_um is None


def test_imagej_unit_and_resolution(tmp_path, pattern):
    p = tmp_path / "ij.tif"
    # 0.5 mm per 100 px -> 5 um per pixel; ImageJ stores pixels per unit
    tifffile.imwrite(p, pattern, imagej=True, resolution=(200.0, 200.0),
                     metadata={"unit": "mm"})
    mg = read_image(p)
    assert mg.pixel_size_um == pytest.approx(5.0)
    assert mg.pixel_size_source == "imagej"


def test_ome_physical_size_with_unit(tmp_path, pattern):
    p = tmp_path / "o.ome.tif"
    tifffile.imwrite(p, pattern, ome=True,
                     metadata={"PhysicalSizeX": 650.0, "PhysicalSizeXUnit": "nm",
                               "PhysicalSizeY": 650.0, "PhysicalSizeYUnit": "nm"})
    mg = read_image(p)
    assert mg.pixel_size_um == pytest.approx(0.65)
    assert mg.pixel_size_source == "ome"


def test_argument_overrides_metadata(tmp_path, pattern):
    p = tmp_path / "cm.tif"
    tifffile.imwrite(p, pattern, resolution=(4000.0, 4000.0), resolutionunit="CENTIMETER")
    mg = read_image(p, pixel_size_um=1.25)
    assert mg.pixel_size_um == 1.25 and mg.pixel_size_source == "argument"


def test_anisotropic_pixels_are_refused(tmp_path, pattern):
    p = tmp_path / "aniso.tif"
    tifffile.imwrite(p, pattern, resolution=(4000.0, 2000.0), resolutionunit="CENTIMETER")
    with pytest.raises(ValueError, match="not square"):
        read_image(p)


def test_float_tiff_and_8bit_png_and_jpeg(tmp_path):
    ramp = np.linspace(0, 1, 30 * 40, dtype=np.float32).reshape(30, 40)
    tifffile.imwrite(tmp_path / "f.tif", ramp)
    assert np.allclose(read_image(tmp_path / "f.tif").pixels, ramp)
    g8 = (ramp * 255).astype(np.uint8)
    Image.fromarray(g8).save(tmp_path / "g.png")
    assert np.array_equal(read_image(tmp_path / "g.png").pixels, g8.astype(np.float32))
    Image.fromarray(g8).save(tmp_path / "g.jpg", quality=95)
    mg = read_image(tmp_path / "g.jpg")
    assert mg.pixel_size_um is None  # JPEG dpi is a printing hint, not a pixel size
    assert np.abs(mg.pixels - g8).mean() < 3


def test_colour_is_converted_to_luminance(tmp_path):
    rgb = np.zeros((20, 30, 3), np.uint8)
    rgb[..., 1] = 200  # pure green
    Image.fromarray(rgb).save(tmp_path / "c.png")
    gray = read_image(tmp_path / "c.png").pixels
    assert gray.shape == (20, 30)
    assert gray.mean() == pytest.approx(0.7152 * 200, rel=1e-3)
    rgba = np.dstack([rgb, np.full((20, 30), 255, np.uint8)])
    assert to_gray(rgba).mean() == pytest.approx(0.7152 * 200, rel=1e-3)


def test_units():
    assert unit_to_um("µm") == 1 and unit_to_um("micron") == 1
    assert unit_to_um("mm") == 1000 and unit_to_um("nm") == 1e-3 and unit_to_um("inch") == 25400
    with pytest.raises(ValueError):
        unit_to_um("furlong")


def test_bad_arrays():
    with pytest.raises(ValueError, match="too small"):
        to_gray(np.zeros((1, 1)))
    with pytest.raises(ValueError, match="NaN"):
        to_gray(np.array([[0.0, np.nan, 1.0]] * 4))
    with pytest.raises(ValueError, match="2-D"):
        to_gray(np.zeros((5, 6, 7, 2)))
