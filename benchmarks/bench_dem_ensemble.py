"""Ensemble check of an engine change: mean broken bonds, N_u and N_cells over seeds.

Runs ``dem.simulate`` over disordered seeds at a few sizes (with ``--ordered``, over
the fidelity issue's ordered ensemble instead: the lattice with 5% radius scatter) and
writes one JSON line per run to ``--out``; ``--compare A.jsonl B.jsonl`` prints the
table of means with their standard errors for two such files (e.g. today's engine,
imported from an exported tree with ``PYTHONPATH``, against the current one), with the
z-score of the difference of the means and the paired z-score (the mean of the
seed-by-seed differences over its standard error, the sharper test when the two
engines run the same packings). Used by ``benchmarks/results/dem_scale.md``.

    PYTHONPATH=/tmp/base python benchmarks/bench_dem_ensemble.py --out base.jsonl
    python benchmarks/bench_dem_ensemble.py --out new.jsonl
    python benchmarks/bench_dem_ensemble.py --compare base.jsonl new.jsonl

An option of one engine is compared the same way, ``--param rebuild_momentum=keep``
setting a ``dem.Params`` field in every run.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from _report import param_overrides

# (M, seeds): Phi=2, delta_hat=0.1, f_fr=0.01, disordered polydispersity 0.1.
CASES = ((600, 12), (2000, 8), (10_000, 3))
PHYSICS = dict(phi=2.0, delta_hat=0.1, friction=0.01, disordered=True)
ORDERED = dict(phi=2.0, delta_hat=0.1, friction=0.01, disordered=False,
               lattice_polydispersity=0.05)


def run_all(out, cases=CASES, physics=PHYSICS, **simulate_kw):
    import dem

    with open(out, "a", encoding="utf-8") as fh:
        for m, seeds in cases:
            for seed in range(seeds):
                t0 = time.perf_counter()
                r = dem.simulate(dem.Params(beads=m, seed=seed, **physics), **simulate_kw)
                s = r.summary()
                row = {"M": m, "seed": seed, "broken": int(len(r.events)), "u": s["u"],
                       "N_u": s["N_u"], "N_cells": s["N_cells"],
                       "bead_updates": int(r.stats["bead_updates"]),
                       "wall_s": time.perf_counter() - t0,
                       "max_residual": float(r.stats["max_residual"]),
                       "unconverged": int(r.stats["unconverged"])}
                fh.write(json.dumps(row) + "\n")
                fh.flush()
                print(row, flush=True)


def _load(path):
    rows = [json.loads(line) for line in open(path, encoding="utf-8") if line.strip()]
    return rows


def _mean_se(v):
    v = np.asarray(v, dtype=float)
    se = v.std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else float("nan")
    return v.mean(), se


def compare(a_path, b_path, labels=("today", "new")):
    """Markdown table: per M, mean +- s.e. of broken bonds, N_u and N_cells in both, the
    z-score of the difference of the means and the paired z-score."""
    a, b = _load(a_path), _load(b_path)
    keys = [k for k in ("broken", "N_u", "N_cells") if all(k in r for r in a + b)]
    head = ["M", "seeds"]
    for k in keys:
        head += [f"{k} ({labels[0]})", f"{k} ({labels[1]})", "z", "paired z"]
    head.append("seeds with equal broken count and u")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for m in sorted({r["M"] for r in a}):
        ra = {r["seed"]: r for r in a if r["M"] == m}
        rb = {r["seed"]: r for r in b if r["M"] == m}
        seeds = sorted(set(ra) & set(rb))
        if not seeds:
            continue
        cells = [str(m), str(len(seeds))]
        for key in keys:
            va = [ra[s][key] for s in seeds]
            vb = [rb[s][key] for s in seeds]
            ma, sa = _mean_se(va)
            mb, sb = _mean_se(vb)
            z = (mb - ma) / math.sqrt(sa ** 2 + sb ** 2) if sa + sb > 0 else 0.0
            md, sd = _mean_se(np.subtract(vb, va))
            zp = md / sd if sd > 0 else 0.0
            cells += [f"{ma:.4g} ± {sa:.2g}", f"{mb:.4g} ± {sb:.2g}", f"{z:+.2f}",
                      f"{zp:+.2f}"]
        same = sum(ra[s]["broken"] == rb[s]["broken"] and ra[s]["u"] == rb[s]["u"]
                   for s in seeds)
        cells.append(f"{same}/{len(seeds)}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="append one JSON line per run here")
    ap.add_argument("--compare", nargs=2, metavar=("A", "B"))
    ap.add_argument("--max-beads", type=int, default=10_000)
    ap.add_argument("--cases", nargs="+", metavar="M:SEEDS",
                    help="bead counts and seed counts instead of the default "
                         "600:12 2000:8 10000:3 (e.g. 36295:3 100000:2)")
    ap.add_argument("--relaxation", default=None, help="simulate(relaxation=...)")
    ap.add_argument("--param", action="append", default=[], metavar="FIELD=VALUE",
                    help="set a dem.Params field (a string, number or true/false) in "
                         "every run; repeatable")
    ap.add_argument("--ordered", action="store_true",
                    help="the ordered ensemble (lattice, 5%% radius scatter) instead")
    args = ap.parse_args()
    if args.compare:
        print(compare(*args.compare))
        return
    kw = {} if args.relaxation is None else {"relaxation": args.relaxation}
    physics = {**(ORDERED if args.ordered else PHYSICS), **param_overrides(args.param)}
    cases = ([tuple(int(v) for v in c.split(":")) for c in args.cases] if args.cases
             else [c for c in CASES if c[0] <= args.max_beads])
    run_all(args.out, cases, physics, **kw)



if __name__ == "__main__":
    main()
