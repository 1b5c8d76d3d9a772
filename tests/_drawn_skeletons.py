"""Shared frame of the network tests that draw skeletons by hand (pixel units)."""

import numpy as np

#: Bead radius as imaged [px] given to build_network.
S = 3.0
#: Frame of the drawings [px], and the row a horizontal test crack runs along.
H, W = 80, 120
ROW = 40
#: How far a measured node may sit across a drawn line [px].
ACROSS_TOL = 0.5


def blank(h=H, w=W):
    """An empty (h, w) skeleton."""
    return np.zeros((h, w), bool)
