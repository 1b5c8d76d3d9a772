"""Figures: the collapse, the sweep panels and the gallery draw and save."""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from compare import collapse
from compare.figures import plot_collapse, plot_gallery, plot_sweeps, save_figure
from compare.fit import theory_exponents


def sweep_table():
    th = theory_exponents()
    rows = []
    base = {"Phi": 2.0, "delta_hat": 0.1, "H_eff": 20.0}
    grid = {"H_eff": [5, 10, 20, 50], "Phi": [1.5, 2, 4, 8.5], "delta_hat": [0.02, 0.05,
                                                                            0.1, 0.3]}
    for var, vals in grid.items():
        for v in vals:
            for dis in (False, True):
                p = {**base, var: v}
                n = 3.0 * np.prod([p[k] ** th[k] for k in th]) * (1.1 if dis else 1.0)
                rows.append({"source": "simulation", "label": f"{var}={v}", **p, "m": 2.25,
                             "N": n, "disordered": dis, "sweep": var})
    rows.append({"source": "experiment", "label": "e1", "Phi": 8.5, "delta_hat": 0.36,
                 "H_eff": 200, "m": 2.25, "N": 30.0, "N_err": 6.0, "bead_class": "G-25M",
                 "Phi_err": 1.1, "delta_hat_err": 0.1})
    return pd.DataFrame(rows)


def test_collapse_and_sweeps_save_png_and_pdf(tmp_path):
    t = sweep_table()
    fit = collapse(t[t.source == "simulation"], n_boot=0)
    ax = plot_collapse(t, fit)
    paths = save_figure(ax.figure, tmp_path / "collapse.png")
    assert [p.suffix for p in paths] == [".png", ".pdf"] and all(p.stat().st_size > 0
                                                                   for p in paths)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("3.39" in s for s in labels) and any("G-25M" in s for s in labels)
    fig = plot_sweeps(t)
    titles = [a.get_title() for a in fig.axes[:3]]
    assert "slope 1.33" in titles[0] and "slope -1.72" in titles[1] and "theory 0.67" in titles[2]
    save_figure(fig, tmp_path / "sweeps.png")
    plt.close("all")


def test_fit_plot_method_and_gallery(tmp_path):
    t = sweep_table()
    ax = collapse(t, n_boot=0).plot()
    assert ax.get_xscale() == "log"

    class Fake:
        def __init__(self, seed):
            rng = np.random.default_rng(seed)
            self.positions = rng.uniform(0, 20, (50, 2))
            self.radii = np.full(50, 0.8)
            self.labels = rng.integers(0, 5, 50)

    fig = plot_gallery([Fake(0), Fake(1)], titles=["a", "b"])
    save_figure(fig, tmp_path / "gallery.png", pdf=False)
    assert (tmp_path / "gallery.png").is_file()
    plt.close("all")
