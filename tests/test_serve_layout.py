"""stviz/serve/layout.py: the text the page shows (the status line, the
constraint rows) and its script; the widgets themselves are driven in a real
browser by test_serve_page.py and test_serve_panels.py."""
import pytest

from serve_common import copy_scene
from stviz.serve import layout


@pytest.fixture(scope="module")
def ses(tmp_path_factory):
    from stviz.app.session import Session
    return Session.open(copy_scene(tmp_path_factory.mktemp("layout")))


class _View:
    class builder:
        sample = 3
    selection = {1, 2}


def test_the_status_line_says_the_solve_the_plane_and_who_is_present(ses):
    g = ses.graph
    line = layout.status_line(_View, ses)
    assert line.startswith(f"solve: {ses.state}   plane 4 of {g.T} (t = {g.times[3]:.2f} s)")
    assert f"{len(g.plane(3))} present" in line and f"{ses.n_constraints} constrained" in line
    assert "2 selected" in line and line.endswith("saved")


def test_constraint_rows_are_the_live_layer(ses):
    g = ses.graph
    rows = layout.constraint_rows(ses)
    assert [r["vertex"] for r in rows] == sorted(ses.constrained())
    pinned = set(ses.pinned())
    for r in rows:
        v = r["vertex"]
        assert r["kind"] == ("pin" if v in pinned else "drag")
        assert r["individual"] == str(g.ids[g.vagent[v]])
        p = ses.positions[v]
        assert r["target"] == f"({p.real:.2f}, {p.imag:.2f})"
    assert {r["kind"] for r in rows} == {"pin", "drag"}


def test_the_script_finds_the_view_and_passes_keys_on():
    s = layout.SCRIPT
    assert f"document.querySelector('.{layout.VIEW_CLASS}')" in s
    assert "trigger('key'" in s and "trigger('page_ready'" in s and "%(" not in s
    assert layout.INTERACTIVE_RATIO < 1 and layout.INTERACTIVE_QUALITY < layout.STILL_QUALITY
