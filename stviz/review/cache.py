"""A review's record of each finished scene, so a review run again reruns only
what changed (issue 22).

Each scene folder of a review's output holds ``review-scene.json``, written
(atomically) after the scene's pictures: the scene's input key, the source
files it read, the SHA-256 of each picture and the scene's report row.  A
scene is reused when

* its key is unchanged: the bytes of the scene file and of every source file
  it read, the review entry (its overrides), the review's head (sizes,
  frames), the review's rules (stviz/review/checks.py) and the stviz version;
* and every picture it wrote is still there with the bytes it wrote.

Anything else (a missing or unreadable record, a changed byte) runs the scene
again.  Reading a record runs nothing: a review with nothing changed costs
hashing its inputs and outputs.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

RECORD = "review-scene.json"
#: bumped when the record's layout changes
LAYOUT = 1
#: a record larger than this is not read (the scene runs again)
MAX_RECORD = 64 * 2**20


def version() -> str:
    try:
        from importlib.metadata import version as v
        return v("stviz")
    except Exception:                          # pragma: no cover - not installed
        return "unknown"


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def file_sha(path) -> str | None:
    """SHA-256 of a regular file's bytes; None for anything else (missing, a
    folder, a FIFO or device that would block or never end)."""
    import stat
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return None
        with open(path, "rb") as f:
            return hashlib.file_digest(f, "sha256").hexdigest()
    except OSError:
        return None


def _rules() -> str:
    return file_sha(Path(__file__).with_name("checks.py")) or ""


def key(entry, head, sources) -> str | None:
    """The scene's input key (hex), or None when a file cannot be read.
    entry: the review entry (its file and overrides); head: (size, playback,
    frames) of the review; sources: the source files the scene reads."""
    parts = {"layout": LAYOUT, "version": version(), "rules": _rules(),
             "entry": {k: (str(Path(v).resolve()) if k == "file" else v) for k, v in entry.items()},
             "head": [list(head[0]), list(head[1]), int(head[2])],
             "scene_file": file_sha(entry["file"]),
             "sources": {str(s): file_sha(s) for s in sorted(map(str, sources))}}
    if parts["scene_file"] is None or None in parts["sources"].values():
        return None
    return _sha(json.dumps(parts, sort_keys=True, default=str).encode())


def record(key_, sources, row, files) -> str:
    """The record's text: key, sources, the pictures' hashes and the row (JSON that
    keeps NaN and infinity, as Python's json reads them back)."""
    return json.dumps({"layout": LAYOUT, "key": key_, "sources": sorted(map(str, sources)),
                       "files": {n: _sha(b) for n, b in sorted(files.items())}, "row": row},
                      indent=1, sort_keys=True) + "\n"


def reusable(folder: Path, entry, head):
    """The row recorded in `folder` when the scene can be reused, else None."""
    path = Path(folder) / RECORD
    try:
        if not path.is_file() or path.stat().st_size > MAX_RECORD:
            return None
        rec = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError):
        return None
    if not isinstance(rec, dict) or rec.get("layout") != LAYOUT or not isinstance(rec.get("row"), dict):
        return None
    k = key(entry, head, rec.get("sources") or [])
    if k is None or k != rec.get("key"):
        return None
    for name, sha in (rec.get("files") or {}).items():
        if Path(name).name != name or file_sha(Path(folder) / name) != sha:
            return None
    return rec["row"]
