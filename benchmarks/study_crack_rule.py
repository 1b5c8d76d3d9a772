"""How much the DEM's crack definition moves ``N``: the truth's hop rule against the image.

Issue 13 asks for one definition of the crack network, from the packing, and for what
counts as a crack against a pore. The definition's free choice is the hop rule
(``dem.crack_size.CRACK_RULE["crack_hops"]``, default 3): two neighbouring beads have a
crack between them when more than ``crack_hops`` intact bonds separate them (and a
broken bond lies between them). A smaller value counts shorter dead-end cracks and
lone broken bonds; a larger one shortens every dead end.

For each state of the loop panel's sets at 8 px per bead radius (``bench_loop.py``: the
14 sets, the paper's classes and the ``Phi`` span), the image is analysed once, and the
truth's ``N_cells`` is computed with ``crack_hops`` 1, 2, 3, 4 and 6 (the image does
not change). Writes ``benchmarks/results/crack_rule.md``: the image's ``N`` against each
truth, state by state, and the panel's median and worst.

    python benchmarks/study_crack_rule.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_loop as B  # noqa: E402
import dem  # noqa: E402
from dem.crack_size import CRACK_RULE, crack_network, crack_size  # noqa: E402
from _report import table, write  # noqa: E402

HOPS = (1, 2, 3, 4, 6)


def main(argv=None):
    rows, errors = [], {k: [] for k in HOPS}
    for label, params in B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS:
        result = dem.simulate(dem.Params(**params))
        image_n = B.loop_one(None, result=result)["N"]
        cells = []
        for hops in HOPS:
            # The renderer's truth with another hop rule, without drawing the image again.
            geo = crack_network(result.positions, result.radii, result.labels, result.bonds,
                                result.intact, crack_hops=hops)
            n_cells = crack_size(geo, result.radii)["N_cells"]
            err = image_n / n_cells - 1.0
            errors[hops].append(err)
            cells.append(f"{n_cells:.3g} ({err:+.1%})")
        rows.append((label, f"{image_n:.3g}", *cells))
        print(rows[-1], flush=True)
    summary = []
    for hops in HOPS:
        e = np.abs(errors[hops])
        summary.append((hops, f"{np.median(e):.1%}", f"{e.max():.1%}",
                        f"{int((e <= 0.10).sum())} of {len(e)}"))
    body = "\n".join([
        f"{len(rows)} states of the loop panel at {B.PX_PER_RADIUS:g} px per bead radius "
        "(the 14 sets, the paper's classes and the Phi span of `bench_loop.py`); the "
        "image is read once, the truth's `N_cells` is computed with each hop rule (the "
        f"default is {CRACK_RULE['crack_hops']}).", "",
        "## The panel against each hop rule", "",
        table(("crack_hops", "median abs(N / N_cells - 1)", "worst", "within 10%"), summary),
        "", "## State by state: truth N_cells (image N against it)", "",
        table(("state", "image N", *(f"crack_hops {k}" for k in HOPS)), rows),
    ])
    write("crack_rule", "The DEM's crack definition against the image (issue 13)", body)


if __name__ == "__main__":
    main()
