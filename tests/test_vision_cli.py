"""``crackscale analyze``: JSON contract, --out files, and bad input (exit 2, one line)."""

import json

import numpy as np
import pandas as pd
import pytest
import tifffile
from PIL import Image

from _cli_helpers import run_cli
from crackvision.analysis import LENGTH_REL_ERR
from crackvision.synthetic import voronoi_packing

KEYS = ("image", "pixel_size_um", "crack_length_um", "interior_crack_length_um",
        "boundary_length_um", "packing_area_um2", "packing_radius_um", "n_clusters", "N",
        "N_err", "crack_length_px", "interior_crack_length_px", "boundary_length_px")


def _solid_px2(s):
    """The generator's solid area [px**2]: its disk less each crack segment's length times width."""
    seg = np.linalg.norm(s.segments[:, 1] - s.segments[:, 0], axis=1)
    return np.pi * s.packing_radius_px ** 2 - float((seg * s.widths).sum())


def _truth_N(s, bead_radius_px):
    """``N`` of the paper's formula from the generator's geometry [beads].

    L_eff = interior + boundary / 2; the solid area is the disk less the cracks (each
    segment's length times its width); close-packed area fraction pi / (2 sqrt 3).
    """
    solid = _solid_px2(s)
    l_eff = s.interior_length_px + 0.5 * s.boundary_length_px
    eta = np.pi / (2 * np.sqrt(3))
    return 2 * np.sqrt(3) * np.pi * eta * (solid / np.pi) ** 2 / (l_eff ** 2 * bead_radius_px ** 2)


def _cli(*args):
    return run_cli("analyze", *args)


@pytest.fixture(scope="module")
def tiff(tmp_path_factory):
    s = voronoi_packing((384, 384), n_cells=6, bead_radius=4, seed=7)
    p = tmp_path_factory.mktemp("img") / "packing.tif"
    # ImageJ metadata: 2 um per pixel
    tifffile.imwrite(p, s.image, imagej=True, resolution=(0.5, 0.5), metadata={"unit": "um"})
    return p, s


def test_json_has_the_contract_keys(tiff):
    p, s = tiff
    proc = _cli(p, "--bead-radius", 8, "--json", "--packing-area", "solid")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1
    d = json.loads(lines[0])
    assert all(k in d for k in KEYS)
    assert d["pixel_size_um"] == pytest.approx(2.0)
    assert d["crack_length_um"] == pytest.approx(2.0 * d["crack_length_px"])
    assert d["crack_length_um"] == pytest.approx(
        d["interior_crack_length_um"] + d["boundary_length_um"])
    assert d["crack_length_px"] == pytest.approx(s.total_length_px, rel=0.03)
    # N: the paper's formula on the reported lengths and solid area (8 um = 4 px beads),
    # and within 10% of the same formula on the generator's geometry (6% off here).
    l_eff = d["crack_length_um"] - 0.5 * d["boundary_length_um"]
    rp2 = d["solid_area_um2"] / np.pi
    eta = np.pi / (2 * np.sqrt(3))
    assert d["N"] == pytest.approx(2 * np.sqrt(3) * np.pi * eta * rp2 ** 2 / (l_eff ** 2 * 64),
                                   rel=1e-9)
    assert d["N"] == pytest.approx(_truth_N(s, 4.0), rel=0.10)
    # N_err: L_c's default relative uncertainty over L_eff, twice, and the imaged outline
    # radius's half pixel (imaged frame: the solid radius) four times, to first order
    gain = 2 * LENGTH_REL_ERR * d["crack_length_um"] / l_eff
    assert gain * d["N"] < d["N_err"] < 1.2 * gain * d["N"]


def test_length_rel_err_flag(tiff):
    # --length-rel-err sets L_c's uncertainty in N_err: N_err/N scales with it where it
    # dominates; N does not move. The help states the library's default.
    p, _ = tiff
    runs = {}
    for r in (None, 0.02, 0.14):
        extra = () if r is None else ("--length-rel-err", r)
        proc = _cli(p, "--bead-radius", 8, "--json", *extra)
        assert proc.returncode == 0, proc.stderr
        runs[r] = json.loads(proc.stdout)
    assert runs[0.02]["N"] == runs[None]["N"] == runs[0.14]["N"]
    assert runs[0.02]["N_err"] < runs[None]["N_err"] < runs[0.14]["N_err"]
    assert runs[0.14]["N_err"] == pytest.approx(2 * runs[None]["N_err"], rel=0.05)
    bad = _cli(p, "--bead-radius", 8, "--length-rel-err", -0.1)
    assert bad.returncode == 2 and "length_rel_err must be a finite number >= 0" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
    helptext = run_cli("analyze", "--help").stdout
    assert f"(default {LENGTH_REL_ERR:g}:" in " ".join(helptext.split())


def test_packing_area_cells_flag(tiff):
    # --packing-area cells: the bead count from the solid area, the cell count from the
    # outlined one (the generator's disk), N = 2 sqrt(3) pi eta Rp_s**2 Rp_o**2 /
    # (L_eff**2 R**2) on the reported numbers.
    p, s = tiff
    proc = _cli(p, "--bead-radius", 8, "--json", "--packing-area", "cells")
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["N_radii"]["packing"] == "cells"
    default = json.loads(_cli(p, "--bead-radius", 8, "--json").stdout)
    assert default["N"] == d["N"] and default["N_radii"]["packing"] == "cells"
    l_eff = d["crack_length_um"] - 0.5 * d["boundary_length_um"]
    eta = np.pi / (2 * np.sqrt(3))
    expect = (2 * np.sqrt(3) * np.pi * eta * (d["solid_area_um2"] / np.pi)
              * (d["packing_area_um2"] / np.pi) / (l_eff ** 2 * 64))
    assert d["N"] == pytest.approx(expect, rel=1e-9)
    outline = np.pi * s.packing_radius_px ** 2
    assert d["N"] == pytest.approx(_truth_N(s, 4.0) * outline / _solid_px2(s), rel=0.10)
    bad = _cli(p, "--bead-radius", 8, "--packing-area", "disk")
    assert bad.returncode == 2 and "invalid choice" in bad.stderr


def test_cli_frame_choices_are_crackvisions():
    from compare.cli import analyze as cli
    from crackvision.measure import DEFAULT_PACKING_AREA, PACKING_AREAS

    assert cli.PACKING_AREAS == PACKING_AREAS
    assert cli.DEFAULT_PACKING_AREA == DEFAULT_PACKING_AREA


def test_out_writes_overlay_and_run_table(tiff, tmp_path):
    p, s = tiff
    out = tmp_path / "res"
    proc = _cli(p, p, "--bead-radius", 8, "--out", out, "--packing-area", "solid")
    assert proc.returncode == 0, proc.stderr
    assert (out / "packing_overlay.png").is_file()
    with Image.open(out / "packing_overlay.png") as im:
        assert im.size == (384, 384) and im.mode == "RGB"
    df = pd.read_csv(out / "analyze.csv")
    assert len(df) == 2
    for col in ("source", "label", "Phi", "delta_hat", "H_eff", "m", "N", "N_err", "L_c_um", "image"):
        assert col in df.columns
    assert (df["source"] == "experiment").all()
    assert df[["Phi", "delta_hat", "H_eff", "m"]].isna().all().all()
    assert df["L_c_um"].to_numpy() == pytest.approx([2 * s.total_length_px] * 2, rel=0.03)
    assert df["N"].to_numpy() == pytest.approx([_truth_N(s, 4.0)] * 2, rel=0.10)


def test_no_pixel_size_gives_pixels_only(tmp_path):
    s = voronoi_packing((256, 256), n_cells=4, bead_radius=4, seed=2)
    p = tmp_path / "p.png"
    Image.fromarray((s.image // 256).astype(np.uint8)).save(p)
    proc = _cli(p, "--bead-radius-px", 4, "--json", "--packing-area", "solid")
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["pixel_size_um"] is None and d["crack_length_um"] is None
    assert d["crack_length_px"] == pytest.approx(s.total_length_px, rel=0.03)
    assert d["N"] == pytest.approx(_truth_N(s, 4.0), rel=0.10)


def _one_line_error(proc):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), proc.stderr
    assert "Traceback" not in proc.stderr
    return lines[0]


def test_missing_file(tmp_path):
    assert "no such" in _one_line_error(_cli(tmp_path / "nope.tif"))


def test_non_image_file(tmp_path):
    p = tmp_path / "notes.tif"
    p.write_text("not an image\n")
    _one_line_error(_cli(p))
    q = tmp_path / "notes.txt"
    q.write_text("hello\n")
    _one_line_error(_cli(q))


def test_constant_image(tmp_path):
    p = tmp_path / "flat.png"
    Image.fromarray(np.full((64, 64), 128, np.uint8)).save(p)
    assert "constant" in _one_line_error(_cli(p))


def test_one_pixel_image(tmp_path):
    p = tmp_path / "dot.png"
    Image.fromarray(np.zeros((1, 1), np.uint8)).save(p)
    assert "small" in _one_line_error(_cli(p))


def test_float_tiff_with_nans(tmp_path):
    a = np.random.default_rng(1).random((64, 64)).astype(np.float32)
    a[10, 10] = np.nan
    p = tmp_path / "nan.tif"
    tifffile.imwrite(p, a)
    assert "NaN" in _one_line_error(_cli(p))


def test_micrometres_without_pixel_size(tmp_path):
    s = voronoi_packing((128, 128), n_cells=3, bead_radius=4, seed=2)
    p = tmp_path / "p.png"
    Image.fromarray((s.image // 256).astype(np.uint8)).save(p)
    assert "pixel size" in _one_line_error(_cli(p, "--bead-radius", 5))
    assert "pixel size" in _one_line_error(_cli(p, "--packing-radius", 500))
