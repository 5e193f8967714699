"""The interactive space-time editor (`stviz view`).

* interaction.py -- the window: mouse, picking, the mouse ray, keys, playback
* commands.py    -- what the keys do, on the session (no VTK: testable headless)
* overlays.py    -- status lines, key help, rubber band
"""
from __future__ import annotations

from .commands import Commands, Selection
from .interaction import EditorView
from .overlays import HELP

__all__ = ["Commands", "EditorView", "HELP", "Selection", "run_view"]


def run_view(session, window_size=(1100, 720), time_scale=None, colour="individual", trace=None) -> int:
    """Open the editor window on `session` (blocks until the window closes)."""
    import pyvista as pv

    from stviz.backend import check_backend
    from stviz.spacetime import DrawOptions, SpaceTimeBuilder

    check_backend(interactive=True)
    name = session.save_path.name if session.save_path is not None else session.scene.name
    pl = pv.Plotter(window_size=window_size, title=f"stviz - {name}")
    pl.disable_anti_aliasing()
    builder = SpaceTimeBuilder(pl, session.graph, session.editor.positions, session.obstacles,
                               DrawOptions(time_scale=time_scale, colour=colour,
                                           body_radius=session.scene.threshold / 2),
                               original=session.original_positions(), clips=session.clip_of)
    builder.camera("iso")
    fh = open(trace, "a", encoding="utf-8") if trace else None
    try:
        view = EditorView(pl, builder, session, title=name, trace=fh)
        if fh is not None:               # after the first frame: where things are drawn
            def ready(*_):
                pl.render_window.RemoveObserver(tag)
                view.trace_ready()
            tag = pl.render_window.AddObserver("EndEvent", ready)
        pl.show()
    finally:
        if fh is not None:
            fh.close()
    return 0
