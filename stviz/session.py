"""An editing session: SCENE (+ window, sampling, edits file) -> graph and editor.

Shared by `stviz view` and `stviz shot`, so both draw the same edited graph.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from solver.editor import Editor
from solver.errors import StvizError
from solver.graph import MotionGraph

from .edits import apply_edits, edits_document, read_edits, save_edits
from .load import load_scene, parse_window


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


def default_edits_path(scene_path) -> Path:
    """Where edits of SCENE go when no --edits is given: SCENE's name + .edits.json,
    in the current directory (never beside, let alone over, the source data)."""
    return Path.cwd() / f"{Path(scene_path).stem}.edits.json"


def open_session(scene, fps=None, window=None, sample_every=None, edits=None,
                 load_edits=True, alpha=1.0, beta=1.0) -> Session:
    """Load SCENE, cut `window` ('START:STOP'), build the graph and the editor and
    replay the edits file `edits` if it exists (its window and sampling are used
    unless given here; a mismatch is an error).  The editor is solved once, so
    its factorization is ready for the first drag."""
    scene = Path(scene)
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
                        help="trajectory file: CSV frame,agent,x,y (needs --fps) or ETH/UCY .txt")
    parser.add_argument("--fps", type=float, default=None,
                        help="frames per second of the file's frame indices (ETH/UCY default 2.5)")
    parser.add_argument("--window", metavar="START:STOP", default=None,
                        help="only frames START..STOP-1 (frame indices, or seconds as '12.5s')")
    parser.add_argument("--sample-every", type=int, default=None, metavar="K",
                        help="frames between graph planes (default: one plane per second)")
    parser.add_argument("--edits", metavar="FILE", default=None,
                        help="edits file (JSON): applied when it exists; view saves to it")
    parser.add_argument("--time-scale", type=float, default=None, metavar="S",
                        help="height of one second along the time axis (default: the stack is "
                             "as tall as the ground is wide)")
    parser.add_argument("--colour", "--color", dest="colour", default="individual",
                        choices=("individual", "group"), help="colour vertices by individual or group")
