"""Time-lapse stacks: read frame by frame, rows equal single-frame analyses, times from
the metadata, z-stacks refused unless the axis is named."""

import math

import numpy as np
import pandas as pd
import pytest
import tifffile

import crackvision
from compare.cli import main
from crackvision.stack import StackRefused, parse_frames, stack_layout
from crackvision.synthetic import voronoi_packing

KW = {"bead_radius": 8.0}  # um at 2 um per pixel


@pytest.fixture(scope="module")
def frames():
    # three different networks, as a growing crack pattern would give
    return np.stack([voronoi_packing((160, 160), n_cells=n, bead_radius=4, seed=3).image
                     for n in (3, 5, 7)])


@pytest.fixture(scope="module")
def files(frames, tmp_path_factory):
    d = tmp_path_factory.mktemp("stack")
    ij = dict(imagej=True, resolution=(0.5, 0.5))
    tifffile.imwrite(d / "lapse.tif", frames, **ij,
                     metadata={"axes": "TYX", "finterval": 1.5, "tunit": "min", "unit": "um"})
    tifffile.imwrite(d / "zstack.tif", frames, **ij, metadata={"axes": "ZYX", "unit": "um"})
    for i, f in enumerate(frames):
        tifffile.imwrite(d / f"frame{i}.tif", f, **ij, metadata={"unit": "um"})
    return d


@pytest.fixture(scope="module")
def lapse(files):
    return crackvision.analyze_stack(files / "lapse.tif", workers=1, **KW)


def test_three_frames_give_three_rows_equal_to_single_frame_analyses(files, lapse):
    t = lapse.table
    assert list(t["frame"]) == [0, 1, 2] and lapse.ok
    np.testing.assert_array_equal(t["time_s"], [0.0, 90.0, 180.0])  # 1.5 min per frame
    for i in range(3):
        s = crackvision.analyze(files / f"frame{i}.tif", **KW).summary()
        row = t.iloc[i]
        assert row["L_c_um"] == s["crack_length_um"]
        assert row["n_clusters"] == s["n_clusters"]
        assert row["N"] == s["N"] and row["N_err"] == s["N_err"]
        assert row["solid_area_um2"] == s["solid_area_um2"]
    assert lapse.summaries[0]["pixel_size_source"] == "imagej"
    # the networks differ: the frames were really read one by one
    assert t["n_clusters"].nunique() > 1


def test_worker_processes_give_the_same_table(files, lapse):
    par = crackvision.analyze_stack(files / "lapse.tif", workers=2, frames=[2, 0], **KW)
    assert list(par.table["frame"]) == [2, 0]
    for col in ("L_c_um", "n_clusters", "N"):
        assert par.table[col].iloc[0] == lapse.table[col].iloc[2]
        assert par.table[col].iloc[1] == lapse.table[col].iloc[0]


def test_single_image_reader_refuses_a_stack(files):
    with pytest.raises(ValueError, match="stack of 3 frames.*analyze_stack"):
        crackvision.analyze(files / "lapse.tif", **KW)


def test_z_stack_refused_unless_the_axis_is_named(files):
    with pytest.raises(StackRefused, match="along Z.*not a time series.*--stack-axis Z"):
        crackvision.analyze_stack(files / "zstack.tif", **KW)
    with pytest.raises(ValueError, match="along Z"):
        crackvision.analyze(files / "zstack.tif", **KW)
    z = crackvision.analyze_stack(files / "zstack.tif", stack_axis="Z", frames=[1], **KW)
    s = crackvision.analyze(files / "frame1.tif", **KW).summary()
    assert z.table["L_c_um"].iloc[0] == s["crack_length_um"]
    assert math.isnan(z.table["time_s"].iloc[0])
    with pytest.raises(StackRefused, match="no stack axis 'C'"):
        crackvision.analyze_stack(files / "zstack.tif", stack_axis="C")


def test_layouts_of_other_writers(tmp_path, frames):
    # plain multi-page TIFF without axis metadata: a sequence, read as frames
    tifffile.imwrite(tmp_path / "pages.tif", frames, photometric="minisblack", metadata=None)
    lay = stack_layout(tmp_path / "pages.tif")
    assert lay.n_frames == 3 and lay.axis == "I" and lay.times_s is None
    # OME-TIFF with per-plane DeltaT and a pixel size
    tifffile.imwrite(tmp_path / "ome.tif", frames, ome=True,
                     metadata={"axes": "TYX", "PhysicalSizeX": 2.0, "PhysicalSizeY": 2.0,
                               "Plane": {"DeltaT": [0.0, 2.0, 5.0], "DeltaTUnit": ["s"] * 3}})
    lay = stack_layout(tmp_path / "ome.tif")
    assert lay.axis == "T" and lay.time_source == "ome"
    np.testing.assert_array_equal(lay.times_s, [0.0, 2.0, 5.0])
    ome = crackvision.analyze_stack(tmp_path / "ome.tif", frames=[1], **KW)
    assert ome.summaries[0]["pixel_size_um"] == 2.0 and ome.table["time_s"].iloc[0] == 2.0
    tifffile.imwrite(tmp_path / "ome_inc.tif", frames, ome=True,
                     metadata={"axes": "TYX", "TimeIncrement": 0.5, "TimeIncrementUnit": "ms"})
    np.testing.assert_allclose(stack_layout(tmp_path / "ome_inc.tif").times_s, [0, 5e-4, 1e-3])
    # a hyperstack with time and two channels: refused even with the axis named
    hyper = np.stack([frames, frames], axis=1)  # T, C, Y, X
    tifffile.imwrite(tmp_path / "tc.tif", hyper, imagej=True, metadata={"axes": "TCYX"})
    for axis in (None, "T"):
        with pytest.raises(StackRefused, match="C"):
            stack_layout(tmp_path / "tc.tif", axis=axis)
    # one image is a one-frame series
    tifffile.imwrite(tmp_path / "one.tif", frames[0])
    assert not stack_layout(tmp_path / "one.tif").is_stack


def test_parse_frames():
    assert parse_frames("0,5,10") == [0, 5, 10]
    assert parse_frames("0:10:4, 12") == [0, 4, 8, 12]
    for bad in ("a", "1:2:0", "", "1:2:3:4"):
        with pytest.raises(ValueError):
            parse_frames(bad)


def test_cli_writes_timeseries_figure_and_contact_sheet(files, tmp_path, lapse, capsys):
    out = tmp_path / "o"
    rc = main(["analyze", str(files / "lapse.tif"), "--bead-radius", "8", "--frames", "0,2",
               "--out", str(out)])
    printed = capsys.readouterr()
    assert rc == 0, printed.err
    assert printed.out.count("\n") == 1 and "lapse_contact_sheet.png" in printed.out
    t = pd.read_csv(out / "lapse_timeseries.csv")
    assert list(t["frame"]) == [0, 2]
    assert t["L_c_um"].iloc[1] == pytest.approx(lapse.table["L_c_um"].iloc[2], rel=1e-12)
    for name in ("lapse_timeseries.png", "lapse_contact_sheet.png"):
        assert (out / name).stat().st_size > 1000
    # a stack is found without --stack; text output one line per frame, with times
    rc = main(["analyze", str(files / "lapse.tif"), "--bead-radius", "8"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert rc == 0 and len(lines) == 3 and "t = 90 s" in lines[1]


def test_cli_refuses_a_z_stack_in_one_line(files, capsys):
    rc = main(["analyze", str(files / "zstack.tif"), "--bead-radius", "8"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: ") and "--stack-axis" in err[0]
    rc = main(["analyze", str(files / "zstack.tif"), "--bead-radius", "8", "--stack-axis", "Z",
               "--frames", "0"])
    assert rc == 0, capsys.readouterr().err


def test_overlay_movie_has_every_frame_in_order_with_its_overlay(files, lapse, tmp_path):
    from PIL import Image, ImageSequence

    mv = crackvision.analyze_stack(files / "lapse.tif", workers=1, movie=True,
                                   sheet_frames=[0], **KW)
    assert mv.movie_frames == [0, 1, 2]
    np.testing.assert_array_equal(mv.table["L_c_um"], lapse.table["L_c_um"])  # same analysis
    path = mv.movie(tmp_path / "m.gif", fps=2)
    with Image.open(path) as gif:
        pages = [np.asarray(p.convert("RGB")) for p in ImageSequence.Iterator(gif)]
        assert gif.info["duration"] == 500 and gif.info["loop"] == 0
    assert len(pages) == 3
    for f, page in zip((0, 1, 2), pages):
        # below the 14-px label strip, the page is that frame's overlay (160 px: no shrink)
        overlay = crackvision.analyze(files / f"frame{f}.tif", **KW).overlay()
        assert page.shape == (overlay.shape[0] + 14, overlay.shape[1], 3)
        assert np.abs(page[14:].astype(int) - overlay).max() <= 8  # GIF palette rounding
        assert page[:14].max() == 255 and page[:14].min() == 0  # white text on black
    assert mv.movie(tmp_path / "again.gif", fps=2).read_bytes() == path.read_bytes()
    # the contact sheet keeps its own frames
    assert sorted(mv.thumbnails) == [0, 1, 2] and mv.sheet_frames == [0]


def test_cli_movie_flag_and_its_errors(files, tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "o"
    rc = main(["analyze", str(files / "lapse.tif"), "--bead-radius", "8", "--movie",
               "--fps", "5", "--out", str(out)])
    printed = capsys.readouterr()
    assert rc == 0, printed.err
    with Image.open(out / "lapse_overlay.gif") as gif:
        assert gif.n_frames == 3 and gif.info["duration"] == 200
    assert "lapse_overlay.gif" in printed.out
    for flags in (["--movie"], ["--movie", "--fps", "0", "--out", str(out)]):
        rc = main(["analyze", str(files / "lapse.tif"), "--bead-radius", "8", *flags])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2 and len(err) == 1 and err[0].startswith("error: "), err
    with pytest.raises(ValueError, match="movie=True"):
        crackvision.analyze_stack(files / "lapse.tif", workers=1, frames=[0], **KW).movie(
            tmp_path / "x.gif")
