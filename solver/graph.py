"""Paper §3: the group motion graph.

One vertex per individual per sampled frame; formation edges from a Delaunay
triangulation of each time plane; motion edges along each trajectory.
Vertices are numbered time-major (plane by plane), which keeps the editing
matrices narrow-banded along time.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from .errors import StvizError
from .graph_planes import formation, plane_topology  # noqa: F401  (plane_topology: re-exported)
from .graph_runs import build_vertices, displacement_blocks, trim_heap
from .motion import Motion


def motion_runs(motion):
    """(starts, offsets, xy) of `motion`'s runs."""
    return motion.starts, motion.offsets, motion.xy


def _cell_median(x, cell):
    """(len(x),) the median of x over each entry's cell (np.median's value:
    the middle one, or the mean of the two middle ones)."""
    o = np.lexsort((x, cell))
    starts = np.r_[0, np.nonzero(np.diff(cell[o]))[0] + 1]
    cnt = np.diff(np.r_[starts, len(x)])
    xs = x[o]
    lo, hi = xs[starts + (cnt - 1) // 2], xs[starts + cnt // 2]
    med = np.where(cnt % 2 == 1, lo, (lo + hi) / 2)
    return np.repeat(med, cnt)[np.argsort(o)]


class MotionGraph:
    """The graph of a group motion (paper §3, Fig. 2).

    Parameters
    ----------
    motion : Motion
    sample_every : int frames between sampled planes; default one sample per
        second of motion (round(fps), at least 1).  Planes are at frames
        0, s, 2s, ... <= F-1.
    prune_factor : float or None; formation edges longer than this factor
        times the plane's median edge length are removed.
    removed_edges, added_edges : iterables of (agent_a, agent_b, sample).
    prune_length : float or None; formation edges longer than this (metres)
        are removed (added edges are kept).
    groups : optional (N,) group label of each individual (e.g. its clip): each
        group's planes are triangulated on their own, so groups share no
        formation edge and deform independently (the paper's groups, §3).

    Attributes
    ----------
    ids : N individual ids (order of the N axis), T : number of planes,
    sample_frames : (T,) frame index of each plane, times : (T,) seconds,
    plane_ptr : (T+1,) plane t's vertices are plane_ptr[t]:plane_ptr[t+1] (`plane(t)`),
    agent_ptr, agent_vertices : individual n's vertices in time order are
        agent_vertices[agent_ptr[n]:agent_ptr[n+1]] (`vertices_of(n)`),
    vid_at(t, n) : vertex or -1 where absent (vectorised), pred / succ : (V,)
        the same individual's vertex at the previous / next plane or -1;
        built from the motion's runs in O(V) memory (`vid`, the dense (T, N)
        table, only on demand for small graphs),
    pos : (V,) complex original positions (x + iy),
    vsample, vagent : (V,) plane and individual of each vertex,
    formation_edges : (E, 2) vertex pairs, triangles : (K, 3),
    chains : (C, 3) consecutive triples in collinear planes,
    motion_edges : (M, 2), component : (V,) connected-piece label.
    """

    def __init__(self, motion: Motion, sample_every: int | None = None,
                 prune_factor: float | None = None, removed_edges=(), added_edges=(),
                 groups=None, prune_length: float | None = None):
        if not isinstance(motion, Motion):
            raise StvizError(f"MotionGraph needs a Motion, got {type(motion).__name__}")
        if sample_every is None:
            sample_every = max(1, int(round(motion.fps)))
        if int(sample_every) != sample_every or sample_every < 1:
            raise StvizError(f"sample_every must be an integer >= 1, got {sample_every}")
        if prune_factor is not None and not (prune_factor > 0):
            raise StvizError(f"prune_factor must be > 0, got {prune_factor}")
        self.motion = motion
        if groups is not None:
            groups = list(groups)
            if len(groups) != motion.n_agents:
                raise StvizError(f"groups: {len(groups)} labels for {motion.n_agents} individuals")
            _, self.group = np.unique(np.array([str(x) for x in groups]), return_inverse=True)
            self.group = np.asarray(self.group).ravel()
        else:
            self.group = np.zeros(motion.n_agents, np.int64)
        self.sample_every = int(sample_every)
        self.prune_factor = prune_factor
        if prune_length is not None and not (prune_length > 0):
            raise StvizError(f"prune_length must be > 0 metres, got {prune_length}")
        self.prune_length = prune_length
        self.ids = list(motion.ids)
        self.sample_frames = np.arange(0, motion.n_frames, self.sample_every)
        self.times = self.sample_frames / motion.fps
        self.dt = self.sample_every / motion.fps
        self.T, self.N = len(self.sample_frames), motion.n_agents
        self._build_vertices(*motion_runs(motion))
        if not self.V:
            raise StvizError(f"{motion.source or 'motion'}: no individual present at any sampled frame")
        self._removed = set()
        self._added = set()
        for e in removed_edges:
            self._removed.add(self._edge_key(*e))
        for e in added_edges:
            self._added.add(self._edge_key(*e))
        self._build_formation()

    # -- vertices from the runs ------------------------------------------------
    def _build_vertices(self, starts, offsets, xy):
        """Vertices, lookups and motion edges from the runs (graph_runs.build_vertices)."""
        build_vertices(self, starts, offsets, xy)

    # -- lookups without a (T, N) table -------------------------------------------
    def plane(self, t: int) -> np.ndarray:
        """The vertices of plane t (a contiguous range, individuals in N order)."""
        return np.arange(self.plane_ptr[t], self.plane_ptr[t + 1])

    def vertices_of(self, n: int) -> np.ndarray:
        """The vertices of individual n (position on the N axis), in time order."""
        return self.agent_vertices[self.agent_ptr[n]:self.agent_ptr[n + 1]]

    def vid_at(self, t, n) -> np.ndarray:
        """Vertex of individual n at plane t, -1 where absent or where t is outside
        0..T-1 (t and n broadcast; int arrays or scalars) -- what a dense (T, N)
        table would hold, without one."""
        t, n = np.broadcast_arrays(np.asarray(t, np.int64), np.asarray(n, np.int64))
        key = n * self.T + t
        k = np.searchsorted(self._akey, key)
        k = np.minimum(k, max(self.V - 1, 0))
        hit = (t >= 0) & (t < self.T) & (n >= 0) & (n < self.N)
        if self.V:
            hit &= self._akey[k] == key
        out = np.where(hit, self.agent_vertices[k] if self.V else -1, -1)
        return out if out.ndim else int(out)

    @property
    def succ(self) -> np.ndarray:
        """(V,) each vertex's vertex at the next plane (same individual), -1 if none
        (read-only)."""
        return self._succ

    @property
    def pred(self) -> np.ndarray:
        """(V,) each vertex's vertex at the previous plane (same individual), -1 if none
        (read-only)."""
        return self._pred

    def planes_of(self, n: int) -> np.ndarray:
        """The planes where individual n has a vertex (ascending)."""
        return self.vsample[self.vertices_of(n)]

    @property
    def vid(self) -> np.ndarray:
        """(T, N) vertex table, -1 where absent: built on demand, for small graphs
        only (memory T x N); the main path uses plane / vertices_of / vid_at."""
        from .errors import InternalError
        if self.T * self.N > 20_000_000:
            raise InternalError(f"dense vertex table of {self.T} x {self.N} requested; "
                                f"use plane / vertices_of / vid_at")
        vid = np.full((self.T, self.N), -1, dtype=np.int64)
        vid[self.vsample, self.vagent] = np.arange(self.V)
        return vid

    # -- edge adjustments ---------------------------------------------------
    def _edge_key(self, agent_a, agent_b, sample):
        m = self.motion
        ia, ib = m.index_of(agent_a), m.index_of(agent_b)
        s = int(sample)
        if not 0 <= s < self.T:
            raise StvizError(f"plane index (sample) {sample} outside 0..{self.T - 1}")
        if ia == ib:
            raise StvizError(f"an edge needs two individuals, got {agent_a!r} twice")
        for ag, i in ((agent_a, ia), (agent_b, ib)):
            if self.vid_at(s, i) < 0:
                raise StvizError(f"individual {ag} is not present at plane {s + 1}")
        return (min(ia, ib), max(ia, ib), s)

    def remove_edge(self, agent_a, agent_b, sample):
        """Remove the formation edge between two individuals in one plane (persists)."""
        k = self._edge_key(agent_a, agent_b, sample)
        self._added.discard(k)
        self._removed.add(k)
        self._build_formation()

    def add_edge(self, agent_a, agent_b, sample):
        """Add a formation edge between two individuals in one plane (persists)."""
        k = self._edge_key(agent_a, agent_b, sample)
        self._removed.discard(k)
        self._added.add(k)
        self._build_formation()

    def prune(self, factor: float | None):
        """Remove edges longer than `factor` x the plane's median edge (None: no pruning)."""
        if factor is not None and not (factor > 0):
            raise StvizError(f"prune_factor must be > 0, got {factor}")
        self.prune_factor = factor
        self._build_formation()

    def adjustments(self) -> dict:
        """The user's edge adjustments, by individual id, for saving with the scene."""
        ids = self.ids
        return {
            "prune_factor": self.prune_factor,
            "prune_length": self.prune_length,
            "removed_edges": [[ids[a], ids[b], s] for a, b, s in sorted(self._removed)],
            "added_edges": [[ids[a], ids[b], s] for a, b, s in sorted(self._added)],
        }

    # -- construction ---------------------------------------------------------
    def _build_formation(self):
        self.version = getattr(self, "version", 0) + 1
        E, T, chains = self._plane_topologies()
        key = lambda ia, ib, s: (self.vid_at(s, ia), self.vid_at(s, ib))
        if self._removed:
            rm = {tuple(sorted(key(*k))) for k in self._removed}
            E = np.array([e for e in map(tuple, E) if e not in rm], dtype=int).reshape(-1, 2)
        extra_tris = []
        if self._added:
            add = np.array([sorted(key(*k)) for k in self._added], dtype=int)
            E = np.unique(np.vstack([E, add]), axis=0)
        self.formation_edges = E
        if self._added:
            # triangles closed by an added edge: common formation neighbours
            nb = self._neighbour_sets()
            for a, b in add:
                for c in nb[a] & nb[b]:
                    extra_tris.append((a, b, c))
            if extra_tris:
                T = np.vstack([T, np.array(extra_tris, int)])
        self.triangles = T
        self.chains = chains
        self._components()
        trim_heap()                        # the triangulation's freed temporaries (graph_runs)

    def _plane_topologies(self):
        """(edges, triangles, chains) of every plane's (every group's) Delaunay
        triangulation (graph_planes.formation), pruned by prune_factor."""
        gv = self.group[self.vagent]
        if len(np.unique(self.group)) <= 1:
            order, ptr = np.arange(self.V), self.plane_ptr
        else:                                   # cells: (plane, group), groups in label order
            key = self.vsample * (int(gv.max()) + 1) + gv
            order = np.argsort(key, kind="stable")
            _, cnt = np.unique(key[order], return_counts=True)
            ptr = np.r_[0, np.cumsum(cnt)]
        z = self.pos[order]
        e, tr, ch = formation(z.real, z.imag, ptr)
        if self.prune_factor is not None and len(e):
            cell = np.searchsorted(ptr, e[:, 0], side="right") - 1
            length = np.abs(z[e[:, 0]] - z[e[:, 1]])
            keep = length <= self.prune_factor * _cell_median(length, cell)
            e = e[keep]
        if self.prune_length is not None and len(e):      # [graph] prune_length: metres
            e = e[np.abs(z[e[:, 0]] - z[e[:, 1]]) <= self.prune_length]
        return order[e], order[tr], order[ch]

    def _neighbour_sets(self):
        nb = [set() for _ in range(self.V)]
        for a, b in self.formation_edges:
            nb[a].add(b)
            nb[b].add(a)
        return nb

    def _components(self):
        e = np.vstack([self.formation_edges, self.motion_edges])
        A = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(self.V, self.V))
        self.n_components, self.component = connected_components(A, directed=False)

    # -- lookups --------------------------------------------------------------
    def vertex(self, agent, sample) -> int:
        """Vertex index of individual `agent` at plane `sample`."""
        i = self.motion.index_of(agent)
        s = int(sample)
        if not 0 <= s < self.T:
            raise StvizError(f"plane index (sample) {sample} outside 0..{self.T - 1}")
        v = self.vid_at(s, i)
        if v < 0:
            raise StvizError(f"individual {agent} is not present at plane {s + 1} "
                             f"(frame {self.sample_frames[s] + self.motion.frame0})")
        return int(v)

    def to_array(self, z: np.ndarray) -> np.ndarray:
        """(V,) complex vertex positions -> (T, N, 2) float array, NaN where absent."""
        flat = getattr(self, "_flat", None)
        if flat is None or len(flat) != self.V:
            flat = self._flat = self.vsample * self.N + self.vagent
        if self.V == self.T * self.N:
            # everyone everywhere: vertex t * N + n (time-major), so the complex
            # (re, im) pairs are the array
            return np.ascontiguousarray(z, dtype=complex).view(np.float64).reshape(self.T, self.N, 2).copy()
        out = np.full((self.T * self.N, 2), np.nan)
        out[flat, 0] = z.real
        out[flat, 1] = z.imag
        return out.reshape(self.T, self.N, 2)

    def vertex_positions(self, positions=None) -> np.ndarray:
        """(V,) complex from (V,) complex, (V, 2) float or (T, N, 2) float positions
        (None: a copy of the original positions)."""
        g = self
        if positions is None:
            return g.pos.copy()
        p = np.asarray(positions)
        if p.shape == (g.V,) and np.iscomplexobj(p):
            z = p.astype(complex)
        elif p.shape == (g.T, g.N, 2):
            z = p[g.vsample, g.vagent, 0] + 1j * p[g.vsample, g.vagent, 1]
        elif p.shape == (g.V, 2):
            z = p[:, 0] + 1j * p[:, 1]
        else:
            raise StvizError(f"positions must be (V,) complex, (V, 2) or (T, N, 2) = "
                             f"({g.T}, {g.N}, 2) for this graph, got shape {p.shape}")
        if not np.isfinite(z).all():
            v = int(np.nonzero(~np.isfinite(z))[0][0])
            raise StvizError(f"positions: individual {g.ids[g.vagent[v]]} at plane {g.vsample[v] + 1} "
                             f"is not finite")
        return z.copy()

    def displacement(self, z: np.ndarray, frames=None) -> np.ndarray:
        """The displacement z - pos of the vertices carried to frames: (F', N)
        complex at `frames` (row indices of the motion, default all its rows;
        rows outside may be given).  Exact at the planes; between an
        individual's planes a C1 shape-preserving cubic (PCHIP) in time; held
        beyond its first and last planes; zero for an individual with no vertex.

        z : (V,) complex edited positions.

        Why PCHIP (scipy.interpolate.PchipInterpolator) and not a C2
        CubicSpline: it is local and never overshoots, so a stretch where the
        displacement is constant (two pinned planes, the hold beyond an
        entering or leaving individual's end) stays exactly constant, and each
        coordinate between two planes stays between its values at the two.
        Measured on the bundled scenes: a C2 CubicSpline through the same
        planes moves fig5's pinned walkers up to 4 cm between their two pinned
        planes (not-a-knot ends; 2 cm with natural ends) and overshoots the
        planes' displacement by up to 9 cm (battlefield); its largest
        frame-to-frame speed change is within 5 % of PCHIP's everywhere but
        fig10's constraint solve (3.97x the original's against 6.60x; the time
        warp re-times that motion, 1.16x).  Piecewise-linear interpolation, used
        before, made the velocity jump at every plane (fig10 55.6x, fig7 12.0x).
        """
        from scipy.interpolate import PchipInterpolator

        frames = np.arange(self.motion.n_frames) if frames is None else np.asarray(frames)
        D = np.full((self.T, self.N), np.nan, complex)
        D[self.vsample, self.vagent] = np.asarray(z, complex) - self.pos
        # hold: an absent individual's plane takes its nearest present value, so
        # the interpolant is flat (slope 0 at its end planes) where it is absent
        here = np.zeros((self.T, self.N), bool)
        here[self.vsample, self.vagent] = True
        rows = np.where(here, np.arange(self.T)[:, None], -1)
        np.maximum.accumulate(rows, axis=0, out=rows)
        rows = np.where(rows < 0, here.argmax(axis=0)[None, :], rows)
        D = np.nan_to_num(D[rows, np.arange(self.N)[None, :]])
        x = self.sample_frames.astype(float)
        s = float(self.sample_every)
        if len(frames) and frames.min() < x[0]:         # a held plane before the first ...
            x, D = np.r_[x[0] - s, x], np.vstack([D[:1], D])
        if len(frames) and frames.max() > x[-1]:        # ... and after the last
            x, D = np.r_[x, x[-1] + s], np.vstack([D, D[-1:]])
        if len(x) == 1:
            return np.repeat(D, len(frames), axis=0)
        Y = np.hstack([D.real, D.imag])                  # PCHIP is real: x and y side by side
        out = PchipInterpolator(x, Y, axis=0)(np.clip(frames, x[0], x[-1]))
        out = out[:, :self.N] + 1j * out[:, self.N:]
        # exactly the knots at the plane frames (no rounding of the evaluation)
        k = np.searchsorted(x, frames)
        at = (k < len(x)) & (x[np.minimum(k, len(x) - 1)] == frames)
        out[at] = D[k[at]]
        return out

    def displaced_motion(self, z: np.ndarray) -> Motion:
        """The full-frame-rate motion carrying the edit: each frame is the original
        plus the displacement of the vertices (see `displacement`: exact at the
        planes, C1 in time between them).  Detail between samples (the
        original's frame-to-frame motion) is kept.

        z : (V,) complex edited positions.  Returns a new Motion, built run by
        run: memory follows the samples present, not frames x individuals."""
        m = self.motion
        if not np.all(np.isfinite(z)):
            from .errors import InternalError
            raise InternalError("displaced_motion: edited positions are not finite")
        starts, offsets, xy = motion_runs(m)
        out = np.array(xy, float) + 0.0            # + D below; NaN stays NaN
        d = np.asarray(z, complex) - self.pos
        for cols, frames, D in self._displacement_blocks(d, starts, offsets):
            for j, c in enumerate(cols):
                a, b = offsets[c], offsets[c + 1]
                f = np.arange(starts[c], starts[c] + b - a) - frames[0]
                out[a:b, 0] += D[f, j].real
                out[a:b, 1] += D[f, j].imag
        return m.with_(xy=out, source=None)

    def _displacement_blocks(self, d, starts, offsets, budget: int = 1 << 21):
        """`displacement` a block of individuals at a time (graph_runs.displacement_blocks)."""
        return displacement_blocks(self, d, starts, offsets, budget)

    def __repr__(self):
        return (f"MotionGraph(T={self.T}, N={self.N}, V={self.V}, "
                f"formation_edges={len(self.formation_edges)}, triangles={len(self.triangles)}, "
                f"components={self.n_components})")
