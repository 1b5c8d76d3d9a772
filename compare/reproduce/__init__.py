"""The main job: images and DEM sweeps through one collapse, figures and a report.

Stages (each shows a progress bar and ends with a one-line summary):

1. ``images``   — analyse the sample micrographs (:mod:`compare.data`) with crackvision into the
   experiment table (``experiments.csv``).
2. ``dem``      — every DEM run, in one process pool: the parameters that match each
   image (``matching``; ``N`` from the image against ``N_u`` from the DEM,
   ``matched.csv``); the one-at-a-time sweeps of the paper's Fig. 2d-f around
   :data:`BASE`, ordered and disordered (``simulations.csv``); a finite-size series
   (``finite_size.csv``); the gallery packings.
3. ``collapse`` — fit the scaling law to the simulations (as the paper does), to the
   images, and to both (``collapse_table.csv``, ``collapse.json``).
4. ``figures``  — collapse, sweeps, gallery (PNG and PDF) and ``report.md``.

All DEM runs go through :func:`compare.sweep.run_sweep` into one catalog
(``OUT/runs/``), costliest first, so the pool stays busy, runs shared between parts are
done once, and an interrupted ``reproduce`` resumes where it stopped. The report is
written from the tables as read back from disk, so its numbers are the tables' numbers.

Modules: :mod:`~compare.reproduce.plans` (what each mode runs),
:mod:`~compare.reproduce.images` (stage 1), :mod:`~compare.reproduce.stages` (stages
2-4), :mod:`~compare.reproduce.report` (``report.md``).
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from compare.reproduce import stages
from compare.reproduce._ui import say
from compare.reproduce.images import analyse_images, find_metadata
from compare.reproduce.plans import (BASE, MAX_N_FRACTION, PLANS, Plan,  # noqa: F401
                                     finite_size_runs, fit_mask, gallery_runs, sweep_runs)
from compare.reproduce.report import render_report
from compare.tables import aggregate_seeds, write_tables  # noqa: F401

__all__ = ["reproduce", "Outcome", "PLANS", "Plan", "default_data_dir", "find_metadata",
           "analyse_images", "fit_mask"]


def default_data_dir() -> Path:
    """The embedded sample data folder, installed with the package (:mod:`compare.data`)."""
    from compare import data

    return data.sample_dir()


@dataclass
class Stage:
    """Wall time and one-line summary of a stage."""

    name: str
    wall_s: float = 0.0
    line: str = ""


@dataclass
class Outcome:
    """What :func:`reproduce` wrote and found."""

    out: Path
    plan: Plan
    stages: list = field(default_factory=list)
    files: list = field(default_factory=list)
    fits: dict = field(default_factory=dict)
    wall_s: float = 0.0
    failed: int = 0

    def summary_lines(self) -> list[str]:
        return [f"{s.name:<9} {s.wall_s:7.1f} s  {s.line}" for s in self.stages]


def reproduce(out, *, mode: str = "quick", data=None, workers=None, progress=None,
              quiet: bool = False) -> Outcome:
    """Run the whole chain and write tables, figures and ``report.md`` into ``out``.

    Parameters
    ----------
    out : str or Path
        Output folder (created). Re-running into the same folder reuses finished runs.
    mode : {"quick", "full", "tiny"}
        See :data:`PLANS`. ``quick`` is the README's first command.
    data : str or Path, optional
        Sample-data folder; :func:`default_data_dir` by default.
    workers : int, optional
        Processes for the DEM runs; every core by default.
    progress : bool, optional
        Progress bars on stderr; by default when stderr is a terminal.
    quiet : bool
        No stage lines on stderr.

    Returns
    -------
    Outcome
    """
    if mode not in PLANS:
        raise ValueError(f"mode must be one of {sorted(PLANS)}, got {mode!r}")
    plan = PLANS[mode]
    progress = sys.stderr.isatty() if progress is None else progress
    out = Path(out).expanduser().resolve()
    out.mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(exist_ok=True)
    data_dir = Path(data) if data is not None else default_data_dir()
    res = Outcome(out=out, plan=plan)
    t_all = time.perf_counter()

    def stage(name, work):
        """Run one stage: ``work() -> (value, line)``; times it and says its line."""
        st = Stage(name)
        res.stages.append(st)
        t0 = time.perf_counter()
        value, st.line = work()
        st.wall_s = time.perf_counter() - t0
        say(f"[{st.name}] {st.line} ({st.wall_s:.1f} s)", quiet)
        return value

    exp = stage("images", lambda: _images_stage(plan, data_dir, out, res, progress))
    stage("dem", lambda: stages.dem_stage(plan, exp, out, res, workers=workers,
                                          progress=progress))
    sims, both, fit_sim = stage("collapse", lambda: stages.collapse_stage(
        plan, out, res, progress=progress, quiet=quiet))
    stage("figures", lambda: stages.figures_stage(plan, out, res, sims, both, fit_sim,
                                                  progress=progress))
    res.wall_s = time.perf_counter() - t_all
    _write_report(out, res)
    say(f"reproduce ({plan.name}) finished in {res.wall_s:.1f} s -> {out}", quiet)
    for line in res.summary_lines():
        say("  " + line, quiet)
    return res


def _images_stage(plan: Plan, data_dir: Path, out: Path, res, progress):
    exp = analyse_images(data_dir, limit=plan.images,
                         overlay_dir=out / "figures" / "overlays", progress=progress)
    res.files += write_tables(exp, out / "experiments")
    return exp, (f"{len(exp)} micrographs analysed, N from {exp['N'].min():.3g} to "
                 f"{exp['N'].max():.3g}")


def _write_report(out: Path, res) -> None:
    """``report.md`` (from the tables on disk) and ``summary.json``."""
    from compare._cliutil import write_text_atomic

    report = render_report(out, res)
    write_text_atomic(out / "report.md", report)
    res.files.append(out / "report.md")
    summary = {"mode": res.plan.name, "wall_s": res.wall_s,
               "stages": [{"name": s.name, "wall_s": s.wall_s, "line": s.line}
                          for s in res.stages],
               "files": [os.path.relpath(f, out) for f in res.files]}
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=1))
