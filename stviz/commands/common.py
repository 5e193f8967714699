"""What several commands share: SCENE and how to read it, progress lines."""
from __future__ import annotations

import sys


def add_scene_arguments(parser, drawing=True) -> None:
    """SCENE and the options that say how to read and sample a trajectory file."""
    parser.add_argument("scene", metavar="SCENE",
                        help="scene file (.toml: clips, obstacles, options, composition, constraints, "
                             "postprocess), or a trajectory file: CSV frame,agent,x,y (needs --fps), "
                             "ETH/UCY .txt (2.5 fps unless --fps), JuPedSim .sqlite")
    parser.add_argument("--fps", type=float, default=None,
                        help="frames per second of a trajectory file's frame indices (trajectory files only)")
    parser.add_argument("--window", metavar="START:STOP", default=None,
                        help="only frames START..STOP-1 (frame indices, or seconds as '12.5s'; "
                             "trajectory files only)")
    parser.add_argument("--sample-every", type=int, default=None, metavar="K",
                        help="frames between graph planes (default: one plane per second; "
                             "trajectory files only)")
    parser.add_argument("--edits", metavar="FILE", default=None,
                        help="an older stviz edits file (JSON) of a trajectory file, converted once")
    if drawing:
        parser.add_argument("--time-scale", type=float, default=None, metavar="S",
                            help="height of one second along the time axis (default: the stack is "
                                 "as tall as the ground is wide)")
        parser.add_argument("--colour", "--color", dest="colour", default="individual",
                            choices=("individual", "group", "clip"),
                            help="colour by individual, by group (connected piece) or by clip")
    parser.add_argument("-v", "--verbose", action="store_true", help="the solver's progress lines too")


def open_from_args(args, save_as=None):
    """The Session of SCENE as the arguments say."""
    from stviz.session import Session
    ses = Session.open(args.scene, fps=args.fps, window=args.window, sample_every=args.sample_every,
                       edits=args.edits, save_as=save_as)
    for m in ses.messages:
        say(f"stviz: {m}")
    return ses


def say(line: str) -> None:
    sys.stderr.write(line + "\n")
    sys.stderr.flush()
