"""`stviz shot SCENE -o out.png`: an off-screen image of the space-time scene."""
from __future__ import annotations

import argparse

from .common import add_scene_arguments, check_out, judge_post, number, open_from_args, wrote


def register(subparsers) -> None:
    from stviz.choices import PRESETS, SHOW
    p = subparsers.add_parser(
        "shot", help="render the space-time scene to a PNG, off-screen",
        description="Render SCENE to a PNG without a display (VTK off-screen through EGL or "
                    "OSMesa): a TOML scene replayed with its compose, constraints and post, "
                    "or a trajectory file "
                    "(with its saved scene, if there is one).")
    add_scene_arguments(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT.png", help="PNG file to write")
    p.add_argument("--preset", choices=PRESETS, default="iso",
                   help="camera: iso, top, side, slice (one time plane from above) or plan "
                        "(the crowd at one moment: discs at body size)")
    p.add_argument("--size", default="800x600", metavar="WxH", help="image size in pixels")
    p.add_argument("--show", choices=SHOW, default="both", help="which trajectories to draw")
    p.add_argument("--edges", action=argparse.BooleanOptionalAction, default=True,
                   help="draw formation and motion edges")
    p.add_argument("--planes", action=argparse.BooleanOptionalAction, default=True,
                   help="draw the time plane outlines")
    p.add_argument("--time", type=number(), default=None, metavar="SECONDS",
                   help="highlighted time plane (and the slice and plan presets' moment); "
                        "default the middle")
    p.add_argument("--transparent", action="store_true", help="transparent background")
    p.set_defaults(func=run)


def run(args) -> int:
    from stviz.shot import check_time, parse_size, shot
    from stviz.spacetime import DrawOptions

    size = parse_size(args.size)
    check_out(args.output, (".png",), what="shot", args=args)        # before anything is read
    session = open_from_args(args, outputs=[args.output])
    if session.post and session.stale:
        session.run_postprocess()
    judge_post(session, args.scene)           # drawn as it is, with a warning when unresolved
    check_time(args.time, session.graph)
    options = DrawOptions(time_scale=args.time_scale, show=args.show, edges=args.edges,
                          planes=args.planes, colour=args.colour, time=args.time)
    out = shot(session, args.output, preset=args.preset, size=size, options=options,
               transparent=args.transparent)
    print(f"wrote {wrote(out)} ({size[0]}x{size[1]}, {args.preset} view of {session.graph.N} individuals, "
          f"{session.graph.T} planes)")
    return 0
