"""Hand-built bead chains for the event tests (handed to ``simulate`` through the
``with_packing`` fixture of conftest.py)."""

import numpy as np

from dem.packing import Packing


def chain(gaps):
    """Beads of radius 1 on the x axis, centre distances ``gaps``, bonded in a row."""
    x = np.concatenate([[0.0], np.cumsum(gaps)])
    pos = np.column_stack([x, np.zeros_like(x)])
    bonds = np.array([(k, k + 1) for k in range(len(gaps))], dtype=np.int64)
    return Packing(positions=pos, radii=np.ones(len(x)), bonds=bonds)

