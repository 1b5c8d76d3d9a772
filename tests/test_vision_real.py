"""Real photographs of polygonal drying cracks (paint craquelure, third-party test data).

They live outside the project (../shared/data/real-cracks/, never committed) and the
tests skip when that folder is absent. No ground truth comes with them: the checks are
that one connected polygonal network is found and that L_c is stable when the
threshold or the denoising blur is perturbed slightly.
"""

from pathlib import Path

import pytest

import crackvision

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real-cracks"
IMAGES = sorted(DATA.glob("*.jpg")) if DATA.is_dir() else []
DEFAULT = [p for p in IMAGES if "ge230" in p.name] or IMAGES[:1]
OTHERS = [p for p in IMAGES if p not in DEFAULT]

pytestmark = pytest.mark.skipif(not IMAGES, reason=f"real crack photographs not found in {DATA}")


def _check(path):
    res = crackvision.analyze(path)
    assert res.fills_frame and res.boundary_length_px == 0
    assert res.segmentation.polarity == "dark"
    g = res.graph
    per_component = g.groupby("component")["length_px"].sum()
    # One connected network carries (nearly) all the length, and it is polygonal:
    # it encloses many clusters.
    assert per_component.max() >= 0.85 * per_component.sum()
    assert res.n_clusters >= 20
    base = res.crack_length_px
    for kw in ({"threshold": 0.475}, {"threshold": 0.525}, {"denoise": 0.9}, {"denoise": 1.1}):
        moved = crackvision.analyze(path, **kw).crack_length_px / base - 1
        assert abs(moved) < 0.05, (kw, moved)


@pytest.mark.parametrize("path", DEFAULT, ids=lambda p: p.stem)
def test_real_photograph(path):
    _check(path)


@pytest.mark.slow
@pytest.mark.parametrize("path", OTHERS, ids=lambda p: p.stem)
def test_real_photograph_others(path):
    _check(path)
