"""A bonded lattice disk shrunk at once and jostled, relaxed with the neighbour-list
rebuilds counted: the relaxation tests of the solver options (``rebuild_momentum``,
``solver="fire"``)."""

import numpy as np

import dem
from dem import _kernels as K
from dem.relax import Contacts, relax


def shrunk_lattice(disk_radius, rho=0.97, seed=0):
    """Start, radii, bonds and ``delta_eq`` of a lattice disk shrunk by ``1 - rho`` and
    jostled by 2e-3 R_wet: at 3% its rim contracts by about a bead radius, several
    rebuilds' worth of sliding (skin/2 = 0.15)."""
    pk = dem.lattice_disk(disk_radius, delta_hat=0.1)
    x = pk.positions + np.random.default_rng(seed).normal(0.0, 2e-3, pk.positions.shape)
    return x, pk.radii * rho, pk.bonds, 0.1 * rho ** 6.75


def relax_counting_builds(friction, disk_radius=25, **relax_kw):
    """Relax the shrunk disk; returns ``(x, report, list builds, problem)`` with
    ``problem = (x0, radii, contacts, delta_eq, friction)`` for :func:`max_mapping`."""
    x0, radii, bonds, deq = shrunk_lattice(disk_radius)
    x = x0.copy()
    c = Contacts(bonds, np.ones(len(bonds), bool), x, radii)
    builds = [0]
    build = c.build

    def counted(*a):
        builds[0] += 1
        return build(*a)

    c.build = counted
    rep = relax(x, x0.copy(), radii, c, deq, friction, tol=1e-8, **relax_kw)
    return x, rep, builds[0], (x0, radii, c, deq, friction)


def max_mapping(x, x0, radii, c, deq, friction):
    """Largest gradient-mapping norm at x over every bead, recomputed by the per-bead
    CSR kernel (the solver's own certificate, not the solver's arithmetic)."""
    rows = np.empty(len(x))
    K.stiffness_bound(x, radii, c.indptr, c.nbr, c.kind, deq, rows)
    out = np.zeros(len(x))
    every = np.arange(len(x), dtype=np.int64)
    return K._mapping_over(every, len(x), x, x0, radii, c.indptr, c.nbr, c.kind, 1.0 / deq,
                           1.0 / rows, friction, out)
