"""The page's rules panel: the scene's review rules (stviz.review.checks.judge
on solver.scene.measures.scene_metrics, the review's own code) measured on
the session as it is now, kept up to date after each change.

Measuring a large scene takes seconds (every frame's close pairs), so it runs
in a worker that gives way to the page (stviz.app.jobs.Yielding) once the
session has settled (no gesture, no change for SETTLE_S), at any size; a
measurement of a state that changed meanwhile is cancelled and measured again."""
from __future__ import annotations

import time

from stviz.review.fmt import sig

SETTLE_S = 0.5          # the session unchanged this long before it is measured


def scene_result(session):
    """The session's state as the replay's result (solver.scene.replay.SceneResult):
    the composed timeline, the constraint stage, and the postprocess when it is
    up to date with them."""
    from solver.scene.replay import SceneResult
    post = session.post_result if session.post_result is not None and not session.stale else None
    doc = session.document()
    return SceneResult(doc, session.timeline_before.motion(), session.timeline_before, session.stage,
                       post[0] if post else session.timeline(), post[1] if post else [])


def rule_rows(result) -> list[dict]:
    """The review's rules of `result` as the panel's rows: name, label, value (text,
    with its unit), passed, rule, note."""
    from solver.scene.measures import scene_metrics
    from stviz.review.checks import judge
    rules, _ = judge(scene_metrics(result), result.scene)
    rows = []
    for r in rules:
        v = r["value"]
        text = v if isinstance(v, str) else sig(v)
        unit = r["unit"]
        rows.append({"name": r["name"], "label": r["label"],
                     "value": f"{text} {unit}".strip() if not isinstance(v, str) else text,
                     "passed": bool(r["passed"]), "rule": r["rule"], "note": r["note"]})
    return rows


def state_key(session) -> tuple:
    """What the rules depend on: the solved positions, the constraints and the
    postprocess (equal keys: the same rules)."""
    import hashlib
    return (hashlib.sha1(session.positions.tobytes()).hexdigest(), session.n_constraints,
            session.stale, len(session.post), id(session.post_result), id(session.stage))


class LiveRules:
    """The rules of `session`, measured off the server's loop at any size.
    `poll(idle)` is called from the loop (never from the worker): it starts a
    measurement when the session settled on a state not measured yet, and
    returns True when new rows are ready (`rows`; `busy` while one runs or is
    due, `error` when it failed).

    The measurement (seconds on a large scene: every frame's close pairs) runs in
    a stviz.app.jobs.Yielding worker, which gives way to the page: `pause()` (any
    mouse event, any page action) stops it where it is, without the interpreter
    lock, so a gesture never waits for it; a poll while idle lets it go on, and a
    change of the session cancels it (its answer would be thrown away)."""

    def __init__(self, session):
        self.session = session
        self.rows: list = []
        self.busy = False
        self.error = None
        self.measured = None           # the state_key of `rows`
        self._seen = (None, 0.0)       # the last key seen, and since when
        self._job = None               # the running measurement (stviz.app.jobs.Yielding)
        self._job_key = None           # ... of this state
        self.started = 0               # measurements started (scripts, tests)

    def pause(self):
        """The page is handling an event: the measurement waits."""
        if self._job is not None:
            self._job.pause()

    def poll(self, idle: bool = True) -> bool:
        from solver.errors import Cancelled
        new = False
        key = state_key(self.session)
        job = self._job
        if job is not None and job.done:
            self._job = None
            if self._job_key == key and not isinstance(job.error, Cancelled):
                e = job.error
                self.rows = job.result if e is None else []
                self.error = None if e is None else f"{type(e).__name__}: {e}"
                self.measured, new = key, True
        elif job is not None:
            if self._job_key != key:
                job.cancel()                             # stale: its rows would be dropped
            elif idle:
                job.resume()
            else:
                job.pause()
        now = time.monotonic()
        if key != self._seen[0]:
            self._seen = (key, now)
        if self._job is None and idle and key != self.measured and now - self._seen[1] >= SETTLE_S:
            result = scene_result(self.session)          # on the loop: a consistent state
            from stviz.app.jobs import Yielding          # the one owner of threads
            self._job, self._job_key = Yielding(lambda: rule_rows(result), name="stviz-rules"), key
            self.started += 1
        self.busy = self._job is not None or key != self.measured
        return new

    def wait(self, timeout=60.0) -> bool:
        """Poll until the rules of the current state are measured (scripts, tests)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.poll()
            if self.measured == state_key(self.session) and self._job is None:
                return True
            time.sleep(0.05)
        return False
