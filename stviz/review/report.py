"""report.html: a page a person can read.  A table of contents, a summary
table that flags every failing scene, a key to every rule and number, then
per scene: what it is and where it comes from, its compose, constraints and post in words, the
paper's claim, the rules with their values, the source and the edit side by
side, a plan-view playback, speed and clearance over time, and the other
numbers -- to three significant figures with units.  Paths are relative to
the report; the full record is metrics.json, never dumped into the page.

Issue 14's crowd measures: when a scene's row carries a ``crowd`` entry (from
stviz.review.crowd.measures; metrics.json keeps its numbers under ``crowd``)
its section is drawn by :func:`crowd_section`.
"""
from __future__ import annotations

import html
import os
from pathlib import Path

from . import checks
from .fmt import num, sig

CSS = """
body{font:15px/1.5 system-ui,-apple-system,'Segoe UI',Roboto,'DejaVu Sans',sans-serif;color:#1d1d22;
 margin:0;background:#f6f6f8}
main{max-width:1320px;margin:0 auto;padding:24px 32px 64px;background:#fff}
h1{font-size:28px;margin:8px 0 4px}h2{font-size:22px;margin:40px 0 8px;padding-top:12px;
 border-top:2px solid #e4e4ea}h3{font-size:16px;margin:22px 0 6px;color:#333}
a{color:#2456b3;text-decoration:none}a:hover{text-decoration:underline}
.lead{font-size:16px;color:#444}
nav ol{columns:2;column-gap:40px;padding-left:22px}nav li{margin:2px 0}
table{border-collapse:collapse;margin:6px 0 10px;width:100%}
th,td{border-bottom:1px solid #e2e2e8;padding:5px 8px;text-align:left;vertical-align:top}
th{background:#f0f0f4;font-weight:600}td.n{text-align:right;white-space:nowrap;font-variant-numeric:tabular-nums}
tr.fail td{background:#fdecec}tr.fail td:first-child{border-left:4px solid #c62828}
.ok{color:#1b7f3b;font-weight:600}.bad{color:#c62828;font-weight:700}
.badge{font-size:13px;padding:2px 10px;border-radius:10px;vertical-align:middle;margin-left:10px}
.badge.ok{background:#e3f4e8}.badge.bad{background:#fdecec}
.failbox{border:2px solid #c62828;background:#fff5f5;padding:8px 14px;margin:10px 0;border-radius:4px}
dl{display:grid;grid-template-columns:150px 1fr;gap:6px 16px;margin:8px 0}dt{font-weight:600;color:#555}dd{margin:0}
figure{margin:12px 0}figure img{display:block;max-width:100%;height:auto;border:1px solid #ddd;background:#15151c}
figure.plot img{background:#fff}
figcaption{font-size:13px;color:#555;margin-top:4px}
.note{font-size:13px;color:#555}.meaning{font-size:13px;color:#555}
.key p{max-width:1000px}
code{font-size:13px;background:#f0f0f4;padding:1px 4px;border-radius:3px}
"""


def _e(s) -> str:
    return html.escape(str(s), quote=True)


def _rel(path, out_dir) -> str:
    try:
        return Path(os.path.relpath(Path(path).resolve(), Path(out_dir).resolve())).as_posix()
    except ValueError:                   # another drive
        return Path(path).as_posix()


def _value(c) -> str:
    v = c["value"]
    if isinstance(v, str):
        return _e(v)
    return num(v, c.get("unit", ""))


def _img(src, w=None, h=None, alt="") -> str:
    size = f" width='{w}' height='{h}'" if w and h else ""
    return f"<img src='{_e(src)}' alt='{_e(alt)}'{size} loading='eager'>"


def _failed(row) -> list:
    return [c for c in row["rules"] if not c["passed"]]


def _fail_text(c) -> str:
    return f"{_e(c['label'])} {_value(c)} (rule: {_e(c['rule'])})"


def summary_table(rows) -> str:
    out = ["<table><tr><th>scene</th><th>paper</th><th class=n>individuals</th><th class=n>duration</th>"
           "<th>result</th><th class=n>popping at planes</th><th class=n>speed jump vs source</th><th class=n>new close pairs</th>"
           "<th class=n>closest pair</th><th class=n>run time</th></tr>"]
    for r in rows:
        m = r["metrics"]
        rule = {c["name"]: c for c in r["rules"]}
        bad = _failed(r)
        res = ("<span class=ok>passes</span>" if not bad else
               "<span class=bad>fails:</span> " + "; ".join(_fail_text(c) for c in bad))
        cl = rule.get("clearance")
        out.append(f"<tr class='{'fail' if bad else 'pass'}'>"
                   f"<td><a href='#{_e(r['folder'])}'>{_e(r['name'])}</a></td>"
                   f"<td>{_e(r['words']['figure'] or '-')}</td>"
                   f"<td class=n>{m['individuals']}</td>"
                   f"<td class=n>{num((m['frames'] - 1) / m['fps'], 's')}</td>"
                   f"<td>{res}</td>"
                   f"<td class=n>{num(m['smoothness']['plane_ratio'], '×')}</td>"
                   f"<td class=n>{num(m['smoothness']['ratio'], '×')}</td>"
                   f"<td class=n>{num(cl['value'], 'frames') if cl else '-'}</td>"
                   f"<td class=n>{num(m['clearance']['min_pair_distance'], 'm')}</td>"
                   f"<td class=n>{num(r['timings']['total_s'] + r['timings']['drawing_s'], 's')}</td></tr>")
    out.append("</table>")
    return "\n".join(out)


def key_section() -> str:
    rows = "".join(f"<tr><td>{_e(label)}</td><td>{_e(meaning)}</td><td>{_e(rule)}</td></tr>"
                   for label, unit, meaning, rule in checks.RULES.values())
    return f"""<section id='key' class='key'><h2>How to read this report</h2>
<p>Each scene is replayed from its file: the sources, its composition, its constraints (solved
on one graph, §3&ndash;4) and its postprocess (§6). A scene <b>passes</b> when it keeps every rule
below; a scene that breaks one is marked <span class=bad>fails</span> in the summary, in the
contents and at the scene, with the value and the rule it broke, and <code>stviz review</code>
exits with status 1 (unless <code>--no-fail</code>).</p>
<table><tr><th>rule</th><th>what it measures</th><th>passes when</th></tr>{rows}</table>
<p><b>Close pairs.</b> {_e(checks.CLEARANCE_WHY)}</p>
<p><b>Speed jumps.</b> The motion judged is the constraint solve's, carried to every frame
(the displacement between planes is a C1 cubic, PCHIP, so it cannot pop at the planes), or the
final motion where the postprocess re-times it (the time warp exists to bring speeds back) or
where there are no constraints. An edit that makes people speed up or turn within a second
raises the ratio by itself, smooth or not.</p>
<p><b>Energies.</b> {_e(checks.ENERGY_WHY)}</p>
<p><b>Pictures.</b> Space-time views stack the time planes upwards: the source's trajectories in
blue on the left, the edited ones in white on the right, framed alike; pinned vertices red,
dragged ones yellow. The plan-view playback shows both from above at the same moments: one
disc per individual, of radius half the scene's threshold (so two discs overlap exactly when
the pair is closer than the threshold), each with its last three seconds of trail; obstacles
orange. Grey lines in the plots mark the graph planes.</p>
</section>"""


def _sources(row, out_dir) -> str:
    items = []
    for s in row["words"]["sources"]:
        items.append(f"<li>clip <b>{_e(s['name'])}</b>: <code>{_e(_rel(s['source'], out_dir))}</code>, "
                     f"{s['individuals']} individuals, {s['frames']} frames at {num(s['fps'], 'fps')} "
                     f"({num((s['frames'] - 1) / s['fps'], 's')})</li>")
    if len(items) > 6:
        files = sorted({_rel(s['source'], out_dir) for s in row["words"]["sources"]})
        n = sum(s["individuals"] for s in row["words"]["sources"])
        return (f"{len(items)} clips, {n} individuals in all, cut from "
                + ", ".join(f"<code>{_e(f)}</code>" for f in files))
    return "<ul style='margin:0;padding-left:20px'>" + "".join(items) + "</ul>"


def _paras(text) -> str:
    return "".join(f"<p style='margin:0 0 6px'>{_e(p)}</p>" for p in text.split("\n\n") if p.strip())


def rules_table(row) -> str:
    out = ["<table><tr><th>rule</th><th class=n>value</th><th>passes when</th><th>result</th>"
           "<th>what it measures</th></tr>"]
    for c in row["rules"]:
        res = "<span class=ok>pass</span>" if c["passed"] else "<span class=bad>FAIL</span>"
        note = f"<div class=note>{_e(c['note'])}</div>" if c["note"] else ""
        out.append(f"<tr class='{'pass' if c['passed'] else 'fail'}'><td>{_e(c['label'])}</td>"
                   f"<td class=n>{_value(c)}</td><td>{_e(c['rule'])}</td><td>{res}</td>"
                   f"<td class=meaning>{_e(c['meaning'])}{note}</td></tr>")
    out.append("</table>")
    return "\n".join(out)


def info_table(row) -> str:
    out = ["<table><tr><th>measure</th><th class=n>value</th><th>meaning</th></tr>"]
    for c in row["info"]:
        out.append(f"<tr><td>{_e(c['label'])}</td><td class=n>{_value(c)}</td>"
                   f"<td class=meaning>{_e(c['meaning'])}</td></tr>")
    out.append("</table>")
    return "\n".join(out)


def crowd_section(crowd) -> str:
    """Issue 14's crowd measures (PedPy): `crowd` is {'summary': [{'label', 'value',
    'unit', 'meaning'}, ...] or {label: number}, 'images': [{'path' (relative to
    the report), 'caption'}], 'note': str}; every part optional."""
    if not crowd:
        return ""
    out = ["<h3>Crowd measures</h3>"]
    if crowd.get("note"):
        out.append(f"<p class=note>{_e(crowd['note'])}</p>")
    summary = crowd.get("summary", {})
    if isinstance(summary, dict):
        summary = [{"label": k, "value": v} for k, v in summary.items()]
    if summary:
        out.append("<table><tr><th>measure</th><th class=n>value</th><th>meaning</th></tr>")
        for c in summary:
            out.append(f"<tr><td>{_e(c.get('label', ''))}</td><td class=n>{_value(c)}</td>"
                       f"<td class=meaning>{_e(c.get('meaning', ''))}</td></tr>")
        out.append("</table>")
    for im in crowd.get("images", []):
        out.append(f"<figure class=plot>{_img(im['path'], alt=im.get('caption', ''))}"
                   f"<figcaption>{_e(im.get('caption', ''))}</figcaption></figure>")
    return "\n".join(out)


def scene_section(k, row, out_dir) -> str:
    w = row["words"]
    bad = _failed(row)
    badge = ("<span class='badge ok'>passes</span>" if not bad else
             "<span class='badge bad'>fails</span>")
    out = [f"<section id='{_e(row['folder'])}' class='scene {'fail' if bad else 'pass'}'>",
           f"<h2>{k}. {_e(row['name'])}{badge}</h2>"]
    if bad:
        out.append("<div class=failbox><b>Fails:</b> " + "; ".join(_fail_text(c) for c in bad)
                   + "".join(f"<div class=note>{_e(c['note'])}</div>" for c in bad if c["note"])
                   + "</div>")
    paper = (f"<b>{_e(w['figure'])}</b>: " if w["figure"] else "") + _e(w["claim"] or "")
    out.append("<dl>"
               f"<dt>What it is</dt><dd>{_paras(w['what']) or '-'}</dd>"
               f"<dt>Sources</dt><dd>{_sources(row, out_dir)}</dd>"
               f"<dt>Scene file</dt><dd><code>{_e(_rel(w['scene_file'], out_dir))}</code></dd>"
               f"<dt>The paper</dt><dd>{paper or 'not a figure of the paper'}</dd>"
               f"<dt>Compose, constraints, post</dt><dd>{_e(w['changes'])}</dd></dl>")
    out.append("<h3>Rules</h3>" + rules_table(row))
    for s in row["views"]:
        out.append(f"<h3>Source and edit: {_e(s['view'])} view</h3><figure>"
                   f"{_img(s['path'], alt=row['name'] + ' ' + s['view'] + ' view, source and edit')}"
                   f"<figcaption>Left: the source (blue trajectories). Right: the edit (white), "
                   f"pins red, drags yellow. Time runs upwards.</figcaption></figure>")
    pb = row["playback"]
    if pb:
        speed = (f"played at {sig(pb['speedup'])}× real time" if abs(pb["speedup"] - 1) > 0.05
                 else "played in real time")
        out.append(f"<h3>Plan-view playback</h3><figure>"
                   f"{_img(pb['path'], alt=row['name'] + ' plan-view playback')}"
                   f"<figcaption>Left: the source. Right: the edit. Discs of radius "
                   f"{sig(pb['radius'])}&nbsp;m (half the {sig(2 * pb['radius'])}&nbsp;m threshold), "
                   f"{pb['frames']} frames, {speed}, looping.</figcaption></figure>")
    out.append(f"<h3>Speed and clearance over time</h3><figure class=plot>"
               f"{_img(row['plot'], alt='mean speed and closest pair over time')}</figure>")
    out.append("<h3>Other measurements</h3>" + info_table(row))
    if row.get("crowd"):
        out.append(crowd_section(row["crowd"]))
    out.append("</section>")
    return "\n".join(out)


def report_html(name, rows, out_dir, total_s=None, reused=(), errors=None) -> str:
    """The page.  reused: names of the scenes taken from an earlier run (their
    numbers and pictures unchanged, stviz.review.cache); errors: {scene: one-line
    error} of the scenes that could not run (they have no section)."""
    bad = [r for r in rows if not r["passed"]]
    errors = errors or {}
    lead = (f"{len(rows) + len(errors)} scenes: {len(rows) - len(bad)} pass, "
            + (f"<span class=bad>{len(bad)} fail</span> ("
               + ", ".join(f"<a href='#{_e(r['folder'])}'>{_e(r['name'])}</a>" for r in bad) + ")"
               if bad else "none fails"))
    if errors:
        lead += f", <span class=bad>{len(errors)} could not run</span>"
    if total_s is not None:
        lead += f". Reviewed in {num(total_s, 's')}"
        lead += (f"; {len(reused)} reused from an earlier run, their inputs unchanged "
                 f"({', '.join(_e(n) for n in reused)})." if reused else ".")
    if errors:
        lead += "<div class=failbox><b>Could not run:</b><ul>" + "".join(
            f"<li>{_e(n)}: {_e(msg)}</li>" for n, msg in errors.items()) + "</ul></div>"
    toc = "".join(f"<li><a href='#{_e(r['folder'])}'>{_e(r['name'])}</a> "
                  + ("<span class=ok>✓</span>" if r["passed"] else "<span class=bad>✗ fails</span>")
                  + "</li>" for r in rows)
    parts = ["<!doctype html><html lang='en'><head><meta charset='utf-8'>",
             "<meta name='viewport' content='width=device-width,initial-scale=1'>",
             f"<title>{_e(name)}</title><style>{CSS}</style></head><body><main>",
             f"<h1>{_e(name)}</h1><p class=lead>{lead}</p>",
             "<nav id='contents'><h3>Contents</h3><ol><li><a href='#summary'>Summary</a></li>"
             "<li><a href='#key'>How to read this report</a></li>" + toc + "</ol></nav>",
             "<section id='summary'><h2>Summary</h2>" + summary_table(rows) + "</section>",
             key_section()]
    parts += [scene_section(k + 1, r, out_dir) for k, r in enumerate(rows)]
    parts.append("<footer><h2>The full record</h2><p>Every number above, unrounded, with timings: "
                 "<a href='metrics.json'>metrics.json</a>.</p></footer></main></body></html>")
    return "\n".join(parts)
