"""SpaceTimeBuilder.remove takes the scene off without drawing a frame (pyvista's
remove_bounds_axes renders the window by itself; a review takes four scenes
off per scene, each a whole frame drawn for nothing), and leaves the plotter
able to draw the next scene with its axes."""
import numpy as np

from spacetime_common import builder, graph
from stviz.spacetime import DrawOptions, SpaceTimeBuilder


def test_remove_draws_nothing_and_the_next_scene_has_axes(monkeypatch):
    pl, b = builder()
    b.camera("iso")
    first = np.asarray(pl.screenshot(return_img=True)).copy()
    renders = []
    tag = pl.render_window.AddObserver("StartEvent", lambda *a: renders.append("frame"))
    pl.render()
    assert renders == ["frame"]                        # the observer sees a frame drawn
    b.remove()
    assert renders == ["frame"]
    pl.render_window.RemoveObserver(tag)
    assert pl.renderer.cube_axes_actor is None and not pl.suppress_rendering
    assert len(pl.renderer.actors) == 0
    b2 = SpaceTimeBuilder(pl, graph(), options=DrawOptions())
    b2.camera("iso")
    pl.render()
    again = np.asarray(pl.screenshot(return_img=True))
    assert pl.renderer.cube_axes_actor is not None
    assert np.array_equal(first, again)                 # the same scene drawn again: the same picture
    pl.close()


def test_suppress_rendering_is_restored_when_the_removal_fails(monkeypatch):
    pl, b = builder()
    def boom():
        raise RuntimeError("gone")
    monkeypatch.setattr(pl.renderer, "remove_bounds_axes", boom)
    try:
        b.remove()
    except RuntimeError:
        pass
    assert pl.suppress_rendering is False
    pl.close()
