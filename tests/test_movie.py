"""`stviz movie`: a plan-view playback and a turn around the stack, as .gif and .mp4."""
import numpy as np
import pytest

from solver.io import write_csv
from stviz.cli import main
from stviz.movie import frame_times

from test_view_ops import TWO_CLIPS, two_groups

pytestmark = pytest.mark.usefixtures("rendering")


@pytest.fixture
def scene(tmp_path):
    write_csv(two_groups(), tmp_path / "groups.csv")
    p = tmp_path / "scene.toml"
    p.write_text(TWO_CLIPS.format(threshold=0.5))
    return p


def test_plan_playback_gif_moves_the_crowd_through_time(scene, tmp_path, capsys):
    from PIL import Image
    out = tmp_path / "plan.gif"
    assert main(["movie", str(scene), "-o", str(out), "--size", "160x120", "--rate", "6",
                 "--duration", "1.5"]) == 0
    assert "wrote" in capsys.readouterr().out
    im = Image.open(out)
    frames = []
    for k in range(im.n_frames):
        im.seek(k)
        frames.append(np.asarray(im.convert("RGB"), float))
    assert len(frames) == 10 and frames[0].shape == (120, 160, 3)
    assert frames[0].std() > 10                                   # not blank
    assert np.abs(frames[0] - frames[-1]).mean() > 1.0           # the discs moved


def test_turn_mp4_is_a_real_video(scene, tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "turn.mp4"
    assert main(["movie", str(scene), "-o", str(out), "--mode", "turn", "--size", "160x120",
                 "--rate", "8", "--duration", "1"]) == 0
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(120, 160, 3).astype(float) for f in reader]
    assert meta["size"] == (160, 120) and len(frames) == 9
    assert np.abs(frames[0] - frames[4]).mean() > 1.0            # the camera turned


def test_bad_movie_options_are_one_line_errors(scene, tmp_path, capsys):
    assert main(["movie", str(scene), "-o", str(tmp_path / "m.avi")]) == 2
    assert main(["movie", str(scene), "-o", str(tmp_path / "m.gif"), "--rate", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len([e for e in err if "error:" in e]) == 2 and "--rate" in err[-1]
    assert not (tmp_path / "m.gif").exists()


def test_frame_times_span_the_scene_at_the_speed_asked():
    class G:
        times = np.array([0.0, 1.0, 2.0, 3.0])
    t = frame_times(G, fps=10, speed=2.0)
    assert t[0] == 0.0 and t[-1] == 3.0 and len(t) == 16
