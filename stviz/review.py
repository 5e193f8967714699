"""Scripted scene reviews: run scenes, take shots from fixed views, measure,
and write report.html + metrics.json.

    from stviz.review import review_scene
    r = review_scene("scenes/fig3.toml", "out/", views=["iso", "top"])
    r["metrics"]["speed_ratio"]["max"]

A review file (TOML) lists the scenes:

    [review]
    name = "bundled scenes"
    size = [480, 360]                 # pixels of each shot

    [[scenes]]
    file = "fig3.toml"                # relative to the review file
    views = ["iso", "top"]            # camera presets (iso, top, side, slice)
    animation = false                 # true: a short gif of the time slider
    solver = { scale_compensation = false }   # optional overrides of [solver]
    edits = [ ... ]                   # optional: replaces the scene's edit list

The numbers come from solver.metrics; this module only runs, draws and writes.
"""
from __future__ import annotations

import copy
import html
import io
import json
import time
import tomllib
from pathlib import Path

import numpy as np

from solver import metrics as M
from solver.metrics import scene_metrics
from solver.errors import StvizError
from solver.io import atomic_write_bytes, atomic_write_text, check_output_folder, check_readable
from solver.replay import graph_for, positions_at, run_scene, same_frames
from solver.scenefile import load_scene, scene_from_doc, split_edits

REVIEW_KEYS = {"review", "scenes"}
HEAD_KEYS = {"name", "size", "output"}
ENTRY_KEYS = {"file", "views", "animation", "solver", "edits", "name"}
VIEWS = ("iso", "top", "side", "slice")


def load_review(path) -> dict:
    path = check_readable(path, "review file")
    try:
        doc = tomllib.loads(path.read_text("utf-8"))
    except OSError as e:
        raise StvizError(f"{path}: cannot read review file ({e.strerror or e})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise StvizError(f"{path}: not a valid TOML review file ({e})") from None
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
        if "edits" in e and not isinstance(e["edits"], list):
            raise StvizError(f"{where}: edits must be an array of edit tables, got {e['edits']!r}")
        f = Path(e["file"])
        e["file"] = f if f.is_absolute() else path.parent / f
    size = head.get("size", [480, 360])
    if not (isinstance(size, list) and len(size) == 2 and
            all(isinstance(s, int) and not isinstance(s, bool) and 8 <= s <= 4096 for s in size)):
        raise StvizError(f"{path}: [review] size must be [width, height] in pixels, got {size!r}")
    return {"name": name, "size": tuple(size), "entries": entries, "path": path}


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


def _scene_with(entry) -> "object":
    """The scene of a review entry, with its overrides applied (validated like the file):
    solver = {...} updates [solver]; edits = [...] replaces the scene's edits."""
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
    return scene


def _timings(result) -> dict:
    return {"total_s": result.seconds, "solve_s": [s.seconds for s in result.stages],
            "postprocess_s": [p["seconds"] for p in result.post]}


def _display(result):
    """Graph and edited positions to draw: the original timeline's graph when the
    edit kept its frames and individuals, else the result's own graph."""
    scene = result.scene
    o, f = result.composed.motion(), result.motion
    if same_frames(o, f):
        g = graph_for(scene, o)
        return g, positions_at(g, f), True
    g = graph_for(scene, f)
    return g, g.pos, False


def _plot_png(series_o, series_e, fps, threshold) -> bytes:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(8, 2.6), dpi=80)
    t_o = np.arange(len(series_o["speed"])) / fps
    t_e = np.arange(len(series_e["speed"])) / fps
    ax[0].plot(t_o, series_o["speed"], color="tab:blue", label="original")
    ax[0].plot(t_e, series_e["speed"], color="k", label="edited")
    ax[0].set_xlabel("time (s)")
    ax[0].set_ylabel("mean speed (m/s)")
    ax[0].legend(fontsize=8)
    ax[1].plot(t_o, series_o["clearance"], color="tab:blue", label="original")
    ax[1].plot(t_e, series_e["clearance"], color="k", label="edited")
    ax[1].axhline(threshold, color="tab:red", lw=0.8, ls="--", label="threshold")
    ax[1].set_xlabel("time (s)")
    ax[1].set_ylabel("closest pair (m)")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def review_scene(entry, out_dir, views=("iso",), size=(480, 360), animation=False, progress=None,
                 folder=None) -> dict:
    """Run one scene (a path or a review entry dict), write its shots and plot into
    out_dir/<scene>/ and return {'name', 'metrics', 'timings', 'images', ...}."""
    from PIL import Image

    from .spacetime import DrawOptions
    from .backend import check_backend
    from .shot import render_image

    if not isinstance(entry, dict):
        entry = {"file": Path(entry), "views": list(views), "animation": animation}
    say = progress or (lambda m: None)
    scene = _scene_with(entry)
    name = entry.get("name") or scene.name
    slug = folder or slug_of(name)
    say(f"{name}: running {len(scene.edits)} edits")
    result = run_scene(scene, progress=lambda m: say(f"{name}: {m}"))
    metrics = scene_metrics(result)
    folder = check_output_folder(Path(out_dir) / slug, "scene's output folder")
    g, z, both = _display(result)
    check_backend()
    images = []
    for v in entry.get("views", list(views)):
        opts = DrawOptions(show="both" if both else "edited", edges=g.V <= 3000)
        img = render_image(g, z, scene.obstacles, opts, v, size)
        buf = io.BytesIO()
        Image.fromarray(img).save(buf, format="PNG")
        p = atomic_write_bytes(folder / f"{v}.png", buf.getvalue())
        images.append(str(p.relative_to(Path(out_dir))))
        say(f"{name}: shot {v}")
    if entry.get("animation", animation):
        import imageio.v3 as iio
        frames = []
        times = np.linspace(g.times[0], g.times[-1], min(24, g.T))
        for t in times:
            frames.append(render_image(g, z, scene.obstacles,
                                       DrawOptions(show="both" if both else "edited", edges=False, time=float(t)),
                                       "iso", (size[0] // 2 * 2, size[1] // 2 * 2)))
        buf = io.BytesIO()
        iio.imwrite(buf, np.stack(frames), extension=".gif", duration=120, loop=0)
        p = atomic_write_bytes(folder / "animation.gif", buf.getvalue())
        images.append(str(p.relative_to(Path(out_dir))))
    series_o = M.per_frame(result.original, scene.obstacles)
    series_e = M.per_frame(result.motion, scene.obstacles)
    p = atomic_write_bytes(folder / "plot.png", _plot_png(series_o, series_e, result.motion.fps, scene.threshold))
    return {"name": name, "file": str(entry["file"]), "metrics": metrics, "timings": _timings(result),
            "images": images, "plot": str(p.relative_to(Path(out_dir)))}


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    return html.escape(str(v))


def _html(name, rows) -> str:
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(name)}</title>",
             "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}"
             "td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}img{margin:4px;border:1px solid #ddd}"
             "</style></head><body>", f"<h1>{html.escape(name)}</h1>"]
    parts.append("<table><tr><th>scene</th><th>individuals</th><th>frames</th><th>speed ratio max</th>"
                 "<th>speed ratio mean</th><th>min clearance (m)</th><th>collision frames</th>"
                 "<th>penetration frames</th><th>scale error step 1</th><th>scale error</th><th>time (s)</th></tr>")
    for r in rows:
        m = r["metrics"]
        st = m["stages"][0] if m["stages"] else {}
        parts.append("<tr>" + "".join(f"<td>{_fmt(x)}</td>" for x in (
            r["name"], m["individuals"], m["frames"], m["speed_ratio"]["max"], m["speed_ratio"]["mean"],
            m["clearance"]["min_pair_distance"], m["clearance"]["collision_frames"],
            m["clearance"]["penetration_frames"], st.get("scale_error_step1", "-"),
            st.get("scale_error_final", "-"), r["timings"]["total_s"])) + "</tr>")
    parts.append("</table>")
    for r in rows:
        parts.append(f"<h2>{html.escape(r['name'])}</h2><p>{html.escape(r['file'])}</p>")
        parts += [f"<img src='{html.escape(i)}' alt='{html.escape(i)}'>" for i in r["images"]]
        parts.append(f"<br><img src='{html.escape(r['plot'])}' alt='speed and clearance over time'>")
        parts.append("<pre>" + html.escape(json.dumps(r["metrics"], indent=1, default=float)) + "</pre>")
    parts.append("</body></html>")
    return "\n".join(parts)


def run_review(path, out_dir, progress=None) -> dict:
    """Run a review file; write out_dir/report.html and out_dir/metrics.json."""
    rv = load_review(path)
    # validate every scene before running any, so a bad one writes nothing
    names = []
    for e in rv["entries"]:
        sc = _scene_with(e)
        names.append(e.get("name") or sc.name)
    where = folders(names)
    out = check_output_folder(out_dir, "review's output folder")
    for f in where:                     # each scene's folder, before any scene runs
        check_output_folder(out / f, "review's output folder")
    t = time.perf_counter()
    rows = []
    for k, e in enumerate(rv["entries"]):
        if progress:
            progress(f"[{k + 1}/{len(rv['entries'])}] {Path(e['file']).name}")
        rows.append(review_scene(e, out, size=rv["size"], progress=progress, folder=where[k]))
    keys = [r["name"] if [x["name"] for x in rows].count(r["name"]) == 1 else f
            for r, f in zip(rows, where)]
    doc = {"review": rv["name"], "scenes": {k: r["metrics"] for k, r in zip(keys, rows)},
           "timings": {k: r["timings"] for k, r in zip(keys, rows)}, "total_s": time.perf_counter() - t}
    atomic_write_text(out / "metrics.json", json.dumps(doc, indent=2, default=float) + "\n")
    atomic_write_text(out / "report.html", _html(rv["name"], rows))
    return doc
