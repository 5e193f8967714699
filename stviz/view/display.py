"""What the editor window draws: display options, camera presets, help, the
rebuild after a change of graph, markers and redraws."""
from __future__ import annotations

import time

COLOURS = ("individual", "group", "clip")


class Display:
    """Display options and redrawing (part of EditorView)."""

    def _toggle_show(self, which):
        shown = {"original": {"original"}, "edited": {"edited"}, "both": {"original", "edited"}}
        s = shown[self.builder.options.show] ^ {which}
        if not s:
            s = {"original", "edited"} - {which}
        show = "both" if len(s) == 2 else s.pop()
        self.builder.set_option(show=show)
        self.message = f"trajectories: {show}"
        self._refresh()

    def _toggle(self, name):
        self.builder.set_option(**{name: not getattr(self.builder.options, name)})
        self.message = f"{name}: {'on' if getattr(self.builder.options, name) else 'off'}"
        self._refresh()

    def cycle_colour(self):
        k = COLOURS.index(self.builder.options.colour) if self.builder.options.colour in COLOURS else 0
        self.builder.set_colour(COLOURS[(k + 1) % len(COLOURS)])
        self.message = f"colour by {self.builder.options.colour}"
        self._refresh()

    def set_camera(self, preset):
        self.builder.camera(preset)
        self.message = f"camera: {preset}"
        self._refresh()

    def reset_view(self):
        self.set_camera("iso")

    def toggle_help(self):
        self.overlays.toggle_help()
        self._render()

    def _rebuild(self):
        """Show the session's current graph: rebuild the scene's meshes."""
        from stviz.spacetime import SpaceTimeBuilder
        ses = self.session
        old = self.builder
        opts = old.options.copy()
        opts.time_scale = old.time_scale              # keep the stack's height per second
        opts.time = float(old.time)
        old.remove()
        self.builder = SpaceTimeBuilder(self.plotter, ses.graph, self.session.positions, ses.obstacles,
                                      opts, original=ses.original_positions(), clips=ses.clip_of)
        self.builder.bottom_px = self._status_px()
        self.picker.InitializePickList()
        self.picker.AddPickList(self.builder.actors["vertices"])
        self.cmd.sel.clear()
        g = self.graph
        if self._slider is not None:
            rep = self._slider.GetRepresentation()
            rep.SetMinimumValue(float(g.times[0]))
            rep.SetMaximumValue(float(g.times[-1]) if g.T > 1 else float(g.times[0]) + 1e-9)
            rep.SetValue(float(self.builder.time))
        self.renderer.ResetCameraClippingRange()
        self.builder.update(self.shown_positions())
        self._refresh()

    def shown_positions(self):
        """What the edited tubes show: the postprocess result when it is up to date,
        else the constraints' solve."""
        z = self.session.post_positions()
        return self.session.positions if z is None else z

    def _markers(self):
        ses = self.session
        self.builder.set_markers(pinned=ses.pinned(), dragged=ses.dragged(), selected=self.selection,
                               picked=self.picked)

    def _refresh(self):
        self._markers()
        self.draw_paths()
        self._draw_reach()
        self._show_info()
        self._render()

    def _render(self):
        t = time.perf_counter()
        self.plotter.render_window.Render()
        self.render_s = time.perf_counter() - t     # what a frame costs (the progress redraws by it)
