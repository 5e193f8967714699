#!/usr/bin/env python
"""Simulate the paper's source motions with JuPedSim; write scenes/motions/.

    python scenes/generate.py [--only NAME [--only NAME ...]] [--out DIR]

Kwon et al. 2008, section 7, edit group motions "obtained from rule-based
crowd simulation".  This script produces those sources with JuPedSim
(``pip install 'stviz[sim]'``, i.e. ``jupedsim``):

* ``two_groups_bumping`` -- 30 individuals in two groups of 15 walking towards
  each other in an open hall and passing through (450 frames at 30 fps).
* ``battlefield`` -- 50 individuals streaming densely along an S-shaped
  corridor (3958 frames at 30 fps, about 132 s).  The downtown scene's clips
  are cut from this motion by the scene files.
* the figure cases (small groups marching straight along +x in the open hall,
  every agent on its own lane; the scene files scenes/figN.toml edit them):
  ``fig3`` (5 in two rows, 3 in front and 2 behind, 10 s), ``fig5`` (a 3 x 3
  block, 10 s), ``fig7`` (5 walking abreast, 10 s), ``fig9`` (a circular
  group of 25 in rings of 1, 8 and 16, 20 s) and ``fig10`` (a 2 x 4 block,
  10 s).  Fig. 8 reuses ``two_groups_bumping``.

Each scene is simulated with JuPedSim's collision-free speed model on a
shapely walkable polygon, the agents following waypoint journeys.  The
simulator writes its own SQLite trajectory file (``SqliteTrajectoryWriter``)
to a temporary directory; that file is read back with
:func:`solver.io.read_jupedsim`, resampled to the scene's fps if the written
frame rate differs, cut to the scene's frame count, rounded to 1 mm and
written as

* ``NAME.csv.gz`` or ``NAME.csv.xz`` -- compressed CSV ``frame,agent,x,y``
  (metres, frames 0..F-1, JuPedSim agent ids, rows by frame then id).  gzip
  (header without file name or time stamp) where it keeps the file well
  under 1 MB; xz for the long battlefield clip, where gzip cannot (1.4 MB).
  :func:`solver.io.read_motion` recognises both by their magic bytes.
* ``NAME.json`` -- the sidecar: fps, frame and individual counts, groups,
  walkable area and the full simulation provenance (JuPedSim version, model,
  parameters, seed, dt, sha256 of the compressed file and of the CSV text).

Everything is seeded (numpy ``default_rng(seed)``) and JuPedSim's models are
deterministic, so a re-run with the same JuPedSim version writes the same
bytes.  Load a result with
``read_motion("scenes/motions/battlefield.csv.xz", fps=30)`` (the fps is in
the sidecar and in the scene files).
"""
from __future__ import annotations

import argparse
import gzip
import hashlib
import json
import lzma
import math
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:                 # run as a script from anywhere
    sys.path.insert(0, str(ROOT))

from solver.errors import StvizError          # noqa: E402
from solver.io import atomic_write_bytes, atomic_write_text, read_jupedsim, read_motion  # noqa: E402
from solver.motion import Motion              # noqa: E402

OUT = ROOT / "scenes" / "motions"

#: Decimal places written (1 mm).
DECIMALS = 3

#: Deterministic compressors: gzip without file name or time stamp; xz (no
#: time stamps in the format).  read_motion recognises both by magic bytes.
COMPRESSORS = {
    "gz": lambda b: gzip.compress(b, compresslevel=9, mtime=0),
    "xz": lambda b: lzma.compress(b, format=lzma.FORMAT_XZ, preset=9 | lzma.PRESET_EXTREME),
}

#: Model parameters of jupedsim.CollisionFreeSpeedModel (JuPedSim's defaults,
#: written out so the provenance does not depend on them).
CFSM = {"strength_neighbor_repulsion": 8.0, "range_neighbor_repulsion": 0.1,
        "strength_geometry_repulsion": 5.0, "range_geometry_repulsion": 0.02}


@dataclass
class Scene:
    name: str
    description: str
    frames: int                  # frames written
    fps: float                   # frame rate written
    seed: int
    dt: float                    # simulation time step, s
    build: object                # build(jps, sim, rng, scene) -> (agent groups, provenance)
    walkable: object             # walkable(scene) -> shapely Polygon
    speed_mean: float = 1.3      # desired speed ~ N(mean, sd), clipped to [lo, hi]
    speed_sd: float = 0.1
    speed_clip: tuple = (1.0, 1.6)
    radius: float = 0.2          # agent radius, m
    time_gap: float = 1.0        # CFSM time gap, s
    compression: str = "gz"      # "gz" or "xz" (see COMPRESSORS)
    extra: dict = field(default_factory=dict)
    output: str = "csv"          # "csv" (compressed CSV) or "sqlite" (a JuPedSim file with its walls)


# ---------------------------------------------------------------------------
# two groups bumping
# ---------------------------------------------------------------------------

HALL = (-25.0, -8.0, 25.0, 8.0)          # xmin, ymin, xmax, ymax of the open hall


def _hall(scene):
    from shapely import box
    return box(*HALL)


def _formation(rng, center, rows, cols, spacing, jitter):
    """rows x cols grid around center (x across rows, y across cols), jittered."""
    cx, cy = center
    xs = (np.arange(rows) - (rows - 1) / 2) * spacing
    ys = (np.arange(cols) - (cols - 1) / 2) * spacing
    pts = np.array([(cx + x, cy + y) for x in xs for y in ys])
    return pts + rng.uniform(-jitter, jitter, pts.shape)


def _build_two_groups(jps, sim, rng, scene):
    """Group A (ids 1..15) starts left walking +x, group B (16..30) right walking -x.

    Each agent's journey is one exit square straight ahead on its own lane at
    the far wall, out of reach within the clip, so everybody is present in
    all frames.  Group B is shifted 1 m sideways so the groups bump into
    each other off-centre and pass through.
    """
    e = scene.extra
    groups = {}
    for label, cx, cy, heading in (("A", -e["start_x"], 0.0, +1.0), ("B", e["start_x"], e["offset_y"], -1.0)):
        pts = _formation(rng, (cx, cy), e["rows"], e["cols"], e["spacing"], e["jitter"])
        ids = []
        for (x, y) in pts:
            gx = heading * (HALL[2] - 1.0)
            ex = sim.add_exit_stage([(gx - 0.3, y - 0.3), (gx + 0.3, y - 0.3),
                                     (gx + 0.3, y + 0.3), (gx - 0.3, y + 0.3)])
            journey = sim.add_journey(jps.JourneyDescription([ex]))
            ids.append(_add_agent(jps, sim, rng, scene, (x, y), journey, ex))
        groups[label] = ids
    return groups, {"hall": list(HALL), "exits": "one 0.6 m square per agent at x = +/-24 on its own lane"}


# ---------------------------------------------------------------------------
# battlefield: S-shaped corridor
# ---------------------------------------------------------------------------

def _s_centreline(e, step=0.5):
    """(K, 2) points of the corridor centreline: straight, left half-turn, right half-turn, straight."""
    r, l_in, l_out, back = e["radius"], e["entry"], e["exit"], e["back"]
    pts = [(-back + t, 0.0) for t in np.arange(0.0, back + l_in, step)]
    n = max(8, int(math.ceil(math.pi * r / step)))
    a = np.linspace(-math.pi / 2, math.pi / 2, n, endpoint=False)           # first bend, counter-clockwise
    pts += [(l_in + r * math.cos(t), r + r * math.sin(t)) for t in a]
    a = np.linspace(-math.pi / 2, -3 * math.pi / 2, n, endpoint=False)      # second bend, clockwise
    pts += [(l_in + r * math.cos(t), 3 * r + r * math.sin(t)) for t in a]
    pts += [(l_in + t, 4 * r) for t in np.arange(step, l_out + step / 2, step)]
    return np.array(pts)


def _corridor(scene):
    from shapely import LineString
    e = scene.extra
    line = LineString(_s_centreline(e))
    poly = line.buffer(e["width"] / 2, cap_style="flat", join_style="round", quad_segs=8)
    return poly.simplify(0.01)


def _build_battlefield(jps, sim, rng, scene):
    """All 50 agents (ids 1..50) share one journey: waypoints every few metres
    along the S centreline, then an exit at the far end that the stream does
    not reach within the clip, so everybody is present in all frames."""
    e = scene.extra
    line = _s_centreline(e)
    seg = np.r_[0.0, np.cumsum(np.hypot(*np.diff(line, axis=0).T))]
    s_stops = np.arange(e["back"] + e["waypoint_every"], seg[-1], e["waypoint_every"])
    stops = []
    for s in s_stops:
        x = float(np.interp(s, seg, line[:, 0]))
        y = float(np.interp(s, seg, line[:, 1]))
        stops.append(sim.add_waypoint_stage((x, y), e["waypoint_distance"]))
    end = line[-1]
    w = e["width"] / 2 - 0.05
    ex = sim.add_exit_stage([(end[0] - 1.0, end[1] - w), (end[0] - 0.1, end[1] - w),
                             (end[0] - 0.1, end[1] + w), (end[0] - 1.0, end[1] + w)])
    desc = jps.JourneyDescription(stops + [ex])
    for a, b in zip(stops, stops[1:] + [ex]):
        desc.set_transition_for_stage(a, jps.Transition.create_fixed_transition(b))
    journey = sim.add_journey(desc)

    # start block: rows across the corridor, columns back from x = 0
    cols = int(math.ceil(scene.extra["individuals"] / e["start_rows"]))
    pts = _formation(rng, (-(cols - 1) * e["spacing"] / 2 - 0.5, 0.0), cols, e["start_rows"],
                     e["spacing"], e["jitter"])[: e["individuals"]]
    ids = [_add_agent(jps, sim, rng, scene, (x, y), journey, stops[0]) for x, y in pts]
    return {"all": ids}, {"waypoints": len(stops), "centreline_length_m": round(float(seg[-1]), 3)}


# ---------------------------------------------------------------------------
# figure cases: small formations marching straight along +x
# ---------------------------------------------------------------------------

def _rings(counts, spacing):
    """[dx, dy] offsets of concentric rings: counts[k] points on radius k * spacing."""
    pts = []
    for k, n in enumerate(counts):
        if k == 0:
            pts += [[0.0, 0.0]] * n
            continue
        a = 2 * math.pi * (np.arange(n) + 0.5 * (k % 2)) / n
        pts += [[round(k * spacing * math.cos(t), 6) + 0.0, round(k * spacing * math.sin(t), 6) + 0.0] for t in a]
    return pts


def _build_march(jps, sim, rng, scene):
    """Agents at ``start`` + ``offsets`` (x forward, y to the left; ids in the
    order of the offsets), jittered, each walking +x on its own lane towards
    a 0.6 m exit square at x = 24 that it does not reach within the clip.
    ``groups`` names rows of the formation by their offsets' indices."""
    e = scene.extra
    sx, sy = e["start"]
    off = np.asarray(e["offsets"], float)
    pts = off + (sx, sy) + rng.uniform(-e["jitter"], e["jitter"], off.shape)
    gx = HALL[2] - 1.0
    ids = []
    for (x, y) in pts:
        ex = sim.add_exit_stage([(gx - 0.3, y - 0.3), (gx + 0.3, y - 0.3),
                                 (gx + 0.3, y + 0.3), (gx - 0.3, y + 0.3)])
        journey = sim.add_journey(jps.JourneyDescription([ex]))
        ids.append(_add_agent(jps, sim, rng, scene, (x, y), journey, ex))
    groups = {k: [ids[i] for i in v] for k, v in e.get("groups", {"all": list(range(len(ids)))}).items()}
    return groups, {"hall": list(HALL), "heading": [1.0, 0.0],
                    "exits": "one 0.6 m square per agent at x = +24 on its own lane"}


def _march(name, description, seed, offsets, start, frames=301, groups=None, jitter=0.05,
           speed_sd=0.02, time_gap=0.5, **kw):
    extra = {"start": list(start), "offsets": [list(map(float, o)) for o in offsets], "jitter": jitter}
    if groups:
        extra["groups"] = groups
    return Scene(name=name, description=description, frames=frames, fps=30.0, seed=seed, dt=1 / 120,
                 build=_build_march, walkable=_hall, speed_mean=1.3, speed_sd=speed_sd,
                 speed_clip=(1.2, 1.4), time_gap=time_gap, extra=extra, **kw)


FIG3 = _march("fig3", "Fig. 3: five individuals marching in two rows, 3 in front and 2 behind",
              20080803, [(0, 1), (0, 0), (0, -1), (-1, 0.5), (-1, -0.5)], (-8.0, 0.0),
              groups={"front": [0, 1, 2], "back": [3, 4]})
FIG5 = _march("fig5", "Fig. 5: a 3 x 3 formation marching straight", 20080805,
              [(-r, c) for r in range(3) for c in (1, 0, -1)], (-7.0, 0.0),
              groups={"row1": [0, 1, 2], "row2": [3, 4, 5], "row3": [6, 7, 8]})
FIG7 = _march("fig7", "Fig. 7: five individuals walking abreast, 1.2 m apart", 20080870,
              [(0, 2.4 - 1.2 * k) for k in range(5)], (-8.0, 0.0))
FIG9 = _march("fig9", "Fig. 9: a circular group of 25 walking straight", 20080809,
              _rings([1, 8, 16], 1.0), (-13.0, 0.0), frames=601, time_gap=0.3,
              groups={"centre": [0], "inner": list(range(1, 9)), "outer": list(range(9, 25))})
FIG10 = _march("fig10", "Fig. 10: a 2 x 4 block marching straight", 20080810,
               [(-r, 1.5 - c) for r in range(2) for c in range(4)], (-8.0, 0.0),
               groups={"front": [0, 1, 2, 3], "back": [4, 5, 6, 7]})
FIGURES = (FIG3, FIG5, FIG7, FIG9, FIG10)


# ---------------------------------------------------------------------------
# scenes
# ---------------------------------------------------------------------------

TWO_GROUPS = Scene(
    name="two_groups_bumping",
    description="30 individuals in two groups of 15 walking towards each other and passing through",
    frames=450, fps=30.0, seed=20080806, dt=1 / 120,
    build=_build_two_groups, walkable=_hall,
    extra={"rows": 3, "cols": 5, "spacing": 0.9, "jitter": 0.15, "start_x": 9.0, "offset_y": 1.0},
)

BATTLEFIELD = Scene(
    name="battlefield",
    description="50 individuals streaming densely along an S-shaped corridor",
    frames=3958, fps=30.0, seed=20080807, dt=1 / 120,
    build=_build_battlefield, walkable=_corridor,
    # 50 x 3958 rows: gzip gives 1.4 MB at 1 mm (1.15 MB even at 1 cm); xz ~0.65 MB
    compression="xz",
    speed_mean=1.3, speed_sd=0.05, speed_clip=(1.2, 1.4), time_gap=0.7,
    extra={"individuals": 50, "width": 5.0, "radius": 20.0, "entry": 20.0, "exit": 70.0,
           "back": 12.0, "waypoint_every": 4.0, "waypoint_distance": 2.0,
           "start_rows": 5, "spacing": 0.8, "jitter": 0.12},
)

# ---------------------------------------------------------------------------
# building: two rooms, a corridor and doors (issue 20's guide-curve scene)
# ---------------------------------------------------------------------------

#: rooms, corridor, doors and a column (a hole), metres; walls are 0.3 m thick
BUILDING = {
    "room_a": (0.0, 0.0, 10.0, 9.0),             # west room, where the group starts
    "corridor": (10.3, 0.0, 46.0, 3.5),          # along +x to the exit
    "room_b": (17.0, 3.8, 35.0, 12.0),           # north of the corridor
    "door_a": (10.0, 0.8, 10.3, 3.2),            # room A -> corridor, 2.4 m
    "door_b1": (19.2, 3.5, 22.8, 3.8),           # corridor -> room B, 3.6 m
    "door_b2": (29.2, 3.5, 32.8, 3.8),           # room B -> corridor, 3.6 m
    "column": (2.0, 1.5, 3.0, 2.5),              # a hole in room A
}


def _building(scene):
    """The walkable area: room A, the corridor and room B joined by their doors,
    minus a column in room A (a polygon with a hole, non-convex)."""
    from shapely import box, union_all
    b = BUILDING
    parts = [box(*b[k]) for k in ("room_a", "corridor", "room_b", "door_a", "door_b1", "door_b2")]
    return union_all(parts).difference(box(*b["column"])).normalize()


def _build_building(jps, sim, rng, scene):
    """A group of 8 (ids 1..8, 2 abreast) starts in room A, leaves through its door
    and walks east along the corridor, past room B's doors, towards an exit it
    does not reach within the clip (so everybody is present in all frames)."""
    e = scene.extra
    stops = [sim.add_waypoint_stage(tuple(p), e["waypoint_distance"]) for p in e["waypoints"]]
    x1 = BUILDING["corridor"][2]
    ex = sim.add_exit_stage([(x1 - 1.0, 0.3), (x1 - 0.2, 0.3), (x1 - 0.2, 3.2), (x1 - 1.0, 3.2)])
    desc = jps.JourneyDescription(stops + [ex])
    for a, b in zip(stops, stops[1:] + [ex]):
        desc.set_transition_for_stage(a, jps.Transition.create_fixed_transition(b))
    journey = sim.add_journey(desc)
    pts = _formation(rng, tuple(e["start"]), e["rows"], e["cols"], e["spacing"], e["jitter"])
    ids = [_add_agent(jps, sim, rng, scene, (x, y), journey, stops[0]) for x, y in pts]
    return {"group": ids}, {"building": {k: list(v) for k, v in BUILDING.items()},
                            "exit_x": x1 - 0.6}


BUILDING_SCENE = Scene(
    name="building",
    description="a group of 8 leaving a room through its door and walking along a corridor "
                "past a second room",
    frames=301, fps=10.0, seed=20260020, dt=1 / 100,
    build=_build_building, walkable=_building, output="sqlite",
    speed_mean=1.3, speed_sd=0.03, speed_clip=(1.2, 1.4), time_gap=0.5,
    extra={"rows": 4, "cols": 2, "spacing": 0.8, "jitter": 0.05, "start": [5.0, 6.5],
           "waypoints": [[8.5, 2.0], [12.0, 1.75], [20.0, 1.75], [30.0, 1.75]],
           "waypoint_distance": 1.0},
)

SCENES = {s.name: s for s in (TWO_GROUPS, BATTLEFIELD, *FIGURES, BUILDING_SCENE)}


def _add_agent(jps, sim, rng, scene, pos, journey, stage):
    v0 = float(np.clip(rng.normal(scene.speed_mean, scene.speed_sd), *scene.speed_clip))
    params = jps.CollisionFreeSpeedModelAgentParameters(
        position=(float(pos[0]), float(pos[1])), journey_id=journey, stage_id=stage,
        desired_speed=v0, time_gap=scene.time_gap, radius=scene.radius)
    return sim.add_agent(params)


# ---------------------------------------------------------------------------
# simulate, resample, write
# ---------------------------------------------------------------------------

def simulate(scene: Scene, workdir: Path):
    """Run JuPedSim; return (Motion at scene.fps with scene.frames rows, groups, provenance)."""
    import jupedsim as jps

    rng = np.random.default_rng(scene.seed)
    walkable = scene.walkable(scene)
    every = max(1, round(1 / (scene.fps * scene.dt)))
    if abs(every * scene.dt * scene.fps - 1) > 1e-9:
        every = 1                              # dt does not divide 1/fps: write all, resample below
    db = workdir / f"{scene.name}.sqlite"
    writer = jps.SqliteTrajectoryWriter(output_file=db, every_nth_frame=every)
    sim = jps.Simulation(model=jps.CollisionFreeSpeedModel(**CFSM), geometry=walkable,
                         dt=scene.dt, trajectory_writer=writer)
    groups, where = scene.build(jps, sim, rng, scene)
    duration = (scene.frames - 1) / scene.fps
    steps = int(math.ceil(duration / scene.dt - 1e-9))
    steps += (-steps) % every                  # end on a written iteration
    sim.iterate(steps)
    writer.close()

    raw = read_jupedsim(db)
    motion = resample_time(raw, scene.fps, scene.frames, where=scene.name)
    # JuPedSim's agent ids count up across all simulations in a process; renumber
    # 1..N in creation order so a scene's ids do not depend on what ran before it.
    created = [a for ids in groups.values() for a in ids]
    renumber = {a: k + 1 for k, a in enumerate(created)}
    if sorted(renumber) != sorted(motion.ids):
        raise StvizError(f"{scene.name}: simulation wrote agents {sorted(motion.ids)}, created {created}")
    motion = Motion(motion.positions, [renumber[a] for a in motion.ids], motion.fps)
    groups = {k: [renumber[a] for a in v] for k, v in groups.items()}
    provenance = {
        "simulator": "JuPedSim", "jupedsim_version": jps.__version__,
        "model": "CollisionFreeSpeedModel", "model_parameters": dict(CFSM),
        "agent_parameters": {"desired_speed": {"mean": scene.speed_mean, "sd": scene.speed_sd,
                                               "clip": list(scene.speed_clip)},
                             "time_gap": scene.time_gap, "radius": scene.radius},
        "seed": scene.seed, "rng": "numpy.random.default_rng(seed)",
        "agent_ids": "1..N in creation order (JuPedSim's own ids renumbered)",
        "dt": scene.dt, "written_every_nth_step": every, "simulator_fps": raw.fps,
        "simulated_seconds": steps * scene.dt, "layout": {**scene.extra, **where},
    }
    return motion, groups, provenance, walkable


def resample_time(motion: Motion, fps: float, frames: int, where="motion") -> Motion:
    """``frames`` frames at ``fps`` from frame 0 of ``motion``, linear in time between its frames.

    Exact (no interpolation) when ``motion.fps`` equals ``fps``.  An agent is
    present at an output time only when present at both neighbouring input
    frames.
    """
    if abs(motion.fps - fps) <= 1e-9 * fps:
        if motion.n_frames < frames or motion.frame0 != 0:
            raise StvizError(f"{where}: simulation wrote frames {motion.frame0}..{motion.frame0 + motion.n_frames - 1}, "
                             f"need 0..{frames - 1}")
        return Motion(motion.positions[:frames].copy(), motion.ids, fps, 0, None, {})
    t_in = (motion.frame0 + np.arange(motion.n_frames)) / motion.fps
    t_out = np.arange(frames) / fps
    if t_out[-1] > t_in[-1] + 1e-9 or t_in[0] > 1e-9:
        raise StvizError(f"{where}: simulation covers {t_in[0]:.3f}..{t_in[-1]:.3f} s, "
                         f"need 0..{t_out[-1]:.3f} s")
    j = np.clip(np.searchsorted(t_in, t_out, side="right") - 1, 0, motion.n_frames - 2)
    w = ((t_out - t_in[j]) / (t_in[j + 1] - t_in[j]))[:, None, None]
    p = motion.positions
    out = (1 - w) * p[j] + w * p[j + 1]        # NaN where either neighbour is absent
    exact = np.isclose(w[:, 0, 0], 0.0)
    out[exact] = p[j[exact]]
    return Motion(out, motion.ids, fps, 0, None, {})


def csv_text(motion: Motion) -> bytes:
    """CSV frame,agent,x,y (ASCII) rounded to 1 mm, rows by frame then id."""
    order = np.argsort(np.asarray(motion.ids))
    ids = [motion.ids[i] for i in order]
    p = motion.positions[:, order]
    lines = ["frame,agent,x,y"]
    for f in range(p.shape[0]):
        for n, a in enumerate(ids):
            x, y = p[f, n]
            if np.isnan(x):
                continue
            lines.append(f"{f},{a},{_mm(x)},{_mm(y)}")
    return ("\n".join(lines) + "\n").encode("ascii")


def _mm(v: float) -> str:
    s = f"{v:.{DECIMALS}f}"
    if float(s) == 0.0:
        s = f"{0.0:.{DECIMALS}f}"              # no "-0.000"
    return s


def _json(d: dict) -> str:
    """One top-level key per line, each value compact."""
    body = ",\n".join(f" {json.dumps(k)}: {json.dumps(v)}" for k, v in d.items())
    return "{\n" + body + "\n}\n"


def walking_speeds(motion: Motion) -> np.ndarray:
    """Per-individual mean speed, m/s, over its presence."""
    d = np.hypot(*np.diff(motion.positions, axis=0).transpose(2, 0, 1))   # (F-1, N)
    return np.nanmean(d, axis=0) * motion.fps


def generate(scene: Scene, out: Path) -> dict:
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="stviz-jps-") as tmp:
        motion, groups, provenance, walkable = simulate(scene, Path(tmp))
    present = motion.present
    if not present.all():
        gone = [motion.ids[n] for n in np.nonzero(~present.all(axis=0))[0]]
        raise StvizError(f"{scene.name}: agents {gone} are not present in every frame "
                         f"(they reached an exit?); lengthen the path")
    text = csv_text(motion)
    if scene.output == "sqlite":
        # the JuPedSim trajectory file itself, its walkable area in the geometry table
        from solver.io import write_jupedsim
        data_path = out / f"{scene.name}.sqlite"
        order = np.argsort(np.asarray(motion.ids))
        mm = Motion(np.round(motion.positions[:, order], DECIMALS),
                    [motion.ids[i] for i in order], motion.fps)
        write_jupedsim(mm, data_path, walkable_wkt=walkable.wkt)
        data = data_path.read_bytes()
    else:
        data = COMPRESSORS[scene.compression](text)
        data_path = out / f"{scene.name}.csv.{scene.compression}"
        atomic_write_bytes(data_path, data)
    check = read_motion(data_path, fps=scene.fps)      # what users will load
    assert check.positions.shape == (scene.frames, len(motion.ids), 2)
    err = np.abs(check.positions - motion.positions[:, np.argsort(np.asarray(motion.ids))]).max()
    assert err <= 0.5 * 10 ** -DECIMALS + 1e-9, err

    speeds = walking_speeds(check)
    sidecar = {
        "file": data_path.name,
        **({"compression": {"gz": "gzip", "xz": "xz"}[scene.compression], "format": "csv",
            "columns": ["frame", "agent", "x", "y"]} if scene.output == "csv" else
           {"format": "jupedsim", "walkable_wkt": walkable.wkt}),
        "description": scene.description, "units": "m",
        "fps": scene.fps, "frames": scene.frames, "frame0": 0,
        "individuals": check.n_individuals, "decimals": DECIMALS,
        "groups": {k: [int(i) for i in v] for k, v in groups.items()},
        "walkable": [[round(x, 3), round(y, 3)] for x, y in walkable.exterior.coords],
        **({"holes": [[[round(x, 3), round(y, 3)] for x, y in h.coords] for h in walkable.interiors]}
           if list(walkable.interiors) else {}),
        "bounds": [round(float(v), 3) for v in (*np.nanmin(check.positions, axis=(0, 1)),
                                               *np.nanmax(check.positions, axis=(0, 1)))],
        "mean_speed_mps": {"min": round(float(speeds.min()), 3), "median": round(float(np.median(speeds)), 3),
                           "max": round(float(speeds.max()), 3)},
        "generator": "scenes/generate.py", **provenance,
        "sha256": hashlib.sha256(data).hexdigest(),
        "csv_sha256": hashlib.sha256(text).hexdigest(),
        "csv_bytes": len(text),
    }
    json_path = out / f"{scene.name}.json"
    atomic_write_text(json_path, _json(sidecar))
    return {"name": scene.name, "csv": data_path, "json": json_path, "bytes": len(data),
            "frames": scene.frames, "individuals": check.n_individuals, "fps": scene.fps,
            "speeds": sidecar["mean_speed_mps"], "sha256": sidecar["sha256"],
            "seconds": time.perf_counter() - t0}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", choices=sorted(SCENES), action="append",
                    help="generate only this scene (repeat for several)")
    ap.add_argument("--out", type=Path, default=OUT, help=f"output directory (default {OUT})")
    args = ap.parse_args(argv)
    try:
        import jupedsim  # noqa: F401
    except ImportError:
        print("generate.py needs JuPedSim: pip install 'stviz[sim]'  (or: pip install jupedsim)",
              file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    names = list(dict.fromkeys(args.only)) if args.only else list(SCENES)
    try:
        for name in names:
            r = generate(SCENES[name], args.out)
            s = r["speeds"]
            print(f"{r['csv']}: {r['individuals']} individuals x {r['frames']} frames at "
                  f"{r['fps']:g} fps, {r['bytes']:,} bytes, mean speed {s['min']}..{s['max']} m/s "
                  f"(median {s['median']}), sha256 {r['sha256'][:12]}  [{r['seconds']:.1f} s]")
            print(f"{r['json']}: sidecar")
    except StvizError as exc:
        print(f"generate.py: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
