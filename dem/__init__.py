"""dem: quasi-static drying of 2D packings of shrinking hydrogel beads (Cho & Datta 2019).

Reduced units throughout: length ``R_wet``, force ``2*pi*gamma*R_wet``, energy
``2*pi*gamma*R_wet**2`` (see ``../shared/design/model.md``).
"""

from dem.packing import Packing, lattice_disk, lattice_disk_radius_for_beads

__all__ = ["Packing", "lattice_disk", "lattice_disk_radius_for_beads"]
