"""solver.dev.bench_memory on a small real-structured scene: the steps it
reports, the sizes it measures against the scene's own, and the edit solved
(pins held, the drag reached)."""
import numpy as np

from solver.dev import bench_memory
from solver.dev.realdata import real_structured
from solver.graph import MotionGraph


def test_bench_memory_measures_the_scene_it_opens():
    r = bench_memory.run(copies=2, exact=True)
    m = real_structured(2)
    g = MotionGraph(m)
    assert (r["vertices"], r["planes"], r["individuals"], r["samples"]) == (g.V, g.T, m.n_agents,
                                                                         m.n_samples)
    assert [s[0] for s in r["steps"]][:3] == ["motion (runs)", "graph", "problem (energies)"]
    peaks = [s[3] for s in r["steps"]]
    assert all(p > 0 for p in peaks) and peaks == sorted(peaks)       # VmHWM never falls
    assert r["peak_mb"] == max(peaks)
    assert abs(r["motion_mb"] * 2 ** 20 - m.nbytes) < 1
    assert r["graph_mb"] * 2 ** 20 < 400 * g.V                         # O(V), no (T, N) table
    assert np.isclose(r["dense_return_mb"], g.T * g.N * 16 / 2 ** 20)
    assert r["state"] == "exact" and r["constraint_residual"] < 1e-6
    assert bench_memory.copies_for(1_000_000) > 150
