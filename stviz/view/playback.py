"""Playback and the time slider of the editor window: the highlighted plane
(a sampled frame of the graph) moves through time at a chosen speed."""
from __future__ import annotations

import time

import numpy as np

PLAY_TICK_MS = 40          # playback timer
SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


class Playback:
    """The slider, stepping planes, play / pause and speed (part of EditorView)."""

    def _add_slider(self):
        g = self.graph
        if g.T < 2:
            return
        self._slider = self.plotter.add_slider_widget(
            lambda value: self._guard(self._slide, value), rng=[float(g.times[0]), float(g.times[-1])],
            value=float(g.times[self.builder.sample]), title="time (s)", pointa=(0.32, 0.93),
            pointb=(0.68, 0.93), style="modern", interaction_event="always", fmt="%.1f",
            title_height=0.02)
        self._slider.KeyPressActivationOff()          # VTK's 'i' would hide it

    def _slide(self, value):
        s = self.builder.set_time(value)
        self.message = f"plane {s + 1} of {self.graph.T}: t = {self.graph.times[s]:.2f} s"
        self._refresh()

    def step_time(self, delta: int):
        s = self.builder.set_sample(self.builder.sample + delta)
        self._sync_slider()
        self.message = f"plane {s + 1} of {self.graph.T}: t = {self.graph.times[s]:.2f} s"
        self._refresh()

    def _sync_slider(self):
        if self._slider is not None:
            self._slider.GetRepresentation().SetValue(float(self.builder.time))

    def toggle_play(self):
        """Play / pause: the highlighted moment moves through time at `speed`x."""
        self._playing = not self._playing
        if self._playing:
            g = self.graph
            if self.builder.time >= float(g.times[-1]) - 1e-9:
                self.builder.set_time_continuous(float(g.times[0]))
            self._play_t = time.perf_counter()
        self._play_timer(self._playing)
        self.message = f"{'playing' if self._playing else 'paused'} at {self._speed:g}x"
        self._refresh()

    def _play_timer(self, on: bool):
        """Start (on) or stop the interactor's repeating timer that drives playback
        (a served page polls `tick` from its own loop instead)."""
        if on:
            if self._timer is None:
                self.iren.AddObserver("TimerEvent", self._on_timer)
            self._timer = self.iren.CreateRepeatingTimer(PLAY_TICK_MS)
        elif self._timer is not None:
            self.iren.DestroyTimer(self._timer)

    def play_step(self, seconds: float):
        """Advance playback by `seconds` of wall time (what the timer does)."""
        g = self.graph
        t = self.builder.time + seconds * self._speed
        if t >= float(g.times[-1]):
            t = float(g.times[-1])
            if self._playing:
                self.toggle_play()
        self.builder.set_time_continuous(t)
        self._sync_slider()
        self._refresh()

    def _on_timer(self, *_):
        if not self._playing:
            return
        now = time.perf_counter()
        dt, self._play_t = now - self._play_t, now
        self.play_step(dt)

    def change_speed(self, up: bool):
        k = int(np.argmin(np.abs(np.array(SPEEDS) - self._speed)))
        self._speed = SPEEDS[min(k + 1, len(SPEEDS) - 1) if up else max(k - 1, 0)]
        self.message = f"playback speed {self._speed:g}x"
        self._refresh()
