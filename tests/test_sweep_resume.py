"""A sweep killed with SIGKILL and run again completes every run exactly once."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from _sweep_helpers import fake_run
from compare.sweep import run_sweep
from compare.tables import read_table

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
FIXED = {"phi": 2.0, "delta_hat": 0.1, "disk_radius": 5}

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="needs SIGKILL")


def _finished(out: Path) -> set:
    return {p.name for p in out.iterdir()
            if not p.name.startswith(".") and (p / "summary.json").is_file()}


def _dead(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def _wait_for(predicate, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return False


def _kill_midway(argv, out: Path, total: int, env=None, timeout=60):
    proc = subprocess.Popen(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        started = _wait_for(lambda: out.is_dir() and len(_finished(out)) >= 2, timeout)
        assert started, f"the sweep never got going: {proc.stderr.read1().decode()}"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    time.sleep(0.5)  # the orphaned workers die at once (Linux) or within 0.25 s (polling)
    done = _finished(out)
    assert len(done) < total, "the sweep finished before it could be killed"
    return done


def _check_catalog(out: Path, total: int):
    """Every run exactly once, complete and readable; no leftovers; the table complete."""
    dirs = sorted(p for p in out.iterdir() if p.is_dir())
    assert len(dirs) == total
    for d in dirs:
        assert not d.name.startswith("."), f"leftover {d.name}"
        json.loads((d / "params.json").read_text())
        json.loads((d / "summary.json").read_text())
        with np.load(d / "state.npz") as z:
            assert len(z.files) > 0
    table = read_table(out / "runs.csv")
    assert len(table) == total and table["run"].is_unique
    assert set(table["run"]) == {d.name for d in dirs}


def test_killed_sweep_resumes_every_run_exactly_once(tmp_path):
    out, pids = tmp_path / "out", tmp_path / "pids"
    pids.mkdir()
    total = 12
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(TESTS)!r})
        from _sweep_helpers import slow_fake_run
        from compare.sweep import run_sweep
        config = {{"sweep": {{"friction": [0.01 * (k + 1) for k in range({total})]}},
                  "fixed": {FIXED!r}}}
        run_sweep(config, {str(out)!r}, workers=2, run_fn=slow_fake_run, progress=False)
    """)
    env = {**os.environ, "SWEEP_TEST_PIDS": str(pids)}
    done = _kill_midway([sys.executable, "-c", script], out, total, env=env)
    # The pool workers notice the sweep is gone and exit; none writes a run afterwards.
    worker_pids = [int(p.name) for p in pids.iterdir()]
    assert worker_pids
    assert _wait_for(lambda: all(_dead(pid) for pid in worker_pids), 5), \
        "workers outlived the sweep"
    assert _finished(out) == done  # and none wrote a run after the kill
    config = {"sweep": {"friction": [0.01 * (k + 1) for k in range(total)]}, "fixed": FIXED}
    s = run_sweep(config, out, workers=2, run_fn=fake_run, progress=False)
    assert (s.done, s.skipped, s.failed) == (total - len(done), len(done), 0)
    _check_catalog(out, total)
    # Each finished run was written by exactly one sweep: the killed one or the rerun.
    pids_seen = {json.loads((out / k / "summary.json").read_text())["pid"] for k in done}
    assert pids_seen <= set(worker_pids)


def test_killed_cli_sweep_of_real_dem_runs_resumes(tmp_path):
    out = tmp_path / "out"
    cfg = tmp_path / "kill.toml"
    frictions = [0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002, 0.001]
    cfg.write_text(f"[sweep]\nfriction = {frictions}\nphi = [2.0, 4.0]\n"
                   "[fixed]\ndelta_hat = 0.1\ndisk_radius = 5\n")
    argv = [sys.executable, "-m", "compare", "sweep", str(cfg), "--out", str(out),
            "--workers", "2", "--no-progress"]
    total = 2 * len(frictions)
    done = _kill_midway(argv, out, total)
    proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert f"{total - len(done)} done, {len(done)} skipped, 0 failed" in proc.stdout
    _check_catalog(out, total)


def test_ctrl_c_stops_the_workers_at_once_and_the_sweep_resumes(tmp_path):
    out, pids = tmp_path / "out", tmp_path / "pids"
    pids.mkdir()
    total = 12
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(TESTS)!r})
        from _sweep_helpers import slow_fake_run
        from compare.sweep import run_sweep
        config = {{"sweep": {{"seed": list(range({total}))}},
                  "fixed": {{**{FIXED!r}, "friction": 0.05}}}}
        try:
            run_sweep(config, {str(out)!r}, workers=2, run_fn=slow_fake_run, progress=False)
        except KeyboardInterrupt:
            sys.exit(130)
    """)
    env = {**os.environ, "SWEEP_TEST_PIDS": str(pids)}
    # A shell may start us with SIGINT ignored; the sweep must see it as a user would.
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT, env=env,
                            start_new_session=True, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert _wait_for(lambda: out.is_dir() and len(_finished(out)) >= 2, 60)
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the whole process group
        t0 = time.monotonic()
        proc.wait(timeout=30)
        assert time.monotonic() - t0 < 5, "the sweep waited for queued runs"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert proc.returncode == 130
    assert all(_dead(int(p.name)) for p in pids.iterdir())
    done = _finished(out)
    assert len(done) < total and (out / "runs.csv").is_file()
    assert len(read_table(out / "runs.csv")) == len(done)
    s = run_sweep({"sweep": {"seed": list(range(total))}, "fixed": {**FIXED, "friction": 0.05}},
                  out, workers=2, run_fn=fake_run, progress=False)
    assert (s.done, s.skipped) == (total - len(done), len(done))
    _check_catalog(out, total)
