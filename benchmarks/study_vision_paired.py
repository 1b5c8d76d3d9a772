"""Judge a change to crackvision paired, on saved renders of the loop panel (issue 13).

One run's state depends on which of its equivalent crack patterns it dries into, and the
image's error on a state moves with that pattern by about 13 points of ``N``
(``results/findings.md``). A change to the image analysis is therefore judged on the
same saved images, read before and after, never on fresh runs. And it is chosen on one
set of states and confirmed on another: the same parameters at a seed not looked at.

Three steps::

    # 1. simulate and render the panel once (resumable; ~2.5 min per seed on 2 cores)
    python benchmarks/study_vision_paired.py build --dir /tmp/panel            # the sets' seeds
    python benchmarks/study_vision_paired.py build --dir /tmp/panel11 --seed 11  # held out
    # 2. read every saved image with the crackvision of this checkout (analyze options
    #    as NAME=VALUE), before and after the change
    python benchmarks/study_vision_paired.py read --dir /tmp/panel --out before.json
    python benchmarks/study_vision_paired.py read --dir /tmp/panel --out after.json
    # 3. the paired comparison and the criteria, stated before the run
    python benchmarks/study_vision_paired.py compare before.json after.json

The criteria (:func:`verdict`): the median ``|N/N_cells - 1|`` falls by at least
``--min-gain`` (default 1.5 points); the mean and the worst ``|N/N_cells - 1|`` and the
median ``|L_c error|`` do not rise; more states read better than worse (a move under
half a point counts as neither). The per-state rows also hold the solid-area error and
the shares of the truth's network that only the image or only the truth has
(``_agreement.py``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _crackscale_io import atomic_output, write_text_atomic  # noqa: E402
from _report import param_overrides  # noqa: E402

#: A state reads better or worse only when its |N error| moves by more than this.
SAME = 0.005


def panel_states(seed=None):
    """``(name, Params keywords, px per bead radius)`` of the panel: the loop sets, the
    paper's classes and the Phi span at 8 px per bead radius, and the first eight loop
    sets at 4 px. ``seed`` replaces every state's DEM seed (a held-out panel), and then
    leaves out the perfect lattices: at these sizes each dries to one state whatever its
    seed, even with its sites moved by 1 % of a radius (``Params.site_jitter``; measured
    on ord-b), so they would be the selection's own states."""
    from bench_loop import LOOP_SETS, PAPER_SETS, SPAN_SETS, PX_PER_RADIUS

    sets = LOOP_SETS + PAPER_SETS + SPAN_SETS
    out = [(name, params, PX_PER_RADIUS) for name, params in sets]
    out += [(f"{name}@4px", params, 4.0) for name, params in LOOP_SETS[:8]]
    if seed is not None:
        out = [(name, {**params, "seed": int(seed)}, px) for name, params, px in out
               if params.get("disordered") or params.get("lattice_polydispersity")]
    return out


def build(folder: Path, *, seed=None, states=None, progress=True) -> int:
    """Simulate and render every panel state into ``folder`` (skipping those there)."""
    import dem
    from bench_loop import BEAD_RADIUS_UM
    from dem.rendering import render

    folder.mkdir(parents=True, exist_ok=True)
    states = panel_states(seed) if states is None else states
    results, made = {}, 0
    for name, params, px in states:
        path = folder / f"{name}.npz"
        if path.exists():
            continue
        key = json.dumps(params, sort_keys=True)
        if key not in results:
            results[key] = dem.simulate(dem.Params(**params))
        r = render(results[key], px_per_radius=px, bead_radius_um=BEAD_RADIUS_UM, seed=0,
                   photons=2000.0, blur_px=0.8, labels=True, truth_cracks=True)
        truth = json.dumps(r.truth, default=lambda o: o.tolist() if hasattr(o, "tolist") else float(o))

        with atomic_output(path) as tmp, open(tmp, "wb") as f:
            np.savez_compressed(f, image=r.image, labels=r.labels,
                                truth_cracks=r.truth_cracks, truth=np.array(truth))
        made += 1
        if progress:
            print(f"built {name}", flush=True)
    return made


def read_one(path: Path, **options) -> dict:
    """One saved render read by crackvision: the errors against its truth."""
    import crackvision
    from _agreement import agreement
    from scipy import ndimage as ndi

    with np.load(path) as z:
        image, labels, truth_cracks = z["image"], z["labels"], z["truth_cracks"]
        truth = json.loads(str(z["truth"]))
    a = crackvision.analyze(image, spacing=truth["pixel_size_um"],
                            bead_radius=truth["bead_radius_um"],
                            packing_fraction=truth["area_fraction"], packing_area="cells",
                            **options)
    s = a.summary()
    px_r = truth["bead_radius_um"] / truth["pixel_size_um"]
    rim = ndi.distance_transform_edt(a.packing_mask) <= 3.0 * px_r
    agree = agreement(a.skeleton, truth_cracks, rim=rim, beads=labels > 0)
    return {"state": path.stem,
            "N_err": s["N"] / truth["N_cells"] - 1 if s["N"] else float("nan"),
            "L_err": s["crack_length_um"] / truth["crack_length_um"] - 1,
            "A_err": s["solid_area_um2"] / truth["solid_area_um2"] - 1,
            "image_only": float(agree["image_only"]), "truth_only": float(agree["truth_only"]),
            "islands": bool(a.segmentation.islands)}


def read(folder: Path, **options) -> list[dict]:
    """Every saved render in ``folder`` read with ``crackvision.analyze(**options)``."""
    import inspect

    import crackvision

    known = inspect.signature(crackvision.analyze).parameters
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"crackvision.analyze has no option {', '.join(unknown)}")
    paths = sorted(folder.glob("*.npz"))
    if not paths:
        raise FileNotFoundError(f"no saved renders in {folder} (run 'build' first)")
    return [read_one(p, **options) for p in paths]


def verdict(before: list[dict], after: list[dict], *, min_gain=0.015) -> dict:
    """The paired statistics of two readings of the same states, and whether ``after``
    passes the criteria (module docstring)."""
    b = {r["state"]: r for r in before}
    a = {r["state"]: r for r in after}
    states = sorted(set(a) & set(b))
    if not states or len(states) != len(a) or len(states) != len(b):
        raise ValueError("the two readings must cover the same states")

    def col(rows, key):
        return np.array([abs(rows[s][key]) for s in states], float)

    nb, na = col(b, "N_err"), col(a, "N_err")
    if not (np.isfinite(nb).all() and np.isfinite(na).all()):
        raise ValueError("a state has no N in one of the readings")
    moved = np.abs(na - nb) > SAME
    out = {"states": len(states),
           "median_N": (float(np.median(nb)), float(np.median(na))),
           "mean_N": (float(nb.mean()), float(na.mean())),
           "worst_N": (float(nb.max()), float(na.max())),
           "median_L": (float(np.median(col(b, "L_err"))), float(np.median(col(a, "L_err")))),
           "median_A": (float(np.median(col(b, "A_err"))), float(np.median(col(a, "A_err")))),
           "image_only": (float(np.median(col(b, "image_only"))),
                          float(np.median(col(a, "image_only")))),
           "truth_only": (float(np.median(col(b, "truth_only"))),
                          float(np.median(col(a, "truth_only")))),
           "better": int(np.count_nonzero(moved & (na < nb))),
           "worse": int(np.count_nonzero(moved & (na > nb)))}
    checks = {"median |N| falls": out["median_N"][1] <= out["median_N"][0] - min_gain,
              "mean |N| does not rise": out["mean_N"][1] <= out["mean_N"][0],
              "worst |N| does not rise": out["worst_N"][1] <= out["worst_N"][0],
              "median |L_c| does not rise": out["median_L"][1] <= out["median_L"][0],
              "more better than worse": out["better"] > out["worse"]}
    out["checks"] = checks
    out["passes"] = all(checks.values())
    return out


def _report(v: dict) -> str:
    lines = [f"{v['states']} states, paired (before -> after):", "",
             "| statistic | before | after |", "|---|---|---|"]
    for key, label in (("median_N", "median \\|N/N_cells - 1\\|"),
                       ("mean_N", "mean \\|N/N_cells - 1\\|"),
                       ("worst_N", "worst \\|N/N_cells - 1\\|"),
                       ("median_L", "median \\|L_c error\\|"),
                       ("median_A", "median \\|solid area error\\|"),
                       ("image_only", "median image-only share"),
                       ("truth_only", "median truth-only share")):
        lines.append(f"| {label} | {v[key][0]:.1%} | {v[key][1]:.1%} |")
    lines += ["", f"Better {v['better']}, worse {v['worse']} (a move under "
              f"{SAME:.1%} is neither).", ""]
    lines += [f"- {name}: {'yes' if ok else 'NO'}" for name, ok in v["checks"].items()]
    lines += ["", "PASSES the criteria." if v["passes"] else "Does NOT pass the criteria."]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="\n\n".join(__doc__.split("\n\n")[1:]))
    sub = p.add_subparsers(dest="step", required=True)
    b = sub.add_parser("build", help="simulate and render the panel into --dir")
    b.add_argument("--dir", type=Path, required=True)
    b.add_argument("--seed", type=int, default=None,
                   help="DEM seed of every state (default: each set's own)")
    r = sub.add_parser("read", help="read every saved render with this checkout's crackvision")
    r.add_argument("--dir", type=Path, required=True)
    r.add_argument("--out", type=Path, required=True, help="per-state rows (JSON)")
    r.add_argument("options", nargs="*", metavar="NAME=VALUE",
                   help="crackvision.analyze options, e.g. bridge=4")
    c = sub.add_parser("compare", help="paired statistics and the criteria")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    c.add_argument("--min-gain", type=float, default=0.015,
                   help="least fall of the median |N error| (default 0.015)")
    c.add_argument("--title", default=None,
                   help="with --out: a heading naming the change and the panel")
    c.add_argument("--out", type=Path, default=None,
                   help="also append the report to this Markdown file")
    args = p.parse_args(argv)
    try:
        if args.step == "build":
            print(f"{build(args.dir, seed=args.seed)} renders made in {args.dir}")
        elif args.step == "read":
            rows = read(args.dir, **param_overrides(args.options))
            write_text_atomic(args.out, json.dumps(rows, indent=1))
            print(f"{len(rows)} states read into {args.out}")
        else:
            v = verdict(json.loads(args.before.read_text()), json.loads(args.after.read_text()),
                        min_gain=args.min_gain)
            text = _report(v)
            print(text)
            if args.out is not None:
                title = args.title or f"{args.before.name} -> {args.after.name}"
                old = args.out.read_text() if args.out.exists() else ""
                write_text_atomic(args.out, f"{old}\n## {title}\n\n{text}\n" if old
                                  else f"## {title}\n\n{text}\n")
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
