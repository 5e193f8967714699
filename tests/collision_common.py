"""Small scenes for the collision mirror tests (tests/test_post_collisions_*.py)."""
import numpy as np

from solver.graph import MotionGraph
from solver.motion import Motion


def head_on(offset=0.2, planes=10, extra=()):
    """Two individuals walking towards each other on parallel lines `offset`
    metres apart, one plane a second (fps 1), meeting halfway between planes
    4 and 5; `extra`: more (x0, y0, x1, y1) walkers."""
    t = np.arange(planes) / (planes - 1)
    paths = [(0, 0, planes - 1, 0), (planes - 1, offset, 0, offset), *extra]
    P = np.stack([np.stack([x0 + (x1 - x0) * t, y0 + (y1 - y0) * t], 1) for x0, y0, x1, y1 in paths], 1)
    return MotionGraph(Motion(P, [f"w{k}" for k in range(len(paths))], 1.0), sample_every=1)


def plane(g, t):
    """The vertices of plane t (by the public vsample / vagent), in N order."""
    v = np.nonzero(g.vsample == t % g.T)[0]
    return v[np.argsort(g.vagent[v])]


def track(g, n):
    """The vertices of individual n (N index), in time order."""
    v = np.nonzero(g.vagent == n)[0]
    return v[np.argsort(g.vsample[v])]


def dense_min_distance(g, z, steps=201):
    """Smallest distance of any pair over the piecewise-linear trajectories
    through z (V,), sampled at `steps` points per interval."""
    s = np.linspace(0, 1, steps)[:, None]
    A = g.to_array(z)
    A = A[..., 0] + 1j * A[..., 1]                                 # (T, N), NaN where absent
    best = np.inf
    for i in range(g.T - 1):
        ok = np.isfinite(A[i]) & np.isfinite(A[i + 1])
        p = (1 - s) * A[i][ok][None] + s * A[i + 1][ok][None]      # (steps, n)
        d = np.abs(p[:, :, None] - p[:, None, :])
        d[:, np.arange(ok.sum()), np.arange(ok.sum())] = np.inf
        best = min(best, d.min())
    return best
