"""stviz.review.checks: each rule holds on a value at its bound and breaks just
past it, with the measured value in the verdict; the info rows carry the
metrics' numbers in the units they name.  The metrics are a real scene's
(solver.scene.measures.scene_metrics of a tiny synthetic crowd), then pushed
across each bound."""
import copy
from types import SimpleNamespace

import pytest

from solver.dev.synth import marching_group
from solver.io import write_csv
from solver.scene.document import load_scene
from solver.scene.measures import scene_metrics
from solver.scene.replay import run_scene
from stviz.review import checks
from stviz.review.checks import RESIDUAL_MAX, RULES, SPEED_JUMP_MAX, judge

SCENE = """
[scene]
name = "walkers"
sample_every = 10
threshold = 0.5

[[clips]]
name = "walkers"
source = "w.csv"
fps = 10

[[constraints]]
op = "pin"
agent = "all"
sample = 0

[[post]]
op = "collisions"
"""

PLAIN = SimpleNamespace(obstacles=[])


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    d = tmp_path_factory.mktemp("checks")
    write_csv(marching_group(5, 41, fps=10, spacing=1.2, columns=5, jitter=0.05, seed=2), d / "w.csv")
    (d / "s.toml").write_text(SCENE)
    return scene_metrics(run_scene(load_scene(d / "s.toml")))


def _rules(m, scene=PLAIN):
    rules, _ = judge(m, scene)
    return {r["name"]: r for r in rules}


def test_a_held_crowd_passes_every_rule_and_each_verdict_is_complete(measured):
    rules, info = judge(measured, PLAIN)
    assert [r["name"] for r in rules] == ["constraints", "clearance", "postprocess", "smoothness"]
    assert all(r["passed"] is True for r in rules)
    for r in rules:
        label, unit, meaning, rule = RULES[r["name"]]
        assert (r["label"], r["unit"], r["meaning"], r["rule"]) == (label, unit, meaning, rule)
    assert {i["name"] for i in info} <= set(checks.INFO)


@pytest.mark.parametrize("residual,passed", [(RESIDUAL_MAX, True), (0.5 * RESIDUAL_MAX, True),
                                             (1.001 * RESIDUAL_MAX, False), (0.3, False)])
def test_constraint_residual_bound_is_inclusive_and_the_worst_stage_decides(measured, residual, passed):
    m = copy.deepcopy(measured)
    m["stages"] = [dict(m["stages"][0], constraint_residual=0.0),
                   dict(m["stages"][0], constraint_residual=residual)]
    r = _rules(m)["constraints"]
    assert r["passed"] is passed and r["value"] == residual and r["unit"] == "m"


def test_no_stage_no_constraint_rule(measured):
    m = copy.deepcopy(measured)
    m["stages"] = []
    assert "constraints" not in _rules(m)


def test_new_close_pairs_fail_with_their_count_and_a_note_naming_them(measured):
    m = copy.deepcopy(measured)
    m["clearance"]["source"].update(frames=3, new_frames=3, new_pairs=2, closest_new=0.123)
    r = _rules(m)["clearance"]
    assert r["passed"] is False and r["value"] == 3
    assert "2 pairs on 3 frames" in r["note"] and "0.123 m" in r["note"] and "0.5 m" in r["note"]
    m["clearance"]["source"].update(new_frames=1, new_pairs=1)
    assert "1 pair on 1 frame came" in _rules(m)["clearance"]["note"]


def test_pairs_the_source_already_had_pass_and_the_note_says_so(measured):
    m = copy.deepcopy(measured)
    m["clearance"]["source"].update(frames=4, new_frames=0, pairs=1, closest=0.2, most_closer=0.015)
    r = _rules(m)["clearance"]
    assert r["passed"] is True and r["value"] == 0
    assert r["note"].startswith("4 frames have a pair below 0.5 m (closest 0.2 m); that pair was")
    assert "none more than 1.5 cm closer" in r["note"]


def test_a_retimed_edit_counts_every_frame_below_the_threshold(measured):
    m = copy.deepcopy(measured)
    m["clearance"]["source"] = None
    m["clearance"].update(collision_frames=2, min_pair_distance=0.31)
    r = _rules(m)["clearance"]
    assert r["passed"] is False and r["value"] == 2 and "Re-timed" in r["note"] and "0.31 m" in r["note"]
    m["clearance"]["collision_frames"] = 0
    assert _rules(m)["clearance"]["passed"] is True


def test_obstacle_rule_only_for_scenes_with_obstacles(measured):
    m = copy.deepcopy(measured)
    m["clearance"].update(penetration_frames=5, max_obstacle_depth=0.07)
    assert "obstacles" not in _rules(m)
    r = _rules(m, SimpleNamespace(obstacles=["a wall"]))["obstacles"]
    assert r["passed"] is False and r["value"] == 5 and r["note"] == "Deepest 0.07 m inside."
    m["clearance"]["penetration_frames"] = 0
    assert _rules(m, SimpleNamespace(obstacles=["a wall"]))["obstacles"]["passed"] is True


@pytest.mark.parametrize("reason,passed", [("resolved", True), ("stuck", True), ("iterations", False),
                                           ("diverged", False)])
def test_postprocess_passes_only_resolved_or_stuck(measured, reason, passed):
    m = copy.deepcopy(measured)
    m["postprocess"] = [dict(m["postprocess"][0], reason="resolved"),
                        dict(m["postprocess"][0], reason=reason, passes=3)]
    r = _rules(m)["postprocess"]
    assert r["passed"] is passed
    assert r["value"] == f"collisions: resolved after 0 passes; collisions: {reason} after 3 passes"


def test_no_postprocess_no_postprocess_rule(measured):
    m = copy.deepcopy(measured)
    m["postprocess"] = []
    assert "postprocess" not in _rules(m)


@pytest.mark.parametrize("plane,ratio,passed", [
    (SPEED_JUMP_MAX, 5.0, True),                      # at the bound: holds
    (SPEED_JUMP_MAX * 1.01, 5.0, False),              # just past it, and a big jump against the source
    (3.0, SPEED_JUMP_MAX, True),                      # popping, but no worse than the source's jumps
    (3.0, SPEED_JUMP_MAX * 1.01, False)])
def test_smoothness_holds_on_either_ratio_at_its_bound(measured, plane, ratio, passed):
    m = copy.deepcopy(measured)
    m["smoothness"].update(plane_ratio=plane, ratio=ratio)
    r = _rules(m)["smoothness"]
    assert r["passed"] is passed and r["value"] == plane
    assert r["note"].startswith("Judged on the constraint solve's motion")
    assert ("time warp would restore" in r["note"]) is (passed and ratio > SPEED_JUMP_MAX)


def test_info_rows_carry_the_metrics_in_their_units(measured):
    _, info = judge(measured, PLAIN)
    row = {i["name"]: i for i in info}
    assert row["individuals"]["value"] == 5 and row["frames"]["value"] == 41
    assert row["duration"]["value"] == pytest.approx(4.0) and row["duration"]["unit"] == "s"
    st = measured["stages"][0]
    assert row["scale_error_final"]["value"] == pytest.approx(100 * st["scale_error_final"])
    assert row["scale_error_final"]["unit"] == "%"
    assert row["closest"]["value"] == measured["clearance"]["min_pair_distance"]
    assert row["vertices"]["value"] == 25 and row["planes"]["value"] == 5
    assert row["passes"]["value"] == 0
    m = copy.deepcopy(measured)
    m["speed_ratio"]["individuals"] = 0
    assert "speed_ratio_mean" not in {i["name"] for i in judge(m, PLAIN)[1]}
