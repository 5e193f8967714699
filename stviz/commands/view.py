"""`stviz view SCENE`: the interactive space-time editor."""
from __future__ import annotations

from .common import add_scene_arguments, open_from_args


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "view", help="edit a group motion interactively in 3D space-time",
        description="Open the space-time editor: drag vertices within their time plane, pin, "
                    "select, undo/redo, split, merge, duplicate, move and stitch clips, run the "
                    "postprocess. 's' saves the scene (a TOML scene into its own file or "
                    "--save-as PATH; a trajectory file as ./NAME.scene.toml, which opening the "
                    "file again continues). Source trajectory files are never written. Press "
                    "'h' in the window for the keys. Needs a display (xvfb-run for a virtual one).")
    add_scene_arguments(p)
    p.add_argument("--save-as", metavar="PATH", default=None,
                   help="save the edited scene here instead")
    p.add_argument("--trace", metavar="FILE", default=None,
                   help="log each mouse and key event and when its frame was rendered (JSON lines): "
                        "a new file, or appended to a previous trace; never over an input or "
                        "another file")
    p.add_argument("--clamp", action="store_true",
                   help="move pins and drags outside the walkable area (or nearer a wall than "
                        "the body radius, threshold / 2) to the nearest point inside, and say "
                        "which; without it such a point is an error naming individual and frame")
    p.set_defaults(func=run)


def run(args) -> int:
    from stviz.backend import check_backend
    from stviz.session import check_save_as
    from stviz.view import open_trace, run_view

    if args.save_as is not None:          # what the view writes: before anything (the trace once
        check_save_as(args.save_as, args.scene)       # more when the inputs are known)
    if args.trace is not None:
        open_trace(args.trace, check_only=True, inputs=(args.scene, args.edits, args.save_as))
    check_backend(interactive=True)       # before the (slow) solver set-up
    session = open_from_args(args, save_as=args.save_as, outputs=[args.trace] if args.trace else ())
    fh = open_trace(args.trace) if args.trace is not None else None      # before the window
    return run_view(session, time_scale=args.time_scale, colour=args.colour, trace=fh)
