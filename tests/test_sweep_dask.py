"""The Dask path: the same sweep through a distributed scheduler's address."""

import json

import pytest

from _sweep_helpers import FAIL_SEED, fake_run
from compare.cli import main
from compare.sweep import run_sweep
from compare.tables import read_table

distributed = pytest.importorskip("distributed")

FIXED = {"phi": 2.0, "delta_hat": 0.1, "disk_radius": 5}


@pytest.fixture(scope="module")
def scheduler():
    # In-process workers (threads): no extra processes on a 2-core machine.
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def test_real_dem_sweep_through_a_scheduler_address_matches_the_local_pool(scheduler, tmp_path):
    config = {"sweep": {"friction": [0.1, 0.02], "phi": [2.0, 4.0]},
              "fixed": {"delta_hat": 0.1, "disk_radius": 5}}
    s = run_sweep(config, tmp_path / "dask", scheduler=scheduler, progress=False)
    assert (s.done, s.failed, s.backend, s.workers) == (4, 0, "dask", 1)
    local = run_sweep(config, tmp_path / "local", workers=1, progress=False)
    assert sorted(s.keys) == sorted(local.keys)
    for key in s.keys:
        a = json.loads((tmp_path / "dask" / key / "summary.json").read_text())
        b = json.loads((tmp_path / "local" / key / "summary.json").read_text())
        a.pop("wall_s"), b.pop("wall_s")
        assert a == b
    assert len(read_table(tmp_path / "dask" / "runs.csv")) == 4
    again = run_sweep(config, tmp_path / "dask", scheduler=scheduler, progress=False)
    assert (again.done, again.skipped) == (0, 4)


def test_failure_isolation_on_dask(scheduler, tmp_path):
    config = {"sweep": {"seed": [0, FAIL_SEED, 2]}, "fixed": {**FIXED, "friction": 0.05}}
    s = run_sweep(config, tmp_path / "o", scheduler=scheduler, run_fn=fake_run,
                  progress=False)
    assert (s.done, s.failed) == (2, 1)
    (bad,) = s.failures
    assert "fake failure" in json.loads((tmp_path / "o" / bad / "error.json").read_text())["message"]


def test_cli_scheduler_option(scheduler, tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[sweep]\nfriction = [0.05, 0.01]\n[fixed]\nphi = 2.0\n"
                   "delta_hat = 0.1\nbeads = 91\n")
    code = main(["sweep", str(cfg), "--scheduler", scheduler, "--out", str(tmp_path / "o"),
                 "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert (summary["done"], summary["backend"]) == (2, "dask")
