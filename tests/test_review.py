"""Issue 13: a review report a person can read, judged by rules, tested in a
real browser; `stviz review` exits 1 when a scene breaks a rule."""
import html as htmllib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solver.io import write_csv
from solver.dev.synth import marching_group

ROOT = Path(__file__).resolve().parents[1]

SCENE = """
[scene]
name = "{name}"
figure = "Fig. 0"
claim = "a test claim"
sample_every = 10
threshold = 0.5

[[clips]]
name = "walkers"
source = "{src}"
fps = 10

[[constraints]]
op = "pin"
agent = "all"
sample = 0
{more}
"""

# everyone held at the last plane but walker 0, dragged to 0.1 m from walker 1:
# a close pair the source never had, so the scene breaks the close-pairs rule
ONTO_NEIGHBOUR = """
[[constraints]]
op = "pin"
agent = "all"
sample = 4

[[constraints]]
op = "drag"
agent = 0
sample = 4
by = [0.0, 1.2]
"""

REVIEW = """
[review]
name = "a small review"
size = [96, 72]
playback = [64, 48]
frames = 3

[[scenes]]
file = "{good}"
views = ["top"]

[[scenes]]
file = "{bad}"
views = ["top"]
"""


def _cli(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "stviz", *args], capture_output=True, text=True,
                          cwd=cwd, env=env)


@pytest.fixture(scope="module")
def review(tmp_path_factory, rendering):
    """A review in one folder naming scenes in another (one relative, one absolute
    path), run from a third directory: (completed process, output folder)."""
    base = tmp_path_factory.mktemp("rv")
    data, reviews, elsewhere = base / "data", base / "reviews", base / "elsewhere"
    for d in (data, reviews, elsewhere):
        d.mkdir()
    m = marching_group(5, 41, fps=10, spacing=1.2, columns=5, jitter=0.05, seed=2)
    write_csv(m, data / "walkers.csv")
    (data / "good.toml").write_text(SCENE.format(name="held still", src="walkers.csv", more=""))
    (data / "bad.toml").write_text(SCENE.format(name="dragged onto a neighbour", src="walkers.csv",
                                                more=ONTO_NEIGHBOUR))
    (reviews / "review.toml").write_text(REVIEW.format(good="../data/good.toml",
                                                       bad=(data / "bad.toml").as_posix()))
    r = _cli("review", "../reviews/review.toml", "-o", "out", cwd=elsewhere)
    return r, elsewhere / "out"


def test_a_failing_scene_is_flagged_and_the_review_exits_1(review):
    r, out = review
    assert r.returncode == 1, r.stderr
    assert "dragged onto a neighbour" in r.stderr and "break a rule" in r.stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["failed"] == ["dragged onto a neighbour"]
    rules = {c["name"]: c for c in doc["checks"]["dragged onto a neighbour"]["rules"]}
    assert rules["clearance"]["passed"] is False and rules["clearance"]["value"] > 0
    assert doc["checks"]["held still"]["passed"] is True
    page = (out / "report.html").read_text()
    summary = page[page.index("id='summary'"):page.index("id='key'")]
    bad_row = [row for row in summary.split("<tr") if "dragged onto a neighbour" in row][0]
    assert "class='fail'" in bad_row and "fails" in bad_row and "new close pairs" in bad_row
    good_row = [row for row in summary.split("<tr") if "held still" in row][0]
    assert "class='pass'" in good_row
    section = page[page.index("id='dragged-onto-a-neighbour'"):]
    assert "class=failbox" in section[:2000]


def test_no_fail_writes_the_report_and_exits_0(review, tmp_path):
    r, out = review
    bad = out.parent.parent / "data" / "bad.toml"
    rv = tmp_path / "only-bad.toml"                   # no pictures: just the judgement
    rv.write_text(f'[review]\nframes = 0\n[[scenes]]\nfile = "{bad.as_posix()}"\nviews = []\n')
    again = _cli("review", str(rv), "-o", str(tmp_path / "o"), "--no-fail", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "break a rule" in again.stderr
    assert json.loads((tmp_path / "o" / "metrics.json").read_text())["failed"] == \
        ["dragged onto a neighbour"]
    assert "class=failbox" in (tmp_path / "o" / "report.html").read_text()


def _visible_text(page):
    page = re.sub(r"<style.*?</style>", " ", page, flags=re.S)
    page = re.sub(r"<[^>]+>", " ", page)
    return htmllib.unescape(page)


def _significant(s):
    digits = s.replace(".", "").lstrip("0")
    return len(digits)


def test_report_numbers_are_formatted_and_paths_relative(review):
    r, out = review
    page = (out / "report.html").read_text()
    text = _visible_text(page)
    floats = re.findall(r"\d+\.\d+", text)
    assert len(floats) > 20
    too_long = [f for f in floats if _significant(f) > 4]
    assert not too_long, too_long[:10]
    assert '{"' not in text and '"stages"' not in text              # no raw JSON
    assert str(out.parent.parent) not in page                      # no absolute paths
    for src in re.findall(r"src='([^']+)'", page):
        assert not os.path.isabs(src) and (out / src).is_file(), src
    for what in ("Contents", "How to read this report", "Fig. 0", "a test claim",
                 "Pins everyone present (5) at 0 s, pins everyone present (5) at 4 s, "
                 "drags individual 0 by (0, 1.2) m at 4 s."):
        assert what in text, what


PROBE = """<script>
window.addEventListener('load', () => {
  const out = document.createElement('pre'); out.id = 'probe';
  out.textContent = JSON.stringify({
    images: [...document.images].map(i => [i.getAttribute('src'), i.complete, i.naturalWidth,
                                           i.naturalHeight]),
    videos: [...document.querySelectorAll('video')].map(v => [v.currentSrc, v.readyState]),
    sections: [...document.querySelectorAll('section.scene')].map(s => s.id)});
  document.body.appendChild(out);
});
</script>"""


def _chromium():
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (.ci/run installs it)")
        pytest.skip("chromium is not installed")
    return exe


def _headless(exe, tmp, *args):
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--hide-scrollbars", f"--user-data-dir={tmp / 'profile'}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def test_report_renders_in_headless_chromium(review, tmp_path):
    exe = _chromium()
    r, out = review
    page = (out / "report.html").read_text()
    probe = out / "probe.html"                       # beside the report: same relative paths
    probe.write_text(page.replace("</body>", PROBE + "</body>"))
    dom = _headless(exe, tmp_path, "--virtual-time-budget=10000", "--dump-dom", probe.as_uri())
    m = re.search(r"<pre id=\"probe\">(.*?)</pre>", dom.stdout, re.S)
    assert m, dom.stderr[-2000:]
    seen = json.loads(htmllib.unescape(m.group(1)))
    assert len(seen["images"]) >= 6
    broken = [i for i in seen["images"] if not (i[1] and i[2] > 0 and i[3] > 0)]
    assert not broken, broken
    assert all(v[1] >= 1 for v in seen["videos"])
    doc = json.loads((out / "metrics.json").read_text())
    assert sorted(seen["sections"]) == sorted(["held-still", "dragged-onto-a-neighbour"])
    assert len(doc["scenes"]) == 2
    shot = tmp_path / "page.png"
    _headless(exe, tmp_path, f"--screenshot={shot}", "--window-size=1200,2400", (out / "report.html").as_uri())
    from PIL import Image
    img = np.asarray(Image.open(shot).convert("L"), float)
    assert img.shape == (2400, 1200)
    assert img.std() > 20                              # not blank: text, tables, pictures
    dark = (img < 60).mean()                           # the pictures' dark background
    assert 0.005 < dark < 0.8


def test_edit_list_in_words_from_the_three_layers():
    from solver.scene.replay import composed, edit_stage
    from solver.scene.document import load_scene
    from stviz.review.describe import changes_in_words
    sc = load_scene(ROOT / "scenes" / "bumping.toml")
    words = changes_in_words(sc, edit_stage(sc, composed(sc), solve=False))
    assert words.startswith("Pins 4 individuals (1, 5, 16, 20) at 0 s, drags 2 individuals (15, 11) "
                            "by (0, 5) m at 14 s")
    assert words.endswith("then removes collisions at 0.45 m between centres, holding the pins and drags.")
    sc = load_scene(ROOT / "scenes" / "downtown.toml")
    words = changes_in_words(sc, None)
    assert words.startswith("Merges 4 sets of clips into one group each (c01 + c06;")


def test_real_couples_pass_the_close_pair_rule_and_new_ones_do_not():
    """UCY students: 25 frames below 0.3 m, every pair already that close in the
    tracked data; a pair the edit brings together counts."""
    from solver.metrics import close_pairs
    from solver.scene.replay import composed, edit_stage
    from solver.scene.document import load_scene
    sc = load_scene(ROOT / "scenes" / "students.toml")
    tl = composed(sc)
    src, edited = tl.motion(), edit_stage(sc, tl).motion()
    c = close_pairs(src, edited, sc.threshold)
    assert c["frames"] == 25 and c["new_frames"] == 0 and c["closest"] < 0.15
    assert 0 < c["most_closer"] < 0.02
    # move individual 232 onto its nearest neighbour for five frames: new pairs
    P = edited.positions.copy()
    n = edited.ids.index(232)
    rows = np.nonzero(~np.isnan(P[:, n, 0]))[0]
    f = int(rows[len(rows) // 2])
    near = slice(f - 2, f + 3)
    both = np.nonzero(~np.isnan(P[near, :, 0]).any(axis=0))[0]
    both = both[both != n]
    other = both[np.argmin(np.linalg.norm(P[f, both] - P[f, n], axis=1))]
    P[near, n] = P[near, other] + 0.1
    from solver import Motion
    c2 = close_pairs(src, Motion(P, edited.ids, edited.fps), sc.threshold)
    assert c2["new_frames"] == 5 and c2["closest_new"] == pytest.approx(0.1 * np.sqrt(2), abs=1e-9)
