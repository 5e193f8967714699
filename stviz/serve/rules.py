"""The page's rules panel: the scene's review rules (stviz.review.checks.judge
on solver.scene.measures.scene_metrics, the review's own code) measured on
the session as it is now, kept up to date after each change.

Measuring a large scene takes seconds (every frame's close pairs), so it runs
in a thread of its own (stviz.app.jobs.serve_thread) once the session has settled (no gesture, no change
for SETTLE_S); a result measured on a state that changed meanwhile is thrown
away and measured again."""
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
    """The rules of `session`, measured off the server's loop.  `poll(idle)` is
    called from the loop (never from the thread): it starts a measurement when
    the session settled on a state not measured yet, and returns True when new
    rows are ready (`rows`; `busy` while one runs, `error` when it failed)."""

    def __init__(self, session):
        self.session = session
        self.rows: list = []
        self.busy = False
        self.error = None
        self.measured = None           # the state_key of `rows`
        self._seen = (None, 0.0)       # the last key seen, and since when
        self._thread = None
        self._done = None              # (key, rows, error) from the thread

    def poll(self, idle: bool = True) -> bool:
        new = False
        if self._done is not None:
            key, rows, err = self._done
            self._done, self._thread = None, None
            if key == state_key(self.session):
                self.rows, self.error, self.measured, new = rows, err, key, True
        if self._thread is not None or not idle:
            self.busy = self._thread is not None or self.measured != state_key(self.session)
            return new
        key, now = state_key(self.session), time.monotonic()
        if key != self._seen[0]:
            self._seen = (key, now)
        if key != self.measured and now - self._seen[1] >= SETTLE_S:
            result = scene_result(self.session)          # on the loop: a consistent state
            from stviz.app.jobs import serve_thread           # the one owner of threads
            self._thread = serve_thread(lambda: self._measure(key, result), name="stviz-rules")
        self.busy = self._thread is not None or key != self.measured
        return new

    def _measure(self, key, result):
        try:
            self._done = (key, rule_rows(result), None)
        except Exception as e:                           # shown in the panel, never raised
            self._done = (key, [], f"{type(e).__name__}: {e}")

    def wait(self, timeout=60.0) -> bool:
        """Poll until the rules of the current state are measured (scripts, tests)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.poll()
            if self.measured == state_key(self.session) and self._thread is None:
                return True
            time.sleep(0.05)
        return False
