"""The window's c / w report their result by the one rule
(solver.post.postprocess.unresolved, as stviz/commands/common.py judge_post): when a
pass left pairs closer than the threshold the status line says what remains
(pairs, closest distance, frames), never a plain success (issue 21)."""
from __future__ import annotations

import numpy as np
import pytest

from solver.motion import Motion
from solver.post.postprocess import unresolved
from stviz.app.session import Session
from stviz.view.commands import Commands, Selection


def two_groups() -> Motion:
    """Two rows of three walking through each other head on, 0.2-0.3 m apart sideways."""
    F, fps = 26, 5.0
    x = np.linspace(-3.5, 3.5, F)
    P = np.zeros((F, 6, 2))
    for k, y in enumerate([-0.8, 0.0, 0.8]):
        P[:, k] = np.column_stack([x, np.full(F, y)])
    for k, y in enumerate([-0.5, 0.3, 1.1]):
        P[:, 3 + k] = np.column_stack([-x, np.full(F, y)])
    return Motion(P, [1, 2, 3, 4, 5, 6], fps)


@pytest.mark.parametrize("kind, op", [("collisions", "collisions"), ("postprocess", "postprocess")])
def test_an_unresolved_pass_is_reported_with_what_remains(kind, op):
    ses = Session.for_motion(two_groups(), threshold=0.5)
    ses.post = [{"op": op, "max_iterations": 0}]
    cmd = Commands(ses, Selection())
    cmd.run_postprocess(kind)
    (p,) = unresolved(ses.post_result[1])
    msg = cmd.message
    assert "unresolved" in msg and "no collisions" not in msg, msg
    assert f"{p['pairs']} pair" in msg and f"closest {p['closest']:.3g} m" in msg, msg
    assert f"{len(p['frames'])} frame" in msg, msg


def test_a_resolved_pass_says_so_by_the_same_rule():
    ses = Session.for_motion(two_groups(), threshold=0.5)
    cmd = Commands(ses, Selection())
    cmd.run_postprocess("collisions")
    assert unresolved(ses.post_result[1]) == []
    assert "no collisions or penetrations left" in cmd.message and "unresolved" not in cmd.message
