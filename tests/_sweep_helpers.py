"""Cheap stand-ins for ``dem.simulate`` used by the sweep tests (importable by workers).

The fake's behaviour is chosen by the run's ``seed``, since only the parameters travel
to a worker: :data:`FAIL_SEED` raises, :data:`CRASH_SEED` kills the worker process.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

FAIL_SEED = 13
CRASH_SEED = 66


class FakeResult:
    """The part of ``dem.Result`` a sweep uses: ``params``, ``summary()``, ``save()``."""

    def __init__(self, params):
        self.params = params
        # Lattice disk counts of the paper's sizes; anything else: a made-up count.
        self.M = {5.0: 91, 13.0: 613}.get(params.disk_radius, 7)
        self.u = 3 * self.M - 2 * self.M + int(params.phi)

    def summary(self) -> dict:
        p = self.params
        return {"M": self.M, "bonds_initial": 2 * self.M, "bonds_intact": 2 * self.M - 1,
                "u": self.u, "N_u": 12 * self.M**2 / self.u**2, "n_clusters": 1,
                "mean_cluster_size": float(self.M), "events": 1, "iterations": 1,
                "wall_s": 0.0, "phi": p.phi, "delta_hat": p.delta_hat,
                "friction": p.friction, "m": p.m, "H_eff": p.H_eff, "pid": os.getpid()}

    def save(self, path) -> None:
        np.savez(path, positions=np.zeros((self.M, 2)),
                 params_json=json.dumps(self.params.to_dict()),
                 summary_json=json.dumps(self.summary()))


def fake_run(params, **kwargs):
    """Instant fake run; fails or crashes for the special seeds."""
    if params.seed == FAIL_SEED:
        raise ValueError(f"fake failure for seed {params.seed}")
    if params.seed == CRASH_SEED:
        os._exit(9)  # as if the OS killed the worker
    return FakeResult(params)


def slow_fake_run(params, **kwargs):
    """Fake run taking 0.25 s, so that a sweep can be killed in the middle.

    With ``SWEEP_TEST_PIDS`` set to a folder, each worker leaves its pid there, so that
    a test can check that no worker outlives a killed sweep.
    """
    pid_dir = os.environ.get("SWEEP_TEST_PIDS")
    if pid_dir:
        open(os.path.join(pid_dir, str(os.getpid())), "w").close()
    time.sleep(0.25)
    return fake_run(params, **kwargs)
