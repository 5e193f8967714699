"""The interactive space-time editor (`stviz view`).

* window.py      -- the window as wiring: VTK's events handed to its parts
* picking.py     -- the vertex under the mouse, the mouse ray, box selection
* gestures.py    -- vertex drags, clip moves (ctrl), box selection (shift)
* keys.py        -- the key bindings, Escape / quit, finding an individual
* playback.py    -- the time slider, stepping planes, play / pause, speed
* display.py     -- display options, cameras, rebuilding after a graph change
* status.py      -- the status lines; the postprocess run from the window
* trace.py       -- the --trace lines
* commands.py    -- what the keys do, on the session (no VTK: testable headless)
* overlays.py    -- status lines, key help, rubber band
"""
from __future__ import annotations

import os

from .commands import Commands, Selection
from .window import EditorView
from .overlays import HELP

__all__ = ["Commands", "EditorView", "HELP", "Selection", "is_trace", "open_trace", "run_view"]


#: How every trace line begins (json.dumps of a record whose first key is "event").
TRACE_HEAD = b'{"event": "'


def is_trace(head: bytes) -> bool:
    """True when `head` (a file's first bytes) is the start of a stviz trace."""
    return head.startswith(TRACE_HEAD)


def open_trace(path, check_only=False, inputs=()):
    """The --trace file opened for appending (solver.io.files.open_log): created
    when missing, appended to when it is a previous stviz trace (or empty);
    refused when it is an input, not a regular file, has other hard links or
    holds anything else.  check_only: the same checks, nothing created;
    inputs: files about to be read, refused too."""
    from solver.io.files import open_log
    return open_log(path, is_trace, what="trace file", check_only=check_only, inputs=inputs)


def run_view(session, window_size=(1100, 720), time_scale=None, colour="individual", trace=None) -> int:
    """Open the editor window on `session` (blocks until the window closes).
    `trace`: a path (opened by open_trace before the window opens) or a file
    open_trace gave; closed when the window closes."""
    fh = open_trace(trace) if isinstance(trace, (str, os.PathLike)) else trace
    try:
        return _window(session, window_size, time_scale, colour, fh)
    finally:
        if fh is not None:
            fh.close()


def _window(session, window_size, time_scale, colour, fh) -> int:
    import pyvista as pv

    from stviz.backend import check_backend
    from stviz.spacetime import DrawOptions, SpaceTimeBuilder

    check_backend(interactive=True)
    name = session.save_path.name if session.save_path is not None else session.scene.name
    pl = pv.Plotter(window_size=window_size, title=f"stviz - {name}")
    pl.disable_anti_aliasing()
    builder = SpaceTimeBuilder(pl, session.graph, session.positions, session.obstacles,
                               DrawOptions(time_scale=time_scale, colour=colour,
                                           body_radius=session.scene.threshold / 2),
                               original=session.original_positions(), clips=session.clip_of)
    builder.camera("iso")
    view = EditorView(pl, builder, session, title=name, trace=fh)
    if fh is not None:               # after the first frame: where things are drawn
        def ready(*_):
            pl.render_window.RemoveObserver(tag)
            view.trace_ready()
        tag = pl.render_window.AddObserver("EndEvent", ready)
    pl.show()
    return 0
