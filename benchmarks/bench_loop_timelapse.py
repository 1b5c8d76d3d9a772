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

Stated before session 27's run (written after a scratch run of the new recovery on
nine states: dis-f, dis-a, dis-e, fig1e-H16-dis, phi1.5-ord5, phi6-ord5 and phi6-dis at
seed 1, dis-f and phi6-dis at seed 11). Session 27 seeks a bead lost on the way up to
``RECOVER_REACH`` radii from its prediction among the dried beads clear of the followed
ones, and then as a weaker ring (``compare.drying_reading._recover``). It is compared
with session 26's reading (the search within half a radius only) at 8 px, and kept if,
on the held-out states (seed 11, and seed 12, which no session had read), the median
``|N err|`` rises by at most a point, no fewer are within 10 %, and under a tenth of the
beads it places that session 26's did not lie over half a radius from their true dried
positions (session 26's criterion in ``study_recover_reach.py``). A second documented
ambiguity is allowed for the xfail: bonds broken but closed to under the crack rule's
``min_crack_gap`` (0.1 radii), which the rule itself calls closed ("no crack in an
image") and no frame of the lapse shows open (session 27's scratch: those of phi6-ord5
and phi6-dis never open wider in any frame). A state over 10 % is put down to them,
and marked so, if it is within 10 % of ``N_cells`` with those bonds counted intact
(``N_visible``). Verdicts are given with all states, without the unbridged ones, and
without both kinds.

Stated before session 28's run (written after scratch reads of ten recorded states: the
nine of session 27's scratch and fig1e-H16-dis at seed 12). The finder misses weakly
ringing beads of compressed wet packings: at ``delta_hat`` 0.36 the wet beads sit
1.5-1.6 radii apart, so no spot in the packing is ``crackvision.beads.ROOM`` (1.7 radii)
from every strong bead, and the weaker-ring rule never applies there. Session 28 measures
the room against the strong beads' own median spacing (``ROOM_OF_SPACING`` of it where
that is less than ``ROOM``; a no-op for packings whose beads sit 1.9 or more radii apart,
so in every dried frame). It is compared with session 27's reading (room ``ROOM`` alone,
``session27_reading``) at 8 px, and kept by session 27's rule on the held-out states:
the median ``|N err|`` rises by at most a point, no fewer are within 10 %, and under a
tenth of the beads it follows that session 27's did not lie over half a radius from
their true dried positions. The held-out states are seeds 11 and 12, both read before
(by session 27's reading, and in scratch by this one at seed 12 on fig1e-H16-dis), and
seed 13, whose `N` no session has read (a scratch count of the finder's misses on the
wet frames of two seed-13 packings, 3 against 12 beads, was seen before this was
written). The verdict at seed 13 is reported on its own. The targets and the rules for
setting a state aside are unchanged. (After the run: at 4 px per radius and under 2.4 px
of blur the found centres of dried beads sit closer than the beads, so some dried frames
there read differently too; ``results/findings.md``, session 28.)

    python benchmarks/bench_loop_timelapse.py            # about 70 min, 2 workers on 2 cores
    python benchmarks/bench_loop_timelapse.py --quick    # 4 states, about 1 min
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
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
#: The held-out seeds read: ``HELD_OUT_SEED`` and those first read in sessions 27 and 28.
HELD_OUT_SEEDS = (HELD_OUT_SEED, 12, 13)
#: The reading the current one is compared with (``previous_reading``).
PREVIOUS = "session 27"


@contextmanager
def _finder_before_session28():
    """The finder as before session 28: a weaker ring is a bead only where it is
    ``crackvision.beads.ROOM`` radii from every strong bead, however closely the
    packing's beads sit (room not measured against their spacing)."""
    import crackvision.beads as cb

    saved = cb.ROOM_OF_SPACING
    cb.ROOM_OF_SPACING = np.inf
    try:
        yield
    finally:
        cb.ROOM_OF_SPACING = saved


def session26_reading(images, px_wet, *, track_px=TRACK_PX):
    """``read_drying`` as session 26 read: a bead lost on the way sought within half a
    radius of its prediction, among every dried bead no track took, and nowhere else
    (and the finder as before session 28)."""
    import compare.drying_reading as dr

    saved = dr._recover
    dr._recover = lambda p, f, b, r, search=None: saved(p, f, b, r, reach=0.5, clear=0.0)
    try:
        with _finder_before_session28():
            return read_drying(images, px_wet, track_px=track_px)
    finally:
        dr._recover = saved


def session27_reading(images, px_wet, *, track_px=TRACK_PX):
    """``read_drying`` as session 27 read: the finder as before session 28."""
    with _finder_before_session28():
        return read_drying(images, px_wet, track_px=track_px)


#: The reading this one is compared with.
previous_reading = session27_reading


def thinned(frames, cadence):
    """Every ``cadence``-th recorded frame, the wet one first and the dried one always
    last: the time lapse a camera taking a frame every ``cadence`` increments sees."""
    kept = list(frames[::cadence])
    return kept if (len(frames) - 1) % cadence == 0 else kept + [frames[-1]]


def visible_cells(frame):
    """``N_cells`` of a recorded frame with the broken bonds closed to under the crack
    rule's ``min_crack_gap`` counted intact: what the rule itself calls closed."""
    from dem.crack_size import CRACK_RULE
    from dem.time_lapse import _last_frame_truth

    pos, radii = np.asarray(frame["positions"], float), np.asarray(frame["radii"], float)
    bonds = np.asarray(frame["bonds"], np.int64).reshape(-1, 2)
    gap = np.linalg.norm(pos[bonds[:, 0]] - pos[bonds[:, 1]], axis=1) - radii[bonds].sum(1)
    intact = np.asarray(frame["intact"], bool) | (gap < CRACK_RULE["min_crack_gap"]
                                                  * radii.mean())
    # The time lapse's own truth (the rule on the exact frame), with those bonds intact.
    return _last_frame_truth(dict(frame, intact=intact), 1.0, 1.0)["N_cells"]


def _placed(reading, lapse, px_wet):
    """(M,) the distance [dried radii] of each true bead's dried position as read from
    its true one: NaN where no wet bead was found within half a radius of it, or the one
    found was not followed. Per true bead, so that two readings that find different wet
    beads compare."""
    from crackvision.tracking import link

    truth = link(reading.positions[0], lapse.centres_px[0], 0.5 * px_wet)
    off = np.full(len(lapse.centres_px[0]), np.nan)
    ok = truth >= 0
    off[truth[ok]] = np.linalg.norm(reading.positions[-1, ok]
                                    - lapse.centres_px[-1][truth[ok]],
                                    axis=1) / reading.radius_dried_px
    return off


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
    ``before``: also with the previous reading, :func:`previous_reading`, as
    ``N_err_before`` and ``L_err_before``, and the beads this reading places that it did
    not, ``added``, with those over half a radius from their true positions,
    ``added_wrong``; ``run_bonds``: also with the run's own wet bonds, as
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
        kept = thinned(frames, cadence)
        t0 = time.perf_counter()
        lapse = dem.render_time_lapse(kept, px_per_wet_radius=px_wet, **look)
        t1 = time.perf_counter()
        reading = read_drying(lapse.images, px_wet, track_px=track_px)
        t2 = time.perf_counter()
        # The reference: the rule on the exact dried state (the lapse's last frame).
        n_true, l_true = lapse.truth["N_cells"], lapse.truth["crack_length_px"]
        n_visible = visible_cells(kept[-1])
        out.append(dict(cadence=cadence, frames=len(kept), N=reading.N, N_true=n_true,
                        N_sigma=reading.N_err,
                        covered=abs(reading.N - n_true) <= reading.N_err,
                        covered2=abs(reading.N - n_true) <= 2 * reading.N_err,
                        N_err=reading.N / n_true - 1,
                        L_err=reading.crack_length_px / l_true - 1,
                        lost=result.M - reading.beads, M=result.M, bonds=reading.bonds,
                        bonds_true=len(result.bonds), intact=reading.bonds_intact,
                        intact_true=int(result.intact.sum()), t_render=t1 - t0,
                        t_read=t2 - t1, N_err_visible=reading.N / n_visible - 1))
        if before:
            old = previous_reading(lapse.images, px_wet, track_px=track_px)
            now_off, old_off = _placed(reading, lapse, px_wet), _placed(old, lapse, px_wet)
            added = np.isfinite(now_off) & ~np.isfinite(old_off)
            out[-1].update(N_err_before=old.N / n_true - 1,
                           L_err_before=old.crack_length_px / l_true - 1,
                           added=int(added.sum()),
                           added_wrong=int((added & (now_off > 0.5)).sum()))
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
HEADER_BONDS = HEADER + ("N err, the run's wet bonds", "N err against N_visible")


def _unbridged(o):
    """Whether a state's miss is the model's unbridged wet contacts (the rule stated in
    the module docstring): over the worst-case target, within it with the run's bonds."""
    return abs(o["N_err"]) > WORST_TARGET and abs(o["N_err_run_bonds"]) <= WORST_TARGET


def _hairline(o):
    """Whether a state's miss is its broken bonds closed under ``min_crack_gap`` (the
    rule stated in the module docstring): over the worst-case target, not unbridged, and
    within the target of ``N_visible``."""
    return (abs(o["N_err"]) > WORST_TARGET and not _unbridged(o)
            and abs(o["N_err_visible"]) <= WORST_TARGET)


def _row_bonds(label, o):
    mark = (" (unbridged contacts)" if _unbridged(o) else
            " (hairline closures)" if _hairline(o) else "")
    return _row(label, o) + (f"{o['N_err_run_bonds']:+.1%}", f"{o['N_err_visible']:+.1%}{mark}")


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


def _held_state(label, params, seed):
    """A disordered set at a held-out seed, 8 px, both readings and the run's bonds."""
    return run_one({**params, "seed": seed}, before=True, run_bonds=True)[2][0]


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
    tasks = [("panel", label, params, args.quick) for label, params in sets]
    if not args.quick:
        tasks += [(seed, label, params, seed) for seed in HELD_OUT_SEEDS
                  for label, params in sets if params.get("disordered")]
    done = {}
    with ProcessPoolExecutor(max_workers=args.workers,
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(_panel_state if kind == "panel" else _held_state, label,
                               params, extra): (kind, label)
                   for kind, label, params, extra in tasks}
        for future in as_completed(futures):
            kind, label = futures[future]
            done[kind, label] = future.result()
            o = done[kind, label]["o8"] if kind == "panel" else done[kind, label]
            print(kind, _row(label, o), f"run's bonds {o['N_err_run_bonds']:+.1%}",
                  f"visible {o['N_err_visible']:+.1%}", flush=True)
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
    held = {seed: [(label, done[seed, label]) for label, _ in sets if (seed, label) in done]
            for seed in HELD_OUT_SEEDS}
    hb = [o for seed in HELD_OUT_SEEDS for _, o in held[seed]]

    n8 = [o["N_err"] for o in panel]
    l8 = [o["L_err"] for o in panel]

    def stats_row(name, group, key="N_err", lkey="L_err"):
        return (f"| {name} | {' | '.join(_stats([o[key] for o in group]))} | "
                f"{np.median(np.abs([o[lkey] for o in group])):.1%} |")

    def variants(name, group):
        """The rows of one group: as read, with the run's bonds, and without the states
        set aside by each stated rule."""
        clear = [o for o in group if not _unbridged(o)]
        neither = [o for o in clear if not _hairline(o)]
        return [stats_row(name, group),
                stats_row("the same, read with the run's own wet bonds", group,
                          "N_err_run_bonds", "L_err_run_bonds"),
                stats_row(f"the same, without the {len(group) - len(clear)} states whose "
                          "miss is the unbridged contacts", clear),
                stats_row(f"the same, without those and the {len(clear) - len(neither)} "
                          "whose miss is the hairline closures", neither)]

    compare_rows = [(name, *_stats([o[f"N_err{tag}"] for o in group]),
                     f"{np.median(np.abs([o[f'L_err{tag}'] for o in group])):.1%}")
                    for name, group in [(f"{len(panel)} states", panel)] +
                    [(f"held out (seed {seed})", [o for _, o in held[seed]])
                     for seed in HELD_OUT_SEEDS if held[seed]]
                    for name, tag in ((f"{name}, {PREVIOUS}'s reading", "_before"),
                                      (f"{name}, this reading", ""))]
    lines = [
        f"{len(panel)} states of the loop panel, each drawn as a time lapse (a frame every "
        f"{CADENCE} drying increments, the wet frame at 8 Phi^(1/3) px per wet radius, "
        "2000 photons, blur 0.8 px) and read by `compare.drying_reading.read_drying`; "
        "`N_cells` and `L_c` of the exact dried state are the reference. Targets, the "
        "held-out checks and the rules for setting a state aside stated before each full "
        "run: the module docstring.", "",
        "| reading | median |N err| | worst | within 5% | within 10% | median |L_c err| |",
        "|---|---|---|---|---|---|"] + variants("time lapse, 8 px", panel)
    if rows16:
        n16 = [float(r[5].rstrip("%")) / 100 for r in rows16]
        l16 = [float(r[6].rstrip("%")) / 100 for r in rows16]
        lines.append(f"| time lapse, 16 px | {' | '.join(_stats(n16))} | "
                     f"{np.median(np.abs(l16)):.1%} |")
    for seed in HELD_OUT_SEEDS:
        if held[seed]:
            lines += variants(f"time lapse, 8 px, disordered states at seed {seed} (held "
                              "out)", [o for _, o in held[seed]])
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
    lines += ["", f"## {PREVIOUS.capitalize()}'s reading against this one (8 px)", "",
              f"{PREVIOUS.capitalize()}'s: a weaker ring taken as a bead only where it is "
              "`crackvision.beads.ROOM` radii from every strong bead; this one also where "
              "it is `ROOM_OF_SPACING` of the strong beads' median spacing from them, if "
              "that is less (compressed wet packings; the module docstring, with the rule "
              "for keeping it, stated there before the run). `placed`: beads this reading "
              f"follows to the dried frame that {PREVIOUS}'s did not; `off`: of them, more "
              "than half a radius from their true dried position.", "",
              table(("reading", "median |N err|", "worst", "within 5%", "within 10%",
                     "median |L_c err|"), compare_rows)]
    for name, group in [(f"{len(panel)} states", panel), ("held out", hb)]:
        if group:
            lines.append(f"\n{name}: placed {sum(o['added'] for o in group)}, off "
                         f"{sum(o['added_wrong'] for o in group)}.")
    if hb:
        med = [np.median(np.abs([o[k] for o in hb])) for k in ("N_err_before", "N_err")]
        within = [int((np.abs([o[k] for o in hb]) <= WORST_TARGET).sum())
                  for k in ("N_err_before", "N_err")]
        added, wrong = sum(o["added"] for o in hb), sum(o["added_wrong"] for o in hb)
        keep = med[1] <= med[0] + 0.01 and within[1] >= within[0] and wrong < 0.1 * max(added, 1)
        lines += ["", f"Held out (seeds {', '.join(map(str, HELD_OUT_SEEDS))}, {len(hb)} "
                  f"states): median {med[0]:.1%} -> {med[1]:.1%}, within 10 % {within[0]} -> "
                  f"{within[1]}, {wrong} of {added} beads placed off: the new reading is "
                  f"{'kept' if keep else 'NOT kept'} by the stated rule."]
    clear = [o for o in panel if not _unbridged(o)]
    neither = [o for o in clear if not _hairline(o)]
    lines += ["", f"Against the targets at 8 px: {_verdict(n8, l8)}.",
              f"Without the {len(panel) - len(clear)} states whose miss is the unbridged "
              f"contacts (marked in the tables; the rule: the module docstring): "
              f"{_verdict([o['N_err'] for o in clear], [o['L_err'] for o in clear])}.",
              f"Without those and the {len(clear) - len(neither)} whose miss is the "
              f"hairline closures: "
              f"{_verdict([o['N_err'] for o in neither], [o['L_err'] for o in neither])}."]
    for seed in HELD_OUT_SEEDS:
        group = [o for _, o in held[seed]]
        if group:
            kept = [o for o in group if not (_unbridged(o) or _hairline(o))]
            lines.append(f"Held out, seed {seed}: "
                         f"{_verdict([o['N_err'] for o in group], [o['L_err'] for o in group])}; "
                         f"without the {len(group) - len(kept)} set aside: "
                         f"{_verdict([o['N_err'] for o in kept], [o['L_err'] for o in kept])}.")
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
    for seed in HELD_OUT_SEEDS:
        if held[seed]:
            lines += ["", f"## Held out: the disordered states at seed {seed}, 8 px", "",
                      table(HEADER_BONDS, [_row_bonds(label, o) for label, o in held[seed]])]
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
