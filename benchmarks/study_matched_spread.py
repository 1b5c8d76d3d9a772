"""How far one sample image's DEM state lies from other seeds of the same run (issue 13).

``crackscale reproduce --quick`` compares each embedded sample image's ``N`` with runs
matched to it: the same parameters and packing, seeds 1-4 (seeds 1 and 2 until session
22), their spread (standard deviation) taken as the DEM's error bar. The image itself
was rendered from its own seed (``dem_seed`` in ``metadata.csv``; seed 0 for every image
until session 23). This study reruns every sample's parameters (its
``<image>.truth.json``) on the image's own seed and seeds 1-7 and reports, per image:

- ``N_cells`` (the collapse's observable) of each seed, the image's own first, their
  geometric mean, and the sd of ``ln N_cells`` over the 8 seeds (one run's chaos)
  against the sd that seeds 1 and 2 alone give (what ``--quick`` used until session 22);
- where the image's own state lies among them: its rank and its distance from
  the mean of the other seven in units of their sd;
- the image analysis's share: ``N`` read from the image over its own state's
  ``N_cells`` (``reproduce``'s ``N image/truth``; needs the sample data's bead radius).

The image's own seed is the committed sample (``make_sample_data.py --check``
regenerates it bit for bit), so its value reproduces the sample's truth.

    python benchmarks/study_matched_spread.py [--seeds 8] [--workers 2]   # ~8 min
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import _report

DATA = Path(__file__).resolve().parents[1] / "compare" / "data"


def _run(job):
    import dem
    from compare.rows import simulation_row

    image, seed = job
    params = json.loads((DATA / image).with_suffix(".truth.json").read_text())["params"]
    params["seed"] = seed
    p = dem.Params(**params)
    row = simulation_row(dem.simulate(p), params=p)
    return image, seed, float(row["N_cells"])


def _image_n(meta):
    """``N`` read from a sample image as ``reproduce`` reads it (bead radius, pixel size
    and packing fraction from the metadata)."""
    import crackvision

    kwargs = {"bead_radius": float(meta["bead_radius_um"]),
              "spacing": float(meta["pixel_size_um"])}
    for key in ("packing_fraction", "packing_fraction_err"):
        if meta.get(key):
            kwargs[key] = float(meta[key])
    return crackvision.analyze(DATA / meta["image"], **kwargs).N


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=8,
                    help="the image's own seed and seeds 1..K-1 per image (default 8)")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    args = ap.parse_args(argv)
    if args.seeds < 4:
        ap.error("--seeds must be at least 4")
    meta = list(csv.DictReader((DATA / "metadata.csv").open()))
    # The image's own seed first (key 0 below), then seeds 1..K-1.
    own = {m["image"]: int(m.get("dem_seed") or 0) for m in meta}
    if any(0 < s < args.seeds for s in own.values()):
        ap.error("an image's own seed is among seeds 1..K-1: lower --seeds")
    jobs = [(m["image"], own[m["image"]] if s == 0 else s) for m in meta
            for s in range(args.seeds)]
    with ProcessPoolExecutor(args.workers) as ex:
        out = list(ex.map(_run, jobs))
    rows = []
    for m in meta:
        v = {(0 if s == own[img] else s): n for img, s, n in out if img == m["image"]}
        logs = [math.log(v[s]) for s in sorted(v)]
        mean = sum(logs) / len(logs)
        sd = math.sqrt(sum((x - mean) ** 2 for x in logs) / (len(logs) - 1))
        sd12 = abs(logs[1] - logs[2]) / math.sqrt(2)  # sd of two values
        others = logs[1:]
        mo = sum(others) / len(others)
        so = math.sqrt(sum((x - mo) ** 2 for x in others) / (len(others) - 1))
        rank = sorted(v.values()).index(v[0]) + 1
        n_img = _image_n(m)
        rows.append((m["image"], m["packing"], own[m["image"]],
                     ", ".join(f"{v[s]:.1f}" for s in sorted(v)),
                     math.exp(mean), sd, sd12, f"{rank} of {len(v)}", (logs[0] - mo) / so,
                     n_img / v[0]))
    body = [__doc__.split("\n\n")[1], "",
            _report.table(("image", "packing", "own seed", "N_cells: own seed, seeds 1..",
                           "geometric mean", "sd ln N (all seeds)", "sd ln N (seeds 1, 2)",
                           "own state's rank", "own state vs the rest [sd]",
                           "N image / N_cells (own state)"), rows)]
    _report.write("matched_spread", "One sample state against other seeds of its run",
                  "\n".join(body))
    return 0


if __name__ == "__main__":
    main()
