"""dem: quasi-static drying of 2D packings of shrinking hydrogel beads (Cho & Datta 2019).

Reduced units throughout: length ``R_wet``, force ``2*pi*gamma*R_wet``, energy
``2*pi*gamma*R_wet**2`` (see ``../shared/design/model.md``).
"""

from dem.drying import simulate
from dem.packing import Packing, lattice_disk, lattice_disk_radius_for_beads
from dem.params import Params
from dem.rendering import Rendering, render, write_micrograph
from dem.result import OPEN_GAP, Result, hairline_breaks, load_result

__all__ = ["Packing", "lattice_disk", "lattice_disk_radius_for_beads",
           "Params", "simulate", "Result", "load_result", "hairline_breaks", "OPEN_GAP",
           "render", "Rendering", "write_micrograph"]
