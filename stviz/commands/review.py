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
    p.add_argument("-o", "--output", "--out", dest="output", default="stviz-review", metavar="DIR",
                   help="output folder (default ./stviz-review); --out is an alias")
    p.add_argument("--no-fail", action="store_true",
                   help="exit with status 0 even when a scene breaks a rule (the report still flags it)")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="a line for every stage of every scene (default: a progress bar, or one "
                        "line per scene when stderr is not a terminal)")
    p.add_argument("-j", "--jobs", type=_jobs, default=None, metavar="N",
                   help="run N scenes at a time, one worker process each (default: the number of "
                        "cores when the review has more than one scene; 1: in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the scenes on a Dask distributed cluster (tcp://host:8786), or "
                        "local:N for a cluster of N worker processes on this machine; needs "
                        "pip install 'stviz[cluster]'. The workers read the review's files at "
                        "the same paths (a shared file system); the report is written here")
    p.add_argument("--force", action="store_true",
                   help="run every scene, even those whose inputs are unchanged since their last "
                        "run in DIR (by default those are reused)")
    from .common import add_read_arguments
    add_read_arguments(p)
    p.set_defaults(func=run)


def _jobs(text):
    import argparse
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number of processes, got {text!r}") from None
    if not 1 <= n <= 256:
        raise argparse.ArgumentTypeError(f"must be 1..256, got {n}")
    return n


def run(args) -> int:
    from stviz.paths import bundled
    from stviz.review import run_review
    from stviz.review.parallel import cores
    from solver.errors import escape
    path = Path(args.review) if args.review else bundled("review.toml")
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    console = Console(stderr=True)
    jobs = args.jobs if args.jobs is not None else cores()
    bar = None
    if console.is_terminal and not args.verbose:
        bar = Progress(TextColumn("{task.description}"), BarColumn(),
                       TextColumn("{task.completed}/{task.total} done, {task.fields[running]} running"),
                       TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                       console=console, transient=True)
        bar.start()
    task = None
    state = {"done": 0, "total": 0, "running": 0, "t0": None, "ran": 0, "ran_s": 0.0}

    def eta():
        import time
        left = state["total"] - state["done"]
        if not state["ran"] or not left:
            return ""
        per = (time.perf_counter() - state["t0"]) / state["ran"]
        return f", ETA {per * left:.0f} s"

    def status(event, k, info):
        nonlocal task
        import time
        if event == "start":
            state.update(total=info["total"], t0=time.perf_counter())
            if bar is not None:
                task = bar.add_task("review", total=info["total"], running=0)
            return
        if event == "running":
            state["running"] = info["running"]
        elif event == "done":
            state["done"] += 1
            if not info["reused"]:
                state["ran"] += 1
            what = ("reused (inputs unchanged)" if info["reused"] else
                    f"error: {info['error']}" if info["error"] else f"done in {info['seconds']:.1f} s")
            if bar is None:
                print(escape(f"[{state['done']}/{state['total']}] {info['name']}: {what}"
                             f"{eta() if not info['reused'] else ''}"), file=sys.stderr, flush=True)
        if bar is not None and task is not None:
            bar.update(task, completed=state["done"], running=state["running"])

    def say(msg):
        scene = msg.startswith("[") and "/" in msg.split("]")[0]
        if bar is not None:
            if scene and task is not None:
                bar.update(task, description=f"review: {msg.split('] ', 1)[1]}", running=1)
        elif args.verbose:
            print(escape(msg), file=sys.stderr, flush=True)
    try:
        doc = run_review(path, args.output, progress=say, jobs=jobs, scheduler=args.scheduler,
                         force=args.force, status=status)
    except KeyboardInterrupt:
        if bar is not None:
            bar.stop()
            bar = None
        if state["total"]:
            print(escape(f"stviz: interrupted: {state['done']} of {state['total']} scenes done and "
                         f"kept in {Path(args.output)}; the same command finishes the rest"),
                  file=sys.stderr)
            return 130
        raise
    finally:
        if bar is not None:
            bar.stop()
    report = escape(Path(args.output) / "report.html")
    n = len(doc["scenes"]) + len(doc.get("errors", {}))
    reused = f" ({len(doc['reused'])} reused)" if doc["reused"] else ""
    print(f"{n} scenes{reused} in {doc['total_s']:.1f} s -> {report}, "
          f"{escape(Path(args.output) / 'metrics.json')}")
    if doc.get("errors"):
        for name, msg in doc["errors"].items():
            print(escape(f"stviz: error: scene {name}: {' '.join(str(msg).split())}"), file=sys.stderr)
        print(escape(f"{len(doc['errors'])} of {n} scenes could not run (see {report})"), file=sys.stderr)
        return 2
    if doc["failed"]:
        print(escape(f"{len(doc['failed'])} of {n} scenes break a rule: "
                     f"{', '.join(doc['failed'])} (see {report})"), file=sys.stderr)
        return 0 if args.no_fail else 1
    return 0
