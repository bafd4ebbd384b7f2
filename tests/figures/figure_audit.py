"""Checks that a matplotlib figure reads at a glance (the figure test's oracle).

audit(fig) lays the figure out with the Agg renderer and returns a list of
problems, each a sentence naming the artist:

- text that leaves the canvas (titles, labels, tick labels, legend entries);
- a legend overlapped by an artist that is not its own: data lines and
  markers, scatter points, filled bands and bars, or other text; and legend
  handles that stick out of their legend's frame;
- an axis whose tick labels are shown without a label that carries a unit in
  brackets ("force [N]"), and labels or legend entries that are identifiers
  ("road.class", "force_N") rather than words;
- a filesystem path in any text;
- a log axis with fewer than three labelled ticks in view (the old Pareto
  figure had one on its x axis).

This file shares no code with tools/qcar_plot.py, which it checks: the
geometry is done here from the renderer's extents and matplotlib's Path
primitives, not from qcar's own layout helpers.
"""
import re

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.collections import Collection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.markers import MarkerStyle  # noqa: E402
from matplotlib.path import Path  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from matplotlib.text import Text  # noqa: E402
from matplotlib.transforms import Bbox  # noqa: E402

TOLERANCE_PX = 1.0  # anti-aliasing slack at the canvas edge
UNIT = re.compile(r"\[[^\]\s][^\]]*\]")
IDENTIFIER = re.compile(r"[A-Za-z0-9]_[A-Za-z0-9]|[a-z]\.[a-z]")
# A path: starts at a root, home or dot directory, or has a directory part
# and a file or directory name longer than a unit symbol ("m/s", "N*s/mm").
PATH = re.compile(r"(^|[\s(\"'=:])(/|~/|\.\.?/)[\w.-]|[\w.-]+/[\w.-]*[\w-]{2,}\.[A-Za-z]{1,5}\b"
                  r"|[\w-]{6,}/[\w.-]+|[\w.-]+/[\w-]{6,}")


def shown_texts(fig):
    """Every text drawn on the canvas (not empty, not a tick label out of view)."""
    ticks = _tick_labels_in_view(fig)
    return [t for t in fig.findobj(Text)
            if t.get_visible() and t.get_text().strip() and ticks.get(id(t), True)]


def _tick_labels_in_view(fig):
    """id(tick label) -> whether its tick is in view: matplotlib keeps the
    labels of ticks beyond the axis limits but does not draw them."""
    shown = {}
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            low, high = sorted(axis.get_view_interval())
            slack = 1e-9 * (high - low)
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                in_view = tick.get_visible() and low - slack <= tick.get_loc() <= high + slack
                shown[id(tick.label1)] = in_view
                shown[id(tick.label2)] = in_view
    return shown


def _describe(text):
    return repr(text.get_text()[:60])


def _legends(fig):
    legends = list(fig.legends)
    for ax in fig.axes:
        if ax.get_legend() is not None:
            legends.append(ax.get_legend())
    return [lg for lg in legends if lg.get_visible()]


def _legend_members(legend):
    members = set(legend.findobj())
    members.update(legend.get_children())
    return members


def _clip_region(artist):
    """Where the artist can be drawn: its clip box (the axes) or the canvas."""
    if artist.get_clip_on() and artist.get_clip_box() is not None:
        return artist.get_clip_box()
    return artist.figure.bbox


def _overlap(a, b):
    x0, y0 = max(a.x0, b.x0), max(a.y0, b.y0)
    x1, y1 = min(a.x1, b.x1), min(a.y1, b.y1)
    if x1 <= x0 or y1 <= y0:
        return None
    return Bbox([[x0, y0], [x1, y1]])


def _marker_half_size(line, renderer):
    """Half the drawn size of a line's markers in pixels (0 without markers):
    the marker's own path, so '.' counts half as large as 'o'."""
    marker = line.get_marker()
    if marker in (None, "None", "none", "", " "):
        return 0.0
    style = MarkerStyle(marker)
    extents = style.get_path().get_extents(style.get_transform())
    half = max(abs(extents.x0), abs(extents.x1), abs(extents.y0), abs(extents.y1))
    return renderer.points_to_pixels(line.get_markersize() * half + line.get_markeredgewidth() / 2)


def _line_extent(line, renderer):
    """Where a line (a legend handle) draws: its points, widened by its markers."""
    xy = line.get_transform().transform(np.column_stack(line.get_data()).astype(float))
    half = _marker_half_size(line, renderer)
    return Bbox([[xy[:, 0].min() - half, xy[:, 1].min() - half], [xy[:, 0].max() + half, xy[:, 1].max() + half]])


def _line_hits(line, box, renderer):
    xy = line.get_transform().transform(np.column_stack(line.get_data()).astype(float))
    xy = xy[np.all(np.isfinite(xy), axis=1)]
    if len(xy) == 0:
        return False
    half = _marker_half_size(line, renderer)
    if half > 0:
        inside = ((xy[:, 0] >= box.x0 - half) & (xy[:, 0] <= box.x1 + half)
                  & (xy[:, 1] >= box.y0 - half) & (xy[:, 1] <= box.y1 + half))
        if inside.any():
            return True
    if line.get_linestyle() in ("None", "none", "", " ") or len(xy) < 2:
        return False
    return Path(xy).intersects_bbox(box, filled=False)


def _collection_hits(collection, box, renderer):
    offsets = collection.get_offsets()
    if len(offsets) and collection.get_offset_transform() is not None and len(collection.get_paths()):
        xy = collection.get_offset_transform().transform(np.asarray(offsets, float))
        sizes = collection.get_sizes() if hasattr(collection, "get_sizes") else []
        half = 0.5 * renderer.points_to_pixels(np.sqrt(np.max(sizes))) if len(sizes) else 0.0
        xy = xy[np.all(np.isfinite(xy), axis=1)]
        if len(xy) and (((xy[:, 0] >= box.x0 - half) & (xy[:, 0] <= box.x1 + half)
                         & (xy[:, 1] >= box.y0 - half) & (xy[:, 1] <= box.y1 + half)).any()):
            return True
        if len(offsets) > 1 or not np.allclose(offsets, 0):
            return False
    transform = collection.get_transform()
    return any(transform.transform_path(p).intersects_bbox(box, filled=True) for p in collection.get_paths())


def _patch_hits(patch, box):
    path = patch.get_transform().transform_path(patch.get_path())
    return path.intersects_bbox(box, filled=patch.get_fill())


def _decorations(ax):
    """Grid lines, spines, ticks and the axes background: not data."""
    found = {id(ax.patch)} | {id(spine) for spine in ax.spines.values()}
    for axis in (ax.xaxis, ax.yaxis):
        for artist in axis.get_gridlines() + axis.get_ticklines(minor=False) + axis.get_ticklines(minor=True):
            found.add(id(artist))
    return found


def legend_problems(fig, renderer, texts):
    problems = []
    legends = _legends(fig)
    all_members = set()
    for legend in legends:
        all_members |= _legend_members(legend)
    for legend in legends:
        frame = legend.get_frame().get_window_extent(renderer)
        name = "legend (" + ", ".join(t.get_text() for t in legend.get_texts())[:60] + ")"
        members = _legend_members(legend)
        for handle in legend.legendHandles + legend.get_texts():
            extent = (_line_extent(handle, renderer) if isinstance(handle, Line2D)
                      else handle.get_window_extent(renderer))
            if (extent.x0 < frame.x0 - TOLERANCE_PX or extent.x1 > frame.x1 + TOLERANCE_PX
                    or extent.y0 < frame.y0 - TOLERANCE_PX or extent.y1 > frame.y1 + TOLERANCE_PX):
                label = handle.get_text() if isinstance(handle, Text) else handle.get_label()
                problems.append(f"{name}: entry {label!r} sticks out of the legend frame")
        for ax in fig.axes:
            decorations = _decorations(ax)
            for artist in ax.get_children():
                if artist in all_members or not artist.get_visible() or id(artist) in decorations:
                    continue
                if isinstance(artist, (Line2D, Collection, Patch)):
                    box = _overlap(frame, _clip_region(artist))
                    if box is None:
                        continue
                    hit = (_line_hits(artist, box, renderer) if isinstance(artist, Line2D)
                           else _collection_hits(artist, box, renderer) if isinstance(artist, Collection)
                           else _patch_hits(artist, box))
                    if hit:
                        kind = type(artist).__name__
                        problems.append(f"{name} overlaps {kind} {artist.get_label()!r} of the axes "
                                        f"labelled {ax.get_ylabel()!r}")
        for text in texts:
            if text in members:
                continue
            if _overlap(frame, text.get_window_extent(renderer)) is not None:
                problems.append(f"{name} overlaps the text {_describe(text)}")
        for other in legends:
            if other is not legend and _overlap(frame, other.get_frame().get_window_extent(renderer)):
                problems.append(f"{name} overlaps another legend")
    return problems


def canvas_problems(fig, renderer, texts):
    problems = []
    canvas = fig.bbox
    for text in texts:
        e = text.get_window_extent(renderer)
        if (e.x0 < canvas.x0 - TOLERANCE_PX or e.x1 > canvas.x1 + TOLERANCE_PX
                or e.y0 < canvas.y0 - TOLERANCE_PX or e.y1 > canvas.y1 + TOLERANCE_PX):
            problems.append(f"text {_describe(text)} leaves the canvas "
                            f"({e.x0:.0f}..{e.x1:.0f} x {e.y0:.0f}..{e.y1:.0f} px, canvas "
                            f"{canvas.width:.0f} x {canvas.height:.0f})")
    return problems


def _shown_tick_labels(axis, texts):
    shown = set(map(id, texts))
    return [t for t in axis.get_ticklabels(minor=False) + axis.get_ticklabels(minor=True) if id(t) in shown]


def label_problems(fig, texts):
    problems = []
    for ax in fig.axes:
        if not ax.axison:
            continue
        for axis, name in ((ax.xaxis, "x"), (ax.yaxis, "y")):
            if not _shown_tick_labels(axis, texts):
                continue  # an inner panel of shared axes
            label = axis.get_label().get_text().strip()
            if not label:
                problems.append(f"an {name} axis has tick labels but no label")
            elif not UNIT.search(label):
                problems.append(f"{name} label {label!r} has no unit in brackets")
            elif IDENTIFIER.search(label):
                problems.append(f"{name} label {label!r} is a column name, not words")
    for legend in _legends(fig):
        for text in legend.get_texts() + [legend.get_title()]:
            if IDENTIFIER.search(text.get_text()):
                problems.append(f"legend entry {text.get_text()!r} is an identifier, not words")
    return problems


def path_problems(texts):
    return [f"text {_describe(t)} shows a filesystem path" for t in texts if PATH.search(t.get_text())]


def log_axis_problems(fig, texts):
    problems = []
    for ax in fig.axes:
        for axis, name in ((ax.xaxis, "x"), (ax.yaxis, "y")):
            if axis.get_scale() != "log" or not axis.get_visible():
                continue
            shown = _shown_tick_labels(axis, texts)
            if len(shown) < 3:
                problems.append(f"log {name} axis {axis.get_label().get_text()!r} has "
                                f"{len(shown)} labelled ticks ({', '.join(t.get_text() for t in shown)})")
    return problems


def audit(fig):
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    texts = shown_texts(fig)
    return (canvas_problems(fig, renderer, texts) + legend_problems(fig, renderer, texts)
            + label_problems(fig, texts) + path_problems(texts) + log_axis_problems(fig, texts))
