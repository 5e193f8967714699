"""`stviz review` and `stviz apply`."""
from __future__ import annotations

import sys
from pathlib import Path


def register(sub):
    p = sub.add_parser("review", help="run scene reviews: shots, metrics, report.html (the main job)",
                       description="Run each scene of a review file off-screen: apply its edits, take "
                                   "the shots, measure, and write report.html and metrics.json. With "
                                   "no REVIEW, runs the bundled review of all bundled scenes.")
    p.add_argument("review", nargs="?", help="review file (TOML); default: the bundled scenes/review.toml")
    p.add_argument("-o", "--out", default="stviz-review", help="output folder (default ./stviz-review)")
    p.set_defaults(func=run_review_cmd)
    a = sub.add_parser("apply", help="apply a scene's edit layer headless and write the edited CSV",
                       description="Replay the scene's edit list and write the edited trajectories "
                                   "in the CSV layout frame,agent,x,y.")
    a.add_argument("scene", help="scene file (TOML)")
    a.add_argument("-o", "--out", required=True, help="output CSV file")
    a.set_defaults(func=run_apply)


def run_review_cmd(args) -> int:
    from stviz.paths import bundled
    from stviz.review import run_review
    path = Path(args.review) if args.review else bundled("review.toml")
    say = lambda m: print(m, file=sys.stderr, flush=True)
    doc = run_review(path, args.out, progress=say)
    print(f"{len(doc['scenes'])} scenes in {doc['total_s']:.1f} s -> {Path(args.out) / 'report.html'}, "
          f"{Path(args.out) / 'metrics.json'}")
    return 0


def run_apply(args) -> int:
    from solver.io import write_csv
    from solver.scene import load_scene, run_scene
    from solver.io import check_writable
    scene = load_scene(args.scene)
    check_writable(args.out)              # before the (long) replay
    res = run_scene(scene, progress=lambda m: print(m, file=sys.stderr, flush=True))
    out = Path(args.out)
    write_csv(res.motion, out)
    m = res.motion
    print(f"wrote {out}: {m.n_agents} individuals, {m.n_frames} frames at {m.fps:g} fps ({res.seconds:.2f} s)")
    return 0
