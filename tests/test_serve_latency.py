"""stviz/serve/latency.py: the page latency summary (median, p90, where the time goes)."""
import pytest

from stviz.serve import latency


class _S:
    class graph:
        V = 1234


def test_summary_medians_and_p90_and_the_split_of_each_move():
    ms = [float(x) for x in range(10, 110, 10)]          # 10 .. 100 ms
    origin = 1000.0
    # two traced drags: event at +100 ms (page move at +90), frame sent at +150 shown at +170
    drags = [{"event": "drag", "ms": 40.0, "solve": 10.0, "render": 25.0,
              "wall_event": (origin + 100) / 1000, "wall_rendered": (origin + 150) / 1000},
             {"event": "drag", "ms": 60.0, "solve": 20.0, "render": 35.0,
              "wall_event": (origin + 300) / 1000, "wall_rendered": (origin + 380) / 1000},
             {"event": "key", "ms": 999.0}]
    out = latency._summary(_S, 10, list(reversed(ms)), drags, origin, [90.0, 280.0], [170.0, 400.0])
    assert out["V"] == 1234 and out["frames"] == 10
    assert out["median_ms"] == pytest.approx(55.0) and out["p90_ms"] == pytest.approx(90.0)
    assert out["ms"] == sorted(out["ms"])
    srv = out["server"]
    assert srv["handler_ms"] == pytest.approx(50.0)      # the key line is not a drag
    assert srv["solve_ms"] == pytest.approx(15.0) and srv["render_ms"] == pytest.approx(30.0)
    assert srv["event_to_handler_ms"] == pytest.approx(15.0)   # (10 + 20) / 2
    assert srv["sent_to_shown_ms"] == pytest.approx(20.0)      # (20 + 20) / 2


def test_summary_of_nothing_measured_says_none():
    out = latency._summary(_S, 5, [], [], 0.0, [], [])
    assert out["median_ms"] is None and out["p90_ms"] is None and out["server"]["handler_ms"] is None


def test_the_browsers_share_is_split_at_arrival_and_at_the_images_src():
    origin = 1000.0
    drags = [{"event": "drag", "wall_rendered": (origin + 150) / 1000},
             {"event": "drag", "wall_rendered": (origin + 380) / 1000},
             {"event": "release", "wall_rendered": (origin + 500) / 1000}]
    times = {"origin": origin, "moves": [90.0, 280.0], "seen": [98.0, 292.0],
             "binary": [10.0, 152.0, 160.0, 384.0], "src": [149.0, 162.0, 394.0],
             "frames": [150.0, 163.0, 396.0]}
    out = latency._arrivals(drags, times)
    assert out["browser_dispatch_ms"] == pytest.approx(10.0)   # (8 + 12) / 2
    assert out["sent_to_arrived_ms"] == pytest.approx(3.0)     # (2 + 4) / 2: the first after each send
    assert out["arrived_to_src_ms"] == pytest.approx(10.0)     # (10 + 10) / 2
    assert out["arrived_to_shown_ms"] == pytest.approx(11.5)   # (11 + 12) / 2
    none = latency._arrivals(drags, {**times, "binary": [], "seen": []})
    assert none["sent_to_arrived_ms"] is None and none["browser_dispatch_ms"] is None
