"""The simulate -> render -> analyse loop: crackvision against the renderer's truth and the DEM.

For each parameter set: run the DEM, render the final state, analyse the image with
crackvision (given the drawn bead radius, as a user would), and compare ``L_c`` with the
renderer's geometric truth and ``N`` with the DEM's ``N_open = 12 M^2/u_open^2`` (``u``
with hairline breaks counted as present, the image-side twin of ``N_u``; both are
reported). Also renders
one state at 4, 8, 16 px per bead radius and at high noise, and times a 2048 x 2048
render. Prints a Markdown report and writes it to ``benchmarks/results/loop.md``.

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

import crackvision  # noqa: E402
import dem  # noqa: E402
from dem.render import render  # noqa: E402

# (label, Params keywords). Spans N_u from a few to a few hundred, ordered and disordered.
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
]
QUICK_SETS = ("ord-a", "ord-d", "ord-e")  # the default tests' subset
PX_PER_RADIUS = 8.0
BEAD_RADIUS_UM = 25.0
L_TOL, N_TOL = 0.05, 0.15


def loop_one(params: dict, *, px_per_radius=PX_PER_RADIUS, photons=2000.0, seed=0, result=None):
    """One pass of the loop; returns a dict of the numbers and stage wall times [s]."""
    t0 = time.perf_counter()
    if result is None:
        result = dem.simulate(dem.Params(**params))
    t1 = time.perf_counter()
    r = render(result, px_per_radius=px_per_radius, bead_radius_um=BEAD_RADIUS_UM, seed=seed,
               photons=photons)
    t2 = time.perf_counter()
    a = crackvision.analyze(r.image, spacing=r.truth["pixel_size_um"],
                            bead_radius=r.truth["bead_radius_um"])
    t3 = time.perf_counter()
    s, t = a.summary(), r.truth
    return dict(result=result, truth=t, measured=s,
                L_true=t["crack_length_um"], L_meas=s["crack_length_um"],
                L_err=s["crack_length_um"] / t["crack_length_um"] - 1.0,
                N_u=t["N_u"], N_open=t["N_open"], N=s["N"], N_area=s.get("N_area"),
                N_err=(s["N"] / t["N_u"] - 1.0) if (s["N"] and t["N_u"]) else float("nan"),
                N_open_err=((s["N"] / t["N_open"] - 1.0) if (s["N"] and t["N_open"])
                            else float("nan")),
                t_sim=t1 - t0, t_render=t2 - t1, t_analyze=t3 - t2, shape=r.image.shape)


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
             "crackvision given the drawn bead radius (image frame: N counts beads in the "
             "bead-covered area). Bounds: "
             f"|L_c error| <= {L_TOL:.0%}, |N/N_open - 1| <= {N_TOL:.0%}.", "",
             "| set | Phi | delta_hat | f_fr | ordered | M | u | u_open | N_u | N_open | clusters "
             "| L_c true [um] | L_c meas [um] | L_c err | interior true/meas [um] "
             "| boundary true/meas [um] "
             "| N (from L_c) | N / N_open - 1 | N / N_u - 1 | N_area | image | t_sim [s] "
             "| t_render [s] | t_analyze [s] |",
             "|" + "---|" * 24]
    kept = {}
    for label, params in sets:
        row = loop_one(params)
        kept[label] = row
        t, s = row["truth"], row["measured"]
        lines.append(
            f"| {label} | {params['phi']:g} | {params['delta_hat']:g} | {params['friction']:g} "
            f"| {'no' if params.get('disordered') else 'yes'} | {t['M']} | {t['u']} "
            f"| {t['u_open']} | {_fmt(t['N_u'])} | {_fmt(t['N_open'])} | {t['n_clusters']} "
            f"| {row['L_true']:.0f} | {row['L_meas']:.0f} "
            f"| {row['L_err']:+.1%} | {t['interior_crack_length_um']:.0f} / "
            f"{s['interior_crack_length_um']:.0f} | {t['boundary_length_um']:.0f} / "
            f"{s['boundary_length_um']:.0f} | {_fmt(row['N'])} | {row['N_open_err']:+.0%} "
            f"| {row['N_err']:+.0%} "
            f"| {_fmt(row['N_area'])} | {row['shape'][1]}x{row['shape'][0]} | {row['t_sim']:.2f} "
            f"| {row['t_render']:.2f} | {row['t_analyze']:.2f} |")
        print(lines[-1], flush=True)

    # Robustness: the tests' state (ord-d), ord-b, and the hard shattered ord-a at several
    # resolutions and at higher noise.
    for base_label in [k for k in ("ord-d", "ord-b", "ord-a") if k in kept] or [next(iter(kept))]:
        base = kept[base_label]["result"]
        lines += ["", f"## Robustness (state {base_label})", "",
                  "| px per radius | photons | L_c true [um] | L_c meas [um] | L_c err | N | "
                  "t_render [s] | t_analyze [s] |", "|---|---|---|---|---|---|---|---|"]
        for ppr, photons in ((4, 2000.0), (8, 2000.0), (16, 2000.0), (8, 500.0), (8, 200.0),
                             (4, 200.0)):
            row = loop_one(None, px_per_radius=ppr, photons=photons, result=base)
            lines.append(f"| {ppr} | {photons:g} | {row['L_true']:.0f} | {row['L_meas']:.0f} "
                         f"| {row['L_err']:+.1%} | {_fmt(row['N'])} | {row['t_render']:.2f} "
                         f"| {row['t_analyze']:.2f} |")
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
              "- `L_c true`: the renderer's geometric truth (`dem/render.py`): outline length "
              "plus the power-diagram (medial-axis) edges between cracked neighbours.",
              "- `u = 3M - B` counts every broken bond; `u_open` counts a broken bond only "
              "where its beads ended more than a quarter bead radius apart "
              "(`dem.OPEN_GAP`): hairline breaks no micrograph resolves count as present. "
              "`N_u = 12 M^2/u^2`, `N_open = 12 M^2/u_open^2`.",
              "- `N (from L_c)`: crackvision's `N = 2 sqrt(3) pi eta Rp^4 / (L_eff^2 R^2)` "
              "with `L_eff = L_c - L_b/2` and `pi Rp^2` the bead-covered (solid) area of "
              "the packing; `N_area`: its mean-cluster-area estimate.",
              "- Stage times are wall times on this shared 2-core machine, after JIT warm-up.",
              "- Known remainders: ord-a is shattered into bead-scale fragments joined by "
              "single bonds, whose open gaps the DEM counts but the image network closes "
              "only in part; ord-c has long dead-end cracks, each of whose open broken "
              "bonds the DEM counts where image and truth follow a crack only while its "
              "faces are far apart in the bond network; in disordered packings "
              "(about 4 bonds per bead) `u = 3M - B` counts each bead's never-bonded "
              "neighbours as missing, so their `N_u` and `N_open` stay below about 12 whatever "
              "the cracking and no bond count compares with an image; dis-b is torn apart "
              "by wide cracks strewn with loose beads, which are under-read."]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
