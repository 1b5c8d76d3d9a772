"""What each mode of ``crackscale reproduce`` runs: the sweep centre, the plans, the run lists.

A :class:`Plan` is data only; :func:`sweep_runs`, :func:`finite_size_runs` and
:func:`gallery_runs` turn it into the DEM parameter dicts that the ``dem`` stage runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from compare.packings import PACKINGS
from compare.window import K_MIN, N_MIN, in_window

#: Centre of the sweeps (reduced units): the paper's ``Phi = 2``, ``delta_hat = 0.1``,
#: with ``f_fr = 0.0125`` (``H_eff = 80``) rather than the paper's 0.05. At 0.05 our
#: engine cracks a 613-bead disk down to ``N_u ~ 3``, so that the ``Phi`` and
#: ``delta_hat`` sweeps would run into the fully-cracked floor (``N_u = 4/3``); at
#: 0.0125 they span ``N_u ~ 3 - 100``.
BASE = {"phi": 2.0, "delta_hat": 0.1, "friction": 0.0125}

#: The packing of the paper's Fig. 2a-c (M = 613), the largest used for the gallery.
GALLERY_DISK_RADIUS = 13

#: Upper end of the fit window as a fraction of ``M``: ``N <= M * MAX_N_FRACTION``, i.e.
#: ``1 / K_MIN`` (:mod:`compare.window`, where the one rule is stated). Kept as a public
#: name; it was 0.2 before the window rule (issue 11).
MAX_N_FRACTION = 1.0 / K_MIN

#: Sweep geometries of the plans (``dem.Params`` fields; :func:`geometry_runs`): the
#: perfect lattice and the random jammed packing (the plans' defaults before issue 11).
DEFAULT_GEOMETRIES = ({"disordered": False}, {"disordered": True})

#: The packings ``reproduce`` sweeps (issue 11; benchmarks/results/disorder.md and
#: fidelity.md): an ordered packing is a triangular lattice of beads whose radii scatter
#: by a few percent, as every real bead batch does (uniform in ``[0.95, 1.05]``, seeded),
#: beside the random polydisperse packing bonded where touching at jamming. The perfect
#: lattice is the idealised limit; it cracks into clusters about 1.2-1.5 times the
#: disordered lattice's and the random packing's N_cells, path-chaotically.
#: They are :data:`compare.packings.PACKINGS`' ``"ordered"`` and ``"disordered"``, the
#: packings matched to the images too.
PHYSICAL_GEOMETRIES = (PACKINGS["ordered"], PACKINGS["disordered"])


@dataclass(frozen=True)
class Plan:
    """What one mode of :func:`reproduce` runs.

    Attributes
    ----------
    name : str
    disk_radius : int
        Lattice-disk radius of the sweep packings [lattice spacings] (13 -> M = 613).
    seeds : tuple of int
        Seeds run for every seeded geometry at every sweep point (an ensemble per
        point; :func:`geometry_runs`).
    frictions, phis, delta_hats : tuple of float
        Sweep values of ``f_fr`` (``H_eff = 1/f_fr``), ``Phi`` and ``delta_hat``; each
        sweep varies one and holds the others at :data:`BASE`.
    finite_size_radii : tuple of int
        Disk radii of the finite-size series at the base point (ordered + seeds).
    matched_disk_radius : int
        Disk radius of the simulations matched to the images.
    matched_draws : int
        Draws of the uncertain image inputs per image (0: nominal values only).
    n_boot : int
        Bootstrap resamples of the free fits.
    images : int or None
        Analyse at most this many images (None: all).
    gallery : bool
        Run and draw the gallery.
    geometries : tuple of dict
        The packings of the sweeps and of the finite-size series, each a dict of
        ``dem.Params`` fields (e.g. ``{"disordered": False, "lattice_polydispersity":
        0.05}``), run at every seed of ``seeds``; a geometry whose packing does not
        depend on the seed (:func:`seeded` is False: the perfect lattice) runs once, at
        seed 0. A ``"seeded"`` key (bool) overrides that judgement.
    dem_size : str
        The simulations' ``N`` in the collapse (:func:`compare.tables.with_dem_size`):
        ``"auto"`` (default) is ``N_cells``, the crack length in the cell frame that
        the images' ``N`` measures too.
    matched_seeds : tuple of int or None
        Seeds of the runs matched to each image (None: ``seeds``). Their spread is the
        DEM's error bar against one imaged state, so it wants more runs than a sweep
        point's mean does: a standard deviation from two runs has one degree of freedom.
    """

    name: str
    disk_radius: int
    seeds: tuple
    frictions: tuple
    phis: tuple
    delta_hats: tuple
    finite_size_radii: tuple
    matched_disk_radius: int
    matched_draws: int
    n_boot: int
    images: int | None = None
    gallery: bool = True
    geometries: tuple = DEFAULT_GEOMETRIES
    dem_size: str = "auto"
    matched_seeds: tuple | None = None


def fit_mask(table: pd.DataFrame, *, min_n=N_MIN, min_clusters=K_MIN) -> np.ndarray:
    """Rows in the fit window: :func:`compare.window.in_window` (the rule is stated there).

    Image rows use the imaged packing's bead count as ``M``
    (``compare.rows.experiment_row``); rows without ``M`` are judged by ``N >= min_n``.
    """
    return in_window(table, min_n=min_n, min_clusters=min_clusters)


def seeded(geometry: dict) -> bool:
    """Whether a geometry's packing depends on the seed.

    A ``"seeded"`` key decides when given. Otherwise every geometry is seeded except the
    perfect lattice: ordered, with every other field at its ``dem.Params`` default (so
    that a lattice given any seeded disorder input, such as a polydispersity, is run at
    every seed).
    """
    if "seeded" in geometry:
        return bool(geometry["seeded"])
    if geometry.get("disordered", False):
        return True
    from dataclasses import MISSING, fields

    import dem

    defaults = {f.name: f.default for f in fields(dem.Params) if f.default is not MISSING}
    return any(k not in ("disordered", "seed") and v != defaults.get(k, object())
               for k, v in geometry.items())


def geometry_runs(plan: Plan) -> list[dict]:
    """The Params dicts of the plan's geometries, one per seed: ``geometry + {seed}``."""
    out = []
    for g in plan.geometries:
        fields_ = {k: v for k, v in g.items() if k != "seeded"}
        seeds = plan.seeds if seeded(g) else (0,)
        out += [{**fields_, "seed": s} for s in seeds]
    return out


PLANS = {
    # Test-suite mode (hidden option): the smallest thing that exercises every stage.
    # (strong friction and large shrinkage: a 127-bead disk must crack into 10 or more
    # clusters for its points to lie in the fit window)
    "tiny": Plan("tiny", disk_radius=6, seeds=(1,), frictions=(0.1, 0.05, 0.025),
                 phis=(2.0, 3.0, 4.0), delta_hats=(0.05, 0.1, 0.2),
                 finite_size_radii=(5, 6), matched_disk_radius=6, matched_draws=0,
                 n_boot=200, images=3, gallery=True, geometries=PHYSICAL_GEOMETRIES),
    # The README's first command: about 2 min on two cores (README).
    # (matched runs, here and in "full", at disk radius 13: the size of the packings the
    # sample images were rendered from, M = 613 ordered and about 580 disordered)
    # (four seeds per image: the sd of two runs was below that of eight for 8 of the 9
    # images, by 1.3-17 times, benchmarks/results/matched_spread.md)
    "quick": Plan("quick", disk_radius=13, seeds=(1, 2),
                  frictions=(0.05, 0.025, 0.0125, 0.00625),
                  phis=(1.25, 1.5, 2.0, 3.0, 4.0), delta_hats=(0.025, 0.05, 0.1, 0.2, 0.4),
                  finite_size_radii=(8, 13, 18), matched_disk_radius=13, matched_draws=0,
                  n_boot=1000, geometries=PHYSICAL_GEOMETRIES, matched_seeds=(1, 2, 3, 4)),
    # Large packings (N << M), repeated seeds, finite-size series; about 13 min on two
    # cores (README).
    "full": Plan("full", disk_radius=30, seeds=(1, 2, 3),
                 frictions=(0.05, 0.025, 0.0125, 0.00625, 0.003125),
                 phis=(1.25, 1.5, 2.0, 3.0, 4.0, 6.0),
                 delta_hats=(0.0125, 0.025, 0.05, 0.1, 0.2, 0.4),
                 finite_size_radii=(5, 9, 13, 20, 30, 45), matched_disk_radius=13,
                 matched_draws=3, n_boot=2000, geometries=PHYSICAL_GEOMETRIES),
}


def sweep_runs(plan: Plan) -> list[tuple[str, dict]]:
    """``(sweep, params)`` for Fig. 2d-f: every geometry and seed at each sweep value."""
    out = []
    geoms = geometry_runs(plan)
    for var, key, vals in (("H_eff", "friction", plan.frictions), ("Phi", "phi", plan.phis),
                           ("delta_hat", "delta_hat", plan.delta_hats)):
        for v in vals:
            for g in geoms:
                out.append((var, {**BASE, key: v, "disk_radius": plan.disk_radius, **g}))
    return out


def finite_size_runs(plan: Plan) -> list[dict]:
    """The finite-size series at :data:`BASE`: every geometry and seed at every radius."""
    geoms = geometry_runs(plan)
    return [{**BASE, "disk_radius": r, **g} for r in plan.finite_size_radii for g in geoms]


def gallery_runs(plan: Plan) -> list[dict]:
    """Fig. 2a-c: low Phi; high Phi; high Phi with less compression (M <= 613).

    At the paper's ``f_fr = 0.05`` (and at ``Phi = 8.5``) our packings break into single
    beads, which shows nothing; the gallery uses the sweeps' friction and ``Phi = 4``.
    """
    cases = [{**BASE, "phi": 2.0}, {**BASE, "phi": 4.0},
             {**BASE, "phi": 4.0, "delta_hat": 0.025}]
    return [{**c, "disk_radius": min(plan.disk_radius, GALLERY_DISK_RADIUS)} for c in cases]
