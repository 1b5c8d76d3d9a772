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

from pathlib import Path as _Path

from _crackscale_io import drop_stale_cache as _drop_stale_cache

# Before any kernel is loaded (see _crackscale_io: numba does not notice an edit of a
# kernel that another file's kernel calls).
_drop_stale_cache(_Path(__file__).resolve().parent)

from ._memory import reuse_freed_memory  # noqa: E402
from .analysis import CrackAnalysis, analyze  # noqa: E402
from .batch import analyze_many  # noqa: E402
from .io import read_image  # noqa: E402
from .timelapse import StackAnalysis, analyze_stack  # noqa: E402

__all__ = ["analyze", "CrackAnalysis", "read_image", "analyze_many", "analyze_stack",
           "StackAnalysis", "reuse_freed_memory"]
