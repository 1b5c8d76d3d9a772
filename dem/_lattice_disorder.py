"""Ordered packings with quenched disorder: a lattice disk with polydisperse radii and
jittered sites, relaxed to the wet equilibrium.

Recipe (lengths in the mean wet radius, which is 1):

1. The triangular-lattice disk of ``dem.packing.lattice_disk``: sites at spacing
   ``2 - delta_hat``, bonds between lattice nearest neighbours.
2. With ``lattice_polydispersity = p > 0``: wet radii uniform in ``[1-p, 1+p]``,
   rescaled to mean 1 (so they lie in that interval up to the rescale factor, which
   differs from 1 by about ``p / sqrt(3 M)``).
3. With ``site_jitter = j > 0``: each site displaced uniformly in a disk of radius ``j``.
4. Frictionless relaxation under the bonded law (model.md section 3) to equilibrium;
   bonds whose beads no longer touch are dropped (``dem._disordered.equilibrate``).

Random draws come from ``numpy.random.default_rng(seed)`` in that order (radii only if
``p > 0``, then jitter only if ``j > 0``), so the same seed gives the same packing bit
for bit. With ``p = j = 0`` the result is ``lattice_disk``'s, untouched: the seed does
not enter.
"""

from __future__ import annotations

import numpy as np

from dem.packing import Packing, lattice_disk, lattice_disk_radius_for_beads

__all__ = ["ordered_disk"]


def ordered_disk(params) -> Packing:
    """The ordered (lattice) wet packing for ``params`` (a ``dem.Params``).

    Returns
    -------
    Packing
        Centres [R_wet], wet radii (mean 1), bonds ``i < j`` (lattice neighbours that
        touch after the equilibration).
    """
    radius = params.disk_radius
    if radius is None:
        radius = lattice_disk_radius_for_beads(params.beads)
    base = lattice_disk(radius, delta_hat=params.delta_hat)
    p, jitter = params.lattice_polydispersity, params.site_jitter
    if p == 0 and jitter == 0:
        return base
    from dem._disordered import equilibrate

    rng = np.random.default_rng(params.seed)
    n = base.n_beads
    r = base.radii.copy()
    if p > 0:
        r = rng.uniform(1.0 - p, 1.0 + p, n)
        r /= r.mean()
    x = base.positions.copy()
    if jitter > 0:
        # uniform in a disk: radius ~ sqrt(U) so that the area density is flat
        rad = jitter * np.sqrt(rng.uniform(0.0, 1.0, n))
        ang = rng.uniform(0.0, 2.0 * np.pi, n)
        x += np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    x = np.ascontiguousarray(x)
    bonds = equilibrate(x, r, base.bonds, params.delta_hat)
    return Packing(positions=x, radii=np.ascontiguousarray(r), bonds=bonds)
