"""solver.scene.measures, the numbers of one replay: they agree with what the
replay produced, the judged motion follows the rule its docstring states,
and measuring twice gives the same numbers."""
import json
from pathlib import Path

import pytest

from solver.scene.document import load_scene
from solver.scene.measures import judged_motion, retimes, scene_metrics
from solver.scene.replay import run_scene

SCENES = Path(__file__).resolve().parent.parent / "scenes"


@pytest.fixture(scope="module")
def bumping():
    return run_scene(load_scene(SCENES / "bumping.toml"))


def test_the_numbers_are_those_of_the_replay(bumping):
    m = scene_metrics(bumping)
    assert (m["individuals"], m["frames"], m["fps"]) == \
        (bumping.motion.n_agents, bumping.motion.n_frames, bumping.motion.fps)
    stage = m["stages"][0]
    assert stage["vertices"] == bumping.stage.graph.V
    assert stage["constraints"] == len(bumping.stage.layer) == 8
    assert stage["energy_final"] == bumping.stage.editor.energy() > 0
    assert m["distortion"]["after"] == sum(s["energy_final"] for s in m["stages"])
    assert [p["op"] for p in m["postprocess"]] == [op["op"] for op in bumping.scene.post]
    assert json.dumps(m, sort_keys=True) == json.dumps(scene_metrics(bumping), sort_keys=True)


def test_the_judged_motion_is_the_solve_unless_the_postprocess_retimes(bumping):
    assert not retimes(bumping.scene)
    motion, which = judged_motion(bumping)
    assert which == "constraint solve's motion" and motion is not bumping.motion
    warped = bumping.scene.with_layers(post=[{"op": "timewarp"}])
    assert retimes(warped)
    assert retimes(bumping.scene.with_layers(post=[{"op": "postprocess"}]))
    assert not retimes(bumping.scene.with_layers(post=[{"op": "postprocess", "timewarp": False}]))
