"""Checkpoints: a run killed (SIGKILL) and resumed ends in the uninterrupted run's state."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import dem
from dem import load_result

ARGS = ["--phi", "2", "--delta-hat", "0.1", "--friction", "0.01", "--beads", "120",
        "--disordered", "--seed", "3"]
PARAMS = dem.Params(phi=2.0, delta_hat=0.1, friction=0.01, beads=120, disordered=True,
                    seed=3)


def _same(a, b):
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.intact, b.intact)
    assert a.events.equals(b.events)
    assert a.iterations == b.iterations
    assert a.stats["relaxations"] == b.stats["relaxations"]


class _Stop(Exception):
    pass


@pytest.mark.parametrize("solver", ["fista", "fire"])
def test_resume_in_process_is_bit_identical(tmp_path, solver):
    params = PARAMS.replace(solver=solver)
    ref = dem.simulate(params)
    ck = tmp_path / "ck.npz"

    def stop_at(frame):
        if frame["step"] == 50:
            raise _Stop

    with pytest.raises(_Stop):
        dem.simulate(params, checkpoint=ck, checkpoint_every=7, observer=stop_at)
    with np.load(ck) as z:
        assert int(z["increments_done"]) == 49
    _same(dem.simulate(params, checkpoint=ck, checkpoint_every=7), ref)
    # A finished checkpoint resumes to the end at once, to the same state again.
    _same(dem.simulate(params, checkpoint=ck), ref)


def test_checkpoint_of_other_parameters_is_refused(tmp_path):
    ck = tmp_path / "ck.npz"
    dem.simulate(PARAMS.replace(n_steps=5, max_overlap_step=10.0), checkpoint=ck)
    with pytest.raises(ValueError, match="other parameters"):
        dem.simulate(PARAMS, checkpoint=ck)
    with pytest.raises(ValueError, match="checkpoint_every"):
        dem.simulate(PARAMS, checkpoint=ck, checkpoint_every=0)


def test_cli_killed_and_resumed_gives_the_identical_state(tmp_path):
    ref_dir, out = tmp_path / "ref", tmp_path / "run"
    cmd = [sys.executable, "-m", "compare", "simulate", *ARGS, "--progress", "off"]
    subprocess.run([*cmd, "--out", str(ref_dir)], check=True, capture_output=True)
    run = [*cmd, "--out", str(out), "--checkpoint-every", "3"]
    proc = subprocess.Popen(run, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ck = out / "checkpoint.npz"
    deadline = time.monotonic() + 120
    while not ck.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL) if proc.poll() is None else None
    proc.wait()
    assert ck.exists()
    killed_mid_run = proc.returncode == -signal.SIGKILL
    assert not (out / "state.npz").exists() or not killed_mid_run
    done = subprocess.run(run, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    _same(load_result(out / "state.npz"), load_result(ref_dir / "state.npz"))


def test_cli_checkpoint_needs_out(capsys):
    from compare.cli import main

    assert main(["simulate", *ARGS, "--checkpoint-every", "2"]) == 2
    assert "needs --out" in capsys.readouterr().err
