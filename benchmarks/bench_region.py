"""Packing detection amid clutter, on a panel of synthetic cells (issue 15).

Each state is a Voronoi packing (``crackvision.synthetic.voronoi_packing``) inside a
drying cell's apparatus (``apparatus``: frame bar, textured mount, three clamps, marks,
a background gradient), analysed by ``crackvision.analyze`` with only the bead radius
given. The panel crosses geometries (frame size, bead radius, packing radius, gap
between clamps and rim, seed) with both crack polarities and three stages of growth
(uncracked, half and fully grown networks).

Pass criteria, fixed before the panel was run (the issue's: the packing found within a
few percent, an uncracked frame nearly uncracked, growth never reading shorter):

- packing radius within 3 %;
- uncracked: interior crack length under 5 % of the outline's;
- grown: interior crack length within 8 % of the truth;
- a failure is *silent* when no warning beyond the informational "found as a compact
  region amid clutter" is given: the user then gets a wrong number with no hint.

The first two geometries are the 900 x 1100 cell with 6-px beads that issue 15's note
reported failing (packing radii 280 and 320 px, both looked at while fixing it); the
seventh is the cell of tests/test_vision_region.py. The four between were held out in
session 10, and were looked at in session 11 while the detection was changed; the
last four (``HELD_OUT``) were held out then, chosen before any was run.

    python benchmarks/bench_region.py      # ~1 min; writes results/region.md
"""

from __future__ import annotations

import time

import _report

GEOMETRIES = [
    # (shape, bead radius px, packing radius px, clamp gap px, seed)
    ((900, 1100), 6.0, 280.0, 20.0, 5),
    ((900, 1100), 6.0, 320.0, 20.0, 5),
    ((900, 1100), 6.0, 250.0, 20.0, 8),
    ((1000, 800), 5.0, 300.0, 15.0, 6),
    ((800, 1000), 8.0, 300.0, 30.0, 7),
    ((1200, 1200), 7.0, 420.0, 25.0, 9),
    ((480, 600), 4.0, 150.0, 20.0, 5),
]
#: Held out in session 11: chosen before any of them was run or looked at, after the
#: changes of that session (opened-first reading, ragged regions replaced) were
#: written against the panel above; run once, reported as they came.
HELD_OUT = [
    ((1000, 1000), 6.0, 350.0, 25.0, 11),
    ((850, 1200), 7.0, 300.0, 20.0, 12),
    ((700, 700), 5.0, 250.0, 15.0, 13),
    ((1100, 900), 6.0, 380.0, 30.0, 14),
]
INFO = "found as a compact region amid clutter"


def run_state(shape, r, rp, gap, seed, cracks, grown):
    import crackvision
    from crackvision.synthetic import apparatus, voronoi_packing

    s = voronoi_packing(shape, n_cells=14, packing_radius=rp, bead_radius=r,
                        crack_width=(2, 5), cracks=cracks, seed=seed, grown=grown)
    img = apparatus(s.image, center=s.center, radius=rp, cracks=cracks, gap=gap, seed=seed)
    t0 = time.perf_counter()
    res = crackvision.analyze(img, bead_radius_px=r)
    wall = time.perf_counter() - t0
    rp_err = res.packing_radius_px / rp - 1
    if grown == 0:
        l_err = res.interior_crack_length_px / s.boundary_length_px
        ok_l = l_err < 0.05
    else:
        l_err = res.interior_crack_length_px / s.interior_length_px - 1
        ok_l = abs(l_err) <= 0.08
    ok = abs(rp_err) <= 0.03 and ok_l  # a wrong polarity shows in the grown states' L
    alarms = [w for w in res.warnings if INFO not in w]
    return dict(shape=f"{shape[0]}x{shape[1]}", r=r, rp=rp, gap=gap, seed=seed, cracks=cracks,
                grown=grown, source=res.segmentation.region_source,
                polarity=res.segmentation.polarity, rp_err=rp_err, l_err=l_err, ok=ok,
                warned=bool(alarms), wall=wall)


def main(argv=None):
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--name", default="region", help="results file stem (default region)")
    ap.add_argument("--title", default="", help="added to the results title")
    args = ap.parse_args(argv)
    held = {tuple(g) for g in HELD_OUT}
    rows = [dict(run_state(*g, cracks, grown), held_out=tuple(g) in held)
            for g in GEOMETRIES + HELD_OUT
            for cracks in ("bright", "dark") for grown in (0.0, 0.5, 1.0)]
    body = []
    for x in rows:
        verdict = "pass" if x["ok"] else ("fail, warned" if x["warned"] else "**fail, silent**")
        l_txt = (f"{x['l_err']:.1%} of outline" if x["grown"] == 0 else f"{x['l_err']:+.1%}")
        body.append((x["shape"], x["r"], x["rp"], x["gap"], x["seed"], x["cracks"], x["grown"],
                     x["source"], x["polarity"], f"{x['rp_err']:+.1%}", l_txt, verdict,
                     f"{x['wall']:.2f}"))
    n = len(rows)
    n_ok = sum(x["ok"] for x in rows)
    n_silent = sum((not x["ok"]) and not x["warned"] for x in rows)
    by_geo = {}
    for x in rows:
        by_geo.setdefault((x["shape"], x["r"], x["rp"]), []).append(x["ok"])
    held_rows = [x for x in rows if x["held_out"]]
    h_ok = sum(x["ok"] for x in held_rows)
    h_silent = sum((not x["ok"]) and not x["warned"] for x in held_rows)
    lines = [__doc__.split("\n\n")[1], "",
             f"**{n_ok} of {n} states pass; {n - n_ok - n_silent} fail with a warning; "
             f"{n_silent} fail silently.** Of these, the session-11 held-out geometries "
             f"(the last {len(HELD_OUT)}): {h_ok} of {len(held_rows)} pass, "
             f"{len(held_rows) - h_ok - h_silent} fail with a warning, {h_silent} silently.", "",
             "Per geometry (passing states of 6): " + "; ".join(
                 f"{k[0]}, R {k[1]:g}, Rp {k[2]:g}: {sum(v)}" for k, v in by_geo.items()), "",
             _report.table(("frame", "R [px]", "Rp [px]", "gap", "seed", "cracks", "grown",
                            "region", "polarity read", "Rp error", "interior L error",
                            "verdict", "wall [s]"), body)]
    _report.write(args.name, "Packing detection amid clutter (synthetic cells)" + args.title,
                  "\n".join(lines))
    return 0


if __name__ == "__main__":
    main()
