"""Mutation testing of the pure-Python logic: ``mutmut`` score per module (opt-in).

For each module in ``MODULES``, ``mutmut`` (3.x) makes small changes to the code (flip a
comparison, change a constant, drop a call...) one at a time and runs that module's
narrow test selection against each: a mutant the tests fail on is *killed*, one they
pass is *survived*. The score is killed / (all - equivalent), where ``EQUIVALENT`` lists
the survivors that change no behaviour (with the reason); every other survivor needs a
test. Writes ``benchmarks/results/mutation.md``.

Usage (opt-in; not part of the test suite; slow: each mutant reruns its tests)::

    nice -n 10 python benchmarks/mutation.py                  # every module
    nice -n 10 python benchmarks/mutation.py dem/params.py    # some of them
    python benchmarks/mutation.py --report-only               # rewrite the table

Each module runs in its own scratch copy of the repository (``--workdir``, default a
folder under the system temp dir), so the checkout is never touched and ``mutmut``'s
``mutants/`` folder stays out of git. Results of earlier modules are kept in
``benchmarks/results/mutation.json`` and merged, so modules can be run one at a time.

Keep ``MODULES`` up to date when modules move (compare/ was split into subpackages:
``compare/_catalog.py`` is now ``compare/sweep/catalog.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

# Module -> its narrow test selection (pytest node ids or files, relative to the root).
# Subprocess (CLI) tests are left out: a child process imports the unmutated package.
MODULES = {
    "dem/params.py": ["tests/test_dem_params.py"],
    "compare/sweep/catalog.py": ["tests/test_sweep_catalog.py"],
    # measure.py: the formula tests (the analyze() ones take a minute a mutant).
    "crackvision/measure.py": ["tests/test_vision_measure.py"] + [
        a for t in ("test_frames_imaged_and_wet", "test_without_bead_radius_no_N",
                    "test_result_object_plots_and_tables")
        for a in ("--deselect", f"tests/test_vision_measure.py::{t}")],
    # fit.py: without the 200-table coverage study (9 s a run).
    "compare/fit.py": ["tests/test_compare_fit.py", "tests/test_compare_fit_contract.py",
                       "--deselect",
                       "tests/test_compare_fit.py::test_ci_coverage_is_near_nominal"],
    # drying.py: the hand-built chains plus the fast drying tests (every test there runs
    # simulate, so the slow ones would rerun for each of its mutants).
    "dem/drying.py": ["tests/test_dem_events.py", "tests/test_dem_drying_paths.py",
                      "tests/test_dem_simulate_args.py",
                      # simulate's thread handling (the in-process tests; the fork ones
                      # run subprocesses, which import the unmutated package)
                      "tests/test_dem_threads.py::test_simulate_threads_keyword",
                      "tests/test_dem_threads.py::"
                      "test_every_thread_count_up_to_numbas_runs_and_the_setting_is_restored",
                      "tests/test_dem_checkpoint.py::test_resume_in_process_is_bit_identical",
                      "tests/test_dem_checkpoint.py::"
                      "test_checkpoint_of_other_parameters_is_refused"] + [
        f"tests/test_dem_drying.py::{t}" for t in (
            "test_phi_one_breaks_nothing_and_nothing_moves",
            "test_fixed_coarse_steps_break_bonds_that_adaptive_drying_keeps",
            "test_schedule_is_volume_linear_and_capped_by_delta_eq",
            "test_friction_far_above_bond_strength_breaks_every_bond_in_index_order",
            "test_event_modes_agree_in_the_stuck_limit",
            "test_max_tension_breaks_earlier_than_contact_loss",
            "test_two_free_beads_dry_to_delta_eq", "test_observer_sees_every_increment",
            "test_progress_bar_is_drawn_on_stderr_and_changes_nothing",
            "test_options_in_the_stuck_limit_break_every_bond_at_0_95")],
    "crackvision/network.py": ["tests/test_vision_length.py",
                               "tests/test_vision_network_prune.py",
                               "tests/test_vision_network_graph.py",
                               "tests/test_vision_network_survivors.py"],
}

# mutmut stops a mutant after (its tests' time + 1 s) x timeout_multiplier x 2 CPU
# seconds and counts it killed (a hang is a detected change). Its default multiplier, 15,
# lets each drying mutant that never finishes a run (a loop that stops advancing) hold a
# core for 4 minutes. 3 gives the whole selection (about 10 CPU s alone, up to twice
# that on a loaded machine) 66 CPU s. (1 was too tight: on a loaded machine mutants
# that change nothing ran out of time and were counted killed.)
TIMEOUT_MULTIPLIER = {"dem/drying.py": 3.0}

# Survivors that change no behaviour: mutant name (as mutmut prints it) -> reason.
_DTYPE = "Packing holds float64 positions and radii and int64 bonds already"
_SCRATCH = "a fresh solver scratch workspace gives the same bits as the reused one"
_TIE = "differs only at an exact floating-point tie with the threshold"
_RC = "under matplotlib's default rcParams (savefig.format png, savefig.dpi 'figure' = 100)"
_INT_COORDS = "astype(None) is astype(float64): the same values"
_KERNEL3 = "cv2.dilate's default kernel (None) and a float 3 x 3 one are its 3 x 3 ones"
_PER_END = ("more paths become candidates, but each end is checked again (free tip, "
            "away from the outline) before it is continued")
_NEVER_ZERO = "nd is never 0: a path's tip and its back point are distinct pixels"
_ALWAYS_COPY = "the output is always a new array (a copy of the input), so the test is true"
_CC8 = "8 is cv2.connectedComponents' default connectivity"
_BINCOUNT = "the largest label is jlab.max(), so the counts have that length without minlength"
_SYMMETRIC = ("the pixel graph is symmetric: directed or weakly connected components are "
              "the undirected ones")
_FLOAT_COUNTS = "0/1 counts as floats compare equal to the integer counts"
_PAD0 = "np.pad pads with 0 (False) by default, and constant_values=None is that default"
_NO_GAP = ("bridge 0 gives a ray of no samples (arange(0.5, 0.5)): the pass draws nothing "
           "and rethins nothing")
_CONTRAST64 = ("a float64 contrast gives the same medians and comparisons as float32 but "
               "at float32 rounding ties")
_LABELS = ("the labels run 0..n_j, so the counts have n_j + 1 entries whatever the "
           "minlength up to that")
_TWO_PIXELS = "every path has at least two pixels (its two ends)"
_KINDS = ("pandas stores a numpy string array as an object column, and every kind fits the "
          "width of 'junction-junction'")
_USED = "every node listed is an end of a listed branch, so no degree is missing"
_IN_FRAME = "samples inside the frame round to row and column 0 or more"
_EDGE_SAMPLE = ("a sample exactly on the frame edge counts as inside or outside: either way "
                "the distance returned is within half a step of the edge, the function's "
                "contract")
_MASK_CAST = ("the crack mask is only read by a distance transform of its nonzero pixels, "
              "so 0/255 integers act as bool")
EQUIVALENT: dict[str, str] = {
    # dem/params.py field_help: the docstring has one "----------" rule and no text
    # between it and the first field head that a changed split would let in.
    **{f"dem.params.x_field_help__mutmut_{k}": (
        "the Params docstring has one '----------' rule, and whatever precedes the first "
        "field head is skipped (no field name is set yet)") for k in (2, 5, 6, 8)},
    "dem.params.x_field_help__mutmut_22": (
        "after the first field head a name is always set; every other line of the "
        "section is a continuation (8 spaces) or the closing blank one, whose added space "
        "the final strip removes"),
    **{f"dem.params.x_field_help__mutmut_{k}": (
        "only the first piece of the split is kept, so the number of further splits "
        "cannot matter") for k in (49, 53)},
    "compare.fit.x__bootstrap__mutmut_11": "all weights times 2: every weighted least-squares "
                                           "solve is unchanged",
    "compare.fit.x__bootstrap__mutmut_38": "lstsq's default rcond is None since numpy 2.0",
    "compare.fit.x__checked_table__mutmut_56": "pd.to_numeric(errors='coerce') gives numbers "
                                               "already; only the array's int/float type changes",
    "compare.fit.x__checked_table__mutmut_71": "differs only at |m_table - m| == 1e-9 exactly",
    "compare.fit.x__free_fit__mutmut_4": "differs only at a log-range of exactly 1e-12",
    "compare.fit.x__free_fit__mutmut_42": "the diagonal of a covariance matrix is >= 0",
    "compare.fit.x__free_fit__mutmut_51": "n_boot = 0: _bootstrap of 0 resamples returns None "
                                          "(fewer than 20), as no bootstrap does",
    "compare.fit.x__free_fit__mutmut_52": "n_boot = 1: _bootstrap of 1 resample returns None "
                                          "(fewer than 20), as no bootstrap does",
    "compare.fit.x__free_fit__mutmut_53": "n >= 3p implies dof = n - p >= 2p >= 2",
    "compare.fit.x__free_fit__mutmut_54": "n >= 3p implies dof = n - p >= 2p >= 2",
    "compare.fit.x__r2__mutmut_27": "differs only when a sum of squares equals the rounding "
                                    "tolerance exactly",
    "compare.fit.x__r2__mutmut_31": "differs only when a sum of squares equals the rounding "
                                    "tolerance exactly",
    "compare.fit.xǁCollapseFitǁ_repr_png___mutmut_10": "matplotlib reads the format name "
                                                        "case-insensitively",
    "compare.fit.x_collapse__mutmut_73": "tq / se and tq * se are both finite or both not "
                                          "unless se == 0 exactly (then a division error); "
                                          "the weighted solve's rounding leaves se >= 1e-16 "
                                          "even for identical rows",
    "compare.fit.xǁCollapseFitǁ_repr_png___mutmut_4": _RC,
    "compare.fit.xǁCollapseFitǁ_repr_png___mutmut_5": _RC,
    "compare.fit.xǁCollapseFitǁ_repr_png___mutmut_7": _RC,
    "compare.fit.xǁCollapseFitǁ_repr_png___mutmut_8": _RC,
    "compare.fit.xǁCollapseFitǁ_repr_png___mutmut_12": "plt.close(None) closes the current "
                                                        "figure, which is the one just drawn",
    # (_Run.__init__'s numbers as of the run after its observer attribute was removed)
    **{f"dem.drying.xǁ_Runǁ__init____mutmut_{k}": _DTYPE for k in (4, 6, 9, 11, 18, 20)},
    "dem.drying.xǁ_Runǁ__init____mutmut_22": "numpy reads reshape(-2, 2) as reshape(-1, 2)",
    **{f"dem.drying.xǁ_Runǁ__init____mutmut_{k}": _SCRATCH for k in (65, 73, 77)},
    "dem.drying.xǁ_Runǁ__init____mutmut_61": "read only after the first increment has set it",
    "dem.drying.xǁ_Runǁ__init____mutmut_62": "read only after the first increment has set it",
    "dem.drying.xǁ_Runǁ__init____mutmut_63": "every event loop follows a relaxation, which sets it",
    "dem.drying.xǁ_Runǁ__init____mutmut_64": "every event loop follows a relaxation, which sets it",
    "dem.drying.xǁ_Runǁrelax__mutmut_24": _SCRATCH,
    "dem.drying.x_simulate__mutmut_4": "the result does not depend on the thread count, bit "
                                       "for bit (test_simulate_threads_keyword, "
                                       "test_every_thread_count_up_to_numbas_runs...)",
    "dem.drying.x__simulate__mutmut_1": "the default is never used: simulate always passes "
                                        "checkpoint_every",
    "dem.drying.x_drying_schedule__mutmut_54": "the clamp sets nxt to rho_dry exactly, "
                                               "which both < and <= rho_dry (1 + 1e-13) "
                                               "catch; they differ only at a step landing "
                                               "on the upper bound itself",
    "dem.drying.xǁ_Runǁrelax__mutmut_13": _SCRATCH,
    "dem.drying.xǁ_Runǁrelax_increment__mutmut_25": _SCRATCH,
    "dem.drying.xǁ_Runǁrelax_increment__mutmut_36": _SCRATCH,
    "dem.drying.xǁ_Runǁrelax_increment__mutmut_35": "seeds=None is relax()'s default",
    "dem.drying.xǁ_Runǁrelax_increment__mutmut_8": "a drying increment always has drho > 0",
    "dem.drying.xǁ_Runǁoverstretched__mutmut_19": _TIE,
    "dem.drying.xǁ_Runǁoverstretched__mutmut_22": _TIE,
    "dem.drying.xǁ_Runǁ_advance_bisection__mutmut_14": _TIE,
    # crackvision/network.py
    **{f"crackvision.network.x__bridge_gaps__mutmut_{k}": _INT_COORDS for k in (4,)},
    **{f"crackvision.network.x__bridge_gaps__mutmut_{k}": _KERNEL3 for k in (20, 25, 27)},
    "crackvision.network.x__bridge_gaps__mutmut_39": "ray samples within 2.5 px of the tip "
                                                     "are its own and skipped, so starting "
                                                     "at 1.5 px instead of 0.5 px changes "
                                                     "nothing",
    "crackvision.network.x__bridge_gaps__mutmut_51": _PER_END,
    "crackvision.network.x__bridge_gaps__mutmut_56": _TIE,
    "crackvision.network.x__bridge_gaps__mutmut_60": _PER_END,
    "crackvision.network.x__bridge_gaps__mutmut_100": _TIE,
    "crackvision.network.x__bridge_gaps__mutmut_106": "nd is 0 or at least sqrt 2 here: the "
                                                      "back point is at least 3 px away on a "
                                                      "path of 3 or more pixels",
    "crackvision.network.x__bridge_gaps__mutmut_107": _NEVER_ZERO,
    "crackvision.network.x__bridge_gaps__mutmut_141": "no two pixel centres are exactly 2.5 "
                                                      "px apart",
    "crackvision.network.x__bridge_gaps__mutmut_177": _ALWAYS_COPY,
    "crackvision.network.x__keep_continuation__mutmut_31": _CC8,
    "crackvision.network.x__keep_continuation__mutmut_33": _CC8,
    "crackvision.network.x__keep_continuation__mutmut_47": "ends labelled 0 (not at a "
                                                           "junction) are dropped before "
                                                           "counting",
    "crackvision.network.x__keep_continuation__mutmut_59": _BINCOUNT,
    "crackvision.network.x__keep_continuation__mutmut_64": "one more zero-count label at the "
                                                           "end, never indexed",
    "crackvision.network.x__keep_continuation__mutmut_93": "a spur (one tip) ends at a "
                                                           "junction, so its label j is > 0",
    "crackvision.network.x__keep_continuation__mutmut_99": "numpy stores None as False in a "
                                                           "bool array",
    "crackvision.network.x__path_max__mutmut_9": "np.maximum.reduceat of no paths is empty, "
                                                 "as the zeros of no paths are",
    **{f"crackvision.network.x__paths__mutmut_{k}": _SYMMETRIC for k in (49, 51, 52)},
    **{f"crackvision.network.x__paths__mutmut_{k}": _FLOAT_COUNTS for k in (56, 57, 61, 62)},
    "crackvision.network.x__paths__mutmut_19": _TIE,
    "crackvision.network.x__prune__mutmut_1": "every caller that prunes loose pieces passes "
                                              "loose_px; the others (0 or 1 px) remove none",
    "crackvision.network.x__prune_rounds__mutmut_30": _ALWAYS_COPY,
    "crackvision.network.x__wipe_paths__mutmut_12": "numpy stores None as False in a bool "
                                                    "array",
    "crackvision.network.x__edt__mutmut_3": "OpenCV reads a bool array as 8-bit 0/1",
    "crackvision.network.x__edt__mutmut_5": "OpenCV reads a bool array as 8-bit 0/1",
    "crackvision.network.x_build_network__mutmut_53": _PAD0,
    "crackvision.network.x_build_network__mutmut_56": _PAD0,
    "crackvision.network.x_build_network__mutmut_121": _NO_GAP,
    "crackvision.network.x_build_network__mutmut_122": _NO_GAP,
    "crackvision.network.x_build_network__mutmut_194": (
        "unreachable: the dead-end removal stops at the first round that drops nothing, "
        "and a round strips one level of forks of free-ended branches (a fork of them "
        "keeps its longest, as test_spur_pruning_stops_after_four_rounds shows), so "
        "the rounds that remove something are the fork depth + 1 (binary trees 1 to 6 "
        "forks deep: 2 to 7; thinned random 400 x 400 masks: 3); a 51st such round "
        "needs a tree of free ends forked 50 deep, some 2**50 tips (argued and measured, "
        "not proven for every wipe pattern: a stub left by a wipe can cost one more "
        "round, and no case where that compounds was found)"),
    "crackvision.network.x_build_network__mutmut_149": "faint = 0 drops branches fainter "
                                                       "than 0, and there are none",
    "crackvision.network.x_build_network__mutmut_153": _CONTRAST64,
    "crackvision.network.x_build_network__mutmut_155": _CONTRAST64,
    "crackvision.network.x__measure__mutmut_7": _INT_COORDS,
    "crackvision.network.x__measure__mutmut_26": _CC8,
    "crackvision.network.x__measure__mutmut_28": _CC8,
    **{f"crackvision.network.x__measure__mutmut_{k}": _LABELS for k in (38, 39, 52, 53, 61, 62)},
    "crackvision.network.x__measure__mutmut_69": "the centroids are read only at junction "
                                                 "labels, and with n_j = 0 there are none",
    "crackvision.network.x__measure__mutmut_156": _TWO_PIXELS,
    "crackvision.network.x__measure__mutmut_166": _NEVER_ZERO,
    "crackvision.network.x__measure__mutmut_234": _TWO_PIXELS,
    "crackvision.network.x__measure__mutmut_244": _TWO_PIXELS,
    "crackvision.network.x__measure__mutmut_258": _TWO_PIXELS,
    "crackvision.network.x__measure__mutmut_262": _KINDS,
    "crackvision.network.x__measure__mutmut_265": _KINDS,
    "crackvision.network.x__measure__mutmut_285": "a path with a tip at one end ends at two "
                                                  "different nodes, so on a path from a node "
                                                  "back to itself neither end is a tip",
    "crackvision.network.x__measure__mutmut_294": "a closed path outside the junctions lists "
                                                  "its start twice: 4 or more entries, never "
                                                  "3 or fewer",
    **{f"crackvision.network.x__measure__mutmut_{k}": _SYMMETRIC for k in (298, 300, 301)},
    "crackvision.network.x__measure__mutmut_330": "np.concatenate of two empty columns is "
                                                  "empty: the same empty set",
    "crackvision.network.x__measure__mutmut_145": _TIE,
    "crackvision.network.x__measure__mutmut_352": _TIE,
    "crackvision.network.x__measure__mutmut_392": _USED,
    "crackvision.network.x__measure__mutmut_394": _USED,
    "crackvision.network.x__measure__mutmut_395": "the node table has no rows when no branch "
                                                  "is left: a column of None or of 0 holds "
                                                  "nothing",
    "crackvision.network.x__measure__mutmut_398": "the node table has no rows when no branch "
                                                  "is left: a column of 1 or of 0 holds "
                                                  "nothing",
    **{f"crackvision.network.x__exit_distance__mutmut_{k}": _IN_FRAME for k in (17, 30)},
    **{f"crackvision.network.x__exit_distance__mutmut_{k}": _EDGE_SAMPLE
       for k in (46, 50, 58)},
    "crackvision.network.x__exit_distance__mutmut_61": "r and c are clipped into the frame, "
                                                       "so every sample indexes validly, and "
                                                       "samples off the frame are outside "
                                                       "already: masking them changes nothing",
    "crackvision.network.x__exit_distance__mutmut_63": "outside[inb] is False wherever inb "
                                                       "holds, so = and |= agree",
    "crackvision.network.x__keep_continuation__mutmut_60": "label 0 (not a junction) is "
                                                           "counted in branches[0], which the "
                                                           "j > 0 test never reads",
    "crackvision.network.x__keep_continuation__mutmut_62": _BINCOUNT,
    **{f"crackvision.network.x_build_network__mutmut_{k}": _MASK_CAST for k in (31, 33)},
}

# Survivors of the last recorded run that are not equivalent, with what a test needs or
# which test was added after the run (still counted as survived until the module is run
# again). Empty since every module's rerun: add entries as a new run finds survivors.
OPEN: dict[str, str] = {}

STATUS_KILLED = {"killed", "timeout"}
PACKAGES = ("dem/", "crackvision/", "compare/")


def _copy_repo(dest: Path) -> None:
    """Tracked files of the checkout (working-tree versions) into ``dest``."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for rel in filter(None, files):
        src = ROOT / rel
        top_module = "/" not in rel and rel.endswith(".py")  # e.g. _crackscale_io.py
        if not src.is_file() or not (top_module or rel.startswith(PACKAGES + ("tests/",))):
            continue
        out = dest / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, out)
    shutil.copy2(ROOT / "pyproject.toml", dest / "pyproject.toml")


def _mutmut_config(module: str, tests: list[str]) -> str:
    q = lambda xs: "[" + ", ".join(json.dumps(x) for x in xs) + "]"  # noqa: E731
    tops = sorted(p.name for p in ROOT.glob("*.py"))
    return ("\n[tool.mutmut]\n"
            f"source_paths = {q([p.rstrip('/') for p in PACKAGES])}\n"
            f"also_copy = {q(tops)}\n"
            f"only_mutate = {q([module])}\n"
            f"pytest_add_cli_args_test_selection = {q(tests)}\n"
            f"pytest_add_cli_args = {q(['-p', 'no:cacheprovider', '-q', '-x', '-n', '0'])}\n"
            f"timeout_multiplier = {TIMEOUT_MULTIPLIER.get(module, 15.0)}\n"
            "use_git_change_detection = false\n")


def _refresh_tests(work: Path, module: str, tests: list[str]) -> None:
    """The checkout's current tests and selection into a scratch copy (and its mutants/),
    and mutmut's test-to-function map dropped so that it is rebuilt with them."""
    for dest in (work / "tests", work / "mutants" / "tests"):
        dest.mkdir(parents=True, exist_ok=True)
        for f in (ROOT / "tests").glob("*.py"):
            shutil.copy2(f, dest / f.name)
    text = (ROOT / "pyproject.toml").read_text() + _mutmut_config(module, tests)
    for dest in (work, work / "mutants"):
        (dest / "pyproject.toml").write_text(text)
    (work / "mutants" / "mutmut-stats.json").unlink(missing_ok=True)


def _survivor_names(work: Path, module: str) -> list[str]:
    """Mutants that survived, timed out (the time limit may have changed), or that an
    interrupted run never reached."""
    meta = json.loads((work / "mutants" / f"{module}.meta").read_text())
    return sorted(n for n, code in meta["exit_code_by_key"].items()
                  if code in (0, None) or (code is not None and code < 0))


def run_module(module: str, tests: list[str], workdir: Path, children: int, *,
               resume: bool = False, survivors_only: bool = False,
               collect_only: bool = False) -> dict:
    """mutmut on one module; returns ``{"mutants": {name: status}, "diffs": {...}}``.

    ``resume``: go on in the module's scratch copy of an interrupted run (mutmut keeps
    every finished mutant's result there), instead of starting afresh from the checkout.
    """
    work = workdir / module.replace("/", "_").removesuffix(".py")
    if not (resume and (work / "mutants").is_dir()):
        if work.exists():
            shutil.rmtree(work)
        work.mkdir(parents=True)
        _copy_repo(work)
        with open(work / "pyproject.toml", "a") as f:
            f.write(_mutmut_config(module, tests))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env.setdefault("MPLBACKEND", "Agg")
    mutmut = shutil.which("mutmut") or "mutmut"
    names = []
    if survivors_only:
        # Rerun only the mutants that survived or were never run, against the
        # checkout's tests and selection now.
        _refresh_tests(work, module, tests)
        names = _survivor_names(work, module)
    t0 = time.perf_counter()
    if not collect_only:
        proc = subprocess.run([mutmut, "run", "--max-children", str(children), *names],
                              cwd=work, env=env, capture_output=True, text=True)
        (work / "mutmut-run.log").write_text(proc.stdout + proc.stderr)
    wall = time.perf_counter() - t0 if not collect_only else None
    res = subprocess.run([mutmut, "results", "--all", "true"], cwd=work, env=env,
                         capture_output=True, text=True, check=True).stdout
    status = dict(re.findall(r"^\s*(\S+): (.+?)\s*$", res, flags=re.M))
    if not status:
        raise SystemExit(f"mutmut found no mutants in {module}; see {work}/mutmut-run.log")
    survivors = [n for n, st in status.items() if st not in STATUS_KILLED and st != NOT_RUN]
    # One process for every diff (``mutmut show`` costs seconds per call).
    code = ("import json, sys\n"
            "from mutmut.__main__ import find_mutant, get_diff_for_mutant\n"
            "out = {n: get_diff_for_mutant(n, path=find_mutant(n).path)"
            " for n in json.loads(sys.argv[1])}\n"
            "print(json.dumps(out))\n")
    diffs = json.loads(subprocess.run([sys.executable, "-c", code, json.dumps(survivors)],
                                      cwd=work, env=env, capture_output=True, text=True,
                                      check=True).stdout.splitlines()[-1]) if survivors else {}
    return {"module": module, "tests": tests,
            "wall_s": None if wall is None else round(wall, 1), "mutants": status,
            "diffs": diffs}


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


NOT_RUN = "not checked"  # mutmut's status of a mutant an interrupted run never reached


def _score(entry: dict) -> tuple[int, int, int, int, float]:
    st = {n: s for n, s in entry["mutants"].items() if s != NOT_RUN}
    killed = sum(s in STATUS_KILLED for s in st.values())
    equivalent = sum(1 for n, s in st.items() if s not in STATUS_KILLED and n in EQUIVALENT)
    total = len(st)
    counted = total - equivalent
    return total, killed, equivalent, total - killed - equivalent, (
        100.0 * killed / counted if counted else float("nan"))


def _diff_lines(diff: str) -> str:
    keep = [ln for ln in diff.splitlines() if ln.startswith(("-", "+"))
            and not ln.startswith(("---", "+++"))]
    return " / ".join(ln.strip() for ln in keep)[:160]


def _describe_tests(args: list[str]) -> str:
    """Short form of a test selection: files, ``::name`` picks and ``not name``."""
    out, skip_next = [], False
    for k, a in enumerate(args):
        if skip_next:
            skip_next = False
            continue
        if a == "--deselect" and k + 1 < len(args):
            out.append("not " + args[k + 1].split("::")[-1])
            skip_next = True
        elif "::" in a:
            out.append(Path(a.split("::")[0]).name + "::" + a.split("::")[1])
        else:
            out.append(Path(a).name)
    text = ", ".join(out)
    return text if len(text) < 160 else f"{Path(args[0].split('::')[0]).name}: {len(args)} tests"


def write_report(data: dict) -> str:
    lines = ["# Mutation testing (mutmut)", "",
             "`benchmarks/mutation.py`: mutmut 3 on the pure-Python modules, each with a "
             "narrow test selection. Score = killed / (mutants - equivalent). Target: 85%.",
             "", "| module | tests | mutants | killed | equivalent | survived | score | wall [s] |",
             "|---|---|---:|---:|---:|---:|---:|---:|"]
    all_t = all_k = all_e = 0
    for module in MODULES:
        if module not in data:
            lines.append(f"| {module} | {_describe_tests(MODULES[module])} | not run | | | | | |")
            continue
        e = data[module]
        total, killed, eq, surv, score = _score(e)
        all_t, all_k, all_e = all_t + total, all_k + killed, all_e + eq
        tests = _describe_tests(e["tests"])
        not_run = sum(st == NOT_RUN for st in e["mutants"].values())
        count = f"{total} (of {total + not_run}; {not_run} not run)" if not_run else f"{total}"
        wall = f"{e['wall_s']:.0f}" if e.get("wall_s") else "-"  # - : collected only
        lines.append(f"| {module} | {tests} | {count} | {killed} | {eq} | {surv} | "
                     f"{score:.1f}% | {wall} |")
    if all_t:
        lines.append(f"| **all run** | | {all_t} | {all_k} | {all_e} | {all_t - all_k - all_e} | "
                     f"**{100.0 * all_k / (all_t - all_e):.1f}%** | |")
    lines += ["", "Before the tests this issue added, `dem/params.py` scored 301 of 422 "
              "(71%; 114 survived, 7 had no test): the survivors were messages, bounds and "
              "type normalisation no test pinned. Rerun after the packing-disorder fields "
              "(lattice_polydispersity, site_jitter, preparation) and the command line's "
              "field_help were added: 441 of 520 (84.8%), the new fields' bounds and "
              "field_help untested; now pinned.",
              "", "`compare/fit.py` scored 384 of 566 (67.8%) before "
              "tests/test_compare_fit_contract.py. `crackvision/network.py` scored 797 of "
              "1376 (57.9%) on its length tests alone, and 1188 of 1376 (86.3%) with "
              "tests/test_vision_network_prune.py and the first half of "
              "tests/test_vision_network_graph.py. `dem/drying.py`: every mutant is run "
              "since its time limit is 3x (mutmut's 15x let each mutant that stalls the "
              "drying loop hold a core for 4 min; a stalled run is counted killed, as a "
              "timeout). A run at 1x counted 74 timeouts on a loaded machine (the limit is "
              "CPU time, which contention stretches); rerun at 3x, 42 of them survived, 23 "
              "were killed by a failing test and 9 still ran out of time.",
              "",
              "Reasons: *equivalent* (in `EQUIVALENT`, with why) is a change no input can "
              "observe, or one that differs only at an exact floating-point tie; *not "
              "pinned* (in `OPEN`) is a real change no test detects yet, with what a test "
              "would need; *test added after the run* names the test.",
              "", "## Surviving mutants", ""]
    for module in MODULES:
        if module not in data:
            continue
        surv = {n: s for n, s in data[module]["mutants"].items() if s not in STATUS_KILLED}
        lines += [f"### {module}", ""]
        if not surv:
            lines += ["(none)", ""]
            continue
        lines += ["| mutant | status | change | reason |", "|---|---|---|---|"]
        for name, st in sorted(surv.items()):
            reason = (f"equivalent: {EQUIVALENT[name]}" if name in EQUIVALENT
                      else OPEN.get(name, "no reason recorded yet: needs a test or a verdict"))
            change = _diff_lines(data[module]["diffs"].get(name, "")).replace("|", "\\|")
            lines.append(f"| `{name}` | {st} | `{change}` | {reason} |")
        lines.append("")
    text = "\n".join(lines) + "\n"
    _write_atomic(RESULTS / "mutation.md", text)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("modules", nargs="*", help=f"modules to run (default all: {list(MODULES)})")
    ap.add_argument("--workdir", type=Path,
                    default=Path(tempfile.gettempdir()) / "crackscale-mutation")
    ap.add_argument("--children", type=int, default=1, help="parallel mutants (default 1)")
    ap.add_argument("--report-only", action="store_true", help="rewrite mutation.md only")
    ap.add_argument("--survivors-only", action="store_true",
                    help="rerun only the mutants that survived (or were never reached) in "
                         "--workdir, against the checkout's current tests and selection "
                         "(after adding tests for them; the module's source must not have "
                         "changed)")
    ap.add_argument("--collect-only", action="store_true",
                    help="record what an interrupted run in --workdir has finished, without "
                         "running more (the others are reported as not run)")
    ap.add_argument("--resume", action="store_true",
                    help="go on with an interrupted run in --workdir (finished mutants kept; "
                         "the wall time reported is this run's)")
    args = ap.parse_args(argv)
    store = RESULTS / "mutation.json"
    data = json.loads(store.read_text()) if store.is_file() else {}
    if not args.report_only:
        for module in args.modules or list(MODULES):
            if module not in MODULES:
                raise SystemExit(f"error: unknown module {module!r}; known: {list(MODULES)}")
            print(f"[mutation] {module} ({', '.join(MODULES[module])}) ...", flush=True)
            entry = run_module(module, MODULES[module], args.workdir, args.children,
                               resume=args.resume or args.survivors_only
                               or args.collect_only,
                               survivors_only=args.survivors_only,
                               collect_only=args.collect_only)
            # read the store again: another run (another module) may have written it
            data = json.loads(store.read_text()) if store.is_file() else {}
            if entry["wall_s"] is None and module in data:  # collected: keep the run's time
                entry["wall_s"] = data[module].get("wall_s")
            data[module] = entry
            total, killed, eq, surv, score = _score(data[module])
            wall = "-" if entry["wall_s"] is None else f"{entry['wall_s']:.0f}"
            print(f"[mutation] {module}: {killed}/{total} killed, {eq} equivalent, {surv} "
                  f"survived: {score:.1f}% ({wall} s)", flush=True)
            _write_atomic(store, json.dumps(data, indent=1, sort_keys=True))
    print(write_report(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
