"""The contact threshold of the time-lapse reading, on held-out packings (issue 13).

``compare.drying_reading.read_drying`` calls a pair in contact where the light across
its gap stays under ``contact_ratio`` times its beads' own level (default 1.2,
``crackvision.beads.CONTACT_RATIO``, set in session 23 by eye on 11 panel states).
What limits the reading at 8 px per dried radius is that judgement in the dried frame
(``results/findings.md``, session 24). This study reads the disordered loop states at
``bench_loop_timelapse.HELD_OUT_SEED`` (packings nothing was set on) with a range of
thresholds, to say which one a calibration on them would choose.

Stated before the run: the threshold with the lowest median ``|N / N_cells - 1|`` at 8 px
is the calibrated one; the default is changed only if that median is lower by at least
two points than at 1.2, and then only after the panel (``bench_loop_timelapse.py``) is
rerun. Exploration: it changes nothing by itself.

    python benchmarks/study_contact_ratio.py     # about 10 min on 2 cores
"""

from __future__ import annotations

import multiprocessing
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

RATIOS = (1.1, 1.15, 1.2, 1.25, 1.3)
PX = 8.0


def _one(item):
    import dem
    from compare.drying_reading import read_drying
    from bench_loop_timelapse import CADENCE

    label, params = item
    rec = dem.FrameRecorder(every=CADENCE)
    dem.simulate(dem.Params(**params), observer=rec)
    px_wet = PX * params["phi"] ** (1 / 3)
    lapse = dem.render_time_lapse(rec.finish(), px_per_wet_radius=px_wet)
    truth = lapse.truth["N_cells"]
    return label, [read_drying(lapse.images, px_wet, contact_ratio=r).N / truth - 1
                   for r in RATIOS]


def main() -> int:
    import bench_loop as B
    from bench_loop_timelapse import HELD_OUT_SEED
    from _report import table, write

    sets = [(label, {**params, "seed": HELD_OUT_SEED})
            for label, params in B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS
            if params.get("disordered")]
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        rows = sorted(pool.map(_one, sets), key=lambda r: [s[0] for s in sets].index(r[0]))
    errs = np.abs(np.array([e for _, e in rows]))
    medians = np.median(errs, axis=0)
    best = int(np.argmin(medians))
    default = RATIOS.index(1.2)
    verdict = ("change the default (rerun the panel first)"
               if medians[default] - medians[best] >= 0.02 else "keep 1.2")
    body = "\n".join([
        f"{len(rows)} disordered loop states at seed {HELD_OUT_SEED}, time lapses at "
        f"{PX:g} px per dried radius; `N` against the state's `N_cells`. Rule stated "
        "before the run: the module docstring.", "",
        table(("contact_ratio", "median |N err|", "mean", "worst", "within 5%", "within 10%"),
              [(f"{r:g}", f"{np.median(errs[:, k]):.1%}", f"{errs[:, k].mean():.1%}",
                f"{errs[:, k].max():.1%}", f"{int((errs[:, k] <= 0.05).sum())}",
                f"{int((errs[:, k] <= 0.10).sum())}") for k, r in enumerate(RATIOS)]), "",
        f"Lowest median at {RATIOS[best]:g} ({medians[best]:.1%}; 1.2: "
        f"{medians[default]:.1%}): {verdict}.", "",
        table(("state", *(f"{r:g}" for r in RATIOS)),
              [(label, *(f"{x:+.1%}" for x in e)) for label, e in rows]),
    ])
    write("contact_ratio", "The time-lapse reading's contact threshold on held-out packings",
          body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
