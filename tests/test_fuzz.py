"""Issue 10: Hypothesis fuzz of the boundary.  Whatever the bytes of a trajectory
file or the content of a scene, the answer is a Motion / Scene or one
StvizError -- never another exception, never a hang (bounded examples,
deterministic seed).  The reader's two paths (pandas' C parser for large
blocks, the csv module line by line) must agree on every input."""
import gzip

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import solver.io.csv as csvmod
import solver.io.ethucy as ethmod
from solver import StvizError
from solver.io import read_motion
from solver.scene.schema import COMPOSE_OPS, CONSTRAINT_OPS, POST_OPS, scene_from_doc

FUZZ = settings(derandomize=True, database=None, max_examples=200, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

# -- trajectory files ---------------------------------------------------------------------------
NUMBERS = st.one_of(
    st.integers(-3, 40).map(str),
    st.floats(allow_nan=True, allow_infinity=True, width=64).map(repr),
    st.sampled_from(["nan", "inf", "-inf", "1e400", "-0", "0.0", "1e-10", "2e-10", "9.3e18", "1e300",
                     "1_000", " 7 ", "+3", ".5", "5.", "0x10", "NA", "", "1,5", "١",
                     "7" * 5000, "\u00a01", "\uff11", "1e5_0", "\"7\""]),
)
TOKENS = st.one_of(NUMBERS, st.text(max_size=6), st.sampled_from(['"', '"a,b"', "\x1b[31m", "\x00", "a b"]))
SEPARATORS = st.sampled_from([",", " ", "\t", ", ", ",,"])
HEADERS = st.sampled_from(["frame,agent,x,y\n", "x,y,frame,agent,speed\n", "frame,agent,x\n",
                           "frame, agent ,X,y\n", "1,2,3,4\n", "", "\n\n"])
ROW = st.tuples(st.integers(0, 12), st.sampled_from(["1", "2", "3", "007", "7", "bob", "3.0"]),
                NUMBERS, NUMBERS)


def _rarely(draw, odds):
    """True about one time in `odds` (shrinking towards False)."""
    return draw(st.sampled_from([False] * (odds - 1) + [True]))


def _sometimes(draw, good, bad, odds=8):
    """Mostly a plausible value, one time in `odds` a hostile one."""
    return draw(bad) if _rarely(draw, odds) else draw(good)


@st.composite
def trajectory_files(draw):
    """(name, bytes): a plausible file -- header, individuals present over runs of
    frames, CSV or whitespace -- with sparse damage (a field replaced, dropped or
    added, a row repeated), line endings, BOM, gzip, or now and then pure noise."""
    csv_like = draw(st.booleans())
    sep = "," if csv_like else draw(st.sampled_from([" ", "\t", "  "]))
    ids = draw(st.lists(st.sampled_from(["1", "2", "3", "007", "7", "bob", "3.0", "12"]),
                        min_size=1, max_size=4, unique=True))
    stride = draw(st.sampled_from([1, 10, 0.5]))
    rows = []
    for a in ids:
        lo = draw(st.integers(0, 5))
        for f in range(lo, lo + draw(st.integers(1, 6))):
            x = _sometimes(draw, st.floats(-50, 50).map(repr), NUMBERS)
            y = _sometimes(draw, st.floats(-50, 50).map(repr), NUMBERS)
            rows.append([repr(f * stride) if stride != 1 else str(f), a, x, y])
    rows.sort(key=lambda r: float(r[0]))
    lines = []
    for parts in rows:
        if _rarely(draw, 12):                                  # damage
            k = draw(st.integers(0, 3))
            how = draw(st.integers(0, 3))
            if how == 0:
                parts.pop(k)
            elif how == 1:
                parts.append(draw(TOKENS))
            elif how == 2:
                parts[k] = draw(TOKENS)
            else:
                lines.append(sep.join(parts))
        lines.append(sep.join(parts))
    end = draw(st.sampled_from(["\n", "\n", "\r\n", "\r"]))
    header = _sometimes(draw, st.just("frame,agent,x,y\n"), HEADERS, 4) if csv_like else ""
    text = header + end.join(lines) + draw(st.sampled_from(["", end, end + end]))
    data = text.encode("utf-8", "replace")
    if _rarely(draw, 8):
        data = b"\xef\xbb\xbf" + data
    if _rarely(draw, 16):
        data = draw(st.binary(max_size=200))
    name = draw(st.sampled_from(["t.csv", "t.txt", "t"]))
    if _rarely(draw, 5):
        data, name = gzip.compress(data), name + ".gz"
    return name, data


def _outcome(path, fps):
    try:
        m = read_motion(path, fps=fps, max_rows=1000)
    except StvizError as e:
        return ("error", str(e))
    assert np.isfinite(m.positions[m.present]).all()
    return ("motion", m.positions.tobytes(), list(map(str, m.ids)), m.frame0, m.fps)


@FUZZ
@given(trajectory_files(), st.sampled_from([10, 10, 2.5, None, 1e300]))
def test_read_motion_fuzz_only_stviz_errors_and_both_paths_agree(tmp_path, monkeypatch, file, fps):
    name, data = file
    p = tmp_path / name
    p.write_bytes(data)
    slow = _outcome(p, fps)
    with monkeypatch.context() as mp:                 # every block through pandas' C parser
        mp.setattr(csvmod, "FAST_BYTES", 1)
        mp.setattr(ethmod, "FAST_BYTES", 1)
        fast = _outcome(p, fps)
    assert fast == slow


# -- scenes ------------------------------------------------------------------------------------
VALUES = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-2, 60), st.integers(-2 ** 70, 2 ** 70),
              st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([1e300, -1e300, 0.5]),
              st.text(max_size=8), st.sampled_from(["all", "zara", "pin", "rigid", "false", "a\x1bb"])),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)),
    max_leaves=8)
OPS = sorted(set(COMPOSE_OPS) | set(CONSTRAINT_OPS) | set(POST_OPS))
ENTRY_KEYS = sorted({"agent", "sample", "frame", "at", "by", "clip", "velocity", "other", "offset",
                     "point", "direction", "clips", "names", "name", "agents", "start", "shift",
                     "translation", "angle", "rotate", "about", "alpha", "beta", "match", "align",
                     "threshold", "obstacles", "timewarp", "sample_every", "max_rows", "fps"})


def _table(keys):
    return st.dictionaries(st.sampled_from(keys), VALUES, max_size=4)


GOOD = {
    "agent": st.sampled_from([1, 2, "all", [1, 3], "3"]), "sample": st.integers(0, 6),
    "at": st.sampled_from([[0.0, 1.0], [[0, 0], [1, 1]]]),
    "by": st.just([0.5, 0.0]), "velocity": st.just([1.0, 0.0]), "other": st.sampled_from([2, 4]),
    "offset": st.just([1.0, 0.0]), "point": st.just([0.0, 0.0]), "direction": st.just([1.0, 0.0]),
    "clip": st.just("walk"), "clips": st.just(["walk", "walk2"]), "names": st.just(["a", "b"]),
    "name": st.sampled_from(["walk", "n"]), "agents": st.just([1, 2]), "start": st.integers(0, 20),
    "shift": st.integers(-5, 5), "translation": st.just([1.0, 2.0]), "angle": st.just(0.3),
    "threshold": st.just(0.3), "sample_every": st.integers(1, 3), "fps": st.just(2.5),
    "clearance": st.just(0.1), "timewarp": st.booleans(), "max_iterations": st.just(5),
    "frame": st.sampled_from([0, 20, 40, 70]),
    "window": st.just([0, 8]), "interpolate": st.booleans(), "format": st.just("ethucy"),
    "type": st.just("circle"), "center": st.just([1.0, 1.0]), "radius": st.just(0.5),
    "alpha": st.just(1.0), "beta": st.just(0.5), "alpha2": st.just(1.0), "beta2": st.just(0.0),
    "scale_compensation": st.booleans(), "points": st.just([[3, 3], [4, 3], [4, 4]]),
    "prune_factor": st.just(3.0), "removed_edges": st.just([[1, 2, 0]]),
    "added_edges": st.just([[1, 4, 1]]), "description": st.just("fuzz"),
}


def _table(keys):
    """A table of some of `keys`, each value mostly plausible, sometimes hostile."""
    @st.composite
    def make(draw):
        out = {}
        for k in draw(st.lists(st.sampled_from(keys), max_size=5, unique=True)):
            out[k] = _sometimes(draw, GOOD.get(k, VALUES), VALUES, 12)
        return out
    return make()


@st.composite
def scene_docs(draw, source):
    def entry(ops):
        """An entry of one of `ops`: its required keys and some optional ones
        (constraints: sample or frame), values mostly plausible."""
        @st.composite
        def make(draw2):
            op = draw2(st.sampled_from(ops))
            if op in CONSTRAINT_OPS:
                req, opt = CONSTRAINT_OPS[op]
                req = set(req) | {draw2(st.sampled_from(["sample", "frame"]))}
                opt = set(opt) - {"sample", "frame"}
            elif op in COMPOSE_OPS:
                req, opt = COMPOSE_OPS[op][1:]
            else:
                req, opt = set(), {"threshold", "clearance", "timewarp", "max_iterations", "fps"}
            keys = sorted(req) + draw2(st.lists(st.sampled_from(sorted(opt) or ["op"]), max_size=2,
                                                unique=True))
            if _rarely(draw2, 10):
                keys.append(draw2(st.sampled_from(ENTRY_KEYS)))
            e = {"op": _sometimes(draw2, st.just(op), VALUES, 12)}
            for k in keys:
                if k != "op":
                    e[k] = _sometimes(draw2, GOOD.get(k, VALUES), VALUES, 10)
            return e
        return make()

    @st.composite
    def clip(draw2):
        c = draw2(_table(["name", "fps", "window", "agents", "start", "translation", "angle",
                          "interpolate", "format"]))
        if not _rarely(draw2, 20):
            c["source"] = _sometimes(draw2, st.just(str(source)), VALUES, 12)
        return c
    clip = clip()
    doc = {"scene": draw(_table(["name", "sample_every", "fps", "threshold", "description"])),
           "clips": draw(VALUES) if _rarely(draw, 10) else draw(st.lists(clip, min_size=1, max_size=2))}
    @st.composite
    def obstacle(draw2):
        kind = _sometimes(draw2, st.sampled_from(["circle", "polygon"]), VALUES, 10)
        keys = {"circle": ["center", "radius"], "polygon": ["points"]}.get(
            kind if isinstance(kind, str) else None, ["center"])
        o = {"type": kind, **{k: _sometimes(draw2, GOOD[k], VALUES, 10) for k in keys}}
        if _rarely(draw2, 10):
            o.update(draw2(_table(["name", "radius", "points", "colour"])))
        return o
    for key, strat in (("obstacles", st.lists(obstacle(), max_size=2)),
                       ("graph", _table(["prune_factor", "removed_edges", "added_edges", "sample_every"])),
                       ("solver", _table(["alpha", "beta", "alpha2", "beta2", "scale_compensation"])),
                       ("compose", st.lists(entry(sorted(COMPOSE_OPS)), max_size=2)),
                       ("constraints", st.lists(entry(sorted(CONSTRAINT_OPS)), max_size=3)),
                       ("post", st.lists(entry(sorted(POST_OPS)), max_size=1))):
        if draw(st.booleans()) or key == "constraints":
            doc[key] = draw(VALUES) if _rarely(draw, 10) else draw(strat)
    if _rarely(draw, 10):
        doc["edits"] = draw(st.lists(entry(OPS), max_size=2))
    return doc


@pytest.fixture(scope="module")
def small_source(tmp_path_factory):
    p = tmp_path_factory.mktemp("src") / "walk.txt"
    p.write_text("".join(f"{f * 10} {a} {f * 0.4 + a} {a * 0.7}\n" for f in range(12) for a in (1, 2, 3, 4)))
    return p


@FUZZ
@given(data=st.data())
def test_scene_loading_fuzz_only_stviz_errors(small_source, data):
    doc = data.draw(scene_docs(small_source))
    try:
        scene = scene_from_doc(doc, small_source.parent / "fuzz.toml")
    except StvizError:
        return
    from solver.scene.replay import composed, edit_stage
    try:                                   # what loaded resolves, or names its problem
        if not scene.compose:
            edit_stage(scene, composed(scene), solve=False)
    except StvizError:
        pass
