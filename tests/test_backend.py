"""stviz.backend.check_backend: it selects the first window class that renders
in a child process (EGL, OSMesa, then X with a display), remembers it for the
process, tries only a class the user forced, and otherwise raises one
StvizError naming every backend tried and what to install."""
from __future__ import annotations

import os

import pytest

from solver.errors import StvizError
from stviz import backend
from stviz.backend import BACKENDS, INSTALL_HINT, check_backend


@pytest.fixture
def fresh(monkeypatch):
    """A process that has checked nothing yet, with no forced class."""
    monkeypatch.setattr(backend, "_checked", {})
    monkeypatch.setenv("VTK_DEFAULT_OPENGL_WINDOW", "")       # recorded, so restored after
    monkeypatch.delenv("VTK_DEFAULT_OPENGL_WINDOW")
    monkeypatch.setenv("DISPLAY", "")
    tried = []
    return tried


def _probes(monkeypatch, tried, works=()):
    def probe(cls, offscreen, timeout):
        tried.append((cls, offscreen))
        return None if cls in works else "no such luck"
    monkeypatch.setattr(backend, "_probe", probe)


def test_the_first_backend_that_renders_is_selected_and_remembered(fresh, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    _probes(monkeypatch, fresh, works={BACKENDS["OSMesa"]})
    assert check_backend() == BACKENDS["OSMesa"]
    assert fresh == [(BACKENDS["EGL"], True), (BACKENDS["OSMesa"], True)]
    assert os.environ["VTK_DEFAULT_OPENGL_WINDOW"] == BACKENDS["OSMesa"]
    assert check_backend() == BACKENDS["OSMesa"] and len(fresh) == 2      # not probed again


def test_none_rendering_is_one_error_naming_each_tried_and_the_fix(fresh, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    _probes(monkeypatch, fresh)
    with pytest.raises(StvizError) as e:
        check_backend()
    msg = str(e.value)
    assert "\n" not in msg and msg.endswith(INSTALL_HINT)
    assert "EGL: no such luck" in msg and "OSMesa: no such luck" in msg and "X: DISPLAY not set" in msg
    monkeypatch.setenv("DISPLAY", ":99")
    with pytest.raises(StvizError, match="X: no such luck"):
        check_backend()
    assert fresh[-1] == (BACKENDS["X"], True)


def test_the_interactive_window_needs_a_display_and_x(fresh, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    _probes(monkeypatch, fresh, works=set(BACKENDS.values()))
    with pytest.raises(StvizError, match="needs a display and DISPLAY is not set"):
        check_backend(interactive=True)
    assert fresh == []
    monkeypatch.setenv("DISPLAY", ":99")
    assert check_backend(interactive=True) == BACKENDS["X"] and fresh == [(BACKENDS["X"], False)]


def test_a_forced_class_is_the_only_one_tried(fresh, monkeypatch):
    monkeypatch.setenv("VTK_DEFAULT_OPENGL_WINDOW", "vtkMadeUpWindow")
    _probes(monkeypatch, fresh)
    with pytest.raises(StvizError, match="vtkMadeUpWindow: no such luck"):
        check_backend()
    assert fresh == [("vtkMadeUpWindow", True)]


def test_the_probe_renders_in_a_child_and_names_what_failed(rendering):
    cls = check_backend()
    assert backend._probe(cls, True, 60.0) is None
    why = backend._probe("vtkMadeUpWindow", True, 60.0)
    assert isinstance(why, str) and why and len(why) <= 120
