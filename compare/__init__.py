"""compare: run tables from images and simulations, the scaling-law collapse, figures, the CLI.

Public names (imported on first use, so that the command line starts fast)::

    fit = compare.collapse(table, *, m=9/4, dem_size="N_u")   # -> CollapseFit (all rows)
    wf = compare.collapse_windowed(table, min_n=4, min_clusters=10)  # -> WindowedFit
    compare.ensemble(table)          # one row per seed ensemble (geometric means)
    compare.in_window(table)         # the fit window's mask (compare.window)
    compare.read_table(path); compare.write_table(df, path)
    compare.experiment_rows(analyses, metadata); compare.simulation_row(result)
    compare.match_experiment(row)
    compare.predict(fit, phi=2, delta_wet_um=3, r_wet_um=60, height=8)   # -> Prediction
    compare.read_drying(frames, radius_px)   # a time lapse's network, from its beads
"""

import importlib

_EXPORTS = {
    "collapse": "compare.fit", "CollapseFit": "compare.fit",
    "read_table": "compare.tables", "write_table": "compare.tables",
    "read_tables": "compare.tables", "experiment_rows": "compare.rows",
    "simulation_row": "compare.rows", "aggregate_seeds": "compare.tables",
    "with_dem_size": "compare.tables",
    "match_experiment": "compare.matching", "sample_matches": "compare.matching",
    "predict": "compare.prediction", "Prediction": "compare.prediction",
    "ensemble": "compare.ensembles", "collapse_windowed": "compare.window",
    "WindowedFit": "compare.window", "in_window": "compare.window",
    "read_drying": "compare.drying_reading", "DryingReading": "compare.drying_reading",
}

__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'compare' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
