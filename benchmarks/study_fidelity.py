"""Model-choice study: the scaling law's free exponents and ``C`` against each model choice.

Issue 11, point 4. Every choice is judged on ensembles (seeds), through one fixed
procedure stated here before any result was looked at:

- **Runs.** For each model configuration (:data:`CONFIGS`: a reference model and one
  change at a time), one-at-a-time sweeps of ``Phi``, ``delta_hat`` and ``H_eff = 1/f_fr``
  around :data:`CENTRE` (:data:`SWEEPS`), each point at every seed of :data:`SEEDS`.
- **Ensemble.** Each point's ``N`` is the geometric mean over seeds (mean of ``ln N``),
  its error the standard error of that mean.
- **Window** (fixed beforehand): a point is fitted when ``N_MIN <= N <= M / K_MIN``,
  ``N_MIN = 4`` beads (below, the bead sets the size: fragmentation) and ``K_MIN = 10``
  clusters (above ``M/10`` the packing's size sets it: crack onset, finite size). The
  fit is reported with and without the excluded points.
- **Fit.** ``compare.collapse`` (free exponents with bootstrap intervals, 95%).
- **Pass criteria** (the issue's): pooled ordered + disordered ``r2 >= 0.95``; every free
  exponent within ±0.15 of theory; disordered over ordered ``N`` within 20% at the centre.

Every run's observables are cached (``results/fidelity_runs.jsonl``): rerunning adds only
missing runs, so the study can be stopped and resumed.

    python benchmarks/study_fidelity.py --workers 2            # M ~ 1500, all configs
    python benchmarks/study_fidelity.py --beads 3259 --configs reference "random jammed"
    # large packings, one sweep (fidelity_phi_series.md: the exponent against M)
    python benchmarks/study_fidelity.py --beads 99943 --configs reference --sweep phi \
        --values 1.5 3 4 --seeds 1
"""

from __future__ import annotations

import argparse
import json
import math
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import pandas as pd

import _report
from study_observables import measure

CACHE = _report.RESULTS / "fidelity_runs.jsonl"
CENTRE = dict(phi=2.0, delta_hat=0.1, friction=0.0125)
SWEEPS = {"phi": (1.5, 3.0, 4.0, 6.0), "delta_hat": (0.05, 0.2, 0.4),
          "friction": (0.05, 0.025, 0.00625)}
SEEDS = (1, 2, 3)
from compare.window import K_MIN, N_MIN, in_window  # the one window rule
from dem.crack_size import CLOSED_PER_CELL, clusters_per_cell
#: Observables fitted: the bond count, the crack length in the solid and in the cell
#: frame (``N_cells = 2 sqrt(3) M A_outline / L_eff**2``, dem.crack_size; cached as
#: ``N_outline``), and the number-mean cluster size ``M/K``.
OBSERVABLES = ("N_u", "N_crack", "N_cells", "M_over_K")

#: name -> (what it changes, Params overrides). "reference" is the model the others
#: change one thing of.
CONFIGS = {
    "reference": ("lattice, radii ±5%", dict(disordered=False, lattice_polydispersity=0.05)),
    "perfect lattice": ("no quenched disorder", dict(disordered=False)),
    "random jammed": ("random packing, bonded at jamming", dict(disordered=True)),
    "random pendular": ("random packing, capillary-compressed",
                        dict(disordered=True, preparation="pendular")),
    "max_tension": ("break at delta < delta_eq/3",
                    dict(disordered=False, lattice_polydispersity=0.05,
                         criterion="max_tension")),
    "friction ∝ R": ("friction_scaling radius",
                     dict(disordered=False, lattice_polydispersity=0.05,
                          friction_scaling="radius")),
    "random jammed, friction ∝ R": ("random packing, friction_scaling radius",
                                    dict(disordered=True, friction_scaling="radius")),
    "m = 3/2": ("stiffening exponent 3/2",
                dict(disordered=False, lattice_polydispersity=0.05, m=1.5)),
}


def points():
    out = [dict(CENTRE)]
    for key, vals in SWEEPS.items():
        out += [{**CENTRE, key: v} for v in vals]
    return out


def runs(config: str, beads: int, *, sweep: str | None = None, seeds=None, values=None,
         centre=None):
    """The runs of one configuration: every point (or, with ``sweep``, the centre and
    that sweep's points only, or its ``values``) at every seed (``seeds`` overrides
    :data:`SEEDS`). ``centre`` (with ``sweep`` only) replaces fields of
    :data:`CENTRE`: the same sweep around another point."""
    over = CONFIGS[config][1]
    seeded = over.get("disordered") or over.get("lattice_polydispersity", 0) > 0 \
        or over.get("site_jitter", 0) > 0
    seeds = (tuple(seeds) if seeds else SEEDS) if seeded else (0,)
    if sweep is None:
        if centre:
            raise ValueError("a centre other than CENTRE needs a sweep")
        pts = points()
    else:
        c = {**CENTRE, **(centre or {})}
        pts = [c] + [{**c, sweep: v} for v in (values or SWEEPS[sweep]) if v != c[sweep]]
    return [{**p, **over, "beads": beads, "seed": s} for p in pts for s in seeds]


def _key(p: dict) -> str:
    return json.dumps({k: p[k] for k in sorted(p) if k != "config"}, sort_keys=True)


def load() -> dict:
    if not CACHE.exists():
        return {}
    out = {}
    for line in CACHE.read_text(encoding="utf-8").splitlines():
        if line.strip():
            row = json.loads(line)
            out[row["key"]] = row
    return out


def _one(params):
    os.environ.setdefault("MPLBACKEND", "Agg")
    return params, measure(params)


def run_all(todo, workers: int):
    """Run the missing runs, appending each result to the cache as it finishes."""
    from tqdm import tqdm

    with ProcessPoolExecutor(max_workers=workers) as pool:
        futs = [pool.submit(_one, p) for p in todo]
        for f in tqdm(as_completed(futs), total=len(futs), desc="runs"):
            params, row = f.result()
            row = {**row, "key": _key(params)}
            with open(CACHE, "a", encoding="utf-8") as fh:
                fh.write(json.dumps(row) + "\n")


def ensemble_table(rows: list[dict], observable: str) -> pd.DataFrame:
    """One row per sweep point: geometric-mean ``N`` over seeds and its log error."""
    df = pd.DataFrame(rows)
    df["M_over_K"] = df["M"] / df["n_clusters"]
    df["N_cells"] = df["N_outline"]
    out = []
    for (phi, dh, fr), g in df.groupby(["phi", "delta_hat", "friction"], sort=True):
        ln = np.log(g[observable].to_numpy(float))
        n = len(ln)
        se = float(ln.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
        N = float(np.exp(ln.mean()))
        out.append({"Phi": phi, "delta_hat": dh, "H_eff": 1.0 / fr, "N": N,
                    "N_err": N * se if n > 1 else math.nan, "sd_log": float(ln.std(ddof=1))
                    if n > 1 else math.nan, "n_seeds": n, "M": float(g["M"].mean()),
                    "source": "simulation"})
    t = pd.DataFrame(out)
    t["in_window"] = in_window(t)
    return t


def fit(table: pd.DataFrame, *, window: bool = True, n_boot: int = 1000):
    from compare import collapse

    t = table[table["in_window"]] if window else table
    if len(t) < 5:
        return None
    return collapse(t.drop(columns=["in_window"]).reset_index(drop=True), n_boot=n_boot)


def _fmt_exp(e):
    if not e.free:
        return "held"
    return f"{e.value:.2f} [{e.ci[0]:.2f}, {e.ci[1]:.2f}]"


def _rows_of(all_rows, name, beads):
    want = runs(name, beads)
    rows = [all_rows[_key(p)] for p in want if _key(p) in all_rows]
    return rows if len(rows) == len(want) else None


def _fit_row(label, obs, t):
    fw, fa = fit(t), fit(t, window=False, n_boot=0)
    free = [f"{fa.exponents[v].value:.2f}" for v in VARIABLES] if fa else ["-"] * 3
    if fw is None:
        return (label, obs, f"{int(t['in_window'].sum())}/{len(t)}", "-", "-", "-", "-", "-",
                *free), None
    return (label, obs, f"{len(fw.table)}/{len(t)}", round(fw.r2, 3), round(fw.C, 3),
            *(_fmt_exp(fw.exponents[v]) for v in VARIABLES), *free), fw


VARIABLES = ("delta_hat", "Phi", "H_eff")
POOLS = {"reference + random jammed": ("reference", "random jammed"),
         "friction ∝ R: lattice ±5% + random jammed": ("friction ∝ R",
                                                       "random jammed, friction ∝ R"),
         "perfect lattice + random jammed": ("perfect lattice", "random jammed")}


def report(all_rows: dict, configs, beads, observables=OBSERVABLES):
    """Markdown tables of the study and the windowed fits (for the figure)."""
    head = ("config", "observable", "points fitted", "r2", "C", *VARIABLES,
            "all points: delta_hat", "Phi", "H_eff")
    body, fits = [], {}
    have = {c: _rows_of(all_rows, c, beads) for c in configs}
    for name in configs:
        if have[name] is None:
            continue
        for obs in observables:
            row, fw = _fit_row(name, obs, ensemble_table(have[name], obs))
            body.append(row)
            fits[(name, obs)] = fw
    pooled = []
    for label, members in POOLS.items():
        if not all(have.get(c) for c in members):
            continue
        for obs in observables:
            t = pd.concat([ensemble_table(have[c], obs) for c in members], ignore_index=True)
            pooled.append(_fit_row(label, obs, t)[0])
    centre = []
    ref = have.get("reference")
    for name in configs:
        if have[name] is None:
            continue
        r = [x for x in have[name] if all(x[k] == v for k, v in CENTRE.items())]
        cells = [name, len(r)]
        for obs in observables:
            v = np.array([_value(x, obs) for x in r])
            ln = np.log(v)
            g = float(np.exp(ln.mean()))
            if ref:
                rr = [x for x in ref if all(x[k] == v_ for k, v_ in CENTRE.items())]
                vr = np.array([_value(x, obs) for x in rr])
                ratio = g / float(np.exp(np.log(vr).mean()))
            else:
                ratio = math.nan
            sd = float(ln.std(ddof=1)) if len(ln) > 1 else math.nan
            cells += [f"{g:.3g} (sd_ln {sd:.2f}, x{ratio:.2f})"]
        coord = np.mean([x.get("coordination_initial", math.nan) for x in r])
        cells.append(f"{coord:.2f}")
        centre.append(tuple(cells))
    text = [
        f"M ~ {beads} beads; seeds {SEEDS} (the perfect lattice runs once); centre "
        f"{CENTRE}; sweeps {SWEEPS}.",
        f"Fit window (stated before the runs): {N_MIN:g} <= N <= M/{K_MIN:g}, on each "
        "point's ensemble mean; exponents are free fits with 95% bootstrap intervals; "
        "'all points' is the same fit without the window. Theory: delta_hat 0.667, "
        "Phi -1.722 (m = 9/4; -1.222 for m = 3/2), H_eff 1.333.",
        "", "## Fits per model configuration", "", _report.table(head, body), "",
        "## Pooled fits (two geometries on one line)", "",
        _report.table(head, pooled) if pooled else "(not all runs present)", "",
        "## The centre point: ensemble N (geometric mean over seeds), single-run spread "
        "(sd of ln N across seeds) and the ratio to the reference model", "",
        _report.table(("config", "runs", *observables, "coordination"), centre),
    ]
    return "\n".join(text), fits


def _value(row, obs):
    if obs == "M_over_K":
        return row["M"] / row["n_clusters"]
    return row["N_outline" if obs == "N_cells" else obs]


def plot(fits, configs, observables=("N_u", "N_cells"), path=None):
    """Exponent against model choice, with intervals, for two observables."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    theory = {"delta_hat": 2 / 3, "Phi": -(2 * 2.25 / 3 + 2 / 9), "H_eff": 4 / 3}
    fig, axes = plt.subplots(1, 3, figsize=(12, 4), sharey=False)
    names = [c for c in configs if any(fits.get((c, o)) for o in observables)]
    for ax, var in zip(axes, VARIABLES):
        for k, obs in enumerate(observables):
            xs, ys, lo, hi = [], [], [], []
            for i, c in enumerate(names):
                f = fits.get((c, obs))
                if f is None or not f.exponents[var].free:
                    continue
                e = f.exponents[var]
                xs.append(i + (k - 0.5) * 0.25)
                ys.append(e.value)
                lo.append(e.value - e.ci[0])
                hi.append(e.ci[1] - e.value)
            ax.errorbar(xs, ys, yerr=[lo, hi], fmt="o", capsize=3, label=obs)
        ax.axhline(theory[var], color="k", lw=0.8, ls="--", label="theory (m = 9/4)")
        ax.axhspan(theory[var] - 0.15, theory[var] + 0.15, color="0.9", zorder=0)
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels(names, rotation=45, ha="right", fontsize=8)
        ax.set_title(f"{var} exponent")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
    plt.close(fig)


def finite_size_report() -> str:
    """The same fits on study_observables.py's runs at M = 3259 (perfect lattice, one run
    per point; random jammed, seeds 1 and 2; its sweeps: Phi 1.25-6, delta_hat
    0.025-0.4, f_fr 0.05-0.00625), for the change from M ~ 1500."""
    from study_observables import CACHE as OBS_CACHE

    rows = [json.loads(x) for x in OBS_CACHE.read_text(encoding="utf-8").splitlines()
            if x.strip()]
    head = ("packing", "observable", "points fitted", "r2", "C", *VARIABLES,
            "all points: delta_hat", "Phi", "H_eff")
    body = []
    tabs = {}
    for label, dis in (("perfect lattice", False), ("random jammed", True)):
        for obs in OBSERVABLES[:3]:
            t = ensemble_table([r for r in rows if r["disordered"] == dis], obs)
            tabs[(label, obs)] = t
            body.append(_fit_row(label, obs, t)[0])
    for obs in OBSERVABLES[:3]:
        t = pd.concat([tabs[("perfect lattice", obs)], tabs[("random jammed", obs)]],
                      ignore_index=True)
        body.append(_fit_row("pooled", obs, t)[0])
    return ("Runs of `study_observables.py` (M = 3259; perfect lattice one run per point, "
            "random jammed seeds 1 and 2), fitted as above (window 4 <= N <= M/10).\n\n"
            + _report.table(head, body))


def _slope(x, y):
    """Least-squares slope of ``y`` on ``x`` and its standard error (nan below 3 points)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 2:
        return math.nan, math.nan
    xc = x - x.mean()
    b = float((xc * (y - y.mean())).sum() / (xc * xc).sum())
    if len(x) < 3:
        return b, math.nan
    res = y - y.mean() - b * xc
    return b, float(math.sqrt((res * res).sum() / (len(x) - 2) / (xc * xc).sum()))


#: The swept Params field -> the law's variable (H_eff = 1 / f_fr).
_SWEPT = {"phi": "Phi", "delta_hat": "delta_hat", "friction": "H_eff"}


def _series_by_size(all_rows: dict, config: str, sweep: str, observable: str, centre=None):
    """Per packing size with at least three of the sweep's points cached: its ensemble
    table (sorted by the swept variable) and its clusters per network cell by value."""
    var = _SWEPT[sweep]
    tabs, separation = {}, {}
    for beads in sorted({r["beads"] for r in all_rows.values()}):
        want = runs(config, beads, sweep=sweep, seeds=(1, 2, 3, 4, 5, 6, 7, 8),
                    values=_cached_values(all_rows, sweep, centre), centre=centre)
        rows = [all_rows[_key(p)] for p in want if _key(p) in all_rows]
        if len({(r["phi"], r["delta_hat"], r["friction"]) for r in rows}) < 3:
            continue  # fewer than three points give no exponent with an error
        tabs[beads] = ensemble_table(rows, observable).sort_values(var)
        separation[beads] = _per_cell_by_value(rows, sweep)
    return tabs, separation


def _per_cell_by_value(rows, sweep: str) -> dict:
    """Mean over seeds of the clusters per network cell (`dem.crack_size.clusters_per_cell`), by
    the swept variable's value (``H_eff = 1/f_fr`` for the friction sweep), rounded to 12
    digits as a key."""
    by = {}
    for r in rows:
        v = r[sweep] if sweep != "friction" else 1.0 / r[sweep]
        by.setdefault(round(v, 12), []).append(
            float(clusters_per_cell(r["n_clusters"], r["N_outline"], r["M"])))
    return {v: float(np.mean(x)) for v, x in by.items()}


def _fmt_slope(b, e, n):
    if e == e:
        return f"{b:.2f} ± {e:.2f} ({n} points)"
    return f"{b:.2f} ({n} points)" if b == b else "-"


def _cached_values(all_rows: dict, sweep: str, centre) -> tuple:
    """Every value of ``sweep`` in the cache with the other two variables at the centre
    (any configuration: the caller keeps only the runs of its own). The series is then
    whatever was run there, not only :data:`SWEEPS`."""
    c = {**CENTRE, **(centre or {})}
    others = [k for k in CENTRE if k != sweep]
    vals = {r[sweep] for r in all_rows.values() if all(r.get(k) == c[k] for k in others)}
    return tuple(sorted(vals)) or SWEEPS[sweep]


def series_report(all_rows: dict, config: str, sweep: str, observable: str = "N_cells",
                  centre=None) -> str:
    """One sweep's ensemble ``N`` at every packing size in the cache, and its exponent
    (slope of ln N on ln of the swept variable) over the points that lie in the window
    at every size, over each size's own window points, and over all points.

    The finite-size question of issue 11: does the exponent move with ``M``? Every
    size with at least three of the sweep's points cached enters, each point with the
    seeds it has (at least one). Two more tables give the local exponent between
    neighbouring points (the law is a power law only where it is constant) and the
    clusters per cell of the crack network."""
    var = _SWEPT[sweep]
    around = {**CENTRE, **(centre or {})}
    tabs, separation = _series_by_size(all_rows, config, sweep, observable, centre)
    if not tabs:
        return "(no size has three points of the sweep)"
    sizes = [int(t["M"].iloc[0]) for t in tabs.values()]
    values = sorted(set().union(*(set(t[var]) for t in tabs.values())))
    body, common = [], []
    for v in values:
        cells, inside = [f"{v:g}"], True
        for t in tabs.values():
            hit = t[np.isclose(t[var], v)]
            if hit.empty:
                cells.append("not run")
                inside = False
                continue
            r = hit.iloc[0]
            sd = f", sd_ln {r['sd_log']:.3f}" if r["n_seeds"] > 1 else ""
            cells.append(f"{r['N']:.3g} ({int(r['n_seeds'])}{sd})"
                         + ("" if r["in_window"] else " *"))
            inside &= bool(r["in_window"])
        body.append((*cells, "yes" if inside else "no"))
        if inside:
            common.append(v)
    fits, local = [], []
    for m, t in zip(sizes, tabs.values()):
        x, lx = t[var].to_numpy(float), np.log(t[var].to_numpy(float))
        ly = np.log(t["N"].to_numpy(float))
        own = t["in_window"].to_numpy(bool)
        fits.append((m, int(t["n_seeds"].min()),
                     *(_fmt_slope(*_slope(lx[k], ly[k]), int(k.sum()))
                       for k in (np.isin(x, common), own, np.ones_like(own)))))
        by = dict(zip(np.round(x, 12), t["N"]))
        pairs = [(by.get(round(a, 12)), by.get(round(b, 12)), a, b)
                 for a, b in zip(values, values[1:])]
        local.append((m, *(f"{math.log(nb / na) / math.log(b / a):.2f}" if na and nb else "-"
                           for na, nb, a, b in pairs)))
    closed = [(m, *(f"{separation[b].get(round(v, 12), math.nan):.2f}" for v in values))
              for m, b in zip(sizes, tabs)]
    return "\n\n".join([
        f"Configuration `{config}` ({CONFIGS[config][0]}), observable `{observable}`, "
        f"the `{sweep}` sweep around {around}; ensemble N is the geometric mean over "
        "the seeds run; * marks a point outside the window (4 <= N <= M/10). "
        f"Exponent: least-squares slope of ln N on ln {var} with its standard error "
        f"(other variables at the centre, so this is the law's {var} exponent alone).",
        _report.table((var, *(f"M = {m} (seeds)" for m in sizes),
                       "in the window at every M"), body),
        _report.table(("M", "seeds per point",
                       f"{var} exponent, common window points ({len(common)})",
                       f"{var} exponent, own window points", "all points"), fits),
        f"Local exponent between neighbouring points, d ln N / d ln {var}:",
        _report.table(("M", *(f"{a:g} to {b:g}" for a, b in zip(values, values[1:]))),
                      local),
        "Clusters per cell of the crack network (`n_clusters N_cells / M`, mean over "
        "seeds): 1 where the cracks close into the clusters' outlines, near 0 where they "
        "end inside a packing that holds together:",
        _report.table(("M", *(f"{v:g}" for v in values)), closed),
    ])


#: The closure test (fidelity.md section 6, stated before its runs): the centres whose
#: sweeps it reads (a sweep of the variable a centre moves is the default centre's own),
#: and its thresholds on the clusters per network cell at a step's two ends.
CLOSURE_CENTRES = ({}, {"phi": 3.0}, {"phi": 4.0})
CLOSED, OPEN = CLOSED_PER_CELL, 0.2
#: The prediction: a closed step's local exponent within CLOSE_MARGIN of the theory's
#: (within the issue's 0.15 is the stronger pass); an open one's departs by more than
#: OPEN_DEPARTURE.
CLOSE_MARGIN, STRONG_MARGIN, OPEN_DEPARTURE = 0.4, 0.15, 0.3
THEORY = {"delta_hat": 2 / 3, "Phi": -(2 * 2.25 / 3 + 2 / 9), "H_eff": 4 / 3}


def closure_steps(all_rows: dict, configs, beads: int) -> pd.DataFrame:
    """Every step between neighbouring points of every cached sweep at ``beads``.

    For each configuration, centre of :data:`CLOSURE_CENTRES` and sweep: the ensemble
    ``N_cells`` at both ends (geometric mean over the seeds cached), the local exponent
    ``d ln N / d ln x`` against the theory's, the clusters per network cell at both ends
    (mean over seeds), the step's class (``closed``: both ends >= :data:`CLOSED`;
    ``open``: either end < :data:`OPEN`; else ``between``) and the prediction's verdict.
    """
    out = []
    for config in configs:
        for centre in CLOSURE_CENTRES:
            for sweep in SWEEPS:
                if sweep in centre:
                    continue
                var = _SWEPT[sweep]
                want = runs(config, beads, sweep=sweep, seeds=(1, 2, 3, 4, 5, 6, 7, 8),
                            values=_cached_values(all_rows, sweep, centre), centre=centre)
                rows = [all_rows[_key(p)] for p in want if _key(p) in all_rows]
                if len({r[sweep] for r in rows}) < 2:
                    continue
                t = ensemble_table(rows, "N_cells").sort_values(var).reset_index(drop=True)
                per_cell = _per_cell_by_value(rows, sweep)
                for a, b in zip(t.itertuples(), t.iloc[1:].itertuples()):
                    xa, xb = getattr(a, var), getattr(b, var)
                    ca, cb = per_cell[round(xa, 12)], per_cell[round(xb, 12)]
                    local = math.log(b.N / a.N) / math.log(xb / xa)
                    dev = local - THEORY[var]
                    kind = ("closed" if min(ca, cb) >= CLOSED else
                            "open" if min(ca, cb) < OPEN else "between")
                    if kind == "closed":
                        verdict = ("pass (within 0.15)" if abs(dev) <= STRONG_MARGIN else
                                   "pass" if abs(dev) <= CLOSE_MARGIN else "fail")
                    elif kind == "open":
                        verdict = "pass" if abs(dev) > OPEN_DEPARTURE else "fail"
                    else:
                        verdict = "no prediction"
                    out.append({"config": config, "centre Phi": centre.get("phi", CENTRE["phi"]),
                                "variable": var, "from": xa, "to": xb, "N from": a.N,
                                "N to": b.N, "both in window": bool(a.in_window and b.in_window),
                                "clusters/cell from": ca, "clusters/cell to": cb,
                                "local exponent": local, "theory": THEORY[var],
                                "deviation": dev, "class": kind, "verdict": verdict})
    return pd.DataFrame(out)


def closure_report(steps: pd.DataFrame, beads: int, png=None) -> str:
    """The closure test's table, its tally per class and (with ``png``) the figure of
    each step's deviation from the theory against its clusters per cell."""
    if steps.empty:
        return "(no sweep with two cached points)"
    body = [(r["config"], f"{r['centre Phi']:g}", r["variable"], f"{r['from']:g} to {r['to']:g}",
             f"{r['N from']:.3g} to {r['N to']:.3g}" + ("" if r["both in window"] else " *"),
             f"{r['clusters/cell from']:.2f} to {r['clusters/cell to']:.2f}",
             f"{r['local exponent']:.2f}", f"{r['theory']:.2f}", f"{r['deviation']:+.2f}",
             r["class"], r["verdict"]) for r in steps.to_dict("records")]
    tally = []
    # The centre's own sweeps were looked at before the test was stated; the runs
    # around the other centres are the test's (fidelity.md section 6).
    seen = np.isclose(steps["centre Phi"], CENTRE["phi"])
    for label, part in (("the test (new centres)", steps[~seen]),
                        (f"seen before (centre Phi {CENTRE['phi']:g})", steps[seen])):
        for kind in ("closed", "between", "open"):
            k = part[part["class"] == kind]
            if k.empty:
                continue
            dev = k["deviation"].abs()
            tally.append((label, kind, len(k), f"{dev.min():.2f}-{dev.max():.2f}",
                          int(k["verdict"].str.startswith("pass").sum()),
                          int((k["verdict"] == "pass (within 0.15)").sum()),
                          int((k["verdict"] == "fail").sum()),
                          int((~k["both in window"]).sum())))
    if png is not None:
        _closure_figure(steps, png)
    return "\n\n".join([
        f"M ~ {beads}; every step between neighbouring points of the cached sweeps around "
        f"the centres {[{**CENTRE, **c} for c in CLOSURE_CENTRES]}. N is `N_cells`, the "
        "geometric mean over seeds; * marks a step with an end outside the window "
        f"(4 <= N <= M/10). Clusters per cell (`n_clusters N_cells / M`): 1 where the "
        "cracks close into the clusters' outlines, near 0 where they end inside a packing "
        f"that holds together. A step is closed when both ends are >= {CLOSED}, open when "
        f"either is < {OPEN}. Prediction (stated before the runs): closed steps within "
        f"{CLOSE_MARGIN} of the theory (within {STRONG_MARGIN}: the stronger pass), open "
        f"ones off by more than {OPEN_DEPARTURE}.",
        _report.table(("steps", "class", "steps", "|deviation| range", "pass", "within 0.15",
                       "fail", "with an end outside the window"), tally),
        _report.table(("config", "centre Phi", "variable", "step", "N", "clusters/cell",
                       "local exponent", "theory", "deviation", "class", "verdict"), body),
    ] + ([f"Figure: `{Path(png).name}` (each step's deviation from the theory against "
          "the fewer clusters per cell of its two ends)."] if png is not None else []))


#: Bin edges of ``N_cells`` [beads] for :func:`closure_against_n`.
N_BINS = (0, 4, 6, 8, 10, 15, 20, 30, 50, 100, math.inf)


def closure_against_n(all_rows: dict) -> str:
    """Clusters per network cell against ``N_cells``, over every cached run (every
    configuration, point, seed and size): does closure depend on the cluster size alone?"""
    rows = list(all_rows.values())
    n = np.array([r["N_outline"] for r in rows], float)
    per_cell = clusters_per_cell([r["n_clusters"] for r in rows], n, [r["M"] for r in rows])
    body = []
    for a, b in zip(N_BINS, N_BINS[1:]):
        k = (n >= a) & (n < b)
        if k.any():
            q = np.quantile(per_cell[k], [0.1, 0.5, 0.9])
            body.append((f"{a:g}-{b:g}", int(k.sum()), f"{q[1]:.2f}",
                         f"{q[0]:.2f}-{q[2]:.2f}", f"{(per_cell[k] >= CLOSED).mean():.2f}"))
    few = np.array([r["n_clusters"] < K_MIN for r in rows])
    return ("Clusters per network cell against `N_cells`, over all "
            f"{len(rows)} cached runs (every configuration, sweep point, seed and size). "
            f"{int(few.sum())} of them have fewer than {K_MIN:g} clusters, where the "
            "packing's outline can make a network look closed; "
            f"{int((few & (per_cell >= CLOSED)).sum())} of those read as closed.\n\n"
            + _report.table(("N_cells [beads]", "runs", "median clusters/cell",
                             "10-90% range", f"share closed (>= {CLOSED})"), body))


def _closure_figure(steps, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.5, 4.2))
    colours = {"Phi": "C0", "delta_hat": "C1", "H_eff": "C2"}
    markers = {"Phi": "o", "delta_hat": "s", "H_eff": "^"}
    for config in dict.fromkeys(steps["config"]):
        for var in colours:
            k = steps[(steps["variable"] == var) & (steps["config"] == config)]
            if k.empty:
                continue
            x = np.minimum(k["clusters/cell from"], k["clusters/cell to"])
            # reference filled, random packings hollow, any other configuration grey-edged
            face = (colours[var] if config == "reference" else
                    "none" if config.startswith("random") else "0.85")
            ax.scatter(x, k["deviation"], marker=markers[var], facecolors=face,
                       edgecolors=colours[var], label=f"{var}, {config}")
    ax.axhspan(-CLOSE_MARGIN, CLOSE_MARGIN, color="0.92", zorder=0)
    ax.axhspan(-STRONG_MARGIN, STRONG_MARGIN, color="0.82", zorder=0)
    ax.axvline(CLOSED, color="k", lw=0.8, ls="--")
    ax.axvline(OPEN, color="k", lw=0.8, ls=":")
    ax.set_xlabel("clusters per network cell (the fewer of the step's two ends)")
    ax.set_ylabel("local exponent - theory")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _parse_centre(ap, items) -> dict:
    """``["phi=3", ...]`` -> ``{"phi": 3.0}``, fields of :data:`CENTRE` only."""
    out = {}
    for item in items:
        key, sep, val = item.partition("=")
        if not sep or key not in CENTRE:
            ap.error(f"--centre takes FIELD=VALUE with FIELD one of {tuple(CENTRE)}: {item!r}")
        try:
            out[key] = float(val)
        except ValueError:
            ap.error(f"--centre {key}: not a number: {val!r}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--beads", type=int, default=1500)
    ap.add_argument("--configs", nargs="*", default=list(CONFIGS))
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--sweep", choices=tuple(SWEEPS),
                    help="run only the centre and this sweep (large packings); the "
                         "report is then the sweep's exponent against M "
                         "(fidelity_<sweep>_series.md)")
    ap.add_argument("--values", type=float, nargs="*",
                    help="with --sweep: only these values of the swept variable")
    ap.add_argument("--centre", nargs="*", default=[], metavar="FIELD=VALUE",
                    help="with --sweep: run the sweep around this point instead of "
                         f"{CENTRE} (e.g. phi=3); the report is then "
                         "fidelity_<sweep>_series_at_<field><value>.md")
    ap.add_argument("--seeds", type=int, nargs="*",
                    help=f"seeds of the seeded configurations (default {SEEDS})")
    ap.add_argument("--closure", action="store_true",
                    help="write fidelity_closure.md (and .png) from the cache: every "
                         "sweep step's local exponent against its clusters per cell")
    ap.add_argument("--finite-size", action="store_true",
                    help="write fidelity_M3259_observables.md from study_observables.py's runs")
    args = ap.parse_args(argv)
    centre = _parse_centre(ap, args.centre)
    if centre and not args.sweep:
        ap.error("--centre needs --sweep")
    if args.closure:
        png = _report.RESULTS / "fidelity_closure.png"
        _report.write("fidelity_closure", "Where the model's cracks close, is the law the "
                      "theory's? (closure test)",
                      closure_report(closure_steps(load(), args.configs, args.beads),
                                     args.beads, png=png)
                      + "\n\n" + closure_against_n(load()))
        return
    if args.finite_size:
        _report.write("fidelity_M3259_observables", "Model-choice fits at M = 3259 (finite size)",
                      finite_size_report())
        return
    done = load()
    todo = [p for c in args.configs
            for p in runs(c, args.beads, sweep=args.sweep, seeds=args.seeds,
                          values=args.values, centre=centre)
            if _key(p) not in done]
    todo = list({_key(p): p for p in todo}.values())
    print(f"{len(todo)} runs to do, {len(done)} cached", flush=True)
    if todo and not args.report_only:
        run_all(todo, args.workers)
    if args.sweep:
        text = "\n\n".join(series_report(load(), c, args.sweep, centre=centre)
                           for c in args.configs)
        at = "".join(f"_at_{k}{v:g}" for k, v in centre.items())
        where = f" around {centre}" if centre else ""
        _report.write(f"fidelity_{args.sweep}_series{at}",
                      f"The {args.sweep} sweep{where}: its exponent against the packing "
                      "size", text)
        return
    text, fits = report(load(), args.configs, args.beads)
    png = _report.RESULTS / f"fidelity_M{args.beads}_exponents.png"
    plot(fits, args.configs, path=png)
    _report.write(f"fidelity_M{args.beads}", f"Model-choice study at M ~ {args.beads}",
                  text + f"\n\nFigure: `{png.name}` (exponent against model choice, "
                  "95% intervals; grey band: theory ± 0.15).")


if __name__ == "__main__":
    main()
