"""Run-table rows: one from a simulation's summary, one from an image's analysis and its
metadata (schema: :mod:`compare.tables`).

>>> from compare.rows import simulation_row, experiment_rows    # doctest: +SKIP
>>> row = simulation_row(dem.simulate(params))                   # doctest: +SKIP
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from _crackscale_io import to_jsonable
from compare.law import M_DEFAULT
from compare.packings import packing_geometry
from compare.tables import _SUMMARY_OBSERVABLES, order_columns

#: Area fraction of close-packed disks, pi/(2 sqrt 3).
HEX_PACKING_FRACTION = math.pi / (2.0 * math.sqrt(3.0))

#: Reduced substrate friction of the experiments, ``F_fr / (2*pi*gamma*R_wet)`` (paper).
EXPERIMENT_FRICTION = 0.02


def _version() -> str:
    try:
        from importlib.metadata import version

        return "crackscale " + version("crackscale")
    except Exception:  # not installed (running from a checkout)
        return "crackscale (uninstalled)"


def _summary_of(obj) -> dict:
    if isinstance(obj, dict):
        return dict(obj)
    if hasattr(obj, "summary"):
        return dict(obj.summary())
    raise ValueError(f"expected a summary dict or an object with .summary(), got "
                     f"{type(obj).__name__}")


def _params_of(obj, params) -> dict:
    if params is None:
        params = getattr(obj, "params", None)
    if params is None:
        return {}
    if isinstance(params, dict):
        return dict(params)
    if hasattr(params, "to_dict"):
        return dict(params.to_dict())
    raise ValueError(f"params must be a dict or have .to_dict(), got {type(params).__name__}")


def simulation_row(result, *, params=None, label: str | None = None,
                   sweep: str | None = None) -> dict:
    """One run-table row from a DEM result (or its ``summary()`` dict).

    Parameters
    ----------
    result : dem.Result or dict
        A result, or its summary with the architecture.md ``simulate`` keys (``M``,
        ``u``, ``N_u``, ``phi``, ``delta_hat``, ``friction``, ``m``, ``H_eff``, ...).
    params : dem.Params or dict, optional
        The run's parameters (``result.params`` by default); recorded as provenance and
        read for ``disordered`` and ``seed``.
    label : str, optional
        Row label; by default built from the parameters.
    sweep : str, optional
        Which sweep the row belongs to (``"H_eff"``, ``"Phi"``, ``"delta_hat"``).

    Returns
    -------
    dict
        ``N`` is ``N_u = 12*M**2/u**2`` (model.md §6); ``N_err`` is NaN (one run).
        ``u_open``, ``N_open``, ``u_crack``, ``N_crack``, ``N_cells`` and ``area_fraction`` are copied
        (as floats) when the summary has them; :func:`with_dem_size` makes one of the
        other observables the row's ``N``.
    """
    s = _summary_of(result)
    p = _params_of(result, params)
    merged = {**p, **s}
    try:
        phi = float(merged["phi"])
        delta_hat = float(merged["delta_hat"])
        friction = float(merged["friction"])
    except KeyError as exc:
        raise ValueError(f"simulation summary lacks {exc.args[0]!r}") from None
    m = float(merged.get("m", M_DEFAULT))
    h_eff = float(merged.get("H_eff", math.inf if friction == 0 else 1.0 / friction))
    M = int(s["M"]) if "M" in s else np.nan
    u = float(s["u"]) if "u" in s else np.nan
    n_u = float(s.get("N_u", 12.0 * M**2 / u**2 if u and u > 0 else np.nan))
    disordered = bool(merged.get("disordered", False))
    seed = int(merged.get("seed", 0))
    if label is None:
        label = (f"sim Phi={phi:g} dh={delta_hat:g} f={friction:g} M={M}"
                 f"{' dis s' + str(seed) if disordered else ''}")
    row = {
        "source": "simulation", "label": label, "Phi": phi, "delta_hat": delta_hat,
        "H_eff": h_eff, "m": m, "N": n_u, "N_err": np.nan, "M": M, "u": u, "N_u": n_u,
        "friction": friction, "disordered": disordered, "seed": seed, "n_seeds": 1,
        "disk_radius": merged.get("disk_radius"), "beads": merged.get("beads"),
    }
    for key in ("bonds_initial", "bonds_intact", "n_clusters", "mean_cluster_size", "wall_s"):
        if key in s:
            row[key] = s[key]
    for key in _SUMMARY_OBSERVABLES:
        if key in s:
            # summary.json stores NaN/inf as null; keep the column numeric
            row[key] = np.nan if s[key] is None else float(s[key])
    if sweep is not None:
        row["sweep"] = sweep
    row["params_json"] = json.dumps(to_jsonable(p), sort_keys=True) if p else ""
    row["version"] = _version()
    return row


# Accepted spellings of the metadata table's columns (first is canonical).
_META_ALIASES = {
    "image": ("image", "file", "filename", "path"),
    "Phi": ("Phi", "phi"),
    "Phi_err": ("Phi_err", "phi_err"),
    "delta_wet_um": ("delta_wet_um", "delta_wet"),
    "delta_wet_um_err": ("delta_wet_um_err", "delta_wet_err"),
    "R_wet_um": ("R_wet_um", "R_wet"),
    "R_wet_um_err": ("R_wet_um_err", "R_wet_err"),
    "H": ("H", "height", "height_monolayers", "H_monolayers"),
    "H_err": ("H_err", "height_err"),
    "F_fr": ("F_fr", "friction", "f_fr"),
    "pixel_size_um": ("pixel_size_um", "pixel_size"),
    "bead_class": ("bead_class", "class", "bead", "sample_class"),
}


def normalize_metadata(meta) -> pd.DataFrame:
    """Read the sample metadata table (path or DataFrame) into canonical column names.

    Required columns (any accepted spelling): image file, ``Phi``, ``delta_wet_um``,
    ``R_wet_um``, height ``H`` [bead monolayers]; optional ``_err`` columns, ``F_fr``
    (reduced friction, default :data:`EXPERIMENT_FRICTION`), ``pixel_size_um``,
    ``bead_class``, ``packing`` (``ordered``, ``disordered`` or ``lattice``: the DEM
    packing matched to the image, :data:`compare.packings.PACKINGS`), ``packing_fraction``
    and ``packing_fraction_err`` (the beads' area fraction, given to crackvision).
    """
    if not isinstance(meta, pd.DataFrame):
        path = Path(meta)
        if not path.is_file():
            raise FileNotFoundError(f"no metadata table at {path}")
        meta = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    out = pd.DataFrame(index=meta.index)
    for canon, names in _META_ALIASES.items():
        for name in names:
            if name in meta.columns:
                out[canon] = meta[name]
                break
    # keep the table's other columns (bead_radius_um, truth_*, ...) for callers
    taken = {n for names in _META_ALIASES.values() for n in names}
    for col in meta.columns:
        if col not in taken and col not in out:
            out[col] = meta[col]
    missing = [c for c in ("image", "Phi", "delta_wet_um", "R_wet_um", "H") if c not in out]
    if missing:
        raise ValueError(f"sample metadata table lacks column(s) {', '.join(missing)}")
    for col, default in (("F_fr", EXPERIMENT_FRICTION), ("bead_class", "")):
        if col not in out:
            out[col] = default
    for col in ("Phi_err", "delta_wet_um_err", "R_wet_um_err", "H_err"):
        if col not in out:
            out[col] = np.nan
    if "packing" in out:  # refused before any image is read, not at the DEM stage
        for value in out["packing"]:
            packing_geometry({"packing": value})
    out["image_key"] = [Path(str(p)).name for p in out["image"]]
    return out


def _text(value) -> str:
    """A metadata cell as text ('' for a missing or NaN cell)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return str(value).strip()


def experiment_row(summary, meta_row, *, label: str | None = None) -> dict:
    """One run-table row from a crackvision summary and its metadata row.

    ``delta_hat = delta_wet/R_wet`` and ``H_eff = H/F_fr`` with first-order uncertainty
    propagation: ``(s_dh/dh)**2 = (s_d/d)**2 + (s_R/R)**2``, ``s_Heff = s_H/F_fr``.
    ``N`` and ``N_err`` are the image analysis's own (crackvision, model.md §6). ``M`` is
    the imaged packing's bead count ``eta*(R_p/R)**2`` (imaged radii; ``eta`` the
    metadata's ``packing_fraction``, else close packing), when the packing and bead
    radii are known (summary or metadata). ``packing`` is the metadata's packing name
    (``""`` when it gives none; :func:`compare.packings.packing_geometry`).
    """
    s = _summary_of(summary)
    g = {k: meta_row[k] for k in meta_row.index} if hasattr(meta_row, "index") else dict(meta_row)
    d, r = float(g["delta_wet_um"]), float(g["R_wet_um"])
    sd, sr = float(g.get("delta_wet_um_err", np.nan)), float(g.get("R_wet_um_err", np.nan))
    f_fr = float(g.get("F_fr", EXPERIMENT_FRICTION))
    h, sh = float(g["H"]), float(g.get("H_err", np.nan))
    dh = d / r
    # bead count of the imaged packing, eta*(R_p/R)**2 in the image's own frame, so that
    # image rows can be checked for N << M like simulation rows
    rp = float(s.get("packing_radius_um", g.get("packing_radius_um", np.nan)))
    rb = float(s.get("bead_radius_um", g.get("bead_radius_um", np.nan)))
    eta = g.get("packing_fraction")
    eta = float(eta) if eta is not None and pd.notna(eta) else HEX_PACKING_FRACTION
    m_img = eta * (rp / rb) ** 2 if rp > 0 and rb > 0 else np.nan
    row = {
        "source": "experiment",
        "label": label or f"{g.get('bead_class') or 'exp'} {Path(str(g['image'])).stem}",
        "Phi": float(g["Phi"]), "delta_hat": dh, "H_eff": h / f_fr, "m": M_DEFAULT,
        "N": float(s["N"]), "Phi_err": float(g.get("Phi_err", np.nan)),
        "delta_hat_err": dh * math.hypot(sd / d, sr / r),
        "H_eff_err": sh / f_fr, "N_err": float(s.get("N_err", np.nan)),
        "bead_class": g.get("bead_class", ""), "H": h, "H_err": sh, "F_fr": f_fr,
        "delta_wet_um": d, "delta_wet_um_err": sd, "R_wet_um": r, "R_wet_um_err": sr,
        "pixel_size_um": float(s.get("pixel_size_um", g.get("pixel_size_um", np.nan))),
        "L_c_um": float(s.get("crack_length_um", np.nan)),
        "n_clusters": s.get("n_clusters", np.nan),
        "packing_radius_um": rp, "bead_radius_um": rb, "M": m_img,
        # the packing the matched DEM runs use (compare.packings.packing_geometry)
        "packing": _text(g.get("packing")),
        "image": str(s.get("image", g["image"])),
        "version": _version(),
    }
    return row


def experiment_rows(analyses, metadata_table) -> pd.DataFrame:
    """Experiment rows from crackvision results and the sample metadata table.

    Parameters
    ----------
    analyses : iterable of crackvision results or their ``summary()`` dicts
        Each has an ``image`` key whose file name matches one metadata row.
    metadata_table : pandas.DataFrame or path
        See :func:`normalize_metadata`.

    Returns
    -------
    pandas.DataFrame
        One row per analysis, in the run-table schema.
    """
    meta = normalize_metadata(metadata_table).set_index("image_key", drop=False)
    rows = []
    for a in analyses:
        s = _summary_of(a)
        key = Path(str(s.get("image", ""))).name
        if key not in meta.index:
            raise ValueError(f"image {key!r} has no row in the sample metadata table")
        rows.append(experiment_row(s, meta.loc[key]))
    if not rows:
        raise ValueError("no image analyses given")
    return order_columns(pd.DataFrame(rows))
