"""solver.dev.realdata: rotated copies of the bundled ETH/UCY scenes laid end to
end: each copy is its source rigidly moved (lengths kept), copies start where
the overlap says, ids unique."""
import numpy as np
import pytest

from solver.dev.realdata import DATA, GOLDEN, SOURCES, _runs, real_runs, real_structured

pytestmark = pytest.mark.skipif(not all((DATA / s).exists() for s in SOURCES),
                                reason="bundled ETH/UCY data not present")


def test_each_copy_is_a_rigid_motion_of_its_source():
    F, fps, ids, starts, samples = real_runs(3, overlap=0.25)
    src = [_runs(s) for s in SOURCES]
    n0, n1 = len(src[0][2]), len(src[1][2])
    assert len(ids) == 2 * n0 + n1 and len(set(ids)) == len(ids)
    assert ids[0].startswith("c0:") and ids[n0].startswith("c1:") and ids[n0 + n1].startswith("c2:")
    for k, (first, count) in enumerate([(0, n0), (n0, n1), (n0 + n1, n0)]):
        _, _, _, cst, csm = src[k % 2]
        for j in (0, count // 2, count - 1):
            a, b = csm[j], samples[first + j]
            assert a.shape == b.shape
            da, db = np.diff(a, axis=0), np.diff(b, axis=0)
            assert np.allclose(np.linalg.norm(da, axis=1), np.linalg.norm(db, axis=1))   # lengths kept
            if len(da) and np.linalg.norm(da[0]) > 1e-6:
                turn = np.angle(complex(*db[0]) / complex(*da[0]))
                assert np.isclose(np.angle(np.exp(1j * (turn - k * GOLDEN))), 0, atol=1e-9)
    # copy k starts at sum of round(F_j * 0.75) of the copies before it
    t1 = int(round(src[0][0] * 0.75))
    t2 = t1 + int(round(src[1][0] * 0.75))
    assert starts[n0] == t1 + src[1][3][0] and starts[n0 + n1] == t2 + src[0][3][0]
    assert F == max(t2 + src[0][0], t1 + src[1][0]) and fps == 2.5


def test_real_structured_places_every_run():
    m = real_structured(2, overlap=0.5)
    F, fps, ids, starts, samples = real_runs(2, overlap=0.5)
    assert m.ids == ids and m.n_frames == F and m.fps == fps
    for n in (0, len(ids) // 2, len(ids) - 1):
        rows = np.nonzero(m.present[:, n])[0]
        assert rows[0] == starts[n] and len(rows) == len(samples[n])
        assert np.array_equal(m.positions[rows, n], samples[n])
    assert m.source == "real-structured x2"
