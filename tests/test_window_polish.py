"""What a person sees in the editor window (issue 21, 'the window and the
pictures'): no VTK default key leaks through ours, Esc after the quit
warning quits, the help draws [ ], long status lines wrap at one readable
size, 'K' keeps the constraints.  Headless on an off-screen window with the
events X delivers (KeyPress then Char), and in a real window under Xvfb
driven by xdotool through the real event loop."""
import time

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from vtkmodules.vtkCommonDataModel import vtkImageData  # noqa: E402
from vtkmodules.vtkRenderingCore import vtkTextRenderer  # noqa: E402
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402

from stviz.session import Session  # noqa: E402
from stviz.view import HELP  # noqa: E402
from stviz.view.overlays import INFO_FONT_SIZE, INFO_MAX_LINES  # noqa: E402

from test_view import UI  # noqa: E402
from test_view_keys import HELP_KEYS, SYMS  # noqa: E402
from test_window import Window, xserver  # noqa: E402,F401

pytestmark = pytest.mark.usefixtures("rendering")

# VTK's own character keys (vtkInteractorStyle::OnChar, widgets' KeyPressActivation)
VTK_DEFAULTS = ["i", "w", "s", "r", "f", "3", "e", "q", "u", "p", "j", "t", "c", "a", "l", "Escape"]
# what each of our keys may change of the state a VTK default would touch
MAY = {"1": {"camera"}, "2": {"camera"}, "3": {"camera"}, "4": {"camera", "props"},
       "5": {"camera", "props"}, "r": {"camera"}, "q": {"closed"}, "Escape": {"closed"},
       "e": {"representations"}, "o": {"representations"}, "t": {"representations"},
       "g": {"representations"}, "K": {"props", "camera", "clips"}, "k": {"props", "clips"},
       "d": {"props", "clips"}, "m": {"props", "clips"}, "j": {"props", "clips"},
       "C": {"props"}, "p": {"constraints"}, "x": {"constraints"}, "z": {"constraints", "clips"},
       "y": {"constraints", "clips"}}


def state(ui):
    s = ui.view.seen()
    s.pop("message")
    return s


def char_key(ui, sym, code=None):
    """A key as X delivers it to VTK: KeyPressEvent, then CharEvent."""
    ui.iren.SetKeySym(sym)
    ui.iren.SetKeyCode(code if code is not None else (sym if len(sym) == 1 else "\0"))
    ui.iren.InvokeEvent("KeyPressEvent")
    ui.iren.InvokeEvent("CharEvent")


def test_every_key_does_only_what_the_help_says():
    keys = sorted((set(VTK_DEFAULTS) | {SYMS.get(k, k) for k in HELP_KEYS})
                  - {"w", "c", "slash", "q", "Escape"})
    ui = UI()
    try:
        for key in keys + ["q", "Escape"]:
            before = state(ui)
            char_key(ui, key, "\x1b" if key == "Escape" else None)
            after = state(ui)
            changed = {k for k in before if before[k] != after[k]}
            assert changed <= MAY.get(key, set()), (key, {k: (before[k], after[k]) for k in changed})
            assert after["slider"] is True, key           # VTK's 'i' hid the time slider
            assert after["stereo"] is False and after["style"] == before["style"], key
            if key != "Escape":
                assert not after["closed"], key           # 'q' warns: 'K' split, unsaved
        assert ui.view.closed                            # Esc after the warning quits
    finally:
        ui.close()


def test_postprocess_keys_w_and_c_leak_nothing():
    ui = UI()
    try:
        for key in ("w", "c"):
            before = state(ui)
            char_key(ui, key)
            after = state(ui)
            assert after == before, key               # no wireframe, no camera change
            assert "passes" in ui.view.message
    finally:
        ui.close()


def test_esc_after_the_quit_warning_quits_even_with_a_selection():
    ui = UI()
    try:
        v = ui.isolated_vertices()[0]
        x, y = np.round(ui.display(v)).astype(int)
        ui.press(x, y)
        ui.release(x, y)
        char_key(ui, "p")                            # an unsaved edit, v still picked
        char_key(ui, "q")
        assert not ui.view.closed and "again quits" in ui.view.message
        assert ui.view.picked == v
        char_key(ui, "Escape", "\x1b")
        assert ui.view.closed
    finally:
        ui.close()


def test_the_quit_warning_holds_for_the_next_key_only():
    ui = UI()
    try:
        v = ui.isolated_vertices()[0]
        x, y = np.round(ui.display(v)).astype(int)
        ui.press(x, y)
        ui.release(x, y)
        char_key(ui, "p")
        char_key(ui, "q")
        char_key(ui, "x")                            # another edit after the warning
        char_key(ui, "q")
        assert not ui.view.closed                     # warned again
        char_key(ui, "q")
        assert ui.view.closed
    finally:
        ui.close()


def _glyph(prop, text):
    from vtkmodules.vtkRenderingCore import vtkTextProperty
    p = vtkTextProperty()
    p.ShallowCopy(prop)
    p.SetBackgroundOpacity(0.0)
    p.SetFrame(False)
    p.SetFontSize(24)
    img = vtkImageData()
    vtkTextRenderer().RenderString(p, text, img, [0, 0], 72)
    nx, ny, _ = img.GetDimensions()
    a = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(ny, nx, -1)
    return a[..., -1] > 0


def test_the_help_draws_square_brackets():
    ui = UI()
    try:
        prop = ui.view.overlays.help.prop
        assert "[ ]" in HELP
        sq, rd = _glyph(prop, "[]"), _glyph(prop, "()")
        assert sq.shape != rd.shape or (sq != rd).mean() > 0.05
        # a bracket's ink is straight: its leftmost column is one vertical run
        cols = np.nonzero(_glyph(prop, "[").any(axis=0))[0]
        left = _glyph(prop, "[")[:, cols[0]]
        rows = np.nonzero(left)[0]
        assert len(rows) >= 0.6 * (rows.max() - rows.min() + 1) and rows.max() - rows.min() > 5
    finally:
        ui.close()


@pytest.mark.parametrize("size", [(1100, 720), (640, 480)])
def test_a_long_status_wraps_at_a_fixed_size_left_of_the_legend(size):
    import test_view
    old = test_view.SIZE
    test_view.SIZE = size
    try:
        ui = UI()
    finally:
        test_view.SIZE = old
    try:
        info = ui.view.overlays.info
        ui.view.message = "short"
        ui.view._refresh()
        size0 = info.prop.GetFontSize()
        words = [f"word{k}" for k in range(25)]
        ui.view.message = " ".join(words)
        ui.view._refresh()
        ui.plotter.render()
        assert info.prop.GetFontSize() == size0 >= INFO_FONT_SIZE
        shown = info.GetInput()
        lines = shown.split("\n")
        assert 2 <= len(lines) <= INFO_MAX_LINES
        assert all(w in shown for w in words)         # 25 words fit in six lines: nothing cut
        box = [0.0] * 4
        info.GetBoundingBox(ui.ren, box)
        w, h = ui.plotter.window_size
        x0 = info.GetPositionCoordinate().GetComputedDisplayValue(ui.ren)[0]
        right = x0 + (box[1] - box[0])
        legend = ui.builder.legend_box
        limit = w * (legend[0] if legend is not None else 1.0)
        assert right <= limit + 1, (right, limit)
        assert (box[3] - box[2]) / len(lines) >= 9    # readable: at least 9 pixels a line
        # far too long: cut after the last line, marked
        ui.view.message = "x" * 5000
        ui.view._refresh()
        ui.plotter.render()
        assert len(info.GetInput().split("\n")) == INFO_MAX_LINES and info.GetInput().endswith("...")
        assert info.prop.GetFontSize() == size0
    finally:
        ui.close()


def test_messages_say_vertices():
    ui = UI()
    try:
        g = ui.graph
        a, b = ui.isolated_vertices()[:2]
        ui.view.cmd.sel.vertices = {a, b}
        ui.drag(a, 15, 10)
        assert "dragged 2 vertices" in ui.view.message and "vertexes" not in ui.view.message
        assert "1 clip " in ui.view.overlays.text
    finally:
        ui.close()


# -- the real window: Xvfb, xdotool, iren.Start() -----------------------------------------------
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _seen(w, sym, count=1):
    return w.wait_for(f"key {sym}", count, timeout=120)["seen"]


def test_real_window_K_splits_bumping_keeping_its_constraints_and_z_undoes(xserver, tmp_path):
    w = Window(xserver, ROOT / "scenes" / "bumping.toml", tmp_path)
    try:
        top = w.screen()[:60]                          # the time slider
        w.xdo("key", "i")
        s = _seen(w, "i")
        assert s["slider"] is True and not s["closed"] and s["representations"] == [2]
        time.sleep(0.3)
        assert np.abs(w.screen()[:60].astype(int) - top).max(axis=2).mean() < 0.01
        w.xdo("key", "K")
        s = _seen(w, "K")
        assert s["clips"] == ["bumping.1", "bumping.2"]
        assert s["constraints"] == 8 and "dropped" not in s["message"]
        w.xdo("key", "z")
        s = _seen(w, "z")
        assert s["clips"] == ["bumping"] and s["constraints"] == 8
        w.xdo("key", "y")
        assert _seen(w, "y")["clips"] == ["bumping.1", "bumping.2"]
        w.xdo("key", "q")
        s = _seen(w, "q")
        assert "again quits" in s["message"] and not s["closed"]
        w.xdo("key", "Escape")                        # Esc after the warning quits
        assert w.close() == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()


def test_real_window_vtk_default_keys_leak_nothing(xserver, tmp_path):
    from solver.io import write_csv
    from solver.dev.synth import marching_group
    write_csv(marching_group(6, 61, fps=10, path="s", spacing=2.0, jitter=0.05, seed=1),
              tmp_path / "group.csv")
    scene = tmp_path / "scene.toml"
    scene.write_text('[scene]\nname = "keys"\nsample_every = 10\nthreshold = 0.5\n\n'
                     '[[clips]]\nname = "crowd"\nsource = "group.csv"\nfps = 10\n')
    w = Window(xserver, scene, tmp_path)
    try:
        for key in (["i", "u", "j", "t", "a", "e", "3", "s", "f", "p"]):
            w.xdo("key", key)
            s = _seen(w, key)
            assert s["slider"] is True and s["stereo"] is False and not s["closed"], key
            assert s["style"] == "_EditStyle", key
            assert s["representations"] == [2], key     # surfaces: no wireframe ('w'), no points
        w.xdo("key", "q")
        assert w.close() == 0
    finally:
        if w.proc.poll() is None:
            w.proc.kill()
