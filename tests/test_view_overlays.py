"""stviz.view.overlays on an off-screen plotter of its own (no editor): the
status width in characters follows the window and the legend's share; wrap()
keeps every line within it and cuts after INFO_MAX_LINES with '...'; the help
toggles against the hint; the rubber band is drawn at the given corners."""
from __future__ import annotations

import pytest

pv = pytest.importorskip("pyvista")

from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402

from stviz.view.overlays import HELP, INFO_MAX_LINES, Overlays  # noqa: E402

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.fixture
def make():
    made = []

    def make(size=(600, 400), title=None, reserved=0.0):
        pl = pv.Plotter(off_screen=True, window_size=list(size))
        made.append(pl)
        return Overlays(pl, title, reserved_right=lambda: reserved)
    yield make
    for pl in made:
        pl.close()


def test_the_width_in_characters_follows_the_window_and_the_legend(make):
    small, big = make((400, 300)).columns(), make((1200, 300)).columns()
    assert 16 <= small < big
    assert big / small == pytest.approx((1200 - 12) / (400 - 12), rel=0.1)
    assert make((1200, 300), reserved=0.5).columns() < big
    assert make((20, 300)).columns() == 16                   # never narrower than 16


def test_wrap_keeps_lines_within_the_width_and_cuts_with_dots(make):
    o = make()
    cols = o.columns()
    text = " ".join(f"w{k}" for k in range(cols // 2)) + "\nsecond paragraph\n\nafter a blank"
    lines = o.wrap(text).split("\n")
    assert all(len(line) <= cols for line in lines)
    assert " ".join(o.wrap(text).split()) == " ".join(text.split())       # nothing lost
    assert "" in lines and lines[-1] == "after a blank"
    long = o.wrap("x " * (cols * INFO_MAX_LINES * 2))
    cut = long.split("\n")
    assert len(cut) == INFO_MAX_LINES and cut[-1].endswith(" ...") and len(cut[-1]) <= cols


def test_set_info_shows_the_wrapped_text_and_keeps_the_whole(make):
    o = make()
    text = "y " * 2000
    o.set_info(text)
    assert o.text == text and o.info.GetInput() == o.wrap(text) != text


def test_help_and_hint_toggle_against_each_other(make):
    o = make(title="scene.toml")
    assert o.help.GetInput() == HELP and "scene.toml    h: keys" in o.hint.GetText(3)
    assert not o.help.GetVisibility() and o.hint.GetVisibility()
    assert o.toggle_help() is True
    assert o.help.GetVisibility() and not o.hint.GetVisibility()
    assert o.toggle_help() is False
    assert not o.help.GetVisibility() and o.hint.GetVisibility()


def test_the_band_is_drawn_at_its_corners_and_hidden(make):
    o = make()
    assert not o.band_actor.GetVisibility()
    o.draw_band(10, 20, 110, 70)
    pts = vtk_to_numpy(o.band.GetPoints().GetData())[:, :2].tolist()
    assert pts == [[10, 20], [110, 20], [110, 70], [10, 70]]
    assert o.band_actor.GetVisibility()
    assert o.band_actor in [o.plotter.renderer.GetViewProps().GetItemAsObject(k)
                            for k in range(o.plotter.renderer.GetViewProps().GetNumberOfItems())]
    o.hide_band()
    assert not o.band_actor.GetVisibility()
