"""The embedded sample data, installed with the package (in the style of ``skimage.data``).

Nine synthetic micrographs of simulated packings (the paper's three Fig. 1 bead classes
at three heights), each with its ground truth, and the metadata table that
``crackscale reproduce`` reads. ``README.md`` in this folder describes them;
``make_sample_data.py`` regenerates them bit for bit.

>>> from compare import data
>>> data.sample_dir()                       # doctest: +SKIP
PosixPath('.../compare/data')
>>> data.image_path("fig1d_H4")             # doctest: +SKIP
PosixPath('.../compare/data/fig1d_H4.tif')
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["sample_dir", "metadata_path", "image_path", "truth_path", "names"]

_HERE = Path(__file__).resolve().parent


def sample_dir() -> Path:
    """Folder that holds the sample micrographs, their truth files and ``metadata.csv``."""
    return _HERE


def metadata_path() -> Path:
    """The sample metadata table (``metadata.csv``, schema in DEVELOPERS.md)."""
    return _HERE / "metadata.csv"


def names() -> tuple[str, ...]:
    """Names of the sample micrographs, sorted (``"fig1d_H16"``, ...)."""
    return tuple(sorted(p.stem for p in _HERE.glob("*.tif")))


def image_path(name: str) -> Path:
    """Path of the 16-bit TIFF ``name`` (see :func:`names`); ``ValueError`` if unknown."""
    return _existing(_HERE / f"{name}.tif", name)


def truth_path(name: str) -> Path:
    """Path of the ground-truth JSON of image ``name``; ``ValueError`` if unknown."""
    return _existing(_HERE / f"{name}.truth.json", name)


def _existing(path: Path, name: str) -> Path:
    if not path.is_file():
        raise ValueError(f"no sample image {name!r}; the samples are: {', '.join(names())}")
    return path
