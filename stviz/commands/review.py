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


class _Display:
    """The review's progress on stderr: on a terminal a bar (scenes done of all,
    running, elapsed, ETA); otherwise a line per scene as it finishes, with the
    ETA; with --verbose a line for every stage too."""

    def __init__(self, verbose):
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
        console = Console(stderr=True)
        self.verbose, self.bar, self.task = verbose, None, None
        self.done = self.total = self.running = self.ran = 0
        self.t0 = None
        if console.is_terminal and not verbose:
            self.bar = Progress(TextColumn("{task.description}"), BarColumn(),
                                TextColumn("{task.completed}/{task.total} done, "
                                           "{task.fields[running]} running"),
                                TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn(),
                                console=console, transient=True)
            self.bar.start()

    def stop(self):
        if self.bar is not None:
            self.bar.stop()
            self.bar = None

    def _eta(self):
        import time
        left = self.total - self.done
        if not self.ran or not left:
            return ""
        return f", ETA {(time.perf_counter() - self.t0) / self.ran * left:.0f} s"

    def status(self, event, k, info):
        import time
        from solver.errors import escape
        if event == "start":
            self.total, self.t0 = info["total"], time.perf_counter()
            if self.bar is not None:
                self.task = self.bar.add_task("review", total=self.total, running=0)
            return
        if event == "running":
            self.running = info["running"]
        elif event == "done":
            self.done += 1
            self.ran += not info["reused"]
            what = ("reused (inputs unchanged)" if info["reused"] else
                    f"error: {info['error']}" if info["error"] else
                    f"done, {info['seconds']:.1f} s since the start" if info.get("since_start") else
                    f"done in {info['seconds']:.1f} s")
            if self.bar is None:
                print(escape(f"[{self.done}/{self.total}] {info['name']}: {what}"
                             f"{self._eta() if not info['reused'] else ''}"), file=sys.stderr, flush=True)
        if self.bar is not None and self.task is not None:
            self.bar.update(self.task, completed=self.done, running=self.running)

    def say(self, msg):
        from solver.errors import escape
        scene = msg.startswith("[") and "/" in msg.split("]")[0]
        if self.bar is not None:
            if scene and self.task is not None:
                self.bar.update(self.task, description=f"review: {msg.split('] ', 1)[1]}", running=1)
        elif self.verbose:
            print(escape(msg), file=sys.stderr, flush=True)


def run(args) -> int:
    from stviz.paths import bundled
    from stviz.review import run_review
    from stviz.review.parallel import cores
    from solver.errors import escape
    path = Path(args.review) if args.review else bundled("review.toml")
    jobs = args.jobs if args.jobs is not None else cores()
    show = _Display(args.verbose)
    try:
        doc = run_review(path, args.output, progress=show.say, jobs=jobs, scheduler=args.scheduler,
                         force=args.force, status=show.status)
    except KeyboardInterrupt:
        show.stop()
        if show.total:
            print(escape(f"stviz: interrupted: {show.done} of {show.total} scenes done and "
                         f"kept in {Path(args.output)}; the same command finishes the rest"),
                  file=sys.stderr)
            return 130
        raise
    finally:
        show.stop()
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
