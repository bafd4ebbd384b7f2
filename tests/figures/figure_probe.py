"""Stands in for python3 when qcar runs a plot script, for the figure test.

    python3 figure_probe.py SCRIPT ARGS...

runs SCRIPT with ARGS as python3 would, except that every Figure.savefig
first audits the figure (figure_audit.audit, at the dpi it is saved with) and
writes what it found as one JSON file into $QCAR_FIGURE_AUDIT_DIR:
{"script", "out", "problems": [...], "texts": [...]}. The figure is then
saved as usual, so the command under test behaves exactly as without the probe.
"""
import json
import os
import runpy
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import figure_audit  # noqa: E402

from matplotlib.figure import Figure  # noqa: E402

_save = Figure.savefig


def _option(argv, name):
    return argv[argv.index(name) + 1] if name in argv[:-1] else None


def _atomic_destination():
    """The path qcar_plot.save_atomically was given, when it is the caller: a
    script that writes several figures into one --out directory (the Python
    tour) saves each through a temporary file of its own."""
    frame = sys._getframe(2)
    if frame.f_code.co_name == "save_atomically" and isinstance(frame.f_locals.get("path"), str):
        return frame.f_locals["path"]
    return None


def _audited_savefig(fig, fname, *args, **kwargs):
    if "dpi" in kwargs and kwargs["dpi"] not in (None, "figure"):
        fig.set_dpi(kwargs["dpi"])
    record = {
        "script": os.path.basename(sys.argv[0]),
        # qcar draws into a temporary file and names the real destination.
        "out": os.environ.get("QCAR_FIGURE_DESTINATION") or _atomic_destination() or _option(sys.argv, "--out")
        or str(fname),
        "problems": figure_audit.audit(fig),
        "texts": [t.get_text() for t in figure_audit.shown_texts(fig)],
    }
    fd, path = tempfile.mkstemp(prefix="audit-", suffix=".json", dir=os.environ["QCAR_FIGURE_AUDIT_DIR"])
    with os.fdopen(fd, "w") as f:
        json.dump(record, f, indent=1)
    return _save(fig, fname, *args, **kwargs)


def main():
    script = os.path.abspath(sys.argv[1])
    sys.argv = [script] + sys.argv[2:]
    sys.path.insert(0, os.path.dirname(script))
    Figure.savefig = _audited_savefig
    runpy.run_path(script, run_name="__main__")


if __name__ == "__main__":
    main()
