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

    python benchmarks/study_fidelity.py --workers 2            # M ~ 3259, all configs
    python benchmarks/study_fidelity.py --beads 10000 --configs reference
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
SWEEPS = {"phi": (1.5, 3.0, 4.0, 6.0), "delta_hat": (0.025, 0.05, 0.2, 0.4),
          "friction": (0.05, 0.025, 0.00625)}
SEEDS = (1, 2, 3)
N_MIN, K_MIN = 4.0, 10.0
OBSERVABLES = ("N_u", "N_crack", "N_outline", "M_over_K")

#: name -> (what it changes, Params overrides). "reference" is the model the others
#: change one thing of.
CONFIGS = {
    "reference": ("lattice, radii ±5%", dict(disordered=False, lattice_polydispersity=0.05)),
    "perfect lattice": ("no quenched disorder", dict(disordered=False)),
    "radii ±2%": ("lattice radii ±2%", dict(disordered=False, lattice_polydispersity=0.02)),
    "radii ±10%": ("lattice radii ±10%", dict(disordered=False, lattice_polydispersity=0.10)),
    "random jammed": ("random packing, bonded at jamming", dict(disordered=True)),
    "random pendular": ("random packing, capillary-compressed",
                        dict(disordered=True, preparation="pendular")),
    "max_tension": ("break at delta < delta_eq/3",
                    dict(disordered=False, lattice_polydispersity=0.05,
                         criterion="max_tension")),
    "friction ∝ R": ("friction_scaling radius",
                     dict(disordered=False, lattice_polydispersity=0.05,
                          friction_scaling="radius")),
    "m = 3/2": ("stiffening exponent 3/2",
                dict(disordered=False, lattice_polydispersity=0.05, m=1.5)),
}


def points():
    out = [dict(CENTRE)]
    for key, vals in SWEEPS.items():
        out += [{**CENTRE, key: v} for v in vals]
    return out


def runs(config: str, beads: int):
    over = CONFIGS[config][1]
    seeded = over.get("disordered") or over.get("lattice_polydispersity", 0) > 0 \
        or over.get("site_jitter", 0) > 0
    seeds = SEEDS if seeded else (0,)
    return [{**p, **over, "beads": beads, "seed": s} for p in points() for s in seeds]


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
    t["in_window"] = (t["N"] >= N_MIN) & (t["N"] <= t["M"] / K_MIN)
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


def report(all_rows: dict, configs, beads, observables=OBSERVABLES):
    lines = []
    head = ("config", "observable", "points fitted", "r2", "C", "delta_hat", "Phi", "H_eff",
            "all points: delta_hat", "Phi", "H_eff")
    body = []
    fits = {}
    for name in configs:
        rows = [all_rows[_key(p)] for p in runs(name, beads) if _key(p) in all_rows]
        if len(rows) < len(runs(name, beads)):
            continue
        for obs in observables:
            t = ensemble_table(rows, obs)
            fw, fa = fit(t), fit(t, window=False, n_boot=0)
            fits[(name, obs)] = (t, fw, fa)
            if fw is None:
                body.append((name, obs, int(t["in_window"].sum()), "-", "-", "-", "-", "-",
                             *(f"{fa.exponents[v].value:.2f}" for v in
                               ("delta_hat", "Phi", "H_eff"))))
                continue
            body.append((name, obs, f"{len(fw.table)}/{len(t)}", round(fw.r2, 3),
                         round(fw.C, 3), *(_fmt_exp(fw.exponents[v]) for v in
                                           ("delta_hat", "Phi", "H_eff")),
                         *(f"{fa.exponents[v].value:.2f}" for v in
                           ("delta_hat", "Phi", "H_eff"))))
    lines.append(_report.table(head, body))
    return "\n".join(lines), fits


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--beads", type=int, default=3259)
    ap.add_argument("--configs", nargs="*", default=list(CONFIGS))
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--report-only", action="store_true")
    args = ap.parse_args(argv)
    done = load()
    todo = [p for c in args.configs for p in runs(c, args.beads) if _key(p) not in done]
    todo = list({_key(p): p for p in todo}.values())
    print(f"{len(todo)} runs to do, {len(done)} cached", flush=True)
    if todo and not args.report_only:
        run_all(todo, args.workers)
    text, _ = report(load(), args.configs, args.beads)
    _report.write(f"fidelity_M{args.beads}", f"Model-choice study at M ~ {args.beads}", text)


if __name__ == "__main__":
    main()
