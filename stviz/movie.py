"""Movies of a scene (`stviz movie`): the plan view played back (discs at body
radius moving through time, with trails, obstacles, pins and drags), or a turn
around the space-time stack.  Frames are rendered off-screen by the same
builder as the window and shots, and streamed to the encoder: .mp4 through
imageio-ffmpeg (the `movie` extra), .gif or .webp through Pillow.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from solver.errors import Cancelled, StvizError
from solver.io import atomic_path

MODES = ("plan", "turn")
SUFFIXES = (".mp4", ".gif", ".webp")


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


def write_movie(session, out, mode="plan", fps=24.0, speed=1.0, duration=None, size=(960, 720),
                progress=None) -> Path:
    """Render `session`'s scene (its constraints solved and postprocess run) to
    `out`.  progress(k, n) after each frame; returning False cancels (nothing
    written).  Returns the path."""
    import pyvista as pv

    from .backend import check_backend
    from .spacetime import DrawOptions, SpaceTimeBuilder

    out = Path(out)
    check_movie(out, mode, fps, speed, duration)
    check_backend()
    if session.post and session.stale:
        session.run_postprocess()
    g = session.graph
    z = session.post_positions()
    z = session.editor.positions if z is None else z
    times = frame_times(g, fps, speed, duration)
    w, h = (int(size[0]) // 2 * 2, int(size[1]) // 2 * 2)      # even sizes for the encoder
    pl = pv.Plotter(off_screen=True, window_size=[w, h])
    try:
        opts = DrawOptions(body_radius=session.scene.threshold / 2, time=float(times[0]))
        b = SpaceTimeBuilder(pl, g, z, session.obstacles, opts,
                             original=session.original_positions(), clips=session.clip_of)
        b.camera("plan" if mode == "plan" else "iso")
        cam = pl.renderer.GetActiveCamera()
        step = 360.0 / len(times)
        with atomic_path(out) as tmp:
            writer = _writer(tmp, out.suffix.lower(), fps)
            try:
                for k, t in enumerate(times):
                    b.set_time_continuous(float(t))
                    if mode == "plan":
                        b.camera("plan")
                    elif k:
                        cam.Azimuth(step)
                    pl.render()
                    writer.add(np.asarray(pl.screenshot(return_img=True)))
                    if progress is not None and progress(k + 1, len(times)) is False:
                        raise Cancelled(f"{out}: movie cancelled; nothing written")
            finally:
                writer.close()
    finally:
        pl.close()
    return out


class _writer:
    """Streams frames: imageio-ffmpeg for .mp4, Pillow for .gif / .webp."""

    def __init__(self, path, suffix, fps):
        self.path, self.suffix, self.fps = path, suffix, fps
        self.frames = []
        self.ff = None
        if suffix == ".mp4":
            import imageio_ffmpeg
            self.ff = None
            self._gen = imageio_ffmpeg.write_frames
            self.ff_args = dict(fps=fps, codec="libx264", pix_fmt_out="yuv420p", quality=7,
                                macro_block_size=2)

    def add(self, img):
        if self.suffix == ".mp4":
            if self.ff is None:
                h, w = img.shape[:2]
                self.ff = self._gen(str(self.path), (w, h), **self.ff_args)
                self.ff.send(None)
            self.ff.send(np.ascontiguousarray(img[..., :3]))
        else:
            from PIL import Image
            self.frames.append(Image.fromarray(img[..., :3]))

    def close(self):
        if self.ff is not None:
            self.ff.close()
        elif self.frames:
            fmt = "GIF" if self.suffix == ".gif" else "WEBP"
            self.frames[0].save(self.path, format=fmt, save_all=True, append_images=self.frames[1:],
                                duration=int(round(1000 / self.fps)), loop=0)
