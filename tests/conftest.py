"""Session set-up, and the CI rule for the ``[test]`` extra.

The ``[test]`` extra (pyproject) installs the optional back ends so that CI exercises
them. A test that skips because one of them is missing is therefore a failure when the
``CI`` environment variable is set (``.ci/run`` sets it): the coverage the extra is
meant to buy cannot silently drop out. Elsewhere such a skip stays a skip.
"""

import os
import re

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")

# Import names of the [test] extra's optional packages (pyproject.toml).
TEST_EXTRA = ("gsd", "distributed", "dask", "pyarrow", "hypothesis")
_EXTRA = re.compile(r"\b(" + "|".join(TEST_EXTRA) + r")\b")


def _in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def _skip_reason(report) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2])
    return str(longrepr)


def _fail_extra_skip(report):
    """Turn a skip caused by a [test]-extra package into a failure (CI only)."""
    if not (report.skipped and _in_ci()) or hasattr(report, "wasxfail"):
        return
    reason = _skip_reason(report)
    if _EXTRA.search(reason):
        report.outcome = "failed"
        report.longrepr = (f"skipped in CI, where the [test] extra is required: {reason} "
                           "(pip install -e '.[test]')")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _fail_extra_skip(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    _fail_extra_skip(outcome.get_result())


@pytest.fixture
def with_packing(monkeypatch):
    """``with_packing(p)``: the next ``dem.simulate`` calls run on packing ``p`` in place
    of the one their parameters describe (hand-built cases, tests/_chains.py)."""
    import dem.drying

    def use(packing):
        monkeypatch.setattr(dem.drying, "build_packing", lambda params: packing)
    return use


# Modules that take longest (test durations on 2 cores, 2026-12-15), longest first. The
# default run splits modules over one process per core (pyproject: ``--dist loadscope
# --no-loadscope-reorder``) in collection order, so starting the long ones first keeps
# both cores busy to the end instead of leaving one long module alone in the tail.
# A module not listed keeps its place after these; a stale list costs time, not tests.
LONGEST_FIRST = (
    "test_compare_reproduce.py", "test_render_loop.py", "test_sweep_resume.py",
    "test_dem_checkpoint.py", "test_vision_region.py", "test_vision_batch.py",
    "test_vision_shattered.py", "test_vision_stack.py", "test_sweep_dem.py",
    "test_dem_threads.py", "test_ci_extra.py", "test_vision_real.py",
    "test_vision_resolution.py",
    "test_dem_convergence.py", "test_vision_length.py",
)


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable
