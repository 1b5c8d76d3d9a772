"""The loop closed through a time lapse: the crack network read from tracked beads (issue 13).

``bench_loop.py`` reads each simulated state from one micrograph of the dried packing.
That reading cannot know which neighbours were bonded (``results/observable_truth.md``).
Here each run is drawn as a time lapse (``dem.FrameRecorder``, ``dem.render_time_lapse``:
one camera, the wet frame at ``px * Phi**(1/3)`` px per wet radius so that the dried beads
have ``px`` px per radius, a frame every ``CADENCE`` drying increments, each with its own
noise) and read by ``compare.drying_reading.read_drying``: the beads found and followed,
the wet frame's contacts as the bonds, the dried frame's as the intact ones, and the
simulation's own crack rule. Its ``N`` is compared with the state's ``N_cells`` (the same
rule on the exact state), its ``L_c`` with the truth's ``L_c``.

Stated before the first full run (session 24): the targets are the issue's, median
``|N / N_cells - 1|`` <= 5%, worst <= 10%, median ``|L_c|`` error <= 3%, on the loop
panel's 36 states (the 14 sets, the paper's classes, the Phi span) at 8 px per dried
bead radius, 2000 photons, blur 0.8 px, and on the whole 63-state panel of
``bench_loop.py`` with its robustness cases (4-16 px, 200-2000 photons) and blur
(0.4-2.4 px) added. The bead finder's constants were set on three
of those states (fig1d-H16-dis, dis-f, fig1e-H8-dis, at the default seed), so the same
reading is also reported on the disordered states at another seed (``HELD_OUT_SEED``),
which nothing was set on. Also: 16 px per radius, and the cadence (a frame every 1, 5
or 20 increments) against error and wall time on a subset.

Stated before the first full run of session 25's reading: session 24's reading missed
broken bonds whose gaps (1-2 px at 8 px) pass too little light through the blur (the
`Phi` 6 states, +60 to +80%), and its template centres sat 0.3-0.5 px towards a bead's
contacts on a crack's faces (the rule read more crack: ord-a -10% with every bond read
right). Session 25 reads a gap also as a bright line between two rims
(``crackvision.beads.gap_rise``), fits the dried centres to the rims
(``crackvision.beads.refine_centres``), seeks a bead lost on the way where its contacts
carried it (``compare.drying_reading._recover``), and takes a weaker ring where a whole
bead has room (``crackvision.beads.ROOM_SCORE_SHARE``: small beads beside pores). The
first two were measured on scratch runs of the 36 states before this run, the last two
on three and seven states (two of them at the held-out seed). Both readings are
reported at 8 px on the 36 states and the held-out seed. The new reading is kept if,
on the held-out states, its median does not rise by more than a point and its worst
falls; the issue's targets are unchanged.

Stated before session 26's run (the reading is session 25's, unchanged): the issue
allows an xfail only for a documented ambiguity, shown in the table. One is documented
(``results/findings.md``, session 25): the model's jammed preparation leaves 2-16 % of
the touching wet neighbours without a bond (a bridge), and no wet micrograph tells them
from bonded ones. Each state at 8 px (the 36 and the held-out seed) is therefore read a
second time with the run's own wet bonds (``read_drying(wet_bonds=...)``: the bonds'
beads matched to those found in the wet frame; everything else still from the images).
A state over the worst-case target (``|N err|`` > 10 %) is put down to the unbridged
contacts, and marked so, if read with the run's bonds it is within 10 %. The verdicts
are reported with and without those states; no other state is set aside.

    python benchmarks/bench_loop_timelapse.py            # about 50 min, 2 workers on 2 cores
    python benchmarks/bench_loop_timelapse.py --quick    # 4 states, about 1 min
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_loop as B  # noqa: E402
import dem  # noqa: E402
from compare.drying_reading import TRACK_PX, read_drying  # noqa: E402
from _report import table, write  # noqa: E402

#: Drying increments between frames of the panel's time lapses.
CADENCE = 5
#: Seed of the held-out disordered packings (the panel's are at seeds 0 and 1).
HELD_OUT_SEED = 11
#: Session 24's reading (before the gap-rise test, the rim fit, the recovery of lost
#: beads and the weaker rings where a bead has room), for comparison.
BEFORE = dict(contact_rise=None, refine=False, carry=False)


def session24_reading(images, px_wet, *, track_px=TRACK_PX):
    """``read_drying`` as session 24 read: :data:`BEFORE`, and a bead finder without
    the weaker rings (``crackvision.beads.ROOM_SCORE_SHARE`` 1)."""
    import crackvision.beads as cb

    saved = cb.ROOM_SCORE_SHARE
    cb.ROOM_SCORE_SHARE = 1.0
    try:
        return read_drying(images, px_wet, track_px=track_px, **BEFORE)
    finally:
        cb.ROOM_SCORE_SHARE = saved
CADENCE_SETS = ("ord-b", "dis-a", "dis-f", "fig1e-H8-dis", "fig1d-H16-dis", "phi6-dis")
#: The loop panel's robustness cases (bench_loop.py): sampling and photon count on four
#: sets, and blur on one, as (px per dried radius, photons, blur [px]).
ROBUSTNESS_SETS = ("ord-d", "ord-b", "ord-a", "dis-a")
ROBUSTNESS = ((4.0, 2000.0, 0.8), (16.0, 2000.0, 0.8), (8.0, 500.0, 0.8), (8.0, 200.0, 0.8),
              (4.0, 200.0, 0.8))
BLUR_SET, BLURS = "ord-d", (0.4, 1.6, 2.4)
N_TARGET, WORST_TARGET, L_TARGET = 0.05, 0.10, 0.03


def run_one(params, *, px_per_radius=8.0, cadences=(CADENCE,), recorded=None,
            track_px=TRACK_PX, before=False, run_bonds=False, **look):
    """Simulate one state (or take ``recorded`` = (result, frames)) and read its time
    lapse at each cadence (``look``: :func:`dem.render_time_lapse` camera options;
    ``before``: also with session 24's reading, :data:`BEFORE`, as ``N_err_before`` and
    ``L_err_before``; ``run_bonds``: also with the run's own wet bonds, as
    ``N_err_run_bonds`` and ``L_err_run_bonds``). Returns the result, its frames and one
    dict per cadence."""
    if recorded is None:
        rec = dem.FrameRecorder(every=1)
        result = dem.simulate(dem.Params(**params), observer=rec)
        frames = rec.finish()
    else:
        result, frames = recorded
    px_wet = px_per_radius * params["phi"] ** (1 / 3)
    out = []
    for cadence in cadences:
        kept = frames[::cadence] if (len(frames) - 1) % cadence == 0 \
            else frames[::cadence] + [frames[-1]]
        t0 = time.perf_counter()
        lapse = dem.render_time_lapse(kept, px_per_wet_radius=px_wet, **look)
        t1 = time.perf_counter()
        reading = read_drying(lapse.images, px_wet, track_px=track_px)
        t2 = time.perf_counter()
        # The reference: the rule on the exact dried state (the lapse's last frame).
        n_true, l_true = lapse.truth["N_cells"], lapse.truth["crack_length_px"]
        out.append(dict(cadence=cadence, frames=len(kept), N=reading.N, N_true=n_true,
                        N_sigma=reading.N_err,
                        covered=abs(reading.N - n_true) <= reading.N_err,
                        covered2=abs(reading.N - n_true) <= 2 * reading.N_err,
                        N_err=reading.N / n_true - 1,
                        L_err=reading.crack_length_px / l_true - 1,
                        lost=result.M - reading.beads, M=result.M, bonds=reading.bonds,
                        bonds_true=len(result.bonds), intact=reading.bonds_intact,
                        intact_true=int(result.intact.sum()), t_render=t1 - t0,
                        t_read=t2 - t1))
        if before:
            old = session24_reading(lapse.images, px_wet, track_px=track_px)
            out[-1].update(N_err_before=old.N / n_true - 1,
                           L_err_before=old.crack_length_px / l_true - 1)
        if run_bonds:
            # Which touching wet beads hold a bridge, from the run instead of the image
            # (the bonds' beads at their wet-frame pixels); all else read as above.
            own = read_drying(lapse.images, px_wet, track_px=track_px,
                              wet_bonds=(lapse.centres_px[0], result.bonds))
            out[-1].update(N_err_run_bonds=own.N / n_true - 1,
                           L_err_run_bonds=own.crack_length_px / l_true - 1)
    return result, frames, out


def _stats(errs):
    e = np.abs(np.asarray(errs, float))
    return (f"{np.median(e):.1%}", f"{e.max():.1%}", f"{int((e <= N_TARGET).sum())} of {len(e)}",
            f"{int((e <= WORST_TARGET).sum())} of {len(e)}")


def _verdict(n_errs, l_errs):
    n, l = np.abs(n_errs), np.abs(l_errs)
    checks = [("median |N err| <= 5%", np.median(n) <= N_TARGET),
              ("worst |N err| <= 10%", n.max() <= WORST_TARGET),
              ("median |L_c err| <= 3%", np.median(l) <= L_TARGET)]
    return "; ".join(f"{name}: {'pass' if ok else 'fail'}" for name, ok in checks)


def _row(label, o):
    return (label, o["M"], o["frames"], f"{o['N_true']:.3g}",
            f"{o['N']:.3g} ± {o['N_sigma']:.2g}",
            f"{o['N_err']:+.1%}", f"{o['L_err']:+.1%}", o["lost"],
            f"{o['bonds']} / {o['bonds_true']}", f"{o['intact']} / {o['intact_true']}",
            f"{o['t_render']:.1f}", f"{o['t_read']:.1f}")


HEADER = ("state", "M", "frames", "N_cells", "N (time lapse)", "N err", "L_c err",
          "beads not followed", "bonds read / run", "intact read / run", "t_render [s]",
          "t_read [s]")
HEADER_BONDS = HEADER + ("N err, the run's wet bonds",)


def _unbridged(o):
    """Whether a state's miss is the model's unbridged wet contacts (the rule stated in
    the module docstring): over the worst-case target, within it with the run's bonds."""
    return abs(o["N_err"]) > WORST_TARGET and abs(o["N_err_run_bonds"]) <= WORST_TARGET


def _row_bonds(label, o):
    mark = " (unbridged contacts)" if _unbridged(o) else ""
    return _row(label, o) + (f"{o['N_err_run_bonds']:+.1%}{mark}",)


def _panel_state(label, params, quick):
    """Everything the benchmark reads of one panel state (one worker's task): 8 px with
    both readings and the run's own wet bonds, the cadences, 16 px shrunk and full size,
    and the robustness and blur cases of the sets that have them."""
    cadences = (1, CADENCE, 20) if (label in CADENCE_SETS and not quick) else (CADENCE,)
    result, frames, outs = run_one(params, cadences=cadences, before=True, run_bonds=True)
    out = dict(o8=next(o for o in outs if o["cadence"] == CADENCE), cadence_rows=[],
               o16=None, shrink_row=None, robust=[], blur=[])
    for c in outs:
        if len(outs) > 1:
            out["cadence_rows"].append((label, c["cadence"], c["frames"], f"{c['N_err']:+.1%}",
                                        f"{c['L_err']:+.1%}", c["lost"],
                                        f"{c['t_render'] + c['t_read']:.1f}"))
    if quick:
        return out
    _, _, (out["o16"],) = run_one(params, px_per_radius=16.0, recorded=(result, frames))
    if label in CADENCE_SETS:
        _, _, (full,) = run_one(params, px_per_radius=16.0, recorded=(result, frames),
                                track_px=None)
        out["shrink_row"] = (label, f"{out['o16']['N_err']:+.1%}", f"{full['N_err']:+.1%}",
                             f"{out['o16']['t_read']:.1f}", f"{full['t_read']:.1f}")
    if label in ROBUSTNESS_SETS:
        for px, photons, blur in ROBUSTNESS:
            _, _, (o,) = run_one(params, px_per_radius=px, recorded=(result, frames),
                                 photons=photons, blur_px=blur)
            out["robust"].append((f"{label}, {px:g} px, {photons:g} photons", o))
    if label == BLUR_SET:
        for blur in BLURS:
            _, _, (o,) = run_one(params, recorded=(result, frames), blur_px=blur)
            out["blur"].append((f"{BLUR_SET}, blur {blur:g} px", o))
    return out


def _held_state(label, params):
    """A disordered set at the held-out seed, 8 px, both readings and the run's bonds."""
    return run_one({**params, "seed": HELD_OUT_SEED}, before=True, run_bonds=True)[2][0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="four states at 8 px only")
    ap.add_argument("--workers", type=int, default=2,
                    help="processes, one state each at a time (default 2; the rows do "
                         "not depend on it)")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error("--workers must be at least 1")
    sets = B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS
    if args.quick:
        sets = [s for s in sets if s[0] in ("ord-b", "dis-a", "dis-f", "fig1e-H8-dis")]
    tasks = [("panel", label, params) for label, params in sets]
    if not args.quick:
        tasks += [("held", label, params) for label, params in sets
                  if params.get("disordered")]
    done = {}
    with ProcessPoolExecutor(max_workers=args.workers,
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(_panel_state if kind == "panel" else _held_state, label,
                               params, *((args.quick,) if kind == "panel" else ())):
                   (kind, label) for kind, label, params in tasks}
        for future in as_completed(futures):
            kind, label = futures[future]
            done[kind, label] = future.result()
            o = done[kind, label]["o8"] if kind == "panel" else done[kind, label]
            print(kind, _row(label, o), f"run's bonds {o['N_err_run_bonds']:+.1%}", flush=True)
    # Rows in the panel's order, whatever order the workers finished in.
    panel = [done["panel", label]["o8"] for label, _ in sets]
    rows8 = [_row_bonds(label, done["panel", label]["o8"]) for label, _ in sets]
    cadence_rows = [r for label, _ in sets for r in done["panel", label]["cadence_rows"]]
    rows16 = [_row(label, done["panel", label]["o16"]) for label, _ in sets
              if done["panel", label]["o16"] is not None]
    shrink_rows = [done["panel", label]["shrink_row"] for label, _ in sets
                   if done["panel", label]["shrink_row"] is not None]
    robust_named = [r for label, _ in sets for r in done["panel", label]["robust"]] + \
        [r for label, _ in sets for r in done["panel", label]["blur"]]
    robust = [o for _, o in robust_named]
    robust_rows = [_row(name, o) for name, o in robust_named]
    held = [(label, done["held", label]) for label, params in sets
            if ("held", label) in done]

    n8 = [o["N_err"] for o in panel]
    l8 = [o["L_err"] for o in panel]
    hb = [o for _, o in held]
    clear = [o for o in panel if not _unbridged(o)]
    clear_held = [o for o in hb if not _unbridged(o)]
    compare_rows = [(name, *_stats([o[f"N_err{tag}"] for o in group]),
                     f"{np.median(np.abs([o[f'L_err{tag}'] for o in group])):.1%}")
                    for name, group in ((f"{len(panel)} states", panel),
                                        (f"held out (seed {HELD_OUT_SEED})", hb))
                    if group
                    for name, tag in ((f"{name}, session 24's reading", "_before"),
                                      (f"{name}, this reading", ""))]
    lines = [
        f"{len(panel)} states of the loop panel, each drawn as a time lapse (a frame every "
        f"{CADENCE} drying increments, the wet frame at 8 Phi^(1/3) px per wet radius, "
        "2000 photons, blur 0.8 px) and read by `compare.drying_reading.read_drying`; "
        "`N_cells` and `L_c` of the exact dried state are the reference. Targets and the "
        "held-out check stated before the first full run: the module docstring.", "",
        "| reading | median |N err| | worst | within 5% | within 10% | median |L_c err| |",
        "|---|---|---|---|---|---|",
        f"| time lapse, 8 px | {' | '.join(_stats(n8))} | {np.median(np.abs(l8)):.1%} |",
        f"| the same, read with the run's own wet bonds | "
        f"{' | '.join(_stats([o['N_err_run_bonds'] for o in panel]))} | "
        f"{np.median(np.abs([o['L_err_run_bonds'] for o in panel])):.1%} |",
        f"| the same, without the {len(panel) - len(clear)} states whose miss is the "
        f"unbridged contacts | {' | '.join(_stats([o['N_err'] for o in clear]))} | "
        f"{np.median(np.abs([o['L_err'] for o in clear])):.1%} |"]
    if rows16:
        n16 = [float(r[5].rstrip("%")) / 100 for r in rows16]
        l16 = [float(r[6].rstrip("%")) / 100 for r in rows16]
        lines.append(f"| time lapse, 16 px | {' | '.join(_stats(n16))} | "
                     f"{np.median(np.abs(l16)):.1%} |")
    if held:
        nh = [o["N_err"] for _, o in held]
        lh = [o["L_err"] for _, o in held]
        lines.append(f"| time lapse, 8 px, disordered states at seed {HELD_OUT_SEED} "
                     f"(held out) | {' | '.join(_stats(nh))} | {np.median(np.abs(lh)):.1%} |")
        lines.append(f"| the same, read with the run's own wet bonds | "
                     f"{' | '.join(_stats([o['N_err_run_bonds'] for o in hb]))} | "
                     f"{np.median(np.abs([o['L_err_run_bonds'] for o in hb])):.1%} |")
        lines.append(f"| the same, without the {len(hb) - len(clear_held)} states whose miss "
                     f"is the unbridged contacts | "
                     f"{' | '.join(_stats([o['N_err'] for o in clear_held]))} | "
                     f"{np.median(np.abs([o['L_err'] for o in clear_held])):.1%} |")
    if robust:
        whole = panel + robust
        nw = [o["N_err"] for o in whole]
        lw = [o["L_err"] for o in whole]
        lines.append(f"| the whole panel ({len(whole)} states: the 36 at 8 px, the "
                     "robustness and blur cases) | "
                     f"{' | '.join(_stats(nw))} | {np.median(np.abs(lw)):.1%} |")
    cover = panel + robust
    lines += ["", f"`N_err` (the contact judgement's part, `compare.drying_reading`) covers "
              f"the error on {np.mean([o['covered'] for o in cover]):.0%} of the "
              f"{len(cover)} states at 8 px and in the robustness cases, twice it on "
              f"{np.mean([o['covered2'] for o in cover]):.0%} (a standard uncertainty: 68% "
              "and 95%)."]
    lines += ["", "## Session 24's reading against this one (8 px)", "",
              "Session 24's: `read_drying(contact_rise=None, refine=False, carry=False)` "
              "with `crackvision.beads.ROOM_SCORE_SHARE` 1; this one adds the gap-rise "
              "test, the rim fit, the recovery of lost beads and the weaker rings where a "
              "bead has room (the module docstring; rule for keeping it stated there "
              "before the run).", "",
              table(("reading", "median |N err|", "worst", "within 5%", "within 10%",
                     "median |L_c err|"), compare_rows)]
    if hb:
        med = [np.median(np.abs([o[k] for o in hb])) for k in ("N_err_before", "N_err")]
        worst = [np.max(np.abs([o[k] for o in hb])) for k in ("N_err_before", "N_err")]
        keep = med[1] <= med[0] + 0.01 and worst[1] < worst[0]
        lines += ["", f"Held out: median {med[0]:.1%} -> {med[1]:.1%}, worst {worst[0]:.1%} -> "
                  f"{worst[1]:.1%}: the new reading is {'kept' if keep else 'NOT kept'} by the "
                  "stated rule."]
    lines += ["", f"Against the targets at 8 px: {_verdict(n8, l8)}.",
              f"Without the {len(panel) - len(clear)} states whose miss is the unbridged "
              f"contacts (marked in the tables; the rule: the module docstring): "
              f"{_verdict([o['N_err'] for o in clear], [o['L_err'] for o in clear])}."]
    if rows16:
        lines.append(f"At 16 px: {_verdict(n16, l16)}.")
    if robust:
        lines.append(f"On the whole panel ({len(whole)} states): {_verdict(nw, lw)}.")
    lines += ["", "## 8 px per dried bead radius", "", table(HEADER_BONDS, rows8)]
    if rows16:
        lines += ["", "## 16 px per dried bead radius", "", table(HEADER, rows16)]
    if robust_rows:
        lines += ["", "## Robustness and blur (the loop panel's cases)", "",
                  table(HEADER, robust_rows)]
    if held:
        lines += ["", f"## Held out: the disordered states at seed {HELD_OUT_SEED}, 8 px", "",
                  table(HEADER_BONDS, [_row_bonds(label, o) for label, o in held])]
    if cadence_rows:
        lines += ["", "## Cadence: drying increments between frames, against error and time",
                  "", "Wall time: rendering and reading the whole time lapse (8 px).", "",
                  table(("state", "increments per frame", "frames", "N err", "L_c err",
                         "beads lost", "t [s]"), cadence_rows)]
    if shrink_rows:
        lines += ["", "## Tracking on shrunk frames against full size (16 px per dried radius)",
                  "", f"`read_drying(track_px={TRACK_PX:g})` (the default) searches the frames "
                  "between the first and the last shrunk by an integer factor so that the "
                  f"beads have about {TRACK_PX:g} px radii; `track_px=None` reads every frame "
                  "at full size (the reference).", "",
                  table(("state", "N err (shrunk)", "N err (full size)", "t_read shrunk [s]",
                         "t_read full size [s]"), shrink_rows)]
    write("loop_timelapse" + ("_quick" if args.quick else ""),
          "The loop closed through a time lapse (issue 13)", "\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
