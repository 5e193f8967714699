"""Guide curves (issue 20): a ``[[constraints]] op = "path"`` entry makes the
selected individuals -- their centroid, or one individual itself -- follow a
curve from frame A to frame B::

    [[constraints]]
    op = "path"
    agent = [1, 2, 3]          # one id, a list, or "all" (present at frame A) ...
    # group = "lane"           # ... or a whole group (a clip of the timeline)
    frames = [120, 300]        # timeline frames A, B: the graph planes between them
    points = [[0, 0], [5, 2], [9, 0]]
    curve = "spline"           # "polyline" (default) or "spline"
    keep = "speed"             # "frames" (default) or "speed"

The curve is the polyline through `points`, or the interpolating cubic
B-spline through them (scipy.interpolate.make_interp_spline, k = 3, or the
highest degree the points allow, on the chord-length parameter, not-a-knot
ends).  At each graph plane s between A and B the centroid of the followers
(one individual: its own position) is put on the curve at arc length

    L * l_s / l_B,   l_s = the source centroid's path length from plane A to s,

so the walk along the curve keeps the source's speed profile (uniform in time
when the source centroid stands still).  Each plane gives one linear
constraint, 1/n sum_i z_i = p(l_s), the §4 Lagrange rows of "general linear
equality constraints"; the formation around the centroid is carried by the
§4 solve (Eqs. 4-10), not individual by individual.

keep = "frames": the planes keep their times, so the speed changes by the
ratio of the curve's length to the source's.  keep = "speed": the positions
are the same and the scene's ``[[post]] op = "timewarp"`` (or "postprocess")
entry, which such a path needs, re-times the planes by the §6.2 time warp
(Eq. 12) so each walker comes back to the source's speed and the duration
changes.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import make_interp_spline

from ..errors import StvizError
from ..validate import check_list, check_pair, check_str, show

CURVES = ("polyline", "spline")
KEEPS = ("frames", "speed")
MAX_POINTS = 10000
ARC_SAMPLES = 256          # spline samples per span for the arc-length table


def check_path(op: dict, where: str) -> dict:
    """The keys of a path entry: points, frames, curve, keep (the followers
    are checked by the schema)."""
    pts = check_list(op["points"], f"{where} points")
    if len(pts) < 2:
        raise StvizError(f"{where} points: a path needs at least 2 points, got {len(pts)}")
    if len(pts) > MAX_POINTS:
        raise StvizError(f"{where} points: at most {MAX_POINTS} points, got {len(pts)}")
    for k, p in enumerate(pts):
        check_pair(p, f"{where} points[{k}]")
    fr = op["frames"]
    if not (isinstance(fr, list) and len(fr) == 2):
        raise StvizError(f"{where} frames must be [A, B] (timeline frames), got {show(fr)}")
    from ..validate import check_frame
    a, b = (check_frame(f, f"{where} frames") for f in fr)
    if not a < b:
        raise StvizError(f"{where} frames: A must come before B, got {show(fr)}")
    check_str(op.get("curve", "polyline"), f"{where} curve", CURVES)
    check_str(op.get("keep", "frames"), f"{where} keep", KEEPS)
    curve = Curve(pts, op.get("curve", "polyline"))
    if curve.length <= 0:
        raise StvizError(f"{where} points: the path has no length (all its points coincide)")
    return op


class Curve:
    """A guide curve through `points` ((n, 2) metres): 'polyline' or 'spline'.
    `at(s)` gives the points (complex) at arc lengths s (clipped to 0..length)."""

    def __init__(self, points, kind="polyline"):
        p = np.asarray(points, float).reshape(-1, 2)
        keep = np.r_[True, np.any(np.diff(p, axis=0) != 0, axis=1)]   # repeated clicks
        self.points = p[keep]
        self.kind = kind
        z = self.points[:, 0] + 1j * self.points[:, 1]
        if kind == "spline" and len(z) > 2:
            t = np.r_[0.0, np.cumsum(np.abs(np.diff(z)))]             # chord length
            spl = make_interp_spline(t, np.c_[z.real, z.imag], k=min(3, len(z) - 1))
            u = np.linspace(0.0, t[-1], ARC_SAMPLES * (len(z) - 1) + 1)
            q = spl(u)
            z = q[:, 0] + 1j * q[:, 1]
        self.table = z                                             # dense polyline
        self.s = np.r_[0.0, np.cumsum(np.abs(np.diff(z)))] if len(z) > 1 else np.zeros(1)
        self.length = float(self.s[-1])

    def at(self, s) -> np.ndarray:
        s = np.clip(np.asarray(s, float), 0.0, self.length)
        return np.interp(s, self.s, self.table.real) + 1j * np.interp(s, self.s, self.table.imag)

    def distance(self, z) -> np.ndarray:
        """Distance (m) from each point z (complex) to the curve."""
        a, b = self.table[:-1], self.table[1:]
        z = np.atleast_1d(np.asarray(z, complex))[:, None]
        d = b - a
        t = np.clip(((z - a) * np.conj(d)).real / np.maximum(np.abs(d) ** 2, 1e-300), 0, 1)
        return np.abs(z - (a + t * d)).min(axis=1)


def planes_between(frame_of_sample, a: int, b: int, where: str) -> np.ndarray:
    """The plane indices whose timeline frames lie in [a, b] (at least 2)."""
    f = np.asarray(frame_of_sample)
    lo, hi = int(f[0]), int(f[-1])
    for x in (a, b):
        if not lo <= x <= hi:
            raise StvizError(f"{where} frames: frame {x} is outside the graph's planes "
                             f"(frames {lo}..{hi})")
    s = np.nonzero((f >= a) & (f <= b))[0]
    if len(s) < 2:
        raise StvizError(f"{where} frames: frames {a}..{b} hold {len(s)} graph plane(s) "
                         f"(planes every {int(f[1] - f[0]) if len(f) > 1 else 1} frames); "
                         f"a path needs two or more")
    return s


def targets(graph, followers, samples, curve: Curve, keep: str, where: str) -> np.ndarray:
    """(len(samples),) complex: where the followers' centroid goes at each plane."""
    g = graph
    idx = [g.motion.index_of(t) for t in followers]
    c = np.zeros(len(samples), complex)
    for k, s in enumerate(samples):
        v = g.vid_at(int(s), np.asarray(idx))
        if (v < 0).any():
            who = followers[int(np.nonzero(v < 0)[0][0])]
            f = int(g.sample_frames[s] + g.motion.frame0)
            raise StvizError(f"{where}: individual {show(who)} is not present at frame {f} "
                             f"(plane {int(s) + 1}); a path's followers must be present from "
                             f"its first plane to its last")
        c[k] = g.pos[v].mean()
    ell = np.r_[0.0, np.cumsum(np.abs(np.diff(c)))]
    if ell[-1] > 1e-9:
        frac = ell / ell[-1]
    else:
        if keep == "speed":
            raise StvizError(f"{where} keep: the followers do not move between the path's "
                             f"first and last plane in the source, so there is no speed to "
                             f"keep; use keep = \"frames\"")
        frac = np.linspace(0.0, 1.0, len(samples))
    return curve.at(frac * curve.length)


def rows(graph, followers, samples, curve: Curve, keep: str, where: str):
    """[(terms, rhs, label)] for Editor.constrain_linear: per plane, the mean of
    the followers' positions equals the curve point (two real rows each)."""
    tgt = targets(graph, followers, samples, curve, keep, where)
    n = len(followers)
    who = (f"individual {followers[0]}" if n == 1 else
           f"the centroid of {n} individuals ({', '.join(map(str, followers[:4]))}"
           + (", ..." if n > 4 else "") + ")")
    return [([(t, int(s), 1.0 / n) for t in followers], complex(z),
             f"path of {who} at plane {int(s) + 1}") for s, z in zip(samples, tgt)]


def warps(op: dict) -> bool:
    """A [[post]] entry that time-warps (§6.2)."""
    return op.get("op") == "timewarp" or (op.get("op") == "postprocess"
                                          and op.get("timewarp", True) is not False)


def check_speed_warp(constraints, post, where: str) -> None:
    """keep = "speed" re-times through the §6.2 time warp: the scene must have a
    [[post]] entry that warps (StvizError naming the path entry otherwise)."""
    if any(warps(op) for op in post):
        return
    for k, op in enumerate(constraints):
        if op.get("op") == "path" and op.get("keep") == "speed":
            raise StvizError(f"{where}: constraints[{k}] (path) keep: keep = \"speed\" re-times "
                             f"the motion through the §6.2 time warp; add a [[post]] entry "
                             f"op = \"timewarp\" (or op = \"postprocess\") after the collisions")
