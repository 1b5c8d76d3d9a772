"""How many beads the wet frame hides from the finder (issue 13, exploration).

``compare.drying_reading.read_drying`` takes its network's beads from the wet frame:
a bead the finder misses there is never followed, and leaves a hole that the crack
rule reads as a pore or a crack. The worst state of session 27's time-lapse panel,
fig1e-H16-dis at seed 12 (-25.7 %), misses 6 of its 597 beads there. Its wet packing is
compressed by ``delta_hat`` 0.36, so the rims of its beads are cut by their neighbours'
overlaps, and the ring template scores the missed ones near ``MIN_SCORE``.

This study draws the wet frame of every loop state (the 36 of the panel, and the
disordered ones at the held-out seeds of ``bench_loop_timelapse.py``) as the
time-lapse benchmark draws it: the packing as prepared (``dem.drying.build_packing``,
the run's step 0), 8 ``Phi**(1/3)`` px per wet radius, 2000 photons, blur 0.8 px. It
then runs ``crackvision.beads.find_beads`` at the least ring correlation ``MIN_SCORE``
and two lower ones. Each true bead with no bead found within half a radius is missed,
and each bead found with no true bead within half a radius is extra. No rule was stated
for it; it changes nothing. Session 28 measured the finder's room for a weaker ring
against the packing's own spacing (``crackvision.beads.ROOM_OF_SPACING``), which took
the misses at the default from 83 to 48 with no extra bead on the 36 states and seeds 11
and 12; the results file is the finder as it now is.

    python benchmarks/study_wet_finding.py        # about 30 s on 2 cores
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_loop as B  # noqa: E402
from bench_loop_timelapse import HELD_OUT_SEEDS  # noqa: E402
from _report import add_workers, spawn_map, table, write  # noqa: E402

#: Pixels per dried bead radius of the panel's time lapses.
PX = 8.0
#: The least ring correlations tried; the first is the finder's default.
SCORES = (0.2, 0.15, 0.1)


def read_state(task):
    """One state's wet frame: ``(group, label, delta_hat, beads, {score: (missed,
    extra)}, missed beads' radii over the median)``."""
    import crackvision.beads as cb
    import dem
    from crackvision.tracking import link
    from dem.drying import build_packing

    group, label, params = task
    assert SCORES[0] == cb.MIN_SCORE
    packing = build_packing(dem.Params(**params))
    frame = dict(positions=packing.positions, radii=packing.radii,
                 bonds=np.asarray(packing.bonds), intact=np.ones(len(packing.bonds), bool))
    px_wet = PX * params["phi"] ** (1 / 3)
    lapse = dem.render_time_lapse([frame], px_per_wet_radius=px_wet)
    image, truth = lapse.images[0], lapse.centres_px[0]
    out, big = {}, []
    for score in SCORES:
        found, _ = cb.find_beads(image, px_wet, min_score=score)
        missed = link(truth, found, 0.5 * px_wet) < 0
        extra = link(found, truth, 0.5 * px_wet) < 0
        out[score] = (int(missed.sum()), int(extra.sum()))
        if score == SCORES[0]:
            big = (packing.radii[missed] / np.median(packing.radii)).tolist()
    return group, label, float(params["delta_hat"]), len(truth), out, big


def report(rows):
    groups = {}
    for row in rows:
        groups.setdefault(row[0], []).append(row)
    summary = []
    for group, chosen in groups.items():
        for score in SCORES:
            missed = [r[4][score][0] for r in chosen]
            extra = [r[4][score][1] for r in chosen]
            summary.append((f"{group} ({len(chosen)} states)", f"{score:g}", sum(missed),
                            int(np.count_nonzero(missed)), sum(extra),
                            int(np.count_nonzero(extra))))
    squeezed = [r for r in rows if r[2] > 0.3]
    loose = [r for r in rows if r[2] <= 0.3]
    by_compression = [(f"delta_hat {'> 0.3' if name == 'hi' else '<= 0.3'} "
                       f"({len(chosen)} states)", f"{score:g}",
                       sum(r[4][score][0] for r in chosen),
                       sum(r[4][score][1] for r in chosen),
                       sum(r[3] for r in chosen))
                      for name, chosen in (("hi", squeezed), ("lo", loose)) if chosen
                      for score in SCORES]
    radii = np.concatenate([np.asarray(r[5], float) for r in rows]) if rows else np.zeros(0)
    per_state = [(f"{r[0]}: {r[1]}", f"{r[2]:.3g}", r[3],
                  *(f"{r[4][s][0]} / {r[4][s][1]}" for s in SCORES)) for r in rows]
    return "\n".join([
        f"The wet frames of the loop states, drawn at {PX:g} Phi^(1/3) px per wet radius "
        "(2000 photons, blur 0.8 px), read by `crackvision.beads.find_beads`. A true bead "
        "with no bead found within half a radius is missed, a found bead with no true one "
        "within half a radius extra. `panel`: the 36 states; `seed N`: the disordered ones "
        "at that held-out seed. Method: the module docstring.", "",
        table(("states", "least ring correlation", "beads missed", "states with a miss",
               "beads extra", "states with an extra"), summary), "",
        "By the wet packing's compression:", "",
        table(("states", "least ring correlation", "beads missed", "beads extra", "beads"),
              by_compression), "",
        f"The beads missed at the default ({SCORES[0]:g}): {len(radii)}, their radii "
        + (f"{radii.min():.2f}-{radii.max():.2f} times their packing's median "
           f"({int((radii > 1).sum())} larger than it)." if len(radii) else "none."),
        "", "Per state: missed / extra at each least ring correlation.", "",
        table(("state", "delta_hat", "beads", *(f"{s:g}" for s in SCORES)), per_state)])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_workers(ap)
    args = ap.parse_args(argv)
    sets = B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS
    tasks = [("panel", label, params) for label, params in sets]
    tasks += [(f"seed {seed}", label, {**params, "seed": seed}) for seed in HELD_OUT_SEEDS
              for label, params in sets if params.get("disordered")]
    rows = spawn_map(read_state, tasks, args.workers)
    write("wet_finding", "How many beads the wet frame hides from the finder (issue 13)",
          report(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
