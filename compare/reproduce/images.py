"""Stage 1 of ``reproduce``: the sample micrographs through crackvision into the
experiment table."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pandas as pd

from compare.reproduce._ui import bar
from compare.tables import order_columns


def find_metadata(data_dir: Path) -> Path:
    """The sample metadata table in ``data_dir`` (``metadata.csv`` or the one CSV there)."""
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        raise FileNotFoundError(f"no sample data folder at {data_dir}")
    for name in ("metadata.csv", "metadata.parquet", "samples.csv"):
        if (data_dir / name).is_file():
            return data_dir / name
    csvs = sorted(data_dir.glob("*.csv"))
    if len(csvs) == 1:
        return csvs[0]
    raise FileNotFoundError(f"no metadata table (metadata.csv) in {data_dir}")


def _bead_radius_um(meta_row, image_path: Path):
    """Imaged (dry) bead radius [um]: metadata, else truth file, else R_wet*Phi^(-1/3)."""
    for key in ("bead_radius_um", "imaged_bead_radius_um", "R_image_um"):
        if key in meta_row and pd.notna(meta_row[key]):
            return float(meta_row[key])
    t = _truth(image_path)
    if t.get("bead_radius_um"):
        return float(t["bead_radius_um"])
    return float(meta_row["R_wet_um"]) * float(meta_row["Phi"]) ** (-1.0 / 3.0)


def _truth(image_path: Path) -> dict:
    """The renderer's ground truth beside a synthetic image (``IMAGE.truth.json``)."""
    from dem.rendering import truth_path

    p = truth_path(image_path)
    return json.loads(p.read_text()) if p.is_file() else {}


def analyse_images(data_dir: Path, *, limit=None, overlay_dir=None, progress=True):
    """Experiment table from the micrographs listed in the metadata table.

    Returns
    -------
    pandas.DataFrame
        Run-table rows (``source = experiment``), plus ``truth_N_u``, ``truth_L_c_um``
        and ``truth_N_cells`` when the renderer's ``.truth.json`` is beside the image.
    """
    import crackvision

    from compare.rows import experiment_row, normalize_metadata

    meta_path = find_metadata(data_dir)
    meta = normalize_metadata(meta_path)
    if limit is not None:
        # keep the bead classes represented: take rows round-robin over the classes
        order = meta.groupby("bead_class", sort=False).cumcount().sort_values(kind="stable")
        meta = meta.loc[order.index[:limit]]
    rows = []
    for _, g in bar(meta.iterrows(), total=len(meta), desc="images", enabled=progress):
        path = Path(str(g["image"]))
        if not path.is_absolute():
            path = meta_path.parent / path
        if not path.is_file():
            raise FileNotFoundError(f"sample image {path} listed in {meta_path.name} is missing")
        kwargs = {"bead_radius": _bead_radius_um(g, path)}
        if "pixel_size_um" in g and pd.notna(g["pixel_size_um"]):
            kwargs["spacing"] = float(g["pixel_size_um"])
        # the packing's bead area fraction when the metadata knows it (a random packing
        # fills less than crackvision's close-packed default, 0.9069), with its error
        for key in ("packing_fraction", "packing_fraction_err"):
            if key in g and pd.notna(g[key]):
                kwargs[key] = float(g[key])
        res = crackvision.analyze(path, **kwargs)
        s = dict(res.summary())
        s.setdefault("image", str(path))
        if overlay_dir is not None and hasattr(res, "save_overlay"):
            res.save_overlay(Path(overlay_dir) / f"{path.stem}_overlay.png")
        row = experiment_row(s, g)
        row["image"] = os.path.relpath(path, meta_path.parent)
        # the frame the image's N was read in, so that matched runs compare it with the
        # DEM observable of the same frame (compare.law.FRAME_DEM_SIZES)
        row["N_frame"] = (s.get("N_radii") or {}).get("packing")
        t = _truth(path)
        for src, dst in (("N_u", "truth_N_u"), ("crack_length_um", "truth_L_c_um"),
                         ("N_cells", "truth_N_cells")):
            if src in t:
                row[dst] = float(t[src])
        rows.append(row)
    if not rows:
        raise ValueError(f"{meta_path} lists no images")
    return order_columns(pd.DataFrame(rows))
