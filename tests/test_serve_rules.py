"""stviz/serve/rules.py: the page's rules panel is the review's own judgement
(stviz.review.checks.judge on solver.scene.measures.scene_metrics) of the
session as it is now, measured off the server's loop once the session settled."""
import time

import numpy as np
import pytest

from serve_common import copy_scene
from stviz.serve import rules as R


@pytest.fixture
def ses(tmp_path):
    from stviz.app.session import Session
    return Session.open(copy_scene(tmp_path))


def drag(ses, by=3 + 2j):
    g = ses.graph
    v = int(g.plane(g.T // 2)[2])
    ses.drag_to({v: ses.positions[v] + by})
    ses.end_drag({v: ses.positions[v]})


def test_the_rules_are_the_reviews_of_the_saved_scene(ses, tmp_path):
    from solver.scene.measures import scene_metrics
    from solver.scene.replay import run_scene
    from solver.scene.document import load_scene
    from stviz.review.checks import judge
    drag(ses)
    ses.save()
    rows = R.rule_rows(R.scene_result(ses))
    replay = run_scene(load_scene(ses.save_path))
    want, _ = judge(scene_metrics(replay), replay.scene)
    assert [r["name"] for r in rows] == [w["name"] for w in want]
    assert [r["passed"] for r in rows] == [w["passed"] for w in want]
    from stviz.review.fmt import sig
    for r, w in zip(rows, want):
        if not isinstance(w["value"], str):
            assert r["value"].split()[0] == sig(w["value"])


def test_live_rules_measure_once_settled_and_again_after_a_change(ses, monkeypatch):
    monkeypatch.setattr(R, "SETTLE_S", 0.0)
    live = R.LiveRules(ses)
    assert live.wait(60)
    first = {r["name"]: r["value"] for r in live.rows}
    assert first and live.error is None and not live.busy
    drag(ses, by=6 - 3j)
    assert live.measured != R.state_key(ses)          # stale: the state changed
    live.poll()
    assert live.busy
    assert live.wait(60)
    second = {r["name"]: r["value"] for r in live.rows}
    assert second.keys() == first.keys() and second != first


def test_not_measured_during_a_gesture_and_a_result_of_an_older_state_is_dropped(ses, monkeypatch):
    monkeypatch.setattr(R, "SETTLE_S", 0.0)
    live = R.LiveRules(ses)
    live.poll(idle=False)
    assert live._job is None and live.busy             # waits for the gesture's end
    gate = []
    real = R.rule_rows

    def slow(result):
        while not gate:
            time.sleep(0.01)
        return real(result)
    monkeypatch.setattr(R, "rule_rows", slow)
    live.poll()
    assert live._job is not None
    drag(ses)                                           # changes while it measures
    gate.append(True)
    live._job.join(30)
    assert live.poll() is False and live.rows == []     # measured on the old state: dropped
    monkeypatch.setattr(R, "rule_rows", real)
    assert live.wait(60) and live.rows and live.measured == R.state_key(ses)


def test_a_failing_measurement_is_shown_not_raised(ses, monkeypatch):
    monkeypatch.setattr(R, "SETTLE_S", 0.0)
    monkeypatch.setattr(R, "rule_rows", lambda result: (_ for _ in ()).throw(ValueError("boom")))
    live = R.LiveRules(ses)
    assert live.wait(30)
    assert live.rows == [] and "boom" in live.error


def test_the_key_follows_positions_constraints_and_the_postprocess(ses):
    k0 = R.state_key(ses)
    assert R.state_key(ses) == k0
    drag(ses)
    k1 = R.state_key(ses)
    assert k1 != k0 and k1[1] == k0[1] + 1
    ses.undo()
    assert R.state_key(ses)[0] == k0[0]


def test_a_change_while_measuring_cancels_the_measurement_and_measures_again(ses, monkeypatch):
    from solver.errors import Cancelled
    monkeypatch.setattr(R, "SETTLE_S", 0.0)
    gate = []
    real = R.rule_rows

    def slow(result):
        while not gate:
            time.sleep(0.01)
        return real(result)
    monkeypatch.setattr(R, "rule_rows", slow)
    live = R.LiveRules(ses)
    live.poll()
    job = live._job
    assert job is not None and live.started == 1
    drag(ses)
    live.poll()                                         # stale: cancelled, not waited for
    job.join(30)
    assert job.done and isinstance(job.error, Cancelled) and not gate
    monkeypatch.setattr(R, "rule_rows", real)
    assert live.wait(60) and live.started == 2 and live.rows and live.measured == R.state_key(ses)


def test_a_paused_measurement_makes_no_progress_until_resumed(ses, monkeypatch):
    monkeypatch.setattr(R, "SETTLE_S", 0.0)
    steps = []

    def counting(result):
        while len(steps) < 400:
            steps.append(len(steps))
            time.sleep(0.002)
        return [{"name": "n", "label": "n", "value": str(len(steps)), "passed": True, "rule": "", "note": ""}]
    monkeypatch.setattr(R, "rule_rows", counting)
    live = R.LiveRules(ses)
    live.poll()
    assert wait_for_len(steps, 5)
    live.pause()
    time.sleep(0.1)                                     # it stops at its next call
    held = len(steps)
    time.sleep(0.5)
    assert len(steps) - held <= 1                       # paused: no progress
    assert live._job.paused and not live._job.done
    live.poll(idle=False)                               # a gesture: still paused
    time.sleep(0.2)
    assert len(steps) - held <= 1
    assert live.wait(60)                                # idle polls let it go on
    assert len(steps) == 400 and live.rows[0]["value"] == "400"


def wait_for_len(items, n, timeout=30.0):
    end = time.monotonic() + timeout
    while len(items) < n and time.monotonic() < end:
        time.sleep(0.01)
    return len(items) >= n


def test_a_pause_is_bounded_so_a_paused_worker_never_deadlocks_the_page(monkeypatch):
    from stviz.app.jobs import Yielding
    monkeypatch.setattr(Yielding, "PAUSE_MAX_S", 0.05)
    steps, go = [], []

    def work():
        while not go:
            time.sleep(0.001)
        for k in range(5):
            steps.append(k)
        return "done"
    job = Yielding(work)
    job.pause()                              # never resumed: it still ends, one call a pause
    go.append(True)
    job.join(30)
    assert job.done and job.result == "done" and steps == list(range(5))
