"""Movies of a scene (`stviz movie`): the plan view played back (discs at body
radius moving through time, with trails, obstacles, pins and drags), or a turn
around the space-time stack.  Frames are rendered off-screen by the same
builder as the window and shots, one at a time, and streamed to the encoder:
.mp4 through imageio-ffmpeg (the `movie` extra); .gif or .webp through a
temporary multi-page TIFF on disk, which Pillow encodes page by page (a
WebP keeps only its encoded frames; a GIF its palette frames, a byte a
pixel).  What a movie may
cost is capped before the first frame: MAX_FRAMES frames, and frames x
width x height at most MAX_PIXELS[format].
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from solver.errors import Cancelled, StvizError
from solver.io import atomic_path

MODES = ("plan", "turn")
SUFFIXES = (".mp4", ".gif", ".webp")
MAX_FRAMES = 14400                   # 10 minutes at 24 frames per second
#: frames x width x height at most, per format (what rendering them costs in time; a
#: GIF also holds every frame until it is written, a byte a pixel)
MAX_PIXELS = {".mp4": 6e9, ".webp": 1.5e9, ".gif": 2.5e8}


def check_cost(out, n, w, h) -> None:
    """StvizError naming the limit when `n` frames of w x h are too many to make."""
    suffix = Path(out).suffix.lower()
    if n > MAX_FRAMES:
        raise StvizError(f"{out}: {n} frames is over the limit of {MAX_FRAMES} frames (10 minutes at "
                         f"24 per second); lower --rate or --duration, or raise --speed")
    cost = float(n) * w * h
    if cost > MAX_PIXELS[suffix]:
        raise StvizError(f"{out}: {n} frames of {w}x{h} are {cost / 1e6:,.0f} megapixels, over the "
                         f"{suffix} limit of {MAX_PIXELS[suffix] / 1e6:,.0f} megapixels (frames x width "
                         f"x height); lower --rate, --duration or --size, or raise --speed"
                         + ("; or write .mp4" if suffix != ".mp4" else ""))


def frame_times(graph, fps: float, speed: float = 1.0, duration: float | None = None):
    """Scene times of the movie's frames: the scene's span at `speed` x real time
    (or squeezed into `duration` seconds of movie)."""
    t0, t1 = float(graph.times[0]), float(graph.times[-1])
    span = max(t1 - t0, 1e-9)
    length = duration if duration is not None else span / speed
    n = max(2, int(round(length * fps)) + 1)
    return np.linspace(t0, t1, n)


def check_movie(out, mode="plan", fps=24.0, speed=1.0, duration=None) -> None:
    """What write_movie refuses, checked without reading or drawing anything: the
    mode, the suffix (and .mp4's encoder), the rate, speed and duration."""
    out = Path(out)
    if mode not in MODES:
        raise StvizError(f"movie mode must be one of {', '.join(MODES)}, got {mode!r}")
    if out.suffix.lower() not in SUFFIXES:
        raise StvizError(f"{out}: a movie is {', '.join(SUFFIXES)}; name the output so")
    for name, v in (("--rate", fps), ("--speed", speed)):
        if not (np.isfinite(v) and 0 < v <= 240):
            raise StvizError(f"{name} must be in (0, 240], got {v:g}")
    if duration is not None and not (np.isfinite(duration) and 0 < duration <= 3600):
        raise StvizError(f"--duration must be in (0, 3600] seconds, got {duration:g}")
    if out.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise StvizError(f"{out}: .mp4 needs imageio-ffmpeg (pip install -e \".[movie]\"); "
                             f"or write .gif") from None
    if duration is not None:             # the frame count is known before the scene is read
        n = max(2, int(round(duration * fps)) + 1)
        if n > MAX_FRAMES:
            check_cost(out, n, 2, 2)


def even_size(size) -> tuple[int, int]:
    """The size a movie is written at: each side rounded down to even (the encoder's rule)."""
    return int(size[0]) // 2 * 2, int(size[1]) // 2 * 2


def write_movie(session, out, mode="plan", fps=24.0, speed=1.0, duration=None, size=(960, 720),
                progress=None, time_scale=None, colour="individual") -> Path:
    """Render `session`'s scene (its constraints solved and postprocess run, its
    pins and drags marked) to `out`.  time_scale, colour: as the window's
    (stviz.spacetime.DrawOptions).  progress(k, n) after each frame; returning
    False cancels (nothing written).  Returns the path."""
    import pyvista as pv

    from .backend import check_backend
    from .spacetime import DrawOptions, SpaceTimeBuilder

    out = Path(out)
    check_movie(out, mode, fps, speed, duration)
    times = frame_times(session.graph, fps, speed, duration)
    w, h = even_size(size)
    check_cost(out, len(times), w, h)
    opts = DrawOptions(body_radius=session.scene.threshold / 2, time=float(times[0]),
                       time_scale=time_scale, colour=colour)
    check_backend()
    if session.post and session.stale:
        session.run_postprocess()
    g = session.graph
    z = session.post_positions()
    z = session.positions if z is None else z
    pl = pv.Plotter(off_screen=True, window_size=[w, h])
    try:
        b = SpaceTimeBuilder(pl, g, z, session.obstacles, opts,
                             original=session.original_positions(), clips=session.clip_of)
        b.set_markers(pinned=session.pinned(), dragged=session.dragged())
        b.camera("plan" if mode == "plan" else "iso")
        cam = pl.renderer.GetActiveCamera()
        step = 360.0 / len(times)

        def frames():
            for k, t in enumerate(times):
                b.set_time_continuous(float(t))
                if mode == "plan":
                    b.camera("plan")
                elif k:
                    cam.Azimuth(step)
                pl.render()
                yield np.ascontiguousarray(np.asarray(pl.screenshot(return_img=True))[..., :3])
                if progress is not None and progress(k + 1, len(times)) is False:
                    raise Cancelled(f"{out}: movie cancelled; nothing written")

        with atomic_path(out) as tmp:
            _write(tmp, out.suffix.lower(), fps, frames())
    finally:
        pl.close()
    return out


def _write(path, suffix, fps, frames) -> None:
    """Encode the frames (an iterator of (h, w, 3) uint8) as they come, one in
    memory at a time: .mp4 to ffmpeg's pipe; .gif / .webp appended to a
    temporary multi-page TIFF on disk (Pillow's appending writer, LZW), which
    Pillow then reads page by page into the encoder (a GIF keeps its palette
    frames, a byte a pixel; a WebP only its encoded frames)."""
    if suffix == ".mp4":
        import imageio_ffmpeg
        ff = None
        try:
            for img in frames:
                if ff is None:
                    h, w = img.shape[:2]
                    ff = imageio_ffmpeg.write_frames(str(path), (w, h), fps=fps, codec="libx264",
                                                     pix_fmt_out="yuv420p", quality=7,
                                                     macro_block_size=2)
                    ff.send(None)
                ff.send(img)
        finally:
            if ff is not None:
                ff.close()
        return
    import tempfile

    from PIL import Image, TiffImagePlugin
    with tempfile.TemporaryDirectory(prefix="stviz-movie-") as tmp:
        pages = Path(tmp) / "frames.tif"
        n = 0
        with TiffImagePlugin.AppendingTiffWriter(str(pages), new=True) as tf:
            for img in frames:
                Image.fromarray(img).save(tf, format="TIFF", compression="tiff_lzw")
                tf.newFrame()
                n += 1
        if not n:
            return
        with Image.open(pages) as im:
            im.save(path, format="GIF" if suffix == ".gif" else "WEBP", save_all=True,
                    duration=int(round(1000 / fps)), loop=0)
