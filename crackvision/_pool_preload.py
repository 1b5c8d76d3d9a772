"""Imported once by the batch pool's fork server, so that its workers start warm.

A new process spends about 1.5 s importing the analysis (scikit-image, OpenCV,
pandas) and loading its numba kernels from the disk cache, more than analysing a small
image. The fork server does it once, with one tiny analysis, and every worker forked
from it inherits the result. (Before crackvision walked skeleton paths with its own
cached kernels, skan compiled its uncacheable ones here: 5-30 s per process.) Any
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
