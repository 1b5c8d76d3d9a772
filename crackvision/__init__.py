"""crackvision: from a micrograph of a dried packing to the crack network, L_c, clusters and N.

>>> import crackvision
>>> res = crackvision.analyze("packing.tif", bead_radius=40.0)      # doctest: +SKIP
>>> res.summary()["crack_length_um"], res.N, res.N_err               # doctest: +SKIP

``crackvision.analyze_many(paths, workers=...)`` analyses many images in worker
processes into one table; ``crackvision.analyze_stack(path)`` a time-lapse stack frame
by frame into a time series. ``crackvision.synthetic`` makes synthetic micrographs with exact ground truth.
``crackvision.reuse_freed_memory()`` makes a process that analyses many large images
about a fifth faster, at the cost of keeping its peak memory (the ``crackscale``
command and the batch workers call it). This package never imports ``dem`` or
``compare``.
"""

from ._memory import reuse_freed_memory
from .analysis import CrackAnalysis, analyze
from .batch import analyze_many
from .io import read_image
from .timelapse import StackAnalysis, analyze_stack

__all__ = ["analyze", "CrackAnalysis", "read_image", "analyze_many", "analyze_stack",
           "StackAnalysis", "reuse_freed_memory"]
