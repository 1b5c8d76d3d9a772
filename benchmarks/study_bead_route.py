"""Reading the crack network from the beads of a micrograph: a first measurement (issue 13).

crackvision's pixel route thins a crack mask. It cannot tell an enlarged pore from an
isolated opening, nor a row of pores from a crack (``results/findings.md``). A reading
from the beads themselves could apply the truth's own hop rule: find the beads, decide
which neighbours touch, and call a gap a crack where its beads lie more than
``crack_hops`` contacts apart. ``study_observable_truth.py`` showed that this can at
best give rule ``G0`` (the contacts taken as the only bonds), not the bond-based truth.
This study measures how near an image gets to ``G0``, in two steps, on the loop panel's
36 states at 8 px per bead radius (the renders of ``bench_loop.py``):

- **contacts**: the exact bead centres and radii, with each neighbour pair's contact
  read from the image: the crack contrast (``crackvision.segment``) along the line of
  centres, across the surface gap and ``CONTACT_SPAN`` bead radii either side of it,
  the image stays below ``CONTACT_RATIO`` times the two beads' own level for a contact,
  and no bright line rises between the two rims (``crackvision.beads.gap_rise``, above
  ``GAP_RISE`` of that level; session 25). This is the error of the contact judgement
  alone.
- **beads**: the bead centres found in the image as well (the peaks of the normalised
  cross-correlation with a dark ring of radius 0.85-1.15 R, above ``MIN_SCORE``), every
  bead of the mean radius. This is the whole route.

Both are read with the rule of ``G0`` (:func:`dem.crack_size.crack_network` with the
contacts as the only bonds) and compared with ``G0`` computed on the state, and with the
truth.

- **two frames**: what a time lapse would add, the bonds. The wet packing (the run's
  initial positions and wet radii) is rendered with the same camera (its beads
  ``Phi**(1/3)`` times larger in pixels), and its contacts read from that image are the
  bonds. The dried image's contacts among those bonds are the intact ones. The truth's
  own rule is applied to them. The beads' centres are exact and their identities are
  known in both frames (perfect tracking), so this measures the two contact readings,
  at 8 and 16 px per dried bead radius; at 16 px also with the centres found in each
  frame.

Exploration, not a candidate: its constants were set on 11 of the states and no pass
criterion was stated. Session 24 moved the bead finder and the contact reading into
``crackvision.beads`` (with a lower correlation threshold, non-maximum suppression and
a check that a bead's middle is darker than the light around it); this study now calls
them, and ``bench_loop_timelapse.py`` measures the whole time-lapse reading.

    python benchmarks/study_bead_route.py      # about 6 min on 2 cores
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy import ndimage as ndi
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_loop as B  # noqa: E402
import dem  # noqa: E402
from crackvision.beads import (CONTACT_RATIO, CONTACT_SPAN, GAP_RISE,  # noqa: E402
                               MIN_SCORE, RING_SCALES, ROOM_SCORE_SHARE, read_contacts)
from crackvision.beads import find_beads as _find_beads  # noqa: E402
from crackvision.segment import segment  # noqa: E402
from dem.crack_size import CRACK_RULE  # noqa: E402
from dem.rendering import _frame, _load_state, render  # noqa: E402
from _observable import (  # noqa: E402
    g0, n_cells, n_cells_of_bonds, neighbour_pairs, observable_rules)
from _report import table, write  # noqa: E402

#: A found centre matches a true one within this distance [bead radii].
MATCH = 0.5
#: Samplings of the two-frame reading [px per dried bead radius].
TWO_FRAME_PX = (8.0, 16.0)


def find_beads(gray, packing, radius_px):
    """Bead centres ``(x, y)`` [px], (K, 2): :func:`crackvision.beads.find_beads` within
    a radius of the packing region."""
    region = ndi.binary_dilation(packing, iterations=int(radius_px))
    return _find_beads(gray, radius_px, region=region)[0]


def _frame_of(state, px_per_radius, **look):
    """A render of ``state`` (the loop's camera; ``look``: other :func:`dem.render`
    options) and its exact bead centres and radii in its pixels."""
    look = {"photons": 2000.0, "blur_px": 0.8, **look}
    r = render(state, px_per_radius=px_per_radius, bead_radius_um=B.BEAD_RADIUS_UM, seed=0,
               **look)
    st = _load_state(state)
    per_unit = px_per_radius / float(st.radii.mean())
    _, to_px = _frame(st, per_unit, px_per_radius, 0.06, r.image.shape)
    gray = r.image.astype(np.float32)
    gray /= np.percentile(gray, 99.9)
    return gray, np.column_stack(to_px(st.positions)), st.radii * per_unit


def study_one(params, px_per_radius=B.PX_PER_RADIUS):
    """The readings of one state against its G0 and its truth."""
    result = dem.simulate(dem.Params(**params))
    rules = observable_rules(result)
    gray, centres, radii = _frame_of(result, px_per_radius)
    seg = segment(gray, scale_px=px_per_radius)

    pairs, _ = neighbour_pairs(centres, radii)
    exact = g0(centres, radii, pairs, read_contacts(gray, centres, radii, pairs))

    found = find_beads(gray, seg.packing, px_per_radius)
    found_r = np.full(len(found), float(px_per_radius))
    f_pairs, _ = neighbour_pairs(found, found_r)
    beads = g0(found, found_r, f_pairs, read_contacts(gray, found, found_r, f_pairs))
    # (the dried frame at this sampling is the one read above)
    two = {px: two_frames(result, params["phi"], px, find=px == TWO_FRAME_PX[-1],
                          truth=rules["truth"],
                          dried=(gray, centres, radii) if px == px_per_radius else None)
           for px in TWO_FRAME_PX}
    dist, idx = cKDTree(found).query(centres)
    hit = dist < MATCH * px_per_radius
    return dict(M=len(centres), missed=int((~hit).sum()),
                extra=int(len(found) - len(np.unique(idx[hit]))),
                rms_px=float(np.sqrt(np.mean(dist[hit] ** 2))),
                G0=rules["G0"] / rules["truth"] - 1, contacts=exact / rules["G0"] - 1,
                beads=beads / rules["G0"] - 1, beads_truth=beads / rules["truth"] - 1,
                **{f"two_{px:g}": two[px]["exact"] for px in TWO_FRAME_PX},
                **{f"bonds_{px:g}": two[px]["run_bonds"] for px in TWO_FRAME_PX},
                two_found=two[TWO_FRAME_PX[-1]]["found"], lost=two[TWO_FRAME_PX[-1]]["lost"],
                bonds_missed=two[TWO_FRAME_PX[-1]]["missed"],
                bonds_extra=two[TWO_FRAME_PX[-1]]["added"], bonds=two[TWO_FRAME_PX[-1]]["bonds"])


def _two_frame_n(wet, dried):
    """``N_cells`` from the bonds read in the wet frame and the contacts read in the
    dried one; each frame ``(gray, centres, radii)``, bead ``i`` the same in both."""
    (gray_w, centres_w, radii_w), (gray_d, centres_d, radii_d) = wet, dried
    pairs, _ = neighbour_pairs(centres_w, radii_w)
    bonds = pairs[read_contacts(gray_w, centres_w, radii_w, pairs)]
    intact = read_contacts(gray_d, centres_d, radii_d, bonds)
    return n_cells_of_bonds(centres_d, radii_d, bonds, intact), bonds


def _found(gray, centres, px_per_radius):
    """The centres found in a frame, matched to the true beads: (found centres in the
    true beads' order, which true beads were found)."""
    seg = segment(gray, scale_px=px_per_radius)
    found = find_beads(gray, seg.packing, px_per_radius)
    dist, idx = cKDTree(found).query(centres)
    return found[idx], dist < MATCH * px_per_radius


def two_frames(result, phi, px_per_radius, *, find=False, truth=None, dried=None):
    """The two-frame reading of one run (module docstring), against the truth.

    ``truth`` (the run's ``N_cells``) and ``dried`` (its dried frame at this sampling,
    as :func:`_frame_of` returns it) are computed when not given.

    Returns
    -------
    dict
        ``exact``: ``N_cells / truth - 1`` with the exact centres; ``missed`` and
        ``added``: the wet image's bonds against the run's ``bonds``. With ``find``,
        also ``found``: the same with the centres found in each frame (uniform radii;
        the beads found in both frames, identified by the nearest true bead, as a
        perfect tracker would), and ``lost``: the beads not found in one of them.
    """
    if truth is None:
        truth = n_cells(result.positions, result.radii, result.labels, result.bonds,
                        result.intact)
    wet = dict(positions=result.initial_positions, radii=result.wet_radii,
               bonds=result.bonds, intact=np.ones(len(result.bonds), bool))
    px_wet = px_per_radius * phi ** (1 / 3)
    frame_w = _frame_of(wet, px_wet)
    frame_d = _frame_of(result, px_per_radius) if dried is None else dried
    n, bonds = _two_frame_n(frame_w, frame_d)
    true_bonds = set(map(tuple, np.sort(np.asarray(result.bonds), axis=1)))
    read = set(map(tuple, bonds))
    # The same with the run's own bonds (what the wet image would give if it showed
    # exactly the bridges): only the dried frame's contact reading is left.
    run_bonds = np.sort(np.asarray(result.bonds), axis=1)
    g, c, r = frame_d
    n_bonds = n_cells_of_bonds(c, r, run_bonds, read_contacts(g, c, r, run_bonds))
    out = dict(exact=n / truth - 1, run_bonds=n_bonds / truth - 1,
               missed=len(true_bonds - read), added=len(read - true_bonds),
               bonds=len(true_bonds))
    if find:
        at_w, hit_w = _found(frame_w[0], frame_w[1], px_wet)
        at_d, hit_d = _found(frame_d[0], frame_d[1], px_per_radius)
        keep = hit_w & hit_d
        k = int(keep.sum())
        n_found, _ = _two_frame_n((frame_w[0], at_w[keep], np.full(k, px_wet)),
                                  (frame_d[0], at_d[keep], np.full(k, float(px_per_radius))))
        out.update(found=n_found / truth - 1, lost=int((~keep).sum()))
    return out


def main(argv=None) -> int:
    keys = ("G0", "contacts", "beads", "beads_truth", *(f"two_{px:g}" for px in TWO_FRAME_PX),
            *(f"bonds_{px:g}" for px in TWO_FRAME_PX), "two_found")
    rows, errs = [], {k: [] for k in keys}
    for label, params in B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS:
        o = study_one(params)
        for k in errs:
            errs[k].append(o[k])
        rows.append((label, o["M"], o["missed"], o["extra"], f"{o['rms_px']:.2f}",
                     f"{o['G0']:+.1%}", f"{o['contacts']:+.1%}", f"{o['beads']:+.1%}",
                     f"{o['beads_truth']:+.1%}",
                     *(f"{o[f'two_{px:g}']:+.1%}" for px in TWO_FRAME_PX),
                     *(f"{o[f'bonds_{px:g}']:+.1%}" for px in TWO_FRAME_PX),
                     f"{o['two_found']:+.1%} ({o['lost']} lost)",
                     f"{o['bonds_missed']} / {o['bonds_extra']} of {o['bonds']}"))
        print(rows[-1], flush=True)

    def stats(key):
        e = np.abs(errs[key])
        return (f"{np.median(e):.1%}", f"{e.mean():.1%}", f"{e.max():.1%}",
                f"{int((e <= 0.05).sum())} of {len(e)}", f"{int((e <= 0.10).sum())} of {len(e)}")

    labels = {"G0": "G0 against the truth (the definition, no image)",
              "contacts": "contacts read from the image, exact centres, against G0",
              "beads": "beads and contacts from the image, against G0",
              "beads_truth": "beads and contacts from the image, against the truth",
              **{f"two_{px:g}": f"two frames (bonds from the wet image), {px:g} px, against "
                 "the truth" for px in TWO_FRAME_PX},
              **{f"bonds_{px:g}": f"two frames with the run's own bonds (only the dried "
                 f"contacts read), {px:g} px, against the truth" for px in TWO_FRAME_PX},
              "two_found": f"two frames, beads found in each, {TWO_FRAME_PX[-1]:g} px, "
                           "against the truth"}
    body = "\n".join([
        f"{len(rows)} states of the loop panel at {B.PX_PER_RADIUS:g} px per bead radius, "
        f"2000 photons, blur 0.8 px. Contact: the image under {CONTACT_RATIO:g} times the "
        f"beads' level across the gap and {CONTACT_SPAN:g} R either side, and no rise "
        f"between the rims over {GAP_RISE:g} of it (and twice the noise); beads: ring "
        "correlation over "
        f"{min(RING_SCALES):g}-{max(RING_SCALES):g} R, peaks above {MIN_SCORE:g} (and "
        f"{ROOM_SCORE_SHARE * MIN_SCORE:g} where a bead has room); rule G0 "
        f"with the truth's crack_hops {CRACK_RULE['crack_hops']} and min_crack_gap "
        f"{CRACK_RULE['min_crack_gap']:g} R. Method: the module docstring.", "",
        table(("|N / reference - 1|", "median", "mean", "worst", "within 5%", "within 10%"),
              [(labels[k], *stats(k)) for k in errs]), "",
        "## State by state", "",
        "`missed`: true beads with no centre found within half a radius; `extra`: centres "
        "found that match no bead; `rms`: position error of the matched ones.", "",
        "`two frames`: the bonds from the wet image and the contacts from the dried one, "
        "exact centres, perfect tracking; `found beads`: the same with the centres found "
        "in each frame (the beads found in both, identified by the nearest true bead); "
        f"`bonds missed / added`: at {TWO_FRAME_PX[-1]:g} px, the wet image's bonds "
        "against the run's.", "",
        table(("state", "M", "missed", "extra", "rms [px]", "G0 / truth - 1",
               "contacts / G0 - 1", "beads / G0 - 1", "beads / truth - 1",
               *(f"two frames {px:g} px / truth - 1" for px in TWO_FRAME_PX),
               *(f"run's bonds {px:g} px / truth - 1" for px in TWO_FRAME_PX),
               f"found beads, {TWO_FRAME_PX[-1]:g} px", "bonds missed / added"), rows),
    ])
    write("bead_route", "Reading the crack network from the beads (issue 13, exploration)", body)
    return 0


if __name__ == "__main__":
    sys.exit(main())
