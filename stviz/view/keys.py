"""The editor window's keys: the binding table (what each key runs), Escape and
quitting, and typing an id to find an individual."""
from __future__ import annotations

import time


class Keys:
    """Key bindings and the find prompt (part of EditorView)."""

    def _keys(self):
        pos = lambda: self.builder.positions
        keys = {
            "p": lambda: self._run(self.cmd.toggle_pin, pos()),
            "x": lambda: self._run(self.cmd.release), "Delete": lambda: self._run(self.cmd.release),
            "z": lambda: self._run(self.cmd.undo), "y": lambda: self._run(self.cmd.redo),
            "Z": lambda: self._run(self.cmd.redo),
            "s": lambda: self._run(self.cmd.save),
            "i": lambda: self._run(self.cmd.select_individual),
            "l": lambda: self._run(self.cmd.select_plane),
            "bracketleft": lambda: self.step_time(-1), "bracketright": lambda: self.step_time(1),
            "space": self.toggle_play,
            "plus": lambda: self.change_speed(True), "equal": lambda: self.change_speed(True),
            "minus": lambda: self.change_speed(False),
            "o": lambda: self._toggle_show("original"), "e": lambda: self._toggle_show("edited"),
            "g": lambda: self._toggle("edges"), "t": lambda: self._toggle("planes"),
            "f": lambda: self._toggle("fade"),
            "C": self.cycle_colour,
            "r": lambda: self.set_camera("iso"),
            "1": lambda: self.set_camera("iso"), "2": lambda: self.set_camera("top"),
            "3": lambda: self.set_camera("side"), "4": lambda: self.set_camera("slice"),
            "5": lambda: self.set_camera("plan"),
            "h": self.toggle_help,
            "a": self.start_path,
            "slash": self.start_find,
            "k": lambda: self._run(self.cmd.split_group),
            "K": lambda: self._run(self.cmd.split_time, self.builder.sample),
            "d": lambda: self._run(self.cmd.duplicate_clip),
            "m": lambda: self._run(self.cmd.merge_clips),
            "j": lambda: self._run(self.cmd.stitch_clips),
            "E": self.toggle_edge,
            "n": lambda: self._run(self.cmd.change_reach, "toggle"),
            "comma": lambda: self._run(self.cmd.change_reach, "-seconds"),
            "period": lambda: self._run(self.cmd.change_reach, "+seconds"),
            "less": lambda: self._run(self.cmd.change_reach, "-metres"),
            "greater": lambda: self._run(self.cmd.change_reach, "+metres"),
            "c": lambda: self.run_postprocess("collisions"),
            "w": lambda: self.run_postprocess("postprocess"),
            "q": self.quit,
        }
        self._bindings = keys
        # our keys only: pyvista's defaults (b box, v view, C cell picking, q
        # without asking, Up/Down zoom, +/- sizes) are replaced
        self.plotter.iren.clear_key_event_callbacks()
        self.iren.AddObserver("KeyPressEvent", self._on_key, 1.0)

    def _on_key(self, *_):
        self._input()
        sym = self.iren.GetKeySym()
        t0 = time.perf_counter()
        if sym not in ("q", "Escape"):
            self._quit_warned = False          # the warning holds for the next key only
        if sym == "Escape":
            self._escape()
        elif self._typing is not None:
            self._type(sym)
        elif self._busy:
            return
        elif self._path_key(sym):
            pass
        elif sym in self._bindings:
            self._guard(self._bindings[sym])
        elif self._trace is None:
            return                              # not ours: nothing (traced, for the tests)
        self._traced(f"key {sym}", t0, **({"seen": self.seen()} if self._trace else {}))

    def _escape(self):
        if self._busy:
            self._cancel = True
            self.message = "cancelling ..."
        elif self._typing is not None:
            self._typing = None
            self.message = "find cancelled"
            self._refresh()
        elif self._quit_warned:                # "q (or Esc) again quits"
            self.quit()
        elif self.cancel_path():
            pass
        elif self._path_picked is not None:
            self._path_picked = None
            self.message = "path unpicked"
            self._refresh()
        elif self.selection or self.picked is not None:
            self._guard(self.cmd.clear_selection)
            self._refresh()
        else:
            self.quit()

    def quit(self):
        """q / Esc: close the window; with unsaved changes, warn once first."""
        if not self.session.saved and self.session.can_undo and not self._quit_warned:
            self._quit_warned = True
            self.message = "unsaved changes: s saves; q (or Esc) again quits without saving"
            self._refresh()
            return
        self.closed = True
        if self._timer is not None:
            self.iren.DestroyTimer(self._timer)
        self.iren.TerminateApp()
        self.plotter.iren.terminate_app() if hasattr(self.plotter.iren, "terminate_app") else None

    def start_find(self):
        self._typing = ""
        self.message = "find id: (type it, Enter; Esc cancels)"
        self._refresh()

    def _type(self, sym):
        if sym in ("Return", "KP_Enter"):
            text, self._typing = self._typing, None
            self._guard(self._find, text)
            return
        if sym == "BackSpace":
            self._typing = self._typing[:-1]
        else:
            ch = self.iren.GetKeyCode()
            if ch and ch.isprintable():
                self._typing += ch
        self.message = f"find id: {self._typing}"
        self._refresh()

    def _find(self, text):
        v = self.cmd.find(text)
        s = int(self.graph.vsample[v])
        self.builder.set_sample(s)
        self._sync_slider()
        self._refresh()
