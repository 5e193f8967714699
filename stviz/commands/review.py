"""`stviz review [REVIEW] [-o DIR] [--no-fail]`: the main job."""
from __future__ import annotations

import sys
from pathlib import Path


def register(sub):
    p = sub.add_parser("review", help="run scene reviews: rules, pictures, report.html (the main job)",
                       description="Run each scene of a review file off-screen: apply its compose, "
                                   "constraints and post, measure, "
                                   "judge it against the review's rules, draw it, and write report.html "
                                   "and metrics.json. With no REVIEW, runs the bundled review of all "
                                   "bundled scenes. Exits with status 1 when a scene breaks a rule "
                                   "(after writing the report), unless --no-fail.")
    p.add_argument("review", nargs="?", help="review file (TOML); its scenes are found relative to it; "
                                             "default: the bundled scenes/review.toml")
    p.add_argument("-o", "--output", "--out", dest="output", default="stviz-review", metavar="DIR",
                   help="output folder (default ./stviz-review); --out is an alias")
    p.add_argument("--no-fail", action="store_true",
                   help="exit with status 0 even when a scene breaks a rule (the report still flags it)")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="a line for every stage of every scene (default: a progress bar, or one "
                        "line per scene when stderr is not a terminal)")
    from .common import add_read_arguments
    add_read_arguments(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from stviz.paths import bundled
    from stviz.review import run_review
    path = Path(args.review) if args.review else bundled("review.toml")
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    console = Console(stderr=True)
    bar = None
    if console.is_terminal and not args.verbose:
        bar = Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                       TimeElapsedColumn(), console=console, transient=True)
        bar.start()
    task = None

    def say(msg):
        nonlocal task
        scene = msg.startswith("[") and "/" in msg.split("]")[0]
        if bar is not None:
            if scene:
                k, n = (int(x) for x in msg[1:].split("]")[0].split("/"))
                if task is None:
                    task = bar.add_task("review", total=n)
                bar.update(task, completed=k - 1, description=f"review: {msg.split('] ', 1)[1]}")
        elif args.verbose or scene:
            from solver.errors import escape
            print(escape(msg), file=sys.stderr, flush=True)
    try:
        doc = run_review(path, args.output, progress=say)
    finally:
        if bar is not None:
            bar.stop()
    from solver.errors import escape
    report = escape(Path(args.output) / "report.html")
    print(f"{len(doc['scenes'])} scenes in {doc['total_s']:.1f} s -> {report}, "
          f"{escape(Path(args.output) / 'metrics.json')}")
    if doc["failed"]:
        print(escape(f"{len(doc['failed'])} of {len(doc['scenes'])} scenes break a rule: "
                     f"{', '.join(doc['failed'])} (see {report})"), file=sys.stderr)
        return 0 if args.no_fail else 1
    return 0
