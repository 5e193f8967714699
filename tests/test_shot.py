"""Off-screen shots: every camera preset draws the scene, matching stored references.

Regenerate the references (tests/reference/*.png) after an intended change of
the drawing with:  STVIZ_UPDATE_REFERENCE=1 python -m pytest tests/test_shot.py
"""
import ctypes.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyvista")
from PIL import Image  # noqa: E402

from solver import Editor, MotionGraph  # noqa: E402
from solver.io import write_csv  # noqa: E402
from solver.dev.synth import marching_group  # noqa: E402
from stviz.cli import main  # noqa: E402
from stviz.spacetime import BACKGROUND, PRESETS, DrawOptions  # noqa: E402
from stviz.shot import render_image  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = Path(__file__).parent / "reference"
UPDATE = os.environ.get("STVIZ_UPDATE_REFERENCE") == "1"
SIZE = (200, 150)
# Mean |difference| per channel in 0..255 grey levels.  A re-render on this machine
# differs by 0; leaving out one mesh (tubes, obstacles, the edited tubes alone,
# formation edges) costs 0.3 to 4.  References are made on the project's machine
# kind (the one CI runs on); another GL driver may need them regenerated.
TOLERANCE = 0.25
OBSTACLES = [{"type": "circle", "center": [6.0, 3.5], "radius": 1.2},
             {"type": "polygon", "points": [[1.0, -5.0], [3.0, -5.0], [3.0, -3.5], [1.0, -3.5]]}]


pytestmark = pytest.mark.usefixtures("rendering")


def motion():
    return marching_group(6, 61, fps=10, path="s", spacing=2.0, jitter=0.05, seed=1)


@pytest.fixture(scope="module")
def edited():
    g = MotionGraph(motion())
    ed = Editor(g)
    ed.pin(0, 0)
    ed.pin(5, 0)
    v = g.vertex(2, g.T - 1)
    ed.drag(2, g.T - 1, (g.pos[v].real, g.pos[v].imag + 4.0))
    ed.solve()
    return g, ed.positions


def shoot(edited, preset, **kw):
    g, pos = edited
    return render_image(g, pos, OBSTACLES, DrawOptions(), preset, SIZE, **kw)


def difference(a, b) -> float:
    return float(np.mean(np.abs(a.astype(float) - b.astype(float))))


def reference(name, img):
    path = REFERENCE / f"{name}.png"
    if UPDATE:
        REFERENCE.mkdir(exist_ok=True)
        Image.fromarray(img).save(path)
    if not path.exists():
        pytest.fail(f"no reference {path}; make it with STVIZ_UPDATE_REFERENCE=1")
    return np.asarray(Image.open(path).convert("RGB"))


def non_background(img) -> float:
    bg = np.round(np.array(BACKGROUND) * 255)
    return float(np.mean(np.abs(img[..., :3].astype(float) - bg).max(axis=2) > 12))


@pytest.mark.parametrize("preset", PRESETS)
def test_preset_draws_the_scene_and_matches_its_reference(edited, preset):
    img = shoot(edited, preset)
    assert img.shape == (SIZE[1], SIZE[0], 3)
    assert img.std() > 20
    assert non_background(img) > 0.08
    diff = difference(img, reference(preset, img))
    assert diff < TOLERANCE, f"{preset}: mean difference {diff:.3f} from tests/reference/{preset}.png"


def test_missing_mesh_fails_comparison(edited):
    ref = reference("iso", shoot(edited, "iso")) if not UPDATE else None
    if ref is None:
        pytest.skip("updating references")
    without_tubes = shoot(edited, "iso", hide=("original", "edited"))
    without_obstacles = shoot(edited, "iso", hide=("obstacles", "obstacle_slice"))
    assert difference(without_tubes, ref) > 3 * TOLERANCE
    assert difference(without_obstacles, ref) > 3 * TOLERANCE
    assert difference(shoot(edited, "iso"), ref) < TOLERANCE        # the same scene passes


def test_original_tubes_are_blue_and_edited_white(edited):
    full = shoot(edited, "top").astype(int)
    for hidden, colour in (("original", "blue"), ("edited", "white")):
        without = shoot(edited, "top", hide=(hidden,)).astype(int)
        where = np.abs(full - without).max(axis=2) > 40          # pixels that tube drew
        assert where.mean() > 0.005
        r, g, b = (full[where][:, k].mean() for k in range(3))
        if colour == "blue":
            assert b > r + 60 and b > g + 30
        else:
            assert min(r, g, b) > 100 and max(r, g, b) - min(r, g, b) < 40    # bright, neutral


def test_slice_shows_one_plane_only(edited):
    g, pos = edited
    img = {}
    for t in (g.times[1], g.times[-2]):
        img[t] = render_image(g, pos, (), DrawOptions(time=t), "slice", SIZE)
    a, b = img.values()
    assert difference(a, b) > 3 * TOLERANCE            # another time, another slice


def test_transparent_background(edited):
    img = shoot(edited, "iso", transparent=True)
    assert img.shape == (SIZE[1], SIZE[0], 4)
    alpha = img[..., 3]
    assert alpha[0, 0] == 0 and np.mean(alpha == 0) > 0.3 and np.mean(alpha == 255) > 0.05


def test_shot_cli_writes_a_png_of_the_size_asked(tmp_path):
    src = tmp_path / "group.csv"
    write_csv(motion(), src)
    out = tmp_path / "out.png"
    assert main(["shot", str(src), "--fps", "10", "-o", str(out), "--size", "160x120",
                 "--preset", "side", "--no-edges"]) == 0
    img = np.asarray(Image.open(out))
    assert img.shape[:2] == (120, 160) and img.std() > 10


def test_shot_cli_names_a_missing_scene(tmp_path, capsys):
    missing = tmp_path / "nope.csv"
    assert main(["shot", str(missing), "-o", str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err
    assert str(missing) in err and err.count("\n") == 1


def test_view_without_display_says_so(monkeypatch, capsys, tmp_path):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("VTK_DEFAULT_OPENGL_WINDOW", raising=False)
    src = tmp_path / "group.csv"
    write_csv(motion(), src)
    assert main(["view", str(src), "--fps", "10"]) == 2
    err = capsys.readouterr().err
    assert "display" in err and err.count("\n") == 1


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None, reason="OSMesa is installed")
def test_no_rendering_backend_exits_2_naming_what_to_install(tmp_path):
    src = tmp_path / "group.csv"
    write_csv(motion(), src)
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkOSOpenGLRenderWindow",
               PYTHONPATH=str(ROOT))
    env.pop("DISPLAY", None)
    r = subprocess.run([sys.executable, "-m", "stviz", "shot", str(src), "--fps", "10",
                        "-o", str(tmp_path / "o.png")], env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2
    assert "install" in r.stderr and r.stderr.count("\n") == 1
    assert not (tmp_path / "o.png").exists()
