"""stviz/serve/page.py, Page._drag_state: during a drag the footer's state goes
out DRAG_STATE_S after a move, with the latest values then, one pending update
at a time: never beside the move's own frame, never more often, never lost."""
import asyncio

from stviz.serve import page as P


class _Fake:
    _state_later = None

    def __init__(self):
        self.sent = []

    def _sync_state(self):
        self.sent.append(asyncio.get_event_loop().time())


def test_fast_moves_send_one_update_a_period_after_the_first():
    async def run():
        f = _Fake()
        t0 = asyncio.get_event_loop().time()
        for _ in range(20):                     # 20 moves 10 ms apart: 0.2 s
            P.Page._drag_state(f)
            await asyncio.sleep(0.01)
        n_during = len(f.sent)
        await asyncio.sleep(P.DRAG_STATE_S + 0.1)
        return f, n_during, t0
    f, n_during, t0 = asyncio.run(run())
    assert n_during == 0                        # nothing beside the moves' frames
    assert len(f.sent) == 1                     # one update, a period after the first move
    assert f.sent[0] - t0 >= P.DRAG_STATE_S - 0.02
    assert f._state_later is None


def test_slow_moves_send_one_update_each_a_period_later():
    async def run():
        f = _Fake()
        moves = []
        for _ in range(3):
            moves.append(asyncio.get_event_loop().time())
            P.Page._drag_state(f)
            await asyncio.sleep(P.DRAG_STATE_S + 0.05)
        return f, moves
    f, moves = asyncio.run(run())
    assert len(f.sent) == 3 and f._state_later is None
    assert all(s - m >= P.DRAG_STATE_S - 0.02 for s, m in zip(f.sent, moves))
