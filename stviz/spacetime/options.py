"""The space-time scene's constants (colours, sizes, limits of what is drawn),
its drawing options (DrawOptions) and small helpers of the meshes."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from solver.errors import StvizError

from stviz.choices import COLOUR_BY, SHOW

MAX_PLANES = 24          # plane outlines drawn at most (every k-th plane of a long clip)
TUBES_UP_TO = 300        # individuals drawn as tubes; a larger crowd as lines (the tube
                         # geometry of 1000 x 100 costs 0.6 s a frame on a software rasteriser)
LOD_INDIVIDUALS = 200    # during a drag, at most about this many trajectories are drawn

BACKGROUND = (0.09, 0.09, 0.12)
ORIGINAL_RGB = (0.25, 0.50, 1.00)     # the paper's blue
EDITED_RGB = (1.00, 1.00, 1.00)       # ... and white
EDGE_RGB = (0.55, 0.58, 0.62)
MOTION_EDGE_RGB = (0.40, 0.42, 0.46)
PLANE_RGB = (0.28, 0.28, 0.36)
HIGHLIGHT_RGB = (1.00, 0.85, 0.35)
OBSTACLE_RGB = (0.95, 0.45, 0.20)
#: walls of a walkable area (its outline, holes and pieces)
WALL_RGB = (0.62, 0.66, 0.74)
MARKER_RGB = {"pinned": (1.0, 0.15, 0.15), "dragged": (1.0, 0.95, 0.10),
              "selected": (0.10, 0.95, 0.95), "picked": (1.0, 0.25, 1.0),
              "hover": (0.85, 0.85, 0.85)}
AXES_RGB = (0.75, 0.75, 0.8)
MIN_PERSON_PX = 6.0      # the plan view draws every individual at least this wide on screen
FIT_MARGIN_PX = 70       # room around the framed box for the axes' labels
TOP_RESERVED = 0.11      # the top of the window: the time label, the window's slider
MARKER_SIZE = {"pinned": 2.2, "dragged": 2.6, "selected": 1.9, "picked": 3.0,
               "hover": 2.4}   # x vertex size

#: Individual colours (cycled): distinct on a dark background, none blue or white.
PALETTE = np.array([
    (230, 159, 0), (86, 180, 233), (0, 158, 115), (240, 228, 66), (213, 94, 0),
    (204, 121, 167), (141, 211, 199), (190, 186, 218), (251, 128, 114), (179, 222, 105),
    (252, 205, 229), (188, 128, 189), (255, 237, 111), (128, 177, 211), (253, 180, 98),
], dtype=np.uint8)


@dataclass
class DrawOptions:
    """What the scene shows.

    time_scale : scene units per second along z; None: the stack is as tall as
        the ground extent is wide.
    show : 'original', 'edited' or 'both' trajectory tubes.
    edges : draw formation and motion edges.
    planes : draw the time plane outlines.
    colour : colour vertices by 'individual', 'group' (connected piece) or 'clip'.
    vertex_size : vertex sphere diameter in pixels.
    time : highlighted time in seconds; None: the middle plane.
    axes : draw the labelled axes (x, y in metres, time in seconds, round ticks).
    legend : draw the legend of every glyph kind.
    fade : planes and edges fade with their distance from the highlighted time.
    body_radius : metres, the discs of the plan view.
    trail : seconds of trail behind each disc in the plan view.
    """

    time_scale: float | None = None
    show: str = "both"
    edges: bool = True
    planes: bool = True
    colour: str = "individual"
    vertex_size: float = 7.0
    time: float | None = None
    axes: bool = True
    legend: bool = True
    fade: bool = True
    body_radius: float = 0.25
    trail: float = 3.0

    def __post_init__(self):
        if self.time_scale is not None and not (np.isfinite(self.time_scale) and self.time_scale > 0):
            raise StvizError(f"time scale must be > 0, got {self.time_scale}")
        if self.show not in SHOW:
            raise StvizError(f"show must be one of {', '.join(SHOW)}, got {self.show!r}")
        if self.colour not in COLOUR_BY:
            raise StvizError(f"colour must be one of {', '.join(COLOUR_BY)}, got {self.colour!r}")
        if not self.vertex_size > 0:
            raise StvizError(f"vertex size must be > 0, got {self.vertex_size}")
        if self.time is not None and not np.isfinite(self.time):
            raise StvizError(f"time must be a finite number of seconds, got {self.time}")
        if not (np.isfinite(self.body_radius) and self.body_radius > 0):
            raise StvizError(f"body radius must be > 0 metres, got {self.body_radius}")

    def copy(self) -> "DrawOptions":
        return dataclasses.replace(self)


def nice_step(span: float, target: int = 5) -> float:
    """A round tick step (1, 2 or 5 times a power of ten) giving about `target` ticks."""
    if not (span > 0 and np.isfinite(span)):
        return 1.0
    raw = span / max(target, 1)
    mag = 10 ** np.floor(np.log10(raw))
    for m in (1, 2, 5, 10):
        if m * mag >= raw:
            return float(m * mag)
    return float(10 * mag)


def nice_range(lo: float, hi: float, target: int = 5):
    """(lo', hi', n): the range widened to round ticks and the number of labels."""
    step = nice_step(hi - lo, target)
    a, b = np.floor(lo / step + 1e-9) * step, np.ceil(hi / step - 1e-9) * step
    if b <= a:
        b = a + step
    return float(a), float(b), int(round((b - a) / step)) + 1


def _lines(segments: np.ndarray) -> np.ndarray:
    """(E, 2) vertex pairs -> VTK line connectivity."""
    segments = np.asarray(segments, np.int64).reshape(-1, 2)
    return np.column_stack([np.full(len(segments), 2), segments]).ravel()


def _polylines(graph, individuals=None) -> np.ndarray:
    """One polyline per individual (or per one of `individuals`, indices on the
    N axis) through its vertices in time order (VTK connectivity)."""
    order = np.lexsort((graph.vsample, graph.vagent))          # by individual, then plane
    counts = np.bincount(graph.vagent, minlength=graph.N)
    starts = np.r_[0, np.cumsum(counts)[:-1]]
    which = range(graph.N) if individuals is None else sorted(set(int(a) for a in individuals))
    parts = [np.r_[counts[n], order[starts[n]:starts[n] + counts[n]]] for n in which if counts[n] >= 2]
    return np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, np.int64)
