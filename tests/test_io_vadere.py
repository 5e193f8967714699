"""solver.io.vadere: event-driven footsteps sampled linearly at the given rate
(PedPy's rule: frames from ceil(t_first fps) to floor(t_last fps)), measured;
the required fps and bad steps named."""
import numpy as np
import pytest

from solver.errors import StvizError
from solver.io.vadere import looks_like, read_vadere

pytest.importorskip("pedpy")

TRAJ = """#IDXSTART=1
pedestrianId simTime endTime-PID1 startX-PID1 startY-PID1 endX-PID1 endY-PID1
1 0.0 0.4 0.0 0.0 0.4 0.0
1 0.4 0.8 0.4 0.0 0.8 0.0
1 0.8 1.2 0.8 0.0 1.2 0.0
2 0.2 0.6 5 5 5 5.4
2 0.6 1.0 5 5.4 5 5.8
"""


def traj(tmp_path, text=TRAJ):
    p = tmp_path / "postvis.traj"
    p.write_text(text)
    return p


@pytest.mark.filterwarnings("ignore")
def test_steps_are_sampled_linearly_at_the_rate(tmp_path):
    m = read_vadere(traj(tmp_path), fps=10)
    assert m.ids == [1, 2] and m.fps == 10 and m.n_frames == 9      # 0.0 .. 0.8 s
    assert np.allclose(m.positions[:, 0, 0], np.arange(9) / 10)       # 1 m/s along x
    assert np.array_equal(np.nonzero(m.present[:, 1])[0], [2, 3, 4, 5, 6])   # 0.2 .. 0.6 s
    assert np.allclose(m.positions[2:7, 1, 1], 5 + np.arange(5) / 10)
    slow = read_vadere(traj(tmp_path), fps=5)
    assert slow.n_frames == 5 and np.allclose(slow.positions[:, 0, 0], np.arange(5) / 5)


def test_fps_is_required_and_bad_steps_are_named(tmp_path):
    with pytest.raises(StvizError, match=r"postvis\.traj: .*carry no frame rate; pass fps"):
        read_vadere(traj(tmp_path))
    bad = "pedestrianId simTime startX startY\n1 0.0 0 0\n1 0.0 1 1\n"
    with pytest.raises(StvizError, match=r"pedestrian 1: simTime repeats 0 \(data rows 1 and 2\)"):
        read_vadere(traj(tmp_path, bad), fps=10)
    back = "pedestrianId simTime startX startY\n1 1.0 0 0\n1 0.5 1 1\n"
    with pytest.raises(StvizError, match=r"pedestrian 1: simTime goes back from 1"):
        read_vadere(traj(tmp_path, back), fps=10)


def test_looks_like():
    assert looks_like("", "x.TRAJ")
    assert looks_like("#c\npedestrianId simTime startX startY\n", "x.txt")
    assert not looks_like("frame agent x y\n", "x.txt")
