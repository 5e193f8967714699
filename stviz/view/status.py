"""The editor window's status lines, and the postprocess run from it (c / w)
with its progress in the status line and on the terminal."""
from __future__ import annotations

import time

from solver.errors import Cancelled

PROGRESS_RENDER_S = 0.1    # a running postprocess redraws its overlay at most this often
PROGRESS_LOG_S = 0.5       # ... and writes a terminal line at most this often


class Status:
    """The status lines and the postprocess progress (part of EditorView)."""

    def _show_info(self):
        g, v, ses = self.graph, self.picked, self.session
        lines = []
        if v is not None:
            p = self.builder.positions[v]
            kind = "pinned" if v in set(self.session.pinned()) else \
                "dragged" if v in set(self.session.dragged()) else "free"
            lines.append(f"individual {g.ids[g.vagent[v]]}   clip {ses.clip_of(v)}   plane "
                         f"{g.vsample[v] + 1} of {g.T}   t = {g.times[g.vsample[v]]:.2f} s   "
                         f"({p.real:.2f}, {p.imag:.2f}) m   {kind}")
        if self._hover is not None and self._hover != v:
            h = self._hover
            lines.append(f"under the mouse: individual {g.ids[g.vagent[h]]} (plane {g.vsample[h] + 1})")
        state = self.solve_text()
        post = "" if not ses.post else ("   postprocess: stale (c / w runs it)" if ses.stale
                                        else "   postprocess: up to date")
        nc = len(ses.clip_names)
        lines.append(f"{nc} clip{'s' if nc != 1 else ''}   {self.session.n_constraints} constrained   "
                     f"{len(self.selection)} selected   solve: {state}{self.ahead_text()}{post}   "
                     f"{self.message}")
        self.overlays.set_info("\n".join(lines))

    def solve_text(self) -> str:
        """What the status line says of the solve: 'exact' only when the exact solve
        converged; 'exact (not converged: r = 1.5e-03)' when it stopped early;
        'preview'; while the background exact solve runs, its progress."""
        p = self.exact.progress
        if p is not None:
            if p["iteration"] is None:
                return f"exact solve running: preparing ({p['seconds']:.0f} s)"
            return (f"exact solve running: step {p['step']}, iteration {p['iteration']}, "
                    f"r = {p['residual']:.1e} ({p['seconds']:.0f} s)")
        state = self.session.state
        if state == "unconverged":
            r = self.session.solve_stats.residual
            return "exact (not converged: r = " + (f"{r:.1e})" if r is not None else "unknown)")
        if state == "pending":
            return "not solved yet"
        return state

    def run_postprocess(self, kind="collisions"):
        """'c' / 'w': §6 with progress in the overlay and on the terminal; Esc cancels."""
        self._idle(kind)
        say = self._log or (lambda line: None)
        clock = {"start": time.perf_counter(), "render": 0.0, "log": 0.0}
        self._busy, self._cancel = True, False

        def progress(stage, it, info):
            now = time.perf_counter()
            if stage == "collisions":
                line = (f"{kind}: pass {it}: {info['pairs']} pairs, {info['penetrations']} "
                        f"penetrations, violation {info['violation']:.3g} m")
            elif stage == "timewarp":
                line = f"{kind}: time warp: duration {info['duration']:.2f} s"
            else:
                line = (f"{kind}: resampled {info['frames']} frames, {info['pair_frames']} "
                        f"with a pair closer than the threshold")
            line += f"  ({now - clock['start']:.1f} s)"
            if now - clock["log"] >= PROGRESS_LOG_S or stage != "collisions":
                say(line)
                clock["log"] = now
            if now - clock["render"] >= PROGRESS_RENDER_S or it == 0:
                self.message = line + "   Esc: cancel"
                self._show_info()
                self._render()
                clock["render"] = now
            self.iren.ProcessEvents()             # lets Esc (and only Esc) through
            for hook in list(self.progress_hooks):
                hook(stage, it, info)
            return not self._cancel

        say(f"{kind}: threshold {self.session.scene.threshold:g} m, {len(self.session.obstacles)} "
            f"obstacles; Esc in the window cancels")
        try:
            self.cmd.run_postprocess(kind, progress=progress)
        except Cancelled:
            say(f"{kind}: cancelled")
            raise
        finally:
            self._busy, self._cancel = False, False
        say(self.message)
        self.builder.update(self.shown_positions())
        self._refresh()
