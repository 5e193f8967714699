"""`stviz review [REVIEW] [-o DIR]`: the main job."""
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
    from .common import add_read_arguments
    add_read_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from stviz.paths import bundled
    from stviz.review import run_review
    path = Path(args.review) if args.review else bundled("review.toml")
    say = lambda m: print(m, file=sys.stderr, flush=True)
    doc = run_review(path, args.out, progress=say)
    print(f"{len(doc['scenes'])} scenes in {doc['total_s']:.1f} s -> {Path(args.out) / 'report.html'}, "
          f"{Path(args.out) / 'metrics.json'}")
    return 0
