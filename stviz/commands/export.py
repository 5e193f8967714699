"""`stviz export SCENE -o OUT`: the scene's result in another tool's format.

The format follows OUT's suffix: .csv (frame,agent,x,y), .txt (PedPy's text
layout), .sqlite (JuPedSim's trajectory database), .usd / .usda / .usdc
(OpenUSD: instanced people, trajectories, obstacles), .vtm / .vtp (the
space-time meshes for ParaView), .pvd (a ParaView time series of the motion).

Frame numbers are the source's (in its frame indices, as ``--window`` counts
them): an export of frames 100..129 numbers them 100..129 in every format,
when the scene's clips agree on that numbering (one source, or several
placed at their own frames); else the scene's timeline numbers them.
``--output-fps`` resamples the motion with §6's splines
(:func:`solver.post.resample.resample` through every frame) before writing.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .common import (add_scene_arguments, add_unresolved_argument, check_out, check_time_scale,
                     judge_post, say, say_messages, wrote)

#: frames from which an export reports its progress
PROGRESS_FROM = 1000
#: most positions (each individual's frames, summed) a resampled export may hold (800 MB)
MAX_RESAMPLED_CELLS = 50_000_000
#: the formats of the space-time meshes (the graph, not a motion)
MESH_SUFFIXES = (".vtm", ".vtp")


def register(sub):
    from solver.io import READ_FORMATS, WRITE_SUFFIXES
    from stviz.vtk_export import SUFFIXES
    known = ", ".join(sorted(set(WRITE_SUFFIXES) | set(SUFFIXES)))
    p = sub.add_parser(
        "export", help="write the scene's result as CSV, PedPy text, JuPedSim SQLite, USD or VTK",
        description="Replay SCENE (a TOML scene with its compose, constraints and post, or a "
                    "trajectory file with its "
                    f"saved scene) and write the result; the format by OUT's suffix ({known}). "
                    ".vtm/.vtp hold the space-time meshes (tubes, graph, planes, obstacles), "
                    ".pvd the motion as a ParaView time series; the other formats the "
                    "trajectories, and USD and SQLite the obstacles too.  Frames keep the "
                    "source's numbers (also with --window).")
    add_scene_arguments(p, many=True)
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help=f"file to write ({known}); with several scenes or a review file, a folder "
                        f"(DIR/<scene><suffix> each)")
    p.add_argument("--format", choices=READ_FORMATS, default=None,
                   help="format of a trajectory SCENE (default: detected)")
    p.add_argument("--original", action="store_true",
                   help="export the sources before compose, constraints and post instead of the result")
    p.add_argument("--output-fps", "--out-fps", dest="output_fps", type=float, default=None,
                   metavar="F",
                   help="write the motion at F frames per second, resampled with the cubic "
                        "splines of the postprocess (a 2.5 fps source plays smoothly in a DCC); "
                        "not for .vtm/.vtp (--fps is the rate of a trajectory file's frames)")
    p.add_argument("--up-axis", choices=("y", "z"), default=None,
                   help="USD only: the stage's up axis (default z; y for Houdini's and Maya's "
                        "default Y-up scenes: plan (x, y) is written as (x, 0, -y))")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    add_unresolved_argument(p)
    from stviz.review.batch import add_batch_arguments
    add_batch_arguments(p, "export")
    p.set_defaults(func=run)


def run(args) -> int:
    from stviz.review.batch import is_batch, single
    if is_batch(args):
        from stviz.review.batch import run as batch
        return batch(args, "export")
    return run_one(single(args))


def run_one(args) -> int:
    from solver.errors import StvizError
    from solver.io import WRITE_SUFFIXES, write_motion
    from stviz.session import Session, is_scene_file
    from stviz.vtk_export import SUFFIXES, spacetime_meshes, write_pvd, write_vtk

    out = Path(args.output)
    suffix = out.suffix.lower()
    check_out(out, set(WRITE_SUFFIXES) | set(SUFFIXES), args=args)   # before anything is read
    up_axis = getattr(args, "up_axis", None)
    output_fps = getattr(args, "output_fps", None)
    if up_axis is not None and WRITE_SUFFIXES.get(suffix) != "usd":
        raise StvizError(f"{wrote(out)}: --up-axis is for USD output (.usd, .usda, .usdc)")
    if output_fps is not None:
        if not (math.isfinite(output_fps) and output_fps > 0):
            raise StvizError(f"--output-fps must be a frame rate > 0, got {output_fps:g}")
        if suffix in MESH_SUFFIXES:
            raise StvizError(f"{wrote(out)}: --output-fps resamples a motion; the space-time meshes "
                             f"of {suffix} are not frames (use .pvd, .usd, .csv, .txt or .sqlite)")
    if args.fps is not None and is_scene_file(args.scene):
        raise StvizError(f"{args.scene}: --fps is the frame rate of a trajectory file's frames, "
                         f"and a TOML scene sets its sources' own; to write the export at another "
                         f"rate use --output-fps")
    if suffix in (".vtm", ".pvd"):
        from stviz.vtk_files import check_block_folder
        check_block_folder(out)            # ours or not there yet: before the scene's replay
    if getattr(args, "entry", None) is not None:          # a review entry of a batch
        from stviz.review.batch import open_session
        ses = open_session(args, outputs=[out])
    else:
        ses = Session.open(args.scene, fps=args.fps, window=args.window, sample_every=args.sample_every,
                           edits=args.edits, format=args.format, outputs=[out])   # never over an input
    say_messages(ses, args)
    check_time_scale(args, ses)
    if ses.post and ses.stale and not args.original:
        ses.run_postprocess()
    if not args.original:
        judge_post(ses, args.scene, args.allow_unresolved, out)
    offset, note = source_offset(ses.timeline_before)
    if note:
        say(f"stviz: {note}")
    if suffix in MESH_SUFFIXES:
        from stviz.spacetime import DrawOptions
        z = None if args.original else ses.post_positions()
        z = (ses.original_positions() if args.original else ses.positions) if z is None else z
        meshes = spacetime_meshes(ses.graph, z, ses.original_positions(), ses.obstacles,
                                  DrawOptions(time_scale=args.time_scale, colour=args.colour,
                                              axes=False, legend=False),
                                  frame0=ses.graph.motion.frame0 + offset)
        _check_meshes(meshes, args)
        path = write_vtk(meshes, out)
        print(f"wrote {wrote(path)}: {', '.join(meshes)} ({ses.graph.N} individuals, {ses.graph.T} planes)")
        return 0
    from solver.post.postprocess import check_finite
    motion = check_finite(ses.timeline_before.motion() if args.original else ses.motion(),
                          f"{args.scene}: the {'sources' if args.original else 'result'}")
    motion = renumbered(motion, motion.frame0 + offset)
    if output_fps is not None:
        motion = check_finite(resampled(motion, output_fps), f"{args.scene}: the resampled result")
    agents = agent_attributes(ses.graph, motion, args.colour)
    progress = None if args.quiet or motion.n_frames < PROGRESS_FROM else _progress(out)
    if suffix == ".pvd":
        path = write_pvd(motion, out, agents={"group": agents["group"]})
    elif WRITE_SUFFIXES[suffix] == "usd":
        path = write_motion(motion, out, obstacles=ses.obstacles, progress=progress,
                            up_axis=up_axis or "z", agents=agents)
    else:
        path = write_motion(motion, out, obstacles=ses.obstacles, progress=progress)
    print(f"wrote {wrote(path)}: {motion.n_agents} individuals, {motion.n_frames} frames at "
          f"{motion.fps:g} fps (frames {motion.frame0}..{motion.frame0 + motion.n_frames - 1})")
    return 0


def source_offset(timeline) -> tuple[int, str | None]:
    """(source frame - timeline frame, note): the offset that numbers the timeline's
    frames as its clips' sources do (a windowed clip's motion keeps its first
    frame's number as frame0); 0 and a note when the clips disagree."""
    offsets = {int(c.motion.frame0) - int(c.start) for c in timeline.clips}
    if len(offsets) == 1:
        return offsets.pop(), None
    return 0, ("the clips' sources number their frames differently; the export numbers "
               "frames on the scene's timeline")


def renumbered(motion, frame0):
    """``motion`` with row 0 numbered ``frame0`` (the positions shared, not copied)."""
    from solver.motion import Motion
    if frame0 == motion.frame0:
        return motion
    return motion.with_(frame0=int(frame0))


def resampled(motion, fps):
    """``motion`` at ``fps`` through §6's splines (solver.post.resample.resample): a cubic
    spline through every frame of each individual, sampled at the frames
    n / fps (n whole: the new frame numbers), so frame0 / old fps and
    new frame0 / fps are the same instant when that is a whole new frame (else
    the first new frame after it)."""
    from solver.errors import StvizError
    from solver.graph import MotionGraph
    from solver.post.resample import resample

    if fps == motion.fps:
        return motion                                    # the same frames: nothing to resample
    frames = int(motion.n_frames * fps / motion.fps) + 2
    cells = int(motion.n_samples * fps / motion.fps) + 2 * motion.n_agents   # each one's frames
    if cells > MAX_RESAMPLED_CELLS:
        raise StvizError(f"--output-fps {fps:g}: {frames} frames of {motion.n_agents} individuals, "
                         f"about {cells} positions (the {motion.n_samples} at {motion.fps:g} fps), "
                         f"is more than {MAX_RESAMPLED_CELLS} positions; choose a lower rate or a "
                         f"--window")
    g = MotionGraph(motion, sample_every=1)
    first = motion.frame0 / motion.fps                   # seconds of row 0 on the source's clock
    n0 = math.ceil(first * fps - 1e-9)
    shift = first - n0 / fps                             # new clock: t' = t + shift (t from row 0)
    r = resample(g, g.pos, g.times + shift, fps=fps, on_grid=False)
    return r.with_(frame0=n0, source=motion.source, clip=motion.clip,      # the runs, as they are
                   meta={**motion.meta, "resampled_from_fps": motion.fps})


def agent_attributes(graph, motion, colour="individual") -> dict:
    """Per individual of ``motion``: ``group`` (the connected piece of the graph,
    -1 if not in it), ``clip`` (its clip's name) and ``displayColor`` (0..1 RGB,
    as the view colours it by ``colour``)."""
    from stviz.spacetime import PALETTE
    g = graph
    index = {str(a): k for k, a in enumerate(g.ids)}
    comp = np.full(g.N, -1, np.int64)
    comp[np.asarray(g.vagent)] = np.asarray(g.component)       # one piece per individual
    at = np.array([index.get(str(a), -1) for a in motion.ids])
    group = np.where(at >= 0, comp[np.maximum(at, 0)], -1)
    clips = motion.clip or g.motion.clip
    clip = [str(clips[k]) if clips is not None and len(clips) == motion.n_agents else "clip"
            for k in range(motion.n_agents)]
    if colour == "group":
        key = group
    elif colour == "clip":
        key = np.unique(clip, return_inverse=True)[1]
    else:
        key = np.where(at >= 0, at, np.arange(motion.n_agents))
    rgb = PALETTE[np.asarray(key) % len(PALETTE)] / 255.0
    return {"group": group.astype(np.int32), "clip": clip, "displayColor": rgb}


def _progress(out):
    shown = [-1]

    def report(done, total):
        pct = 100 * done // max(total, 1)
        if done and pct // 20 > shown[0]:
            shown[0] = pct // 20
            say(f"stviz: writing {wrote(out)}: {pct}% ({done}/{total} frames)")
    return report


def _check_meshes(meshes, args) -> None:
    """Every point of the space-time meshes finite, else StvizError naming the mesh."""
    import numpy as np

    from solver.errors import StvizError
    for name, mesh in meshes.items():
        pts = getattr(mesh, "points", None)
        if pts is not None and len(pts) and not np.isfinite(np.asarray(pts)).all():
            raise StvizError(f"{wrote(args.output)}: the {name} mesh has points that are not finite "
                             f"(--time-scale {args.time_scale}); nothing written")
