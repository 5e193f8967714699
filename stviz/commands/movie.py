"""`stviz movie SCENE -o out.mp4`: a plan-view playback, or a turn around the stack."""
from __future__ import annotations

from .common import add_scene_arguments, check_out, judge_post, number, open_from_args, progress_bar, wrote


def register(sub):
    p = sub.add_parser("movie", help="render a plan-view playback (or a turn around the space-time "
                                     "stack) to .mp4, .gif or .webp",
                       description="Render SCENE's result off-screen, frame by frame: 'plan' plays the "
                                   "crowd back from above (discs at body radius, trails, obstacles, "
                                   "pins and drags); 'turn' circles the space-time stack. .mp4 needs "
                                   "the movie extra (imageio-ffmpeg); .gif and .webp need nothing more. "
                                   "--time-scale and --colour draw as in the window. A movie is "
                                   "at most 14400 frames, and frames x width x height at most "
                                   "6000 megapixels for .mp4, 1500 for .webp, 250 for .gif.")
    add_scene_arguments(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT", help=".mp4, .gif or .webp")
    p.add_argument("--mode", choices=("plan", "turn"), default="plan")
    p.add_argument("--rate", type=number(positive=True, hi=240), default=24.0, help="movie frames per second (default 24)")
    p.add_argument("--speed", type=number(positive=True, hi=240), default=1.0, help="scene seconds per movie second (default 1)")
    p.add_argument("--duration", type=number(positive=True, hi=3600), default=None, help="movie length in seconds (overrides --speed)")
    p.add_argument("--size", default="960x720", metavar="WxH")
    p.set_defaults(func=run)


def run(args) -> int:
    from stviz.movie import check_movie, even_size, write_movie
    from stviz.shot import parse_size

    size = parse_size(args.size)
    check_out(args.output, what="movie", args=args)       # before anything is read
    check_movie(args.output, args.mode, args.rate, args.speed, args.duration)
    ses = open_from_args(args, outputs=[args.output])
    if ses.post and ses.stale:
        ses.run_postprocess()
    judge_post(ses, args.scene)           # drawn as it is, with a warning when unresolved
    with progress_bar(f"movie {wrote(args.output)}") as bar:
        out = write_movie(ses, args.output, mode=args.mode, fps=args.rate, speed=args.speed,
                          duration=args.duration, size=size, progress=bar,
                          time_scale=args.time_scale, colour=args.colour)
    w, h = even_size(size)
    print(f"wrote {wrote(out)} ({args.mode}, {w}x{h} at {args.rate:g} frames per second)")
    return 0
