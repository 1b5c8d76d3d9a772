"""L_c of one disordered packing at 4, 8 and 16 px per bead radius.

crackvision's scales are in bead radii, but a few constants act at the pixel level (the
denoising, the polygon chord, the ring inside the outline; ``segment.pixel_scale``).
Held fixed in pixels they made L_c of disordered packings grow with the sampling (loop
set dis-h: -12 %, 0 %, +17 % at 4, 8, 16 px): at 16 px a 1-px Gaussian leaves open the
narrow necks between pores that blur shuts at 8 px, and an 8-px chord follows wiggles of
half a bead radius. Above 8 px they now grow with the bead radius.

Bounds:

- 8 and 16 px: the loop's 5 % (tests/test_render_loop.py, ``L_TOL``).
- 4 px: a gap narrower than about 2 px (``HAIRLINE_PX``, half a bead radius here) shows
  no background level once blurred, and the renderer's truth counts gaps down to 0.1
  bead radii. This state has 9.7 % of its L_c in such gaps at 4 px, so the image can at
  best read the truth drawn without them (``min_crack_gap = 2 px``); it reads 3 % under
  that, within the loop's 5 % of it.
- Scale consistency: the 8 px image upsampled 2x (same content, twice the pixels)
  must read like the 8 px image (within 3 %; the upsampled shot noise is correlated over
  2 px, so not exactly). With the fixed pixel constants it read 10 % longer.
"""

import cv2
import numpy as np
import pytest

import crackvision
import dem
from crackvision.analysis import HAIRLINE_PX
from crackvision.segment import pixel_scale
from dem.rendering import render

BEAD_UM = 25.0
L_TOL = 0.05
DISORDERED = dict(phi=2.0, delta_hat=0.1, friction=0.015, disk_radius=13, disordered=True)


@pytest.fixture(scope="module")
def state():
    return dem.simulate(dem.Params(**DISORDERED))


def _read(image, truth, spacing=None):
    return crackvision.analyze(image, spacing=spacing or truth["pixel_size_um"],
                               bead_radius=truth["bead_radius_um"],
                               packing_fraction=truth["area_fraction"])


def test_pixel_constants_unchanged_up_to_the_reference():
    # Images at up to 8 px per bead radius (the sample data: 6 px) read as before.
    assert pixel_scale(3.0) == pixel_scale(8.0) == 1.0
    assert pixel_scale(16.0) == pytest.approx(2.0)


@pytest.mark.parametrize("ppr", [8, 16])
def test_length_within_the_loop_bound(state, ppr):
    r = render(state, px_per_radius=ppr, bead_radius_um=BEAD_UM, seed=0)
    L, T = _read(r.image, r.truth).crack_length_um, r.truth["crack_length_um"]
    assert abs(L / T - 1) <= L_TOL, f"{ppr} px: L_c {L:.0f} um, truth {T:.0f} um"


def test_length_at_4_px_reads_the_resolved_truth(state):
    ppr = 4
    r = render(state, px_per_radius=ppr, bead_radius_um=BEAD_UM, seed=0)
    seen = render(state, px_per_radius=ppr, bead_radius_um=BEAD_UM, seed=0,
                  min_crack_gap=HAIRLINE_PX / ppr).truth["crack_length_um"]
    L, T = _read(r.image, r.truth).crack_length_um, r.truth["crack_length_um"]
    msg = f"L_c {L:.0f} um, truth {T:.0f}, without gaps under {HAIRLINE_PX:g} px {seen:.0f}"
    assert (1 - L_TOL) * seen <= L <= (1 + L_TOL) * T, msg


def test_upsampled_image_reads_like_the_original(state):
    r = render(state, px_per_radius=8, bead_radius_um=BEAD_UM, seed=0)
    up = cv2.resize(r.image.astype(np.float32), None, fx=2, fy=2,
                    interpolation=cv2.INTER_LINEAR)
    L8 = _read(r.image, r.truth).crack_length_um
    L16 = _read(up, r.truth, spacing=r.truth["pixel_size_um"] / 2).crack_length_um
    assert L16 == pytest.approx(L8, rel=0.03)
