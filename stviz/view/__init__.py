"""The interactive space-time editor (`stviz view`).

* window.py      -- the window as wiring: VTK's events handed to its parts
* picking.py     -- the vertex under the mouse, the mouse ray, box selection
* gestures.py    -- vertex drags, clip moves (ctrl), box selection (shift)
* keys.py        -- the key bindings, Escape / quit, finding an individual
* playback.py    -- the time slider, stepping planes, play / pause, speed
* display.py     -- display options, cameras, rebuilding after a graph change
* status.py      -- the status lines; the postprocess run from the window
* trace.py       -- the --trace lines
* ahead.py       -- work ahead in the worker: the graph's solver parts, a pressed drag
* commands.py    -- what the keys do, on the session (no VTK: testable headless)
* overlays.py    -- status lines, key help, rubber band
* reach.py       -- an edit's reach drawn: a band on the time axis, a disc in the plane
* edges.py       -- formation edges by hand (E) and the pruning slider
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


#: For tests: the window's large-graph path on a small crowd (the solver's
#: DIRECT_LIMIT lowered to this many vertices while the window is open).
DIRECT_LIMIT_ENV = "STVIZ_DIRECT_LIMIT"


def _direct_limit_from_env():
    """The DIRECT_LIMIT the environment asks for (None: unset); StvizError when it
    is not a non-negative whole number."""
    text = os.environ.get(DIRECT_LIMIT_ENV)
    if text is None or not text.strip():
        return None
    from solver.errors import StvizError
    try:
        n = int(text.strip())
    except ValueError:
        n = -1
    if n < 0:
        raise StvizError(f"{DIRECT_LIMIT_ENV}={text!r}: give a number of vertices (0 or more)")
    return n


def run_view(session, window_size=(1100, 720), time_scale=None, colour="individual", trace=None) -> int:
    """Open the editor window on `session` (blocks until the window closes).
    `trace`: a path (opened by open_trace before the window opens) or a file
    open_trace gave; closed when the window closes.  With STVIZ_DIRECT_LIMIT
    set (tests), the solver's direct limit is that while the window is open."""
    limit = _direct_limit_from_env()
    if limit is not None:
        import solver.editor as E
        saved, E.DIRECT_LIMIT = E.DIRECT_LIMIT, limit
        try:
            return _run_view(session, window_size, time_scale, colour, trace)
        finally:
            E.DIRECT_LIMIT = saved
    return _run_view(session, window_size, time_scale, colour, trace)


def _run_view(session, window_size, time_scale, colour, trace) -> int:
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
