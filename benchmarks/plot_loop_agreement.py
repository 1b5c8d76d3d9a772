"""Figure: where the image's crack network and the truth's agree, on loop states (issue 13).

Renders each named state of ``bench_loop.py`` (default: ord-c, whose image reads its
interior cracks long, and fig1d-H16-ord5, whose image reads them short), analyses the
image, and draws the image with the skeleton's pixels near the truth (green), the
skeleton's far from it (magenta) and the truth's far from the skeleton (cyan), as
``benchmarks/_agreement.py`` splits them. Writes
``benchmarks/results/loop_agreement.jpg`` (a JPEG: the noisy micrographs make a PNG of
it ten times larger).

    python benchmarks/plot_loop_agreement.py [STATE ...] [--out PATH]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_loop as B  # noqa: E402
import crackvision  # noqa: E402
import dem  # noqa: E402
from _agreement import agreement, split  # noqa: E402
from dem.rendering import render  # noqa: E402

DEFAULT = ("ord-c", "fig1d-H16-ord5")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("states", nargs="*", default=list(DEFAULT))
    ap.add_argument("--out", default=str(B.ROOT / "benchmarks" / "results" / "loop_agreement.jpg"))
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sets = dict(B.LOOP_SETS + B.PAPER_SETS + B.SPAN_SETS)
    unknown = [s for s in args.states if s not in sets]
    if unknown:
        print(f"error: unknown state(s) {', '.join(unknown)}; one of {', '.join(sets)}",
              file=sys.stderr)
        return 2
    fig, axes = plt.subplots(1, len(args.states), figsize=(7 * len(args.states), 7.4),
                             squeeze=False)
    for ax, label in zip(axes[0], args.states):
        result = dem.simulate(dem.Params(**sets[label]))
        r = render(result, px_per_radius=B.PX_PER_RADIUS, bead_radius_um=B.BEAD_RADIUS_UM,
                   truth_cracks=True)
        a = crackvision.analyze(r.image, spacing=r.truth["pixel_size_um"],
                                bead_radius=r.truth["bead_radius_um"],
                                packing_fraction=r.truth["area_fraction"], packing_area="cells")
        near, image_only, truth_only = split(a.skeleton, r.truth_cracks)
        g = agreement(a.skeleton, r.truth_cracks)
        ax.imshow(r.image, cmap="gray")
        for mask, colour, size, name in ((near, "lime", 1.0, "matched"),
                                         (image_only, "magenta", 2.5, "image only"),
                                         (truth_only, "cyan", 2.5, "truth only")):
            rows, cols = np.nonzero(mask)
            ax.plot(cols, rows, ".", color=colour, ms=size, label=name)
        lint = a.summary()["interior_crack_length_um"] / r.truth["interior_crack_length_um"] - 1
        ax.set_title(f"{label}: interior L {lint:+.1%}; matched {g['matched']:.0%}, "
                     f"image only {g['image_only']:.0%}, truth only {g['truth_only']:.0%}",
                     fontsize=10)
        ax.set_axis_off()
    axes[0, 0].legend(loc="lower left", markerscale=6, fontsize=9)
    fig.tight_layout()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp" + out.suffix)
    fig.savefig(tmp, dpi=80, **({"pil_kwargs": {"quality": 85}}
                                if out.suffix.lower() in (".jpg", ".jpeg") else {}))
    tmp.replace(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
