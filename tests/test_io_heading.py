"""solver/io/heading.py: headings follow the walking direction, hold while
standing, NaN where absent, +x for someone who never walks."""
import numpy as np
import pytest

from solver.io.heading import headings


def test_a_walk_around_a_square_turns_with_it():
    legs = [np.c_[np.linspace(0, 3, 4), np.zeros(4)], np.c_[np.full(3, 3.0), np.linspace(1, 3, 3)]]
    P = np.concatenate(legs)[:, None, :]
    h = np.degrees(headings(P, fps=1.0))[:, 0]
    assert h[:2] == pytest.approx([0.0, 0.0]) and h[-2:] == pytest.approx([90.0, 90.0])


@pytest.mark.parametrize("angle", [0.0, 30.0, 135.0, -100.0])
def test_a_straight_line_has_its_angle(angle):
    t = np.arange(10.0)[:, None]
    d = np.exp(1j * np.radians(angle))
    P = np.stack([t * d.real, t * d.imag], axis=2) * 0.1
    assert np.degrees(headings(P, fps=10.0)) == pytest.approx(np.full((10, 1), angle), abs=1e-9)


def test_standing_holds_the_last_heading_and_before_the_first_step_the_first():
    x = np.r_[0, 0, 0, 1, 2, 2, 2, 2].astype(float)
    y = np.r_[0, 0, 0, 1, 2, 2, 2, 2].astype(float)
    P = np.stack([x, y], axis=1)[:, None, :]
    h = np.degrees(headings(P, fps=1.0))[:, 0]
    assert h == pytest.approx(np.full(8, 45.0))


def test_absent_frames_are_nan_and_never_walking_faces_plus_x():
    P = np.zeros((5, 2, 2))
    P[:2, 1] = np.nan
    P[:, 1, 0] = np.r_[np.nan, np.nan, 0, 0, 1]
    h = headings(P, fps=1.0)
    assert np.all(h[:, 0] == 0.0)                             # never walks
    assert np.all(np.isnan(h[:2, 1])) and np.isfinite(h[2:, 1]).all()
    assert h.shape == (5, 2)
