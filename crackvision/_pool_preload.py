"""Imported once by the batch pool's fork server, so that its workers start warm.

skan compiles its numba graph kernels in every new process (they cannot be cached on
disk), which costs 5-30 s, far more than analysing an image. The fork server compiles
them once, with one tiny analysis, and every worker forked from it inherits them. Any
failure here is ignored: the workers then compile for themselves, and a real problem
shows up in the analyses, where it is reported.
"""

try:
    import cv2

    # before any OpenCV call: a thread pool started here would be inherited half-dead by
    # the forked workers, and their first parallel OpenCV call (or setNumThreads) hangs
    cv2.setNumThreads(1)
    from crackvision.analysis import analyze
    from crackvision.synthetic import voronoi_packing

    analyze(voronoi_packing((96, 96), n_cells=3, bead_radius=4, seed=0).image, bead_radius_px=4)
except Exception:  # pragma: no cover - see the module docstring
    pass
