"""The review's pictures: the source and the edit side by side in space-time,
a plan-view playback of both (discs at body radius, trails, obstacles), and
speed / clearance over time.  Drawing only: the same SpaceTimeBuilder as the
window and `stviz shot`.

    >>> img = side_by_side(result, "iso", (640, 480))        # (480, 1280, 3) uint8
    >>> frames, ms, speedup = playback(result, (480, 360), n=30)   # 30 x (360, 964, 3), lazily
"""
from __future__ import annotations

import io

import numpy as np

from solver.errors import StvizError

LABEL_SOURCE = "source (blue)"
LABEL_EDITED = "edited (white)"
GAP = 4                      # pixels between the two panels
PLAY_MSAA = 0           # no multisampling: measured in the issue-22 note (same picture, half the CPU)


#: off-screen plotters kept for reuse, by (role, size): making one costs more than
#: drawing a plan-view frame, and a review draws four per scene
_PLOTTERS: dict = {}


def _plotter(size, role="panel"):
    """An off-screen plotter of `size` for `role`, reused across panels and scenes:
    a fresh camera each time (a fit zooms the old one) and nothing drawn on it
    (each user takes its scene off with :func:`_release`)."""
    import pyvista as pv
    key = (role, tuple(int(s) for s in size))
    pl = _PLOTTERS.get(key)
    if pl is None or getattr(pl, "_closed", False) or pl.render_window is None:
        pl = _PLOTTERS[key] = pv.Plotter(off_screen=True, window_size=list(size))
    else:
        pl.renderer.camera = pv.Camera()
    return pl


def _release(pl, builder=None):
    """Take a scene off a reused plotter (its actors, legend and axes): the next
    panel starts from an empty scene with the plotter's lights."""
    if builder is not None:
        builder.remove()
    pl.renderer.RemoveAllViewProps()
    pl.renderer.clear_actors()


def _shot(pl) -> np.ndarray:
    """The plotter's picture as drawn now: pyvista renders by itself only before a
    plotter's first picture, so a reused one is rendered here first."""
    if not pl._first_time:
        pl.render()
    return np.asarray(pl.screenshot(return_img=True))


def close_plotters():
    """Close the reused plotters (their GL contexts)."""
    while _PLOTTERS:
        _PLOTTERS.popitem()[1].close()


def _label(builder, text):
    a = builder.actors.get("time_label")
    if a is not None:
        a.SetText(a.UpperLeft, text)


class _Label:
    """A corner annotation's upper-left text drawn by one text mapper, to the pixel
    as vtkCornerAnnotation draws it: the same text property and place, and the
    font size it would fit.  VTK's fit grows the size one point at a time from
    the last size it chose, measuring the text at each (about 40 FreeType
    layouts, 12 ms a frame on a software rasteriser); this one starts from the
    last size it fitted, so a new text costs a few.  The playback's label
    changes every frame, so this is most of what the label cost."""

    def __init__(self, pl, annotation):
        from vtkmodules.vtkRenderingCore import vtkActor2D, vtkTextMapper, vtkTextProperty
        self.pl, self.ann = pl, annotation
        self.mapper = vtkTextMapper()
        prop = self.prop = self.mapper.GetTextProperty()
        prop.ShallowCopy(annotation.GetTextProperty())
        prop.SetJustificationToLeft()
        prop.SetVerticalJustificationToTop()
        self.actor = vtkActor2D()
        self.actor.SetMapper(self.mapper)
        self.actor.SetProperty(annotation.GetProperty())
        self.size = vtkTextProperty().GetFontSize()      # where VTK's first fit starts
        self.guess = None
        annotation.SetVisibility(False)
        pl.renderer.AddViewProp(self.actor)

    def set(self, text):
        w, h = self.pl.renderer.GetSize()
        self.size = self._fit(text, (w, h))
        self.prop.SetFontSize(self.size)
        self.mapper.SetInput(text)
        self.actor.SetPosition(5, h - 5)

    def _fit(self, text, vsize):
        """vtkCornerAnnotation::RenderOpaqueGeometry's font size for `text` alone in
        the upper left: up from the last size while the text is strictly inside
        90 % of the viewport (and a line height), down while it is outside, then
        int(size ** nonlinear * linear), at most the maximum.  The upward walk
        is found from the last fit (the text's extent grows with the size)."""
        from vtkmodules.vtkRenderingCore import vtkTextMapper
        ann = self.ann
        m = vtkTextMapper()
        m.SetInput(text)
        p = m.GetTextProperty()
        p.ShallowCopy(ann.GetTextProperty())
        tx, ty = int(0.9 * vsize[0]), int(0.9 * vsize[1])
        lines = text.count("\n") + 1 if text else 0
        most = int(vsize[1] * ann.GetMaximumLineHeight()) * (lines or 1)
        seen = {}

        def extent(fs):
            if fs not in seen:
                out = [0, 0]
                p.SetFontSize(fs)
                m.GetSize(self.pl.renderer, out)
                seen[fs] = out
            return seen[fs]

        def inside(fs):
            w, h = extent(fs)
            return h < ty and w < tx and h < most

        def outside(fs):
            w, h = extent(fs)
            return h > ty or w > tx or h > most

        if not text:
            return self.size
        fs = start = self.size
        if inside(fs) and fs < 100:
            g = min(max(self.guess or start + 1, start + 1), 100)
            while g > start + 1 and not inside(g - 1):
                g -= 1
            while g < 100 and inside(g):
                g += 1
            fs = self.guess = g
        while outside(fs) and fs > 0:
            fs -= 1
        return min(int(fs ** ann.GetNonlinearFontScaleFactor() * ann.GetLinearFontScaleFactor()),
                   ann.GetMaximumFontSize())


def _join(left, right):
    h = max(left.shape[0], right.shape[0])
    gap = np.full((h, GAP, 3), 255, np.uint8)
    return np.concatenate([left[..., :3], gap, right[..., :3]], axis=1)


def markers(result):
    """(pinned, dragged) vertex lists of the constraint solve's graph."""
    st = result.stage
    pins, drags = [], []
    for c in st.layer.values():
        if c.kind in ("pin", "drag"):
            v = st.resolver.vertex(c.agent, c.frame, "review")
            (pins if c.kind == "pin" else drags).append(v)
    return pins, drags


def display(result):
    """(graph, source positions, graph, edited positions, same): what the two panels
    draw.  The constraint solve's graph when the edit keeps the frames (the
    edited panel at the final motion's positions on it), else each motion's
    own graph."""
    from solver.metrics import same_frames
    from solver.scene.replay import positions_at
    scene = result.scene
    src, fin = result.composed.motion(), result.motion
    g = result.stage.graph
    if same_frames(src, fin):
        return g, g.pos, g, positions_at(g, fin), True
    from solver.scene.replay import graph_for
    ge = graph_for(scene, fin)
    return g, g.pos, ge, ge.pos, False


def side_by_side(result, preset: str, size) -> np.ndarray:
    """The space-time view `preset` of the source (left) and the edit (right),
    framed alike: (h, 2w + GAP, 3) uint8."""
    from stviz.spacetime import DrawOptions, SpaceTimeBuilder
    scene = result.scene
    go, zo, ge, ze, same = display(result)
    both = np.r_[zo, ze]
    dur = max(float(go.times[-1] - go.times[0]), float(ge.times[-1] - ge.times[0]), 1e-9)
    width = max(float(np.ptp(both.real)), float(np.ptp(both.imag)), 1e-3)
    panels = []
    for g, z, show, label in ((go, zo, "original", LABEL_SOURCE), (ge, ze, "edited", LABEL_EDITED)):
        pl = _plotter(size)
        b = None
        try:
            opts = DrawOptions(show=show, edges=g.V <= 3000, legend=False, time_scale=width / dur)
            b = SpaceTimeBuilder(pl, g, z, scene.obstacles, opts, original=g.pos, extent=both)
            if show == "edited" and same and result.stage.layer:
                pins, drags = markers(result)
                b.set_markers(pinned=pins, dragged=drags)
            b.camera(preset)
            _label(b, label)
            panels.append(_shot(pl))
        finally:
            _release(pl, b)
    return _join(*panels)


def _at(motion, t):
    """(n, 2) positions of the individuals present at time t (nearest frame)."""
    f = int(np.clip(round(t * motion.fps), 0, motion.n_frames - 1))
    p = motion.at(f, np.arange(motion.n_agents))        # one frame of the runs, not the dense table
    return p[~np.isnan(p[:, 0])]


def _windows(motions, times, aspect, pad=2.0, least=4.0, smooth=3):
    """Per time: (cx, cy, half-height) of a plan window on the crowd of every
    motion, smoothed over +-smooth frames so the camera glides."""
    c, s = [], []
    for t in times:
        pts = [_at(m, t) for m in motions]
        pts = np.vstack([p for p in pts if len(p)] or [np.zeros((1, 2))])
        lo, hi = pts.min(axis=0) - pad, pts.max(axis=0) + pad
        c.append((lo + hi) / 2)
        s.append(max((hi[1] - lo[1]) / 2, (hi[0] - lo[0]) / 2 / aspect, least))
    c, s = np.array(c), np.array(s)
    if len(times) > 2 * smooth:
        k = np.ones(2 * smooth + 1) / (2 * smooth + 1)
        pad_c = np.pad(c, ((smooth, smooth), (0, 0)), mode="edge")
        c = np.stack([np.convolve(pad_c[:, j], k, mode="valid") for j in range(2)], axis=1)
        big = np.array([s[max(0, i - smooth):i + smooth + 1].max() for i in range(len(s))])
        s = np.convolve(np.pad(big, smooth, mode="edge"), k, mode="valid")
    return c, s * 1.05


#: the playback's frames x width x height at most (both panels): what its frames
#: cost to render and encode; 600 frames of two 1024 x 768 panels fit
MAX_PLAYBACK_PIXELS = 1.0e9


def check_playback(size, n: int, where="[review] playback") -> None:
    """StvizError naming the limit when `n` frames of two `size` panels are too many."""
    w, h = (int(size[0]) * 2 + GAP, int(size[1]))
    cost = float(n) * w * h
    if cost > MAX_PLAYBACK_PIXELS:
        raise StvizError(f"{where}: {n} frames of {w}x{h} (two {size[0]}x{size[1]} panels) are "
                         f"{cost / 1e6:,.0f} megapixels, over the limit of "
                         f"{MAX_PLAYBACK_PIXELS / 1e6:,.0f} megapixels (frames x width x height); "
                         f"fewer frames or a smaller playback size")


class Frames:
    """The playback's frames, rendered one at a time as they are iterated (once):
    len() is their number; nothing is held but the frame being encoded."""

    def __init__(self, n, make):
        self.n, self._make = n, make

    def __len__(self):
        return self.n

    def __iter__(self):
        return self._make()


def playback(result, size, n: int = 30, trail: float = 3.0, max_seconds: float = 12.0):
    """A plan-view playback of the source (left) and the final edit (right):
    (Frames: n frames of (h, 2w + GAP, 3) uint8 rendered as they are iterated,
    milliseconds per frame, speed-up over real time): real time, or faster so
    the whole plays within `max_seconds`.  The camera follows the crowd of
    both (a window smoothed over a few frames), so discs stay visible on large
    grounds.  Discs have radius threshold / 2, so two overlap exactly when
    they are closer than the scene's threshold.  At most MAX_PLAYBACK_PIXELS
    (StvizError before anything is drawn)."""
    check_playback(size, n)
    from solver.graph import MotionGraph
    from solver.metrics import same_frames
    from solver.scene.replay import positions_at
    from stviz.spacetime import DrawOptions, SpaceTimeBuilder
    scene = result.scene
    src, fin = result.composed.motion(), result.motion
    k = max(1, int(np.ceil(max(src.n_frames, fin.n_frames) / (4 * n))))
    gs = MotionGraph(src, sample_every=k)
    if same_frames(src, fin):
        ge, ze = gs, positions_at(gs, fin)
    else:
        ge = MotionGraph(fin, sample_every=k)
        ze = ge.pos
    t1 = max(float(gs.times[-1]), float(ge.times[-1]))
    times = np.linspace(0.0, t1, n)
    w, h = size
    cs, ss = _windows([src, fin], times, w / h)
    r = scene.threshold / 2
    opts = DrawOptions(show="both", edges=False, planes=False, legend=False, axes=False,
                       body_radius=r, trail=trail, fade=False)
    both = np.r_[gs.pos, ze]

    def frames():
        panels = []
        try:
            for g, z, label in ((gs, gs.pos, "source"), (ge, ze, "edited")):
                pl = _plotter(size, role=label)
                panels.append((pl, label))
                pl.render_window.SetMultiSamples(PLAY_MSAA)      # measured: 25 ms a frame against 29 at 8
                b = SpaceTimeBuilder(pl, g, z, scene.obstacles, opts.copy(), original=g.pos, extent=both)
                b.camera("plan")
                pl.renderer.GetActiveCamera().SetWindowCenter(0.0, 0.0)   # it follows the crowd
                panels[-1] = (pl, label, b, _Label(pl, b.actors["time_label"]))
            for t, c, s in zip(times, cs, ss):
                shots = []
                for pl, label, b, text in panels:
                    cam = pl.renderer.GetActiveCamera()
                    b.set_time_continuous(float(t))
                    zt = b.z_of(b.time)
                    dist = cam.GetDistance()
                    cam.SetFocalPoint(c[0], c[1], zt)
                    cam.SetPosition(c[0], c[1], zt + dist)
                    cam.SetParallelScale(float(s))
                    pl.renderer.ResetCameraClippingRange()
                    text.set(f"{label}   t = {t:.1f} s")
                    pl.render()
                    shots.append(np.asarray(pl.screenshot(return_img=True)))
                yield _join(*shots)
        finally:
            for p in panels:
                _release(p[0], p[2] if len(p) > 2 else None)

    step = t1 / max(n - 1, 1)
    ms = int(round(1000 * min(step, max_seconds / n)))
    return Frames(n, frames), max(ms, 40), (step * 1000 / max(ms, 40))


#: a playback whose frames take at most this many bytes is encoded from memory
IN_MEMORY_BYTES = 64 * 2**20


def in_memory(frames, size) -> bool:
    """:func:`webp` encodes these playback frames (of two `size` panels) from memory."""
    w, h = int(size[0]), int(size[1])
    return len(frames) * h * (2 * w + GAP) * 3 <= IN_MEMORY_BYTES


def _chain(first, rest):
    yield first
    yield from rest


def webp(frames, ms: int) -> bytes:
    """Animated WebP (looping) of uint8 frames (any iterable, e.g. Frames).  Up to
    IN_MEMORY_BYTES of frames (a known number of them) are held and encoded at
    once; a longer playback has each frame appended to a temporary multi-page
    TIFF on disk as it comes, which Pillow then encodes page by page (only the
    encoded frames are held).  Both give the same bytes."""
    import tempfile
    from pathlib import Path

    from PIL import Image, TiffImagePlugin
    n = len(frames) if hasattr(frames, "__len__") else None
    it = iter(frames)
    first = next(it, None)
    if first is None:
        raise StvizError("a playback needs at least one frame")
    if n is not None and n * first[..., :3].nbytes <= IN_MEMORY_BYTES:
        # a small playback: the frames held as images and encoded at once (the
        # same WebP as through the TIFF below, without writing and reading it)
        ims = [Image.fromarray(np.ascontiguousarray(f[..., :3])) for f in _chain(first, it)]
        buf = io.BytesIO()
        ims[0].save(buf, format="WEBP", save_all=True, append_images=ims[1:], duration=ms, loop=0,
                    quality=75, method=2)
        return buf.getvalue()
    frames = _chain(first, it)
    with tempfile.TemporaryDirectory(prefix="stviz-review-") as tmp:
        pages = Path(tmp) / "frames.tif"
        count = 0
        with TiffImagePlugin.AppendingTiffWriter(str(pages), new=True) as tf:
            for f in frames:
                Image.fromarray(np.ascontiguousarray(f[..., :3])).save(tf, format="TIFF",
                                                                      compression="tiff_lzw")
                tf.newFrame()
                count += 1
        if not count:
            raise StvizError("a playback needs at least one frame")
        buf = io.BytesIO()
        with Image.open(pages) as im:
            im.save(buf, format="WEBP", save_all=True, duration=ms, loop=0, quality=75, method=2)
        return buf.getvalue()


def png(img) -> bytes:
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def tight(fig) -> None:
    """``fig.tight_layout()``'s layout, to the pixel, without its lasting mark: the
    figure keeps no layout engine, so ``savefig`` draws it once (after
    ``tight_layout`` it draws it twice, the first time only to run an engine
    that does nothing)."""
    from matplotlib.layout_engine import TightLayoutEngine
    TightLayoutEngine().execute(fig)


def plot(series_o, series_e, fps_o, fps_e, threshold, plane_times=(), width_px=1200) -> bytes:
    """Mean speed and closest pair over time, source against edit (PNG bytes)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    dpi = 100
    fig, ax = plt.subplots(1, 2, figsize=(width_px / dpi, 3.4), dpi=dpi)
    t_o = np.arange(len(series_o["speed"])) / fps_o
    t_e = np.arange(len(series_e["speed"])) / fps_e
    for a in ax:
        for t in plane_times if len(plane_times) <= 80 else ():
            a.axvline(t, color="0.9", lw=0.6, zorder=0)
    ax[0].plot(t_o, series_o["speed"], color="tab:blue", lw=1.2, label="source")
    ax[0].plot(t_e, series_e["speed"], color="k", lw=1.0, label="edited")
    ax[0].set_xlabel("time (s)")
    ax[0].set_ylabel("mean speed (m/s)")
    ax[0].set_title("mean speed of the individuals present (grey: graph planes)", fontsize=9)
    ax[0].legend(fontsize=8)
    ax[1].plot(t_o, series_o["clearance"], color="tab:blue", lw=1.2, label="source")
    ax[1].plot(t_e, series_e["clearance"], color="k", lw=1.0, label="edited")
    ax[1].axhline(threshold, color="tab:red", lw=0.8, ls="--", label=f"threshold {threshold:g} m")
    ax[1].set_xlabel("time (s)")
    ax[1].set_ylabel("closest pair (m)")
    ax[1].set_title("distance between the two closest individuals", fontsize=9)
    ax[1].legend(fontsize=8)
    tight(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()
