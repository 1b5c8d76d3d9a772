"""The package as a user installs it: a wheel, not this checkout.

The slow test builds the wheel, installs it into a fresh virtual environment and runs
the main job from an empty folder elsewhere; the fast one checks that every sample file
the job reads is declared as package data.
"""

import fnmatch
import os
import shutil
import site
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_every_sample_file_is_shipped_as_package_data():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    patterns = config["package-data"]["compare.data"]
    data = ROOT / "compare" / "data"
    needed = [p.name for p in data.iterdir()
              if p.suffix in (".tif", ".csv") or p.name.endswith(".truth.json")]
    assert len([n for n in needed if n.endswith(".tif")]) == 9
    assert "metadata.csv" in needed
    for name in needed:
        assert any(fnmatch.fnmatch(name, pat) for pat in patterns), name
    assert "_crackscale_io" in config["py-modules"]


def _run(cmd, **kw):
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    assert proc.returncode == 0, f"{cmd[:3]}...: {proc.stderr[-3000:]}"
    return proc


@pytest.mark.slow
def test_wheel_in_a_fresh_environment_runs_the_quick_job_from_another_folder(tmp_path):
    # Build from a copy, so that nothing is written into the checkout (build/, egg-info).
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache"))
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", tmp_path / "dist",
          src], timeout=600)
    wheel = next((tmp_path / "dist").glob("crackscale-*.whl"))

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", venv], timeout=300)
    py = venv / "bin" / "python"
    # The dependencies (numpy, numba, ...) come from this environment's site-packages,
    # added as plain paths: .pth files there (this checkout's editable install) are
    # not run, so crackscale itself can only come from the wheel.
    venv_site = Path(_run([py, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"]
                          ).stdout.strip())
    (venv_site / "deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    _run([py, "-m", "pip", "install", "--no-deps", "--no-index", "-q", wheel], timeout=300)

    empty = tmp_path / "elsewhere"
    empty.mkdir()
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": ""}
    where = _run([py, "-c", "import compare, dem, crackvision, _crackscale_io as io; "
                  "print(compare.__file__, dem.__file__, io.__file__)"], cwd=empty, env=env)
    assert all(Path(p).is_relative_to(venv) for p in where.stdout.split()), where.stdout
    proc = _run([venv / "bin" / "crackscale", "reproduce", "--quick", "--out", "out",
                 "--no-progress"], cwd=empty, env=env, timeout=3600)
    assert "report:" in proc.stdout
    for name in ("report.md", "experiments.csv", "simulations.csv", "collapse.json",
                 "figures/collapse.png"):
        assert (empty / "out" / name).is_file(), name
