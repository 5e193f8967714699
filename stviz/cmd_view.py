"""`stviz view SCENE`: the interactive space-time editor."""
from __future__ import annotations

import sys
from pathlib import Path

from .session import add_scene_arguments, default_edits_path, open_session


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "view", help="edit a group motion interactively in 3D space-time",
        description="Open the space-time editor: drag vertices within their time plane, pin, "
                    "select, undo/redo; 's' saves the edits to their own file (the --edits FILE, "
                    "default SCENE-name.edits.json in the current directory, which is loaded "
                    "again next time). Press 'h' in the window for the keys. Needs a display.")
    add_scene_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from .shot import check_backend
    from .view import run_view

    check_backend(interactive=True)       # before the (slow) solver set-up
    edits = Path(args.edits) if args.edits else default_edits_path(args.scene)
    session = open_session(args.scene, fps=args.fps, window=args.window,
                           sample_every=args.sample_every, edits=edits)
    if session.loaded_edits:
        sys.stderr.write(f"stviz: applied {session.loaded_edits} edits from {edits}\n")
    return run_view(session, time_scale=args.time_scale, colour=args.colour)
