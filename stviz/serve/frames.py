"""The drag's frames, drawn and encoded by the page itself (the full frame on
release is trame-vtk's).

A drag moves the crowd, not the axes, the legend, the labels or the original
trajectories, so those are drawn once per drag (and again if the size or the
camera changes) into kept layers, and each move draws only what moves:

* `under`: the still 3D parts (axes, original trajectories), shown wherever
  the move's frame is bare background;
* `over`: the still 2D parts (legend, labels), laid over the move's frame.

Drag frames are reduced quality, so depth between a still part and a moving
one is not kept: the crowd is always in front of the axes and the original
trajectories, the labels always in front of the crowd.

`jpeg` encodes a frame at once on the caller's thread (Pillow), so the page
never waits for trame-vtk's encoder thread."""
from __future__ import annotations

import asyncio
import io
import time

import numpy as np

from .layout import INTERACTIVE_QUALITY


def grab(render_window) -> np.ndarray:
    """The window's last rendered image, rows top-down, one uint32 per pixel
    (RGBA bytes) of shape (h, w)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkRenderingCore import vtkWindowToImageFilter
    f = vtkWindowToImageFilter()
    f.SetInput(render_window)
    f.SetInputBufferTypeToRGBA()
    f.ReadFrontBufferOff()
    f.ShouldRerenderOff()
    f.Update()
    im = f.GetOutput()
    w, h, _ = im.GetDimensions()
    rgba = vtk_to_numpy(im.GetPointData().GetScalars()).reshape(h, w, 4)[::-1]
    return np.ascontiguousarray(rgba).view(np.uint32)[..., 0]


def rgb(pixels: np.ndarray) -> np.ndarray:
    """grab()'s pixels as (h, w, 3) uint8."""
    return pixels[..., None].view(np.uint8)[..., :3]


def jpeg(pixels: np.ndarray, quality: int) -> bytes:
    """grab()'s pixels (or (h, w, 3) uint8) as JPEG bytes."""
    from PIL import Image
    if pixels.ndim == 2:
        # read as RGBX: the JPEG encoder takes it as it is (the same bytes as an
        # RGB copy would give, without making one)
        im = Image.frombuffer("RGBX", pixels.shape[::-1], np.ascontiguousarray(pixels), "raw", "RGBX", 0, 1)
    else:
        im = Image.fromarray(np.ascontiguousarray(pixels))
    out = io.BytesIO()
    im.save(out, "JPEG", quality=int(min(max(quality, 1), 95)))
    return out.getvalue()


class DragFrames:
    """Frames of `render_window` during a drag.  `still()` returns the props that
    a drag does not change, as (under, over): lists of VTK props (hidden ones
    are skipped).  `frame()` renders one drag frame and returns its pixels
    (grab()'s); the still props stay hidden between frames (showing one again
    makes VTK rebuild it, e.g. the axes' labels) until `reset()` (the drag's
    end), which shows them again and forgets the kept layers."""

    def __init__(self, render_window, still):
        self.rw = render_window
        self.still = still
        self.key = None
        self.layers = None          # (empty, under, over, over mask)
        self.hidden = []            # the still props hidden for the drag
        self.sizes = []             # (property, point size) changed for the drag
        self.frames = 0

    def reset(self):
        for p in self.hidden:
            p.SetVisibility(True)
        for prop, size in self.sizes:
            prop.SetPointSize(size)
        self.hidden, self.sizes = [], []
        self.key, self.layers = None, None

    def _props(self):
        out = []
        for ren in self.rw.GetRenderers():
            out.extend(ren.GetViewProps())
        return out

    def _key(self):
        cams = []                   # its parameters (a render resets the clipping range)
        for ren in self.rw.GetRenderers():
            c = ren.GetActiveCamera()
            cams.append((c.GetPosition(), c.GetFocalPoint(), c.GetViewUp(), c.GetViewAngle(),
                         c.GetParallelScale(), c.GetParallelProjection()))
        return (tuple(self.rw.GetSize()), tuple(cams))

    def _draw(self, shown, props):
        """The window rendered with only `shown` of `props` visible; its pixels."""
        vis = [p.GetVisibility() for p in props]
        ids = {id(p) for p in shown}
        try:
            for p in props:
                p.SetVisibility(bool(id(p) in ids))
            self.rw.Render()
            return grab(self.rw)
        finally:
            for p, on in zip(props, vis):
                p.SetVisibility(on)

    def _build(self, scale):
        under, over = self.still()
        under = [p for p in under if p is not None and p.GetVisibility()]
        over = [p for p in over if p is not None and p.GetVisibility()]
        props = self._props()
        empty = self._draw([], props)
        below = self._draw(under, props) if under else empty
        above = self._draw(over, props) if over else empty
        self.layers = (empty, below, above, above != empty)
        self.hidden = under + over
        for p in self.hidden:
            p.SetVisibility(False)
        if scale != 1:
            # a smaller frame shown enlarged: points as large on the page as in the full frame
            for ren in self.rw.GetRenderers():
                for a in ren.GetActors():
                    prop = a.GetProperty()
                    self.sizes.append((prop, prop.GetPointSize()))
                    prop.SetPointSize(max(1.0, prop.GetPointSize() * scale))
        self.key = (self._key(), scale)

    def frame(self, scale: float = 1.0) -> np.ndarray:
        """A drag frame; `scale`: the frame's size over the full frame's."""
        if self.layers is None or (self._key(), scale) != self.key:
            self.reset()
            self._build(scale)
        self.rw.Render()
        moving = grab(self.rw)
        self.frames += 1
        empty, below, above, mask = self.layers
        if moving.shape != empty.shape:              # the window changed size meanwhile
            self.reset()
            return moving
        out = np.where(moving == empty, below, moving)
        np.copyto(out, above, where=mask)
        return out


#: at most this long for trame-vtk's JPEG of a frame
ENCODE_WAIT_S = 0.5


class Delivery:
    """The page's frames to the tabs through trame-vtk's image delivery (a part of
    stviz.serve.page.Page: its plotter, view, frames and server)."""

    def _delivery(self):
        """trame-vtk's image delivery protocol (vtkWebPublishImageDelivery), or None."""
        if getattr(self, "_images", None) is None:
            from trame_vtk.modules.vtk.protocols.publish_image_delivery import vtkWebPublishImageDelivery
            root = self.server.protocol
            links = root.getLinkProtocols() if hasattr(root, "getLinkProtocols") else []
            self._images = next((p for p in links if isinstance(p, vtkWebPublishImageDelivery)), None)
        return self._images

    def _push_now(self) -> bool:
        """The new frame to the page now: rendered, encoded (trame-vtk encodes in a
        thread and would send it on a later animation tick, or half a second
        later) and published at once.  False when trame-vtk does not track the
        view yet (no tab has shown it)."""
        d = self._delivery()
        rw = self.plotter.render_window
        if d is None:
            return False
        vid = str(d.get_global_id(rw))
        if vid not in d.tracking_views:
            return False
        self._own_gestures(d)
        rw.GetInteractor().EnableRenderOff()      # no second render of the same frame by VTK's
        d.app.InvalidateCache(rw)                 # interactor after the event (trame-vtk's own push does this)
        track = d.tracking_views[vid]
        if self._gesture() and "originalSize" in track:
            self._push_drag_frame(d, vid, track)
            return True
        self.frames.reset()
        if "originalSize" in track:
            # render and start the encoding without publishing: trame-vtk's push_render
            # would first send the previous frame's image (the encoder's latest
            # output) and the new one only on a later call
            ratio = track.get("ratio", 1)
            ask = {"view": vid, "mtime": track["mtime"], "quality": track["quality"],
                   "size": [int(s * ratio + 0.5) for s in track["originalSize"]]}
            end = time.perf_counter() + ENCODE_WAIT_S
            while d.still_render(ask)["stale"] and time.perf_counter() < end:   # encoding
                time.sleep(0.002)
        before = track["mtime"]
        d.push_render(vid, ignore_animation=True)
        end = time.perf_counter() + ENCODE_WAIT_S
        while track["mtime"] == before and time.perf_counter() < end:   # not sent yet
            time.sleep(0.003)
            d.push_render(vid, ignore_animation=True)
        self._hold()
        return True

    def _push_drag_frame(self, d, vid, track):
        """A drag move's frame: drawn at the drag's size (stviz.serve.frames: only
        what moves is rendered), encoded at the drag's quality here, and published
        as trame-vtk publishes its own."""
        t = time.perf_counter()
        rw = self.plotter.render_window
        ratio = track.get("ratio", 1)
        size = [int(s * ratio + 0.5) for s in track["originalSize"]]
        if list(rw.GetSize()[:2]) != size and min(size) > 10:
            rw.SetSize(*size)
        pixels = self.frames.frame(ratio)
        data = jpeg(pixels, track.get("quality", INTERACTIVE_QUALITY))
        h, w = pixels.shape[:2]
        d.publish("viewport.image.push.subscription",
                  {"image": d.addAttachment(data), "format": "jpeg", "id": vid, "global_id": vid,
                   "size": [w, h], "memsize": len(data), "mtime": track["mtime"], "stale": False,
                   "localTime": 0, "workTime": round(1000 * (time.perf_counter() - t))})
        self._hold()

    def _hold(self):
        """This event's frame is sent (or a later one will be): trame-vtk's own push
        after the mouse event is skipped until the loop runs again."""
        if not self._sent:
            self._sent = True
            asyncio.get_event_loop().call_soon(self._unsent)

    _sent = False                  # this handler has sent its frame

    def _unsent(self):
        self._sent = False

    def _own_gestures(self, d):
        """trame-vtk re-renders and re-sends the view ~30 times a second while a mouse
        button is down (its animation, for VTK's own camera gestures); a press on a
        vertex or a box selection sends its frames itself (_push_now), so the
        animation would only send each frame twice: it runs for camera turns only."""
        if getattr(d, "_stviz_own", False):
            return
        start, push, view = d.start_view_animation, d.push_render, self.view

        def start_unless_ours(view_id="-1"):
            if view._press is None and view._box is None:
                start(view_id)

        def push_unless_sent(v_id, *args, **kw):
            # the mouse event's own push after its handler (trame-vtk's UpdateEvent):
            # the handler has sent this frame already; rendering it again costs a frame
            if self._sent and not args and not kw:
                return
            self.frames.reset()           # trame-vtk renders this one: the still parts shown
            push(v_id, *args, **kw)
        d.start_view_animation = start_unless_ours
        d.push_render = push_unless_sent
        d._stviz_own = True
