"""A DEM trajectory as a table and beside a stack's time series (crackscale timeseries)."""

import numpy as np
import pandas as pd
import pytest

import dem
from compare.cli import main
from compare.timeseries import trajectory_table

pytest.importorskip("gsd.hoomd")
from dem.trajectory import TrajectoryWriter  # noqa: E402


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("traj") / "run.gsd"
    with TrajectoryWriter(path, every=3) as w:
        result = dem.simulate(dem.Params(phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=4),
                              observer=w)
    return path, result


def test_trajectory_table_follows_the_run(run):
    path, result = run
    t = trajectory_table(path)
    first, last = t.iloc[0], t.iloc[-1]
    assert first["step"] == 0 and first["rho"] == 1.0 and first["progress"] == 0.0
    assert last["progress"] == 1.0 and np.all(np.diff(t["progress"]) > 0)
    assert (t["M"] == result.M).all()
    assert last["u"] == result.u and last["bonds_intact"] == result.bonds_intact
    assert last["n_clusters"] == result.n_clusters and first["n_clusters"] == 1
    assert last["N_u"] == pytest.approx(result.N_u, rel=1e-12)
    assert np.all(np.diff(t["u"]) >= 0) and np.all(np.diff(t["n_clusters"]) >= 0)


def test_cli_draws_stack_and_trajectory(run, tmp_path, capsys):
    path, _ = run
    stack = pd.DataFrame({"frame": [0, 1, 2], "time_s": [0.0, 60.0, 120.0],
                          "L_c_um": [900.0, 1300.0, 1700.0], "L_c_px": [450.0, 650.0, 850.0],
                          "n_clusters": [1, 4, 9], "N": [200.0, 60.0, 25.0]})
    stack.to_csv(tmp_path / "s_timeseries.csv", index=False)
    fig, table = tmp_path / "ev.png", tmp_path / "traj.csv"
    rc = main(["timeseries", "--stack-table", str(tmp_path / "s_timeseries.csv"),
               "--trajectory", str(path), "-o", str(fig), "--table", str(table)])
    assert rc == 0, capsys.readouterr().err
    assert fig.stat().st_size > 5000
    assert len(pd.read_csv(table)) == len(trajectory_table(path))
    assert main(["timeseries", "--trajectory", str(path), "-o", str(tmp_path / "d.png")]) == 0


@pytest.mark.parametrize("which", ["missing", "not-gsd", "not-a-table", "nothing"])
def test_cli_bad_inputs_exit_2_with_one_line(tmp_path, capsys, which):
    junk = tmp_path / "junk.csv"
    junk.write_text("a,b\n1,2\n")
    args = {"missing": ["--trajectory", str(tmp_path / "none.gsd")],
            "not-gsd": ["--trajectory", str(junk)],
            "not-a-table": ["--stack-table", str(junk)],
            "nothing": []}[which]
    assert main(["timeseries", *args, "-o", str(tmp_path / "f.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
