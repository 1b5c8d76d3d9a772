"""Characteristic cluster size ``N`` and its first-order uncertainty (model.md section 6).

From the total crack length (paper; exact for hexagonal clusters tiling the packing)::

    N_L = 2 sqrt(3) pi eta Rp**4 / (L_c**2 R**2)
    (sN/N)**2 = (s_eta/eta)**2 + (4 s_Rp/Rp)**2 + (2 s_L/L_c)**2 + (2 s_R/R)**2

and from the mean cluster area ``<A>`` (beads per mean cluster)::

    N_A = eta <A> (Rp / Rp_img)**2 / (pi R**2)
    (sN/N)**2 = (s_eta/eta)**2 + (s_<A>/<A>)**2 + (2 s_R/R)**2 + (2 s_Rp/Rp)**2

**Frames.** ``R`` and ``Rp`` must be taken in one frame. In the image's own frame
(the default) ``R`` is the imaged bead radius and ``Rp`` the imaged packing radius;
this is the count of beads per cluster that agrees with the simulation's ``N_u``. The
paper's form uses the wet bead radius ``R_wet`` and the initial packing radius; it
agrees only where the network still tessellates the initial packing area. The factor
``(Rp / Rp_img)**2`` carries an imaged cluster area into the frame of ``Rp``.

The default packing area fraction is the close-packed 2-D value ``pi/(2 sqrt 3)``
(0.9069; a **choice**).
"""

from __future__ import annotations

import math

HEX_PACKING_FRACTION = math.pi / (2 * math.sqrt(3))


def n_from_length(crack_length, *, packing_radius, bead_radius, packing_fraction=HEX_PACKING_FRACTION,
                  crack_length_err=0.0, packing_radius_err=0.0, bead_radius_err=0.0,
                  packing_fraction_err=0.0) -> tuple[float, float]:
    """Cluster size from the total crack length, ``(N, N_err)``.

    Parameters
    ----------
    crack_length : float
        ``L_c``, total crack length including the packing boundary [length].
    packing_radius, bead_radius : float
        ``Rp`` and ``R`` [same length unit as ``crack_length``].
    packing_fraction : float
        Area fraction ``eta`` of beads in the packing.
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
    L, Rp, R, eta = map(float, (crack_length, packing_radius, bead_radius, packing_fraction))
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
