"""Many images: analyze_many and ``crackscale analyze A B C --workers N`` equal the
single-image results, and one bad file is reported on its own while the rest go on."""

import math

import numpy as np
import pandas as pd
import pytest
import tifffile

import crackvision
from compare.cli import main
from crackvision.batch import check_workers, default_workers
from crackvision.synthetic import voronoi_packing

KW = {"bead_radius": 8.0}  # um, at 2 um per pixel: 4 px


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    d = tmp_path_factory.mktemp("batch")
    paths = []
    for seed in (1, 2):
        s = voronoi_packing((160, 160), n_cells=4, bead_radius=4, seed=seed)
        p = d / f"good{seed}.tif"
        tifffile.imwrite(p, s.image, imagej=True, resolution=(0.5, 0.5), metadata={"unit": "um"})
        paths.append(p)
    bad = d / "broken.tif"
    bad.write_bytes(b"II*\x00 this is not really a TIFF")
    return paths, bad, d / "missing.tif"


@pytest.fixture(scope="module")
def batch(images):
    good, bad, missing = images
    # two worker processes: the pool path, not the in-process loop
    return crackvision.analyze_many([good[0], bad, good[1], missing], workers=2, **KW)


def test_batch_rows_equal_single_image_summaries(images, batch):
    good, _, _ = images
    assert list(batch["image"]) == [str(good[0]), str(images[1]), str(good[1]), str(images[2])]
    for row, path in ((batch.iloc[0], good[0]), (batch.iloc[2], good[1])):
        single = crackvision.analyze(path, **KW).summary()
        assert pd.isna(row["error"])
        for key in ("crack_length_um", "interior_crack_length_um", "boundary_length_um",
                    "n_clusters", "N", "N_err", "N_area", "solid_area_um2",
                    "packing_area_px2", "pixel_size_um"):
            assert row[key] == single[key], key  # bit-identical, not approximately
        assert row["N_radii_bead"] == single["N_radii"]["bead"]


def test_bad_files_get_an_error_row_and_the_rest_go_on(batch):
    broken, missing = batch.iloc[1], batch.iloc[3]
    assert "broken.tif" in broken["error"] and "readable" in broken["error"]
    assert "no such image file" in missing["error"]
    assert math.isnan(broken["crack_length_um"]) and math.isnan(missing["N"])
    assert batch["error"].isna().sum() == 2


def test_workers_default_and_validation():
    assert default_workers(1) == 1 and default_workers(3) == 1
    assert 1 <= default_workers(50) <= 50
    assert check_workers(8, 2) == 2
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="workers"):
            check_workers(bad, 4)
    with pytest.raises(ValueError, match="no image"):
        crackvision.analyze_many([])


def test_cli_many_images_one_error_line_each_and_exit_2(images, tmp_path, capsys):
    # one worker: the same ordered task runner as the pool (tested above), without a
    # second pool start (each costs a compilation of skan's kernels)
    good, bad, missing = images
    out = tmp_path / "res"
    rc = main(["analyze", str(good[0]), str(bad), str(good[1]), str(missing),
               "--bead-radius", "8", "--workers", "1", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert err == [l for l in err if l.startswith("error: ")] and len(err) == 2, err
    assert err[0].startswith(f"error: {bad}: ") and err[1].startswith(f"error: {missing}: ")
    df = pd.read_csv(out / "analyze.csv")
    assert list(df["label"]) == ["good1", "good2"]
    assert (out / "good1_overlay.png").is_file() and (out / "good2_overlay.png").is_file()
    single = crackvision.analyze(good[1], **KW).summary()
    assert df["L_c_um"].iloc[1] == pytest.approx(single["crack_length_um"], rel=1e-12)


def test_cli_many_images_json_in_the_order_given(images, capsys):
    good, _, _ = images
    rc = main(["analyze", str(good[1]), str(good[0]), "--bead-radius", "8", "--json",
               "--workers", "1"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert rc == 0 and len(lines) == 2
    import json

    names = [json.loads(l)["image"] for l in lines]
    assert names == [str(good[1]), str(good[0])]
    assert np.isfinite(json.loads(lines[0])["N"])
