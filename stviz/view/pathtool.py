"""The editor window's path tool (issue 20, guide curves): 'a' starts a path at
the plane shown, each left click puts a point of the curve on that plane (in
the plan view '5', or any view whose rays cross the plane), Backspace takes
the last one back, Enter makes the path constraint (solver.scene.path) and Esc
drops the drawing.  Enter at a later plane ends the path there; at the same
plane, at the followers' last plane in common.

The followers: the selection's individuals; with only a picked vertex, its
group (the clip: the group's centroid follows); with neither, everyone
present at the first plane.  The curve is the spline through the points
(``curve = "spline"``); ``keep = "speed"`` when the scene's postprocess
time-warps, else ``keep = "frames"``.

Every path constraint of the layer is drawn as its curve and its points
(handles) at its first plane's height; pressing on a handle and dragging
moves that point, and the release puts the path back with the point moved
(one undo step) and re-solves.  A click on a handle picks its path: x or Delete then removes
it (one undo step).
"""
from __future__ import annotations

import time

import numpy as np

from solver.errors import StvizError
from solver.scene.layer import _entry
from solver.scene.path import Curve, warps

HANDLE_PIXELS = 9          # a press this close to a drawn handle takes it
PATH_COLOUR = (1.0, 0.55, 0.1)
DRAFT_COLOUR = (1.0, 0.85, 0.2)


# -- no VTK: what a drawn path becomes ------------------------------------------------------
def followers(session, selection, sample: int) -> dict:
    """The entry keys naming who follows a path drawn at plane `sample`:
    {'agent': [ids]} for a selection, {'group': clip} for a picked vertex alone,
    {'agent': 'all'} for neither."""
    g = session.graph
    if selection.vertices:
        ids = list(dict.fromkeys(g.ids[g.vagent[v]] for v in sorted(selection.vertices)))
        return {"agent": ids if len(ids) > 1 else ids[0]}
    if selection.picked is not None:
        return {"group": session.clip_of(selection.picked)}
    return {"agent": "all"}


def last_common_plane(graph, ids, first: int) -> int:
    """The last plane up to which every one of `ids` is present from plane `first` on."""
    idx = np.array([graph.motion.index_of(a) for a in ids])
    here = np.array([(graph.vid_at(s, idx) >= 0).all() for s in range(first, graph.T)])
    gone = np.nonzero(~here)[0]
    return first + (int(gone[0]) if len(gone) else len(here)) - 1


def path_entry(session, who: dict, first: int, last: int | None, points) -> dict:
    """The path entry of a drawing: `who` (followers()), planes `first`..`last`
    (None or not after `first`: the followers' last plane in common), `points`
    [(x, y)] in metres."""
    g = session.graph
    if len(points) < 2:
        raise StvizError(f"path: click two or more points (got {len(points)}); Esc drops the drawing")
    if last is None or last <= first:
        res = session.stage.resolver
        op = {"op": "path", **who, "frames": [0, 1], "points": [[0, 0], [1, 0]]}
        frame = int(res.frame_of_sample[first])
        if "group" in who:
            ids = res.agents({"agent": "all", "clip": who["group"]}, frame, "path group")
        else:
            ids = res.agents(op, frame, "path: followers")
        last = last_common_plane(g, ids, first)
        if last <= first:
            raise StvizError(f"path: the followers are together at plane {first + 1} only; "
                             f"step to a later plane (]) before Enter")
    f0 = int(g.motion.frame0)
    keep = "speed" if any(warps(op) for op in session.post) else "frames"
    return {"op": "path", **who, "frames": [int(g.sample_frames[first]) + f0, int(g.sample_frames[last]) + f0],
            "points": [[float(x), float(y)] for x, y in points], "curve": "spline", "keep": keep}


def moved_entry(constraint, k: int, xy) -> dict:
    """The entry of path `constraint` with its point k at `xy`."""
    e = _entry(constraint)
    e["points"][k] = [float(xy[0]), float(xy[1])]
    return e


# -- the window (part of EditorView) --------------------------------------------------------
class PathTool:
    """Drawing paths, drawing the layer's paths, moving their handles."""

    _draft = None            # {'sample', 'z', 'points': [complex]} while drawing
    _handle = None           # {'key', 'k', 'z', 'xy'} while a handle is dragged
    _path_picked = None      # the layer key of the path whose handle was clicked last
    _paths_drawn = None      # what the path actors show (to redraw only on a change)

    def start_path(self):
        """'a': start drawing a path at the plane shown."""
        s = int(self.builder.sample)
        self._draft = {"sample": s, "z": float(self.builder.sample_z[s]), "points": []}
        who = followers(self.session, self.cmd.sel, s)
        self._draft["who"] = who
        said = (f"group {who['group']}" if "group" in who else
                "everyone present" if who["agent"] == "all" else f"individuals {who['agent']}")
        self.message = (f"path from plane {s + 1} for {said}: click points, Enter ends "
                        f"(at the plane shown), Backspace undoes a point, Esc drops it")
        self._traced("path start", time.perf_counter(), plane_px=self._plane_px(self._draft["z"]))
        self._refresh()

    def _plane_px(self, z) -> dict:
        """Window pixels (origin top left) of world (0, 0), (1, 0) and (0, 1) on the
        plane at height z: a driver clicks at metres by them."""
        h = self.plotter.window_size[1]
        out = {}
        for name, (x, y) in (("origin", (0, 0)), ("ex", (1, 0)), ("ey", (0, 1))):
            self.renderer.SetWorldPoint(float(x), float(y), float(z), 1.0)
            self.renderer.WorldToDisplay()
            px, py, _ = self.renderer.GetDisplayPoint()
            out[name] = [px, h - 1 - py]
        return out

    def _path_key(self, sym) -> bool:
        """Keys while drawing: Return / KP_Enter ends, BackSpace takes a point back.
        True when the key was the path tool's."""
        d = self._draft
        if d is None:
            if sym in ("x", "Delete") and self._path_picked in self.session.layer:
                self._guard(self._remove_path)
                return True
            return False
        if sym in ("Return", "KP_Enter"):
            self._guard(self._finish_path)
            return True
        if sym == "BackSpace":
            if d["points"]:
                d["points"].pop()
            self.message = f"path: {len(d['points'])} points"
            self._refresh()
            return True
        return False

    def _remove_path(self):
        key, self._path_picked = self._path_picked, None
        self._idle("remove path")
        self.exact.cancel()
        self.session.remove_constraint(key)
        self._exact_if_needed(render=False)
        self.builder.update(self.shown_positions())
        self.message = "path removed (z undoes)"
        self._traced("path removed", time.perf_counter())
        self._refresh()

    def cancel_path(self) -> bool:
        if self._draft is None:
            return False
        self._draft = None
        self.message = "path dropped"
        self._refresh()
        return True

    def _finish_path(self):
        d = self._draft
        s = int(self.builder.sample)
        op = path_entry(self.session, d["who"], d["sample"], s if s > d["sample"] else None,
                        [(z.real, z.imag) for z in d["points"]])
        self._idle("path")
        self.exact.cancel()
        self.session.add_constraint(op)
        self._draft = None
        self._exact_if_needed(render=False)
        self.builder.update(self.shown_positions())
        a, b = op["frames"]
        self.message = f"path: {len(op['points'])} points, frames {a}..{b}, keep = {op['keep']}"
        self._traced("path", time.perf_counter(), entry=op)
        self._refresh()

    def _path_press(self, x, y) -> bool:
        """A press while drawing puts a point; a press on a handle takes it.  True
        when the press was the path tool's."""
        d = self._draft
        if d is not None:
            hit = self.ray_plane(x, y, d["z"])
            if hit is None:
                self.message = "path: the view runs along the plane; press 5 (plan) or 2 (top)"
            else:
                d["points"].append(hit)
                self.message = f"path: {len(d['points'])} points (Enter ends)"
            self._refresh()
            self._traced("path point", time.perf_counter(), n=len(d["points"]),
                         at=[hit.real, hit.imag] if hit is not None else None)
            return True
        h = self.handle_at(x, y)
        if h is None:
            return False
        key, k, z = h
        self._handle = {"key": key, "k": k, "z": z, "xy": None}
        self._path_picked = key
        self.message = f"path point {k + 1}: drag it; x or Delete removes the path"
        self._refresh()
        return True

    def _path_move(self, x, y) -> bool:
        h = self._handle
        if h is None:
            return False
        hit = self.ray_plane(x, y, h["z"])
        if hit is not None:
            h["xy"] = hit
            self.draw_paths()
            self._render()
        return True

    def _path_release(self) -> bool:
        h, self._handle = self._handle, None
        if h is None:
            return False
        if h["xy"] is not None:
            c = self.session.layer[h["key"]]
            self.exact.cancel()
            self.session.add_constraint(moved_entry(c, h["k"], (h["xy"].real, h["xy"].imag)))
            self._exact_if_needed(render=False)
            self.builder.update(self.shown_positions())
            self.message = f"path point {h['k'] + 1} moved to ({h['xy'].real:.2f}, {h['xy'].imag:.2f})"
            self._traced("path handle", time.perf_counter(), k=h["k"], at=[h["xy"].real, h["xy"].imag])
        self._refresh()
        return True

    # -- drawing -----------------------------------------------------------------------------
    def _layer_paths(self):
        """[(key, points (n,) complex, curve kind, z)] of the layer's paths (a handle
        being dragged shown where it is)."""
        out = []
        res = self.session.stage.resolver
        for key, c in self.session.layer.items():
            if c.kind != "path":
                continue
            s = int(np.searchsorted(res.frame_of_sample, c.frame))
            z = float(self.builder.sample_z[min(s, len(self.builder.sample_z) - 1)])
            pts = np.array([complex(*p) for p in c.value[1]])
            h = self._handle
            if h is not None and h["key"] == key and h["xy"] is not None:
                pts[h["k"]] = h["xy"]
            out.append((key, pts, c.value[2], z))
        return out

    def handle_at(self, x, y):
        """(layer key, point index, z) of the handle drawn within HANDLE_PIXELS of
        display position (x, y), or None."""
        best = None
        for key, pts, _kind, z in self._layer_paths():
            for k, p in enumerate(pts):
                self.renderer.SetWorldPoint(p.real, p.imag, z, 1.0)
                self.renderer.WorldToDisplay()
                px, py, _ = self.renderer.GetDisplayPoint()
                d = np.hypot(px - x, py - y)
                if d <= HANDLE_PIXELS and (best is None or d < best[0]):
                    best = (d, key, k, z)
        return None if best is None else best[1:]

    def handles_px(self) -> list:
        """[[x, y]] window pixels (origin top left) of every drawn handle (drivers)."""
        h = self.plotter.window_size[1]
        out = []
        for _key, pts, _kind, z in self._layer_paths():
            for p in pts:
                self.renderer.SetWorldPoint(p.real, p.imag, z, 1.0)
                self.renderer.WorldToDisplay()
                px, py, _ = self.renderer.GetDisplayPoint()
                out.append([px, h - 1 - py])
        return out

    def draw_paths(self):
        """The layer's paths and the drawing, as lines and handle points (actors
        'paths', 'path_handles', 'path_draft'); only when what they show changed."""
        import pyvista as pv
        shown = [(k, tuple(p), kind, z) for k, p, kind, z in self._layer_paths()]
        d = self._draft
        draft = None if d is None else (tuple(d["points"]), d["z"])
        if (shown, draft) == self._paths_drawn:
            return
        self._paths_drawn = (shown, draft)
        pl = self.plotter
        for name in ("paths", "path_handles", "path_draft", "path_draft_points"):
            pl.remove_actor(name, render=False)
        lines, handles = [], []
        for _key, pts, kind, z in shown:
            c = Curve(np.c_[np.real(pts), np.imag(pts)], kind)
            lines.append(np.c_[c.table.real, c.table.imag, np.full(len(c.table), z)])
            handles += [(p.real, p.imag, z) for p in pts]
        if lines:
            pl.add_mesh(_polylines(pv, lines), color=PATH_COLOUR, line_width=3, name="paths",
                        pickable=False, render=False, reset_camera=False)
            pl.add_mesh(pv.PolyData(np.array(handles, float)), color=PATH_COLOUR, point_size=12,
                        render_points_as_spheres=True, name="path_handles", pickable=False,
                        render=False, reset_camera=False)
        if draft is not None and draft[0]:
            pts, z = draft
            xyz = np.array([(p.real, p.imag, z) for p in pts], float)
            pl.add_mesh(pv.PolyData(xyz), color=DRAFT_COLOUR, point_size=12,
                        render_points_as_spheres=True, name="path_draft_points", pickable=False,
                        render=False, reset_camera=False)
            if len(pts) >= 2:
                c = Curve(xyz[:, :2], "spline")
                pl.add_mesh(_polylines(pv, [np.c_[c.table.real, c.table.imag, np.full(len(c.table), z)]]),
                            color=DRAFT_COLOUR, line_width=2, name="path_draft", pickable=False,
                            render=False, reset_camera=False)


def _polylines(pv, lines):
    """One PolyData of the polylines `lines` [(k, 3)]."""
    pts = np.concatenate(lines)
    cells, at = [], 0
    for ln in lines:
        cells += [len(ln), *range(at, at + len(ln))]
        at += len(ln)
    return pv.PolyData(pts, lines=np.array(cells))
