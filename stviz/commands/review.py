"""`stviz review [REVIEW] [-o DIR] [--no-fail]`: the main job."""
from __future__ import annotations

import sys
from pathlib import Path


def register(sub):
    p = sub.add_parser("review", help="run scene reviews: rules, pictures, report.html (the main job)",
                       description="Run each scene of a review file off-screen: apply its edits, measure, "
                                   "judge it against the review's rules, draw it, and write report.html "
                                   "and metrics.json. With no REVIEW, runs the bundled review of all "
                                   "bundled scenes. Exits with status 1 when a scene breaks a rule "
                                   "(after writing the report), unless --no-fail.")
    p.add_argument("review", nargs="?", help="review file (TOML); its scenes are found relative to it; "
                                             "default: the bundled scenes/review.toml")
    p.add_argument("-o", "--out", default="stviz-review", help="output folder (default ./stviz-review)")
    p.add_argument("--no-fail", action="store_true",
                   help="exit with status 0 even when a scene breaks a rule (the report still flags it)")
    from .common import add_read_arguments
    add_read_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from stviz.paths import bundled
    from stviz.review import run_review
    path = Path(args.review) if args.review else bundled("review.toml")
    say = lambda m: print(m, file=sys.stderr, flush=True)
    doc = run_review(path, args.out, progress=say)
    report = Path(args.out) / "report.html"
    print(f"{len(doc['scenes'])} scenes in {doc['total_s']:.1f} s -> {report}, "
          f"{Path(args.out) / 'metrics.json'}")
    if doc["failed"]:
        print(f"{len(doc['failed'])} of {len(doc['scenes'])} scenes break a rule: "
              f"{', '.join(doc['failed'])} (see {report})", file=sys.stderr)
        return 0 if args.no_fail else 1
    return 0
