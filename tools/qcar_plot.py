"""Shared pieces of qcar's plot scripts (tools/plot_*.py).

What every figure shares lives here, so that all of them read the same way:

- axis labels are words with a unit in brackets: axis_label("force", "N") is
  "force [N]"; column and metric names become words (quantity_words);
- log axes carry at least three plain-number ticks (readable_log_axis);
- the title is wrapped to the canvas, and the one legend of a figure sits in
  a row between the title and the axes, never over the data (finish);
- figures are never half-written: they are saved under a temporary name in
  the target directory and renamed over the target (save_atomically). qcar
  itself points --out at a private temporary directory and writes the figure
  to the user's path with its own output rules (model/output_file.h); this
  matters when a script is run by hand.

tests/figures/ renders every figure kind and checks these properties.
"""
import math
import os
import re
import tempfile
import textwrap

import matplotlib

matplotlib.use("Agg")
from matplotlib import ticker  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

# Words for the names qcar itself writes: the metrics of `qcar sim --json`
# and `qcar sweep` (sim/metrics.cc) and the sweep parameters (sim/sweep.h).
# Any other name is turned into words by quantity_words.
WORDS = {
    "sprung_displacement_peak": "sprung displacement, peak",
    "sprung_displacement_rms": "sprung displacement, RMS",
    "sprung_acceleration_peak": "sprung acceleration, peak",
    "sprung_acceleration_rms": "sprung acceleration, RMS",
    "sprung_acceleration_wk_rms": "sprung acceleration, Wk-weighted RMS",
    "unsprung_displacement_peak": "unsprung displacement, peak",
    "unsprung_displacement_rms": "unsprung displacement, RMS",
    "suspension_travel_peak_to_peak": "suspension travel, peak to peak",
    "dynamic_tire_load_rms_ratio": "dynamic tire load, RMS / static load",
    "lift_off_time": "time off the ground",
    "lift_off_events": "lift-off events",
    "first_lift_off": "first lift-off",
    "overshoot_percent": "step overshoot",
    "settling_time": "2 % settling time",
    "road.class": "ISO 8608 road class",
    "road.speed": "speed",
    "t_end": "duration",
    "dt": "time step",
}

# Unit symbols as qcar writes them -> as a reader expects them.
UNIT_TEXT = {"1": "–", "-": "–", "": "–", "m/s^2": "m/s²", "mm/s^2": "mm/s²", "N*s/m": "N·s/m",
             "N.s/m": "N·s/m", "Ns/m": "N·s/m", "N*s/mm": "N·s/mm", "kN*s/m": "kN·s/m"}


def unit_text(unit):
    return UNIT_TEXT.get(unit, unit.replace("^2", "²").replace("^3", "³").replace("*", "·"))


def _without_unit_suffix(name, unit):
    """"velocity_mm_s" in mm/s -> "velocity"; "qm_m rate" in m/s -> "qm rate"."""
    rate = name.endswith(" rate")
    stem = name[: -len(" rate")] if rate else name
    candidates = [unit] + ([unit.split("/")[0]] if rate and "/" in unit else [])
    for candidate in candidates:
        suffix = "_" + re.sub(r"[/*.^ ]+", "_", candidate)
        if stem.lower().endswith(suffix.lower()) and len(stem) > len(suffix):
            return stem[: -len(suffix)] + (" rate" if rate else "")
    return name


def quantity_words(name, unit=""):
    """A column or parameter name as words: "road.speed" -> "speed",
    "velocity_mm_s" (in mm/s) -> "velocity", "damper.rate_scale" ->
    "damper rate scale". A unit spelled into the end of the name is dropped
    when it repeats `unit`."""
    if name in WORDS:
        return WORDS[name]
    if unit:
        name = _without_unit_suffix(name, unit)
    words = re.sub(r"[_.]+", " ", name).strip()
    return re.sub(r"\s+", " ", words) or name


def axis_label(quantity, unit):
    """"force [N]": the quantity in words and its unit ("–" when dimensionless)."""
    return f"{quantity} [{unit_text(unit)}]"


def _plain_number(value, _position=None):
    if value == 0:
        return "0"
    text = f"{value:.6g}"
    return text if "e" not in text else f"$10^{{{round(math.log10(value))}}}$"


def readable_log_axis(axis):
    """Ticks a reader can read off a log axis: decades when it spans many,
    else 1-2-5 or finer steps, so that at least four ticks are labelled,
    written as plain numbers (0.2, 0.5, 1, 2) rather than 2×10⁻¹. Call once
    the axis limits are final."""
    low, high = sorted(axis.get_view_interval())
    if not (low > 0 and high > low):
        return
    decades = math.log10(high / low)
    choices = ([(1.0,)] if decades > 3 else []) + [(1.0, 2.0, 5.0), (1.0, 2.0, 3.0, 5.0, 7.0),
                                                   tuple(float(k) for k in range(1, 10))]
    for subs in choices:
        locator = ticker.LogLocator(base=10.0, subs=subs, numticks=64)
        shown = [t for t in locator.tick_values(low, high) if low <= t <= high]
        if len(shown) >= 4:
            break
    else:
        locator = ticker.MaxNLocator(nbins=5)  # less than a factor 2: evenly spaced ticks
    axis.set_major_locator(locator)
    everyday = all(1e-4 <= t <= 1e5 for t in locator.tick_values(low, high) if low <= t <= high)
    axis.set_major_formatter(ticker.FuncFormatter(_plain_number) if everyday
                             else ticker.LogFormatterSciNotation())
    axis.set_minor_locator(ticker.LogLocator(base=10.0, subs=tuple(float(k) for k in range(1, 10)),
                                             numticks=64))
    axis.set_minor_formatter(ticker.NullFormatter())


def legend_entries(fig):
    """The labelled artists of all axes, each label once, in drawing order."""
    handles, labels = [], []
    for ax in fig.axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    return handles, labels


def _wrapped(text, renderer, max_width):
    """Wraps `text` (in place) until it is no wider than max_width pixels."""
    original = text.get_text()
    width = len(original)
    while text.get_window_extent(renderer).width > max_width and width > 10:
        width = int(width * 0.85)
        text.set_text("\n".join(textwrap.fill(part, width) for part in original.split("\n")))


def finish(fig, title="", legend=None, legend_title=None, marker_size=6):
    """Lays the figure out: the title on top (wrapped to the canvas), then a
    row with the figure's one legend (the axes' labelled artists unless
    `legend` = (handles, labels) is given; none when empty), then the axes,
    fitted with tight_layout into what is left. Legend markers are drawn at
    `marker_size` points whatever their size in the plot, and opaque; shaded
    areas keep their transparency."""
    renderer = fig.canvas.get_renderer()
    height = fig.bbox.height
    margin = 0.02 * fig.bbox.width
    pad = renderer.points_to_pixels(4)
    top = height - pad
    if title:
        text = fig.text(0.5, top / height, title, ha="center", va="top", fontsize=10)
        _wrapped(text, renderer, fig.bbox.width - 2 * margin)
        top -= text.get_window_extent(renderer).height + pad
    handles, labels = legend if legend is not None else legend_entries(fig)
    if handles:
        columns = len(handles)
        while True:
            box = fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, top / height),
                             ncol=columns, frameon=False, fontsize=9, title=legend_title,
                             title_fontsize=9, handlelength=1.8, columnspacing=1.4)
            for handle in box.legendHandles:
                if hasattr(handle, "set_markersize"):
                    handle.set_markersize(marker_size)
                elif hasattr(handle, "set_sizes"):
                    handle.set_sizes([marker_size ** 2])
                if hasattr(handle, "set_alpha") and not isinstance(handle, Patch):
                    handle.set_alpha(1.0)  # markers drawn faint stay legible; shaded bands keep their shade
            if box.get_window_extent(renderer).width <= fig.bbox.width - 2 * margin or columns == 1:
                break
            box.remove()
            columns = max(1, math.ceil(columns / 2)) if columns > 2 else columns - 1
        top -= box.get_window_extent(renderer).height
    fig.tight_layout(rect=(0, 0, 1, top / height), pad=0.6, h_pad=0.8, w_pad=1.0)


def save_atomically(fig, path, dpi=120):
    out_dir = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".plot-", suffix=os.path.splitext(path)[1] or ".png", dir=out_dir)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 is for secrets, not figures
        fig.savefig(tmp, dpi=dpi)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
