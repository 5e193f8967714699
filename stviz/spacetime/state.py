"""What the space-time scene shows now: the moment (time, the nearest plane,
its glyphs, trails and fade), hover and the markers of pinned, dragged,
selected and picked vertices."""
from __future__ import annotations

import numpy as np
import pyvista as pv


class State:
    """Time, hover and markers (part of SpaceTimeBuilder)."""

    def set_markers(self, pinned=(), dragged=(), selected=(), picked=None, hover=None) -> None:
        """Mark vertices: pinned, dragged, selected and the picked one (iterables of
        vertex indices; picked: one vertex or None)."""
        sets = {"pinned": pinned, "dragged": dragged, "selected": selected,
                "picked": () if picked is None else (picked,)}
        if hover is not None or "hover" in self._marker_vertices:
            sets["hover"] = () if hover is None else (hover,)
        for kind, vs in sets.items():
            idx = np.array(sorted(int(v) for v in vs), np.int64)
            if np.array_equal(idx, self._marker_vertices[kind]):
                continue
            self._marker_vertices[kind] = idx
            self.meshes[kind].copy_from(pv.PolyData(self.xyz(self.positions)[idx]))
        self._flat_markers()

    def set_hover(self, v) -> None:
        """Mark the vertex under the mouse (None: none)."""
        idx = np.array([] if v is None else [int(v)], np.int64)
        self._marker_vertices["hover"] = idx
        self.meshes["hover"].copy_from(pv.PolyData(self.xyz(self.positions)[idx]))

    def _flat_markers(self):
        zt = self.z_of(self.time) + 0.003 * self.spacing
        for kind in ("pinned", "dragged"):
            idx = self._marker_vertices[kind]
            p = np.column_stack([self.positions.real[idx], self.positions.imag[idx],
                                 np.full(len(idx), zt)])
            self.meshes[f"plan_{kind}"].copy_from(pv.PolyData(p))

    def set_time(self, time=None) -> int:
        """Highlight the plane nearest `time` seconds (None: the middle); return its sample."""
        g = self.graph
        s = g.T // 2 if time is None else int(np.argmin(np.abs(g.times - float(time))))
        return self.set_sample(s)

    def set_sample(self, sample: int) -> int:
        g = self.graph
        s = int(np.clip(sample, 0, g.T - 1))
        self.set_time_continuous(float(g.times[s]))
        return s

    def _moment(self, t):
        """Vertices (a, b) and weight w: each individual present at time t is at
        (1 - w) z[a] + w z[b] (planes s, s+1 around t)."""
        g = self.graph
        s = int(np.clip(np.searchsorted(g.times, t, side="right") - 1, 0, g.T - 1))
        if s >= g.T - 1 or t <= g.times[s]:
            idx = g.plane(s)
            return idx, idx, 0.0, s
        w = float((t - g.times[s]) / (g.times[s + 1] - g.times[s]))
        va, vb = g.plane(s), g.plane(s + 1)
        nxt, prv = g.succ[va], g.pred[vb]
        both = nxt >= 0                                    # individuals in N order, as the planes
        only_a = va[(nxt < 0) & (w < 0.5)]
        only_b = vb[(prv < 0) & (w >= 0.5)]
        A = np.r_[va[both], only_a, only_b]
        B = np.r_[nxt[both], only_a, only_b]
        return A, B, w, s

    def set_time_continuous(self, t: float) -> None:
        """Highlight the moment `t` seconds (between planes: the individuals between
        their vertices), for playback and the plan view."""
        g = self.graph
        t = float(np.clip(t, g.times[0], g.times[-1]))
        self.time = t
        A, B, w, s = self._moment(t)
        self.sample = int(np.argmin(np.abs(g.times - t)))
        zt = self.z_of(t)
        quad = self.meshes["highlight"]
        quad.points[:, 2] = zt
        quad.GetPoints().Modified()
        for name in ("obstacle_slice", "wall_outline"):
            foot = self.meshes.get(name)
            if foot is not None:
                foot.points[:, 2] = zt + 0.002 * self.spacing     # above the highlight quad
                foot.GetPoints().Modified()
        self._glyph_vertices = A
        self._moment_ab = (A, B, w)
        if self.preset == "plan":
            self._flat_axes_at(zt + 0.002 * self.spacing)
        elif self.preset == "slice":
            self._flat_axes_at(float(self.sample_z[self.sample]))
        self._place_moment()
        self._fade()
        label = self.actors.get("time_label")
        if label is not None:
            n_total = g.N
            label.SetText(label.UpperLeft, f"t = {t:.2f} s   plane {self.sample + 1} of {g.T}   "
                                           f"{len(A)} present / {n_total} individuals")
        if self._slab is not None:
            self.set_slab(self.sample)

    def _place_moment(self):
        A, B, w = getattr(self, "_moment_ab", (np.zeros(0, int),) * 2 + (0.0,))
        zt = self.z_of(self.time)
        p = (1 - w) * self.positions[A] + w * self.positions[B]
        rgb = self.meshes["vertices"].point_data["rgb"][A]
        at = pv.PolyData(np.column_stack([p.real, p.imag, np.full(len(A), zt)]))
        if len(A):                           # a moment without anyone: no point arrays
            at.point_data["rgb"] = rgb
        self.meshes["glyph_points"].copy_from(at)
        self._glyph.SetInputData(self.meshes["glyph_points"])
        self._glyph.Modified()
        if self.preset != "plan":            # the plan's discs and trails only when shown
            return
        disc = pv.PolyData(np.column_stack([p.real, p.imag, np.full(len(A), zt + 0.001 * self.spacing)]))
        if len(A):
            disc.point_data["rgb"] = rgb
        self.meshes["disc_points"].copy_from(disc)
        self._discs.SetInputData(self.meshes["disc_points"])
        self._discs.Modified()
        self._trails(p, A)
        self._flat_markers()

    def _trails(self, now, A):
        """Each present individual's path over the last `trail` seconds, flattened
        onto the moment's height: one polyline per individual of `A` (in that
        order) with a vertex in the window, through those vertices in time order
        and on to its position `now`."""
        g = self.graph
        zt = self.z_of(self.time) + 0.0005 * self.spacing
        past = np.nonzero((g.times <= self.time) & (g.times >= self.time - self.options.trail))[0]
        mesh = self.meshes["trails"]
        who = np.asarray(g.vagent[A], np.int64)
        if not len(past) or not len(who):
            mesh.copy_from(pv.PolyData(np.zeros((0, 3))))
            return
        # every vertex of the individuals of A, individual by individual in A's order
        # and each in time order, cut to the samples of the window
        lo, length = g.agent_ptr[who], g.agent_ptr[who + 1] - g.agent_ptr[who]
        owner = np.repeat(np.arange(len(who)), length)
        first = np.cumsum(length) - length
        vs = g.agent_vertices[lo[owner] + np.arange(int(length.sum())) - first[owner]]
        ps = g.vsample[vs]
        keep = (ps >= past[0]) & (ps <= past[-1])
        vs, owner = vs[keep], owner[keep]
        count = np.bincount(owner, minlength=len(who))
        has = count > 0                                  # a chain of at least two points
        if not has.any():
            mesh.copy_from(pv.PolyData(np.zeros((0, 3))))
            return
        size = count[has] + 1                            # its vertices, then where it is now
        total = int(size.sum())
        last = np.cumsum(size) - 1
        is_now = np.zeros(total, bool)
        is_now[last] = True
        z = np.empty(total, complex)
        z[is_now] = np.asarray(now)[has]
        z[~is_now] = self.positions[vs]
        head = last - size + 1 + np.arange(len(size))    # each polyline's count, before its points
        lines = np.empty(total + len(size), np.int64)
        is_head = np.zeros(len(lines), bool)
        is_head[head] = True
        lines[is_head] = size
        lines[~is_head] = np.arange(total)
        new = pv.PolyData(np.column_stack([z.real, z.imag, np.full(len(z), zt)]))
        new.verts = np.zeros(0, np.int64)
        new.lines = lines
        mesh.copy_from(new)

    def _fade(self):
        """Planes and formation edges fade with their distance from the moment."""
        if not self.options.fade:
            alpha_e = np.full(self.graph.V, 255, np.uint8)
            alpha_p = np.full(len(self._plane_z), 255, np.uint8)
        else:
            zt = self.z_of(self.time)
            span = max(self.bounds[5] - self.bounds[4], 1e-9)
            tau = 0.1 * span
            alpha_e = (255 * np.clip(np.exp(-np.abs(self.z - zt) / tau), 0.03, 1)).astype(np.uint8)
            alpha_p = (255 * np.clip(np.exp(-np.abs(self._plane_z - zt) / tau), 0.08, 1)).astype(np.uint8)
        fe = self.meshes["formation_edges"]
        fe.point_data["rgba"][:, 3] = alpha_e
        fe.GetPointData().GetArray("rgba").Modified()
        pl = self.meshes["planes"]
        pl.point_data["rgba"][:, 3] = alpha_p
        pl.GetPointData().GetArray("rgba").Modified()
