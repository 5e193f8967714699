"""solver.clip: a clip's placement is a rigid transform and its inverse, and a
clip never changes once made."""
import dataclasses

import numpy as np
import pytest

from solver.clip import Clip
from solver.dev.synth import two_rows
from solver.errors import StvizError
from solver.motion import as_complex


def test_to_local_undoes_to_world():
    c = Clip(two_rows(), "walk", start=7, translation=(3.0, -2.0), angle=0.7)
    z = as_complex(c.motion.positions)
    assert np.allclose(c.to_local(c.to_world(z)), z, equal_nan=True)
    # the transform is rigid: distances within a frame are kept
    w = c.to_world(z[0])
    assert np.allclose(np.abs(w[:, None] - w[None]), np.abs(z[0][:, None] - z[0][None]))


def test_moved_rotates_about_the_centroid_and_shifts_frames():
    c = Clip(two_rows(), "walk")
    m = c.moved(rotate=np.pi / 2, shift=5)
    before, after = as_complex(c.placed().positions), as_complex(m.placed().positions)
    assert np.isclose(np.nanmean(before), np.nanmean(after))
    assert m.start == c.start + 5 and m.stop == c.stop + 5
    assert c.angle == 0.0                                  # the original is untouched


def test_a_clip_is_frozen_and_checks_its_fields():
    c = Clip(two_rows(), "walk")
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.start = 3
    with pytest.raises(StvizError, match="angle"):
        Clip(two_rows(), "walk", angle=float("nan"))
    with pytest.raises(StvizError, match="clip name"):
        Clip(two_rows(), "")
