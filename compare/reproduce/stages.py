"""Stages 2-4 of ``reproduce``: the DEM runs, the collapse fits, the figures.

Each stage function writes its tables or figures into ``out``, adds their paths to
``res.files`` and returns what the next stages need and its one-line summary.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from compare.fit import collapse
from compare.law import FRAME_DEM_SIZES
from compare.reproduce._ui import bar, say
from compare.reproduce.plans import (Plan, finite_size_runs, fit_mask, gallery_runs,
                                     sweep_runs)
from compare.ensembles import ensemble, spread_table
from compare.tables import order_columns, read_table, with_dem_size, write_tables
from compare.window import exclusion_counts, exclusion_reasons, window_text


# ----------------------------------------------------------------------------- stage 2: DEM

def _matched_runs(exp: pd.DataFrame, plan: Plan) -> tuple[list[dict], list]:
    """DEM runs matched to each image, and the image index each belongs to.

    Each image gets its metadata's packing (:func:`compare.packings.packing_geometry`)
    as an ensemble: one run per matched seed (``plan.matched_seeds``, else
    ``plan.seeds``; one for the seedless perfect lattice), or ``plan.matched_draws``
    runs when more, run ``j`` at draw ``j`` of the uncertain inputs (nominal values
    without draws) and seed ``seeds[j % len]``. The sample
    images were made at DEM seeds 101-109 (one per image; seed 0 until session 23),
    outside every plan's seeds, so that the matched ensemble is independent of the
    imaged state.
    """
    from compare.matching import match_experiment, sample_matches
    from compare.packings import packing_geometry
    from compare.reproduce.plans import seeded

    mruns, owner = [], []
    for i, row in exp.iterrows():
        geometry = packing_geometry(row)
        seeds = (plan.matched_seeds or plan.seeds) if seeded(geometry) else (0,)
        n = max(plan.matched_draws, len(seeds))
        draws = (sample_matches(row, n, rng=1000 + i) if plan.matched_draws
                 else [match_experiment(row)] * n)
        for j, d in enumerate(draws):
            d = {k: v for k, v in d.items() if k not in ("H_eff", "draw")}
            mruns.append({**d, **geometry, "seed": seeds[j % len(seeds)],
                          "disk_radius": plan.matched_disk_radius})
            owner.append(i)
    return mruns, owner


def dem_stage(plan: Plan, exp: pd.DataFrame, out: Path, res, *, workers,
              progress) -> tuple[None, str]:
    """Every DEM run in one pool (matched, sweeps, finite size, gallery), the costliest
    first so that no core idles at the end of a stage; writes ``matched``,
    ``simulations`` and ``finite_size``."""
    mruns, owner = _matched_runs(exp, plan)
    tagged = sweep_runs(plan)
    fs = finite_size_runs(plan)
    gallery = gallery_runs(plan) if plan.gallery else []
    groups = [mruns, [p for _, p in tagged], fs, gallery]
    rows, dsum = _run([r for g in groups for r in g], out / "runs", workers=workers,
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
    frame = np.exp(np.nanmean(np.log(matched["N_image"] / matched["N_dem_frame"])))

    ok = head["N"].notna().to_numpy()
    srows = _merge_sweep_tags(head[ok], [t for (t, _), k in zip(tagged, ok) if k])
    # the single run's place in the fit window (N_u), for reading only: not a 'fitted'
    # mark, so that 'crackscale collapse simulations.csv' applies its own window to the
    # observable and the ensembles it fits, and its all-points fit sees every run
    srows["in_window"] = fit_mask(srows)
    res.files += write_tables(srows, out / "simulations")
    fsize = _finite_size_table(with_dem_size(tail[tail["N"].notna()], plan.dem_size))
    res.files += write_tables(fsize, out / "finite_size", schema=False)
    return None, (f"{dsum.total} DEM runs ({dsum.done} new, {dsum.skipped} reused, "
            f"{dsum.failed} failed): {len(mruns)} matched to the images (N_image/N_DEM "
            f"geometric mean {frame:.3g} in the image's frame, {ratio:.3g} against the bond "
            f"count N_u), {len(srows)} in the sweeps (M = "
            f"{int(srows['M'].min())}-{int(srows['M'].max())}, N_u "
            f"{srows['N'].min():.3g}-{srows['N'].max():.3g}), {len(fs)} finite-size")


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


def _merge_sweep_tags(rows: pd.DataFrame, tags: list[str]) -> pd.DataFrame:
    """One row per run; ``sweep`` lists every sweep the run belongs to, joined by '+'."""
    rows = rows.copy()
    rows["sweep"] = tags
    agg = rows.groupby("run", sort=False)["sweep"].agg(lambda s: "+".join(dict.fromkeys(s)))
    uniq = rows.drop_duplicates("run").copy()
    uniq["sweep"] = agg.loc[uniq["run"]].to_numpy()
    return uniq.reset_index(drop=True)


# ----------------------------------------------------------------------------- stage 3: collapse

def _fits(sim_fit_rows, exp_fit_rows, plan: Plan, *, progress, quiet,
          sim_all_rows) -> dict:
    """The collapse of the simulations in the fit window (first), then of every
    simulation row (the all-points fit), of all rows, the images, and the ordered and
    disordered simulations alone (skipped, with a line, when not fittable)."""
    kw = dict(n_boot=plan.n_boot, seed=0, dem_size=plan.dem_size)
    fits = {"simulations": collapse(sim_fit_rows, **kw)}
    dis = sim_fit_rows["disordered"].astype(bool)
    others = (("simulations_all_points", sim_all_rows),
              ("all", pd.concat([sim_fit_rows, exp_fit_rows], ignore_index=True)),
              ("images", exp_fit_rows), ("ordered", sim_fit_rows[~dis]),
              ("disordered", sim_fit_rows[dis]))
    for name, tab in bar(others, total=len(others), desc="collapse", enabled=progress,
                         unit="fit"):
        try:
            fits[name] = collapse(tab, **kw)
        except ValueError as exc:
            say(f"[collapse] {name}: not fitted ({exc})", quiet)
    return fits


def _collapse_table(fit_sim, sim_mean, exp_back) -> pd.DataFrame:
    """The fitted simulation rows, then those not fitted and the images, each with the
    collapse variable and residual about the simulations' fit."""
    table = fit_sim.table.copy()
    table["fit"] = "simulations"
    excluded = _with_fit(sim_mean[~sim_mean["fitted"]], fit_sim, tag="excluded")
    images = pd.concat([_with_fit(exp_back[exp_back["fitted"]], fit_sim, tag="images"),
                        _with_fit(exp_back[~exp_back["fitted"]], fit_sim,
                                  tag="images-excluded")], ignore_index=True)
    return order_columns(pd.concat([table, excluded, images], ignore_index=True))


def _sweep_slopes(sims: pd.DataFrame) -> dict:
    """Each one-at-a-time sweep's own exponent (None where it cannot be fitted)."""
    from compare.figures import sweep_rows
    from compare.regression import sweep_exponent

    slopes = {}
    for var in ("H_eff", "Phi", "delta_hat"):
        try:
            slopes[var] = sweep_exponent(sweep_rows(sims[sims["fitted"]], var), var)
        except ValueError:
            slopes[var] = None
    return slopes


def collapse_stage(plan: Plan, out: Path, res, *, progress, quiet):
    """Fit the tables as written; writes ``collapse_table`` and ``collapse.json``.

    Returns ``((sims, both, fit_sim), line)``: the simulations table, the table drawn
    in the collapse figure (seed means and images), the simulations' fit, and the
    stage line.
    """
    from compare._cliutil import to_jsonable, write_text_atomic

    # the simulations' N is the plan's observable (N_cells: the one the images measure);
    # N_u stays in its own column, drawn and reported beside it
    sims = with_dem_size(read_table(out / "simulations.csv"), plan.dem_size)
    sims["fitted"] = fit_mask(sims)  # single runs in the window: sweep slopes and figure
    exp_back = read_table(out / "experiments.csv")
    exp_back["fitted"] = fit_mask(exp_back)
    sim_mean = ensemble(sims)  # one row per seed ensemble (geometric means)
    reasons = exclusion_reasons(sim_mean)
    sim_mean["fitted"] = (reasons == "").to_numpy()
    sim_mean["excluded"] = reasons.to_numpy()  # why outside the fit window ("" inside)
    n_out = int((~sim_mean["fitted"]).sum())
    both = order_columns(pd.concat([sim_mean, exp_back], ignore_index=True))
    fallback = None
    try:
        fits = _fits(sim_mean[sim_mean["fitted"]], exp_back[exp_back["fitted"]], plan,
                     progress=progress, quiet=quiet, sim_all_rows=sim_mean)
    except ValueError as exc:
        # small packings (M ~ 100) leave too few clusters for the window: fit every
        # point rather than nothing, and say so in the report
        fallback = (f"too few simulation points in the fit window ({exc}); every point "
                    "fitted instead")
        say(f"[collapse] {fallback}", quiet)
        sim_mean["fitted"] = True
        fits = _fits(sim_mean, exp_back[exp_back["fitted"]], plan, progress=progress,
                     quiet=quiet, sim_all_rows=sim_mean)
    fit_sim = fits["simulations"]
    res.files += write_tables(_collapse_table(fit_sim, sim_mean, exp_back),
                              out / "collapse_table")
    res.fits = {k: f.to_dict() for k, f in fits.items()}
    res.fits["sweeps"] = _sweep_slopes(sims)
    res.fits["window"] = {"text": window_text(), "n_excluded": exclusion_counts(reasons),
                          "n_images_excluded": int((~exp_back["fitted"]).sum()),
                          "fallback": fallback}
    res.fits["spread"] = _spread(sim_mean, plan).to_dict(orient="records")
    write_text_atomic(out / "collapse.json", json.dumps(to_jsonable(res.fits), indent=1))
    res.files.append(out / "collapse.json")
    e = fit_sim.exponents
    if fallback:
        n_out = 0
    line = (f"simulations ({fit_sim.n_points} fitted, {n_out} excluded"
            f"{', window not applied' if fallback else ''}): "
            f"C = {fit_sim.C:.3g}, r2 = {fit_sim.r2:.3f}; free exponents "
            f"{e['delta_hat'].value:.2f}, {e['Phi'].value:.2f}, {e['H_eff'].value:.2f} "
            f"(theory {', '.join(f'{x.theory:.2f}' for x in e.values())})")
    return (sims, both, fit_sim), line


def _geometry_labels(rows: pd.DataFrame, plan: Plan) -> pd.Series:
    """Each row's geometry from ``plan.geometries`` (its Params fields as text), matched
    on ``params_json``; rows matching none are labelled by ``disordered``."""
    labels = [", ".join(f"{k}={v}" for k, v in g.items() if k != "seeded")
              for g in plan.geometries]

    def label(row) -> str:
        try:
            p = json.loads(row.get("params_json") or "{}")
        except (TypeError, ValueError):
            p = {}
        for g, lab in zip(plan.geometries, labels):
            if all(p.get(k, row.get(k)) == v for k, v in g.items() if k != "seeded"):
                return lab
        return f"disordered={bool(row.get('disordered', False))}"

    return rows.apply(label, axis=1) if len(rows) else pd.Series([], dtype=object)


def _spread(sim_mean: pd.DataFrame, plan: Plan) -> pd.DataFrame:
    """Single-run chaos against ensemble spread per geometry (:func:`spread_table`)."""
    return spread_table(sim_mean, by=_geometry_labels(sim_mean, plan))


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
    """Per image: N from the image against N_u (and N_crack, N_cells) of the matched DEM runs.

    ``N_dem_frame`` is the DEM's crack-length cluster size in the frame the image's
    ``N`` was read in (``N_frame``: crackvision's ``"cells"`` -> ``N_cells``,
    ``"solid"`` -> ``N_crack``; :data:`compare.law.FRAME_DEM_SIZES`), named in
    ``dem_frame_size``; NaN for another frame or runs without that observable.
    ``within_error_frame`` compares the image's ``N`` with it as ``within_error`` does
    with ``N_dem`` (``N_u``, the collapse's default DEM ``N``); ``within_2_error_frame``
    within twice the combined error bar.
    """
    def mean_of(g, col):
        return (float(pd.to_numeric(g[col], errors="coerce").mean())
                if len(g) and col in g else math.nan)

    rows = []
    for i, e in exp.iterrows():
        g = mrows[mrows["owner"] == i]
        n = len(g)
        n_dem = float(g["N"].mean()) if n else math.nan
        n_dem_err = float(g["N"].std(ddof=1)) if n > 1 else math.nan
        ni, ne = float(e["N"]), float(e["N_err"])
        frame = e.get("N_frame")
        frame_size = FRAME_DEM_SIZES.get(frame if isinstance(frame, str) else "")
        def agrees(dem_n, dem_err, k=1.0):
            comb = math.hypot(ne if math.isfinite(ne) else 0.0,
                              dem_err if math.isfinite(dem_err) else 0.0)
            return bool(comb > 0 and abs(ni - dem_n) <= k * comb)

        n_frame = mean_of(g, frame_size) if frame_size else math.nan
        n_frame_err = (float(pd.to_numeric(g[frame_size], errors="coerce").std(ddof=1))
                       if frame_size and n > 1 and frame_size in g else math.nan)
        rows.append({
            "image": e["image"], "bead_class": e.get("bead_class", ""),
            "packing": e.get("packing", "") if isinstance(e.get("packing"), str) else "",
            "Phi": e["Phi"],
            "delta_hat": e["delta_hat"], "H_eff": e["H_eff"], "N_image": ni,
            "N_image_err": ne, "N_dem": n_dem, "N_dem_err": n_dem_err, "n_runs": n,
            "M_dem": int(g["M"].iloc[0]) if n else 0, "ratio": ni / n_dem,
            "within_error": agrees(n_dem, n_dem_err),
            "truth_N_u": float(e.get("truth_N_u", math.nan)),
            # the DEM's crack-length cluster size (dem.crack_size), the one an image's N
            # estimates: separates the image analysis from the bond count's reading
            "N_dem_crack": mean_of(g, "N_crack"),
            "N_dem_cells": mean_of(g, "N_cells"),
            "dem_frame_size": frame_size or "",
            "N_dem_frame": n_frame, "N_dem_frame_err": n_frame_err,
            "within_error_frame": agrees(n_frame, n_frame_err),
            # standard uncertainties cover 68% at one combined error bar, 95% at two
            "within_2_error_frame": agrees(n_frame, n_frame_err, 2.0),
            # crack length measured in the image over the renderer's geometric truth:
            # isolates the image analysis from the N definitions
            "L_c_ratio": float(e.get("L_c_um", math.nan)) / float(e.get("truth_L_c_um",
                                                                         math.nan)),
            # the image's N over its own state's (a rendered image): the image analysis's
            # share of the disagreement, the rest being the DEM's run-to-run spread
            "N_truth_ratio": ni / float(e.get("truth_N_cells", math.nan)),
        })
    return pd.DataFrame(rows)


def _finite_size_table(rows: pd.DataFrame) -> pd.DataFrame:
    """Per packing size and geometry (a seed ensemble, :func:`compare.ensemble`): the
    geometric mean N over seeds (the plan's observable, already in ``N``), its standard
    error, N/M, and the bond count N_u beside it."""
    ens = ensemble(rows)
    out = []
    for _, e in ens.iterrows():
        M = float(e["M"])
        out.append({"M": int(round(M)), "disordered": bool(e["disordered"]),
                    "n_runs": int(e["n_seeds"]), "N": float(e["N"]),
                    "N_err": float(e["N_err"]) if pd.notna(e.get("N_err")) else math.nan,
                    "N_over_M": float(e["N"]) / M,
                    "N_u": float(e["N_u"]) if "N_u" in e else math.nan,
                    "mean_cluster_size": float(e["mean_cluster_size"])
                    if "mean_cluster_size" in e else math.nan})
    out = pd.DataFrame(out)
    return out.sort_values(["M", "disordered"], kind="stable").reset_index(drop=True) \
        if len(out) else out


# ----------------------------------------------------------------------------- stage 4: figures

def figures_stage(plan: Plan, out: Path, res, sims, both, fit_sim, *,
                  progress) -> tuple[None, str]:
    """Collapse, sweeps and (for plans with one) gallery figures, PNG and PDF."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from compare.figures import plot_collapse, plot_sweeps, save_figure

    jobs = [("collapse", lambda: plot_collapse(both, fit_sim).figure),
            ("sweeps", lambda: plot_sweeps(sims))]
    if plan.gallery:
        jobs.append(("gallery", lambda: _gallery(plan, out / "runs")))
    for name, make in bar(jobs, total=len(jobs), desc="figures", enabled=progress,
                          unit="fig"):
        fig = make()
        res.files += save_figure(fig, out / "figures" / f"{name}.png")
        plt.close(fig)
    return None, f"{sum(1 for f in res.files if f.suffix in ('.png', '.pdf'))} figure files"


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
