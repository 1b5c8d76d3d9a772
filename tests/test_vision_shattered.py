"""Shattered packings: fragments of a few beads in bead-free background (segment.py).

Beads cover only 20-35 % of such a packing's outline, so the median gray level of the
packing is the background's. crackvision used to take that median for the beads' level,
reject the true outside and read the packing as filling the frame, with the skeleton
along bead chains (L_c about half the truth). It now reads the packing as islands of
beads in one background with the outside. Frame-filling images must still read as
filling the frame: their bulk can match an "outside" too (beads against their pores,
beads against bright cracks).

Bound on L_c: the renderer's truth counts the gap between any two unbonded beads more
than 0.1 bead radii apart, but a gap narrower than about 2 px (``HAIRLINE_PX``) shows
no background level in the image. So the measurement can at best read the truth drawn
without those gaps (the same state rendered with ``min_crack_gap = 2 px``), and at most
the full truth; the loop's 5 % (tests/test_render_loop.py, ``L_TOL``) is the method's own
error on either side. On this state the two truths differ by 3.4 %.
"""

import types

import numpy as np
import pytest

import crackvision
import dem
from crackvision.analysis import HAIRLINE_PX
from crackvision.synthetic import voronoi_packing
from dem.drying import build_packing
from dem.rendering import render

PX_PER_RADIUS = 8
BEAD_UM = 25.0
L_TOL = 0.05  # the loop's bound on L_c against the truth
SHATTERED = dict(phi=4.0, delta_hat=0.1, friction=0.01, disk_radius=13, disordered=True)


@pytest.fixture(scope="module")
def shattered():
    res = dem.simulate(dem.Params(**SHATTERED))
    r = render(res, px_per_radius=PX_PER_RADIUS, bead_radius_um=BEAD_UM, seed=0)
    seen = render(res, px_per_radius=PX_PER_RADIUS, bead_radius_um=BEAD_UM, seed=0,
                  min_crack_gap=HAIRLINE_PX / PX_PER_RADIUS).truth
    return r, seen


def _analyze(image, truth):
    return crackvision.analyze(image, spacing=truth["pixel_size_um"],
                               bead_radius=truth["bead_radius_um"])


def _check(a, r, seen):
    s = a.summary()
    truth = r.truth
    assert not s["fills_frame"] and s["islands"]
    assert s["warnings"] and "islands" in s["warnings"][0]
    assert s["boundary_length_um"] == pytest.approx(truth["boundary_length_um"], rel=0.15)
    L = s["crack_length_um"]
    msg = (f"L_c {L:.0f} um, truth {truth['crack_length_um']:.0f}, without gaps under "
           f"{HAIRLINE_PX:g} px {seen['crack_length_um']:.0f}")
    assert (1 - L_TOL) * seen["crack_length_um"] <= L <= (1 + L_TOL) * truth["crack_length_um"], msg
    assert abs(L / truth["crack_length_um"] - 1) <= 0.10, msg


def test_shattered_packing_outline_and_length(shattered):
    r, seen = shattered
    # The state is shattered: many small clusters, beads on a minority of the outline.
    truth = r.truth
    assert truth["n_clusters"] >= 50
    assert truth["M"] * np.pi * truth["bead_radius_um"] ** 2 < 0.5 * truth["packing_area_um2"]
    a = _analyze(r.image, truth)
    # Cracks show the bright background between the fragments (not bead chains).
    assert a.segmentation.polarity == "bright"
    _check(a, r, seen)


def test_shattered_packing_inverted(shattered):
    # Bright beads on a dark background: the same reading, the other polarity.
    r, seen = shattered
    img = r.image.astype(np.float32)
    a = _analyze(img.max() - img + 100.0, r.truth)
    assert a.segmentation.polarity == "dark"
    _check(a, r, seen)


def test_intact_packing_cropped_fills_the_frame():
    # Negative control: every bead in contact, the frame inside the packing. Its pores
    # are specks of background at one end of the levels, as fragments would be, but
    # they are enclosed by the beads: no background joins them into one.
    pk = build_packing(dem.Params(**SHATTERED))
    st = types.SimpleNamespace(positions=pk.positions, radii=pk.radii, bonds=pk.bonds,
                               intact=np.ones(len(pk.bonds), bool))
    r = render(st, px_per_radius=PX_PER_RADIUS, bead_radius_um=BEAD_UM, seed=0)
    h, w = r.image.shape
    c = int(0.3 * min(h, w))
    a = _analyze(np.ascontiguousarray(r.image[h // 2 - c:h // 2 + c, w // 2 - c:w // 2 + c]),
                 r.truth)
    assert a.fills_frame and a.boundary_length_px == 0
    assert not a.segmentation.islands and a.summary()["warnings"] == []


@pytest.mark.parametrize("cracks, seed", [("bright", 11), ("dark", 12)])
def test_cracked_packing_cropped_fills_the_frame(cracks, seed):
    # Negative control: a frame-filling crop of a cracked packing, lit unevenly. Its
    # low-texture "outside" is more beads and its cracks a minority at the other end of
    # the levels, as fragments would be; but the beads are cells enclosed by the crack
    # network, not one background with the outside, so the frame is read as filled.
    s = voronoi_packing((700, 700), n_cells=20, bead_radius=6, crack_width=(2, 8),
                        cracks=cracks, blur=1.0, noise=0.02, gradient=0.3, vignetting=0.15,
                        seed=seed)
    k = int(0.6 * s.packing_radius_px)
    cy, cx = (int(v) for v in s.center)
    a = crackvision.analyze(np.ascontiguousarray(s.image[cy - k:cy + k, cx - k:cx + k]),
                            bead_radius_px=6)
    assert a.fills_frame and not a.segmentation.islands


def test_cli_prints_the_islands_warning(shattered, tmp_path):
    from _cli_helpers import run_cli

    r, _ = shattered
    path = r.save(tmp_path / "shattered.tif")
    out = run_cli("analyze", path, "--json", "--bead-radius", BEAD_UM)
    assert out.returncode == 0, out.stderr
    assert "warning: shattered.tif: packing read as islands" in out.stderr
    assert '"islands": true' in out.stdout
