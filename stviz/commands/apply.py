"""`stviz apply SCENE -o OUT`: replay a scene headless and write the result."""
from __future__ import annotations

from pathlib import Path

from stviz.review.batch import add_batch_arguments, is_batch, open_session, single
from .common import add_scene_arguments, add_unresolved_argument, check_out, judge_post, status, wrote


def register(sub):
    a = sub.add_parser("apply", help="replay a scene (or a trajectory file's saved scene) headless "
                                     "and write the edited trajectories",
                       description="Replay the scene -- composition, constraints, postprocess -- "
                                   "and write the edited trajectories (the format by OUT's suffix: "
                                   ".csv frame,agent,x,y, .txt PedPy text, .sqlite JuPedSim, "
                                   ".usd/.usda/.usdc OpenUSD; see also `stviz export`). SCENE may be "
                                   "a trajectory file: its saved "
                                   "scene (./NAME.scene.toml) is replayed when there is one. "
                                   "Several scenes, or a review file, write DIR/<scene><suffix> "
                                   "each (stviz.review.batch), with --jobs and --scheduler as "
                                   "`stviz review`.")
    add_scene_arguments(a, drawing=False, many=True)
    a.add_argument("-o", "--output", "--out", dest="output", required=True, metavar="OUT",
                   help="output file (.csv, .txt, .sqlite, .usd, .usda, .usdc); with several "
                        "scenes or a review file, a folder; --out is an alias")
    a.add_argument("--clamp", action="store_true",
                   help="move pins and drags outside the walkable area (or nearer a wall than "
                        "the body radius, threshold / 2) to the nearest point inside, and say "
                        "which; without it such a point is an error naming individual and frame")
    add_unresolved_argument(a)
    add_batch_arguments(a)
    a.set_defaults(func=run)


def run(args) -> int:
    if is_batch(args):
        from stviz.review.batch import run as batch
        return batch(args, "apply")
    return run_one(single(args))


def run_one(args) -> int:
    import time

    from solver.io import WRITE_SUFFIXES, write_motion
    t0 = time.perf_counter()
    check_out(args.output, WRITE_SUFFIXES, args=args)   # before anything is read: suffix, folder, kind
    ses = open_session(args, outputs=[args.output])     # never over an input: checked before solving
    if ses.post:
        with status(f"postprocess of {args.scene}", verbose=args.verbose) as st:
            def progress(stage, it, info):
                if stage == "collisions":
                    st.update(f"collisions pass {it}: {info['pairs']} pairs, "
                              f"{info['penetrations']} penetrations")
                else:
                    st.update(stage)
                return True
            ses.run_postprocess(progress=progress)
    judge_post(ses, args.scene, args.allow_unresolved, args.output)
    from solver.post.postprocess import check_finite
    from .export import renumbered, say, source_offset
    m = check_finite(ses.motion(), f"{args.scene}: the result")   # what solver.run_scene gives
    offset, note = source_offset(ses.timeline_before)      # the source's frame numbers, as export
    if note:
        say(f"stviz: {note}")
    m = renumbered(m, m.frame0 + offset)
    out = write_motion(m, Path(args.output), obstacles=ses.obstacles)
    print(f"wrote {wrote(out)}: {m.n_agents} individuals, {m.n_frames} frames at {m.fps:g} fps "
          f"(frames {m.frame0}..{m.frame0 + m.n_frames - 1}; {time.perf_counter() - t0:.2f} s)")
    return 0
