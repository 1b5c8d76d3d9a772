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

Session 15 adds rules that count what an image can see (``dem.crack_size.
CRACK_RULE_OPTIONS``): ``tip_growth`` follows a crack past the hop rule's tip through
broken bonds whose gap exceeds ``tip_gap``, and ``min_isolated`` drops pieces of the
network that reach neither the outline nor another cluster and are shorter than 8 bead
radii (crackvision's ``network.LOOSE``, below which it drops loose pieces as pores).
Stated before the run: the rule with both (``tip_gap`` = ``min_crack_gap``, 0.1 radii)
passes if the panel's median |N / N_cells - 1| falls to 8% or less. The ``tip_gap``
variants 0.25 and 0.5 radii were tried after it, as exploration.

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
#: The rule variants of session 15 (keyword overrides of the crack rule), by label.
VARIANTS = {
    "today": {},
    "tips 0.1": dict(tip_growth=True),
    "tips 0.25": dict(tip_growth=True, tip_gap=0.25),
    "tips 0.5": dict(tip_growth=True, tip_gap=0.5),
    "isolated < 8": dict(min_isolated=8.0),
    "tips 0.1 + isolated < 8 (stated)": dict(tip_growth=True, min_isolated=8.0),
    "tips 0.5 + isolated < 8": dict(tip_growth=True, tip_gap=0.5, min_isolated=8.0),
}
#: Pass criterion of the stated variant: the panel's median |N / N_cells - 1|.
STATED_MEDIAN = 0.08


def _stats(errors):
    """Median and worst |error|, and the count within 10%, as table cells."""
    e = np.abs(errors)
    return f"{np.median(e):.1%}", f"{e.max():.1%}", f"{int((e <= 0.10).sum())} of {len(e)}"


def main(argv=None):
    rows, errors = [], {k: [] for k in HOPS}
    var_rows, var_errors = [], {k: [] for k in VARIANTS}
    for label, params in B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS:
        result = dem.simulate(dem.Params(**params))
        image_n = B.loop_one(None, result=result)["N"]
        cells = []
        var_cells = []
        for name, rule in VARIANTS.items():
            geo = crack_network(result.positions, result.radii, result.labels, result.bonds,
                                result.intact, **rule)
            err = image_n / crack_size(geo, result.radii)["N_cells"] - 1.0
            var_errors[name].append(err)
            var_cells.append(f"{err:+.1%}")
        var_rows.append((label, *var_cells))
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
    summary = [(hops, *_stats(errors[hops])) for hops in HOPS]
    var_summary = []
    for name in VARIANTS:
        verdict = ""
        if "(stated)" in name:
            verdict = "pass" if np.median(np.abs(var_errors[name])) <= STATED_MEDIAN else "fail"
        var_summary.append((name, *_stats(var_errors[name]), verdict))
    body = "\n".join([
        f"{len(rows)} states of the loop panel at {B.PX_PER_RADIUS:g} px per bead radius "
        "(the 14 sets, the paper's classes and the Phi span of `bench_loop.py`); the "
        "image is read once, the truth's `N_cells` is computed with each hop rule (the "
        f"default is {CRACK_RULE['crack_hops']}).", "",
        "## The panel against each hop rule", "",
        table(("crack_hops", "median abs(N / N_cells - 1)", "worst", "within 10%"), summary),
        "", "## State by state: truth N_cells (image N against it)", "",
        table(("state", "image N", *(f"crack_hops {k}" for k in HOPS)), rows),
        "", "## Rules that count what an image sees (session 15)", "",
        "`tips G`: a crack is followed past the hop rule's tip through broken bonds with "
        "a gap over G bead radii; `isolated < 8`: pieces that reach neither the outline "
        "nor another cluster and are under 8 bead radii are dropped. Stated before the "
        f"run: the variant marked (stated) passes at a median of {STATED_MEDIAN:.0%} or "
        "less; the others are exploration.", "",
        table(("rule", "median abs(N / N_cells - 1)", "worst", "within 10%", "verdict"),
              var_summary),
        "", table(("state", *VARIANTS), var_rows),
    ])
    write("crack_rule", "The DEM's crack definition against the image (issue 13)", body)


if __name__ == "__main__":
    main()
