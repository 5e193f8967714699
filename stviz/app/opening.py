"""Opening a scene for a session (no VTK, no numerics): a TOML scene file, or a
trajectory file as a one-clip scene, continuing the scene its work was
saved to (./NAME.scene.toml, NAME.scene.toml beside it, or recorded saves:
stviz.paths); an older edits file ``NAME.edits.json`` is read once and converted."""
from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

from solver.errors import StvizError
from solver.io import check_readable
from solver.motion import Motion
from solver.scene.schema import CONSTRAINT_OPS, check_constraint
from solver.scene.schema import Scene
from solver.scene.document import load_scene, read_text, scene_for_file
from solver.validate import show

def is_scene_file(path) -> bool:
    """True for a TOML scene file (by its suffix)."""
    return Path(path).suffix.lower() == ".toml"


_BOUND = re.compile(r"\s*(?:(\d+(?:\.\d*)?)\s*(s?))?\s*")


def parse_window(text: str, motion: Motion) -> tuple[int, int]:
    """'START:STOP' -> row indices [start, stop) of `motion`.

    Bounds are frame indices (rows of the motion, after the reader divided
    frame numbers by their stride) or seconds with an 's' suffix ('12.5s');
    either may be left out ('100:', ':40s')."""
    where = motion.source or "motion"
    parts = str(text).split(":")
    if len(parts) != 2:
        raise StvizError(f"--window must be START:STOP, got {show(text)}")
    bounds = []
    for part, default in zip(parts, (0, motion.n_frames)):
        m = _BOUND.fullmatch(part)
        if not m:
            raise StvizError(f"--window {show(text)}: {show(part.strip())} is neither a frame index "
                             f"nor seconds like '12.5s'")
        num, unit = m.groups()
        if num is not None and len(num) > 30:
            raise StvizError(f"--window: {len(num)}-digit bound {num[:12]}...: beyond any "
                             f"clip ({motion.n_frames} frames, {motion.n_frames / motion.fps:.1f} s)")
        if num is None:
            bounds.append(default)
        elif unit == "s":
            bounds.append(int(round(float(num) * motion.fps)))
        elif "." in num:
            raise StvizError(f"--window {show(text)}: frame index {num!r} must be an integer "
                             f"(write seconds as '{num}s')")
        else:
            bounds.append(int(num))
    start, stop = bounds
    if not 0 <= start < stop <= motion.n_frames:
        raise StvizError(f"{where}: --window {show(text)} gives frames [{start}, {stop}), outside "
                         f"0..{motion.n_frames} ({motion.n_frames / motion.fps:.1f} s at "
                         f"{motion.fps:g} fps)")
    return start, stop


def scene_name(source) -> str:
    """NAME.scene.toml: the file name of a trajectory file's saved scene."""
    return f"{Path(source).name.split('.')[0] or 'scene'}.scene.toml"


def check_save_as(save_as, scene) -> Path:
    """--save-as checked like every output (solver.io.files.check_target): a .toml
    name in a folder that can be written, never an input but the scene file
    `scene` itself (a view may save a scene into the file it opened)."""
    from solver.io.files import check_target
    toml = is_scene_file(scene)
    return check_target(save_as, (".toml",), replacing=scene if toml else None, probe=True,
                        what="scene file", inputs=() if toml else (scene,))


def default_scene_path(source) -> Path:
    """Where a trajectory file's scene is saved: ./NAME.scene.toml in the current
    directory (never beside, let alone over, the source data)."""
    return Path.cwd() / scene_name(source)


def saved_scenes(source) -> list[Path]:
    """The scenes saved for the trajectory file `source` (one-clip
    scenes whose clip is that file), in the order they are looked for:
    ./NAME.scene.toml, NAME.scene.toml beside the source, then the other scenes
    it was saved to (stviz.paths' record, newest first)."""
    from solver.io.files import same_file
    from stviz.paths import recorded_scenes
    source = Path(source)
    out = []
    for cand in (default_scene_path(source), source.parent / scene_name(source),
                 *recorded_scenes(source)):
        if _is_file(cand) and not any(same_file(cand, o) for o in out) and _continues(cand, source):
            out.append(cand)
    return out


def open_scene(path, fps=None, window=None, sample_every=None, edits=None, save_as=None,
               format=None, outputs=()) -> tuple:
    """Open SCENE: a TOML scene file, or a trajectory file (with `fps`, `window`
    'START:STOP', `sample_every`; an older edits file, `edits`, converted).

    A trajectory file's saved scene is continued when there is one
    (:func:`saved_scenes`: ./NAME.scene.toml, else NAME.scene.toml beside the
    source); the messages say which, and name scenes saved elsewhere that are
    not applied (recorded saves in other folders, or any saved scene when
    --window, --sample-every, --edits or --save-as start a new one).

    `outputs`: files the caller will write, checked (solver.io.files.
    check_target) once every input is read and before anything is solved.
    Returns Session's keyword arguments (scene, save_path, messages, source, chosen)."""
    p = Path(path)
    if save_as is not None:           # the view's output: checked like every -o, up front
        check_save_as(save_as, p)
    if is_scene_file(p):
        given = [n for n, v in (("--fps", fps), ("--window", window),
                                ("--sample-every", sample_every), ("--edits", edits)) if v is not None]
        if given:
            raise StvizError(f"{p}: {', '.join(given)} cannot be used with a TOML scene file "
                             f"(the scene sets its sources' fps, window and sampling, and its "
                             f"holds its own constraints)")
        scene = load_scene(p)
        _check_outputs(outputs)
        n = len(scene.operations)
        msg = [f"replayed {n} entries (compose, constraints, post) of {p}"] if n else []
        return dict(scene=scene, save_path=save_as, messages=msg)
    check_readable(p, "trajectory file")
    target = Path(save_as) if save_as is not None else default_scene_path(p)
    found = saved_scenes(p)
    new = [n for n, v in (("--window", window), ("--sample-every", sample_every),
                          ("--edits", edits), ("--save-as", save_as)) if v is not None]
    here = [c for c in (default_scene_path(p), p.parent / scene_name(p)) if c in found]
    if found and not new and here:
        scene = load_scene(here[0])
        _check_outputs(outputs)
        others = [f for f in found if f != here[0]]
        msgs = [f"continuing the scene saved in {here[0]}"]
        if others:
            msgs.append(f"scenes of {p.name} are saved in {len(others)} other place(s), not "
                        f"applied: {', '.join(map(str, others))} (give one as SCENE to use it)")
        return dict(scene=scene, save_path=here[0], messages=msgs, source=p)
    msgs = []
    if found:
        why = f" ({', '.join(new)} given: a new scene)" if new else ""
        msgs.append(f"scenes of {p.name} saved in {', '.join(map(str, found))} are not "
                    f"applied{why}; give the scene file as SCENE to apply them")
    from solver.io import read_motion
    from solver.validate import check_fps
    if fps is not None:
        fps = check_fps(fps, f"{p}: fps")
    # the file is read once, by the scene; a window needs the motion's frames first
    motion = read_motion(p, fps=fps, format=format) if window is not None else None
    win = parse_window(window, motion) if window is not None else None
    old = None
    legacy = Path(edits) if edits is not None else Path.cwd() / f"{p.stem}.edits.json"
    if _exists(legacy) and legacy.suffix == ".json":
        old = _read_edits_json(legacy)
        if win is None and old.get("window"):
            win = tuple(old["window"])
        if sample_every is None and old.get("sample_every"):
            sample_every = old["sample_every"]
    elif edits is not None:
        raise StvizError(f"{legacy}: no such edits file")
    scene = scene_for_file(p, fps=motion.fps if motion is not None else fps, window=win,
                           sample_every=sample_every, format=format)
    _check_outputs(outputs)
    if old is not None:
        scene = _convert(scene, old, legacy)
        msgs.append(f"converted {len(scene.constraints)} constraints of the older edits file "
                    f"{legacy}; saving writes {target}")
    return dict(scene=scene, save_path=target, messages=msgs, source=p,
                chosen=save_as is not None)


def _check_outputs(outputs) -> None:
    """Every file the command will write, now that every input is registered."""
    from solver.io.files import check_target
    for o in outputs:
        if o is not None:
            check_target(o)


def _is_file(path: Path) -> bool:
    """path.is_file(), False where the name cannot exist (too long, a file as a folder)."""
    try:
        return path.is_file()
    except OSError:
        return False


def _exists(path: Path) -> bool:
    """path.exists(), False where the name cannot exist (too long, a file as a folder)."""
    try:
        return path.exists()
    except OSError:
        return False


def _continues(scene_path: Path, source: Path) -> bool:
    """The scene at scene_path is a one-clip scene of `source`."""
    try:
        import tomllib
        doc = tomllib.loads(scene_path.read_text("utf-8"))
        clips = doc.get("clips", [])
        if len(clips) != 1:
            return False
        src = Path(clips[0]["source"])
        src = src if src.is_absolute() else scene_path.parent / src
        return src.resolve() == source.resolve()
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _read_edits_json(path: Path) -> dict:
    """An older edits file (stviz-edits version 1), checked."""
    text = read_text(path, "edits file")
    try:
        doc = json.loads(text)
    except RecursionError:
        raise StvizError(f"{path}: not an edits file (JSON nested too deeply)") from None
    except ValueError as e:       # invalid JSON, or an integer of more than 4300 digits
        raise StvizError(f"{path}: not an edits file (invalid JSON: {str(e)[:200]})") from None
    if not isinstance(doc, dict) or doc.get("format") != "stviz-edits" or doc.get("version") != 1:
        raise StvizError(f"{path}: not an edits file of stviz (format \"stviz-edits\", version 1)")
    if not isinstance(doc.get("edits", []), list):
        raise StvizError(f"{path}: \"edits\" must be a list")
    win = doc.get("window")
    if win is not None and not (isinstance(win, list) and len(win) == 2 and all(isinstance(v, int) for v in win)):
        raise StvizError(f"{path}: \"window\" must be [start, stop] or null, got {win!r}")
    se = doc.get("sample_every")
    if se is not None and not (isinstance(se, int) and se >= 1):
        raise StvizError(f"{path}: \"sample_every\" must be an integer >= 1, got {se!r}")
    return doc


def _convert(scene: Scene, old: dict, where: Path) -> Scene:
    """An older edits file's constraints and edge adjustments as scene entries."""
    entries = []
    for k, e in enumerate(old.get("edits", [])):
        if not isinstance(e, dict) or e.get("op") not in CONSTRAINT_OPS:
            raise StvizError(f"{where}: entry {k + 1} of \"edits\": cannot convert {e!r}")
        entries.append({kk: v for kk, v in e.items()})
    for k, e in enumerate(entries):
        check_constraint(e, f"{where}: edit {k + 1}")
    adj = old.get("adjustments") or {}
    graph = dict(scene.graph)
    for key in ("prune_factor", "removed_edges", "added_edges"):
        if adj.get(key):
            graph[key] = adj[key]
    solver = {k: old[k] for k in ("alpha", "beta") if old.get(k) is not None}
    return replace(scene, constraints=entries, graph=graph, solver={**scene.solver, **solver})


class Opening:
    """How a Session is made (part of stviz.app.session.Session): on a motion in
    memory, or from a scene or trajectory file."""

    @classmethod
    def for_motion(cls, motion: Motion, name="motion", sample_every=None, obstacles=(),
                   solver=None, threshold=0.5) -> "Session":
        """A session on a motion in memory (no file: save() needs a path)."""
        from solver.clip import Clip
        from solver.post.obstacles import as_obstacles
        scene = Scene(None, None, name, [Clip(motion, name)], as_obstacles(obstacles), {},
                      dict(solver or {}), sample_every=sample_every, threshold=threshold)
        return cls(scene)

    @classmethod
    def open(cls, path, fps=None, window=None, sample_every=None, edits=None, save_as=None,
             format=None, outputs=(), clamp=False) -> "Session":
        """Open SCENE, a TOML scene or a trajectory file, as stviz.app.opening.open_scene
        says (`clamp`: pins and drags outside the walkable area moved inside, said in
        `messages`, instead of refused)."""
        kw = open_scene(path, fps=fps, window=window, sample_every=sample_every,
                        edits=edits, save_as=save_as, format=format, outputs=outputs)
        kw["scene"].clamp = bool(clamp)
        ses = cls(**kw)
        ses.messages += ses.stage.notes
        return ses
