"""`stviz movie` draws what its legend lists (pins, drags), honours --time-scale
and --colour, streams its frames, and refuses a movie it cannot make before
the first frame, naming the limit (issue 21)."""
import subprocess
import sys

import numpy as np
import pytest

from solver.io import write_csv
from stviz.cli import main
from stviz.movie import MAX_FRAMES, MAX_PIXELS
from stviz.spacetime import MARKER_RGB, PALETTE

from test_view_ops import TWO_CLIPS, two_groups

pytestmark = pytest.mark.usefixtures("rendering")

PINS = """
[[constraints]]
op = "pin"
agent = [1, 2]
clip = "a"
sample = 0

[[constraints]]
op = "drag"
agent = 4
clip = "b"
sample = 3
by = [0.5, 0.5]
"""


@pytest.fixture
def scenes(tmp_path):
    write_csv(two_groups(), tmp_path / "groups.csv")
    plain = tmp_path / "plain.toml"
    plain.write_text(TWO_CLIPS.format(threshold=0.5))
    pinned = tmp_path / "pinned.toml"
    pinned.write_text(TWO_CLIPS.format(threshold=0.5) + PINS)
    return plain, pinned


def gif_frames(path):
    from PIL import Image
    im = Image.open(path)
    out = []
    for k in range(im.n_frames):
        im.seek(k)
        out.append(np.asarray(im.convert("RGB")).astype(int))
    return out


def no_legend(img):
    """The frame with the legend's corner (lower right) blanked."""
    out = img.copy()
    h, w = img.shape[:2]
    out[int(0.6 * h):, int(0.6 * w):] = img[2, w // 2]
    return out


def near(img, rgb, tol=40):
    return (np.abs(img - np.asarray(rgb)).max(axis=2) <= tol).sum()


def test_plan_movies_draw_pins_and_drags(scenes, tmp_path):
    plain, pinned = scenes
    for scene in (plain, pinned):
        assert main(["movie", str(scene), "-o", str(tmp_path / f"{scene.stem}.gif"),
                     "--size", "480x360", "--rate", "4", "--duration", "1"]) == 0
    pin_rgb = np.array(MARKER_RGB["pinned"]) * 255
    drag_rgb = np.array(MARKER_RGB["dragged"]) * 255
    with_pins = gif_frames(tmp_path / "pinned.gif")[0]
    without = gif_frames(tmp_path / "plain.gif")[0]
    crop = lambda img: no_legend(img)
    assert near(crop(with_pins), pin_rgb) >= 20                  # two pins
    assert near(crop(with_pins), drag_rgb) >= 10                 # one drag
    assert near(crop(without), pin_rgb) == 0 and near(crop(without), drag_rgb) == 0


def _palette_colours(img):
    return sum(near(img, c, tol=12) >= 15 for c in PALETTE[:6].astype(int))


def test_movie_colour_and_time_scale_are_used(scenes, tmp_path):
    plain, _ = scenes
    runs = {}
    for name, extra in (("individual", []), ("clip", ["--colour", "clip"])):
        out = tmp_path / f"{name}.gif"
        assert main(["movie", str(plain), "-o", str(out), "--size", "480x360", "--rate", "2",
                     "--duration", "1", *extra]) == 0
        runs[name] = _palette_colours(no_legend(gif_frames(out)[0]))
    assert runs["individual"] >= 4 and runs["clip"] <= 2, runs
    tall = {}
    for ts in ("0.2", "5"):
        out = tmp_path / f"turn{ts}.gif"
        assert main(["movie", str(plain), "-o", str(out), "--mode", "turn", "--size", "480x360",
                     "--rate", "2", "--duration", "1", "--time-scale", ts]) == 0
        img = gif_frames(out)[0]
        ink = np.abs(img - img[2, 240]).max(axis=2) > 30            # not the background
        ink[int(360 * 0.6):, int(480 * 0.6):] = False       # the legend
        ink[:40] = False                                    # the time label
        ys, xs = np.nonzero(ink)
        tall[ts] = (ys.max() - ys.min()) / max(xs.max() - xs.min(), 1)
    assert tall["5"] > 1.3 * tall["0.2"], tall


@pytest.mark.parametrize("args, limit", [
    (["-o", "m.gif", "--duration", "3600", "--rate", "240"], f"{MAX_FRAMES} frames"),
    (["-o", "m.webp", "--speed", "0.001"], f"{MAX_FRAMES} frames"),
    (["-o", "m.mp4", "--duration", "3600", "--rate", "240"], f"{MAX_FRAMES} frames"),
    (["-o", "m.gif", "--size", "4000x4000", "--duration", "1"], "250 megapixels"),
    (["-o", "m.webp", "--size", "8192x8192", "--duration", "1"], "1,500 megapixels"),
])
def test_a_movie_too_large_is_refused_before_the_first_frame(scenes, tmp_path, monkeypatch, capsys,
                                                             args, limit):
    plain, _ = scenes
    monkeypatch.chdir(tmp_path)
    import stviz.spacetime as st
    monkeypatch.setattr(st, "SpaceTimeBuilder", None)            # nothing may be drawn
    assert main(["movie", str(plain), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and limit in err[0] and "limit" in err[0], err
    assert not list(tmp_path.glob("m.*"))


def test_the_limits_are_what_the_help_says(capsys):
    try:                                  # main returns the exit status (argparse's help: 0)
        assert main(["movie", "--help"]) == 0
    except SystemExit as e:
        assert e.code in (0, None)
    text = " ".join(capsys.readouterr().out.split())
    assert f"{MAX_FRAMES} frames" in text
    for suffix, px in MAX_PIXELS.items():
        assert f"{px / 1e6:.0f} for {suffix}" in text or f"{px / 1e6:.0f} megapixels for {suffix}" in text


STREAM = """
import resource, sys
from stviz.cli import main
scene = sys.argv[1]
base = ["movie", scene, "--size", "480x360", "--rate", "20"]
for out, dur in (("one.webp", "0.2"), ("many.webp", "6"), ("many.gif", "6")):
    assert main(base + ["-o", out, "--duration", dur]) == 0
    print(out, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, flush=True)
"""


def test_frames_stream_to_the_encoder(scenes, tmp_path):
    plain, _ = scenes
    r = subprocess.run([sys.executable, "-c", STREAM, str(plain)], cwd=tmp_path, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-800:]
    peak = {ln.split()[0]: float(ln.split()[1]) for ln in r.stdout.splitlines() if ln[:4] in ("one.", "many")}
    held = 121 * 480 * 360 * 3 / 2 ** 20                # 63 MB if every frame were kept
    # the peak grows by little more than the encoder's own; a GIF keeps its palette
    # frames (a byte a pixel: a third of that)
    assert peak["many.webp"] - peak["one.webp"] < 0.3 * held, peak
    assert peak["many.gif"] - peak["one.webp"] < 0.6 * held, peak
