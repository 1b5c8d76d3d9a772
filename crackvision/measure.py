"""Characteristic cluster size ``N`` and its first-order uncertainty (model.md section 6).

From the total crack length (paper; exact for hexagonal clusters tiling the packing)::

    N_L = 2 sqrt(3) pi eta Rp**4 / (L_eff**2 R**2),   L_eff = L_c - L_b / 2
    (sN/N)**2 = (s_eta/eta)**2 + (4 s_Rp/Rp)**2 + (2 s_L/L_eff)**2 + (2 s_R/R)**2

``L_c`` is the total crack length with the packing boundary ``L_b`` included (the
paper's and the JSON contract's ``crack_length``). In ``N`` the boundary counts half
(a **choice**, refining model.md section 6): an interior crack borders two clusters but
the outline only one, so the mean cluster perimeter is ``(2 L_int + L_b) / n_clusters``
and hexagonal clusters of area ``a`` satisfy ``a = 2 sqrt(3) A**2 / L_eff**2`` exactly,
bounded packing included. This is also how the simulation's ``u = 3M - B`` counts the
boundary (a missing outer neighbour is one missing contact, half a bond), so ``N_L``
agrees with ``N_u = 12 M**2 / u**2`` for weakly cracked packings too: an uncracked disk
gives ``N_L = (2 sqrt(3) / pi) M = 1.10 M`` (``N_u`` of the 91-bead lattice disk: 1.003 M),
where counting the boundary in full would give 0.28 M.

and from the mean cluster area ``<A>`` (beads per mean cluster)::

    N_A = eta <A> (Rp / Rp_img)**2 / (pi R**2)
    (sN/N)**2 = (s_eta/eta)**2 + (s_<A>/<A>)**2 + (2 s_R/R)**2 + (2 s_Rp/Rp)**2

**Frames.** ``R`` and ``Rp`` must be taken in one frame. In the image's own frame
``R`` is the imaged bead radius and the areas are read off the image
(:func:`crackvision.analyze`, ``packing_area``). A dried packing's cracks have opened:
the beads fill the *solid* area (outline less the crack gaps), so the bead count is
``M = eta A_solid / (pi R**2)``; but the network's centre lines run down the middle
of the opened cracks, so the cells they cut tile the whole *outline* area, ``K =
L_eff**2 / (2 sqrt(3) A_outline)`` of them. ``N = M / K`` is the *cell frame*
(``packing_area="cells"``, the default; ``Rp**4 = Rp_solid**2 Rp_outline**2``, what the DEM's
``N_cells`` is): a packing shattered into single beads reads about one bead per
cluster. The *solid frame* (``"solid"``, ``Rp`` of the solid area for both counts; the
DEM's ``N_crack``) counts the cells in the solid area too and so undercounts by
``A_solid / A_outline`` where cracks are wide (a third of the cell frame's ``N`` at
``Phi`` 6 on a simulated lattice, below one bead). ``"outline"`` takes both counts
from the outlined area and so counts the opened cracks as beads (``N`` up to 1.9
times the solid frame's on the loop's dried packings). The paper's form uses the wet
bead radius ``R_wet`` and the initial packing radius; it agrees only where the network
still tessellates the initial packing area. The factor ``(Rp / Rp_img)**2`` carries an
imaged cluster area into the frame of ``Rp`` (in the cell frame, the solid area's:
beads per imaged cluster).

The default packing area fraction is the close-packed 2-D value ``pi/(2 sqrt 3)``
(0.9069; a **choice**).
"""

from __future__ import annotations

import math

HEX_PACKING_FRACTION = math.pi / (2 * math.sqrt(3))
#: The frames ``N`` can be read in (``crackvision.analyze``'s ``packing_area``; module
#: docstring, "Frames").
PACKING_AREAS = ("cells", "solid", "outline")
#: ``crackvision.analyze``'s default ``packing_area``.
DEFAULT_PACKING_AREA = "cells"


def n_from_length(crack_length, *, packing_radius, bead_radius, packing_fraction=HEX_PACKING_FRACTION,
                  boundary_length=0.0, crack_length_err=0.0, packing_radius_err=0.0,
                  bead_radius_err=0.0, packing_fraction_err=0.0) -> tuple[float, float]:
    """Cluster size from the total crack length, ``(N, N_err)``.

    Parameters
    ----------
    crack_length : float
        ``L_c``, total crack length including the packing boundary [length].
    packing_radius, bead_radius : float
        ``Rp`` and ``R`` [same length unit as ``crack_length``].
    packing_fraction : float
        Area fraction ``eta`` of beads in the packing.
    boundary_length : float
        ``L_b``, the part of ``crack_length`` that is the packing outline; it enters
        ``N`` at half weight (module docstring). 0 when the packing fills the frame.
    crack_length_err, packing_radius_err, bead_radius_err, packing_fraction_err : float
        Standard uncertainties, in the units of the quantity.

    Returns
    -------
    N : float
        Beads per cluster (dimensionless).
    N_err : float
        First-order standard uncertainty of ``N``.

    Examples
    --------
    With the close-packed ``eta = pi/(2 sqrt 3)`` the prefactor is ``pi**2``:

    >>> N, N_err = n_from_length(100.0, packing_radius=50.0, bead_radius=1.0, crack_length_err=2.0)
    >>> round(N / (math.pi**2 * 50.0**4 / 100.0**2), 12), round(N_err / N, 6)
    (1.0, 0.04)
    """
    Lb = float(boundary_length)
    if not (math.isfinite(Lb) and 0 <= Lb <= float(crack_length)):
        raise ValueError(f"boundary length must lie between 0 and the crack length, got {Lb!r}")
    L = float(crack_length) - 0.5 * Lb
    Rp, R, eta = map(float, (packing_radius, bead_radius, packing_fraction))
    for name, v in (("crack length", L), ("packing radius", Rp), ("bead radius", R),
                    ("packing fraction", eta)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be positive to compute N, got {v!r}")
    N = 2 * math.sqrt(3) * math.pi * eta * Rp ** 4 / (L ** 2 * R ** 2)
    rel = math.hypot(math.hypot(packing_fraction_err / eta, 4 * packing_radius_err / Rp),
                     math.hypot(2 * crack_length_err / L, 2 * bead_radius_err / R))
    return N, N * rel


def n_from_area(mean_area, *, bead_radius, packing_fraction=HEX_PACKING_FRACTION, area_scale=1.0,
                mean_area_err=0.0, bead_radius_err=0.0, packing_fraction_err=0.0,
                area_scale_rel_err=0.0) -> tuple[float, float]:
    """Cluster size from the mean cluster area, ``(N, N_err)``.

    Parameters
    ----------
    mean_area : float
        Mean cluster area ``<A>`` in the image [length**2].
    bead_radius : float
        ``R`` [length].
    packing_fraction : float
        ``eta``.
    area_scale : float
        ``(Rp / Rp_img)**2``: carries the imaged area into the frame of ``R``.
    mean_area_err, bead_radius_err, packing_fraction_err : float
        Standard uncertainties.
    area_scale_rel_err : float
        Relative uncertainty of ``area_scale``.

    Returns
    -------
    N, N_err : float
    """
    A, R, eta = float(mean_area), float(bead_radius), float(packing_fraction)
    if not (A > 0 and R > 0 and eta > 0):
        raise ValueError("mean cluster area, bead radius and packing fraction must be positive")
    N = eta * A * area_scale / (math.pi * R ** 2)
    rel = math.hypot(math.hypot(packing_fraction_err / eta, mean_area_err / A),
                     math.hypot(2 * bead_radius_err / R, area_scale_rel_err))
    return N, N * rel
