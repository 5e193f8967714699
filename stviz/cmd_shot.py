"""`stviz shot SCENE -o out.png`: an off-screen image of the space-time scene."""
from __future__ import annotations

import argparse
from pathlib import Path

from solver.errors import StvizError

from .scene import PRESETS, SHOW, SceneOptions
from .scene_session import is_scene_file
from .session import add_scene_arguments, open_session


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "shot", help="render the space-time scene to a PNG, off-screen",
        description="Render SCENE to a PNG without a display (VTK off-screen through EGL or "
                    "OSMesa): a TOML scene file replayed with its edit list, or a trajectory "
                    "file with its edits if --edits is given.")
    add_scene_arguments(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT.png", help="PNG file to write")
    p.add_argument("--preset", choices=PRESETS, default="iso",
                   help="camera: iso, top, side, or slice (one time plane from above)")
    p.add_argument("--size", default="800x600", metavar="WxH", help="image size in pixels")
    p.add_argument("--show", choices=SHOW, default="both", help="which trajectories to draw")
    p.add_argument("--edges", action=argparse.BooleanOptionalAction, default=True,
                   help="draw formation and motion edges")
    p.add_argument("--planes", action=argparse.BooleanOptionalAction, default=True,
                   help="draw the time plane outlines")
    p.add_argument("--time", type=float, default=None, metavar="SECONDS",
                   help="highlighted time plane (and the slice preset's plane); default the middle")
    p.add_argument("--transparent", action="store_true", help="transparent background")
    p.set_defaults(func=run)


def run(args) -> int:
    from .shot import parse_size, shot

    size = parse_size(args.size)
    if args.edits and not is_scene_file(args.scene) and not Path(args.edits).exists():
        raise StvizError(f"{args.edits}: no such edits file")
    session = open_session(args.scene, fps=args.fps, window=args.window,
                           sample_every=args.sample_every, edits=args.edits)
    options = SceneOptions(time_scale=args.time_scale, show=args.show, edges=args.edges,
                           planes=args.planes, colour=args.colour, time=args.time)
    shot(session, args.output, preset=args.preset, size=size, options=options,
         transparent=args.transparent)
    return 0
