"""dem: quasi-static drying of 2D packings of shrinking hydrogel beads (Cho & Datta 2019).

Reduced units throughout: length ``R_wet``, force ``2*pi*gamma*R_wet``, energy
``2*pi*gamma*R_wet**2`` (see ``../shared/design/model.md``).

Public names (imported on first use, so that ``import dem.params`` and the command
line's ``--help`` do not load numba)::

    dem.Params(...); dem.simulate(params) -> dem.Result; dem.load_result(path)
    dem.render(state, ...) -> dem.Rendering; dem.write_micrograph(rendering, path)
    dem.FrameRecorder(every=...) (an observer); dem.render_time_lapse(frames, ...)
    dem.lattice_disk(...), dem.lattice_disk_radius_for_beads(...), dem.Packing
    dem.packing_stats(packing, delta_hat) -> dict
    dem.hairline_breaks(...), dem.OPEN_GAP
"""

import importlib
from pathlib import Path

from _crackscale_io import drop_stale_cache

# Before any kernel is loaded: numba does not notice that a kernel inlined from another
# file changed (``_crackscale_io``), so an edit of any kernel file drops the cache.
drop_stale_cache(Path(__file__).resolve().parent)

_EXPORTS = {
    "simulate": "dem.drying",
    "Packing": "dem.packing", "lattice_disk": "dem.packing",
    "lattice_disk_radius_for_beads": "dem.packing", "packing_stats": "dem.packing",
    "Params": "dem.params",
    "Rendering": "dem.rendering", "render": "dem.rendering",
    "write_micrograph": "dem.rendering",
    "FrameRecorder": "dem.time_lapse", "TimeLapse": "dem.time_lapse",
    "render_time_lapse": "dem.time_lapse", "write_time_lapse": "dem.time_lapse",
    "OPEN_GAP": "dem.result", "Result": "dem.result", "hairline_breaks": "dem.result",
    "load_result": "dem.result",
}

__all__ = ["Packing", "lattice_disk", "lattice_disk_radius_for_beads", "packing_stats",
           "Params", "simulate", "Result", "load_result", "hairline_breaks", "OPEN_GAP",
           "render", "Rendering", "write_micrograph", "FrameRecorder", "TimeLapse",
           "render_time_lapse", "write_time_lapse"]


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module 'dem' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
