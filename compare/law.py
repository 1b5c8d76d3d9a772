"""The scaling law itself (paper eq. 5; model.md §7): exponents, collapse variable, constants.

``N = C * delta_hat**(2/3) * Phi**(-(2m/3 + 2/9)) * H_eff**(4/3)``; the exponents for a
stiffening exponent ``m`` are :func:`theory_exponents`. Shared by the fit, the figures
and the report, which therefore need not import each other.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

#: The paper's stiffening exponent, ``K ~ R**(-3m)`` (Hertzian beads): the default ``m``
#: everywhere. The same value as ``dem.Params``' default (a test checks); not imported
#: from ``dem``, so that fitting a table does not load the simulation.
M_DEFAULT = 9 / 4

#: Order of the exponents everywhere (design-matrix columns after the intercept).
VARIABLES = ("delta_hat", "Phi", "H_eff")

#: The paper's fitted prefactor and its coefficient of determination (own definition of N).
PAPER_C = 3.39
PAPER_R2 = 0.98

#: DEM observables that can serve as the simulations' ``N`` in a collapse
#: (:func:`compare.tables.with_dem_size`), with what each measures. ``N_u`` is what
#: :func:`compare.rows.simulation_row` puts in ``N``.
DEM_SIZES = {
    "N_u": "12 M^2/u^2, u = 3M - B missing bonds",
    "N_open": "12 M^2/u_open^2, hairline breaks counted as bonds",
    "N_crack": "2 sqrt(3) M A_solid/L_eff^2, from the crack length as for images (solid frame)",
    "N_cells": "2 sqrt(3) M A_outline/L_eff^2, from the crack length as for images (cell frame)",
}

#: The DEM observable an image's ``N`` estimates, by the frame crackvision read it in
#: (``crackvision.analyze``'s ``packing_area``; the summary's ``N_radii["packing"]``):
#: the cell frame (the outline area cut into cells) is ``N_cells``, the solid frame
#: ``N_crack`` (dem.crack_size). The outline frame has no DEM twin.
FRAME_DEM_SIZES = {"cells": "N_cells", "solid": "N_crack"}

#: The DEM observable that ``crackscale collapse`` and ``reproduce`` fit by default
#: (``dem_size="auto"``): the crack length in the cell frame, what crackvision's default
#: ``N`` of an image estimates (issue 11: one observable on both sides;
#: benchmarks/results/fidelity.md). Tables written before it existed fall back to
#: ``N_u`` (:func:`resolve_dem_size`).
DEFAULT_DEM_SIZE = "N_cells"


def resolve_dem_size(table, dem_size: str) -> str:
    """The DEM observable ``dem_size`` names for ``table``.

    ``"auto"`` is :data:`DEFAULT_DEM_SIZE` when every simulation row of ``table`` has a
    value for it, else ``"N_u"`` (a run table built from summaries older than that
    observable); any other name is returned unchanged (and checked later).
    """
    if dem_size != "auto":
        return dem_size
    import numpy as np
    import pandas as pd

    if DEFAULT_DEM_SIZE not in table.columns:
        return "N_u"
    sim = (table["source"].astype(str) == "simulation").to_numpy() if "source" in table \
        else np.ones(len(table), bool)
    values = pd.to_numeric(table[DEFAULT_DEM_SIZE], errors="coerce").to_numpy(float)
    return DEFAULT_DEM_SIZE if not np.isnan(values[sim]).any() else "N_u"

#: The collapse variable as text (help, reports): ``N = C * LAW_TEXT``.
LAW_TEXT = "delta_hat^(2/3) * Phi^-(2m/3+2/9) * H_eff^(4/3)"

#: How ``C`` is defined here (for reports and figure legends), with the default DEM ``N``.
C_DEFINITION = (f"N = C * {LAW_TEXT}, with N = N_u = "
                "12 M^2/u^2 for simulations and N from the crack length for images; "
                "C from a log-space least-squares fit")


def c_definition(dem_size: str = "N_u") -> str:
    """:data:`C_DEFINITION` for the DEM observable ``dem_size`` taken as the simulations' N.

    ``"N_u"`` gives :data:`C_DEFINITION` itself (reports written before the choice
    existed keep their text).
    """
    if dem_size == "N_u":
        return C_DEFINITION
    if dem_size not in DEM_SIZES:
        raise ValueError(f"dem_size must be one of {', '.join(DEM_SIZES)}, got {dem_size!r}")
    return C_DEFINITION.replace("N = N_u = 12 M^2/u^2",
                                f"N = {dem_size} ({DEM_SIZES[dem_size]})")


def theory_exponents(m: float = M_DEFAULT) -> dict[str, float]:
    """The eq. 5 exponents for stiffening exponent ``m``: ``{delta_hat, Phi, H_eff}``."""
    return {"delta_hat": 2.0 / 3.0, "Phi": -(2.0 * m / 3.0 + 2.0 / 9.0), "H_eff": 4.0 / 3.0}


def m_from_phi_exponent(b: float) -> float:
    """The stiffening exponent ``m`` whose theory ``Phi`` exponent is ``b`` (inverse of
    ``b = -(2m/3 + 2/9)``)."""
    return -1.5 * (b + 2.0 / 9.0)


def collapse_variable(table: pd.DataFrame, *, m: float = M_DEFAULT) -> np.ndarray:
    """``x = delta_hat**(2/3) * Phi**(-(2m/3+2/9)) * H_eff**(4/3)`` per row, shape (n,)."""
    th = theory_exponents(m)
    return np.exp(sum(th[v] * np.log(table[v].to_numpy(float)) for v in VARIABLES))
