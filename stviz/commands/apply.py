"""`stviz apply SCENE -o OUT`: replay a scene headless and write the result."""
from __future__ import annotations

from pathlib import Path

from .common import add_scene_arguments, open_from_args, status


def register(sub):
    a = sub.add_parser("apply", help="replay a scene (or a trajectory file's saved edits) headless "
                                     "and write the edited trajectories",
                       description="Replay the scene -- composition, constraints, postprocess -- "
                                   "and write the edited trajectories (the format by OUT's suffix: "
                                   ".csv frame,agent,x,y, .txt PedPy text, .sqlite JuPedSim, "
                                   ".usd/.usda/.usdc OpenUSD; see also `stviz export`). SCENE may be "
                                   "a trajectory file: its saved "
                                   "scene (./NAME.scene.toml) is replayed when there is one.")
    add_scene_arguments(a, drawing=False)
    a.add_argument("-o", "--out", required=True, help="output file (.csv, .txt, .sqlite, .usd, .usda, .usdc)")
    a.set_defaults(func=run)


def run(args) -> int:
    from solver.io import check_writable, write_motion
    from solver.replay import run_scene
    ses = open_from_args(args)
    check_writable(args.out)              # before the (long) replay
    with status(f"replaying {args.scene}", verbose=args.verbose) as st:
        res = run_scene(ses.document(), progress=st.update)
    out = write_motion(res.motion, Path(args.out), obstacles=res.scene.obstacles)
    m = res.motion
    print(f"wrote {out}: {m.n_agents} individuals, {m.n_frames} frames at {m.fps:g} fps "
          f"({res.seconds:.2f} s)")
    return 0
