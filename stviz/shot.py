"""Off-screen shots of the space-time scene (the same builder as the window's)."""
from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from solver.errors import StvizError
from solver.io import atomic_write_bytes
from solver.validate import show

from .backend import check_backend
from .spacetime import PRESETS, DrawOptions, SpaceTimeBuilder

def parse_size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d{1,9})\s*[xX]\s*(\d{1,9})\s*", str(text))
    if not m:
        raise StvizError(f"--size must be WIDTHxHEIGHT in pixels (e.g. 800x600), got {show(text)}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (8 <= w <= 8192 and 8 <= h <= 8192):
        raise StvizError(f"--size {text!r}: width and height must be 8..8192 pixels")
    return w, h


def render_image(graph, positions=None, obstacles=(), options=None, preset="iso",
                 size=(800, 600), transparent=False, anti_aliasing=True, hide=(),
                 original=None, pinned=(), dragged=()) -> np.ndarray:
    """Render the scene off-screen; return the image (H, W, 3) uint8, or
    (H, W, 4) with `transparent` (background alpha 0).

    positions : (V,) complex edited positions (None: the original graph).
    obstacles : solver.post.obstacles objects (or their dicts).
    hide      : actor names to leave out (e.g. 'edited', 'original').
    original  : (V,) complex positions of the original tubes (None: graph.pos).
    pinned, dragged : vertices to mark as the constraints.
    """
    import pyvista as pv

    if preset not in PRESETS:
        raise StvizError(f"preset must be one of {', '.join(PRESETS)}, got {preset!r}")
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    try:
        if not anti_aliasing:
            pl.disable_anti_aliasing()
        scene = SpaceTimeBuilder(pl, graph, positions, obstacles, options or DrawOptions(),
                             original=original)
        if preset == "plan" and options is not None and options.time is not None:
            scene.set_time_continuous(float(options.time))     # the moment, not the nearest plane
        scene.set_markers(pinned=pinned, dragged=dragged)
        scene.camera(preset)
        for name in hide:
            scene.actors[name].SetVisibility(False)
        return np.asarray(pl.screenshot(transparent_background=transparent, return_img=True))
    finally:
        pl.close()


def shoot_graph(graph, positions, out, preset="iso", size=(800, 600), obstacles=(),
                options=None, transparent=False, original=None, pinned=(), dragged=()) -> Path:
    """Write a PNG of `graph` at edited `positions` (V,) complex to `out`, atomically
    (never over a file read as input).  Checks the rendering backend first
    (StvizError naming what to install)."""
    from PIL import Image

    out = Path(out)
    if out.suffix.lower() != ".png":
        raise StvizError(f"{out}: shots are PNG files; name the output *.png")
    check_backend()
    options = options or DrawOptions()
    if options.show == "original" or positions is None:
        positions = graph.pos
    img = render_image(graph, positions, obstacles, options, preset, size, transparent,
                       original=original, pinned=pinned, dragged=dragged)
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG")
    return atomic_write_bytes(out, buf.getvalue())


def check_time(time, graph) -> None:
    """--time inside the graph's span, else StvizError naming the range."""
    if time is None:
        return
    t0, t1 = float(graph.times[0]), float(graph.times[-1])
    if not (t0 - 1e-9 <= time <= t1 + 1e-9):
        raise StvizError(f"--time {time:g} s is outside the scene: {t0:g}..{t1:g} s")


def shot(session, out, preset="iso", size=(800, 600), options=None, transparent=False) -> Path:
    """Write a PNG of `session`'s scene (stviz.session.Session: its constraints
    solved, its postprocess run, the original tubes from before the constraints)."""
    if session.post and session.stale:
        session.run_postprocess()
    z = session.post_positions()
    z = session.positions if z is None else z
    if options is not None and preset == "plan":
        options.body_radius = session.scene.threshold / 2
    return shoot_graph(session.graph, z, out, preset, size, session.obstacles, options, transparent,
                       original=session.original_positions(), pinned=session.pinned(),
                       dragged=session.dragged())
