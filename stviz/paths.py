"""Where things live: the bundled scenes (the repository's scenes/ folder), and
the record of where each trajectory file's scene was saved.

A trajectory file's scene (its compose, constraints and post) is saved as ./NAME.scene.toml of the folder the
session ran in (stviz.session); opening the file from another folder would not
find them.  So each save is recorded, per source file, in the state folder
(``$STVIZ_STATE_DIR``, else ``$XDG_STATE_HOME/stviz``, else
``~/.local/state/stviz``; ``STVIZ_STATE_DIR=`` set empty keeps no record):
opening the source anywhere else can then say where its scene is instead of
writing an unedited result without a word.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from solver.errors import StvizError

SCENES = Path(__file__).resolve().parents[1] / "scenes"
#: Scenes remembered per source file (the newest kept).
MAX_RECORDED = 20


def bundled(name: str) -> Path:
    p = SCENES / name
    if not p.exists():
        raise StvizError(f"bundled scene file {p} is missing (install from a checkout: pip install -e .)")
    return p


def state_dir() -> Path | None:
    """The folder of stviz's records (None: STVIZ_STATE_DIR is set empty, keep none)."""
    if "STVIZ_STATE_DIR" in os.environ:
        d = os.environ["STVIZ_STATE_DIR"]
        return Path(d) if d else None
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local", "state")
    return Path(base) / "stviz"


def _record(source) -> Path | None:
    d = state_dir()
    if d is None:
        return None
    key = hashlib.sha256(os.fsencode(os.path.realpath(source))).hexdigest()[:32]
    return d / "saved-scenes" / f"{key}.json"


def _read(record: Path) -> list[str]:
    try:
        doc = json.loads(record.read_text("utf-8"))
        scenes = doc["scenes"]
        return [s for s in scenes if isinstance(s, str)] if isinstance(scenes, list) else []
    except (OSError, ValueError, KeyError, TypeError):
        return []


def recorded_scenes(source) -> list[Path]:
    """Scene files that the work on `source` was saved to (newest first), as
    recorded; the caller checks that they still exist and continue `source`."""
    record = _record(source)
    return [Path(s) for s in _read(record)] if record is not None else []


def remember_scene(source, scene) -> bool:
    """Record that the work on `source` was saved to `scene`; False when no record
    could be written (no state folder, or it cannot be written: saving itself
    does not depend on it)."""
    from solver.io import atomic_write_text
    record = _record(source)
    if record is None:
        return False
    scene = os.path.realpath(scene)
    scenes = [scene] + [s for s in _read(record) if s != scene]
    doc = {"source": os.path.realpath(source), "scenes": scenes[:MAX_RECORDED]}
    try:
        record.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(record, json.dumps(doc, indent=1) + "\n")
    except (OSError, StvizError):
        return False
    return True
