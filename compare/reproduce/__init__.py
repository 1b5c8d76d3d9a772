"""The main job: images and DEM sweeps through one collapse, figures and a report.

Stages (each shows a progress bar and ends with a one-line summary):

1. ``images``   — analyse the ``sample_data/`` micrographs with crackvision into the
   experiment table (``experiments.csv``).
2. ``dem``      — every DEM run, in one process pool: the parameters that match each
   image (``matching``; ``N`` from the image against ``N_u`` from the DEM,
   ``matched.csv``); the one-at-a-time sweeps of the paper's Fig. 2d-f around
   :data:`BASE`, ordered and disordered (``simulations.csv``); a finite-size series
   (``finite_size.csv``); the gallery packings.
3. ``collapse`` — fit the scaling law to the simulations (as the paper does), to the
   images, and to both (``collapse_table.csv``, ``collapse.json``).
4. ``figures``  — collapse, sweeps, gallery (PNG and PDF) and ``report.md``.

All DEM runs go through :func:`compare.sweep.run_sweep` into one catalog
(``OUT/runs/``), costliest first, so the pool stays busy, runs shared between parts are
done once, and an interrupted ``reproduce`` resumes where it stopped. The report is
written from the tables as read back from disk, so its numbers are the tables' numbers.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

import compare
from compare.tables import (aggregate_seeds, make_readable, order_columns, read_table,
                            write_tables)

#: Centre of the sweeps (reduced units): the paper's ``Phi = 2``, ``delta_hat = 0.1``,
#: with ``f_fr = 0.0125`` (``H_eff = 80``) rather than the paper's 0.05. At 0.05 our
#: engine cracks a 613-bead disk down to ``N_u ~ 3``, so that the ``Phi`` and
#: ``delta_hat`` sweeps would run into the fully-cracked floor (``N_u = 4/3``); at
#: 0.0125 they span ``N_u ~ 3 - 100``.
BASE = {"phi": 2.0, "delta_hat": 0.1, "friction": 0.0125}

#: The paper's Fig. 2a-c friction, and its packing (M = 613) used for the gallery.
PAPER_FRICTION = 0.05
GALLERY_DISK_RADIUS = 13

#: Rows with ``N > M * MAX_N_FRACTION`` (too few clusters for the packing: finite-size
#: dominated; for images ``M`` is the imaged packing's bead count) or simulations with
#: every bond broken (``N_u = 4/3`` whatever the parameters) are drawn but not fitted.
MAX_N_FRACTION = 0.2


def fit_mask(table: pd.DataFrame) -> np.ndarray:
    """Rows usable in the fit (see :data:`MAX_N_FRACTION`).

    Image rows use the imaged packing's bead count as ``M``
    (``compare.tables.experiment_row``); rows without ``M`` are kept.
    """
    sim = (table["source"] == "simulation").to_numpy()
    ok = np.ones(len(table), bool)
    if "bonds_intact" in table:
        ok &= ~(sim & (pd.to_numeric(table["bonds_intact"], errors="coerce") <= 0).to_numpy())
    if "M" in table:
        M = pd.to_numeric(table["M"], errors="coerce").to_numpy(float)
        with np.errstate(invalid="ignore"):
            ok &= ~(table["N"].to_numpy(float) > MAX_N_FRACTION * M)
    return ok


@dataclass(frozen=True)
class Plan:
    """What one mode of :func:`reproduce` runs.

    Attributes
    ----------
    name : str
    disk_radius : int
        Lattice-disk radius of the sweep packings [lattice spacings] (13 -> M = 613).
    seeds : tuple of int
        Seeds of the disordered packings at every sweep point (ordered packings are
        deterministic and run once).
    frictions, phis, delta_hats : tuple of float
        Sweep values of ``f_fr`` (``H_eff = 1/f_fr``), ``Phi`` and ``delta_hat``; each
        sweep varies one and holds the others at :data:`BASE`.
    finite_size_radii : tuple of int
        Disk radii of the finite-size series at the base point (ordered + seeds).
    matched_disk_radius : int
        Disk radius of the simulations matched to the images.
    matched_draws : int
        Draws of the uncertain image inputs per image (0: nominal values only).
    n_boot : int
        Bootstrap resamples of the free fits.
    images : int or None
        Analyse at most this many images (None: all).
    """

    name: str
    disk_radius: int
    seeds: tuple
    frictions: tuple
    phis: tuple
    delta_hats: tuple
    finite_size_radii: tuple
    matched_disk_radius: int
    matched_draws: int
    n_boot: int
    images: int | None = None
    gallery: bool = True


PLANS = {
    # Test-suite mode (hidden option): the smallest thing that exercises every stage.
    "tiny": Plan("tiny", disk_radius=6, seeds=(1,), frictions=(0.05, 0.025, 0.0125),
                 phis=(1.25, 1.5, 2.0), delta_hats=(0.05, 0.1, 0.2),
                 finite_size_radii=(5, 6), matched_disk_radius=6, matched_draws=0,
                 n_boot=200, images=3, gallery=True),
    # The README's first command: < 3 min on two cores.
    # (matched runs, here and in "full", at disk radius 16: the size of the packings the
    # sample images were rendered from, M = 931)
    "quick": Plan("quick", disk_radius=13, seeds=(1,),
                  frictions=(0.05, 0.025, 0.0125, 0.00625),
                  phis=(1.25, 1.5, 2.0, 3.0, 4.0), delta_hats=(0.025, 0.05, 0.1, 0.2, 0.4),
                  finite_size_radii=(8, 13, 18), matched_disk_radius=16, matched_draws=0,
                  n_boot=1000),
    # Large packings (N << M), repeated seeds, finite-size series; < 1 h on two cores.
    "full": Plan("full", disk_radius=30, seeds=(1, 2, 3),
                 frictions=(0.05, 0.025, 0.0125, 0.00625, 0.003125),
                 phis=(1.25, 1.5, 2.0, 3.0, 4.0, 6.0),
                 delta_hats=(0.0125, 0.025, 0.05, 0.1, 0.2, 0.4),
                 finite_size_radii=(5, 9, 13, 20, 30, 45), matched_disk_radius=16,
                 matched_draws=3, n_boot=2000),
}


def default_data_dir() -> Path:
    """The embedded sample data folder, installed with the package (:mod:`compare.data`)."""
    from compare import data

    return data.sample_dir()


@dataclass
class Stage:
    """Wall time and one-line summary of a stage."""

    name: str
    wall_s: float = 0.0
    line: str = ""


@dataclass
class Outcome:
    """What :func:`reproduce` wrote and found."""

    out: Path
    plan: Plan
    stages: list = field(default_factory=list)
    files: list = field(default_factory=list)
    fits: dict = field(default_factory=dict)
    wall_s: float = 0.0
    failed: int = 0

    def summary_lines(self) -> list[str]:
        return [f"{s.name:<9} {s.wall_s:7.1f} s  {s.line}" for s in self.stages]


def _say(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


def _bar(iterable, *, total, desc, enabled, unit="img"):
    from tqdm.auto import tqdm

    return tqdm(iterable, total=total, desc=desc, unit=unit, file=sys.stderr,
                disable=not enabled, dynamic_ncols=True)


# ----------------------------------------------------------------------------- stage 1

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
    from dem.render import truth_path

    p = truth_path(image_path)
    return json.loads(p.read_text()) if p.is_file() else {}


def analyse_images(data_dir: Path, *, limit=None, overlay_dir=None, progress=True):
    """Experiment table from the micrographs listed in the metadata table.

    Returns
    -------
    pandas.DataFrame
        Run-table rows (``source = experiment``), plus ``truth_N_u`` and
        ``truth_L_c_um`` when the renderer's ``.truth.json`` is beside the image.
    """
    import crackvision

    from compare.tables import experiment_row, normalize_metadata

    meta_path = find_metadata(data_dir)
    meta = normalize_metadata(meta_path)
    if limit is not None:
        # keep the bead classes represented: take rows round-robin over the classes
        order = meta.groupby("bead_class", sort=False).cumcount().sort_values(kind="stable")
        meta = meta.loc[order.index[:limit]]
    rows = []
    for _, g in _bar(meta.iterrows(), total=len(meta), desc="images", enabled=progress):
        path = Path(str(g["image"]))
        if not path.is_absolute():
            path = meta_path.parent / path
        if not path.is_file():
            raise FileNotFoundError(f"sample image {path} listed in {meta_path.name} is missing")
        kwargs = {"bead_radius": _bead_radius_um(g, path)}
        if "pixel_size_um" in g and pd.notna(g["pixel_size_um"]):
            kwargs["spacing"] = float(g["pixel_size_um"])
        res = crackvision.analyze(path, **kwargs)
        s = dict(res.summary())
        s.setdefault("image", str(path))
        if overlay_dir is not None and hasattr(res, "save_overlay"):
            res.save_overlay(Path(overlay_dir) / f"{path.stem}_overlay.png")
        row = experiment_row(s, g)
        row["image"] = os.path.relpath(path, meta_path.parent)
        t = _truth(path)
        for src, dst in (("N_u", "truth_N_u"), ("crack_length_um", "truth_L_c_um")):
            if src in t:
                row[dst] = float(t[src])
        rows.append(row)
    if not rows:
        raise ValueError(f"{meta_path} lists no images")
    return order_columns(pd.DataFrame(rows))


# ----------------------------------------------------------------------------- DEM runs

def _params(d: dict) -> dict:
    """Full ``dem.Params`` dict (defaults filled in) so run keys are canonical."""
    import dem

    return dem.Params(**d).to_dict()


def _run(runs: list[dict], catalog: Path, *, workers, progress) -> tuple[pd.DataFrame, object]:
    """Run (or find finished) ``runs`` in the sweep catalog; rows indexed by run key."""
    from compare.sweep import run_key, run_sweep

    runs = [_params(r) for r in runs]
    # submit the costliest first (cost grows with bead count and with Phi, which sets
    # how many bonds break); results are returned in the caller's order
    order = sorted(runs, key=lambda r: -_cost(r))
    summary = run_sweep(order, catalog, workers=workers, progress=progress)
    if not summary.ok:  # carry on without them; the report lists them
        for key, msg in summary.failures.items():
            print(f"warning: DEM run {key} failed: {msg} (see {catalog / key}/error.json)",
                  file=sys.stderr)
    keys = [run_key(r) for r in runs]
    path = catalog / "runs.csv"
    if not path.is_file():
        raise RuntimeError(f"every DEM run failed, e.g. {next(iter(summary.failures.values()))}")
    table = read_table(path).set_index("run", drop=False)
    # failed runs give all-NaN rows, in place, so positions still match ``runs``
    return table.reindex(keys), summary


def _cost(p: dict) -> float:
    """Rough relative cost of a DEM run, for scheduling only."""
    r = p.get("disk_radius") or math.sqrt(p.get("beads") or 1)
    return r * r * (1.0 + p["phi"]) * (1.0 + 0.01 / p["delta_hat"])


def sweep_runs(plan: Plan) -> list[tuple[str, dict]]:
    """``(sweep, params)`` for Fig. 2d-f: ordered and disordered at each sweep value."""
    out = []
    geoms = [{"disordered": False, "seed": 0}] + [{"disordered": True, "seed": s}
                                                  for s in plan.seeds]
    for var, key, vals in (("H_eff", "friction", plan.frictions), ("Phi", "phi", plan.phis),
                           ("delta_hat", "delta_hat", plan.delta_hats)):
        for v in vals:
            for g in geoms:
                out.append((var, {**BASE, key: v, "disk_radius": plan.disk_radius, **g}))
    return out


def finite_size_runs(plan: Plan) -> list[dict]:
    geoms = [{"disordered": False, "seed": 0}] + [{"disordered": True, "seed": s}
                                                  for s in plan.seeds]
    return [{**BASE, "disk_radius": r, **g} for r in plan.finite_size_radii for g in geoms]


def _merge_sweep_tags(rows: pd.DataFrame, tags: list[str]) -> pd.DataFrame:
    """One row per run; ``sweep`` lists every sweep the run belongs to, joined by '+'."""
    rows = rows.copy()
    rows["sweep"] = tags
    agg = rows.groupby("run", sort=False)["sweep"].agg(lambda s: "+".join(dict.fromkeys(s)))
    uniq = rows.drop_duplicates("run").copy()
    uniq["sweep"] = agg.loc[uniq["run"]].to_numpy()
    return uniq.reset_index(drop=True)


# ----------------------------------------------------------------------------- reproduce

def reproduce(out, *, mode: str = "quick", data=None, workers=None, progress=None,
              quiet: bool = False) -> Outcome:
    """Run the whole chain and write tables, figures and ``report.md`` into ``out``.

    Parameters
    ----------
    out : str or Path
        Output folder (created). Re-running into the same folder reuses finished runs.
    mode : {"quick", "full", "tiny"}
        See :data:`PLANS`. ``quick`` is the README's first command.
    data : str or Path, optional
        Sample-data folder; :func:`default_data_dir` by default.
    workers : int, optional
        Processes for the DEM runs; every core by default.
    progress : bool, optional
        Progress bars on stderr; by default when stderr is a terminal.
    quiet : bool
        No stage lines on stderr.

    Returns
    -------
    Outcome
    """
    if mode not in PLANS:
        raise ValueError(f"mode must be one of {sorted(PLANS)}, got {mode!r}")
    plan = PLANS[mode]
    progress = sys.stderr.isatty() if progress is None else progress
    out = Path(out).expanduser().resolve()
    out.mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(exist_ok=True)
    data_dir = Path(data) if data is not None else default_data_dir()
    catalog = out / "runs"
    res = Outcome(out=out, plan=plan)
    t_all = time.perf_counter()

    def stage(name):
        st = Stage(name)
        res.stages.append(st)
        st._t0 = time.perf_counter()
        return st

    def done(st, line):
        st.wall_s = time.perf_counter() - st._t0
        st.line = line
        _say(f"[{st.name}] {line} ({st.wall_s:.1f} s)", quiet)

    # 1. images
    st = stage("images")
    exp = analyse_images(data_dir, limit=plan.images,
                         overlay_dir=out / "figures" / "overlays", progress=progress)
    res.files += write_tables(exp, out / "experiments")
    done(st, f"{len(exp)} micrographs analysed, N from {exp['N'].min():.3g} to "
             f"{exp['N'].max():.3g}")

    # 2. every DEM run in one pool (matched, sweeps, finite size, gallery), the
    #    costliest first so that no core idles at the end of a stage
    st = stage("dem")
    from compare.matching import match_experiment, sample_matches

    mruns, owner = [], []
    for i, row in exp.iterrows():
        draws = (sample_matches(row, plan.matched_draws, rng=1000 + i)
                 if plan.matched_draws else [match_experiment(row)])
        for d in draws:
            d = {k: v for k, v in d.items() if k not in ("H_eff", "draw")}
            mruns.append({**d, "disk_radius": plan.matched_disk_radius})
            owner.append(i)
    tagged = sweep_runs(plan)
    fs = finite_size_runs(plan)
    gallery = gallery_runs(plan) if plan.gallery else []
    groups = [mruns, [p for _, p in tagged], fs, gallery]
    rows, dsum = _run([r for g in groups for r in g], catalog, workers=workers,
                      progress=progress)
    res.failed += dsum.failed
    parts, at = [], 0
    for g in groups:
        parts.append(rows.iloc[at:at + len(g)].reset_index(drop=True))
        at += len(g)
    mrows, head, tail, _ = parts

    mrows["owner"] = owner
    matched = _matched_table(exp, mrows[mrows["N"].notna()])
    res.files += write_tables(matched, out / "matched", schema=False)
    ratio = np.exp(np.nanmean(np.log(matched["N_image"] / matched["N_dem"])))

    ok = head["N"].notna().to_numpy()
    srows = _merge_sweep_tags(head[ok], [t for (t, _), k in zip(tagged, ok) if k])
    srows["fitted"] = fit_mask(srows)
    res.files += write_tables(srows, out / "simulations")
    fsize = _finite_size_table(tail[tail["N"].notna()])
    res.files += write_tables(fsize, out / "finite_size", schema=False)
    done(st, f"{dsum.total} DEM runs ({dsum.done} new, {dsum.skipped} reused, "
             f"{dsum.failed} failed): {len(mruns)} matched to the images (N_image/N_DEM "
             f"geometric mean {ratio:.3g}), {len(srows)} in the sweeps (M = "
             f"{int(srows['M'].min())}-{int(srows['M'].max())}, N_u "
             f"{srows['N'].min():.3g}-{srows['N'].max():.3g}), {len(fs)} finite-size")

    # 4. collapse: from the tables as written
    st = stage("collapse")
    sims = read_table(out / "simulations.csv")
    exp_back = read_table(out / "experiments.csv")
    exp_back["fitted"] = fit_mask(exp_back)
    sim_mean = aggregate_seeds(sims)
    sim_mean["fitted"] = fit_mask(sim_mean)
    n_out = int((~sim_mean["fitted"]).sum())
    both = order_columns(pd.concat([sim_mean, exp_back], ignore_index=True))
    sim_fit_rows = sim_mean[sim_mean["fitted"]]
    fit_sim = compare.collapse(sim_fit_rows, n_boot=plan.n_boot, seed=0)
    fits = {"simulations": fit_sim}
    exp_fit_rows = exp_back[exp_back["fitted"]]
    dis = sim_fit_rows["disordered"].astype(bool)
    others = (("all", pd.concat([sim_fit_rows, exp_fit_rows], ignore_index=True)),
              ("images", exp_fit_rows), ("ordered", sim_fit_rows[~dis]),
              ("disordered", sim_fit_rows[dis]))
    for name, tab in _bar(others, total=len(others), desc="collapse", enabled=progress,
                          unit="fit"):
        try:
            fits[name] = compare.collapse(tab, n_boot=plan.n_boot, seed=0)
        except ValueError as exc:
            _say(f"[collapse] {name}: not fitted ({exc})", quiet)
    table = fit_sim.table.copy()
    table["fit"] = "simulations"
    excluded = _with_fit(sim_mean[~sim_mean["fitted"]], fit_sim, tag="excluded")
    images = pd.concat([_with_fit(exp_fit_rows, fit_sim, tag="images"),
                        _with_fit(exp_back[~exp_back["fitted"]], fit_sim,
                                  tag="images-excluded")], ignore_index=True)
    ct = order_columns(pd.concat([table, excluded, images], ignore_index=True))
    res.files += write_tables(ct, out / "collapse_table")
    sweeps = {}
    from compare.figures import _sweep_rows
    from compare.fit import sweep_exponent

    for var in ("H_eff", "Phi", "delta_hat"):
        try:
            sweeps[var] = sweep_exponent(_sweep_rows(sims[sims["fitted"]], var), var)
        except ValueError:
            sweeps[var] = None
    res.fits = {k: f.to_dict() for k, f in fits.items()}
    res.fits["sweeps"] = sweeps
    from compare._cliutil import to_jsonable, write_text_atomic

    make_readable(write_text_atomic(out / "collapse.json",
                                    json.dumps(to_jsonable(res.fits), indent=1)))
    res.files.append(out / "collapse.json")
    e = fit_sim.exponents
    done(st, f"simulations ({fit_sim.n_points} fitted, {n_out} excluded): "
             f"C = {fit_sim.C:.3g}, r2 = {fit_sim.r2:.3f}; free exponents "
             f"{e['delta_hat'].value:.2f}, {e['Phi'].value:.2f}, {e['H_eff'].value:.2f} "
             f"(theory 0.67, -1.72, 1.33)")

    # 5. figures + report
    st = stage("figures")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from compare.figures import plot_collapse, plot_gallery, plot_sweeps, save_figure

    jobs = [("collapse", lambda: plot_collapse(both, fit_sim).figure),
            ("sweeps", lambda: plot_sweeps(sims))]
    if plan.gallery:
        jobs.append(("gallery", lambda: _gallery(plan, catalog)))
    for name, make in _bar(jobs, total=len(jobs), desc="figures", enabled=progress,
                           unit="fig"):
        fig = make()
        res.files += save_figure(fig, out / "figures" / f"{name}.png")
        plt.close(fig)
    done(st, f"{sum(1 for f in res.files if f.suffix in ('.png', '.pdf'))} figure files")

    res.wall_s = time.perf_counter() - t_all
    from compare.reproduce.report import render_report

    report = render_report(out, res)
    make_readable(write_text_atomic(out / "report.md", report))
    res.files.append(out / "report.md")
    summary = {"mode": plan.name, "wall_s": res.wall_s,
               "stages": [{"name": s.name, "wall_s": s.wall_s, "line": s.line}
                          for s in res.stages],
               "files": [os.path.relpath(f, out) for f in res.files]}
    make_readable(write_text_atomic(out / "summary.json", json.dumps(summary, indent=1)))
    _say(f"reproduce ({plan.name}) finished in {res.wall_s:.1f} s -> {out}", quiet)
    for line in res.summary_lines():
        _say("  " + line, quiet)
    return res


def _with_fit(rows: pd.DataFrame, fit, *, tag="shown") -> pd.DataFrame:
    """Rows not fitted, with the collapse variable and residual about the fit."""
    from compare.fit import collapse_variable

    e = rows.copy()
    if len(e) == 0:
        return e
    e["x"] = collapse_variable(e, m=fit.m)
    e["residual"] = np.log(e["N"]) - np.log(fit.C * e["x"])
    e["fit"] = tag
    return e


def _matched_table(exp: pd.DataFrame, mrows: pd.DataFrame) -> pd.DataFrame:
    """Per image: N from the image against N_u (and N_crack) of the matched DEM runs."""
    rows = []
    for i, e in exp.iterrows():
        g = mrows[mrows["owner"] == i]
        n = len(g)
        n_dem = float(g["N"].mean()) if n else math.nan
        n_dem_err = float(g["N"].std(ddof=1)) if n > 1 else math.nan
        ni, ne = float(e["N"]), float(e["N_err"])
        comb = math.hypot(ne if math.isfinite(ne) else 0.0,
                          n_dem_err if math.isfinite(n_dem_err) else 0.0)
        rows.append({
            "image": e["image"], "bead_class": e.get("bead_class", ""), "Phi": e["Phi"],
            "delta_hat": e["delta_hat"], "H_eff": e["H_eff"], "N_image": ni,
            "N_image_err": ne, "N_dem": n_dem, "N_dem_err": n_dem_err, "n_runs": n,
            "M_dem": int(g["M"].iloc[0]) if n else 0, "ratio": ni / n_dem,
            "within_error": bool(comb > 0 and abs(ni - n_dem) <= comb),
            "truth_N_u": float(e.get("truth_N_u", math.nan)),
            # the DEM's crack-length cluster size (dem.crack_size), the one an image's N
            # estimates: separates the image analysis from the bond count's reading
            "N_dem_crack": (float(pd.to_numeric(g["N_crack"], errors="coerce").mean())
                            if n and "N_crack" in g else math.nan),
            # crack length measured in the image over the renderer's geometric truth:
            # isolates the image analysis from the N definitions
            "L_c_ratio": float(e.get("L_c_um", math.nan)) / float(e.get("truth_L_c_um",
                                                                         math.nan)),
        })
    return pd.DataFrame(rows)


def _finite_size_table(rows: pd.DataFrame) -> pd.DataFrame:
    """Per packing size and geometry: mean N_u over seeds, its standard error, N_u/M."""
    from compare.tables import packing_size

    rows = rows.assign(_size=packing_size(rows))
    out = []
    for (_, dis), g in rows.groupby(["_size", "disordered"], sort=True):
        n = len(g)
        M = float(g["M"].mean())
        out.append({"M": int(round(M)), "disordered": bool(dis), "n_runs": n,
                    "N": float(g["N"].mean()),
                    "N_err": float(g["N"].std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan,
                    "N_over_M": float(g["N"].mean() / M),
                    "mean_cluster_size": float(g["mean_cluster_size"].mean())
                    if "mean_cluster_size" in g else math.nan})
    return pd.DataFrame(out)


def gallery_runs(plan: Plan) -> list[dict]:
    """Fig. 2a-c: low Phi; high Phi; high Phi with less compression (M <= 613).

    At the paper's ``f_fr = 0.05`` (and at ``Phi = 8.5``) our packings break into single
    beads, which shows nothing; the gallery uses the sweeps' friction and ``Phi = 4``.
    """
    cases = [{**BASE, "phi": 2.0}, {**BASE, "phi": 4.0},
             {**BASE, "phi": 4.0, "delta_hat": 0.025}]
    return [{**c, "disk_radius": min(plan.disk_radius, GALLERY_DISK_RADIUS)} for c in cases]


def _gallery(plan: Plan, catalog: Path):
    """The gallery figure from the (finished) gallery runs in the catalog."""
    import dem

    from compare.figures import plot_gallery
    from compare.sweep import run_key

    runs = gallery_runs(plan)
    states = [catalog / run_key(_params(r)) / "state.npz" for r in runs]
    results = [dem.load_result(p) for p in states if p.is_file()]
    return plot_gallery(results, titles=[
        f"({'abc'[k]}) $\\Phi$={r.params.phi:g}, $\\hat\\delta$={r.params.delta_hat:g}, "
        f"$f_{{fr}}$={r.params.friction:g}\n$N_u$={r.N_u:.1f}, M={r.M}, "
        f"{r.n_clusters} clusters" for k, r in enumerate(results)])
