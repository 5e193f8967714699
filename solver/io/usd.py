"""OpenUSD export (``.usd``, ``.usda``, ``.usdc``) through pxr (``usd-core``).

Stage: Z up (default) or Y up (``up_axis='y'``), metres (``metersPerUnit``
1; ``upAxis`` and ``metersPerUnit`` are always written), /World translated to
a whole-metre local origin near the crowd (see :func:`local_origin`);
timeCodesPerSecond = framesPerSecond = motion.fps; time code t is frame
number t of the motion (frame0 + row index, as in the CSV), startTimeCode =
frame0, endTimeCode = frame0 + F - 1.

Axes: plan point (x, y) at height h is (x, y, h) on a Z-up stage and
(x, h, -y) on a Y-up stage (the right-handed turn Houdini and Maya use:
plan +y points away from the default camera, -Z), so the crowd stands up
in either.  Turns about the up axis keep their angle.

    /World                      Xform (default prim)
      Crowd/Agents              PointInstancer, N instances
        Prototypes              Scope
          Person                a capsule 1.7 m tall, radius = agent_radius, facing +x
      Crowd/Trajectories        BasisCurves (linear), one curve per individual
      Obstacles/<name>          Mesh: a prism per ConvexPolygon, a cylinder per Circle

The instancer keeps all N instances at every time sample (``ids`` = the
individual ids, constant); someone absent at a frame is listed in that sample's
``invisibleIds`` and parked at their nearest present position, so every
sample has the same length, instances keep their index and interpolation
between samples stays valid (a Points prim whose length changed from sample
to sample would lose both).  ``orientations`` turns each instance about the
up axis to its walking direction (held while standing).  ``velocities`` (m/s,
for motion blur) at time code t are (p[t+1] - p[t]) * fps, the forward
difference of the written positions (the last frame repeats the one before;
0 while parked), so p[t] + v[t] / fps = p[t+1].

Per-individual primvars, one value per instance (``vertex`` interpolation,
the PointInstancer's per-instance rule) and per curve on the trajectories
(``uniform``): ``agent_id`` (int: the id, or 1..N when the ids are not all
integers, then also ``agentName``), and the ``agents`` given to
:func:`write_usd` (e.g. ``group``, ``clip``, ``displayColor``).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import StvizError
from ..post.obstacles import Circle, as_obstacles
from ..post.walls import WalkableArea

from .files import atomic_path, check_output, progress_chunks
from .pedpy_data import INTEROP_HINT, integer_ids

SUFFIXES = (".usd", ".usda", ".usdc")
AGENT_RADIUS = 0.2
AGENT_HEIGHT = 1.7
OBSTACLE_HEIGHT = 1.0
CIRCLE_SEGMENTS = 32
#: (frame, individual) cells the writer prepares at once (frames x N of positions, turns, velocities)
FRAME_BLOCK_CELLS = 1 << 18
TRAJECTORY_WIDTH = 0.04


def _pxr(name):
    try:
        from pxr import Gf, Sdf, Tf, Usd, UsdGeom, Vt
    except ImportError:
        raise StvizError(f"{name}: writing USD needs usd-core, which is not installed "
                         f"({INTEROP_HINT})") from None
    return Gf, Sdf, Tf, Usd, UsdGeom, Vt


def local_origin(motion) -> np.ndarray:
    """(2,) the whole metre nearest the centre of the positions' bounding box.

    USD stores points as float32 (7 significant digits): about 4 micrometres
    at 100 m from the origin, 3 cm at 500 km (map coordinates).  /World is
    translated (in double precision) to this origin and everything under it is
    written relative to it.
    """
    p = motion.xy[~np.isnan(motion.xy[:, 0])]          # the samples present
    if not len(p):
        return np.zeros(2)
    return np.round((p.min(axis=0) + p.max(axis=0)) / 2)


def parked_positions(P: np.ndarray) -> np.ndarray:
    """(F, N, 2) positions with each absent cell filled by the nearest present
    position in time (before the first: the first; after the last: the last)."""
    F = P.shape[0]
    present = ~np.isnan(P[..., 0])
    rows = np.arange(F)[:, None]
    last = np.maximum.accumulate(np.where(present, rows, -1), axis=0)
    nxt = np.minimum.accumulate(np.where(present, rows, F)[::-1], axis=0)[::-1]
    src = np.where(last >= 0, last, nxt)
    src = np.where(src >= F, 0, src)                    # never present: stays NaN -> 0 below
    cols = np.broadcast_to(np.arange(P.shape[1]), src.shape)
    out = P[src, cols]
    return np.nan_to_num(out, nan=0.0)


class _Parked:
    """`parked_positions` and the headings of the parked track, frame by frame
    from the runs (memory: the samples, and a block of frames at a time):
    positions relative to `origin`; a gap holds the last sample before it,
    before a run its first sample, after it its last, never present 0."""

    def __init__(self, motion, origin):
        from .heading import run_headings
        m = motion
        self.F, self.N = m.n_frames, m.n_agents
        self.start, self.length, self.off = m.starts, m.lengths, m.offsets[:-1]
        rel = m.xy - origin
        k = np.arange(len(rel))
        hold = np.maximum.accumulate(np.where(np.isnan(rel[:, 0]), -1, k))   # runs start on a sample
        self.xy = rel[np.maximum(hold, 0)]
        # the parked track's headings: each run with a parked frame either side
        # (where the clip has one), as `headings` of the whole parked table
        has = self.length > 0
        left = has & (self.start > 0)
        right = has & (self.start + self.length < self.F)
        ext = self.length + left + right
        eoff = np.zeros(self.N + 1, np.int64)
        np.cumsum(ext, out=eoff[1:])
        exy = np.zeros((int(eoff[-1]), 2))
        run = np.repeat(np.arange(self.N), self.length)
        inside = eoff[:-1][run] + left[run] + (k - self.off[run])
        exy[inside] = self.xy
        exy[eoff[:-1][left]] = self.xy[self.off[left]]
        last = self.off + self.length - 1
        exy[eoff[1:][right] - 1] = self.xy[last[right]]
        h = run_headings(eoff, exy, m.fps)
        self.h = h[inside]
        self.h_before = np.zeros(self.N)
        self.h_after = np.zeros(self.N)
        self.h_before[left] = h[eoff[:-1][left]]
        self.h_after[right] = h[eoff[1:][right] - 1]
        self.here = ~np.isnan(rel[:, 0])

    def frames(self, lo, hi):
        """(positions (C, N, 2), headings (C, N), present (C, N)) of frames lo..hi-1."""
        f = np.arange(lo, hi)[:, None]
        L = self.length[None, :]
        local = np.clip(f - self.start[None, :], 0, np.maximum(L - 1, 0))
        k = self.off[None, :] + local
        has = L > 0
        if len(self.xy):
            kk = np.where(has, k, 0)
            pos = np.where(has[..., None], self.xy[kk], 0.0)
            h = np.where(f < self.start, self.h_before,
                         np.where(f >= self.start + L, self.h_after, self.h[kk]))
            inside = (f >= self.start) & (f < self.start + L)
            present = inside & self.here[kk]
        else:
            pos = np.zeros((hi - lo, self.N, 2))
            h = np.zeros((hi - lo, self.N))
            present = np.zeros((hi - lo, self.N), bool)
        return pos, np.where(has, h, 0.0), present


UP_AXES = ("y", "z")


def to_stage(xyz: np.ndarray, up_axis: str) -> np.ndarray:
    """(..., 3) Z-up (x, y, height) -> the stage's axes ((x, height, -y) when Y is up)."""
    xyz = np.asarray(xyz)
    if up_axis == "z":
        return xyz
    return np.stack([xyz[..., 0], xyz[..., 2], -xyz[..., 1]], axis=-1)


def _stage(motion, up, origin, Usd, UsdGeom, Gf):
    """An in-memory stage for ``motion``: up axis, metres, its frame rate and
    time codes, /World translated to ``origin`` and the /World/Crowd scope."""
    F, N = motion.n_frames, motion.n_agents
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z if up == "z" else UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetTimeCodesPerSecond(motion.fps)
    stage.SetFramesPerSecond(motion.fps)
    stage.SetStartTimeCode(motion.frame0)
    stage.SetEndTimeCode(motion.frame0 + F - 1)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    world.AddTranslateOp(UsdGeom.XformOp.PrecisionDouble).Set(
        Gf.Vec3d(*to_stage(np.array([*origin, 0.0]), up).tolist()))
    stage.GetRootLayer().documentation = (f"stviz export of {motion.source or 'a motion'}: "
                                          f"{N} individuals, {F} frames at {motion.fps:g} fps")
    UsdGeom.Scope.Define(stage, "/World/Crowd")
    return stage


def write_usd(motion, path, obstacles=(), progress=None, agent_radius=AGENT_RADIUS,
              obstacle_height=OBSTACLE_HEIGHT, up_axis="z", agents=None) -> Path:
    """Write ``motion`` (and ``obstacles``) as a USD stage, atomically; return ``Path(path)``.

    The file format follows the suffix (.usda text, .usdc or .usd binary).
    Ids that are not all integers are written as 1..N with the names in the
    instancer's ``primvars:agentName``.  ``up_axis`` 'z' or 'y' (see the
    module docstring).  ``agents``: name -> one value per individual (N ints,
    N strings, or (N, 3) floats: a colour for ``displayColor``), written as
    primvars of the instancer and of the trajectories.
    """
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise StvizError(f"{path}: a USD file name ends in {', '.join(SUFFIXES)}")
    up = str(up_axis).lower()
    if up not in UP_AXES:
        raise StvizError(f"{path}: up axis must be 'y' or 'z', got {up_axis!r}")
    check_output(path, motion.source)
    Gf, Sdf, Tf, Usd, UsdGeom, Vt = _pxr(str(path))
    F, N = motion.n_frames, motion.n_agents
    ids, names = integer_ids(motion)
    t0 = motion.frame0

    origin = local_origin(motion)
    stage = _stage(motion, up, origin, Usd, UsdGeom, Gf)

    inst = UsdGeom.PointInstancer.Define(stage, "/World/Crowd/Agents")
    UsdGeom.Scope.Define(stage, "/World/Crowd/Agents/Prototypes")
    proto = _person(stage, "/World/Crowd/Agents/Prototypes/Person", agent_radius, up, UsdGeom, Gf)
    inst.CreatePrototypesRel().SetTargets([proto])
    inst.CreateProtoIndicesAttr(Vt.IntArray.FromNumpy(np.zeros(N, np.int32)))
    inst.CreateIdsAttr(Vt.Int64Array.FromNumpy(np.asarray(ids, np.int64)))
    per_agent = _agent_values(str(path), N, ids, names, agents)
    _primvars(inst, per_agent, UsdGeom.Tokens.vertex, UsdGeom, Sdf, Vt, Gf)
    pos_attr = inst.CreatePositionsAttr()
    ori_attr = inst.CreateOrientationsAttr()
    vel_attr = inst.CreateVelocitiesAttr()
    inv_attr = inst.CreateInvisibleIdsAttr()

    # frame by frame from the runs (memory: the samples and a block of frames);
    # positions relative to the origin: float32 points stay precise near it
    parked = _Parked(motion, origin)
    lo_all, hi_all = _write_frames(parked, (pos_attr, ori_attr, vel_attr, inv_attr),
                                   np.asarray(ids, np.int64), up, motion.fps, t0, progress, Usd, Vt)
    r = agent_radius
    corners = to_stage(np.array([[r, r, 0.0], [-r, -r, AGENT_HEIGHT]]), up)
    lo = lo_all + corners.min(axis=0)
    hi = hi_all + corners.max(axis=0)
    inst.CreateExtentAttr([Gf.Vec3f(*lo.tolist()), Gf.Vec3f(*hi.tolist())])

    _trajectories(stage, "/World/Crowd/Trajectories", motion, origin, up, per_agent,
                  UsdGeom, Sdf, Vt, Gf)
    _obstacles(stage, "/World/Obstacles", as_obstacles(obstacles), origin, obstacle_height, up,
               UsdGeom, Vt, Tf, Gf)

    with atomic_path(path) as tmp:
        try:
            ok = stage.GetRootLayer().Export(str(tmp))
        except Tf.ErrorException as exc:
            raise StvizError(f"{path}: cannot write USD: {_pxr_reason(exc)}") from exc
        if not ok:
            raise StvizError(f"{path}: cannot write USD (pxr refused to export)")
    return path


def _write_frames(parked, attrs, ids_np, up, fps, t0, progress, Usd, Vt):
    """The instancer's time samples (positions, orientations, velocities,
    invisible ids), a block of FRAME_BLOCK_CELLS at a time; returns the
    written points' (lo, hi) corners."""
    pos_attr, ori_attr, vel_attr, inv_attr = attrs
    F, N = parked.F, parked.N
    block = max(1, FRAME_BLOCK_CELLS // max(N, 1))
    lo_all = hi_all = None

    def stage_frames(lo, hi):
        pos, h, present = parked.frames(lo, hi)
        # headings of the parked track: the same directions where present, and
        # the entering / leaving heading held while absent
        half = h / 2
        quat = np.zeros(h.shape + (4,), np.float16)   # (i, j, k, real): a turn about the up axis
        quat[..., 2 if up == "z" else 1] = np.sin(half)
        quat[..., 3] = np.cos(half)
        plan = np.zeros(h.shape + (3,), np.float32)
        plan[..., :2] = pos
        return to_stage(plan, up), quat, present

    for start, stop in progress_chunks(F, progress):
        for a in range(start, stop, block):
            b = min(stop, a + block)
            lo = a - 1 if (a == F - 1 and F > 1) else a          # the last frame repeats the one before
            xyz, quat, present = stage_frames(lo, min(b + 1, F))
            # velocities: the forward difference of the float32 positions actually written
            vel = np.zeros(xyz.shape, np.float32)
            if F > 1:
                vel[:-1] = (xyz[1:].astype(float) - xyz[:-1]) * fps
                if min(b + 1, F) == F:
                    vel[-1] = vel[-2]
            for f in range(a, b):
                i = f - lo
                t = Usd.TimeCode(t0 + f)
                pos_attr.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(xyz[i])), t)
                ori_attr.Set(Vt.QuathArray.FromNumpy(np.ascontiguousarray(quat[i])), t)
                vel_attr.Set(Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(vel[i])), t)
                inv_attr.Set(Vt.Int64Array.FromNumpy(ids_np[~present[i]]), t)
            written = xyz[a - lo:b - lo].reshape(-1, 3)
            if len(written):
                mn, mx = written.min(axis=0), written.max(axis=0)
                lo_all = mn if lo_all is None else np.minimum(lo_all, mn)
                hi_all = mx if hi_all is None else np.maximum(hi_all, mx)
    return lo_all, hi_all


def _pxr_reason(exc) -> str:
    """pxr's error text (one 'Error in ... : 'message'' per failed call, often the
    same thousands of times on a full disk) as its distinct messages, short."""
    text = " ".join(str(exc).split())
    said = list(dict.fromkeys(re.findall(r"file \S+ : '([^']*)'", text)))
    return "; ".join(said[:2]) if said else text[:300]


def _agent_values(name, N, ids, names, agents) -> dict:
    """primvar name -> N values: agent_id, agentName (when the ids are not
    integers) and ``agents``, each checked to hold one value per individual."""
    out = {"agent_id": np.asarray(ids, np.int64)}
    if names:
        out["agentName"] = [str(a) for a in names]
    for key, v in (agents or {}).items():
        arr = np.asarray(v)
        if len(arr) != N:
            raise StvizError(f"{name}: primvar {key!r} has {len(arr)} values for {N} individuals")
        out[key] = arr
    return out


def _primvars(prim, values, interpolation, UsdGeom, Sdf, Vt, Gf):
    api = UsdGeom.PrimvarsAPI(prim)
    T = Sdf.ValueTypeNames
    for key, v in values.items():
        arr = np.asarray(v)
        if arr.ndim == 2 and arr.shape[1] == 3:
            pv = api.CreatePrimvar(key, T.Color3fArray, interpolation)
            pv.Set(Vt.Vec3fArray.FromNumpy(arr.astype(np.float32)))
        elif arr.dtype.kind in "iub":
            pv = api.CreatePrimvar(key, T.IntArray if arr.dtype.itemsize <= 4 else T.Int64Array,
                                   interpolation)
            pv.Set((Vt.IntArray if arr.dtype.itemsize <= 4 else Vt.Int64Array).FromNumpy(arr))
        elif arr.dtype.kind == "f":
            pv = api.CreatePrimvar(key, T.FloatArray, interpolation)
            pv.Set(Vt.FloatArray.FromNumpy(arr.astype(np.float32)))
        else:
            pv = api.CreatePrimvar(key, T.StringArray, interpolation)
            pv.Set([str(a) for a in arr.tolist()])


def _person(stage, where, radius, up, UsdGeom, Gf):
    """A standing capsule (feet on the ground) with a nose towards +x, under an Xform."""
    root = UsdGeom.Xform.Define(stage, where)
    body = UsdGeom.Capsule.Define(stage, f"{where}/Body")
    body.CreateAxisAttr(UsdGeom.Tokens.z if up == "z" else UsdGeom.Tokens.y)
    body.CreateRadiusAttr(radius)
    body.CreateHeightAttr(AGENT_HEIGHT - 2 * radius)

    def at(x, y, h):
        return Gf.Vec3d(*to_stage(np.array([x, y, h], float), up).tolist())
    body.AddTranslateOp().Set(at(0, 0, AGENT_HEIGHT / 2))
    body.CreateDisplayColorAttr([Gf.Vec3f(0.25, 0.45, 0.85)])
    nose = UsdGeom.Cube.Define(stage, f"{where}/Nose")
    nose.CreateSizeAttr(1.0)
    nose.AddTranslateOp().Set(at(radius, 0, AGENT_HEIGHT * 0.85))
    scale = np.abs(to_stage(np.array([radius, radius * 0.4, radius * 0.3]), up))
    nose.AddScaleOp().Set(Gf.Vec3f(*scale.tolist()))
    nose.CreateDisplayColorAttr([Gf.Vec3f(0.95, 0.75, 0.2)])
    return root.GetPath()


def _trajectories(stage, where, motion, origin, up, per_agent, UsdGeom, Sdf, Vt, Gf):
    counts, pts, who = [], [], []
    for n in range(motion.n_agents):
        p = motion.xy[motion.offsets[n]:motion.offsets[n + 1]]         # its run, present samples
        p = p[~np.isnan(p[:, 0])] - origin
        if len(p) >= 2:                       # a linear curve needs two vertices
            counts.append(len(p))
            pts.append(p)
            who.append(n)
    curves = UsdGeom.BasisCurves.Define(stage, where)
    curves.CreateTypeAttr(UsdGeom.Tokens.linear)
    if not counts:
        return
    plan = np.zeros((sum(counts), 3))
    plan[:, :2] = np.concatenate(pts)
    xyz = to_stage(plan, up).astype(np.float32)
    _primvars(curves, {k: [v[n] for n in who] if isinstance(v, list) else np.asarray(v)[who]
                       for k, v in per_agent.items()}, UsdGeom.Tokens.uniform, UsdGeom, Sdf, Vt, Gf)
    curves.CreateCurveVertexCountsAttr(Vt.IntArray(counts))
    curves.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(xyz))
    curves.CreateWidthsAttr(Vt.FloatArray([TRAJECTORY_WIDTH]))
    curves.SetWidthsInterpolation(UsdGeom.Tokens.constant)
    if "displayColor" not in per_agent:
        curves.CreateDisplayColorAttr([Gf.Vec3f(0.5, 0.5, 0.5)])


def _prism(corners: np.ndarray, height: float):
    """Points (2k, 3), face counts and indices of a closed prism over a CCW outline."""
    k = len(corners)
    pts = np.zeros((2 * k, 3))
    pts[:k, :2] = corners
    pts[k:, :2] = corners
    pts[k:, 2] = height
    counts = [k, k] + [4] * k
    idx = list(range(k - 1, -1, -1)) + list(range(k, 2 * k))    # bottom faces down, top up
    for i in range(k):
        j = (i + 1) % k
        idx += [i, j, k + j, k + i]                              # outward side (CCW outline)
    return pts, counts, idx


def _obstacles(stage, where, obstacles, origin, height, up, UsdGeom, Vt, Tf, Gf):
    if not obstacles:
        return
    UsdGeom.Scope.Define(stage, where)
    used = set()
    for k, ob in enumerate(obstacles):
        base = Tf.MakeValidIdentifier(ob.name or f"obstacle_{k}")
        name = base if base not in used else f"{base}_{k}"
        used.add(name)
        if isinstance(ob, WalkableArea):
            _walls(stage, f"{where}/{name}", ob, origin, height, up, UsdGeom, Vt, Gf)
            continue
        if isinstance(ob, Circle):
            a = 2 * np.pi * np.arange(CIRCLE_SEGMENTS) / CIRCLE_SEGMENTS
            corners = np.stack([ob.center.real + ob.radius * np.cos(a),
                                ob.center.imag + ob.radius * np.sin(a)], axis=1)
        else:
            corners = ob.points                                  # counter-clockwise
        pts, counts, idx = _prism(corners - origin, height)
        pts = to_stage(pts, up)
        mesh = UsdGeom.Mesh.Define(stage, f"{where}/{name}")
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(pts.astype(np.float32)))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray(counts))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(idx))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        mesh.CreateExtentAttr(UsdGeom.Mesh.ComputeExtent(mesh.GetPointsAttr().Get()))
        mesh.CreateDisplayColorAttr([Gf.Vec3f(0.6, 0.35, 0.3)])


def _walls(stage, path, area, origin, height, up, UsdGeom, Vt, Gf):
    """A walkable area's walls as one double-sided Mesh: a quad of `height` on each
    edge of every ring (outline, holes, pieces); the area itself, as WKT, in the
    prim's customData ``stviz:walkable_wkt``."""
    import shapely
    pts, idx = [], []
    for ring in shapely.get_rings(shapely.get_parts(area.geometry)):
        c = shapely.get_coordinates(ring)[:-1] - origin
        k = len(c)
        if k < 3:
            continue
        base = sum(len(p) for p in pts)
        low = np.column_stack([c, np.zeros(k)])
        high = np.column_stack([c, np.full(k, height)])
        pts.append(np.vstack([low, high]))
        i = np.arange(k)
        j = (i + 1) % k
        idx.append(base + np.stack([i, j, k + j, k + i], axis=1).ravel())
    if not pts:
        return
    P = to_stage(np.vstack(pts), up)
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(P.astype(np.float32)))
    idx = np.concatenate(idx)
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray([4] * (len(idx) // 4)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray(idx.tolist()))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    mesh.CreateExtentAttr(UsdGeom.Mesh.ComputeExtent(mesh.GetPointsAttr().Get()))
    mesh.CreateDisplayColorAttr([Gf.Vec3f(0.62, 0.66, 0.74)])
    mesh.CreateDisplayOpacityAttr([0.5])
    mesh.GetPrim().SetCustomDataByKey("stviz:walkable_wkt", area.wkt)
