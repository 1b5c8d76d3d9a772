"""The DEM packings an experiment's metadata can name (``packing`` column).

Used by the matched runs of ``reproduce`` (:func:`compare.reproduce.stages`), by the
metadata reader (:func:`compare.rows.normalize_metadata`, which refuses unknown names)
and by the plans' sweep geometries (:data:`compare.reproduce.plans.PHYSICAL_GEOMETRIES`).
"""

from __future__ import annotations

import math

#: The DEM packing matched to an experiment's ``packing`` (metadata column; issue 11's
#: physical geometries, benchmarks/results/disorder.md): ``"ordered"`` is a triangular
#: lattice whose bead radii scatter by 5% as every real bead batch does, ``"disordered"``
#: the random polydisperse packing bonded where touching at jamming, ``"lattice"`` the
#: perfect lattice (the idealised limit). Values are ``dem.Params`` fields.
PACKINGS = {
    "ordered": {"disordered": False, "lattice_polydispersity": 0.05},
    "disordered": {"disordered": True},
    "lattice": {"disordered": False},
}

#: Packing assumed for an experiment whose metadata gives none: real packings of beads
#: poured and dried are disordered.
DEFAULT_PACKING = "disordered"


def packing_geometry(row) -> dict:
    """The ``dem.Params`` fields of the packing matched to one experiment.

    Parameters
    ----------
    row : mapping or pandas.Series
        An experiment's metadata; its ``packing`` entry (``"ordered"``,
        ``"disordered"`` or ``"lattice"``, :data:`PACKINGS`) names the packing. Missing
        or blank: :data:`DEFAULT_PACKING`.

    Returns
    -------
    dict
        A copy of the :data:`PACKINGS` entry.

    Raises
    ------
    ValueError
        For a name not in :data:`PACKINGS`.

    Examples
    --------
    >>> packing_geometry({"packing": "ordered"})
    {'disordered': False, 'lattice_polydispersity': 0.05}
    >>> packing_geometry({})
    {'disordered': True}
    """
    name = row.get("packing") if hasattr(row, "get") else None
    if name is None or (isinstance(name, float) and math.isnan(name)) or not str(name).strip():
        name = DEFAULT_PACKING
    name = str(name).strip().lower()
    if name not in PACKINGS:
        raise ValueError(f"unknown packing {name!r} in the metadata: use one of "
                         f"{', '.join(PACKINGS)}")
    return dict(PACKINGS[name])
