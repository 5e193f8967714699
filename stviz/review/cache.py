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

import functools
import hashlib
import json
import os
import time
from pathlib import Path

RECORD = "review-scene.json"
#: bumped when the record's layout changes
LAYOUT = 1
#: a record larger than this is not read (the scene runs again)
MAX_RECORD = 64 * 2**20


@functools.lru_cache(maxsize=None)
def version() -> str:
    try:
        from importlib.metadata import version as v
        return v("stviz")
    except Exception:                          # pragma: no cover - not installed
        return "unknown"


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


#: digests this process took, by the file's identity and change stamps (device,
#: inode, size, modification and change times in ns): a review of many copies
#: of a scene hashes its sources once
_DIGESTS: dict = {}
#: nanoseconds a file must be unchanged before its digest is kept
RACY_NS = 2_000_000_000


def file_sha(path) -> str | None:
    """SHA-256 of a regular file's bytes; None for anything else (missing, a
    folder, a FIFO or device that would block or never end).  A file this
    process hashed before and that has not changed since (the same inode,
    size, mtime and ctime, the last change over RACY_NS ago) is not read again."""
    import stat
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            return None
        stamp = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
        if stamp in _DIGESTS:
            return _DIGESTS[stamp]
        with open(path, "rb") as f:
            digest = hashlib.file_digest(f, "sha256").hexdigest()
        # a file changed in the last RACY_NS may change again within one tick of the
        # file system's clock and keep its stamps: its digest is not kept
        if time.time_ns() - max(st.st_mtime_ns, st.st_ctime_ns) > RACY_NS:
            if len(_DIGESTS) > 100_000:
                _DIGESTS.clear()
            _DIGESTS[stamp] = digest
        return digest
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
