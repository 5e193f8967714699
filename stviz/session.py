"""An editing session: SCENE -> graph and editor.

SCENE is a trajectory file (+ window, sampling and a JSON edits file: Session)
or a TOML scene file (its edit list replayed and extended: SceneSession, see
stviz/scene_session.py).  Shared by `stviz view` and `stviz shot`, so both
draw the same edited graph.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from solver.editor import Editor
from solver.errors import StvizError
from solver.graph import MotionGraph

from .edits import apply_edits, edits_document, read_edits, save_edits
from .load import load_scene, parse_window
from .scene_session import is_scene_file, open_scene_session


@dataclass
class Session:
    scene_path: Path
    motion: object          # the (windowed) Motion the graph is built from
    graph: MotionGraph
    editor: Editor
    obstacles: list
    window: tuple | None    # (start, stop) rows of the file's motion, or None
    edits_path: Path | None  # where save() writes
    loaded_edits: int = 0

    def document(self) -> dict:
        return edits_document(self.editor, self.scene_path, self.window)

    def save(self, path=None) -> Path:
        path = Path(path or self.edits_path or default_edits_path(self.scene_path))
        return save_edits(path, self.document(), source=self.scene_path)

    def original_positions(self):
        """Positions of the original (blue) tubes: the graph's own (None)."""
        return None


def default_edits_path(scene_path) -> Path:
    """Where edits of SCENE go when no --edits is given: SCENE's name + .edits.json,
    in the current directory (never beside, let alone over, the source data)."""
    return Path.cwd() / f"{Path(scene_path).stem}.edits.json"


def open_session(scene, fps=None, window=None, sample_every=None, edits=None,
                 load_edits=True, alpha=1.0, beta=1.0, save_as=None):
    """Load SCENE, cut `window` ('START:STOP'), build the graph and the editor and
    replay the edits file `edits` if it exists (its window and sampling are used
    unless given here; a mismatch is an error).  The editor is solved once, so
    its factorization is ready for the first drag.

    A TOML scene file (SCENE.toml) gives a stviz.scene_session.SceneSession
    instead: the file says how to read, cut and sample its sources and holds
    the edits, so `fps`, `window`, `sample_every` and `edits` are refused;
    `save_as` is where its save() writes (default: the scene file)."""
    scene = Path(scene)
    if is_scene_file(scene):
        given = [name for name, v in (("--fps", fps), ("--window", window),
                                      ("--sample-every", sample_every), ("--edits", edits))
                 if v is not None]
        if given:
            raise StvizError(f"{scene}: {', '.join(given)} cannot be used with a TOML scene file "
                             f"(the scene sets its sources' fps, window and sampling, and its "
                             f"edit list is where edits are saved)")
        return open_scene_session(scene, save_as=save_as)
    if save_as is not None:
        raise StvizError("--save-as is for TOML scene files; trajectory files save their edits "
                         "with --edits FILE")
    data = load_scene(scene, fps=fps)
    motion = data.motion
    doc = data.edits
    edits_path = Path(edits) if edits is not None else None
    if load_edits and edits_path is not None and edits_path.exists():
        doc = read_edits(edits_path)
    elif load_edits and edits_path is not None and not edits_path.parent.exists():
        raise StvizError(f"{edits_path}: directory {edits_path.parent} does not exist")
    win = parse_window(window, motion) if window is not None else None
    if doc is not None:
        where = doc.get("_path", "edits")
        saved_win = tuple(doc["window"]) if doc.get("window") else None
        if window is None:
            win = saved_win
        elif win != saved_win:
            raise StvizError(f"{where}: edits were made on window {_fmt_win(saved_win)}, not "
                             f"{_fmt_win(win)}; drop --window or use another edits file")
        saved_se = doc.get("sample_every")
        if sample_every is None:
            sample_every = saved_se
        elif saved_se is not None and int(sample_every) != saved_se:
            raise StvizError(f"{where}: edits were made with --sample-every {saved_se}, not "
                             f"{sample_every}; drop --sample-every or use another edits file")
        if doc.get("fps") is not None and abs(doc["fps"] - motion.fps) > 1e-9 * motion.fps:
            raise StvizError(f"{where}: edits were made at {doc['fps']:g} fps, the scene is read "
                             f"at {motion.fps:g} fps")
        alpha = doc.get("alpha", alpha)
        beta = doc.get("beta", beta)
    if win is not None:
        motion = motion.window(*win)
    graph = MotionGraph(motion, sample_every=sample_every)
    editor = Editor(graph, alpha=alpha, beta=beta)
    n = apply_edits(editor, doc) if doc is not None else 0
    editor.solve()
    return Session(scene, motion, graph, editor, list(data.obstacles), win, edits_path, n)


def _fmt_win(w):
    return "none" if w is None else f"{w[0]}:{w[1]}"


def add_scene_arguments(parser) -> None:
    """SCENE and the options that say how to read and sample it (view and shot)."""
    parser.add_argument("scene", metavar="SCENE",
                        help="scene file (.toml: clips, obstacles, options and the edit list), "
                             "or a trajectory file: CSV frame,agent,x,y (needs --fps) or ETH/UCY .txt")
    parser.add_argument("--fps", type=float, default=None,
                        help="frames per second of the file's frame indices (ETH/UCY default 2.5; "
                             "trajectory files only)")
    parser.add_argument("--window", metavar="START:STOP", default=None,
                        help="only frames START..STOP-1 (frame indices, or seconds as '12.5s'; "
                             "trajectory files only)")
    parser.add_argument("--sample-every", type=int, default=None, metavar="K",
                        help="frames between graph planes (default: one plane per second; "
                             "trajectory files only)")
    parser.add_argument("--edits", metavar="FILE", default=None,
                        help="edits file (JSON) of a trajectory file: applied when it exists; "
                             "view saves to it (a TOML scene keeps its edits itself)")
    parser.add_argument("--time-scale", type=float, default=None, metavar="S",
                        help="height of one second along the time axis (default: the stack is "
                             "as tall as the ground is wide)")
    parser.add_argument("--colour", "--color", dest="colour", default="individual",
                        choices=("individual", "group"), help="colour vertices by individual or group")
