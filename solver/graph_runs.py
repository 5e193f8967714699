"""The motion graph's vertices from each individual's run, and the displaced
motion run by run: memory O(V) and O(samples), never planes x individuals
(issue 17).  Used by `solver.graph.MotionGraph`."""
from __future__ import annotations

import numpy as np


def build_vertices(g, starts, offsets, xy):
    """Vertices, their lookups and the motion edges from the runs, in O(V):
    individual n has a vertex at each plane t whose frame t * sample_every
    lies in its run and holds a position.  Numbered time-major (plane by
    plane, individuals in N order within a plane)."""
    s, T, N = g.sample_every, g.T, g.N
    starts = np.asarray(starts, np.int64)
    offsets = np.asarray(offsets, np.int64)
    lengths = np.diff(offsets)
    t_first = -(-starts // s)                              # first plane in the run
    t_last = (starts + lengths - 1) // s                   # last plane in the run
    count = np.where(lengths > 0, np.maximum(t_last - t_first + 1, 0), 0)
    n = np.repeat(np.arange(N, dtype=np.int64), count)    # individual-major ...
    t = np.arange(int(count.sum()), dtype=np.int64) - np.repeat(np.cumsum(count) - count - t_first, count)
    p = np.asarray(xy, float)[offsets[n] + t * s - starts[n]]
    ok = ~np.isnan(p[:, 0])                                # NaN inside a run: no vertex
    if not ok.all():
        n, t, p = n[ok], t[ok], p[ok]
    order = np.argsort(t, kind="stable")                   # ... to time-major
    g.V = V = len(order)
    g.vsample, g.vagent = t[order], n[order]
    p = p[order]
    g.pos = p[:, 0] + 1j * p[:, 1]
    del p
    g.plane_ptr = np.zeros(T + 1, np.int64)
    np.cumsum(np.bincount(g.vsample, minlength=T), out=g.plane_ptr[1:])
    inv = np.empty(V, np.int64)
    inv[order] = np.arange(V)
    del order
    g.agent_ptr = np.zeros(N + 1, np.int64)
    np.cumsum(np.bincount(n, minlength=N), out=g.agent_ptr[1:])
    g.agent_vertices = inv                              # vertices of each individual, in time order
    g._akey = n * T + t                                 # sorted: individual-major keys
    # motion edges between consecutive planes of each individual, ordered by
    # their first vertex (as a time-major scan of the planes finds them)
    ok = (n[1:] == n[:-1]) & (t[1:] - t[:-1] == 1)
    a, b = inv[:-1][ok], inv[1:][ok]
    o = np.argsort(a)
    g.motion_edges = np.stack([a[o], b[o]], axis=1)
    g._succ = np.full(V, -1, np.int64)
    g._succ[a] = b
    g._pred = np.full(V, -1, np.int64)
    g._pred[b] = a
    for arr in (g._succ, g._pred, g.plane_ptr, g.agent_ptr, g.agent_vertices,
                g._akey):
        arr.flags.writeable = False


def displacement_blocks(g, d, starts, offsets, budget: int = 1 << 21):
    """`displacement` of the individuals that have vertices, a block of them
    at a time over the planes they span: yields (cols, frames, D (len(frames),
    len(cols)) complex) for frames covering each one's run.  The values equal
    `displacement`'s: PCHIP's slope at a plane depends only on its two
    neighbours, and every block's window starts and ends on planes where its
    individuals are held (slope 0 there, as in the full table), or on the
    table's own ends."""
    from scipy.interpolate import PchipInterpolator

    T, s, F = g.T, float(g.sample_every), g.motion.n_frames
    x_all = g.sample_frames.astype(float)
    pad_r = F - 1 > x_all[-1]                       # a held plane after the last (as displacement)
    if pad_r:
        x_all = np.r_[x_all, x_all[-1] + s]
    Tp = len(x_all)
    has = np.nonzero(np.diff(g.agent_ptr) > 0)[0]
    if not len(has):
        return
    v0 = g.agent_vertices[g.agent_ptr[has]]
    v1 = g.agent_vertices[g.agent_ptr[has + 1] - 1]
    first, last = g.vsample[v0], g.vsample[v1]
    lengths = np.diff(offsets)
    order = np.argsort(first, kind="stable")
    k = 0
    while k < len(order):
        lo, hi = first[order[k]], last[order[k]]
        f_lo, f_hi = starts[has[order[k]]], starts[has[order[k]]] + lengths[has[order[k]]]
        e = k + 1
        while e < len(order):
            c = order[e]
            nlo, nhi = min(lo, first[c]), max(hi, last[c])
            nflo = min(f_lo, starts[has[c]])
            nfhi = max(f_hi, starts[has[c]] + lengths[has[c]])
            if max(nhi - nlo + 4, nfhi - nflo) * (e - k + 1) > budget:
                break
            lo, hi, f_lo, f_hi = nlo, nhi, nflo, nfhi
            e += 1
        cols = has[np.sort(order[k:e])]
        k = e
        # rows of the (padded) plane table: one held plane either side, and
        # at least three planes where the table has them (PCHIP's end slopes)
        ra, rb = max(0, lo - 1), min(Tp - 1, hi + 1)
        if ra == 0:
            rb = min(Tp - 1, max(rb, 2))
        if rb == Tp - 1:
            ra = max(0, min(ra, Tp - 3))
        Dw = np.full((rb - ra + 1, len(cols)), np.nan, complex)
        for j, c in enumerate(cols):
            v = g.vertices_of(c)
            Dw[g.vsample[v] - ra, j] = d[v]
        real = min(rb, T - 1) - ra + 1              # rows that are planes (not the pad)
        here = ~np.isnan(Dw[:real].real)
        rows = np.where(here, np.arange(real)[:, None], -1)
        np.maximum.accumulate(rows, axis=0, out=rows)
        rows = np.where(rows < 0, here.argmax(axis=0)[None, :], rows)
        Dw[:real] = Dw[rows, np.arange(len(cols))[None, :]]
        if real < len(Dw):                          # the pad repeats the last plane
            Dw[real:] = Dw[real - 1]
        x = x_all[ra:rb + 1]
        frames = np.arange(f_lo, f_hi)
        if len(x) == 1:
            D = np.repeat(Dw, len(frames), axis=0)
        else:
            Y = np.hstack([Dw.real, Dw.imag])
            D = PchipInterpolator(x, Y, axis=0)(np.clip(frames, x[0], x[-1]))
            D = D[:, :len(cols)] + 1j * D[:, len(cols):]
            kk = np.searchsorted(x, frames)
            at = (kk < len(x)) & (x[np.minimum(kk, len(x) - 1)] == frames)
            D[at] = Dw[kk[at]]
        yield cols, frames, D


_libc = None


def trim_heap() -> bool:
    """Give the C heap's free pages back to the system (glibc malloc_trim(0)):
    returns whether it could.  Numpy's arrays of a few MB come from the heap
    (glibc raises its mmap threshold up to 32 MB as large blocks are freed), so
    after building a 1M-vertex graph or its energies the freed temporaries
    stayed resident: 750 MB after the graph and 710 MB after the energies, under
    the next phase's own peak.  The open path calls this after each phase."""
    global _libc
    if _libc is None:
        try:
            import ctypes
            lib = ctypes.CDLL("libc.so.6")
            lib.malloc_trim.argtypes = [ctypes.c_size_t]
            _libc = lib
        except (OSError, AttributeError):
            _libc = False
    if not _libc:
        return False
    _libc.malloc_trim(0)
    return True
