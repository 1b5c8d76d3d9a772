"""How much of the truth's crack network no image can see: the bond graph (issue 13).

The truth's crack rule (``dem.crack_size.CRACK_RULE``; ``dem.geometry.crack_geometry``)
decides from the *bonds*: two neighbouring beads have a crack between them when they
lie in different clusters, or when more than ``crack_hops`` intact bonds separate them
and a broken bond lies between them (or they never had a bond and are not both on the
outline). A dried packing's micrograph shows where beads touch and where they gap, but
not which pairs were joined by a capillary bridge before drying, nor which broken
bridges left their beads touching. This study measures that gap in information on the
states themselves, with the exact bead positions and radii, so that no image analysis
enters.

For each state of the loop panel at 8 px per bead radius (``bench_loop.py``: the 14
sets, the paper's classes and the ``Phi`` span), ``N_cells`` is computed with the crack
rule fed what geometry alone gives: *contacts* are the neighbour pairs (edges of the
regular triangulation) with a surface gap of at most ``min_crack_gap`` (0.1 bead radii,
the truth's own narrowest visible gap), clusters are the contact graph's components, and
every other neighbour pair is

- ``never bonded`` (rule G0: no pair was bonded that does not touch now), or
- ``a broken bond`` (rule G1: every neighbour pair was bonded, as on a perfect lattice).

The truth lies between the two where its own bonds are a mixture; a reading that knows
only the dried geometry, as a single micrograph does, cannot tell where. Beside them:
the truth with the broken bonds whose beads still touch counted as intact (``closed``;
``closed_8px``: those whose gap an 8-px image does not resolve), and the pixel route's
``N`` (crackvision on the rendered image) against each.

Stated before the full run (after 11 of the 36 states had been looked at): H1, on every
random and ``ord5`` state G0 reads at or above the truth and G1 at or below it; H2, on
the perfect lattices G1 is within 5 %; H3, the bracket G0 - G1 has a median of at least
20 points, more than the issue's 5 % target.

    python benchmarks/study_observable_truth.py     # about 3 min on 2 cores
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_loop as B  # noqa: E402
import dem  # noqa: E402
from dem.crack_size import CRACK_RULE  # noqa: E402
from _observable import RESOLVED_GAP, observable_rules  # noqa: E402
from _report import table, write  # noqa: E402

#: A perfect lattice's bracket (H2) and the bracket's median width (H3), stated before.
H2_TOLERANCE = 0.05
H3_MIN_WIDTH = 0.20

def main(argv=None) -> int:
    keys = ("closed", "closed_8px", "G0", "G1", "image", "image/G0", "image/G1")
    rows, rel = [], {k: [] for k in keys}
    ordered, h1, h2, widths, inside = [], [], [], [], 0
    for label, params in B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS:
        result = dem.simulate(dem.Params(**params))
        r = observable_rules(result)
        r["closed_8px"] = r["closed_resolved"]
        image_n = B.loop_one(None, result=result)["N"]
        t = r["truth"]
        errs = {k: r[k] / t - 1.0 for k in ("closed", "closed_8px", "G0", "G1")}
        errs["image"] = image_n / t - 1.0
        errs["image/G0"], errs["image/G1"] = image_n / r["G0"] - 1.0, image_n / r["G1"] - 1.0
        for k, v in errs.items():
            rel[k].append(v)
        lattice = not params.get("disordered") and not params.get("lattice_polydispersity")
        if lattice:
            h2.append(abs(errs["G1"]) <= H2_TOLERANCE)
        else:
            h1.append(errs["G0"] >= 0 >= errs["G1"])
        widths.append(errs["G0"] - errs["G1"])
        lo, hi = sorted((r["G0"], r["G1"]))
        inside += lo <= image_n <= hi
        ordered.append(lattice)
        packing = "lattice" if lattice else (
            "ord5" if params.get("lattice_polydispersity") else "random")
        rows.append((label, packing, f"{t:.3g}", f"{r['closed_share']:.0%}",
                     *(f"{errs[k]:+.1%}" for k in ("closed", "closed_8px", "G0", "G1")),
                     f"{widths[-1]:.1%}", f"{errs['image']:+.1%}"))
        print(rows[-1], flush=True)

    def med(key, mask=None):
        v = np.abs(np.asarray(rel[key]))
        v = v if mask is None else v[np.asarray(mask)]
        return f"{np.median(v):.1%}" if len(v) else "-"

    lat = np.asarray(ordered)
    summary = [(key, med(key), med(key, lat), med(key, ~lat))
               for key in ("closed", "closed_8px", "G0", "G1", "image", "image/G0", "image/G1")]
    hyp = [
        ("H1: G0 >= truth >= G1 on every random and ord5 state",
         f"{sum(h1)} of {len(h1)}", "pass" if all(h1) else "fail"),
        (f"H2: G1 within {H2_TOLERANCE:.0%} on every perfect lattice",
         f"{sum(h2)} of {len(h2)}", "pass" if all(h2) else "fail"),
        (f"H3: median bracket G0 - G1 >= {H3_MIN_WIDTH:.0%}",
         f"{np.median(widths):.1%}", "pass" if np.median(widths) >= H3_MIN_WIDTH else "fail"),
    ]
    body = "\n".join([
        f"{len(rows)} states of the loop panel (`bench_loop.py`: the 14 sets, the paper's "
        "classes and the Phi span), exact bead positions and radii. `N_cells` from the "
        "default crack rule fed: the state's bonds (`truth`); the broken bonds whose beads "
        f"touch (gap <= {CRACK_RULE['min_crack_gap']:g} R) counted as intact (`closed`), "
        f"and those with gaps an 8-px image does not resolve (<= {RESOLVED_GAP:g} R, "
        "`closed_8px`): what a reading that knew the bonds (from the wet packing) but "
        "saw the dried one at 8 px per radius would count; "
        "geometry only, contacts = neighbour pairs with gap <= "
        f"{CRACK_RULE['min_crack_gap']:g} R, every other pair never bonded (`G0`) or a "
        "broken bond (`G1`). `image`: the pixel route's N (crackvision on the 8 px render) "
        "against the truth. Method and hypotheses: the module docstring.", "",
        "## Hypotheses, stated before the full run", "",
        table(("hypothesis", "result", "verdict"), hyp), "",
        "## Median |N / N_cells - 1|", "",
        "Against the truth's `N_cells`; `image/G0` and `image/G1`: the pixel route's N "
        "against the geometry-only rules instead.", "",
        table(("N against", "all", "perfect lattices", "ord5 and random"), summary), "",
        f"The pixel route's N lies between G0 and G1 on {inside} of {len(rows)} states.", "",
        "## State by state (error against the truth's N_cells)", "",
        table(("state", "packing", "truth N_cells", "broken bonds closed", "closed",
               "closed_8px", "G0", "G1", "G0 - G1", "image"), rows),
    ])
    write("observable_truth", "What a dried packing's geometry says about the truth's cracks "
          "(issue 13)", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
