"""crackvision: from a micrograph of a dried packing to the crack network, L_c, clusters and N.

>>> import crackvision
>>> res = crackvision.analyze("packing.tif", bead_radius=40.0)      # doctest: +SKIP
>>> res.summary()["crack_length_um"], res.N, res.N_err               # doctest: +SKIP

``crackvision.synthetic`` makes synthetic micrographs with exact ground truth.
This package never imports ``dem`` or ``compare``.
"""

from .analysis import CrackAnalysis, analyze
from .io import read_image

__all__ = ["analyze", "CrackAnalysis", "read_image"]
