"""The edits file: the user's constraints and edge adjustments, beside (never
over) the source data.

A JSON object::

    {"format": "stviz-edits", "version": 1,
     "scene": "scenes/data/crowds_zara01.txt", "fps": 2.5,
     "window": [0, 400] or null, "sample_every": 2, "alpha": 1.0, "beta": 1.0,
     "edits": [{"op": "pin", "agent": 7, "sample": 0, "at": [x, y]}, ...],
     "adjustments": {"prune_factor": null, "removed_edges": [...], "added_edges": [...]}}

``edits`` is Editor.edits(), ``adjustments`` MotionGraph.adjustments(); the
window and sampling are stored because samples number the graph's planes.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

from solver.errors import StvizError
from solver.io import atomic_write_text, check_readable

FORMAT = "stviz-edits"
VERSION = 1


def edits_document(editor, scene_path, window) -> dict:
    g = editor.graph
    return {
        "format": FORMAT, "version": VERSION,
        "scene": str(scene_path), "fps": g.motion.fps,
        "window": list(window) if window is not None else None,
        "sample_every": g.sample_every, "alpha": editor.alpha, "beta": editor.beta,
        "edits": editor.edits(),
        "adjustments": g.adjustments(),
    }


def save_edits(path, document: dict, source=None) -> Path:
    """Write `document` to `path` atomically; refuse to write over `source`."""
    path = Path(path)
    if source is not None and _same_file(path, source):
        raise StvizError(f"{path}: refusing to write edits over the source data; "
                         f"choose another file with --edits")
    return atomic_write_text(path, json.dumps(document, indent=1) + "\n", replacing=path)


def read_edits(path) -> dict:
    """Read and check an edits file (StvizError naming the file on any problem)."""
    path = check_readable(path, "edits file")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as e:
        raise StvizError(f"{path}: cannot read edits: {e.strerror or e}") from e
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise StvizError(f"{path}: not an edits file (invalid JSON: {e})") from e
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise StvizError(f"{path}: not an edits file (no \"format\": \"{FORMAT}\")")
    if doc.get("version") != VERSION:
        raise StvizError(f"{path}: edits version {doc.get('version')!r} not supported (need {VERSION})")
    edits = doc.get("edits", [])
    if not isinstance(edits, list) or not all(isinstance(e, dict) and "op" in e for e in edits):
        raise StvizError(f"{path}: \"edits\" must be a list of objects with an \"op\"")
    adj = doc.get("adjustments") or {}
    if not isinstance(adj, dict):
        raise StvizError(f"{path}: \"adjustments\" must be an object")
    win = doc.get("window")
    if win is not None and not (isinstance(win, list) and len(win) == 2 and all(isinstance(v, int) for v in win)):
        raise StvizError(f"{path}: \"window\" must be [start, stop] or null, got {win!r}")
    se = doc.get("sample_every")
    if se is not None and not (isinstance(se, int) and se >= 1):
        raise StvizError(f"{path}: \"sample_every\" must be an integer >= 1, got {se!r}")
    for key in ("alpha", "beta", "fps"):
        v = doc.get(key)
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise StvizError(f"{path}: \"{key}\" must be a number >= 0, got {v!r}")
    doc["_path"] = str(path)
    return doc


def apply_edits(editor, doc: dict) -> int:
    """Replay a document's edge adjustments and constraints on `editor` (and its
    graph); return the number of constraints applied."""
    where = doc.get("_path", "edits")
    g = editor.graph
    adj = doc.get("adjustments") or {}
    try:
        if adj.get("prune_factor") is not None:
            g.prune(float(adj["prune_factor"]))
        for a, b, s in adj.get("removed_edges", []):
            g.remove_edge(a, b, s)
        for a, b, s in adj.get("added_edges", []):
            g.add_edge(a, b, s)
    except (StvizError, TypeError, ValueError) as e:
        raise StvizError(f"{where}: edge adjustments: {e}") from e
    for k, e in enumerate(doc.get("edits", [])):
        op = e.get("op")
        try:
            if op in ("pin", "drag"):
                getattr(editor, op)(e["agent"], e["sample"], e["at"])
            elif op == "velocity":
                editor.constrain_velocity(e["agent"], e["sample"], e["velocity"])
            elif op == "relative":
                editor.constrain_relative(e["agent"], e["other"], e["sample"], e.get("offset"))
            elif op == "line":
                editor.constrain_line(e["agent"], e["sample"], e["point"], e["direction"])
            elif op == "linear":
                terms = [(a, s, complex(*c)) for a, s, c in e["terms"]]
                editor.constrain_linear(terms, complex(*e["rhs"]), real=bool(e.get("real")))
            else:
                raise StvizError(f"unknown or non-replayable op {op!r}")
        except KeyError as missing:
            raise StvizError(f"{where}: edit {k + 1} ({op}): missing {missing}") from None
        except (StvizError, TypeError, ValueError) as err:
            raise StvizError(f"{where}: edit {k + 1} ({op}): {err}") from err
    return len(doc.get("edits", []))


def _same_file(a, b) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return Path(a).resolve() == Path(b).resolve()
