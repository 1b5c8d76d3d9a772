"""The embedded sample data: complete, consistent with its metadata table, and small."""

import json
from pathlib import Path

import pandas as pd
import pytest
import tifffile

from dem.rendering import truth_path

DATA = Path(__file__).resolve().parents[1] / "compare" / "data"
META = DATA / "metadata.csv"

# Paper, Fig. 1 caption: Phi, delta_wet [um], R_wet [um] with uncertainties.
PAPER = {"fig1d": (2.0, 0.1, 1, 1, 34, 9), "fig1e": (8.5, 1.1, 21, 6, 59, 14),
         "fig1f": (8.5, 1.1, 15, 8, 86, 18)}


def test_the_sample_data_is_committed():
    # Committed data is never skipped: its absence is a failure, here and below.
    assert META.is_file(), f"{META} is missing"


def test_under_ten_megabytes():
    assert sum(p.stat().st_size for p in DATA.iterdir() if p.is_file()) < 10e6


def test_metadata_covers_the_three_classes_at_several_heights():
    meta = pd.read_csv(META)
    assert set(meta["bead_class"]) == set(PAPER)
    for cls, g in meta.groupby("bead_class"):
        phi, sphi, d, sd, r, sr = PAPER[cls]
        assert (g["Phi"] == phi).all() and (g["Phi_err"] == sphi).all()
        assert (g["delta_wet_um"] == d).all() and (g["delta_wet_um_err"] == sd).all()
        assert (g["R_wet_um"] == r).all() and (g["R_wet_um_err"] == sr).all()
        assert g["H"].nunique() >= 3
    assert (meta["F_fr"] == 0.02).all()
    assert meta["dem_friction"].to_numpy() == pytest.approx((0.02 / meta["H"]).to_numpy())
    assert meta["H_eff"].to_numpy() == pytest.approx((meta["H"] / 0.02).to_numpy())


def test_each_image_carries_its_pixel_size_and_truth():
    meta = pd.read_csv(META)
    for _, row in meta.iterrows():
        path = DATA / row["image"]
        with tifffile.TiffFile(path) as tif:
            page = tif.pages[0]
            assert page.dtype.name == "uint16"
            num, den = page.tags["XResolution"].value
            assert 1e4 * den / num == pytest.approx(row["pixel_size_um"], rel=1e-6)
        truth = json.loads(truth_path(path).read_text())
        assert truth["pixel_size_um"] == pytest.approx(row["pixel_size_um"], rel=1e-6)
        assert truth["crack_length_um"] == pytest.approx(row["truth_L_c_um"], rel=1e-6)
        # Drawn at the dry radius R_wet Phi^(-1/3): the mean over the packing's
        # radii, which scatter by a few percent (polydisperse beads), about 600 of them.
        assert truth["bead_radius_um"] == pytest.approx(
            row["R_wet_um"] * row["Phi"] ** (-1 / 3), rel=5e-3)
        assert truth["N_cells"] == pytest.approx(row["truth_N_cells"], rel=1e-6)
        assert row["packing"] in ("ordered", "disordered")


def test_disordered_and_ordered_packings_both_appear():
    # Real micrographs of these packings are disordered; one class is ordered so that
    # reproduce meets both (compare/data/README.md). The metadata's geometry columns
    # are the packing's dem.Params fields.
    from compare.packings import PACKINGS

    meta = pd.read_csv(META)
    assert set(meta["packing"]) == {"ordered", "disordered"}
    for _, row in meta.iterrows():
        geometry = PACKINGS[row["packing"]]
        assert bool(row["disordered"]) == geometry["disordered"]
        assert row["lattice_polydispersity"] == geometry.get("lattice_polydispersity", 0.0)
    assert (meta["packing_fraction"] < 0.9069).all()  # not the close-packed default


def test_compare_reads_the_table():
    from compare import tables

    meta = tables.normalize_metadata(META)
    assert len(meta) == len(pd.read_csv(META))
    assert (meta["F_fr"] == 0.02).all()


@pytest.mark.slow
def test_the_sample_data_regenerates_bit_for_bit():
    # compare/data/README.md promises that make_sample_data.py regenerates every file
    # byte for byte with the same software. A change to the DEM or the renderer that
    # moves the samples' states must regenerate them (session 23 found 0 of 19 files
    # identical: the samples had been made by the engine before session 20's).
    import subprocess
    import sys

    script = DATA / "make_sample_data.py"
    done = subprocess.run([sys.executable, str(script), "--check"], capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    import re
    same, total = map(int, re.search(r"(\d+) of (\d+) files identical", done.stdout).groups())
    assert same == total == len(list(DATA.glob("fig1*"))) + 1  # the images, truths, table
