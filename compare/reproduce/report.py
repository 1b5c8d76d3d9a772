"""``report.md`` of :func:`compare.reproduce.reproduce`, written from the tables on disk.

Every number is formatted by :func:`_f` (4 significant digits), which the tests use to
find the tables' values in the report.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from compare.law import PAPER_C, PAPER_R2, c_definition
from compare.reproduce.plans import BASE
from compare.window import WINDOW_RULE, window_text
from compare.tables import read_table


def _f(x, digits=4) -> str:
    """Format a number as everywhere in the report (the tests parse with the same rule)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return f"{x:.{digits}g}"


def _frame_n(r) -> float:
    """The matched runs' crack-length N in the frame of the image's N (N_crack for old
    matched tables, which have no ``N_dem_frame``)."""
    if "N_dem_frame" not in r:
        return float(r.get("N_dem_crack", math.nan))
    return float(r["N_dem_frame"])


def _frame_name(r) -> str:
    if "dem_frame_size" not in r:
        return "(N_crack)"
    name = r["dem_frame_size"]
    return f"({name})" if isinstance(name, str) and name else "(no DEM twin)"


def _frame_names(matched) -> str:
    return ", ".join(sorted({_frame_name(r)[1:-1] for _, r in matched.iterrows()})) or "N_crack"


def _ci(ci) -> str:
    return f"[{_f(ci[0])}, {_f(ci[1])}]"


def render_report(out: Path, res) -> str:
    """``report.md`` from the fits and the tables written in ``out``."""
    fits = res.fits
    fs = fits["simulations"]
    matched = read_table_plain(out / "matched.csv")
    fsize = read_table_plain(out / "finite_size.csv")
    sims = read_table(out / "simulations.csv")
    L = [f"# crackscale reproduce — {res.plan.name} mode", "",
         f"Written by {sims['version'].iloc[0]} on "
         f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
         f"{len(sims)} sweep runs, disk radius {res.plan.disk_radius} "
         f"(M = {int(sims['M'].max())} ordered), {os.cpu_count()} cores. "
         "The micrographs in `compare/data/` are synthetic (rendered DEM states), not the "
         "paper's photographs.", "",
         "## Scaling law, fitted to the simulations", "",
         f"`{c_definition(fs.get('dem_size', 'N_u'))}`.", "",
         _model_line(res.plan), "",
         f"- C = **{_f(fs['C'])}**, {int(fs['level'] * 100)}% CI {_ci(fs['C_ci'])} "
         f"(paper: {PAPER_C}, with its own, unpublished definition of N — not comparable "
         "in value).",
         f"- Collapse quality r2 = **{_f(fs['r2'])}** over {fs['n_points']} points "
         f"(R² of ln N about the collapse line, theory exponents; paper: {PAPER_R2}, own "
         "definition). Common log-scatter tau = " + _f(fs["tau"]) + ".",
         *_noise_line(fs),
         *_closure_line(sims),
         f"- Fitted: the seed ensembles (`compare.ensemble`: N = geometric mean over "
         "seeds, error = standard error of mean ln N) in the fit window, "
         f"**{window_text()}** ({WINDOW_RULE}; numbers fixed before any result). "
         f"Not fitted: {int((~sims_mean_fitted(out)).sum())} simulation point(s) ("
         + _excluded_text(fits.get("window", {}).get("n_excluded", {}))
         + "); drawn hollow grey.",
         _all_points_line(fits.get("simulations_all_points")),
         *([f"- **Window not applied**: {fits['window']['fallback']}."]
           if fits.get("window", {}).get("fallback") else []), "",
         "| exponent | free fit | CI (bootstrap) | theory |", "|---|---|---|---|"]
    for name, e in fs["exponents"].items():
        ci = _ci(e["ci"]) if e["free"] else "held at theory"
        L.append(f"| {name} | {_f(e['value'])} | {ci} | {_f(e['theory'])} |")
    mf = fs["m_free"]
    L.append(f"| m (from the Phi exponent) | {_f(mf['value'])} | {_ci(mf['ci'])} | "
             f"{_f(fs['m'])} |")
    L += ["", "One-at-a-time sweeps (paper Fig. 2d–f; common slope, one intercept per "
          "series, analytic CI):", "", "| sweep | slope | CI | theory |", "|---|---|---|---|"]
    for var, s in fits["sweeps"].items():
        th = fs["theory"][var]
        if s is None:
            L.append(f"| {var} | n/a | n/a | {_f(th)} |")
        else:
            L.append(f"| {var} | {_f(s['value'])} | {_ci(s['ci'])} | {_f(th)} |")
    ct = read_table(out / "collapse_table.csv")
    n_img_out = int((ct["fit"] == "images-excluded").sum())
    for name, title in (("ordered", "Ordered packings alone"),
                        ("disordered", "Disordered packings alone"),
                        ("all", "Simulations and images together"), ("images", "Images alone")):
        f = fits.get(name)
        L += ["", f"## {title}", ""]
        if name == "disordered" and fs.get("dem_size", "N_u") == "N_u":
            L.append("Caution: `u = 3M - B` counts missing bonds against six neighbours, and "
                     "a disordered packing starts with far fewer (`3M - B` is about M before "
                     "any crack), so its `N_u` is capped near 12 whatever the cracking.")
        if n_img_out and name in ("all", "images"):
            L.append(f"{n_img_out} image(s) outside the fit window ({window_text()}; M: "
                     "beads in the imaged packing) are drawn but not fitted.")
        if f is None:
            L.append("Not fitted (too few rows or nothing varies).")
            continue
        L.append(f"C = {_f(f['C'])} {_ci(f['C_ci'])}, r2 = {_f(f['r2'])}, "
                 f"n = {f['n_points']}. Free exponents: " + ", ".join(
                     f"{k} {_f(e['value'])} {_ci(e['ci'])}" if e["free"] else
                     f"{k} held" for k, e in f["exponents"].items()) + ".")
    plan = res.plan
    L += ["", "## Images against matched DEM runs", "",
          "Each image's (Phi, delta_hat = delta_wet/R_wet, H_eff = H/F_fr) simulated at "
          f"disk radius {plan.matched_disk_radius} on the packing its metadata names "
          "(column `packing`: ordered = triangular lattice with 5% radius scatter, "
          "disordered = random jammed packing; disordered when not given), one run per "
          f"seed ({', '.join(str(k) for k in (plan.matched_seeds or plan.seeds))}; one "
          "for a perfect lattice)"
          + (f", at {plan.matched_draws} draws of the uncertain inputs"
             if plan.matched_draws else ", at the nominal values")
          + ". The DEM's ± is the spread (standard deviation) over those runs; an image "
          "agrees when |N image - N DEM| is within the root sum of squares of the two ±.",
          "",
          "| image | class | packing | H_eff | N image | ± | DEM N (image's frame) | ± | "
          "image / DEM | agrees | N DEM (N_u) | ± | image / N_u | L_c image/truth | "
          "N image/truth |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in matched.iterrows():
        packing = r.get("packing", "")
        packing = packing if isinstance(packing, str) and packing else "-"
        head = (f"| {r['image']} | {r['bead_class']} | {packing} | {_f(r['H_eff'])} | "
                f"{_f(r['N_image'])} | {_f(r['N_image_err'])} | ")
        own = _f(r.get("N_truth_ratio", math.nan))
        if not math.isfinite(r["N_dem"]):
            L.append(head + "n/a (run failed) | | | | | | | " + f"{_f(r['L_c_ratio'])} | {own} |")
            continue
        agrees = r.get("within_error_frame")
        L.append(head + f"{_f(_frame_n(r))} {_frame_name(r)} | "
                 f"{_f(r.get('N_dem_frame_err', math.nan))} | "
                 f"{_f(r['N_image'] / _frame_n(r))} | "
                 f"{'yes' if agrees is True or agrees == 1 else 'no'} | "
                 f"{_f(r['N_dem'])} | {_f(r['N_dem_err'])} | {_f(r['ratio'])} | "
                 f"{_f(r['L_c_ratio'])} | {own} |")
    fin = matched["ratio"].to_numpy(float)
    gm = float(np.exp(np.mean(np.log(fin[np.isfinite(fin)])))) if np.isfinite(fin).any() \
        else math.nan
    lc = matched["L_c_ratio"].to_numpy(float)
    lc = lc[np.isfinite(lc)]
    own = pd.to_numeric(matched.get("N_truth_ratio", pd.Series(dtype=float)),
                        errors="coerce").to_numpy(float)
    own = own[np.isfinite(own)]
    crack = np.array([r["N_image"] / _frame_n(r) for _, r in matched.iterrows()], float)
    crack = crack[np.isfinite(crack) & (crack > 0)]
    gm_crack = float(np.exp(np.mean(np.log(crack)))) if crack.size else math.nan
    # Lead with the observable the collapse uses (the crack length in the image's
    # frame); the bond count N_u, the paper's own count, follows.
    agree = (f"; {int(matched['within_error_frame'].sum())} of {len(matched)} agree within "
             "the combined error bar" if "within_error_frame" in matched else "")
    if "within_2_error_frame" in matched:
        # Standard uncertainties cover 68% and 95%: what a loop with exact error bars
        # would give, so that a count can be read against chance.
        agree += (f" ({int(matched['within_2_error_frame'].sum())} within twice it; exact "
                  f"standard uncertainties would give about {0.68 * len(matched):.1f} and "
                  f"{0.95 * len(matched):.1f})")
    L += ["", f"Geometric-mean ratio N_image/N_DEM against the DEM's crack-length N in the "
          f"image's frame ({_frame_names(matched)}, the collapse's observable): "
          f"{_f(gm_crack)}{agree}. Against the bond count N_u (column N DEM): {_f(gm)}; "
          f"{int(matched['within_error'].sum())} of {len(matched)} agree."
          + (f" Crack length measured in the images over the renderer's geometric truth: "
             f"{_f(float(lc.min()))} to {_f(float(lc.max()))}." if lc.size else "")
          + (f" N read in the images over their own states' N_cells (column N image/truth; "
             f"the image analysis's share of a disagreement, the rest is the DEM's "
             f"run-to-run spread): {_f(float(own.min()))} to {_f(float(own.max()))}."
             if own.size else ""), "",
          f"## Finite-size check (base point Phi = {BASE['phi']:g}, delta_hat = "
          f"{BASE['delta_hat']:g}, f_fr = {BASE['friction']:g})", "",
          f"| M | disordered | runs | N ({fs.get('dem_size', 'N_u')}) | ± | N/M | N_u |",
          "|---|---|---|---|---|---|---|"]
    for _, r in fsize.iterrows():
        L.append(f"| {int(r['M'])} | {bool(r['disordered'])} | {int(r['n_runs'])} | "
                 f"{_f(r['N'])} | {_f(r['N_err'])} | {_f(r['N_over_M'])} | "
                 f"{_f(r.get('N_u', math.nan))} |")
    L += ["", "## Single-run chaos against ensemble spread", "",
          "Per geometry, over the sweep points run at two or more seeds: the median sd of "
          "ln N across seeds (how far one run strays) and the median standard error of "
          "the ensemble mean of ln N (sd/sqrt(n)).", "",
          "| geometry | ensembles | seeds | sd ln N (one run) | SE of mean ln N |",
          "|---|---|---|---|---|"]
    spread = fits.get("spread") or []
    for r in spread:
        L.append(f"| {r['geometry']} | {r['ensembles']} | {_f(r['seeds'])} | "
                 f"{_f(r['sd_log'])} | {_f(r['se_log'])} |")
    if not spread:
        L.append("| (no geometry run at two or more seeds in this mode) | | | | |")
    if res.failed:
        L += ["", f"**{res.failed} DEM run(s) failed** and are left out; their errors are "
              "in `runs/<key>/error.json`."]
    L += ["", "## Wall times", "", "| stage | s | summary |", "|---|---|---|"]
    for s in res.stages:
        L.append(f"| {s.name} | {s.wall_s:.1f} | {s.line} |")
    L.append(f"| total | {res.wall_s:.1f} | |")
    L += ["", "## Files", "",
          "`experiments.csv`, `matched.csv`, `simulations.csv`, `finite_size.csv`, "
          "`collapse_table.csv` (each also `.parquet`), `collapse.json`, "
          "`figures/{collapse,sweeps,gallery}.{png,pdf}`, `runs/` (the DEM run catalog).",
          ""]
    return "\n".join(L)


def _excluded_text(counts: dict) -> str:
    names = {"all_bonds_broken": "every bond broken", "too_few_clusters":
             "fewer clusters than the window's least", "too_small": "N below the least"}
    return ", ".join(f"{names.get(k, k)}: {v}" for k, v in counts.items()) or "none"


def _closure_line(sims) -> list[str]:
    """How many sweep runs cracked into closed clusters, the premise of the paper's law
    (benchmarks/results/fidelity.md section 6)."""
    need = {"n_clusters", "N_cells", "M"}
    if not need <= set(sims.columns) or sims.empty:
        return []
    from compare.window import K_MIN
    from dem.crack_size import CLOSED_PER_CELL, clusters_per_cell

    per_cell = clusters_per_cell(sims["n_clusters"], sims["N_cells"], sims["M"])
    # Below K_MIN clusters the packing's own outline dominates the network (one
    # uncracked cluster reads as closed); such runs are near onset and not counted.
    judged = (sims["n_clusters"] >= K_MIN).to_numpy()
    closed = judged & (per_cell >= CLOSED_PER_CELL)
    top = sims["N_cells"].to_numpy(float)[closed].max() if closed.any() else float("nan")
    return [f"- Crack networks closed into clusters (clusters per network cell "
            f"`n_clusters N_cells / M` >= {CLOSED_PER_CELL:g}; 1 where cracks outline "
            "every cluster, near 0 where they end inside a packing that holds together): "
            f"{int(closed.sum())} of the {int(judged.sum())} sweep runs with at least "
            f"{K_MIN:g} clusters"
            + (f", all at N_cells <= {_f(top)}" if closed.any() else "")
            + ". The law's Griffith balance assumes closed clusters; the model obeys "
            "the theory's exponents where they close, and for packings with quenched "
            "disorder they close only below about 10 beads "
            "(benchmarks/results/fidelity.md, section 6)."]


def _noise_line(fit: dict) -> list[str]:
    """How much of the collapse's misfit is sampling (the seeds' standard errors) and
    how much is the law's: the r2 that infinitely many seeds could reach."""
    share = fit.get("noise_share")
    if share is None or share != share:
        return []
    if share >= 1.0:
        return ["- The points' stated errors (ensemble sampling) are as large as the "
                "whole residual: the law fits within sampling."]
    from compare.fit import r2_without_noise

    ceiling = r2_without_noise(fit["r2"], share)
    return [f"- Of the residual sum of squares, {100 * share:.1f}% is the points' stated "
            "errors (ensemble sampling); the rest is the law's misfit. With every "
            f"ensemble error at zero, r2 would be at most {_f(ceiling)}."]


def _all_points_line(f) -> str:
    if f is None:
        return "- Fit over every simulation point (window off): not fittable."
    return (f"- Fit over every simulation point (window off): C = {_f(f['C'])}, r2 = "
            f"{_f(f['r2'])}, n = {f['n_points']}; free exponents " + ", ".join(
                f"{k} {_f(e['value'])}" if e["free"] else f"{k} held"
                for k, e in f["exponents"].items()) + ".")


def sims_mean_fitted(out: Path) -> pd.Series:
    """``fitted`` flags of the simulation points of the collapse table."""
    ct = read_table(Path(out) / "collapse_table.csv")
    return ct.loc[ct["source"] == "simulation", "fit"] == "simulations"


def read_table_plain(path) -> pd.DataFrame:
    """Read a CSV that is not a run table (matched, finite-size)."""
    return pd.read_csv(path)


def _model_line(plan) -> str:
    """The model choices behind the simulations, in one paragraph."""
    import dataclasses

    import dem

    d = {f.name: f.default for f in dataclasses.fields(dem.Params)
         if f.default is not dataclasses.MISSING}
    geoms = "; ".join(", ".join(f"{k}={v}" for k, v in g.items() if k != "seeded")
                      for g in plan.geometries)
    return (f"- Model choices: packings {geoms} (each at seeds "
            f"{', '.join(map(str, plan.seeds))}; benchmarks/results/disorder.md); break "
            f"criterion {d['criterion']}, friction {d['friction_scaling']} while drying, "
            f"m = {d['m']:g}, events {d['events']}, drying schedule {d['schedule']} "
            "(benchmarks/results/fidelity.md compares the alternatives). Simulation N: "
            f"{plan.dem_size if plan.dem_size != 'auto' else 'N_cells (auto)'}, the crack "
            "length read in the cell frame, as the images' N; N_u (bond count) in the "
            "tables beside it.")
