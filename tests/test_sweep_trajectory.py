"""gsd trajectories of a drying run: HOOMD schema, read back with gsd.hoomd."""

import sys

import numpy as np
import pytest

import dem
from compare.cli import main
from dem.trajectory import TrajectoryWriter

gsd_hoomd = pytest.importorskip("gsd.hoomd")

PARAMS = dem.Params(phi=2.0, delta_hat=0.1, friction=0.05, disk_radius=5)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("traj") / "drying.gsd"
    frames = []

    def both(frame):
        frames.append(frame["step"])
        writer(frame)

    with TrajectoryWriter(path, every=7) as writer:
        result = dem.simulate(PARAMS, observer=both)
    return path, result, frames


def test_frames_follow_the_hoomd_schema_and_match_the_run(recorded):
    path, result, steps = recorded
    with gsd_hoomd.open(path, mode="r") as traj:
        assert len(traj) == len([s for s in steps if s % 7 == 0]) + (steps[-1] % 7 != 0)
        first, last = traj[0], traj[-1]
        written = [f.configuration.step for f in traj]
        for f in traj:
            f.validate()
            assert f.configuration.dimensions == 2
            box = f.configuration.box
            assert box[2] == 0 and box[0] == box[1] > 0
            pos = f.particles.position
            assert np.all(pos[:, 2] == 0)
            assert np.all(np.abs(pos[:, :2]) + f.particles.diameter[:, None] / 2 < box[0] / 2)
            assert f.particles.types == ["bead"] and f.bonds.types == ["capillary"]
    assert written == sorted(written) and written[0] == 0 and written[-1] == steps[-1]
    # Wet packing: every bond, unit radii; dry: the run's final state.
    assert first.particles.N == result.M == 91
    assert first.bonds.N == result.bonds_initial == 240
    np.testing.assert_allclose(first.particles.diameter, 2.0)
    np.testing.assert_allclose(last.particles.position[:, :2], result.positions, atol=1e-5)
    np.testing.assert_allclose(last.particles.diameter, 2 * result.radii, rtol=1e-6)
    assert last.bonds.N == result.bonds_intact
    intact = {tuple(b) for b in result.bonds[result.intact]}
    assert {tuple(b) for b in last.bonds.group.astype(np.int64)} == intact
    assert last.log["dem/u"][0] == result.u == 3 * result.M - result.bonds_intact
    assert last.log["dem/rho"][0] == pytest.approx(PARAMS.phi ** (-1 / 3))
    assert first.log["dem/u"][0] == 3 * 91 - 240
    assert last.log["dem/events"][0] == len(result.events)


def test_read_log_gives_the_drying_curve(recorded):
    path, _, _ = recorded
    if int(np.__version__.split(".")[0]) < 2:
        pytest.skip("gsd.hoomd.read_log needs numpy >= 2")
    log = gsd_hoomd.read_log(path)
    u, rho = log["log/dem/u"], log["log/dem/rho"]
    assert np.all(np.diff(u) >= 0) and np.all(np.diff(rho) < 0)


def test_failed_run_leaves_no_file(tmp_path):
    path = tmp_path / "x.gsd"
    with pytest.raises(RuntimeError):
        with TrajectoryWriter(path) as w:
            w({"step": 0, "rho": 1.0, "positions": np.zeros((2, 2)) + [[0, 0], [2, 0]],
               "radii": np.ones(2), "bonds": np.array([[0, 1]]), "intact": np.ones(1, bool),
               "u": 5, "events_so_far": 0})
            raise RuntimeError("solver blew up")
    assert list(tmp_path.iterdir()) == []


def test_missing_gsd_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "gsd", None)
    monkeypatch.setitem(sys.modules, "gsd.hoomd", None)
    with pytest.raises(ImportError, match="pip install"):
        TrajectoryWriter(tmp_path / "t.gsd")


def test_simulate_cli_trajectory_option(tmp_path, capsys):
    path = tmp_path / "run.gsd"
    code = main(["simulate", "--phi", "2", "--delta-hat", "0.1", "--friction", "0.05",
                 "--disk-radius", "5", "--trajectory", str(path), "--trajectory-every", "10",
                 "--json"])
    assert code == 0
    with gsd_hoomd.open(path) as traj:
        assert len(traj) > 2 and traj[-1].particles.N == 91


def test_sweep_writes_a_trajectory_per_run(tmp_path):
    from compare.sweep import run_sweep

    s = run_sweep({"sweep": {"friction": [0.05, 0.01]},
                   "fixed": {"phi": 2.0, "delta_hat": 0.1, "disk_radius": 5}},
                  tmp_path / "o", workers=1, trajectory_every=20, progress=False)
    assert s.done == 2
    for key in s.keys:
        with gsd_hoomd.open(tmp_path / "o" / key / "trajectory.gsd") as traj:
            assert traj[0].bonds.N == 240
