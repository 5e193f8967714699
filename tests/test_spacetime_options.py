"""stviz/spacetime/options.py: DrawOptions refuses what it cannot draw; the
tick helpers give round steps covering the range; the connectivity helpers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from solver.dev.synth import two_rows
from solver.errors import StvizError
from solver.graph import MotionGraph
from stviz.spacetime.options import PALETTE, DrawOptions, _lines, _polylines, nice_range, nice_step


@pytest.mark.parametrize("bad", [dict(time_scale=0), dict(time_scale=-1.0), dict(time_scale=float("nan")),
                                 dict(time_scale=float("inf")), dict(show="all"), dict(colour="red"),
                                 dict(vertex_size=0), dict(vertex_size=-3), dict(time=float("nan")),
                                 dict(time=float("inf")), dict(body_radius=0), dict(body_radius=float("nan"))])
def test_draw_options_refuse_what_cannot_be_drawn(bad):
    with pytest.raises(StvizError) as e:
        DrawOptions(**bad)
    key = next(iter(bad)).replace("_", " ")
    assert key in str(e.value)                                 # the message names the parameter


def test_draw_options_copy_is_independent():
    a = DrawOptions(show="edited")
    b = a.copy()
    b.show = "original"
    assert a.show == "edited" and b == DrawOptions(show="original")


def _is_round(step):
    m = step / 10 ** math.floor(math.log10(step))
    return any(abs(m - k) < 1e-9 for k in (1, 2, 5, 10))


@pytest.mark.parametrize("span", [1e-4, 0.37, 1.0, 3.3, 7.0, 12.5, 99.0, 1234.5, 7e6])
@pytest.mark.parametrize("target", [1, 4, 5, 6])
def test_nice_step_is_round_and_gives_about_target_ticks(span, target):
    step = nice_step(span, target)
    assert _is_round(step)
    raw = span / target
    assert raw * (1 - 1e-12) <= step <= 2.5 * raw * (1 + 1e-12)   # never finer than asked, at most 2.5x coarser


@pytest.mark.parametrize("span", [0.0, -1.0, float("nan"), float("inf")])
def test_nice_step_of_no_span_is_one(span):
    assert nice_step(span) == 1.0


@pytest.mark.parametrize("lo,hi", [(0.0, 1.0), (-1.144, 2.744), (3.3, 3.3), (-7.2, -0.1), (0.01, 1e3), (12.0, 13.0)])
def test_nice_range_covers_the_range_with_round_ends(lo, hi):
    a, b, n = nice_range(lo, hi, 5)
    step = (b - a) / (n - 1)
    assert a <= lo + 1e-12 and b >= hi - 1e-12 and b > a
    assert _is_round(step)
    assert abs(a / step - round(a / step)) < 1e-6 and abs(b / step - round(b / step)) < 1e-6
    assert n >= 2


def test_lines_and_polylines_connectivity():
    assert list(_lines([[0, 1], [2, 3]])) == [2, 0, 1, 2, 2, 3]
    assert len(_lines(np.zeros((0, 2)))) == 0
    g = MotionGraph(two_rows(31, fps=30.0), sample_every=10)
    poly = _polylines(g)
    cells, k = [], 0
    while k < len(poly):
        cells.append(poly[k + 1:k + 1 + poly[k]])
        k += poly[k] + 1
    assert len(cells) == g.N and all(len(c) == g.T for c in cells)
    assert all(len(set(g.vagent[c])) == 1 for c in cells)
    only = _polylines(g, individuals=[3, 1, 3])
    assert only[0] == g.T and len(only) == 2 * (g.T + 1)
    assert set(g.vagent[only[1:g.T + 1]]) == {1}


def test_palette_has_no_blue_or_white_and_distinct_colours():
    assert len(np.unique(PALETTE, axis=0)) == len(PALETTE)
    assert not np.any(np.all(PALETTE >= 240, axis=1))         # no white
    assert not np.any((PALETTE[:, 2] > 200) & (PALETTE[:, 0] < 100) & (PALETTE[:, 1] < 150))   # no pure blue
