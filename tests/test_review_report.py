"""stviz.review.report: the page lists every scene with its verdict (summary,
contents, section), names what a failing scene broke with its value and
rule, lists the scenes that could not run and those reused, escapes every
name and message it shows, and gives paths relative to the report.  The rows
are built from a real scene's metrics and judgement (no drawing needed)."""
import copy
import html
import re
from pathlib import Path
from types import SimpleNamespace

import pytest

from solver.dev.synth import marching_group
from solver.io import write_csv
from solver.scene.document import load_scene
from solver.scene.measures import scene_metrics
from solver.scene.replay import run_scene
from stviz.review import checks
from stviz.review.report import crowd_section, report_html, scene_section

SCENE = """
[scene]
name = "walkers"
sample_every = 10
threshold = 0.5

[[clips]]
name = "walkers"
source = "w.csv"
fps = 10

[[constraints]]
op = "pin"
agent = "all"
sample = 0
"""

HOSTILE = "<script>alert('x')</script> & \"co\""


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    write_csv(marching_group(5, 41, fps=10, spacing=1.2, columns=5, jitter=0.05, seed=2), d / "w.csv")
    (d / "s.toml").write_text(SCENE)
    return d, scene_metrics(run_scene(load_scene(d / "s.toml")))


def _row(base, name, folder, *, fail=False, playback=None):
    d, metrics = base
    m = copy.deepcopy(metrics)
    if fail:
        m["clearance"]["source"].update(frames=2, new_frames=2, new_pairs=1, closest_new=0.2)
    rules, info = checks.judge(m, SimpleNamespace(obstacles=[]))
    return {"name": name, "folder": folder, "metrics": m, "timings": {"total_s": 0.5, "drawing_s": 0.25},
            "rules": rules, "info": info, "passed": all(r["passed"] for r in rules),
            "words": {"what": "First paragraph.\n\nSecond paragraph.", "changes": "Pins everyone.",
                      "sources": [{"name": "walkers", "source": d / "w.csv", "individuals": 5,
                                   "frames": 41, "fps": 10.0}],
                      "figure": "Fig. 3c", "claim": "a claim", "scene_file": d / "s.toml"},
            "views": [{"path": f"{folder}/top.png", "view": "top"}], "playback": playback,
            "plot": f"{folder}/plot.png", "crowd": None}


def _text(page):
    page = re.sub(r"<style.*?</style>", " ", page, flags=re.S)
    return html.unescape(re.sub(r"<[^>]+>", " ", page))


def _summary_rows(page):
    s = page[page.index("id='summary'"):page.index("id='key'")]
    return s.split("<tr")[2:]


def test_every_scene_is_listed_with_its_verdict(base, tmp_path):
    rows = [_row(base, "held still", "held-still"), _row(base, "crowded", "crowded", fail=True),
            _row(base, "also held", "also-held")]
    page = report_html("a review", rows, tmp_path, total_s=1.5)
    summary = _summary_rows(page)
    assert len(summary) == 3
    for tr, r in zip(summary, rows):
        assert f">{r['name']}</a>" in tr and f"href='#{r['folder']}'" in tr
        assert tr.startswith(" class='fail'") is (not r["passed"])
    bad = summary[1]
    assert "fails:" in bad and "new close pairs 2" in _text(bad) and "rule: 0 frames" in bad
    assert [m for m in re.findall(r"<section id='([^']+)' class='scene (pass|fail)'", page)] == \
        [("held-still", "pass"), ("crowded", "fail"), ("also-held", "pass")]
    toc = page[page.index("id='contents'"):page.index("id='summary'")]
    assert toc.count("✓") == 2 and toc.count("✗ fails") == 1
    assert "3 scenes: 2 pass, " in page and ">1 fail</span> (<a href='#crowded'>crowded</a>)" in page
    assert "Reviewed in 1.50&nbsp;s." in page
    section = page[page.index("<section id='crowded'"):]
    assert section.index("class=failbox") < section.index("<h3>Rules")
    assert "failbox" not in page[page.index("<section id='held-still'"):page.index("<section id='crowded'")]


def test_no_failure_says_none_fails(base, tmp_path):
    page = report_html("r", [_row(base, "a", "a")], tmp_path)
    assert re.search(r"1 scenes?: 1 pass(es)?, none fails", page) and "Reviewed in" not in page


def test_scenes_that_could_not_run_and_reused_ones_are_listed(base, tmp_path):
    page = report_html("r", [_row(base, "a", "a"), _row(base, "b", "b")], tmp_path, total_s=2.0,
                       reused=["b"], errors={"broken": "scenes/broken.toml: line 3: no such individual 99"})
    assert "3 scenes: 2 pass, none fails" in page and ">1 could not run</span>" in page
    assert "1 reused from an earlier run, their inputs unchanged (b)." in page
    box = page[page.index("<b>Could not run:</b>"):]
    assert "<li>broken: scenes/broken.toml: line 3: no such individual 99</li>" in box
    assert "<section id='broken'" not in page                # no section for it


def test_hostile_names_and_messages_are_escaped_everywhere(base, tmp_path):
    row = _row(base, HOSTILE, "x'><img src=x onerror=alert(1)>", fail=True)
    row["words"].update(what=HOSTILE, changes=HOSTILE, figure=HOSTILE, claim=HOSTILE)
    row["crowd"] = {"note": HOSTILE, "summary": [{"label": HOSTILE, "value": HOSTILE, "meaning": HOSTILE}],
                    "images": [{"path": "c'.png", "caption": HOSTILE}]}
    page = report_html(HOSTILE, [row], tmp_path, total_s=1.0, reused=[HOSTILE],
                       errors={HOSTILE: HOSTILE})
    assert "<script" not in page.lower() and "<img src=x" not in page
    assert "onerror=alert(1)>" not in page.replace("onerror=alert(1)&gt;", "")
    assert page.count(html.escape(HOSTILE, quote=True)) >= 10
    # every attribute value stays one value: no quote of the name breaks out
    for attr in re.findall(r"(?:href|id|src|alt)='([^']*)'", page):
        assert "'" not in attr and "<" not in attr
    assert _text(page).count(HOSTILE) >= 10                  # and a reader sees the name as it is


def test_paths_are_relative_to_the_report(base, tmp_path):
    d, _ = base
    out = d / "out"
    out.mkdir(exist_ok=True)
    page = report_html("r", [_row(base, "a", "a")], out)
    assert str(d) not in page
    assert "<code>../w.csv</code>" in page and "<code>../s.toml</code>" in page
    assert "src='a/top.png'" in page and "src='a/plot.png'" in page


def test_playback_caption_gives_its_speed_and_disc_radius(base, tmp_path):
    pb = {"path": "a/playback.webp", "frames": 30, "ms": 40, "speedup": 2.5, "radius": 0.25}
    s = scene_section(1, _row(base, "a", "a", playback=pb), tmp_path)
    assert "src='a/playback.webp'" in s
    assert "Discs of radius 0.25&nbsp;m (half the 0.5&nbsp;m threshold), 30 frames, played at 2.5× real time" in s
    s = scene_section(1, _row(base, "a", "a", playback=dict(pb, speedup=1.04)), tmp_path)
    assert "played in real time" in s
    assert "Plan-view playback" not in scene_section(1, _row(base, "a", "a"), tmp_path)


def test_many_clips_are_summarised_not_listed(base, tmp_path):
    d, _ = base
    row = _row(base, "a", "a")
    row["words"]["sources"] = [{"name": f"c{i}", "source": d / ("w.csv" if i % 2 else "v.csv"),
                                "individuals": 3, "frames": 41, "fps": 10.0} for i in range(7)]
    s = scene_section(1, row, d)
    assert "7 clips, 21 individuals in all, cut from <code>v.csv</code>, <code>w.csv</code>" in s
    assert "clip <b>c0</b>" not in s


def test_crowd_section_reads_rows_or_a_mapping_and_nothing_is_empty():
    assert crowd_section(None) == "" and crowd_section({}) == ""
    s = crowd_section({"summary": {"mean speed": 1.25}})
    assert "<td>mean speed</td><td class=n>1.25</td>" in s
    s = crowd_section({"summary": [{"label": "kept", "value": "yes", "unit": ""}],
                       "images": [{"path": "a/crowd.png", "caption": "both"}]})
    assert "<td class=n>yes</td>" in s and "src='a/crowd.png'" in s and "<figcaption>both</figcaption>" in s
