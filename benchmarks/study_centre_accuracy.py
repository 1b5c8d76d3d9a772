"""Why the time-lapse reading fails at 4 px per bead radius (issue 13, exploration).

``bench_loop_timelapse.py`` reads the loop panel's robustness cases at 4 px per dried
bead radius 6 to 57 % short in ``N``, with few beads lost. Session 28's scratch check on
ord-a at 4 px (-33 %): 10 beads not followed, whose holes alone account for -9 %, and a
dried radius read 8 % short, where the reading reads it from its own centres. This
study measures the centres, what they do to the contacts, and the radius's share.

Each of two loop states (ord-a, dis-a: an ordered and a random packing) is dried once
and its dried frame drawn by the time-lapse camera (``dem.render_time_lapse``, the wet
frame at ``px * Phi**(1/3)`` px per wet radius) at 4, 6, 8 and 12 px per dried radius,
with and without the panel's blur (0.8 px) and at 2000 and 10^7 photons. In each image:

- the centres found (``crackvision.beads.find_beads``) and fitted to the rims
  (``refine_centres``), as the reading takes them: their median distance from the
  true centres [dried radii], and the true beads with none found within half a radius;
- beads drawn apart (a subset of the packing's beads at least 4 radii from each other,
  the rest removed): the finder's accuracy where no neighbour's rim enters its window;
- the contact judgement on the run's intact bonds (``read_contacts``, the reading's
  rule, at the true radius) with the found centres and with the exact ones: intact
  bonds read open;
- the whole time lapse read by ``compare.drying_reading.read_drying`` (a frame every 5
  increments, this camera): the dried radius it reads over the true one, ``N`` against
  the exact state's ``N_cells``, the same with the dried radius given exactly (the
  crack rule's gaps are centre distance less the radii, so a radius read short widens
  every gap), and the wall time of the reading.

No rule was stated for it; it changes nothing.

    python benchmarks/study_centre_accuracy.py        # about 1 min on 2 cores
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_loop as B  # noqa: E402
from bench_loop_timelapse import CADENCE, thinned  # noqa: E402
from _report import add_workers, spawn_map, table, write  # noqa: E402

SETS = ("ord-a", "dis-a")
#: Pixels per dried bead radius.
PXS = (4.0, 6.0, 8.0, 12.0)
#: (photons, blur [px]): the panel's camera first.
CAMERAS = ((2000.0, 0.8), (1e7, 0.8), (2000.0, 0.0))
#: Least distance between the beads kept for the isolated control [mean dried radii].
APART = 4.0


def _centre_errors(image, centres, radius):
    """Median distance [radii] of the template's and the refined centres from the true
    ``centres`` (the beads found within half a radius), and the true beads missed."""
    from crackvision.beads import find_beads, refine_centres
    from crackvision.tracking import link

    found, rings = find_beads(image, radius)
    fitted = refine_centres(image, found, rings)[0] if len(found) else found
    match = link(centres, found, 0.5 * radius)
    ok = match >= 0
    off = [np.median(np.linalg.norm(c[match[ok]] - centres[ok], axis=1)) / radius
           for c in (found, fitted)]
    return off[0], off[1], int((~ok).sum()), fitted, match


def _apart(positions, radii):
    """(M,) bool: a greedy choice of beads at least ``APART`` mean radii from each other."""
    from scipy.spatial import cKDTree

    keep = np.zeros(len(positions), bool)
    tree = cKDTree(positions)
    for i in range(len(positions)):
        near = tree.query_ball_point(positions[i], APART * radii.mean())
        keep[i] = not keep[near].any()
    return keep


def read_state(label):
    """One state, dried once, at every resolution and camera: its table rows."""
    import dem

    params = dict(B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS)[label]
    recorder = dem.FrameRecorder(every=1)
    dem.simulate(dem.Params(**params), observer=recorder)
    frames = recorder.finish()
    return [_read_drawn(label, params, frames, px, photons, blur)
            for px in PXS for photons, blur in CAMERAS]


def _read_drawn(label, params, frames, px, photons, blur):
    """The state's frames drawn at one resolution and camera, read: a table row."""
    import dem
    from compare.drying_reading import read_drying
    from crackvision.beads import GAP_RISE, read_contacts

    px_wet = px * params["phi"] ** (1 / 3)
    look = dict(photons=photons, blur_px=blur)
    wet, dried = frames[0], frames[-1]
    lapse = dem.render_time_lapse([wet, dried], px_per_wet_radius=px_wet, **look)
    image, truth = lapse.images[-1], lapse.centres_px[-1]
    radius = float(np.median(lapse.radii_px[-1]))
    template, refined, missed, fitted, match = _centre_errors(image, truth, radius)

    bonds = np.asarray(dried["bonds"], np.int64).reshape(-1, 2)
    intact = np.asarray(dried["intact"], bool)
    pairs = bonds[intact]
    exact = read_contacts(image, truth, radius, pairs, rise=GAP_RISE)
    # The same bonds between the beads found, at the found centres (renumbered).
    ok = match >= 0
    both = ok[pairs].all(axis=1)
    index = np.full(len(truth), -1)
    index[ok] = np.arange(int(ok.sum()))
    read = read_contacts(image, fitted[match[ok]], radius, index[pairs[both]],
                         rise=GAP_RISE)

    keep = _apart(np.asarray(dried["positions"]), np.asarray(dried["radii"]))
    alone = [dict(positions=np.asarray(f["positions"])[keep],
                  radii=np.asarray(f["radii"])[keep]) for f in (wet, dried)]
    lone = dem.render_time_lapse(alone, px_per_wet_radius=px_wet, **look)
    lone_template, lone_refined, _, _, _ = _centre_errors(
        lone.images[-1], lone.centres_px[-1], float(np.median(lone.radii_px[-1])))

    kept = thinned(frames, CADENCE)
    film = dem.render_time_lapse(kept, px_per_wet_radius=px_wet, **look)
    images = list(film.images)
    t0 = time.perf_counter()
    reading = read_drying(images, px_wet)
    t_read = time.perf_counter() - t0
    true_radius = float(np.median(film.radii_px[-1]))
    exact_radius = _with_dried_radius(images, px_wet, true_radius)
    return (label, f"{px:g}", f"{photons:g}", f"{blur:g}", f"{template:.3f}",
            f"{refined:.3f}", missed, f"{lone_template:.3f}", f"{lone_refined:.3f}",
            f"{int((~read).sum())} of {int(both.sum())}", f"{int((~exact).sum())} of "
            f"{len(pairs)}", f"{reading.radius_dried_px / true_radius:.3f}",
            f"{reading.N / film.truth['N_cells'] - 1:+.1%}",
            f"{exact_radius.N / film.truth['N_cells'] - 1:+.1%}",
            reading.beads_lost, f"{t_read:.1f}")


def _with_dried_radius(images, px_wet, radius):
    """``read_drying`` with the dried frame's bead radius [px] given instead of read
    from its contacts (half the median centre distance of the pairs read touching)."""
    import compare.drying_reading as dr

    saved, last = dr._frame_radius, images[-1]

    def given(image, centres, guess, pairs=None, **opts):
        r, pairs = saved(image, centres, guess, pairs, **opts)
        return (radius if image is last else r), pairs

    dr._frame_radius = given
    try:
        return dr.read_drying(images, px_wet)
    finally:
        dr._frame_radius = saved


HEADER = ("state", "px per dried radius", "photons", "blur [px]",
          "centre error, template [R]", "refined [R]", "beads missed",
          "beads apart: template [R]", "beads apart: refined [R]",
          "intact bonds read open, found centres", "the same, exact centres",
          "dried radius read / true", "N err (time lapse)", "N err, true dried radius",
          "beads not followed", "t_read [s]")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_workers(ap)
    args = ap.parse_args(argv)
    rows = [row for rows in spawn_map(read_state, list(SETS), args.workers) for row in rows]
    write("centre_accuracy", "Bead centres against resolution, noise and blur (issue 13)",
          "\n".join([
              "The dried frames of two loop states drawn by the time-lapse camera; the "
              "centres the reading takes, against the true ones, in dried bead radii "
              "(median over the beads found). Method and columns: the module docstring.",
              "", table(HEADER, rows)]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
