"""Scripted scene reviews: run each scene of a review file, measure, judge
(stviz.review.checks), draw (stviz.review.render) and write report.html
(stviz.review.report) + metrics.json.

    from stviz.review import review_scene, run_review
    r = review_scene("scenes/fig3.toml", "out/")          # one scene: a report row
    r["passed"], [c["label"] for c in r["rules"] if not c["passed"]]
    doc = run_review("scenes/review.toml", "out/")        # doc["failed"]: scene names

A review file (TOML) lists the scenes:

    [review]
    name = "bundled scenes"
    size = [640, 480]                 # pixels of each space-time panel (a view is
                                      # source | edit side by side: 2 x 640 wide)
    playback = [480, 360]             # pixels of each plan-view playback panel
    frames = 30                       # playback frames (0: no playback)

    [[scenes]]
    file = "fig3.toml"                # relative to the review file, or absolute
    name = "..."                      # optional: the scene's name in the report
    views = ["iso"]                   # space-time camera presets (iso, top, side, slice)
    animation = true                  # the plan-view playback (default true)
    solver = { scale_compensation = false }   # optional overrides of [solver]
    edits = [ ... ]                   # optional: replaces the scene's compose, constraints
                                      #   and post (one list, as the older [[edits]])
    description = "..."               # optional overrides of the scene's [scene]
    figure = "Fig. 3b"                #   description, figure and claim
    claim = "..."

The numbers come from solver.metrics; this package only runs, judges, draws
and writes.
"""
from __future__ import annotations

import copy
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from solver.errors import StvizError
from solver.io import atomic_write_bytes, atomic_write_text, check_output_folder
from solver.io.files import check_target, writes_within

from . import checks, describe, render
from .report import report_html

# What runs and measures a scene (scipy, the solver) is imported where a scene
# runs: a review whose scenes are all reused reads records and writes the
# report, and starts in a fraction of the time.


REVIEW_KEYS = {"review", "scenes"}
HEAD_KEYS = {"name", "size", "playback", "frames", "output"}
ENTRY_KEYS = {"file", "views", "animation", "solver", "edits", "name", "description", "figure",
              "claim"}
VIEWS = ("iso", "top", "side", "slice", "plan")


def load_review(path) -> dict:
    from solver.scene.document import parse_toml, read_text
    path = Path(path)
    doc = parse_toml(read_text(path, "review file"), path, "review file")
    for k in doc:
        if k not in REVIEW_KEYS:
            raise StvizError(f"{path}: unknown key {k!r} (known: review, scenes)")
    head = doc.get("review", {})
    if not isinstance(head, dict):
        raise StvizError(f"{path}: [review] must be a table, got {type(head).__name__}")
    for k in head:
        if k not in HEAD_KEYS:
            raise StvizError(f"{path}: [review] unknown key {k!r}")
    name = head.get("name", path.stem)
    if not isinstance(name, str) or not name.strip():
        raise StvizError(f"{path}: [review] name must be a non-empty string, got {name!r}")
    entries = doc.get("scenes", [])
    if not isinstance(entries, list):
        raise StvizError(f"{path}: 'scenes' must be an array of tables ([[scenes]])")
    if not entries:
        raise StvizError(f"{path}: lists no [[scenes]]")
    for i, e in enumerate(entries):
        where = f"{path}: scenes[{i}]"
        if not isinstance(e, dict):
            raise StvizError(f"{where} must be a table, got {e!r}")
        for k in e:
            if k not in ENTRY_KEYS:
                raise StvizError(f"{where}: unknown key {k!r} (known: {', '.join(sorted(ENTRY_KEYS))})")
        if "file" not in e:
            raise StvizError(f"{where} needs 'file'")
        if not isinstance(e["file"], str) or not e["file"]:
            raise StvizError(f"{where}: file must be a path (a string), got {e['file']!r}")
        if "name" in e and (not isinstance(e["name"], str) or not e["name"].strip()):
            raise StvizError(f"{where}: name must be a non-empty string, got {e['name']!r}")
        views = e.get("views", ["iso"])
        if not isinstance(views, list) or not all(isinstance(v, str) for v in views):
            raise StvizError(f"{where}: views must be a list of names ({', '.join(VIEWS)}), got {views!r}")
        for v in views:
            if v not in VIEWS:
                raise StvizError(f"{where}: unknown view {v!r} (known: {', '.join(VIEWS)})")
        if "animation" in e and not isinstance(e["animation"], bool):
            raise StvizError(f"{where}: animation must be true or false, got {e['animation']!r}")
        if "solver" in e and not isinstance(e["solver"], dict):
            raise StvizError(f"{where}: solver must be a table of [solver] options, got {e['solver']!r}")
        for k in ("description", "figure", "claim"):
            if k in e and (not isinstance(e[k], str) or not e[k].strip()):
                raise StvizError(f"{where}: {k} must be a non-empty string, got {e[k]!r}")
        if "edits" in e and not isinstance(e["edits"], list):
            raise StvizError(f"{where}: 'edits' must be an array of entry tables, got {e['edits']!r}")
        f = Path(e["file"])
        e["file"] = f if f.is_absolute() else path.parent / f
    sizes = {}
    for key, default in (("size", [640, 480]), ("playback", [480, 360])):
        size = head.get(key, default)
        if not (isinstance(size, list) and len(size) == 2 and
                all(isinstance(s, int) and not isinstance(s, bool) and 8 <= s <= 4096 for s in size)):
            raise StvizError(f"{path}: [review] {key} must be [width, height] in pixels, got {size!r}")
        sizes[key] = tuple(size)
    frames = head.get("frames", 30)
    if not (isinstance(frames, int) and not isinstance(frames, bool) and 0 <= frames <= 600):
        raise StvizError(f"{path}: [review] frames must be a whole number 0..600, got {frames!r}")
    render.check_playback(sizes["playback"], frames, f"{path}: [review] playback")
    return {"name": name, "size": sizes["size"], "playback": sizes["playback"], "frames": frames,
            "entries": entries, "path": path}


def slug_of(name: str) -> str:
    """A folder name for a scene's files."""
    return "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in str(name)).strip("-") or "scene"


def folders(names) -> list[str]:
    """One distinct folder per scene: names whose slugs collide get -2, -3, ..."""
    out, taken = [], set()
    for n in names:
        base = slug_of(n)
        slug, k = base, 2
        while slug.lower() in taken:
            slug = f"{base}-{k}"
            k += 1
        taken.add(slug.lower())
        out.append(slug)
    return out


def scene_with(entry):
    """The scene of a review entry, with its overrides applied (validated like the file):
    solver = {...} updates [solver]; edits = [...] replaces the scene's compose,
    constraints and post (read as the older [[edits]] list);
    description / figure / claim replace the scene's."""
    from solver.scene.document import load_scene
    from solver.scene.schema import scene_from_doc, split_edits
    scene = load_scene(entry["file"])
    if "solver" in entry or "edits" in entry:
        doc = copy.deepcopy(scene.doc.unwrap()) if scene.doc is not None else {}
        if "solver" in entry:
            doc.setdefault("solver", {}).update(entry["solver"])
        if "edits" in entry:
            for k in ("edits", "compose", "constraints", "post"):
                doc.pop(k, None)
            doc.update(split_edits(entry["edits"], f"{entry['file']} (review override)"))
        scene = scene_from_doc(doc, Path(entry["file"]), styled=scene.doc)
    for k in ("description", "figure", "claim"):
        if k in entry:
            scene = copy.copy(scene)
            setattr(scene, k, entry[k])
    return scene




def _timings(result) -> dict:
    return {"total_s": result.seconds, "solve_s": [s.seconds for s in result.stages],
            "postprocess_s": [p["seconds"] for p in result.post]}


def _crowd(result, folder, out, computed=None):
    """The crowd section of one scene (issue 14's PedPy measures, stviz.review.crowd;
    None without PedPy), its images as paths relative to the report.  Its
    "record" goes to metrics["crowd"], the rest to report.crowd_section.
    computed: a callable giving the measures (stviz.review.crowd.compute)."""
    from .crowd import measures
    crowd = measures(result, folder, computed)
    if crowd is None:
        return None
    for im in crowd.get("images", []):
        im["path"] = (folder / im.pop("file")).relative_to(out).as_posix()
    return crowd


def review_scene(entry, out_dir, views=("iso",), size=(640, 480), playback=(480, 360), frames=30,
                 progress=None, folder=None, scene=None) -> dict:
    """Run one scene (a path or a review entry dict), judge it, write its pictures
    into out_dir/<folder>/ and return its report row: name, folder, file,
    scene, metrics, timings, rules, info, passed, words (what, changes, sources,
    figure, claim), views [{path, view}], playback {path, ...} or None, plot,
    crowd (the crowd section, or None); paths relative to out_dir.  Every
    file it writes resolves inside out_dir (solver.io.files.writes_within: a
    symbolic link in it leading out is refused, never followed).  scene: the
    entry's scene (scene_with(entry)) when the caller has it already."""
    with writes_within(out_dir):
        return _review_scene(entry, out_dir, views, size, playback, frames, progress, folder, scene)


def scene_files(entry, views=("iso",), frames=30) -> list[str]:
    """The files review_scene writes into a scene's folder."""
    names = [f"{v}.png" for v in entry.get("views", list(views))]
    if entry.get("animation", True) and frames:
        names.append("playback.webp")
    return names + ["crowd.png", "plot.png"]


#: run a scene's GIL-free work beside its drawing: the PedPy measures (GEOS) while
#: the space-time panels and the playback render, the playback's WebP encoding
#: while the plots draw.  The same files either way (only the order of the work
#: changes); stviz's --jobs workers turn it off (a worker per core already).
BESIDE = True


def _review_scene(entry, out_dir, views, size, playback, frames, progress, folder, scene=None) -> dict:
    from solver.scene import crowd_measures
    from solver.scene.measures import scene_metrics
    from solver.scene.replay import run_scene

    from .crowd import compute

    if not isinstance(entry, dict):
        entry = {"file": Path(entry), "views": list(views)}
    say = progress or (lambda m: None)
    scene = scene_with(entry) if scene is None else scene
    name = entry.get("name") or scene.name
    slug = folder or slug_of(name)
    say(f"{name}: running {len(scene.operations)} entries (compose, constraints, post)")
    result = run_scene(scene, progress=lambda m: say(f"{name}: {m}"))
    crowd_measures.available()                     # PedPy imported here, not in the thread
    from .parallel import Beside
    beside = Beside(BESIDE)
    try:
        measured = beside.run(compute, result)     # from here on, beside the rest
        metrics = scene_metrics(result)
        out = Path(out_dir)
        where = check_output_folder(out / slug, "scene's output folder")
        rules, info = checks.judge(metrics, scene)
        words = {"what": describe.what_it_is(scene),
                 "changes": describe.changes_in_words(scene, result.stage),
                 "sources": describe.sources(scene), "figure": scene.figure, "claim": scene.claim,
                 "scene_file": Path(entry["file"]).resolve()}
        t = time.perf_counter()
        shots, anim, plot, crowd = _draw(result, entry, views, size, playback, frames, where, out,
                                         beside, measured, lambda m: say(f"{name}: {m}"))
    finally:
        beside.close()
    if crowd is not None:
        metrics["crowd"] = crowd["record"]
        say(f"{name}: crowd measures")
    draw_s = time.perf_counter() - t
    timings = {**_timings(result), "drawing_s": draw_s}
    if crowd is not None:
        timings["crowd_s"] = crowd.get("seconds")
    return {"name": name, "folder": slug, "file": str(entry["file"]), "scene": scene,
            "metrics": metrics, "timings": timings, "rules": rules, "info": info,
            "passed": all(r["passed"] for r in rules), "words": words, "views": shots,
            "playback": anim, "plot": plot.relative_to(out).as_posix(), "crowd": crowd}


def _draw(result, entry, views, size, playback, frames, where, out, beside, measured, say):
    """A scene's pictures into `where`: (views, playback, plot path, crowd section).
    VTK draws in this thread; the playback's WebP is encoded beside the plots."""
    from solver import metrics as M
    from stviz.backend import check_backend
    scene = result.scene
    check_backend()
    shots = []
    for v in entry.get("views", list(views)):
        p = atomic_write_bytes(where / f"{v}.png", render.png(render.side_by_side(result, v, size)))
        shots.append({"path": p.relative_to(out).as_posix(), "view": v})
        say(f"{v} view")
    anim, encoded = None, None
    if entry.get("animation", True) and frames:
        imgs, ms, speedup = render.playback(result, playback, n=frames)
        if render.in_memory(imgs, playback):         # rendered here (VTK's thread), encoded beside
            imgs = list(imgs)
            encoded = beside.run(render.webp, imgs, ms)
        else:
            encoded = lambda data=render.webp(imgs, ms): data
        anim = {"frames": len(imgs), "ms": ms, "speedup": speedup, "radius": scene.threshold / 2}
    src, fin = result.composed.motion(), result.motion
    plot = atomic_write_bytes(where / "plot.png", render.plot(
        M.per_frame(src, scene.obstacles), M.per_frame(fin, scene.obstacles), src.fps, fin.fps,
        scene.threshold, result.stage.graph.times if result.stage.layer else ()))
    if anim is not None:
        p = atomic_write_bytes(where / "playback.webp", encoded())
        anim = {"path": p.relative_to(out).as_posix(), **anim}
        say(f"plan playback ({anim['frames']} frames)")
    return shots, anim, plot, _crowd(result, where, out, measured)


def _plain(x):
    """JSON-ready: numpy to Python, non-finite floats to None, paths to strings."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Path):
        return str(x)
    return x


def _portable(x):
    """A report row as plain Python (numpy to Python, paths to strings, tuples to
    lists; NaN and infinity kept): what a worker hands back and a record keeps."""
    if isinstance(x, dict):
        return {str(k): _portable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_portable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _portable(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Path):
        return str(x)
    return x


def _check_inputs(inputs) -> None:
    """On a cluster's worker: every file the scene reads is here, with the bytes the
    review's machine hashed (StvizError naming the first that is not)."""
    import socket
    from . import cache
    for path, sha in inputs.items():
        got = cache.file_sha(path)
        if got != sha:
            what = "does not see" if got is None else "sees a different"
            raise StvizError(f"worker {socket.gethostname()} {what} {path}: a cluster's workers read "
                             f"the review's files at the paths given, so put them on a path every "
                             f"worker sees (a shared file system)")


def scene_job(entry, size, playback, frames, folder, limits=None, inputs=None, progress=None,
              scene=None):
    """One scene, drawn into a temporary folder: (row, {file name: bytes}); the row
    portable (see _portable), without the scene object.  What every way of
    running a review (serial, --jobs, --scheduler) calls, so all give the same
    bytes.  limits: (max_rows, max_bytes) of the reads; inputs: {path: sha256}
    to check first (a cluster's worker); scene: the entry's scene, when this
    process has read it already (a serial review: read once to validate)."""
    import tempfile
    from solver.io import read_limits
    if inputs:
        _check_inputs(inputs)
    max_rows, max_bytes = limits if limits is not None else (M_KEEP, M_KEEP)
    kw = {k: v for k, v in (("max_rows", max_rows), ("max_bytes", max_bytes)) if v is not M_KEEP}
    with read_limits(**kw), tempfile.TemporaryDirectory(prefix="stviz-scene-") as tmp:
        row = review_scene(entry, tmp, size=size, playback=playback, frames=frames, progress=progress,
                           folder=folder, scene=scene)
        files = {p.name: p.read_bytes() for p in sorted((Path(tmp) / folder).iterdir()) if p.is_file()}
    row.pop("scene", None)
    return _portable(row), files


M_KEEP = object()


def _light_name(entry):
    """A scene's name without loading its sources: the entry's name, else its
    file's [scene] name (or the file's stem); None when that needs the full
    load (an unreadable file: its error comes from there)."""
    if entry.get("name"):
        return entry["name"]
    from solver.scene.document import parse_toml, read_text
    try:
        doc = parse_toml(read_text(entry["file"], "scene file"), Path(entry["file"]), "scene file")
    except StvizError:
        return None
    head = doc.get("scene", {})
    name = head.get("name", Path(entry["file"]).stem) if isinstance(head, dict) else None
    return name if isinstance(name, str) else None


#: bytes of source files whose scenes a serial review keeps from validation to run
KEEP_SOURCE_BYTES = 256 * 2**20


def _size(path) -> int:
    try:
        return os.stat(path).st_size
    except OSError:
        return 0


def run_review(path, out_dir, progress=None, jobs=1, scheduler=None, force=False, status=None) -> dict:
    """Run a review file; write out_dir/report.html and out_dir/metrics.json.
    Returns the metrics document; doc['failed'] names the scenes that broke a
    rule (the report flags them), doc['errors'] the scenes that could not run
    ({name: one-line error}), doc['reused'] the scenes taken from an earlier
    run (stviz.review.cache; force=True runs every scene).

    jobs: worker processes (1: in this process); scheduler: a Dask scheduler's
    address, or 'local:N' (stviz.review.parallel).  status(event, k, info) is
    told 'start' (k=None, info={'total', 'reused', 'to_run'}), 'done' (scene k
    finished, info={'name', 'seconds', 'error', 'reused'}) and 'running'
    (k=None, info={'running'})."""
    from . import cache
    t0 = time.perf_counter()
    rv = load_review(path)
    head = (rv["size"], rv["playback"], rv["frames"])
    names = [_light_name(e) for e in rv["entries"]]
    reused = {}
    if not force and None not in names:            # reading only: nothing is made before validation
        for k, (f, e) in enumerate(zip(folders(names), rv["entries"])):
            row = cache.reusable(Path(out_dir) / f, e, head)
            if row is not None and row.get("name") == names[k]:
                reused[k] = row
    # validate every scene to run before running any, so a bad one writes nothing
    sources, wrong, scenes = {}, False, {}
    # a serial run keeps the scenes it validated (up to KEEP_SOURCE_BYTES of their
    # sources' files) and runs them without reading them again
    keep = [KEEP_SOURCE_BYTES if scheduler is None and (jobs or 1) <= 1 else -1]

    seen = {}        # entries alike but for their names (a farm's copies): read once

    def validate(k, e):
        nonlocal wrong
        same = (str(Path(e["file"]).resolve()), cache.file_sha(e["file"]),
                json.dumps({x: v for x, v in e.items() if x not in ("file", "name")}, sort_keys=True,
                           default=str))
        if same[1] is not None and same in seen:
            sc, sources[k] = None, list(seen[same][1])
            full = e.get("name") or seen[same][0]
        else:
            sc = scene_with(e)
            full = e.get("name") or sc.name
            sources[k] = sorted({str(s["source"]) for s in describe.sources(sc)})
            seen[same] = (sc.name, tuple(sources[k]))
        wrong = wrong or full != names[k]
        names[k] = full
        size = sum(_size(s) for s in sources[k])
        if sc is not None and size <= keep[0]:
            keep[0] -= size
            scenes[k] = sc

    for k, e in enumerate(rv["entries"]):
        if k not in reused:
            validate(k, e)
    if wrong and reused:                    # a quick name was wrong: the folders move, reuse none
        for k in sorted(reused):
            validate(k, rv["entries"][k])
        reused = {}
    where = folders(names)
    out = check_output_folder(out_dir, "review's output folder")
    with writes_within(out):
        return _run_review(rv, out, where, names, reused, sources, progress, jobs, scheduler, status, t0,
                           scenes)


def _run_review(rv, out, where, names, reused, sources, progress, jobs, scheduler, status, t0,
                scenes=None) -> dict:
    from . import cache, parallel
    from solver.io.reading import _LIMITS
    tell = status or (lambda *a: None)
    for f in (out / "metrics.json", out / "report.html"):   # every file, before any scene runs
        check_target(f)
    for k, (f, e) in enumerate(zip(where, rv["entries"])):
        if k in reused:                        # nothing is written for a reused scene
            continue
        check_output_folder(out / f, "review's output folder")
        for name in scene_files(e, frames=rv["frames"]) + [cache.RECORD]:
            check_target(out / f / name)
    head = (rv["size"], rv["playback"], rv["frames"])
    lim = _LIMITS.get()
    limits = (lim.max_rows, lim.max_bytes)
    n = len(rv["entries"])
    todo = [k for k in range(n) if k not in reused]
    rows, errors, seconds = dict(reused), {}, {}
    t = time.perf_counter()
    tell("start", None, {"total": n, "reused": sorted(reused), "to_run": len(todo)})
    for k in sorted(reused):
        tell("done", k, {"name": names[k], "seconds": 0.0, "error": None, "reused": True})
    began = {}

    def done(k, result, error):
        if error is not None:
            errors[k] = error
        else:
            row, files = result
            folder = out / where[k]
            for name, data in files.items():          # the pictures, then the record
                atomic_write_bytes(folder / name, data)
            key = keys_in[k]
            if key is not None:
                atomic_write_text(folder / cache.RECORD, cache.record(key, sources[k], row, files))
            rows[k] = row
        dt = time.perf_counter() - began.get(k, t)
        tell("done", k, {"name": names[k], "seconds": dt, "error": error, "reused": False,
                         "since_start": k not in began})

    keys_in = {k: cache.key(rv["entries"][k], head, sources[k]) for k in todo}   # before running
    cluster = scheduler is not None
    job_args = []
    for k in todo:
        e = rv["entries"][k]
        if cluster:                               # the worker reads the files at these paths
            e = {**e, "file": Path(e["file"]).resolve()}
            inputs = {str(p): cache.file_sha(p) for p in [e["file"], *sources[k]]}
        else:
            inputs = None
        job_args.append((k, (e, rv["size"], rv["playback"], rv["frames"], where[k], limits, inputs)))
    if cluster:
        parallel.run_cluster(job_args, scene_job, done, scheduler, n_default=max(1, jobs or 1),
                             started=lambda r: tell("running", None, {"running": r}))
    elif (jobs or 1) > 1 and len(todo) > 1:
        parallel.run_processes(job_args, scene_job, done, min(jobs, len(todo)),
                               started=lambda r: tell("running", None, {"running": r}))
    else:
        def serial(k, args):
            began[k] = time.perf_counter()
            if progress:
                progress(f"[{k + 1}/{n}] {Path(rv['entries'][k]['file']).name}")
            return scene_job(*args, progress=progress, scene=(scenes or {}).pop(k, None))
        parallel.run_serial([(k, (k, a)) for k, a in job_args], serial, done)
    return _write_results(rv, out, where, names, rows, errors, reused, time.perf_counter() - t0)


def _write_results(rv, out, where, names, rows, errors, reused, total) -> dict:
    """metrics.json and report.html of the rows (by entry number) and the errors."""
    n = len(rv["entries"])
    order = [k for k in range(n) if k in rows]
    ok = [rows[k] for k in order]
    from collections import Counter
    row_names, all_names = Counter(rows[j]["name"] for j in order), Counter(names)
    keys = {k: (rows[k]["name"] if row_names[rows[k]["name"]] == 1 else where[k]) for k in order}
    err_names = {(names[k] if all_names[names[k]] == 1 else where[k]): errors[k] for k in sorted(errors)}
    doc = {"review": rv["name"], "scenes": {keys[k]: rows[k]["metrics"] for k in order},
           "checks": {keys[k]: {"passed": rows[k]["passed"],
                                "rules": [{kk: v for kk, v in c.items() if kk != "meaning"}
                                          for c in rows[k]["rules"]]}
                      for k in order},
           "failed": [keys[k] for k in order if not rows[k]["passed"]],
           "timings": {keys[k]: {**rows[k]["timings"], "reused": k in reused} for k in order},
           "total_s": total}
    if errors:
        doc["errors"] = err_names
    doc = _plain(doc)
    atomic_write_text(out / "metrics.json", json.dumps(doc, indent=2) + "\n")
    doc["reused"] = [keys[k] for k in order if k in reused]
    atomic_write_text(out / "report.html", report_html(rv["name"], ok, out, total,
                                                       reused=[rows[k]["name"] for k in sorted(reused)],
                                                       errors=err_names))
    return doc
