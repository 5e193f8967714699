"""`stviz export SCENE -o OUT`: the scene's result in another tool's format.

The format follows OUT's suffix: .csv (frame,agent,x,y), .txt (PedPy's text
layout), .sqlite (JuPedSim's trajectory database), .usd / .usda / .usdc
(OpenUSD: instanced people, trajectories, obstacles), .vtm / .vtp (the
space-time meshes for ParaView).
"""
from __future__ import annotations

from pathlib import Path

from .common import add_scene_arguments, add_unresolved_argument, check_time_scale, judge_post, say, say_messages

#: frames from which an export reports its progress
PROGRESS_FROM = 1000


def register(sub):
    from solver.io import READ_FORMATS, WRITE_SUFFIXES
    from stviz.vtk_export import SUFFIXES
    known = ", ".join(sorted(set(WRITE_SUFFIXES) | set(SUFFIXES)))
    p = sub.add_parser(
        "export", help="write the scene's result as CSV, PedPy text, JuPedSim SQLite, USD or VTK",
        description="Replay SCENE (a TOML scene with its edits, or a trajectory file with its "
                    f"saved scene) and write the result; the format by OUT's suffix ({known}). "
                    ".vtm/.vtp hold the space-time meshes (tubes, graph, planes, obstacles); "
                    "the other formats the trajectories, and USD and SQLite the obstacles too.")
    add_scene_arguments(p)
    p.add_argument("-o", "--output", required=True, metavar="OUT", help=f"file to write ({known})")
    p.add_argument("--format", choices=READ_FORMATS, default=None,
                   help="format of a trajectory SCENE (default: detected)")
    p.add_argument("--original", action="store_true",
                   help="export the sources before the edits instead of the result")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
    add_unresolved_argument(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from solver.errors import StvizError
    from solver.io import WRITE_SUFFIXES, check_writable, write_motion
    from stviz.session import Session
    from stviz.vtk_export import SUFFIXES, spacetime_meshes, write_vtk

    out = Path(args.output)
    suffix = out.suffix.lower()
    if suffix not in WRITE_SUFFIXES and suffix not in SUFFIXES:
        raise StvizError(f"{out}: unknown output format {suffix or '(no suffix)'!r} "
                         f"(known: {', '.join(sorted(set(WRITE_SUFFIXES) | set(SUFFIXES)))})")
    ses = Session.open(args.scene, fps=args.fps, window=args.window, sample_every=args.sample_every,
                       edits=args.edits, format=args.format)
    say_messages(ses, args)
    check_time_scale(args, ses)
    check_writable(out)                    # before the (long) replay; never over an input
    if ses.post and ses.stale and not args.original:
        ses.run_postprocess()
    if not args.original:
        judge_post(ses, args.scene, args.allow_unresolved, out)
    from solver.postprocess import check_finite
    motion = check_finite(ses.timeline_before.motion() if args.original else ses.motion(),
                          f"{args.scene}: the {'sources' if args.original else 'result'}")
    if suffix in SUFFIXES:
        from stviz.spacetime import DrawOptions
        z = None if args.original else ses.post_positions()
        z = (ses.original_positions() if args.original else ses.editor.positions) if z is None else z
        meshes = spacetime_meshes(ses.graph, z, ses.original_positions(), ses.obstacles,
                                  DrawOptions(time_scale=args.time_scale, colour=args.colour,
                                              axes=False, legend=False))
        _check_meshes(meshes, args)
        path = write_vtk(meshes, out)
        print(f"wrote {path}: {', '.join(meshes)} ({ses.graph.N} individuals, {ses.graph.T} planes)")
        return 0
    progress = None if args.quiet or motion.n_frames < PROGRESS_FROM else _progress(out)
    path = write_motion(motion, out, obstacles=ses.obstacles, progress=progress)
    print(f"wrote {path}: {motion.n_agents} individuals, {motion.n_frames} frames at "
          f"{motion.fps:g} fps")
    return 0


def _progress(out):
    shown = [-1]

    def report(done, total):
        pct = 100 * done // max(total, 1)
        if done and pct // 20 > shown[0]:
            shown[0] = pct // 20
            say(f"stviz: writing {out}: {pct}% ({done}/{total} frames)")
    return report


def _check_meshes(meshes, args) -> None:
    """Every point of the space-time meshes finite, else StvizError naming the mesh."""
    import numpy as np

    from solver.errors import StvizError
    for name, mesh in meshes.items():
        pts = getattr(mesh, "points", None)
        if pts is not None and len(pts) and not np.isfinite(np.asarray(pts)).all():
            raise StvizError(f"{args.output}: the {name} mesh has points that are not finite "
                             f"(--time-scale {args.time_scale}); nothing written")
