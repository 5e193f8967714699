"""Paper §6.2: time warping, one common rate for the whole group (Eq. 12).

A deformed trajectory that got longer (or shorter) makes its individual walk
faster (or slower) than in the original.  Eq. 12 chooses new, non-uniform
intervals dt'_i between planes i and i+1 so that speeds come back as close as
possible to the original ones:

    E_t = sum_i sum_j ( |v'_{i+1,j} - v'_{i,j}| / dt'_i  -  |v_{i+1,j} - v_{i,j}| / dt )^2   (12)

With the inverse intervals u_i = 1 / dt'_i as the unknowns every term is
linear, L'_ij u_i - L_ij / dt, so E_t is a sparse linear least-squares problem
(one row per individual per interval, one column per interval).  An
individual absent at plane i or i+1 simply has no row for that interval.
All individuals share u_i: the group speeds up or slows down together (§6.2).

Added terms (documented choices):

* smoothness  lambda * s * sum_i (u_{i+1} - u_i)^2, so the rate does not jump
  between intervals; s is the mean per-interval data weight sum_j L'_ij^2,
  which makes lambda dimensionless (default 0.1, "small").  Since uniform
  rates have zero smoothness cost, the optimum never has a larger E_t than
  the unwarped timing (u_i = 1/dt).
* a 1e-6 * s pull towards u_i = 1/dt, so an interval in which nobody moves
  keeps its original length instead of being undetermined;
* bounds dt / max_factor <= dt'_i <= dt * max_factor (default 4): if the
  unbounded solution leaves them, the bounded least-squares problem is
  solved instead (scipy.optimize.lsq_linear).

>>> from solver import MotionGraph
>>> from solver.dev.synth import two_rows
>>> graph = MotionGraph(two_rows())
>>> tw = time_warp(graph, graph.pos * 1.2)   # 20 % longer paths ...
>>> round(float(tw.times[-1] / graph.times[-1]), 2)    # ... take about 20 % longer
1.2
"""
from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import lsq_linear
from scipy.sparse.linalg import spsolve

from ..errors import StvizError
from ..graph import MotionGraph

PRIOR = 1e-6


@dataclass
class TimeWarp:
    """Result of `time_warp`.

    times     : (T,) new sample times t' (seconds, t'_0 = graph.times[0]).
    rates     : (T-1,) u_i = 1 / dt'_i, the unknowns of Eq. 12.
    intervals : (T-1,) dt'_i.
    energy_before, energy_after : E_t of Eq. 12 at dt'_i = dt and at the solution.
    bounded   : True if the interval bounds were active.
    seconds   : wall time.
    """
    times: np.ndarray
    rates: np.ndarray
    intervals: np.ndarray
    energy_before: float
    energy_after: float
    bounded: bool
    seconds: float


def _lengths(g: MotionGraph, z):
    """(i, j, L) of every segment: interval, individual, length."""
    a, b = g.motion_edges[:, 0], g.motion_edges[:, 1]      # in (interval, individual) order
    return g.vsample[a], g.vagent[a], np.abs(z[b] - z[a])


def eq12_design(g: MotionGraph, positions, original=None):
    """Eq. 12 as  |A u - b|^2 : A (S, T-1) sparse with L'_ij in column i,
    b = L_ij / dt.  original : (V,) complex v (default graph.pos)."""
    z = g.vertex_positions(positions)
    z0 = g.pos if original is None else g.vertex_positions(original)
    i, j, L1 = _lengths(g, z)
    _, _, L0 = _lengths(g, z0)
    A = sp.csr_matrix((L1, (np.arange(len(i)), i)), shape=(len(i), max(g.T - 1, 0)))
    return A, L0 / g.dt, i, j


def time_warp(graph: MotionGraph, positions, smoothness: float = 0.1, max_factor: float = 4.0,
              original=None) -> TimeWarp:
    """§6.2: new sample times t' for the edited positions (Eq. 12).

    graph      : MotionGraph; its positions are the original v unless `original`.
    positions  : (V,) complex or (T, N, 2) edited positions v'.
    smoothness : lambda >= 0 of the rate-smoothness term (see module docstring).
    max_factor : > 1, bound on how much an interval may stretch or shrink.
    """
    t0 = _time.perf_counter()
    g = graph
    if not (np.isfinite(smoothness) and 0 <= smoothness <= 1e6):
        raise StvizError(f"smoothness must be in [0, 1e6], got {smoothness}")
    if not (np.isfinite(max_factor) and 1 < max_factor <= 1e6):
        raise StvizError(f"max_factor must be in (1, 1e6], got {max_factor}")
    n = g.T - 1
    if n <= 0:
        return TimeWarp(g.times.copy(), np.zeros(0), np.zeros(0), 0.0, 0.0, False,
                        _time.perf_counter() - t0)
    A, b, i, _ = eq12_design(g, positions, original)
    u0 = 1.0 / g.dt
    w = np.asarray(A.multiply(A).sum(axis=0)).ravel()     # sum_j L'_ij^2 per interval
    s = float(w.mean()) if w.mean() > 0 else 1.0
    rows = [A]
    rhs = [b]
    if smoothness > 0 and n > 1:
        D = sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
        rows.append(np.sqrt(smoothness * s) * D)
        rhs.append(np.zeros(n - 1))
    rows.append(np.sqrt(PRIOR * s) * sp.identity(n))
    rhs.append(np.full(n, np.sqrt(PRIOR * s) * u0))
    M = sp.vstack(rows, format="csr")
    r = np.concatenate(rhs)
    u = spsolve((M.T @ M).tocsc(), M.T @ r)                  # normal equations: banded
    u = np.atleast_1d(u)
    lo, hi = u0 / max_factor, u0 * max_factor
    bounded = bool((u < lo).any() or (u > hi).any())
    if bounded:
        u = lsq_linear(M if n > 2000 else M.toarray(), r, bounds=(lo, hi), tol=1e-12).x
    e_before = float(np.sum((A @ np.full(n, u0) - b) ** 2))
    e_after = float(np.sum((A @ u - b) ** 2))
    dt_new = 1.0 / u
    times = g.times[0] + np.concatenate([[0.0], np.cumsum(dt_new)])
    if not (np.isfinite(times).all() and (dt_new > 0).all()):
        raise StvizError(f"time warp: Eq. 12 gave no usable timing (smoothness {smoothness:g}, "
                         f"max_factor {max_factor:g}); the edited paths may be degenerate")
    return TimeWarp(times, u, dt_new, e_before, e_after, bounded, _time.perf_counter() - t0)


def speed_deviation(graph: MotionGraph, positions, times=None, original=None) -> np.ndarray:
    """(N,) per individual: RMS over its intervals of (speed at new timing - original
    speed), m/s.  times : (T,) sample times of the edited motion (default the
    original graph.times, i.e. before warping); NaN for an individual without
    an interval."""
    g = graph
    A, b, i, j = eq12_design(g, positions, original)
    t = g.times if times is None else np.asarray(times, float)
    u = 1.0 / np.diff(t)
    r = (A @ u - b) ** 2
    num = np.bincount(j, r, minlength=g.N)
    cnt = np.bincount(j, minlength=g.N)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sqrt(num / cnt)
