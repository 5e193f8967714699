"""The review's matplotlib plots (stviz.review.render.plot, stviz.review.crowd._plot)
are laid out by render.tight: the same pixels as fig.tight_layout(), and
savefig draws the figure once instead of twice."""
import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt                                   # noqa: E402
from matplotlib.figure import Figure                              # noqa: E402

from stviz.review import render                                   # noqa: E402


def series(n, speed, gap):
    t = np.arange(n)
    return {"speed": speed + 0.1 * np.sin(t / 7), "clearance": gap + 0.2 * np.cos(t / 5)}


ARGS = (series(90, 1.2, 0.8), series(120, 1.0, 0.6), 30.0, 30.0, 0.5, np.linspace(0, 3, 7))


def counting_draws(monkeypatch):
    n = [0]
    real = Figure.draw

    def draw(self, renderer):
        n[0] += 1
        return real(self, renderer)
    monkeypatch.setattr(Figure, "draw", draw)
    return n


def test_plot_is_the_tight_layout_picture_drawn_once(monkeypatch):
    import io
    draws = counting_draws(monkeypatch)
    fast = render.plot(*ARGS)
    assert draws[0] == 1
    # the same figure laid out by fig.tight_layout(): savefig draws it twice, same bytes
    monkeypatch.setattr(render, "tight", lambda fig: fig.tight_layout())
    draws[0] = 0
    slow = render.plot(*ARGS)
    assert draws[0] == 2
    assert fast == slow
    from PIL import Image
    assert Image.open(io.BytesIO(fast)).size == (1200, 340)


def test_tight_moves_the_axes_like_tight_layout_and_leaves_no_engine():
    def make():
        fig, ax = plt.subplots(1, 3, figsize=(12, 3.4), dpi=100)
        for a in ax:
            a.plot([0, 1e4], [0, 1]); a.set_ylabel("a long label\nof two lines"); a.set_title("t")
        return fig, ax
    f1, a1 = make()
    f2, a2 = make()
    before = [a.get_position().bounds for a in a1]
    render.tight(f1)
    f2.tight_layout()
    assert [a.get_position().bounds for a in a1] == [a.get_position().bounds for a in a2]
    assert [a.get_position().bounds for a in a1] != before            # it did move them
    assert f1.get_layout_engine() is None
    plt.close(f1); plt.close(f2)


def test_crowd_plot_is_drawn_once(monkeypatch):
    from stviz.review import crowd
    rng = np.random.default_rng(1)
    d = lambda v: {"time": np.arange(10.0), "local_density": rng.random(10), "speed": v + rng.random(10),
                   "individual_density": rng.random(50), "individual_speed": v + rng.random(50)}
    m = {"original": d(1.0), "edited": d(1.1)}
    draws = counting_draws(monkeypatch)
    fast = crowd._plot(m)
    assert draws[0] == 1
    monkeypatch.setattr(render, "tight", lambda fig: fig.tight_layout())
    assert crowd._plot(m) == fast
