"""Regenerate the embedded sample data: synthetic micrographs of simulated packings.

    python compare/data/make_sample_data.py [--out compare/data] [--check]

For each of the paper's three Fig. 1 bead classes and each height ``H`` below, this
runs the DEM (``dem.simulate``) for a 2D cross-section with friction ``f_fr = 0.02/H``
(``F_fr = 0.02`` in reduced units, paper Fig. 3, so ``H_eff = 50 H``), renders the dried
state with ``dem.render`` at the class's ``R_wet`` in micrometres, and writes
``<name>.tif`` (16-bit, pixel size in the metadata), ``<name>.truth.json`` and a row of
``metadata.csv``. Everything is seeded, so the files come out the same bit for bit on
the same software versions. ``--check`` regenerates into a temporary folder and
compares byte for byte with the committed files.
"""

from __future__ import annotations

import argparse
import csv
import filecmp
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

import dem  # noqa: E402
from compare.packings import PACKINGS  # noqa: E402

# Paper, Fig. 1 caption (d-f): measured class properties with their uncertainties.
CLASSES = [
    # name, Phi, Phi_err, delta_wet_um, delta_wet_um_err, R_wet_um, R_wet_um_err
    ("fig1d", 2.0, 0.1, 1.0, 1.0, 34.0, 9.0),
    ("fig1e", 8.5, 1.1, 21.0, 6.0, 59.0, 14.0),
    ("fig1f", 8.5, 1.1, 15.0, 8.0, 86.0, 18.0),
]
HEIGHTS = (4, 8, 16)         # packing height H [bead monolayers]
F_FR = 0.02                  # reduced substrate friction of the experiments (paper)
DISK_RADIUS = 13             # packing disk radius [lattice spacings]: M = 613 (the paper's Fig. 2a-c)
PX_PER_RADIUS = 8.0          # pixels per drawn (dry) bead radius (the loop benchmark's)
# Each image's packing is its own realisation, as each experiment prepares a fresh
# packing: DEM seed DEM_SEED_BASE + 3 k + j for class k and height index j, outside
# reproduce's seeds (1-4), so the matched runs are other realisations, not its replay.
# (Until session 23 every image used seed 0, and the six disordered images shared one
# packing: nine comparisons that were about two independent draws.)
DEM_SEED_BASE = 101
# The packing of each class (compare.packings.PACKINGS), fixed before the images were
# seen: real micrographs of these packings are disordered, and one class is drawn
# ordered (a lattice with 5% radius scatter) so that reproduce meets both.
PACKING = {"fig1d": "disordered", "fig1e": "ordered", "fig1f": "disordered"}
# The beads' area fraction inside the solid (bead-covered) area, as a user would give it:
# the mean and spread over the DEM's dried states of that packing (probe of the nine
# classes x heights at disk radius 16, seed 1: ordered 0.84-0.93, disordered 0.81-0.93),
# not each image's own truth.
PACKING_FRACTION = {"ordered": (0.88, 0.04), "disordered": (0.85, 0.04)}

COLUMNS = ["image", "bead_class", "Phi", "Phi_err", "delta_wet_um", "delta_wet_um_err",
           "R_wet_um", "R_wet_um_err", "H", "H_err", "F_fr", "pixel_size_um",
           "bead_radius_um", "packing_radius_um", "delta_hat", "dem_friction", "H_eff", "M",
           "packing", "packing_fraction", "packing_fraction_err", "disordered",
           "lattice_polydispersity", "dem_seed", "seed", "truth_L_c_um", "truth_N_u",
           "truth_N_crack", "truth_N_cells", "truth_n_clusters"]


def make(out: Path, *, verbose: bool = True) -> list[dict]:
    """Simulate, render and write every sample into ``out``; returns the table rows."""
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for k, (name, phi, phi_err, d_wet, d_err, r_wet, r_err) in enumerate(CLASSES):
        for j, h in enumerate(HEIGHTS):
            t0 = time.perf_counter()
            packing = PACKING[name]
            geometry = PACKINGS[packing]
            dem_seed = DEM_SEED_BASE + len(HEIGHTS) * k + j
            params = dem.Params(phi=phi, delta_hat=d_wet / r_wet, friction=F_FR / h,
                                disk_radius=DISK_RADIUS, seed=dem_seed, **geometry)
            result = dem.simulate(params)
            seed = 1000 * k + h
            rendering = dem.render(result, px_per_radius=PX_PER_RADIUS, wet_radius_um=r_wet,
                                   seed=seed)
            image = f"{name}_H{h}.tif"
            rendering.save(out / image)
            t = rendering.truth
            rows.append({
                "image": image, "bead_class": name, "Phi": phi, "Phi_err": phi_err,
                "delta_wet_um": d_wet, "delta_wet_um_err": d_err, "R_wet_um": r_wet,
                "R_wet_um_err": r_err, "H": h, "H_err": "", "F_fr": F_FR,
                "pixel_size_um": round(t["pixel_size_um"], 9),
                "bead_radius_um": round(t["bead_radius_um"], 9),
                "packing_radius_um": round(t["packing_radius_um"], 6),
                "delta_hat": round(d_wet / r_wet, 9), "dem_friction": F_FR / h,
                "H_eff": h / F_FR, "M": t["M"], "packing": packing,
                "packing_fraction": PACKING_FRACTION[packing][0],
                "packing_fraction_err": PACKING_FRACTION[packing][1],
                "disordered": params.disordered,
                "lattice_polydispersity": params.lattice_polydispersity,
                "dem_seed": dem_seed, "seed": seed,
                "truth_L_c_um": round(t["crack_length_um"], 6),
                "truth_N_u": "" if t["N_u"] is None else round(t["N_u"], 6),
                "truth_N_crack": "" if t["N_crack"] is None else round(t["N_crack"], 6),
                "truth_N_cells": "" if t.get("N_cells") is None else round(t["N_cells"], 6),
                "truth_n_clusters": t["n_clusters"],
            })
            if verbose:
                print(f"{image} ({packing}): {t['image_shape'][1]}x{t['image_shape'][0]} px, "
                      f"{t['pixel_size_um']:.3f} um/px, u = {t['u']}, N_u = {t['N_u']:.1f}, "
                      f"N_cells = {t['N_cells']:.1f}, "
                      f"{t['n_clusters']} clusters ({time.perf_counter() - t0:.1f} s)",
                      flush=True)
    with open(out / "metadata.csv", "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE), help="output folder (default: this folder)")
    ap.add_argument("--check", action="store_true",
                    help="regenerate into a temporary folder and compare with --out")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    if not args.check:
        make(Path(args.out))
        print(f"done in {time.perf_counter() - t0:.0f} s")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        make(Path(tmp), verbose=False)
        names = sorted(p.name for p in Path(tmp).iterdir())
        match, mismatch, errors = filecmp.cmpfiles(tmp, args.out, names, shallow=False)
    for name in mismatch + errors:
        print(f"differs or missing: {name}")
    print(f"{len(match)} of {len(names)} files identical ({time.perf_counter() - t0:.0f} s)")
    return 0 if not (mismatch or errors) else 1


if __name__ == "__main__":
    sys.exit(main())
