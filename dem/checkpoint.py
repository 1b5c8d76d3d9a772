"""Checkpoints of a drying run: save the state between increments, resume bit for bit.

A checkpoint is one ``.npz`` written atomically (``dem._fileio.atomic_output``), so a
run killed at any moment (SIGKILL included) leaves either the previous checkpoint or
the new one. It holds everything the rest of the run depends on: positions, intact
bonds, radius ratio, the event log and counters, the secant predictor's last
displacement, and the neighbour list as it is (its pair order fixes the order of the
force sums, so rebuilding it from the positions would change the last bits). The
event relaxer's state is rebuilt from these at the next increment, as in an
uninterrupted run, so ``simulate(..., checkpoint=path)`` resumed from it gives the same
final state bit for bit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from dem._fileio import atomic_output

__all__ = ["save", "load", "CHECKPOINT_VERSION"]

CHECKPOINT_VERSION = 1
_CONTACT_ARRAYS = ("indptr", "nbr", "kind", "pairs", "pair_kind", "bond_slots", "bond_pair",
                   "ref_pos", "slot_ref")
_COUNTERS = ("iterations", "work", "relaxations", "unconverged", "step_index")


def save(path, run, increments_done, elapsed_s):
    """Write the state of ``run`` (a ``dem.drying._Run``) after ``increments_done``.

    Parameters
    ----------
    path : str or Path
        Target ``.npz``; replaced atomically.
    run : dem.drying._Run
        The run, between two increments.
    increments_done : int
        Drying increments completed (the schedule resumes at the next one).
    elapsed_s : float
        Wall time spent so far [s] (summed over resumes, for the result's ``wall_s``).
    """
    c = run.contacts
    ev = np.array(run.events, dtype=object).reshape(-1, 6)
    arrays = {f"contacts_{k}": getattr(c, k) for k in _CONTACT_ARRAYS}
    arrays.update({
        "version": np.int64(CHECKPOINT_VERSION),
        "params_json": np.array(json.dumps(run.p.to_dict(), sort_keys=True)),
        "increments_done": np.int64(increments_done),
        "elapsed_s": np.float64(elapsed_s),
        "x": run.x, "intact": run.intact, "rho": np.float64(run.rho),
        "initial": run.initial,
        "contacts_built_rmax": np.float64(c.built_rmax),
        "max_residual": np.float64(run.max_residual),
        "last_converged": np.bool_(run._last_converged),
        "last_drho": np.float64(run._last_drho),
        "has_last_disp": np.bool_(run._last_disp is not None),
        "last_disp": run._last_disp if run._last_disp is not None else np.zeros((0, 2)),
        "ev_step": ev[:, 0].astype(np.int64), "ev_rho": ev[:, 1].astype(np.float64),
        "ev_bond": ev[:, 2].astype(np.int64), "ev_i": ev[:, 3].astype(np.int64),
        "ev_j": ev[:, 4].astype(np.int64), "ev_stretch": ev[:, 5].astype(np.float64),
    })
    for k in _COUNTERS:
        arrays[k] = np.int64(getattr(run, k))
    with atomic_output(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)


def load(path, run):
    """Restore ``run`` (freshly built from the same Params) from ``path``.

    Returns
    -------
    (increments_done, elapsed_s) : (int, float)

    Raises
    ------
    ValueError
        If the checkpoint was written for other parameters or by another version.
    OSError
        If the file cannot be read.
    """
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
    except (ValueError, EOFError) as exc:
        raise ValueError(f"{path}: not a readable checkpoint ({exc})") from None
    with z:
        if int(z["version"]) != CHECKPOINT_VERSION:
            raise ValueError(f"{path}: checkpoint version {int(z['version'])}, expected "
                             f"{CHECKPOINT_VERSION}")
        mine = json.dumps(run.p.to_dict(), sort_keys=True)
        if str(z["params_json"]) != mine:
            raise ValueError(f"{path}: checkpoint of a run with other parameters "
                             f"({str(z['params_json'])}); remove it or use another --out")
        if z["x"].shape != run.x.shape or z["intact"].shape != run.intact.shape:
            raise ValueError(f"{path}: checkpoint of another packing")
        run.x[:] = z["x"]
        run.intact[:] = z["intact"]
        run.initial = z["initial"].copy()
        run.set_radius(float(z["rho"]))
        c = run.contacts
        for k in _CONTACT_ARRAYS:
            setattr(c, k, np.ascontiguousarray(z[f"contacts_{k}"]).copy())
        c.built_rmax = float(z["contacts_built_rmax"])
        c.pair_force = np.zeros((len(c.pairs), 2))
        c.pair_reff = np.zeros(len(c.pairs))
        for k in _COUNTERS:
            setattr(run, k, int(z[k]))
        run.max_residual = float(z["max_residual"])
        run._last_converged = bool(z["last_converged"])
        run._last_drho = float(z["last_drho"])
        run._last_disp = z["last_disp"].copy() if bool(z["has_last_disp"]) else None
        run.events = [(int(s), float(r), int(b), int(i), int(j), float(t)) for s, r, b, i, j, t
                      in zip(z["ev_step"], z["ev_rho"], z["ev_bond"], z["ev_i"], z["ev_j"],
                             z["ev_stretch"])]
        return int(z["increments_done"]), float(z["elapsed_s"])
