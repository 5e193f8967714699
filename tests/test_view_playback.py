"""stviz.view.playback on an off-screen window: playback advances the shown
moment by speed x the wall time elapsed, stops at the last plane (and starts
again from the first), the speed steps through SPEEDS and stays in them, and
the slider and the steps agree with the builder's time."""
from __future__ import annotations

import time

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from stviz.view.playback import SPEEDS, Playback  # noqa: E402

from test_view import UI  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.fixture
def ui():
    u = UI()
    yield u
    u.close()


def _slider(ui):
    return ui.view._slider.GetRepresentation().GetValue()


def test_the_view_is_a_playback(ui):
    assert isinstance(ui.view, Playback)


def test_a_play_step_advances_by_speed_times_the_seconds(ui):
    w, g = ui.view, ui.graph
    w.builder.set_time_continuous(float(g.times[0]))
    w.change_speed(True)                                # 1x -> 2x
    assert w._speed == 2.0 and w.message == "playback speed 2x"
    for seconds in (0.1, 0.35):
        t0 = w.builder.time
        w.play_step(seconds)
        assert w.builder.time == pytest.approx(t0 + 2.0 * seconds)
        assert _slider(ui) == pytest.approx(w.builder.time)


def test_the_timer_advances_by_the_time_elapsed_since_the_last_tick(ui):
    w, g = ui.view, ui.graph
    w.builder.set_time_continuous(float(g.times[0]))
    w.toggle_play()
    assert w._playing and w.message == "playing at 1x"
    t0 = w.builder.time
    w._play_t = time.perf_counter() - 0.5              # the last tick: half a second ago
    start = w._play_t
    w._on_timer()
    elapsed_max = time.perf_counter() - start
    assert 0.5 <= w.builder.time - t0 <= elapsed_max
    w.toggle_play()
    assert not w._playing and w.message == "paused at 1x"
    t1 = w.builder.time
    w._on_timer()                                      # paused: a late tick does nothing
    assert w.builder.time == t1


def test_playback_stops_at_the_end_and_plays_again_from_the_start(ui):
    w, g = ui.view, ui.graph
    w.toggle_play()
    w.play_step(float(g.times[-1] - g.times[0]) + 5.0)
    assert not w._playing and w.builder.time == pytest.approx(float(g.times[-1]))
    assert w.builder.sample == g.T - 1
    w.toggle_play()                                    # at the end: from the start
    assert w._playing and w.builder.time == pytest.approx(float(g.times[0]))
    w.toggle_play()


def test_speeds_stay_within_the_listed_ones(ui):
    w = ui.view
    seen = []
    for _ in range(len(SPEEDS) + 2):
        w.change_speed(False)
        seen.append(w._speed)
    assert seen[-1] == SPEEDS[0] and set(seen) <= set(SPEEDS)
    w._speed = 1.7                                     # off the list: the nearest, then a step
    w.change_speed(True)
    assert w._speed == 4.0


def test_steps_and_the_slider_move_by_planes_within_the_graph(ui):
    w, g = ui.view, ui.graph
    w.builder.set_sample(0)
    w.step_time(-1)
    assert w.builder.sample == 0
    w.step_time(2)
    assert w.builder.sample == 2 and w.message == f"plane 3 of {g.T}: t = {g.times[2]:.2f} s"
    assert _slider(ui) == pytest.approx(float(g.times[2]))
    w._slide(float(g.times[4]) + 0.01)
    assert w.builder.sample == 4 and w.message.startswith(f"plane 5 of {g.T}")
    rep = ui.view._slider.GetRepresentation()
    assert (rep.GetMinimumValue(), rep.GetMaximumValue()) == pytest.approx((g.times[0], g.times[-1]))
