"""The rendering backend: VTK crashes (segfault) when it is asked for an OpenGL
window it cannot make, so before the first window of a process
:func:`check_backend` tries the backends in a child process with a timeout --
EGL, then OSMesa, then X (if DISPLAY is set) for off-screen images; X for the
interactive window -- and selects the first that renders
(VTK_DEFAULT_OPENGL_WINDOW).  If none does it raises StvizError with a
one-line message naming what to install.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys

from solver.errors import StvizError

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
#: window classes this module put in VTK_DEFAULT_OPENGL_WINDOW (so a later check
#: does not take them for the user's forced choice)
_set_by_us: set = set()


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
    if forced and forced in _set_by_us:        # our own earlier choice, not the user's
        forced = None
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
            if os.environ.get("VTK_DEFAULT_OPENGL_WINDOW") != cls:
                os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = cls
                _set_by_us.add(cls)
            _checked[key] = cls
            return cls
        tried.append(f"{name}: {why}")
    if not interactive and not has_display:
        tried.append("X: DISPLAY not set")
    what = "an interactive window" if interactive else "off-screen images"
    raise StvizError(f"no working VTK rendering backend for {what} ({'; '.join(tried)}); "
                     f"{INSTALL_HINT}")
