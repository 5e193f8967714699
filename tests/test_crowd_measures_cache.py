"""solver.scene.crowd_measures keeps each motion's PedPy measures by content:
the same motion in the same areas is measured once and gives exactly what a
fresh measurement gives; any changed input (one position, an id, the rate,
an area, a parameter) is measured again."""
import numpy as np
import pytest
import shapely

from solver.dev.synth import marching_group
from solver.motion import Motion
from solver.scene import crowd_measures as cm

pytestmark = pytest.mark.skipif(not cm.available(), reason="PedPy not installed")

AREA = shapely.box(-1.5, -1.5, 4.5, 4.5)
BOX = shapely.box(-20, -20, 30, 20)


def crowd():
    return marching_group(16, 21, fps=10, speed=1.0, spacing=1.0, columns=4)


def same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], np.ndarray):
            assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k], equal_nan=True), k
        else:
            assert a[k] == b[k], k


@pytest.fixture(autouse=True)
def empty_cache():
    cm.clear_cache()
    yield
    cm.clear_cache()


def counting(monkeypatch):
    calls = []
    real = cm.measure_motion

    def measure(motion, **kw):
        calls.append(motion)
        return real(motion, **kw)
    monkeypatch.setattr(cm, "measure_motion", measure)
    return calls


def test_a_second_equal_motion_is_not_measured_again_and_gives_identical_numbers(monkeypatch):
    calls = counting(monkeypatch)
    fresh = cm.crowd_measures(crowd(), area=AREA, walkable=BOX, cache=False)
    a = cm.crowd_measures(crowd(), area=AREA, walkable=BOX)
    b = cm.crowd_measures(crowd(), area=AREA, walkable=BOX)      # another object, the same content
    assert len(calls) == 2                                        # the uncached one and the first
    same(a, fresh)
    same(b, fresh)


def test_the_kept_measures_are_not_changed_through_a_result(monkeypatch):
    a = cm.crowd_measures(crowd(), area=AREA, walkable=BOX)
    want = a["individual_density"].copy()
    a["individual_density"][:] = -1.0
    a["speed"][:] = 99.0
    b = cm.crowd_measures(crowd(), area=AREA, walkable=BOX)
    assert np.array_equal(b["individual_density"], want)
    assert not np.any(b["speed"] == 99.0)


def moved(m, dx=1e-9):
    xy = np.array(m.xy)
    xy[5, 0] += dx                                          # one sample of one individual
    return Motion.from_runs(m.ids, m.starts, [xy[m.offsets[n]:m.offsets[n + 1]] for n in range(m.n_agents)],
                            m.fps, frame0=m.frame0)


@pytest.mark.parametrize("change", ["position", "ids", "fps", "frame0", "area", "walkable", "cutoff",
                                    "sample_dt", "speed_window"])
def test_any_changed_input_is_measured_again(monkeypatch, change):
    calls = counting(monkeypatch)
    m = crowd()
    kw = dict(area=AREA, walkable=BOX)
    cm.crowd_measures(m, **kw)
    other, kw2 = m, dict(kw)
    if change == "position":
        other = moved(m, 0.25)
    elif change == "ids":
        other = m.with_(ids=[i + 100 for i in m.ids])
    elif change == "fps":
        other = m.with_(fps=20)
    elif change == "frame0":
        other = m.with_(frame0=7)
    elif change == "area":
        kw2["area"] = shapely.box(-1.5, -1.5, 4.5, 4.25)
    elif change == "walkable":
        kw2["walkable"] = shapely.box(-20, -20, 30, 21)
    else:
        kw2[change] = {"cutoff": 1.5, "sample_dt": 0.3, "speed_window": 0.7}[change]
    got = cm.crowd_measures(other, **kw2)
    assert len(calls) == 2
    same(got, cm.crowd_measures(other, **kw2, cache=False))


def test_a_tiny_move_is_another_key():
    m = crowd()
    k = cm.measures_key(m, AREA, BOX, cm.SAMPLE_DT, cm.CUTOFF, cm.SPEED_WINDOW)
    assert k == cm.measures_key(crowd(), AREA, BOX, cm.SAMPLE_DT, cm.CUTOFF, cm.SPEED_WINDOW)
    assert k != cm.measures_key(moved(m), AREA, BOX, cm.SAMPLE_DT, cm.CUTOFF, cm.SPEED_WINDOW)


def test_the_cache_holds_at_most_cache_size(monkeypatch):
    monkeypatch.setattr(cm, "CACHE_SIZE", 2)
    calls = counting(monkeypatch)
    ms = [crowd().with_(frame0=k) for k in range(3)]
    for m in ms:
        cm.crowd_measures(m, area=AREA, walkable=BOX)
    assert len(cm._CACHE) == 2
    cm.crowd_measures(ms[0], area=AREA, walkable=BOX)       # the oldest was dropped: measured again
    assert len(calls) == 4
    cm.crowd_measures(ms[2], area=AREA, walkable=BOX)       # still kept
    assert len(calls) == 4
