"""stviz/serve/page.py, Page._drag_state: during a drag the footer's state goes
out at most once per DRAG_STATE_S, and once more (the latest values) when that
time has passed: never lost, never more often."""
import asyncio

from stviz.serve import page as P


class _Fake:
    _state_t = 0.0
    _state_later = None

    def __init__(self):
        self.sent = []

    def _sync_state(self):
        self.sent.append(asyncio.get_event_loop().time())


def test_moves_faster_than_the_period_send_one_now_and_one_trailing():
    async def run():
        f = _Fake()
        for _ in range(20):                     # 20 moves 10 ms apart: 0.2 s
            P.Page._drag_state(f)
            await asyncio.sleep(0.01)
        n_during = len(f.sent)
        await asyncio.sleep(P.DRAG_STATE_S + 0.1)
        return f, n_during
    f, n_during = asyncio.run(run())
    assert n_during == 1                        # the first move's, then none within the period
    assert len(f.sent) == 2                     # and the trailing one, after the period
    assert f.sent[1] - f.sent[0] >= P.DRAG_STATE_S - 0.02
    assert f._state_later is None


def test_moves_slower_than_the_period_send_each_at_once():
    async def run():
        f = _Fake()
        for _ in range(3):
            P.Page._drag_state(f)
            await asyncio.sleep(P.DRAG_STATE_S + 0.02)
        return f
    f = asyncio.run(run())
    assert len(f.sent) == 3 and f._state_later is None
