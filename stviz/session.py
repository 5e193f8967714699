"""The editing session's old address: the code is in stviz.app (session, opening,
undo, jobs); the README's API names `stviz.session.Session`."""
from stviz.app.opening import (check_save_as, default_scene_path, is_scene_file,  # noqa: F401
                               parse_window, saved_scenes, scene_name)
from stviz.app.session import Session, open_session  # noqa: F401

__all__ = ["Session", "open_session", "check_save_as", "default_scene_path", "is_scene_file",
           "parse_window", "saved_scenes", "scene_name"]
