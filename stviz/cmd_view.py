"""`stviz view SCENE`: the interactive space-time editor."""
from __future__ import annotations

import sys
from pathlib import Path

from .scene_session import is_scene_file
from .session import add_scene_arguments, default_edits_path, open_session


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "view", help="edit a group motion interactively in 3D space-time",
        description="Open the space-time editor: drag vertices within their time plane, pin, "
                    "select, undo/redo. On a TOML scene file the edits join the scene's edit "
                    "list and also split, merge, duplicate, move and stitch clips and run the "
                    "collision pass or the postprocess; 's' saves the scene (into the file "
                    "itself, or --save-as PATH; its source trajectory files are never written). "
                    "On a trajectory file 's' saves the edits to their own file (the --edits "
                    "FILE, default SCENE-name.edits.json in the current directory, which is "
                    "loaded again next time). Press 'h' in the window for the keys. Needs a "
                    "display.")
    add_scene_arguments(p)
    p.add_argument("--save-as", metavar="PATH", default=None,
                   help="TOML scene files: save the edited scene here instead of into SCENE")
    p.set_defaults(func=run)


def run(args) -> int:
    from .shot import check_backend
    from .view import run_view

    check_backend(interactive=True)       # before the (slow) solver set-up
    if is_scene_file(args.scene):
        session = open_session(args.scene, fps=args.fps, window=args.window,
                               sample_every=args.sample_every, edits=args.edits,
                               save_as=args.save_as)
        if session.loaded_edits:
            sys.stderr.write(f"stviz: replayed {session.loaded_edits} edits of {args.scene}; "
                             f"'s' saves to {session.save_path}\n")
    else:
        edits = Path(args.edits) if args.edits else default_edits_path(args.scene)
        session = open_session(args.scene, fps=args.fps, window=args.window,
                               sample_every=args.sample_every, edits=edits, save_as=args.save_as)
        if session.loaded_edits:
            sys.stderr.write(f"stviz: applied {session.loaded_edits} edits from {edits}\n")
    return run_view(session, time_scale=args.time_scale, colour=args.colour)
