"""The run catalog: skipping finished runs, failure isolation, stale files, the run table."""

import functools
import json
import os

import numpy as np
import pytest

from _sweep_helpers import CRASH_SEED, FAIL_SEED, fake_run
from _crackscale_io import current_umask
from compare.sweep import catalog as _catalog
from compare.sweep import run_key, run_sweep
from compare.tables import read_table

BASE = {"phi": 2.0, "delta_hat": 0.1, "friction": 0.05, "disk_radius": 5}


def config(seeds):
    return {"sweep": {"seed": list(seeds)}, "fixed": BASE}


def run_dirs(out):
    return sorted(p.name for p in out.iterdir() if p.is_dir())


def test_sweep_writes_one_complete_directory_per_run_and_the_table(tmp_path):
    out = tmp_path / "out"
    s = run_sweep(config([0, 1, 2]), out, workers=2, run_fn=fake_run, progress=False)
    assert (s.done, s.skipped, s.failed, s.ok) == (3, 0, 0, True)
    assert run_dirs(out) == sorted(s.keys)
    for key in s.keys:
        d = out / key
        assert sorted(f.name for f in d.iterdir()) == ["params.json", "state.npz",
                                                       "summary.json"]
        params = json.loads((d / "params.json").read_text())
        assert run_key(params) == key
        assert json.loads((d / "summary.json").read_text())["M"] == 91
        with np.load(d / "state.npz") as z:
            assert z["positions"].shape == (91, 2)
        assert oct((d / "state.npz").stat().st_mode & 0o044) != "0o0"  # readable by others
    table = read_table(out / "runs.csv")
    assert sorted(table["run"]) == sorted(s.keys)
    assert set(table["source"]) == {"simulation"} and list(table["seed"]) == [0, 1, 2]
    assert (out / "runs.parquet").is_file()
    assert (out / "runs.csv").stat().st_mode & 0o444 == 0o444 & ~current_umask()
    assert len(read_table(out / "runs.parquet")) == 3
    assert "3 done, 0 skipped, 0 failed" in s.line()
    assert sorted(s.table()["run"]) == sorted(s.keys)


def test_rerun_skips_finished_runs_and_runs_only_new_ones(tmp_path):
    out = tmp_path / "out"
    first = run_sweep(config([0, 1]), out, workers=1, run_fn=fake_run, progress=False)
    stamp = {k: (out / k / "summary.json").stat().st_mtime_ns for k in first.keys}
    again = run_sweep(config([0, 1]), out, workers=1, run_fn=fake_run, progress=False)
    assert (again.done, again.skipped, again.failed) == (0, 2, 0)
    assert stamp == {k: (out / k / "summary.json").stat().st_mtime_ns for k in first.keys}
    more = run_sweep(config([0, 1, 2]), out, workers=1, run_fn=fake_run, progress=False)
    assert (more.done, more.skipped) == (1, 2)
    assert len(read_table(out / "runs.csv")) == 3


def test_duplicate_runs_in_a_list_run_once(tmp_path):
    import dem

    p = dem.Params(**BASE)
    s = run_sweep([p, p.to_dict(), p], tmp_path / "o", workers=1, run_fn=fake_run,
                  progress=False)
    assert s.total == 1 and s.done == 1


def test_a_failing_run_is_recorded_and_does_not_stop_the_others(tmp_path):
    out = tmp_path / "out"
    s = run_sweep(config([0, FAIL_SEED, 2]), out, workers=2, run_fn=fake_run, progress=False)
    assert (s.done, s.failed, s.ok) == (2, 1, False)
    (bad,) = s.failures
    err = json.loads((out / bad / "error.json").read_text())
    assert err["type"] == "ValueError" and "fake failure" in err["message"]
    assert "Traceback" in err["traceback"] and "fake_run" in err["traceback"]
    assert json.loads((out / bad / "params.json").read_text())["seed"] == FAIL_SEED
    assert not (out / bad / "summary.json").exists()
    assert len(read_table(out / "runs.csv")) == 2  # the table holds finished runs only
    # A rerun retries the failed run (it fails again here) and skips the others.
    again = run_sweep(config([0, FAIL_SEED, 2]), out, workers=1, run_fn=fake_run,
                      progress=False)
    assert (again.done, again.skipped, again.failed) == (0, 2, 1)


def test_a_crashing_worker_fails_only_its_own_run(tmp_path):
    out = tmp_path / "out"
    seeds = [0, 1, CRASH_SEED, 3, 4]
    s = run_sweep(config(seeds), out, workers=2, run_fn=fake_run, progress=False)
    assert (s.done, s.failed) == (4, 1)
    (bad,) = s.failures
    assert json.loads((out / bad / "params.json").read_text())["seed"] == CRASH_SEED
    assert json.loads((out / bad / "error.json").read_text())["type"] == "WorkerError"
    assert not [p for p in out.iterdir() if p.name.startswith(".tmp-")]


def test_cli_exit_status_is_1_when_a_run_fails(tmp_path, monkeypatch, capsys):
    import compare.sweep
    from compare.cli import main

    monkeypatch.setattr(compare.sweep, "run_sweep",
                        functools.partial(compare.sweep.run_sweep, run_fn=fake_run))
    cfg = tmp_path / "c.toml"
    cfg.write_text(f"[sweep]\nseed = [0, {FAIL_SEED}]\n[fixed]\nphi = 2.0\n"
                   "delta_hat = 0.1\nfriction = 0.05\ndisk_radius = 5\n")
    out = tmp_path / "o"
    assert main(["sweep", str(cfg), "--out", str(out), "--workers", "1"]) == 1
    captured = capsys.readouterr()
    assert "1 done, 0 skipped, 1 failed" in captured.out
    assert "error.json" in captured.err
    cfg.write_text("[sweep]\nseed = [0]\n[fixed]\nphi = 2.0\n"
                   "delta_hat = 0.1\nfriction = 0.05\ndisk_radius = 5\n")
    assert main(["sweep", str(cfg), "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["skipped"] == 1


def test_leftover_temporary_directories_are_cleaned(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    key = run_key({**BASE, "seed": 0})
    stale = out / f".tmp-{key}-host-1-dead"
    stale.mkdir()
    (stale / "params.json").write_text("{trunc")
    (out / f".trash-{key}-x").mkdir()
    s = run_sweep(config([0]), out, workers=1, run_fn=fake_run, progress=False)
    assert s.done == 1
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [".sweep.lock", s.keys[0], "runs.csv", "runs.parquet"])


def test_a_second_sweep_on_the_same_directory_is_refused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    with _catalog.sweep_lock(out):
        with pytest.raises(OSError, match="another sweep"):
            run_sweep(config([0]), out, workers=1, run_fn=fake_run, progress=False)


def test_commit_never_replaces_a_finished_run(tmp_path):
    out = tmp_path
    key = "0123456789ab"
    tmp = _catalog.new_temp_dir(out, key)
    (tmp / "summary.json").write_text("{}")
    assert _catalog.commit_run(tmp, out, key) == "done"
    tmp2 = _catalog.new_temp_dir(out, key)
    (tmp2 / "summary.json").write_text('{"second": 1}')
    assert _catalog.commit_run(tmp2, out, key) == "duplicate"
    assert (out / key / "summary.json").read_text() == "{}"
    _catalog.write_error(out, key, {}, ValueError("late failure"))
    assert not (out / key / "error.json").exists()
    assert sorted(os.listdir(out)) == [key]


def test_table_is_kept_current_during_a_sweep_and_odd_directories_are_skipped(
        tmp_path, monkeypatch):
    import compare.sweep

    monkeypatch.setattr(compare.sweep, "_TABLE_EVERY_S", -1.0)  # rebuild after every run
    out = tmp_path / "out"
    s = run_sweep(config([0, 1]), out, workers=1, run_fn=fake_run, progress=False)
    odd = out / "abcdefabcdef"
    odd.mkdir()
    (odd / "summary.json").write_text("{}")
    (odd / "params.json").write_text("{}")
    with pytest.warns(RuntimeWarning, match="abcdefabcdef"):
        compare.sweep.rebuild_table(out)
    assert sorted(read_table(out / "runs.csv")["run"]) == sorted(s.keys)


def _params_with_new_field(name="new_option", default=0.5):
    """``dem.Params`` as it would be after someone adds a field with a default."""
    import dataclasses

    import dem

    return dataclasses.make_dataclass("Params", [(name, float, dataclasses.field(
        default=default))], bases=(dem.Params,), frozen=True)


def test_a_catalog_is_fully_reused_after_a_new_defaulted_params_field(tmp_path,
                                                                      monkeypatch):
    import dem

    out = tmp_path / "out"
    before = run_sweep(config([0, 1, 2]), out, workers=1, run_fn=fake_run, progress=False)
    assert before.done == 3
    monkeypatch.setattr(dem, "Params", _params_with_new_field())
    assert "new_option" in dem.Params(**BASE).to_dict()
    after = run_sweep(config([0, 1, 2]), out, workers=1, run_fn=fake_run, progress=False)
    assert (after.done, after.skipped, after.failed) == (0, 3, 0)
    assert after.keys == before.keys and run_dirs(out) == sorted(before.keys)
    # The new field away from its default is a different run.
    assert run_key({**BASE, "new_option": 0.7}) not in before.keys
    assert run_key({**BASE, "new_option": 0.5}) == run_key(BASE)


def test_runs_named_by_an_older_key_form_are_renamed_and_reused(tmp_path):
    out = tmp_path / "out"
    first = run_sweep(config([0, 1]), out, workers=1, run_fn=fake_run, progress=False)
    old_names = ["0123456789ab", "ba9876543210"]  # as if hashed by an older key form
    for key, old in zip(first.keys, old_names):
        os.rename(out / key, out / old)
    again = run_sweep(config([0, 1]), out, workers=1, run_fn=fake_run, progress=False)
    assert (again.done, again.skipped) == (0, 2)
    assert run_dirs(out) == sorted(first.keys)


def test_a_script_without_a_main_guard_is_named_in_the_error(tmp_path):
    # The local pool's workers import the main script; one whose top level starts the
    # sweep kills every worker. The failure names the missing guard, not only the OS.
    import subprocess
    import sys
    from pathlib import Path

    here = Path(__file__).resolve().parent
    script = tmp_path / "unguarded.py"
    script.write_text(
        "import json, sys\n"
        f"sys.path[:0] = [{str(here.parent)!r}, {str(here)!r}]\n"
        "from _sweep_helpers import fake_run\n"
        "from compare.sweep import run_sweep\n"
        f"s = run_sweep({config([0])!r}, {str(tmp_path / 'out')!r}, workers=2,\n"
        "              run_fn=fake_run, progress=False)\n"
        "print(json.dumps(s.failures))\n")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)
    failures = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(failures) == 1
    (message,) = failures.values()
    assert "unguarded.py has no 'if __name__ == \"__main__\":' guard" in message
