"""solver/dev/synth.py: the synthetic groups have the shape they promise
(grid spacing kept, speed along the path, deterministic from the seed)."""
import numpy as np
import pytest

from solver.dev.synth import marching_group, two_rows


def _z(m):
    P = np.asarray(m.positions)
    return P[..., 0] + 1j * P[..., 1]


def test_two_rows_is_five_walking_at_the_speed_in_formation():
    m = two_rows(91, fps=30.0, speed=1.3)
    z = _z(m)
    assert z.shape == (91, 5) and list(m.ids) == list(range(5))
    v = np.abs(np.diff(z, axis=0)) * 30.0
    assert v == pytest.approx(np.full_like(v, 1.3))
    offsets = z - z[:, [1]]
    assert np.allclose(offsets, offsets[0])                    # a rigid formation
    assert sorted(np.round(offsets[0].real, 9)) == [-1, -1, 0, 0, 0]   # 3 in front, 2 behind


@pytest.mark.parametrize("path", ["line", "s", "arc"])
def test_marching_group_keeps_its_grid_spacing_and_turns_with_the_path(path):
    m = marching_group(9, 61, fps=10.0, spacing=1.5, path=path)
    z = _z(m)
    assert z.shape == (61, 9) and m.fps == 10.0
    d = np.abs(z[:, :, None] - z[:, None, :])
    nearest = np.sort(d, axis=2)[:, :, 1]
    assert nearest == pytest.approx(np.full_like(nearest, 1.5))   # the grid's spacing at every frame
    if path == "line":
        assert np.allclose(np.diff(z, axis=0), np.diff(z, axis=0)[0])


def test_marching_group_is_deterministic_and_jitter_bounded():
    a = _z(marching_group(4, 30, jitter=0.2, seed=3))
    b = _z(marching_group(4, 30, jitter=0.2, seed=3))
    c = _z(marching_group(4, 30, jitter=0.2, seed=4))
    base = _z(marching_group(4, 30))
    assert np.array_equal(a, b) and not np.allclose(a, c)
    dev = np.abs(a - base)
    assert dev.max() <= 0.2 * np.sqrt(8) + 1e-9 and dev.max() > 0
    assert np.allclose(_z(marching_group(4, 30, origin=(5, -2))) - base, 5 - 2j)


def test_an_unknown_path_is_refused():
    with pytest.raises(ValueError):
        marching_group(4, 10, path="zigzag")
