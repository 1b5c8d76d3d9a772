"""How far to look for a bead lost on the way (issue 13, exploration).

``compare.drying_reading._recover`` seeks a bead that the tracker lost in the dried
frame, at its last position plus its bonded neighbours' displacement since, among the
dried beads no track took, within half a dried radius (session 26's reading; session
27's also keeps the search clear of the followed beads and searches again for weaker
rings, ``compare.drying_reading.RECOVER_CLEAR``; this study measures reach alone, as
session 26 ran it). On the loop panel's dis-f the
two beads it does not find are the whole error (-10 % at 8 px; 0 % with them put back
by hand). They are lost where a crack opens beside them: they leave their bonded
neighbours, whose motion then predicts them 5-9 px (about a radius) off. This study
reads every loop state at 8 px (the 36 and the disordered ones at
``bench_loop_timelapse.HELD_OUT_SEED``) with the search reach at 0.5 (session 26's), 1.0
and 1.5 dried radii, and checks each bead it links against the bead's true dried
position (a link over half a radius from it is wrong).

No rule was stated before the first (scratch) run of this study, so it changes nothing
by itself. Session 26 read it as follows: a wider reach is worth a full rerun of
``bench_loop_timelapse.py`` only if it links few beads wrongly (under a tenth of the
beads it adds) and improves the held-out seed.

    python benchmarks/study_recover_reach.py                  # about 35 min on 2 cores
    python benchmarks/study_recover_reach.py --states dis-a   # one state at both seeds
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_loop as B  # noqa: E402
from bench_loop_timelapse import CADENCE, HELD_OUT_SEED, thinned  # noqa: E402
from _report import add_workers, spawn_map, table, write  # noqa: E402

PX = 8.0
#: Search reach [dried radii]; 0.5 was session 26's reading's.
REACHES = (0.5, 1.0, 1.5)


def read_state(task):
    """One state read at every reach: ``{"label", reach: (N err, beads added by the
    wider reach, of them wrong, beads still lost)}``."""
    import compare.drying_reading as dr
    import dem
    from scipy.spatial import cKDTree

    label, params = task
    rec = dem.FrameRecorder(every=1)
    dem.simulate(dem.Params(**params), observer=rec)
    frames = rec.finish()
    kept = thinned(frames, CADENCE)
    px_wet = PX * params["phi"] ** (1 / 3)
    lapse = dem.render_time_lapse(kept, px_per_wet_radius=px_wet)
    n_true = lapse.truth["N_cells"]
    default = dr._recover
    out = {}
    try:
        for reach in REACHES:
            # Session 26's search (no clearance from the followed beads, no second
            # search for weaker rings) at this reach; session 27's rule adds both.
            dr._recover = lambda p, f, b, r, s=None, k=reach: default(p, f, b, r, reach=k,
                                                                     clear=0.0)
            reading = dr.read_drying(lapse.images, px_wet)
            out[reach] = (reading.N / n_true - 1, reading.positions, reading.radius_dried_px)
    finally:
        dr._recover = default
    base = np.isfinite(out[REACHES[0]][1][-1]).all(axis=1)
    _, truth_of = cKDTree(lapse.centres_px[0]).query(out[REACHES[0]][1][0])
    dried_truth = lapse.centres_px[-1]
    row = {"label": label}
    for reach in REACHES:
        err, positions, radius = out[reach]
        dried = positions[-1]
        added = np.isfinite(dried).all(axis=1) & ~base
        miss = np.linalg.norm(dried[added] - dried_truth[truth_of[added]], axis=1)
        row[reach] = (float(err), int(added.sum()), int((miss > 0.5 * radius).sum()),
                      int((~np.isfinite(dried).all(axis=1)).sum()))
    return row


def report(rows):
    """The results file's body from the rows of :func:`read_state`."""
    summary = []
    for group in ("panel", "held"):
        chosen = [r for r in rows if r["label"].startswith(group + ":")]
        if not chosen:
            continue
        for reach in REACHES:
            e = np.abs([r[reach][0] for r in chosen])
            added = sum(r[reach][1] for r in chosen)
            wrong = sum(r[reach][2] for r in chosen)
            summary.append((f"{group} ({len(chosen)} states)", f"{reach:g}",
                            f"{np.median(e):.1%}", f"{e.max():.1%}",
                            f"{int((e <= 0.05).sum())}", f"{int((e <= 0.10).sum())}",
                            added, wrong, sum(r[reach][3] for r in chosen)))
    per_state = [(r["label"], *(f"{r[k][0]:+.1%} ({r[k][1]} / {r[k][2]} / {r[k][3]})"
                                for k in REACHES)) for r in rows]
    return "\n".join([
        f"Loop states at {PX:g} px per dried radius (a frame every {CADENCE} increments, "
        "2000 photons, blur 0.8 px), read by `read_drying` with the lost beads sought "
        "within each reach; `N` against the state's `N_cells`. `panel`: the 36 states; "
        f"`held`: the disordered ones at seed {HELD_OUT_SEED}. Method: the module docstring.",
        "",
        table(("states", "reach [dried radii]", "median |N err|", "worst", "within 5%",
               "within 10%", "beads added", "of them wrong", "beads still lost"), summary),
        "", "Per state: `N err (beads added / of them wrong / still lost)`.", "",
        table(("state", *(f"reach {k:g}" for k in REACHES)), per_state)])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", nargs="*", help="only these labels (default: all)")
    add_workers(ap)
    args = ap.parse_args(argv)
    sets = B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS
    if args.states:
        sets = [s for s in sets if s[0] in args.states]
    tasks = [(f"panel:{label}", params) for label, params in sets]
    tasks += [(f"held:{label}", {**params, "seed": HELD_OUT_SEED}) for label, params in sets
              if params.get("disordered")]
    rows = spawn_map(read_state, tasks, args.workers)
    write("recover_reach" + ("_subset" if args.states else ""),
          "How far to look for a bead lost on the way (issue 13)", report(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
