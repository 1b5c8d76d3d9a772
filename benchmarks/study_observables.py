"""Why the bond count ``N_u`` and the crack-length ``N_crack`` part ways on the same runs.

On a triangular lattice the two would agree if every missing bond were a crack of one
bead radius per bond and if the clusters tiled the area the formula uses. Their ratio
splits exactly into three factors, each measured on the run's final state:

    N_crack / N_u = (A_solid / A_outline) * (A_outline / (2 sqrt 3 M rbar**2)) * (u / u_crack)**2

- ``A_solid / A_outline``: the solid-area frame. ``N_crack`` divides the solid area
  (outline less the cracks' bead-free area) among the clusters, but the crack network
  tessellates the whole outline: where cracks are wide the solid frame counts fewer
  beads per cell than the cells hold.
- ``A_outline / (2 sqrt 3 M rbar**2)``: area per bead in dry radii against the close-
  packed cell (> 1 when friction holds shrunken beads at their wet spacing).
- ``(u / u_crack)**2``: missing bonds against crack length in dry radii. Hairline breaks
  (broken bonds whose beads still touch or nearly, invisible in any image) raise ``u``
  but not the crack length.

Alongside: the direct cluster count ``M / K`` and the outline-frame size
``N_outline = 2 sqrt(3) M A_outline / L_eff**2`` (cells of the network, beads counted
exactly). Runs are cached in ``results/observables_runs.jsonl``; rerunning only adds
missing ones.

    python benchmarks/study_observables.py            # ~5-10 min on one core
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import _report

CACHE = _report.RESULTS / "observables_runs.jsonl"
BASE = dict(phi=2.0, delta_hat=0.1, friction=0.0125)
SWEEPS = {"phi": (1.25, 1.5, 2.0, 3.0, 4.0, 6.0),
          "delta_hat": (0.025, 0.05, 0.2, 0.4),
          "friction": (0.05, 0.025, 0.00625)}
#: gap below which a broken bond counts as a hairline [mean dry radii]: the crack rule's
#: narrowest visible gap (dem.crack_size.CRACK_RULE["min_crack_gap"]).
HAIRLINE_GAP = 0.1


def cases(beads):
    out = []
    geoms = [dict(disordered=False, seed=0), dict(disordered=True, seed=1),
             dict(disordered=True, seed=2)]
    points = [dict(BASE)] + [{**BASE, k: v} for k, vals in SWEEPS.items() for v in vals
                             if v != BASE[k]]
    for p in points:
        for g in geoms:
            out.append({**p, **g, "beads": beads})
    return out


def measure(params: dict) -> dict:
    import dem
    from dem.crack_size import crack_network

    t0 = time.perf_counter()
    r = dem.simulate(dem.Params(**params))
    wall = time.perf_counter() - t0
    s = r.summary()
    geo = crack_network(r.positions, r.radii, r.labels, r.bonds, r.intact)
    obs = r.crack_observables()
    rbar = float(r.radii.mean())
    broken = r.bonds[~r.intact]
    i, j = broken[:, 0], broken[:, 1]
    gap = np.hypot(*(r.positions[i] - r.positions[j]).T) - r.radii[i] - r.radii[j]
    a_out = float(geo["packing_area"])
    M = r.M
    return {**params, "M": M, "u": s["u"], "broken": int(len(broken)),
            "hairline": int(np.sum(gap < HAIRLINE_GAP * rbar)),
            "N_u": s["N_u"], "N_crack": s["N_crack"], "n_clusters": s["n_clusters"],
            "mean_cluster_size": s["mean_cluster_size"], "L_eff": obs["L_eff"],
            "u_crack": obs["u_crack"], "A_solid": obs["solid_area"], "A_outline": a_out,
            "rbar": rbar, "N_outline": 2 * math.sqrt(3) * M * a_out / obs["L_eff"] ** 2,
            "coordination_initial": s.get("coordination_initial", math.nan),
            "packing_fraction_initial": s.get("packing_fraction_initial", math.nan),
            "wall_s": wall}


def load():
    if not CACHE.exists():
        return {}
    rows = [json.loads(x) for x in CACHE.read_text().splitlines() if x.strip()]
    return {_key(r): r for r in rows}


def _key(p):
    return tuple(p[k] for k in ("phi", "delta_hat", "friction", "disordered", "seed", "beads"))


def run(beads):
    done = load()
    todo = [c for c in cases(beads) if _key(c) not in done]
    print(f"{len(todo)} runs to do ({len(done)} cached)", flush=True)
    for c in todo:
        row = measure(c)
        with open(CACHE, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(row) + "\n")
        print({k: row[k] for k in ("phi", "delta_hat", "friction", "disordered", "seed",
                                  "N_u", "N_crack", "N_outline", "n_clusters", "wall_s")},
              flush=True)
    return [r for r in load().values() if r["beads"] == beads]


def report(rows, beads):
    head = ("geometry", "Phi", "delta_hat", "f_fr", "K", "N_u", "N_crack", "M/K",
            "N_outline", "N_crack/N_u", "solid frame", "cell area", "(u/u_crack)^2",
            "hairline/broken")
    body = []
    for r in sorted(rows, key=lambda r: (r["disordered"], r["friction"], r["delta_hat"],
                                         r["phi"], r["seed"])):
        f_solid = r["A_solid"] / r["A_outline"]
        f_cell = r["A_outline"] / (2 * math.sqrt(3) * r["M"] * r["rbar"] ** 2)
        f_len = (r["u"] / r["u_crack"]) ** 2
        geom = f"disordered s{r['seed']}" if r["disordered"] else "lattice"
        body.append((geom, r["phi"], r["delta_hat"], r["friction"], r["n_clusters"],
                     r["N_u"], r["N_crack"], r["M"] / r["n_clusters"], r["N_outline"],
                     r["N_crack"] / r["N_u"], f_solid, f_cell, f_len,
                     r["hairline"] / max(r["broken"], 1)))
    text = [f"M = {beads} requested (ordered: nearest lattice disk). Base point {BASE};",
            "one-at-a-time sweeps. `K` clusters of the intact-bond graph; `M/K` the",
            "number-mean cluster size. The three factor columns multiply to",
            "`N_crack/N_u` exactly (module docstring). Hairline: broken bonds whose gap",
            f"is below {HAIRLINE_GAP} mean dry radii.", "",
            _report.table(head, body)]
    return "\n".join(text)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--beads", type=int, default=3259)
    args = ap.parse_args(argv)
    rows = run(args.beads)
    _report.write("observables", "N_u against N_crack: the factors that part them",
                  report(rows, args.beads))


if __name__ == "__main__":
    main()
