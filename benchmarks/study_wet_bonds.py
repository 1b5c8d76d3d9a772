"""Which wet contacts are bonds: the model's preparation against what a time lapse reads.

``compare.drying_reading.read_drying`` takes the wet frame's contacts as the capillary
bonds. A disordered packing prepared ``"jammed"`` (the default, ``dem._disordered``)
bonds the contacts of the generated packing only; rescaling and relaxing it to the
bonded overlap ``delta_hat`` brings other neighbours into contact (overlapping, so
touching in any image) that stay unbonded, and a lattice with radius scatter drops the
bonds of neighbours that relaxed a hair apart. No micrograph tells those pairs from
bonded ones, and when they dry apart the reading counts them as broken bonds, which the
crack rule treats as cracks where the run's never-bonded pairs are pores
(``dem.geometry.crack_geometry``: a wide broken bond is cracked whatever its hop
distance). ``preparation="pendular"`` bonds every contact (``dem._disordered._pendular``).

Stated before the first run: if that ambiguity is what biases the time-lapse reading low
on disordered packings (session 25's scratch runs: mean signed ``N`` error about -5 to
-8%, and -4% with the run's unbonded pairs removed by hand), then on the same parameter
sets prepared ``"pendular"`` the wet frame's contacts match the run's bonds (bonds read
within 5% of the run's) and the median ``|N err|`` at 8 px falls by at least a third
against ``"jammed"``. Both are reported, whichever way it goes.

Session 26's run did not meet it (median 3.8 % jammed, 5.1 % pendular). The pendular
packings at ``delta_hat`` 0.3-0.36 overlap by 0.3-0.45 radii, and their wet frames hid
up to 15 beads from the finder, each a hole. Session 28 gave the finder room for a weak
ring at the packing's own spacing (``crackvision.beads.ROOM_OF_SPACING``) and reran this
study unchanged, with the same criterion, stated again here before the rerun.

    python benchmarks/study_wet_bonds.py            # about 10 min on one core
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_loop as B  # noqa: E402
import dem  # noqa: E402
from bench_loop_timelapse import CADENCE, _stats  # noqa: E402
from compare.drying_reading import read_drying  # noqa: E402
from crackvision.beads import neighbour_pairs  # noqa: E402
from _report import table, write  # noqa: E402

PX = 8.0


def unbonded_contacts(frame):
    """Neighbour pairs (Delaunay edges) of a frame that touch (surface gap <= 0) without
    a bond, and all touching pairs."""
    pos, radii = np.asarray(frame["positions"], float), np.asarray(frame["radii"], float)
    edges = neighbour_pairs(pos)
    gap = np.linalg.norm(pos[edges[:, 0]] - pos[edges[:, 1]], axis=1) - radii[edges].sum(1)
    bonds = np.sort(np.asarray(frame["bonds"], np.int64).reshape(-1, 2), axis=1)
    bonded = set(map(tuple, bonds.tolist()))
    touching = gap <= 0
    unbonded = np.array([tuple(e) not in bonded for e in edges.tolist()])
    return int((touching & unbonded).sum()), int(touching.sum())


def run(params):
    rec = dem.FrameRecorder(every=CADENCE)
    result = dem.simulate(dem.Params(**params), observer=rec)
    frames = rec.finish()
    px_wet = PX * params["phi"] ** (1 / 3)
    lapse = dem.render_time_lapse(frames, px_per_wet_radius=px_wet)
    reading = read_drying(lapse.images, px_wet)
    loose, touching = unbonded_contacts(frames[0])
    return dict(N_err=reading.N / lapse.truth["N_cells"] - 1,
                L_err=reading.crack_length_px / lapse.truth["crack_length_px"] - 1,
                bonds=reading.bonds, bonds_true=len(result.bonds), loose=loose,
                touching=touching, M=result.M)


def main() -> int:
    sets = [(label, p) for label, p in B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS
            if p.get("disordered")]
    rows, errs = [], {"jammed": [], "pendular": []}
    bond_err = {"jammed": [], "pendular": []}
    t0 = time.perf_counter()
    for label, params in sets:
        row = [label]
        for prep in ("jammed", "pendular"):
            o = run({**params, "preparation": prep})
            errs[prep].append(o["N_err"])
            bond_err[prep].append(o["bonds"] / o["bonds_true"] - 1)
            row += [f"{o['loose']} of {o['touching']}", f"{o['bonds']} / {o['bonds_true']}",
                    f"{o['N_err']:+.1%}", f"{o['L_err']:+.1%}"]
        rows.append(tuple(row))
        print(rows[-1], flush=True)
    med = {k: float(np.median(np.abs(v))) for k, v in errs.items()}
    bonds_ok = float(np.max(np.abs(bond_err["pendular"])))
    verdict = (med["pendular"] <= med["jammed"] * 2 / 3) and bonds_ok <= 0.05
    lines = [
        f"{len(sets)} disordered parameter sets of the loop panel, each simulated from a "
        "packing prepared `jammed` (the default) and `pendular` (every contact bonded), "
        f"drawn as a time lapse (a frame every {CADENCE} increments, {PX:g} px per dried "
        "radius, 2000 photons, blur 0.8 px) and read by `read_drying`. Question and "
        "criterion stated before the run: the module docstring. Wall time "
        f"{time.perf_counter() - t0:.0f} s.", "",
        "| preparation | median |N err| | worst | within 5% | within 10% | mean signed | "
        "largest |bonds read / run - 1| |", "|---|---|---|---|---|---|---|"]
    for prep in ("jammed", "pendular"):
        lines.append(f"| {prep} | {' | '.join(_stats(errs[prep]))} | "
                     f"{np.mean(errs[prep]):+.1%} | "
                     f"{np.max(np.abs(bond_err[prep])):.1%} |")
    lines += ["", f"Criterion (median falls by a third, pendular bonds read within 5%): "
              f"{'met' if verdict else 'not met'} (median {med['jammed']:.1%} -> "
              f"{med['pendular']:.1%}, bonds within {bonds_ok:.1%}).", "",
              "`touching unbonded`: wet neighbour pairs that overlap without a bond, of all "
              "overlapping pairs (the run's wet state).", "",
              table(("state", "jammed: touching unbonded", "jammed: bonds read / run",
                     "jammed: N err", "jammed: L_c err", "pendular: touching unbonded",
                     "pendular: bonds read / run", "pendular: N err", "pendular: L_c err"),
                    rows)]
    write("wet_bonds", "Which wet contacts are bonds (issue 13)", "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
