"""Time-lapse stacks: :func:`analyze_stack` reads a stack frame by frame into a time series.

Every frame is analysed by :func:`crackvision.analyze` as if it were its own image
(same arguments; the pixel size is the stack's), so a row equals the single-frame
analysis. Frames run in worker processes like :func:`crackvision.analyze_many`, a few
frames per task (each task opens the file once and reads only its frames).

Outputs: the time-series table (:attr:`StackAnalysis.table`), a figure of ``L_c(t)``,
``N(t)`` and the cluster count (:func:`plot_timeseries`), a contact sheet of chosen
frames' overlays (:meth:`StackAnalysis.contact_sheet`) and, on request, an overlay movie
(:meth:`StackAnalysis.movie`: an animated GIF of every analysed frame's overlay, each
labelled with its frame, time, ``L_c`` and ``N``).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd

from . import batch as _batch
from . import io as _io
from . import stack as _stack

#: Most frames on a default contact sheet (evenly spread, first and last included).
SHEET_FRAMES = 12
#: Longest side of a contact-sheet thumbnail [px].
THUMB_PX = 480
#: Most frames in an overlay movie (evenly spread): bounds its memory, ~0.7 MB a frame.
MOVIE_FRAMES = 300

#: Columns of the time-series table, in order (then ``warnings`` and ``error``).
TABLE_COLUMNS = ("frame", "time_s", "L_c_um", "L_c_px", "interior_crack_length_um",
                 "boundary_length_um", "n_clusters", "N", "N_err", "N_area",
                 "solid_area_um2", "solid_area_px2", "packing_area_um2", "pixel_size_um")


@dataclasses.dataclass
class StackAnalysis:
    """Result of :func:`analyze_stack`.

    Attributes
    ----------
    name : str
        File name of the stack.
    layout : crackvision.stack.StackLayout
        Axes, frame count and times from the metadata.
    table : pandas.DataFrame
        One row per analysed frame (:data:`TABLE_COLUMNS`, ``warnings``, ``error``):
        ``frame`` index along the frame axis, ``time_s`` from the metadata (NaN when
        not given), ``L_c`` in um (NaN without a pixel size) and px, ``n_clusters``,
        ``N`` with ``N_err`` (NaN without a bead radius), the solid (bead-covered) area.
    summaries : list of dict or None
        The full :meth:`CrackAnalysis.summary` of each row (None where it failed).
    thumbnails : dict of int -> (h, w, 3) uint8
        Overlays of the contact-sheet and movie frames, shrunk to at most
        :data:`THUMB_PX`.
    sheet_frames : list of int, optional
        Frames of the contact sheet (default: every thumbnail).
    movie_frames : list of int
        Frames of the overlay movie (empty unless ``analyze_stack(movie=True)``).
    """

    name: str
    layout: object
    table: pd.DataFrame
    summaries: list
    thumbnails: dict
    sheet_frames: list | None = None
    movie_frames: list = dataclasses.field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when every frame was analysed."""
        return bool(self.table["error"].isna().all())

    def plot(self, axes=None, **kwargs):
        """Draw ``L_c``, ``N`` and the cluster count against time (see :func:`plot_timeseries`)."""
        return plot_timeseries(self.table, axes=axes, label=self.name, **kwargs)

    def contact_sheet(self, *, columns: int | None = None):
        """A matplotlib figure of the thumbnail overlays, titled with frame and time."""
        thumbs = self.thumbnails if self.sheet_frames is None else \
            {f: self.thumbnails[f] for f in self.sheet_frames if f in self.thumbnails}
        return contact_sheet(thumbs, self.table, columns=columns, title=self.name)

    def movie(self, path, *, fps: float = 4.0) -> Path:
        """Write the overlay movie, an animated GIF of :attr:`movie_frames` (atomically).

        Each frame is the analysed frame's overlay (shrunk to at most :data:`THUMB_PX`)
        under a strip that names the frame, its time and its ``L_c`` and ``N``. A frame
        that failed is left out. GIF, because every browser, slide program and image
        viewer plays it without a codec.

        Parameters
        ----------
        path : str or Path
            Output file (``.gif``).
        fps : float
            Frames per second (> 0).

        Returns
        -------
        Path

        Raises
        ------
        ValueError
            No movie frames (analyse with ``movie=True``), or ``fps <= 0``.
        """
        if not (fps > 0 and math.isfinite(fps)):
            raise ValueError(f"fps must be a positive number, got {fps}")
        frames = [f for f in self.movie_frames if f in self.thumbnails]
        if not frames:
            raise ValueError(f"{self.name}: no overlay-movie frames (analyse the stack with "
                             "movie=True / --movie)")
        rows = self.table.set_index("frame")
        images = [_movie_frame(self.thumbnails[f], _movie_label(f, rows.loc[f]))
                  for f in frames]
        return _write_gif(Path(path), images, fps)

    def save(self, out, *, stem: str | None = None, fps: float = 4.0) -> list[Path]:
        """Write ``out/<stem>_timeseries.csv``, ``_timeseries.png``,
        ``_contact_sheet.png`` and, when the stack was analysed with ``movie=True``,
        ``_overlay.gif`` at ``fps`` frames per second (all atomically); returns the paths."""
        import matplotlib.pyplot as plt

        from ._fileio import atomic_output

        out = Path(out)
        stem = stem or Path(self.name).stem
        paths = [out / f"{stem}_timeseries.csv", out / f"{stem}_timeseries.png",
                 out / f"{stem}_contact_sheet.png"]
        with atomic_output(paths[0]) as tmp:
            self.table.to_csv(tmp, index=False)
        for path, fig in ((paths[1], self.plot()[0].figure), (paths[2], self.contact_sheet())):
            with atomic_output(path, suffix=".png") as tmp:
                fig.savefig(tmp, format="png", dpi=120)
            plt.close(fig)
        if self.movie_frames:
            paths.append(self.movie(out / f"{stem}_overlay.gif", fps=fps))
        return paths


def analyze_stack(path, *, frames=None, stack_axis: str | None = None, workers=None,
                  progress: bool = False, sheet_frames=None, movie: bool = False,
                  **analyze_kwargs) -> StackAnalysis:
    """Analyse the frames of a time-lapse stack (multi-page, ImageJ or OME TIFF).

    Parameters
    ----------
    path : str or Path
        TIFF file. A single image gives a one-row series.
    frames : sequence of int, optional
        Frames to analyse (default all; negative count from the end).
    stack_axis : str, optional
        The frame axis, a letter of the file's axes. Needed for stacks that are not
        time series (``"Z"`` for a z-stack); default: ``T``, ``I`` or ``Q``
        (:mod:`crackvision.stack`).
    workers : int, optional
        Worker processes (default as :func:`crackvision.analyze_many`, by frames).
    progress : bool
        tqdm progress bar on stderr.
    sheet_frames : sequence of int, optional
        Frames drawn on the contact sheet (must be analysed ones); default up to
        :data:`SHEET_FRAMES` evenly spread.
    movie : bool
        Keep every analysed frame's overlay (up to :data:`MOVIE_FRAMES`, evenly
        spread) for :meth:`StackAnalysis.movie`.
    **analyze_kwargs
        Passed to :func:`crackvision.analyze` for every frame. ``spacing`` overrides
        the stack's pixel size.

    Returns
    -------
    StackAnalysis

    Raises
    ------
    FileNotFoundError
        No such file.
    ValueError
        Not a TIFF, a stack refused by :func:`crackvision.stack.read_layout` (a z-stack
        without ``stack_axis``), bad frame indices. A frame that cannot be analysed
        (say a blank one) gives a row with an ``error`` instead.
    """
    path = Path(path)
    layout, size, source, dpi_notes = stack_scale(
        path, stack_axis=stack_axis,
        trust_resolution_tags=bool(analyze_kwargs.get("trust_resolution_tags")))
    chosen = _stack.select_frames(frames, layout.n_frames, name=path.name)
    if sheet_frames is None:
        sheet = _evenly(chosen, SHEET_FRAMES)
    else:
        sheet = _stack.select_frames(sheet_frames, layout.n_frames, name=path.name)
        missing = sorted(set(sheet) - set(chosen))
        if missing:
            raise ValueError(f"contact-sheet frames {missing} are not among the analysed frames")
    movie_frames = _evenly(chosen, MOVIE_FRAMES) if movie else []
    keep = set(sheet) | set(movie_frames)
    kwargs = dict(analyze_kwargs)
    if kwargs.get("spacing") is None and size is not None:
        kwargs["spacing"] = size  # the stack's, from its metadata (crackvision.io rules)
    else:
        source = "argument" if kwargs.get("spacing") is not None else "none"
    if kwargs.get("spacing") is None:
        # say it once for the stack, not once per frame
        given = [k for k in ("bead_radius", "wet_bead_radius", "packing_radius")
                 if kwargs.get(k) is not None]
        if given:
            raise ValueError(f"{given[0].replace('_', ' ')} was given in um but {path.name} "
                             "has no pixel size (give spacing=... / --pixel-size UM)")
    workers = _batch.check_workers(workers, len(chosen))
    # a few tasks per worker: the file is opened once per task
    n_tasks = len(chosen) if workers == 1 else min(len(chosen), 4 * workers)
    chunks = [c.tolist() for c in np.array_split(np.array(chosen), n_tasks) if len(c)]
    tasks = [(str(path), c, stack_axis, kwargs, [f for f in c if f in keep], source)
             for c in chunks]
    def died(task, exc):
        return [{"frame": f, "summary": None, "thumbnail": None,
                 "error": f"worker process died ({_batch.error_text(exc)})"} for f in task[1]]

    results = []
    for part in _batch.run_tasks(_analyze_frames, tasks, workers=workers, progress=progress,
                                 desc="frames", unit="frame", sizes=[len(c) for c in chunks],
                                 on_error=died):
        results.extend(part)
    times = layout.times_s
    rows, summaries, thumbs = [], [], {}
    for r in results:
        f = r["frame"]
        t = float(times[f]) if times is not None else math.nan
        rows.append(_table_row(f, t, r["summary"], r["error"]))
        summaries.append(r["summary"])
        if r["thumbnail"] is not None:
            thumbs[f] = r["thumbnail"]
    table = pd.DataFrame(rows, columns=[*TABLE_COLUMNS, "warnings", "error"])
    if dpi_notes:  # the stack's editor-default dpi tags were set aside (crackvision.io)
        table["warnings"] = ["; ".join([*dpi_notes, w] if w else dpi_notes) for w in table["warnings"]]
    return StackAnalysis(name=path.name, layout=layout, table=table, summaries=summaries,
                         thumbnails=thumbs, sheet_frames=list(sheet), movie_frames=movie_frames)


def stack_scale(path, *, stack_axis: str | None = None,
                trust_resolution_tags: bool = False):
    """A stack's layout and pixel size, from its metadata (no pixels read).

    Parameters
    ----------
    path : str or Path
        TIFF file.
    stack_axis : str, optional
        The frame axis (:func:`crackvision.stack.read_layout`).
    trust_resolution_tags : bool
        Take 72 or 96 dpi resolution tags as a scale (:func:`crackvision.io.editor_dpi_rule`).

    Returns
    -------
    layout : crackvision.stack.StackLayout
    pixel_size_um : float or None
    source : str
        Where the pixel size came from (``crackvision.io``'s names; ``"none"``).
    notes : tuple of str
        One-line warnings (editor-default dpi tags set aside).

    Raises
    ------
    FileNotFoundError, ValueError
        No such file; not a TIFF; a stack refused by ``read_layout``.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such image file: {path}")
    if not _stack.is_tiff(path):
        raise ValueError(f"{path.name} is not a TIFF file; stacks are read from TIFF "
                         "(multi-page, ImageJ hyperstack or OME-TIFF)")
    with _stack.open_tiff(path) as tif:
        layout = _stack.read_layout(tif, path.name, axis=stack_axis)
        size, source, notes = _io.editor_dpi_rule(*_io._tiff_pixel_size(tif),
                                                  trust=trust_resolution_tags)
    return layout, size, source, notes


def _analyze_frames(path, frames, axis, kwargs, sheet, source) -> list[dict]:
    """Worker task: analyse ``frames`` of one stack; one dict per frame (a frame that
    cannot be read or analysed gives its error, the others go on)."""
    from .analysis import analyze

    out = []
    with _stack.open_tiff(path) as tif:
        layout = _stack.read_layout(tif, Path(path).name, axis=axis)
        for f in frames:
            try:
                pixels = _stack.read_frame(tif, layout, f)
                res = analyze(pixels, name=f"{layout.name}[{f}]", **kwargs)
                res.pixel_size_source = source
                summary = res.summary()
                thumb = _thumbnail(res.overlay()) if f in sheet else None
                out.append({"frame": f, "summary": summary, "error": None,
                            "thumbnail": thumb})
            except Exception as exc:  # a blank or broken frame: say so, go on
                out.append({"frame": f, "summary": None, "error": _batch.error_text(exc),
                            "thumbnail": None})
    return out


def _thumbnail(rgb: np.ndarray) -> np.ndarray:
    step = max(1, math.ceil(max(rgb.shape[:2]) / THUMB_PX))
    return np.ascontiguousarray(rgb[::step, ::step])


def _evenly(frames, most: int) -> list:
    """Up to ``most`` of ``frames``, evenly spread, first and last included."""
    pick = np.unique(np.round(np.linspace(0, len(frames) - 1,
                                          min(len(frames), most))).astype(int))
    return [frames[i] for i in pick]


def _movie_label(frame: int, row) -> str:
    parts = [f"frame {frame}"]
    if math.isfinite(row["time_s"]):
        parts.append(f"t = {row['time_s']:.4g} s")
    if math.isfinite(row["L_c_um"]):
        parts.append(f"L_c = {row['L_c_um']:.4g} um")
    elif math.isfinite(row["L_c_px"]):
        parts.append(f"L_c = {row['L_c_px']:.4g} px")
    if math.isfinite(row["N"]):
        parts.append(f"N = {row['N']:.3g}")
    return ", ".join(parts)


def _movie_frame(rgb: np.ndarray, label: str) -> np.ndarray:
    """The overlay under a black strip with ``label`` in white (PIL's built-in font)."""
    from PIL import Image, ImageDraw

    strip = 14
    canvas = np.zeros((rgb.shape[0] + strip, rgb.shape[1], 3), np.uint8)
    canvas[strip:] = rgb
    img = Image.fromarray(canvas)
    ImageDraw.Draw(img).text((3, 1), label, fill=(255, 255, 255))
    return np.asarray(img)


def _write_gif(path: Path, images: list, fps: float) -> Path:
    from PIL import Image

    from ._fileio import atomic_output

    # One 256-colour palette per frame, by maximum coverage without dithering: on an
    # overlay (greys plus a few drawn colours) it keeps every pixel within a few grey
    # levels, where the default median cut is off by tens on the drawn colours.
    pil = [Image.fromarray(im).quantize(256, method=Image.Quantize.MAXCOVERAGE,
                                        dither=Image.Dither.NONE) for im in images]
    with atomic_output(path, suffix=".gif") as tmp:
        # loop=0: play forever
        pil[0].save(tmp, format="GIF", save_all=True, append_images=pil[1:],
                    duration=int(round(1000 / fps)), loop=0, optimize=False)
    return path


def _table_row(frame: int, t: float, s: dict | None, error: str | None) -> dict:
    nan = math.nan
    row = {c: nan for c in TABLE_COLUMNS}
    row.update(frame=frame, time_s=t, warnings="", error=error)
    if s is not None:
        row.update(L_c_um=s["crack_length_um"], L_c_px=s["crack_length_px"],
                   interior_crack_length_um=s["interior_crack_length_um"],
                   boundary_length_um=s["boundary_length_um"], n_clusters=s["n_clusters"],
                   N=s["N"], N_err=s["N_err"], N_area=s["N_area"],
                   solid_area_um2=s["solid_area_um2"], solid_area_px2=s["solid_area_px2"],
                   packing_area_um2=s["packing_area_um2"], pixel_size_um=s["pixel_size_um"],
                   warnings="; ".join(s.get("warnings", [])))
    return {k: (nan if v is None else v) for k, v in row.items()}


# ----------------------------------------------------------------------------- figures

def timeseries_x(table: pd.DataFrame, *, progress: bool = False):
    """x values and axis label of a time-series table: time [s] when every frame has
    one, else the frame index; ``progress=True`` rescales either to [0, 1] (first to
    last frame), the drying progress a DEM trajectory is drawn against."""
    t = pd.to_numeric(table["time_s"], errors="coerce").to_numpy(float)
    if len(t) and np.all(np.isfinite(t)):
        x, label = t, "time [s]"
    else:
        x, label = table["frame"].to_numpy(float), "frame"
    if progress:
        span = x.max() - x.min() if len(x) else 0.0
        x = (x - x.min()) / span if span > 0 else np.zeros_like(x)
        label = "drying progress (first to last frame)"
    return x, label


def plot_timeseries(table: pd.DataFrame, *, axes=None, label: str | None = None,
                    progress: bool = False, **line_kwargs):
    """Draw ``L_c``, ``N`` (log scale) and the cluster count of a time-series table.

    Parameters
    ----------
    table : pandas.DataFrame
        :attr:`StackAnalysis.table` (or the CSV written from it).
    axes : sequence of 3 matplotlib axes, optional
        Where to draw (a new 3-panel figure if None).
    label : str, optional
        Legend label of the lines.
    progress : bool
        x axis as drying progress in [0, 1] (see :func:`timeseries_x`).
    **line_kwargs
        Passed to ``Axes.plot``.

    Returns
    -------
    ndarray of 3 matplotlib axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    if axes is None:
        _, axes = plt.subplots(3, 1, sharex=True, figsize=(6.4, 7.2), constrained_layout=True)
    axes = np.asarray(axes).ravel()
    x, xlabel = timeseries_x(table, progress=progress)
    um = pd.to_numeric(table["L_c_um"], errors="coerce").notna().any()
    L = table["L_c_um"] if um else table["L_c_px"]
    kw = {"marker": "o", "ms": 3, "label": label, **line_kwargs}
    axes[0].plot(x, pd.to_numeric(L, errors="coerce"), **kw)
    axes[0].set_ylabel("L_c [um]" if um else "L_c [px]")
    N = pd.to_numeric(table["N"], errors="coerce")
    if N.notna().any():
        err = pd.to_numeric(table.get("N_err", np.nan), errors="coerce")
        axes[1].errorbar(x, N, yerr=err if np.any(np.isfinite(err)) else None,
                         capsize=2, **kw)
        axes[1].set_yscale("log")
    else:
        axes[1].text(0.5, 0.5, "N needs a bead radius", transform=axes[1].transAxes,
                     ha="center", va="center", color="0.4")
    axes[1].set_ylabel("N [beads per cluster]")
    axes[2].plot(x, pd.to_numeric(table["n_clusters"], errors="coerce"), **kw)
    axes[2].set_ylabel("clusters")
    axes[2].yaxis.set_major_locator(MaxNLocator(integer=True))
    axes[2].set_xlabel(xlabel)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if label:
        axes[0].legend(fontsize="small")
    return axes


def contact_sheet(thumbnails: dict, table: pd.DataFrame | None = None, *,
                  columns: int | None = None, title: str | None = None):
    """A matplotlib figure of overlay thumbnails (``{frame: rgb}``) in a grid.

    Each panel is titled with its frame, its time (when the table has it), ``L_c`` and
    the cluster count.
    """
    import matplotlib.pyplot as plt

    frames = sorted(thumbnails)
    n = max(1, len(frames))
    cols = columns or min(n, 4)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.0 * cols, 3.2 * rows), squeeze=False,
                             constrained_layout=True)
    info = table.set_index("frame") if table is not None else None
    for ax in axes.ravel():
        ax.set_axis_off()
    for ax, f in zip(axes.ravel(), frames):
        ax.imshow(thumbnails[f], interpolation="nearest")
        text = f"frame {f}"
        if info is not None and f in info.index:
            r = info.loc[f]
            if np.isfinite(r["time_s"]):
                text += f", t = {r['time_s']:.4g} s"
            if np.isfinite(r["L_c_um"]):
                text += f"\nL_c = {r['L_c_um']:.4g} um, {int(r['n_clusters'])} clusters"
            elif np.isfinite(r["L_c_px"]):
                text += f"\nL_c = {r['L_c_px']:.4g} px, {int(r['n_clusters'])} clusters"
        ax.set_title(text, fontsize="small")
    if not frames:
        axes[0, 0].text(0.5, 0.5, "no frame analysed", ha="center", va="center")
    if title:
        fig.suptitle(title, fontsize="medium")
    return fig
