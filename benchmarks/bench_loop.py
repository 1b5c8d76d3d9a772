"""The simulate -> render -> analyse loop: crackvision against the renderer's truth and the DEM.

For each parameter set: run the DEM, render the final state, analyse the image with
crackvision (given the drawn bead radius and the packing's area fraction, as a user who
knows their packing would), and compare ``L_c`` with the renderer's geometric truth and
``N`` with the DEM's crack-length cluster size in the same frame (:mod:`dem.crack_size`):
crackvision's default cell frame (beads from the solid area, cells from the outline's)
against ``N_cells``, and the solid frame (``packing_area="solid"``) against ``N_crack``
beside it; the bond counts ``N_u`` and ``N_open`` are reported too. Also renders three states at 4, 8, 16 px per bead radius and
at high noise, and times a 2048 x 2048 render. Prints a Markdown report and writes it
to ``benchmarks/results/loop.md``.

    python benchmarks/bench_loop.py [--quick] [--out benchmarks/results/loop.md]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import crackvision  # noqa: E402
import dem  # noqa: E402
from dem.rendering import RESOLVABLE_GAP_PX, render  # noqa: E402
from _agreement import TOL_PX, agreement, isolated_share  # noqa: E402
from _observable import observable_rules  # noqa: E402
from crackvision.analysis import LENGTH_REL_ERR  # noqa: E402
from crackvision.network import LOOSE  # noqa: E402
from scipy import ndimage as ndi  # noqa: E402

# (label, Params keywords). Spans N from a few to a few hundred, ordered and disordered;
# tests/test_render_loop.py runs the same sets (test_bench_sets_match_the_tests).
LOOP_SETS = [
    ("ord-a", dict(phi=2.0, delta_hat=0.1, friction=0.02, disk_radius=13)),
    ("ord-b", dict(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=13)),
    ("ord-c", dict(phi=2.0, delta_hat=0.1, friction=0.007, disk_radius=16)),
    ("ord-d", dict(phi=8.5, delta_hat=0.3, friction=0.003, disk_radius=13)),
    ("ord-e", dict(phi=2.0, delta_hat=1 / 34, friction=0.0025, disk_radius=16)),
    ("ord-f", dict(phi=2.0, delta_hat=0.1, friction=0.006, disk_radius=16)),
    ("dis-a", dict(phi=2.0, delta_hat=0.1, friction=0.01, disk_radius=13, disordered=True)),
    ("dis-b", dict(phi=4.0, delta_hat=0.1, friction=0.005, disk_radius=13, disordered=True)),
    ("dis-c", dict(phi=2.0, delta_hat=0.1, friction=0.003, disk_radius=16, disordered=True)),
    ("dis-d", dict(phi=2.0, delta_hat=1 / 34, friction=0.007, disk_radius=13, disordered=True)),
    ("dis-e", dict(phi=2.0, delta_hat=0.1, friction=0.002, disk_radius=13, disordered=True)),
    ("dis-f", dict(phi=2.0, delta_hat=0.3, friction=0.003, disk_radius=13, disordered=True)),
    ("dis-g", dict(phi=4.0, delta_hat=0.3, friction=0.007, disk_radius=13, disordered=True)),
    ("dis-h", dict(phi=2.0, delta_hat=0.1, friction=0.015, disk_radius=13, disordered=True)),
]
QUICK_SETS = ("ord-a", "ord-d", "ord-e", "dis-h")  # the default tests' subset
PX_PER_RADIUS = 8.0
BEAD_RADIUS_UM = 25.0
L_TOL, N_TOL = 0.05, 0.15


# The paper's Fig. 1 bead classes (Phi, delta_wet/R_wet) at H = 4, 8, 16 (f_fr = 0.02/H):
# the sample data's parameters, on both physical packings (compare.matching.PACKINGS) at
# seed 1. At Phi 8.5 they hold the strand-like states with bead-free holes.
PAPER_CLASSES = (("fig1d", 2.0, 1.0 / 34.0), ("fig1e", 8.5, 21.0 / 59.0),
                 ("fig1f", 8.5, 15.0 / 86.0))
PAPER_PACKINGS = {"ord5": dict(disordered=False, lattice_polydispersity=0.05),
                  "dis": dict(disordered=True)}
PAPER_SETS = [(f"{name}-H{h}-{pk}", dict(phi=phi, delta_hat=dh, friction=0.02 / h,
                                          disk_radius=13, seed=1, **geom))
              for name, phi, dh in PAPER_CLASSES for h in (4, 8, 16)
              for pk, geom in PAPER_PACKINGS.items()]
# The ends of the panel's Phi span (1.5 and 6) at reproduce's sweep centre
# (compare.reproduce.plans.BASE), on both packings.
SPAN_SETS = [(f"phi{phi:g}-{pk}", dict(phi=phi, delta_hat=0.1, friction=0.0125, disk_radius=13,
                                       seed=1, **geom))
             for phi in (1.5, 6.0) for pk, geom in PAPER_PACKINGS.items()]
# Panel targets (issue 13): median and worst |N / N_cells - 1|, median |L_c error|.
PANEL_N_MEDIAN, PANEL_N_WORST, PANEL_L_MEDIAN = 0.05, 0.10, 0.03
#: Width of the rim band of the agreement table [bead radii].
RIM_RADII = 3.0
#: A state's truth is ambiguous to an image (issue 13's documented xfails) when this
#: share of its L_eff lies in gaps under RESOLVABLE_GAP_PX, or this share of its network
#: in isolated short cracks (``_agreement.isolated_share``).
AMBIGUOUS_UNRESOLVED, AMBIGUOUS_ISOLATED = 0.10, 0.30


def loop_one(params: dict, *, px_per_radius=PX_PER_RADIUS, photons=2000.0, seed=0, result=None,
             blur_px=0.8):
    """One pass of the loop; returns a dict of the numbers and stage wall times [s]."""
    t0 = time.perf_counter()
    if result is None:
        result = dem.simulate(dem.Params(**params))
    t1 = time.perf_counter()
    r = render(result, px_per_radius=px_per_radius, bead_radius_um=BEAD_RADIUS_UM, seed=seed,
               photons=photons, blur_px=blur_px, labels=True, truth_cracks=True)
    t2 = time.perf_counter()
    a = crackvision.analyze(r.image, spacing=r.truth["pixel_size_um"],
                            bead_radius=r.truth["bead_radius_um"],
                            packing_fraction=r.truth["area_fraction"], packing_area="cells")
    t3 = time.perf_counter()
    # The image's skeleton against the truth's network, pixel by pixel; the rim is the
    # band of RIM_RADII bead radii inside the image's packing outline.
    rim = ndi.distance_transform_edt(a.packing_mask) <= RIM_RADII * px_per_radius
    agree = agreement(a.skeleton, r.truth_cracks, rim=rim, beads=r.labels > 0)
    agree["isolated"] = isolated_share(r.truth_cracks, a.packing_mask,
                                       max_px=LOOSE * px_per_radius)
    s, t = a.summary(), r.truth
    # The solid frame's N from the same reading: Rp**4 = Rp_solid**4 instead of
    # Rp_solid**2 Rp_outline**2 (crackvision.measure, "Frames").
    n_solid = s["N"] * s["solid_area_px2"] / s["packing_area_px2"] if s["N"] else None

    def rel(x, ref):
        return x / ref - 1.0 if (x and ref) else float("nan")

    # The DEM's N on the network an image at this sampling can resolve: N_cells scales
    # as 1 / L_eff**2, so leaving out the interior cracks under RESOLVABLE_GAP_PX scales
    # it by (L_eff / L_eff_resolvable)**2. A diagnostic of how much of an N error the
    # sampling, not the method, sets; the comparison itself stays against N_cells.
    l_eff = t["interior_crack_length_um"] + 0.5 * t["boundary_length_um"]
    l_eff_res = t["resolvable_interior_crack_length_um"] + 0.5 * t["boundary_length_um"]
    n_cells_res = (t["N_cells"] * (l_eff / l_eff_res) ** 2
                   if (t["N_cells"] and l_eff_res > 0) else None)

    # What an image at this sampling cannot read (_observable.py, findings.md): the truth
    # with the broken bonds whose gap is under RESOLVABLE_GAP_PX counted as intact (the
    # bonds known, no gap seen below that width), and the truth's rule fed
    # the dried geometry alone (G0: contacts are the only bonds; G1: every open pair a
    # broken bond), which cannot know which pairs held a bridge before drying.
    seen = observable_rules(result, resolved_gap=RESOLVABLE_GAP_PX / px_per_radius)
    unseen = dict(resolved=rel(seen["closed_resolved"], seen["truth"]),
                 G0=rel(seen["G0"], seen["truth"]), G1=rel(seen["G1"], seen["truth"]))

    return dict(result=result, truth=t, measured=s, unseen=unseen,
                L_true=t["crack_length_um"], L_meas=s["crack_length_um"],
                L_err=s["crack_length_um"] / t["crack_length_um"] - 1.0,
                L_res_err=rel(s["crack_length_um"], t["resolvable_crack_length_um"]),
                N_u=t["N_u"], N_open=t["N_open"], N_crack=t["N_crack"], N_cells=t["N_cells"],
                N=s["N"], N_solid=n_solid,
                N_area=s.get("N_area"), N_err=rel(n_solid, t["N_u"]),
                N_open_err=rel(n_solid, t["N_open"]), N_crack_err=rel(n_solid, t["N_crack"]),
                N_cells_err=rel(s["N"], t["N_cells"]),
                unresolved=1.0 - l_eff_res / l_eff if l_eff > 0 else float("nan"),
                N_cells_res=n_cells_res, N_res_err=rel(s["N"], n_cells_res),
                A_err=rel(s["solid_area_um2"], t["solid_area_um2"]),
                A_out_err=rel(s["packing_area_um2"], t["packing_area_um2"]),
                agree=agree, t_sim=t1 - t0, t_render=t2 - t1, t_analyze=t3 - t2,
                shape=r.image.shape)


def _abs_errors(rows, key):
    """``|row[key]|`` over the rows where it is finite."""
    return np.abs([r[key] for r in rows if np.isfinite(r[key])])


def _frame_summary(rows, what) -> str:
    """One line: median and worst |N error| and the count within the bound, both frames."""
    def stats(key):
        e = _abs_errors(rows, key)
        return (f"median |error| {np.median(e):.1%}, worst {e.max():.1%}, "
                f"{int((e <= N_TOL).sum())} of {len(e)} within {N_TOL:.0%}")
    return (f"N against the DEM over {what}: cell frame (N / N_cells) {stats('N_cells_err')}; "
            f"solid frame (N_solid / N_crack) {stats('N_crack_err')}.")


def _resolution_split(panel) -> str:
    """How much of the panel's N error the sampling sets: the same statistics against
    the resolvable truth, and split by the share of the truth's ``L_eff`` in gaps
    under ``RESOLVABLE_GAP_PX``."""
    def stats(rows, key):
        e = _abs_errors(rows, key)
        if not len(e):
            return "none"
        return (f"median {np.median(e):.1%}, worst {e.max():.1%}, "
                f"{int((e <= PANEL_N_WORST).sum())} of {len(e)} within {PANEL_N_WORST:.0%}")
    lines = [f"Against the resolvable truth (`N_cells` with the cracks under "
             f"{RESOLVABLE_GAP_PX:g} px left out): {stats(panel, 'N_res_err')}.", "",
             "| truth's L_eff in unresolved gaps | states | N / N_cells - 1 "
             "| N / N_cells(resolvable) - 1 |", "|---|---|---|---|"]
    bins = ((0.0, 0.01), (0.01, 0.03), (0.03, 0.06), (0.06, np.inf))
    for lo, hi in bins:
        rows = [r for r in panel if lo <= r["unresolved"] < hi]
        top = "" if hi == np.inf else f"{hi:.0%}"
        lines.append(f"| {lo:.0%}-{top} | {len(rows)} | {stats(rows, 'N_cells_err')} "
                     f"| {stats(rows, 'N_res_err')} |")
    return "\n".join(lines)


def _unseen_section(panel) -> str:
    """The panel split by how far the truth moves when the gaps under
    ``RESOLVABLE_GAP_PX`` are closed (``unseen["resolved"]``): the error of a reading
    that knew every bond and saw no gap narrower than that. Not a strict floor: an
    image shows part of the 1-2 px gaps (faintly), and errors of either sign cancel."""
    def stats(rows):
        e = _abs_errors(rows, "N_cells_err")
        if not len(e):
            return "none"
        return (f"median {np.median(e):.1%}, worst {e.max():.1%}, "
                f"{int((e <= PANEL_N_WORST).sum())} of {len(e)} within {PANEL_N_WORST:.0%}")
    blind = np.array([abs(r["unseen"]["resolved"]) for r in panel])
    width = np.array([r["unseen"]["G0"] - r["unseen"]["G1"] for r in panel])
    lattice = np.array([not (r["truth"]["params"].get("disordered")
                             or r["truth"]["params"].get("lattice_polydispersity"))
                        for r in panel])
    lines = ["## What the truth holds that the image does not show", "",
             "Per state, the truth's `N_cells` recomputed with the broken bonds whose gap "
             f"is under {RESOLVABLE_GAP_PX:g} px counted as intact: a reading that knew "
             "every bond but saw no gap narrower than that would find this `N_cells` "
             f"(median {np.median(blind):.1%} from the truth over the {len(panel)} states; "
             "an image does show part of the 1-2 px gaps, faintly, so this is a guide, "
             "not a strict floor). Beside "
             "it, the truth's rule fed the dried geometry alone (contacts the only bonds, "
             "G0, or every open pair a broken bond, G1; `_observable.py`): a single "
             "image cannot know which pairs held a bridge before drying, and the two "
             f"bracket the truth by a median {np.median(width):.0%} "
             f"({np.median(width[lattice]):.0%} on the perfect lattices, "
             f"{np.median(width[~lattice]):.0%} on the others). "
             "Findings: `results/findings.md`, `observable_truth.md`.", "",
             f"| abs(N_cells(gaps under {RESOLVABLE_GAP_PX:g} px closed) / N_cells - 1) "
             "| states | N / N_cells - 1 |",
             "|---|---|---|"]
    bins = ((0.0, PANEL_N_MEDIAN), (PANEL_N_MEDIAN, PANEL_N_WORST), (PANEL_N_WORST, np.inf))
    for lo, hi in bins:
        rows = [r for r, f in zip(panel, blind) if lo <= f < hi]
        top = "" if hi == np.inf else f"{hi:.0%}"
        lines.append(f"| {lo:.0%}-{top} | {len(rows)} | {stats(rows)} |")
    # The states whose truth the image can know: geometry alone (either rule) reads it
    # within the target, and closing the gaps under RESOLVABLE_GAP_PX moves it by less.
    clear = [r for r, f in zip(panel, blind) if f < PANEL_N_MEDIAN
             and max(abs(r["unseen"]["G0"]), abs(r["unseen"]["G1"])) < PANEL_N_MEDIAN]
    if clear:
        e = _abs_errors(clear, "N_cells_err")
        lines += ["", f"On the {len(clear)} states whose truth the image can know (closing "
                  f"the gaps under {RESOLVABLE_GAP_PX:g} px moves it by under "
                  f"{PANEL_N_MEDIAN:.0%}, and G0 and G1 both read it within "
                  f"{PANEL_N_MEDIAN:.0%}), the image's N reads a median {np.median(e):.1%} "
                  f"off, worst {e.max():.1%}: there the error is the method's."]
    return "\n".join(lines)


def _coverage(rows, length_rel_err):
    """Share of ``rows`` whose ``|N - N_cells|`` lies within 1 and 2 times the ``N_err``
    crackvision would state with ``length_rel_err``.

    ``N_err`` is first order (crackvision.measure.n_from_length): its ``L_c`` term is
    ``2 r L_c / L_eff`` relative, the rest (outline radius, bead radius) is read off the
    stated ``N_err``, taken at :data:`crackvision.analysis.LENGTH_REL_ERR`.
    """
    inside = np.zeros((len(rows), 2), bool)
    for i, row in enumerate(rows):
        s = row["measured"]
        lc, lb = s["crack_length_um"], s["boundary_length_um"]
        gain = 2 * lc / (lc - 0.5 * lb)
        other2 = max((s["N_err"] / s["N"]) ** 2 - (gain * LENGTH_REL_ERR) ** 2, 0.0)
        rel = np.sqrt(other2 + (gain * length_rel_err) ** 2)
        dev = abs(s["N"] - row["N_cells"]) / s["N"]
        inside[i] = dev <= rel, dev <= 2 * rel
    return inside.mean(axis=0)


def _uncertainty_section(panel) -> str:
    """How well crackvision's stated ``N_err`` covers the DEM's ``N_cells`` on the panel,
    and the ``L_c`` uncertainty that would make it a standard uncertainty (68%)."""
    rows = [r for r in panel if r["measured"].get("N") and r["measured"].get("N_err")
            and r["N_cells"]]
    one, two = _coverage(rows, LENGTH_REL_ERR)
    grid = np.round(np.arange(0.01, 0.301, 0.005), 3)
    shares = np.array([_coverage(rows, r)[0] for r in grid])
    calibrated = float(grid[np.argmax(shares >= 0.68)]) if (shares >= 0.68).any() else float("nan")
    l_err = _abs_errors(rows, "L_err")
    lines = ["## Stated uncertainty", "",
             f"crackvision states `N_err` to first order, with `L_c` uncertain by "
             f"`length_rel_err` (default `crackvision.analysis.LENGTH_REL_ERR` = "
             f"{LENGTH_REL_ERR:g}). Over the {len(rows)} panel states, `|N - N_cells|` lies "
             f"within `N_err` in {one:.0%} and within `2 N_err` in {two:.0%} (a standard "
             f"uncertainty: 68% and 95%). The smallest `length_rel_err` with 68% coverage "
             f"is {calibrated:g}. `|L_c error|` has its 68th percentile at "
             f"{np.percentile(l_err, 68):.1%}, and {np.mean(l_err <= LENGTH_REL_ERR):.0%} of "
             f"the states lie within {LENGTH_REL_ERR:.0%}.", "",
             "| length_rel_err | within N_err | within 2 N_err |", "|---|---|---|"]
    for r in (0.02, 0.04, 0.05, 0.06, 0.07, 0.08, 0.1):
        a, b = _coverage(rows, r)
        lines.append(f"| {r:g} | {a:.0%} | {b:.0%} |")
    # Where the stated uncertainty is optimistic: the same coverage by sampling and by
    # packing, at the default.
    groups = [(f"{px:g} px per bead radius", lambda r, px=px: r["truth"]["render"]["px_per_radius"] == px)
              for px in sorted({r["truth"]["render"]["px_per_radius"] for r in rows})]
    groups += [("ordered (lattices)", lambda r: not r["truth"]["params"].get("disordered")),
               ("disordered (random packings)", lambda r: bool(r["truth"]["params"].get("disordered")))]
    lines += ["", f"At the default ({LENGTH_REL_ERR:g}), by state:", "",
              "| states | n | within N_err | within 2 N_err |", "|---|---|---|---|"]
    for name, keep in groups:
        sub = [r for r in rows if keep(r)]
        if sub:
            a, b = _coverage(sub, LENGTH_REL_ERR)
            lines.append(f"| {name} | {len(sub)} | {a:.0%} | {b:.0%} |")
    return "\n".join(lines)


def _ambiguous(row) -> str:
    """Why an image cannot read this state's truth, or "" (see AMBIGUOUS_*)."""
    why = []
    if row["unresolved"] >= AMBIGUOUS_UNRESOLVED:
        why.append(f"{row['unresolved']:.0%} of L_eff in gaps under {RESOLVABLE_GAP_PX:g} px")
    if row["agree"]["isolated"] >= AMBIGUOUS_ISOLATED:
        why.append(f"{row['agree']['isolated']:.0%} of the network in isolated short cracks")
    return "; ".join(why)


def _ambiguity_line(panel) -> str:
    """The panel's statistics with and without the states whose truth an image cannot
    read (documented physical ambiguities: sub-resolution gaps, openings that look like
    pores)."""
    clear = [r for r in panel if not _ambiguous(r)]
    if not clear:
        return "Every state is ambiguous."
    n_err, l_err = _abs_errors(clear, "N_cells_err"), _abs_errors(clear, "L_err")
    met = (np.median(n_err) <= PANEL_N_MEDIAN and n_err.max() <= PANEL_N_WORST
           and np.median(l_err) <= PANEL_L_MEDIAN)
    return (f"Without the {len(panel) - len(clear)} states whose truth an image cannot read "
            f"(at least {AMBIGUOUS_UNRESOLVED:.0%} of L_eff in gaps under "
            f"{RESOLVABLE_GAP_PX:g} px, or at least {AMBIGUOUS_ISOLATED:.0%} of the network "
            f"in isolated short cracks; the `ambiguous` column of the agreement table): "
            f"{len(clear)} states, median |N / N_cells - 1| {np.median(n_err):.1%}, worst "
            f"{n_err.max():.1%}, {int((n_err <= PANEL_N_WORST).sum())} within "
            f"{PANEL_N_WORST:.0%}; median |L_c error| {np.median(l_err):.1%}. "
            + ("The targets are met on these." if met
               else "The targets are not met on these either."))


def _agreement_section(labelled) -> str:
    """Where the image's network and the truth's agree (``_agreement``), state by state."""
    head = ["## Where the image and the truth disagree", "",
            f"Each state at its table's sampling: the image's pruned skeleton against the "
            f"truth's interior network drawn one pixel wide (`dem.render(..., "
            f"truth_cracks=True)`), a pixel matched when the other network passes within "
            f"{TOL_PX:g} px (`benchmarks/_agreement.py`). Shares of the truth's pixels; rim: "
            f"within {RIM_RADII:g} bead radii of the outline. `ratio`: the image's matched "
            f"pixels over the truth's.", "",
            "| state | interior L err | matched | ratio | image-only (rim / interior) "
            "| truth-only (rim / interior) | image in beads | truth in isolated short cracks "
            "| N / N_cells - 1 | N / N_cells(without them) - 1 | gaps < 2 px closed "
            "| G0 / G1 | ambiguous |",
            "|" + "---|" * 13]
    rows, keys = [], ("matched", "ratio", "image_only", "truth_only", "in_bead")
    for label, r in labelled:
        g, t, s = r["agree"], r["truth"], r["measured"]
        if not g["truth_px"]:
            continue
        lint = s["interior_crack_length_um"] / t["interior_crack_length_um"] - 1.0
        # N_cells scales as 1 / L_eff**2; the isolated pieces' share of the truth's pixels
        # is taken as their share of its interior length.
        l_eff = t["interior_crack_length_um"] + 0.5 * t["boundary_length_um"]
        l_eff_without = l_eff - g["isolated"] * t["interior_crack_length_um"]
        n_without = (r["N"] / (t["N_cells"] * (l_eff / l_eff_without) ** 2) - 1.0
                     if r["N"] and t["N_cells"] and l_eff_without > 0 else float("nan"))
        rows.append(dict(g, lint=lint, n_without=n_without, n_err=r["N_cells_err"]))
        head.append(f"| {label} | {lint:+.1%} | {g['matched']:.1%} | {g['ratio']:.3f} "
                    f"| {g['image_only']:.1%} ({g['image_only_rim']:.1%} / "
                    f"{g['image_only_interior']:.1%}) | {g['truth_only']:.1%} "
                    f"({g['truth_only_rim']:.1%} / {g['truth_only_interior']:.1%}) "
                    f"| {g['in_bead']:.1%} | {g['isolated']:.1%} | {r['N_cells_err']:+.1%} "
                    f"| {n_without:+.1%} | {r['unseen']['resolved']:+.1%} "
                    f"| {r['unseen']['G0']:+.1%} / {r['unseen']['G1']:+.1%} "
                    f"| {_ambiguous(r) or '-'} |")
    med = {k: float(np.median([row[k] for row in rows])) for k in keys}
    head += ["", f"Over these {len(rows)} states (medians): the image passes near "
             f"{med['matched']:.1%} of the truth's network, and where both trace a crack "
             f"their lengths agree to {abs(med['ratio'] - 1):.1%} (ratio "
             f"{med['ratio']:.3f}); {med['image_only']:.1%} of the truth's length is "
             f"read where the truth has no crack and {med['truth_only']:.1%} is truth the "
             f"image does not read, against a median net interior error of "
             f"{np.median(np.abs([row['lint'] for row in rows])):.1%}; "
             f"{med['in_bead']:.1%} runs over beads.",
             "",
             f"Isolated short cracks (pieces of the truth's network under {LOOSE:g} bead "
             f"radii that do not reach the outline, which an image cannot tell from enlarged "
             f"pores): median {np.median([row['isolated'] for row in rows]):.1%} of the "
             f"truth's network, {AMBIGUOUS_ISOLATED:.0%} or more on "
             f"{sum(row['isolated'] >= AMBIGUOUS_ISOLATED for row in rows)} of {len(rows)} "
             f"states. Against the truth "
             f"without them the image's N is off by a median "
             f"{np.median(np.abs([row['n_without'] for row in rows])):.1%} "
             f"({sum(abs(row['n_without']) <= PANEL_N_WORST for row in rows)} within "
             f"{PANEL_N_WORST:.0%}) instead of "
             f"{np.median(np.abs([row['n_err'] for row in rows])):.1%} "
             f"({sum(abs(row['n_err']) <= PANEL_N_WORST for row in rows)}): where the truth "
             f"counts such pieces, the image reads about as much length elsewhere, along "
             f"the main cracks (the image-only column), so the net N agrees better than "
             f"the networks do.", "",
             "`gaps < 2 px closed`: the truth with the broken bonds under "
             f"{RESOLVABLE_GAP_PX:g} px counted as intact; `G0 / G1`: the truth's rule fed "
             "the dried geometry alone (section above)."]
    return "\n".join(head)


def _fmt(x, spec=".3g"):
    return "n/a" if x is None else format(x, spec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the quick subset")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "loop.md"))
    args = ap.parse_args(argv)
    sets = [s for s in LOOP_SETS if not args.quick or s[0] in QUICK_SETS]

    # Warm the JIT caches so that stage times are steady-state.
    warm = dem.lattice_disk(3, delta_hat=0.1)
    render(dict(positions=warm.positions, radii=warm.radii, bonds=warm.bonds,
                intact=np.ones(len(warm.bonds), bool)), px_per_radius=4, bead_radius_um=1)

    lines = ["# The simulate -> render -> analyse loop", "",
             f"Machine: {platform.machine()}, {platform.python_version()}; "
             f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. Images at "
             f"{PX_PER_RADIUS:g} px per drawn bead radius, {BEAD_RADIUS_UM:g} um beads; "
             "crackvision given the drawn bead radius and the packing's area fraction "
             "(`eta`, from the truth). Bounds: "
             f"|L_c error| <= {L_TOL:.0%}, |N/N_cells - 1| <= {N_TOL:.0%} (cell frame, "
             "crackvision's default); the solid frame (image `packing_area=\"solid\"` "
             "against `N_crack`) beside it.", "",
             "| set | Phi | delta_hat | f_fr | ordered | M | clusters | N_u | N_open "
             "| N_crack | N_cells | eta | L_c true [um] | L_c meas [um] | L_c err "
             "| vs resolvable | interior true/meas [um] | boundary true/meas [um] "
             "| solid area err | outline area err | N (image, cells) | N / N_cells - 1 "
             "| unresolved L_eff | N / N_cells(resolvable) - 1 | N (image, solid) "
             "| N_solid / N_crack - 1 | N_solid / N_open - 1 "
             "| N_solid / N_u - 1 | both bounds (cells) | both bounds (solid) "
             "| image | t_sim [s] | t_render [s] | t_analyze [s] |",
             "|" + "---|" * 34]
    kept, passed, passed_solid = {}, [], []
    for label, params in sets:
        row = loop_one(params)
        kept[label] = row
        t, s = row["truth"], row["measured"]
        ok = abs(row["L_err"]) <= L_TOL and abs(row["N_cells_err"]) <= N_TOL
        ok_solid = abs(row["L_err"]) <= L_TOL and abs(row["N_crack_err"]) <= N_TOL
        if ok:
            passed.append(label)
        if ok_solid:
            passed_solid.append(label)
        lines.append(
            f"| {label} | {params['phi']:g} | {params['delta_hat']:.3g} "
            f"| {params['friction']:g} | {'no' if params.get('disordered') else 'yes'} "
            f"| {t['M']} | {t['n_clusters']} | {_fmt(t['N_u'])} | {_fmt(t['N_open'])} "
            f"| {_fmt(t['N_crack'])} | {_fmt(t['N_cells'])} | {t['area_fraction']:.3f} "
            f"| {row['L_true']:.0f} | {row['L_meas']:.0f} "
            f"| {row['L_err']:+.1%} | {row['L_res_err']:+.1%} "
            f"| {t['interior_crack_length_um']:.0f} / "
            f"{s['interior_crack_length_um']:.0f} | {t['boundary_length_um']:.0f} / "
            f"{s['boundary_length_um']:.0f} | {row['A_err']:+.1%} | {row['A_out_err']:+.1%} "
            f"| {_fmt(row['N'])} | {row['N_cells_err']:+.1%} | {row['unresolved']:.1%} "
            f"| {row['N_res_err']:+.1%} | {_fmt(row['N_solid'])} "
            f"| {row['N_crack_err']:+.1%} | {row['N_open_err']:+.0%} | {row['N_err']:+.0%} "
            f"| {'yes' if ok else 'no'} | {'yes' if ok_solid else 'no'} "
            f"| {row['shape'][1]}x{row['shape'][0]} | {row['t_sim']:.2f} "
            f"| {row['t_render']:.2f} | {row['t_analyze']:.2f} |")
        print(lines[-1], flush=True)
    n_dis = sum(1 for lab in passed if lab.startswith("dis"))
    lines += ["", f"Within both bounds, cell frame: {len(passed)} of {len(sets)} sets "
              f"({', '.join(passed) or 'none'}; {n_dis} disordered), N_cells "
              + (f"{min(kept[k]['N_cells'] for k in passed):.3g} to "
                 f"{max(kept[k]['N_cells'] for k in passed):.3g}." if passed else "n/a.")
              + f" Solid frame: {len(passed_solid)} of {len(sets)} "
              f"({', '.join(passed_solid) or 'none'})."]
    lines.append(_frame_summary(list(kept.values()), "these sets"))
    print("\n".join(lines[-2:]), flush=True)
    robust = []

    # Robustness: the tests' state (ord-d), ord-b, the hard shattered ord-a and a
    # disordered packing (dis-a) at several resolutions and at higher noise.
    for base_label in ([k for k in ("ord-d", "ord-b", "ord-a", "dis-a") if k in kept]
                       or [next(iter(kept))]):
        base = kept[base_label]["result"]
        lines += ["", f"## Robustness (state {base_label})", "",
                  "| px per radius | photons | L_c true [um] | L_c meas [um] | L_c err "
                  "| vs resolvable | solid area err | outline area err | N (cells) "
                  "| N / N_cells - 1 | unresolved L_eff | N / N_cells(resolvable) - 1 "
                  "| N (solid) | N_solid / N_crack - 1 | t_render [s] | t_analyze [s] |",
                  "|" + "---|" * 16]
        for ppr, photons in ((4, 2000.0), (8, 2000.0), (16, 2000.0), (8, 500.0), (8, 200.0),
                             (4, 200.0)):
            row = loop_one(None, px_per_radius=ppr, photons=photons, result=base)
            robust.append(row)
            lines.append(f"| {ppr} | {photons:g} | {row['L_true']:.0f} | {row['L_meas']:.0f} "
                         f"| {row['L_err']:+.1%} | {row['L_res_err']:+.1%} "
                         f"| {row['A_err']:+.1%} | {row['A_out_err']:+.1%} | {_fmt(row['N'])} "
                         f"| {row['N_cells_err']:+.1%} | {row['unresolved']:.1%} "
                         f"| {row['N_res_err']:+.1%} | {_fmt(row['N_solid'])} "
                         f"| {row['N_crack_err']:+.1%} | {row['t_render']:.2f} "
                         f"| {row['t_analyze']:.2f} |")
            print(lines[-1], flush=True)
    lines += ["", _frame_summary(robust, "the robustness cases")]

    # Optical blur on one state (the renderer's default is 0.8 px).
    blurred = []
    if "ord-d" in kept:
        lines += ["", "## Blur (state ord-d, 8 px per radius, 2000 photons)", "",
                  "| blur [px] | L_c err | solid area err | N / N_cells - 1 |", "|---|---|---|---|"]
        for blur in (0.4, 1.6, 2.4):
            row = loop_one(None, result=kept["ord-d"]["result"], blur_px=blur)
            blurred.append(row)
            lines.append(f"| {blur:g} | {row['L_err']:+.1%} | {row['A_err']:+.1%} "
                         f"| {row['N_cells_err']:+.1%} |")
            print(lines[-1], flush=True)

    # The paper's bead classes on both packings: Phi 2 and 8.5, strands and holes.
    paper = []
    if not args.quick:
        lines += ["", "## The paper's bead classes (sample-data parameters, seed 1) and the "
                  "ends of the Phi span", "",
                  "Disk radius 13, 8 px per radius, 2000 photons; `ord5` the lattice with 5% "
                  "radius scatter, `dis` the random packing; `phi1.5-*` and `phi6-*` at "
                  "reproduce's sweep centre (delta_hat 0.1, f_fr 0.0125).", "",
                  "| state | Phi | delta_hat | f_fr | M | clusters | N_cells | eta "
                  "| L_c err | vs resolvable | solid area err | N / N_cells - 1 "
                  "| unresolved L_eff | N / N_cells(resolvable) - 1 | t_sim [s] |",
                  "|" + "---|" * 15]
        for label, params in PAPER_SETS + SPAN_SETS:
            row = loop_one(params)
            paper.append(row)
            t = row["truth"]
            lines.append(f"| {label} | {params['phi']:g} | {params['delta_hat']:.3g} "
                         f"| {params['friction']:g} | {t['M']} | {t['n_clusters']} "
                         f"| {_fmt(t['N_cells'])} | {t['area_fraction']:.3f} "
                         f"| {row['L_err']:+.1%} | {row['L_res_err']:+.1%} "
                         f"| {row['A_err']:+.1%} | {row['N_cells_err']:+.1%} "
                         f"| {row['unresolved']:.1%} | {row['N_res_err']:+.1%} "
                         f"| {row['t_sim']:.1f} |")
            print(lines[-1], flush=True)
        lines += ["", _frame_summary(paper, "the paper's classes and the Phi span")]

    # The panel: every state above, against the targets.
    panel = list(kept.values()) + robust + blurred + paper
    n_err, l_err = _abs_errors(panel, "N_cells_err"), _abs_errors(panel, "L_err")
    lines += ["", "## Panel", "",
              f"{len(panel)} rendered states (the sets, the robustness and blur cases, the "
              "paper's classes and the Phi span): "
              f"median |N / N_cells - 1| {np.median(n_err):.1%} (target "
              f"{PANEL_N_MEDIAN:.0%}), worst {n_err.max():.1%} (target {PANEL_N_WORST:.0%}), "
              f"{int((n_err <= PANEL_N_WORST).sum())} within {PANEL_N_WORST:.0%}; median "
              f"|L_c error| {np.median(l_err):.1%} (target {PANEL_L_MEDIAN:.0%})."]
    lines += ["", _resolution_split(panel), "", _ambiguity_line(panel)]
    print("\n".join(lines[-3:]), flush=True)
    lines += ["", _unseen_section(panel)]
    print(lines[-1], flush=True)
    lines += ["", _uncertainty_section(panel)]
    print(lines[-1], flush=True)
    lines += ["", _agreement_section(list(kept.items()) + [(lab, r) for (lab, _), r in
                                                         zip(PAPER_SETS + SPAN_SETS, paper)])]
    print(lines[-1], flush=True)

    # Render speed on a 2048 x 2048 frame (best of 5, after warm-up).
    p = dem.lattice_disk(dem.lattice_disk_radius_for_beads(2000), delta_hat=0.05)
    st = dict(positions=p.positions, radii=p.radii, bonds=p.bonds,
              intact=np.ones(len(p.bonds), bool))
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        render(st, px_per_radius=20, bead_radius_um=20, shape=(2048, 2048))
        times.append(time.perf_counter() - t0)
    lines += ["", "## Render speed", "",
              f"2048 x 2048, {len(st['radii'])} beads at 20 px per radius, truth included: "
              f"best {min(times):.3f} s, median {np.median(times):.3f} s of 5 (target < 1 s)."]
    print(lines[-1])
    lines += ["", "## Reading the table", "",
              "- `L_c true`: the renderer's geometric truth (`dem/rendering.py`): outline length "
              "plus the power-diagram (medial-axis) edges between cracked neighbours.",
              "- `vs resolvable`: `L_c meas` against the truth without the cracks narrower "
              "than 2 px (`resolvable_crack_length_um`), which no image at that sampling "
              "resolves: the part of the error that the resolution, not the method, sets "
              "shows as the difference between the two columns.",
              "- `unresolved L_eff`: the share of the truth's `L_eff` (interior + outline/2) "
              "in cracks narrower than 2 px; `N / N_cells(resolvable) - 1`: the image's N "
              "against `N_cells` computed without them (`N_cells` scales as "
              "`1 / L_eff**2`). The panel's split by that share (section Panel) says how "
              "much of the N error the sampling sets: if the image missed exactly the "
              "unresolvable cracks, the second column would be the smaller. It is not: "
              "the states with under 1% of `L_eff` unresolved read N 15% off (ord-b, "
              "ord-f and their robustness cases, whose L_c reads 3-5% long), and the image "
              "reads part of the 1-2 px gaps (`vs resolvable` is positive on most sets), "
              "so leaving them all out of the truth overcorrects. The remaining N error "
              "is the method's and the crack definition's (dead-end cracks that the "
              "image sees to their tip and the truth's hop rule shortens or drops, as on "
              "ord-b's overlay), not the sampling's.",
              "- `N_cells` and `N_crack` (`dem.crack_size`): the truth's crack length as a "
              "cluster size with the state's own bead count, `L_eff` = interior + "
              "outline/2. Cell frame: `N_cells = 2 sqrt(3) M A_outline / L_eff^2`, the "
              "outline's area cut by the network (whose lines run down the middle of the "
              "opened cracks) into `K = L_eff^2 / (2 sqrt(3) A_outline)` cells. Solid "
              "frame: `N_crack = 2 sqrt(3) M A_solid / L_eff^2`, `A_solid` the outline's "
              "area less the cracks' bead-free area; `eta` = bead area / `A_solid`. They "
              "are the experiments' `N` computed on the simulated state, the DEM "
              "observables an image compares with in each frame.",
              "- `u = 3M - B` counts every broken bond; `u_open` counts a broken bond only "
              "where its beads ended more than a quarter bead radius apart "
              "(`dem.OPEN_GAP`). `N_u = 12 M^2/u^2`, `N_open = 12 M^2/u_open^2`: bond counts, "
              "which describe a lattice only. A disordered packing bonds ~4 neighbours per "
              "bead, so `u` starts near `M` and its `N_u` stays below ~12 whatever the "
              "cracking (see the N / N_u column).",
              "- `N (image, cells)`: crackvision's default `N = 2 sqrt(3) pi eta Rp_s^2 "
              "Rp_o^2 / (L_eff^2 R^2)` with `L_eff = L_c - L_b/2`, `pi Rp_s^2` the "
              "bead-covered (solid) area and `pi Rp_o^2` the outlined area; `N (image, "
              "solid)` the same with `Rp_o = Rp_s`; `solid/outline area err`: "
              "crackvision's areas against the truth's. The cell frame's N error is the "
              "solid frame's times `(1 + outline err) / (1 + solid err)`: the image reads "
              "the outline's area more steadily (about -1.5%, spread 0.5%) than the solid "
              "area (spread about 3%), so the cell frame agrees better where the solid "
              "area misreads and worse only where a solid-area error had cancelled part "
              "of an L_c error.",
              "- Stage times are wall times on this shared 2-core machine, after JIT warm-up.",
              "- The four remarks below were written on the states of session 19's engine; session 20's tighter step bound dried every set to another state with the same ensemble statistics (`findings.md`), so their figures describe those earlier states. They are kept for the mechanisms they name.",
              "- Known remainders: ord-c and ord-f read rows of enlarged pores beside the "
              "cracks as short branches (L_c 5-8% long); ord-b's 4.6% long L_c and 3% short "
              "solid area compound to N -15% (cell frame; -16% solid); dis-f's solid area "
              "reads 8% short (wide pores along its dead-end cracks read as crack), which "
              "the cell frame halves (N -13%, solid frame -18%); ord-d (since issue 12's "
              "engine) has 2.6% of its L_c in gaps under 2 px (L_c -5%). dis-b, torn into fragments "
              "in bead-free background, is read as bead islands (crackvision's "
              "`islands`, with a warning that sub-2-px gaps go unresolved). fig1f-H16-ord5 "
              "reads L_c 1.5 points shorter (-6.5%, N +21%) since session 12's opening of "
              "slivers in a detected region (`segment.ISLAND_BEAD`, for the clamp gap of "
              "the clutter panel), which cuts a neck of this strand-like packing at its "
              "rim; limiting the opening to slivers next to an object outside does not "
              "restore it, because beads left outside the coarse region count as such "
              "objects.",
              "- Resolution: at 4 px per radius 6-10% of a disordered packing's true L_c "
              "(17% of ord-a's) lies in gaps under 2 px, which no image resolves, so the "
              "disordered states read 6-15% short there; at 16 px they read within 5% "
              "(crackvision's pixel-level constants grow with the bead radius above 8 px).",
              "- The Phi span: at Phi 1.5 (one cluster, hairline cracks) N reads 12-13% low; "
              "at Phi 6 the packings shatter into 270-370 clusters of about two beads (N_cells "
              "1.7-2.4, below the collapse's window N >= 4) and L_c reads 12-22% short, almost "
              "all of it in gaps under 2 px (against the resolvable truth -1% and -4%): the "
              "panel's worst N errors (+30%, +77%) are these sub-pixel gaps, which no image at "
              "8 px per radius resolves.",
              "- The paper's classes: the lattice with 5% radius scatter (`ord5`) reads "
              "worst, L_c 5-10% short and N 17-29% high on five of nine states, where its "
              "cracks run along lattice rows as hairlines (1 to 5 clusters; the resolvable "
              "truth is 3-6% short of the full one) or between strands of beads (Phi 8.5, "
              "H 16). The random packings read within 10% on seven of nine. Voids between "
              "strands narrower than the illumination's block (8 bead radii) still share "
              "the beads' light; wider ones are found since session 9 "
              "(`crackvision.segment._void_blocks`: fig1e at H 16 on a random packing, "
              "disk radius 16, read N 2.7 times the DEM's before, 1.04 after).",
              "- What no dried image can see (`observable_truth.md`, session 23): the truth's "
              "crack rule uses the bonds, which pairs held a capillary bridge before drying. "
              "On the random and `ord5` states, the rule fed exact geometry alone (contacts "
              "as the only bonds, or every open pair a broken bond) reads N a median 17-18% "
              "off the truth, on either side of it, and a reading that knew the bonds but "
              "not the gaps under 2 px (a quarter radius at 8 px) would still read 12% off. "
              "On the perfect lattices geometry decides (within 2-3%), so the -15% of "
              "ord-b, ord-c and ord-f is the method's."]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
