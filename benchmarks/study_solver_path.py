"""Does the solver's momentum set how a large perfect lattice cracks? (issue 12)

Session 17 found that carrying the solver's momentum across neighbour-list rebuilds
(``Params.rebuild_momentum="keep"``) breaks 9-12 % more bonds than the default on the
perfect lattice at 10^5-10^6 beads, and read it as one run's knife edge between
symmetric crack paths. This study tests that reading. It runs the issue's case
(ordered disks, ``Phi`` 2, ``delta_hat`` 0.1, ``f_fr`` 0.01) with the lattice sites
moved by ``site_jitter`` 1e-9 spacings, a different tiny perturbation per seed, under
these solver variants:

- ``restart``: the default. A rebuild of the neighbour list restarts FISTA's momentum
  from rest; a bead that moves more than half the list's skin (0.3 R_wet) triggers one.
- ``restart-skin0.6``, ``restart-skin1.2``, ``restart-skin0.15``: the same with another
  skin, so rebuilds (and the restarts) come less or more often. The skin is not a
  parameter of the model: the study patches the engine's ``Contacts`` constructor.
- ``keep``, ``keep-skin0.6``: the momentum carried across rebuilds (a rebuild then
  changes the iterates only through the refreshed per-bead steps), at two skins.
- ``proximal``: plain proximal gradient (``solver="proximal"``), no momentum at all:
  the overdamped path of beads sliding against friction, the physical one for beads
  without inertia, and the reference every fast solver approximates.

If the seeds of one variant scatter as widely as the variants differ, the difference
is the knife edge; if each variant's seeds agree and the variants do not, the crack
statistics of the perfect lattice depend on the solver's momentum, i.e. on an
implementation detail. ``--packing scatter`` runs the same on the lattice whose bead
radii scatter by 5 % (``lattice_polydispersity`` 0.05, one radius draw per seed), the
fidelity study's ordered packing, and ``--packing random`` on the random jammed
packing, for comparison.

Each run is a subprocess on 2 threads; its record is appended to
``results/solver_path_runs.jsonl`` (finished (variant, M, seed) triples are skipped),
and the table is written to ``results/solver_path.md``.

    python benchmarks/study_solver_path.py --beads 36295 --seeds 0 1 \
        --variants restart keep proximal
    python benchmarks/study_solver_path.py --report
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _report import table, write  # noqa: E402

RUNS = HERE / "results" / "solver_path_runs.jsonl"
PHYSICS = dict(phi=2.0, delta_hat=0.1, friction=0.01)
JITTER = 1e-9
SCATTER = 0.05
VARIANTS = {  # name -> (Params overrides, neighbour-list skin [R_wet] or None)
    "restart": ({}, None),
    "restart-skin0.15": ({}, 0.15),
    "restart-skin0.6": ({}, 0.6),
    "restart-skin1.2": ({}, 1.2),
    "keep": ({"rebuild_momentum": "keep"}, None),
    "keep-skin0.6": ({"rebuild_momentum": "keep"}, 0.6),
    "proximal": ({"solver": "proximal"}, None),
}

_CHILD = r"""
import functools, json, sys, time
import dem, dem.drying, dem.relax
kw = json.loads(sys.argv[1])
if kw["skin"] is not None:
    dem.drying.Contacts = functools.partial(dem.relax.Contacts, skin=kw["skin"])
phys = {**kw["physics"], **kw["options"]}
dem.simulate(dem.Params(disk_radius=2, **phys), threads=2)  # load the kernels
p = dem.Params(beads=kw["beads"], seed=kw["seed"], **kw["packing"], **phys)
t0, c0 = time.perf_counter(), time.process_time()
r = dem.simulate(p, threads=2)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
s = r.summary()
print(json.dumps({"M": s["M"], "wall_s": wall, "cpu_s": cpu, "events": s["events"], "u": s["u"],
                  "N_u": s["N_u"], "N_crack": s["N_crack"], "N_cells": s["N_cells"],
                  "iterations": s["iterations"], "bead_updates": r.stats["bead_updates"],
                  "max_residual": r.stats["max_residual"],
                  "unconverged": r.stats["unconverged"]}))
"""


def load():
    if not RUNS.is_file():
        return []
    return [json.loads(line) for line in RUNS.read_text().splitlines() if line.strip()]


PACKINGS = {  # name -> (label in the records, dem.Params fields; each seed draws its own)
    "jitter": (f"jitter {JITTER:g}", {"site_jitter": JITTER}),  # perfect lattice, sites moved
    "scatter": (f"scatter {SCATTER:g}", {"lattice_polydispersity": SCATTER}),  # 5 % radii
    "random": ("random", {"disordered": True}),  # the random jammed packing
}


def run(variant, beads, seed, packing="jitter"):
    """One run in a subprocess; its record is appended to RUNS and returned."""
    options, skin = VARIANTS[variant]
    name, fields = PACKINGS[packing]
    arg = json.dumps({"beads": beads, "seed": seed, "packing": fields, "skin": skin,
                      "physics": PHYSICS, "options": options})
    out = subprocess.run([sys.executable, "-c", _CHILD, arg], check=True,
                         capture_output=True, text=True, cwd=str(HERE.parent)).stdout
    rec = json.loads(out.strip().splitlines()[-1])
    rec.update(variant=variant, beads=beads, seed=seed, packing=name,
               date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
               load_end=os.getloadavg()[0])
    RUNS.parent.mkdir(exist_ok=True)
    with open(RUNS, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(rec) + "\n")
    print(json.dumps(rec), flush=True)
    return rec


def _spread(values, fmt):
    if len(values) == 1:
        return fmt(values[0])
    return f"{fmt(statistics.mean(values))} ({fmt(min(values))} to {fmt(max(values))})"


def report(records):
    """The table: per packing, size and variant, the seeds' broken bonds (``events``),
    ``N`` and wall time, and the broken bonds against the default's and the overdamped
    path's."""
    groups = {}
    for r in records:
        groups.setdefault((r["packing"], r["M"], r["variant"]), []).append(r)
    rows = []
    for pk, m in sorted({k[:2] for k in groups}):
        mean = {v: statistics.mean(r["events"] for r in groups[(pk, m, v)])
                for v in ("restart", "proximal") if (pk, m, v) in groups}
        base = {r["seed"]: r["events"] for r in groups.get((pk, m, "restart"), [])}
        for v in VARIANTS:
            rs = sorted(groups.get((pk, m, v), []), key=lambda r: r["seed"])
            if not rs:
                continue
            broken = [r["events"] for r in rs]
            mean_b = statistics.mean(broken)
            paired = [r["events"] / base[r["seed"]] - 1 for r in rs
                      if r["seed"] in base and v != "restart"]
            rows.append((
                pk, m, v, len(rs), _spread(broken, lambda x: f"{x:,.0f}"),
                f"{100 * (max(broken) - min(broken)) / mean_b:.1f}%" if len(rs) > 1 else "-",
                *(f"{100 * (mean_b / mean[b] - 1):+.1f}%" if b in mean else "-"
                  for b in ("restart", "proximal")),
                _spread([100 * d for d in paired], lambda x: f"{x:+.1f}%") if paired else "-",
                _spread([r["N_crack"] for r in rs], lambda x: f"{x:.3g}"),
                _spread([r["N_u"] for r in rs], lambda x: f"{x:.3g}"),
                _spread([r["wall_s"] for r in rs], lambda x: f"{x:.0f}"),
                sum(r["unconverged"] for r in rs)))
    hdr = ("packing", "M", "variant", "seeds", "broken bonds: mean (range)",
           "seed spread", "vs restart", "vs proximal", "paired vs restart", "N_crack",
           "N_u",
           "wall [s], 2 threads", "unconverged")
    return table(hdr, rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--beads", type=int, nargs="+", default=[36295],
                    help="bead counts (the lattice disk nearest each)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1],
                    help="seeds of the packing (one site jitter or radius draw each)")
    ap.add_argument("--packing", choices=list(PACKINGS), default="jitter",
                    help=f"jitter: the perfect lattice, sites moved by {JITTER:g} spacings "
                         f"(default); scatter: the lattice whose radii scatter by "
                         f"{SCATTER:g}; random: the random jammed packing")
    ap.add_argument("--variants", nargs="+", default=["restart", "keep", "proximal"],
                    choices=list(VARIANTS))
    ap.add_argument("--report", action="store_true",
                    help="only write the table from the recorded runs")
    args = ap.parse_args()
    if not args.report:
        done = {(r["packing"], r["variant"], r["beads"], r["seed"]) for r in load()}
        for beads in args.beads:
            for variant in args.variants:
                for seed in args.seeds:
                    if (PACKINGS[args.packing][0], variant, beads, seed) not in done:
                        run(variant, beads, seed, args.packing)
    records = load()
    if not records:
        print("error: no runs recorded yet (run without --report first)", file=sys.stderr)
        raise SystemExit(2)
    body = (f"The issue's case (Phi {PHYSICS['phi']:g}, delta_hat "
            f"{PHYSICS['delta_hat']:g}, f_fr {PHYSICS['friction']:g}), 2 threads. Packing "
            f"`jitter {JITTER:g}`: the perfect lattice with its sites moved by {JITTER:g} "
            f"spacings (one perturbation per seed); `scatter {SCATTER:g}`: the lattice "
            f"whose radii scatter by {SCATTER:g} (one draw per seed); `random`: the random "
            "jammed packing. "
            "`restart` is the default (momentum restarted at every neighbour-list "
            "rebuild, skin 0.3 R_wet); `restart-skinS` the same with skin S; `keep` the "
            "momentum carried across rebuilds; `proximal` no momentum (the overdamped "
            "path). Broken bonds: the run's events. `seed spread`: (max - min) / mean "
            "of the seeds' broken bonds; `vs restart`, `vs proximal`: the mean against "
            "that variant's mean; `paired vs restart`: seed by seed, mean (range). Wall "
            "times are from a shared machine.\n\n"
            + report(records)
            + "\n\nThe 99,943-bead records of `restart`, `keep` and the skins were run by "
            "this script's child code before the script existed (field `source` in "
            "`solver_path_runs.jsonl`). What the table says: `findings.md` and "
            "`dem_scale_notes.md` (session 18).")
    write("solver_path", "Solver momentum and the crack path of large lattices", body)


if __name__ == "__main__":
    main()
