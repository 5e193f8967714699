"""Off-screen shots of the space-time scene, and the rendering-backend probe.

VTK crashes (segfault) when it is asked for an OpenGL window it cannot make,
so before the first window of a process :func:`check_backend` tries the
backends in a child process with a timeout -- EGL, then OSMesa, then X (if
DISPLAY is set) for off-screen images; X for the interactive window -- and
selects the first that renders (VTK_DEFAULT_OPENGL_WINDOW).  If none does it
raises StvizError with a one-line message naming what to install.
"""
from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

from solver.errors import StvizError
from solver.io import atomic_write_bytes

from .scene import PRESETS, SceneBuilder, SceneOptions

PROBE = r"""
import sys
from vtkmodules.vtkRenderingCore import vtkRenderWindow, vtkRenderer
import vtkmodules.vtkRenderingOpenGL2
rw = vtkRenderWindow()
rw.SetOffScreenRendering(int(sys.argv[1]))
rw.SetSize(8, 8)
rw.AddRenderer(vtkRenderer())
if not rw.SupportsOpenGL():
    sys.exit("no OpenGL context")
rw.Render()
print("ok", rw.GetClassName())
"""

BACKENDS = {"EGL": "vtkEGLRenderWindow", "OSMesa": "vtkOSOpenGLRenderWindow",
            "X": "vtkXOpenGLRenderWindow"}
INSTALL_HINT = "install libegl1 (EGL) or libosmesa6 (OSMesa), or run under xvfb-run"
_checked: dict = {}


def _probe(window_class: str, offscreen: bool, timeout: float) -> str | None:
    """None if `window_class` renders in a child process, else why not."""
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW=window_class)
    try:
        r = subprocess.run([sys.executable, "-c", PROBE, "1" if offscreen else "0"], env=env,
                           capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return f"timed out after {timeout:g} s"
    except OSError as e:
        return f"cannot run {sys.executable}: {e}"
    if r.returncode == 0 and r.stdout.startswith("ok"):
        return None
    if r.returncode < 0:
        return f"crashed (signal {-r.returncode})"
    last = [ln for ln in re.sub(r"\x1b\[[0-9;]*m", "", r.stderr).splitlines() if ln.strip()]
    why = last[-1].split("| ")[-1].strip() if last else f"exit status {r.returncode}"
    return why[:120]


def check_backend(interactive: bool = False, timeout: float = 60.0) -> str:
    """Select a working VTK window class for this process and return it.

    interactive: a window on a display (X); else off-screen (EGL, OSMesa, X).
    A class the user set in VTK_DEFAULT_OPENGL_WINDOW is the only one tried.
    """
    key = "interactive" if interactive else "offscreen"
    if key in _checked:
        return _checked[key]
    forced = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW")
    has_display = bool(os.environ.get("DISPLAY"))
    if forced:
        order = [(forced, forced)]
    elif interactive:
        if not has_display:
            raise StvizError("stviz view needs a display and DISPLAY is not set; run it under "
                             "xvfb-run for a virtual one, or use `stviz shot` for images")
        order = [("X", BACKENDS["X"])]
    else:
        order = [("EGL", BACKENDS["EGL"]), ("OSMesa", BACKENDS["OSMesa"])]
        if has_display:
            order.append(("X", BACKENDS["X"]))
    tried = []
    for name, cls in order:
        why = _probe(cls, not interactive, timeout)
        if why is None:
            os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = cls
            _checked[key] = cls
            return cls
        tried.append(f"{name}: {why}")
    if not interactive and not has_display:
        tried.append("X: DISPLAY not set")
    what = "an interactive window" if interactive else "off-screen images"
    raise StvizError(f"no working VTK rendering backend for {what} ({'; '.join(tried)}); "
                     f"{INSTALL_HINT}")


def parse_size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", str(text))
    if not m:
        raise StvizError(f"--size must be WIDTHxHEIGHT in pixels (e.g. 800x600), got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (8 <= w <= 8192 and 8 <= h <= 8192):
        raise StvizError(f"--size {text!r}: width and height must be 8..8192 pixels")
    return w, h


def render_image(graph, positions=None, obstacles=(), options=None, preset="iso",
                 size=(800, 600), transparent=False, anti_aliasing=True, hide=(),
                 original=None) -> np.ndarray:
    """Render the scene off-screen; return the image (H, W, 3) uint8, or
    (H, W, 4) with `transparent` (background alpha 0).

    positions : (V,) complex edited positions (None: the original graph).
    obstacles : solver.obstacles objects (or their dicts).
    hide      : actor names to leave out (e.g. 'edited', 'original').
    original  : (V,) complex positions of the original tubes (None: graph.pos).
    """
    import pyvista as pv

    if preset not in PRESETS:
        raise StvizError(f"preset must be one of {', '.join(PRESETS)}, got {preset!r}")
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    try:
        if not anti_aliasing:
            pl.disable_anti_aliasing()
        scene = SceneBuilder(pl, graph, positions, obstacles, options or SceneOptions(),
                             original=original)
        for name in hide:
            scene.actors[name].SetVisibility(False)
        scene.camera(preset)
        return np.asarray(pl.screenshot(transparent_background=transparent, return_img=True))
    finally:
        pl.close()


def shoot_graph(graph, positions, out, preset="iso", size=(800, 600), obstacles=(),
                options=None, transparent=False, source=None, original=None) -> Path:
    """Write a PNG of `graph` at edited `positions` (V,) complex to `out`, atomically.

    Checks the rendering backend first (StvizError naming what to install);
    refuses to write over `source` (the scene file).
    """
    from PIL import Image

    out = Path(out)
    if out.suffix.lower() != ".png":
        raise StvizError(f"{out}: shots are PNG files; name the output *.png")
    check_backend()
    options = options or SceneOptions()
    if options.show == "original" or positions is None:
        positions = graph.pos
    img = render_image(graph, positions, obstacles, options, preset, size, transparent,
                       original=original)
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG")
    return atomic_write_bytes(out, buf.getvalue())


def shot(session, out, preset="iso", size=(800, 600), options=None, transparent=False) -> Path:
    """Write a PNG of `session`'s scene (stviz.session.Session, or the SceneSession of a
    TOML scene: its replayed edit list, the original tubes from its sources) to `out`."""
    return shoot_graph(session.graph, session.editor.positions, out, preset, size,
                       session.obstacles, options, transparent, source=session.scene_path,
                       original=session.original_positions())
