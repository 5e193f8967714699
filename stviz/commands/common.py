"""What several commands share: SCENE and how to read it, progress lines."""
from __future__ import annotations

import sys
from pathlib import Path


def add_scene_arguments(parser, drawing=True, many=False) -> None:
    """SCENE and the options that say how to read and sample a trajectory file
    (many: SCENE [SCENE ...], a list)."""
    parser.add_argument("scene", metavar="SCENE", nargs="+" if many else None,
                        help=("one or more of: " if many else "") + "scene file (.toml: clips, obstacles, options, composition, constraints, "
                             "postprocess), or a trajectory file: CSV frame,agent,x,y (needs --fps), "
                             "ETH/UCY .txt (2.5 fps unless --fps), JuPedSim .sqlite")
    from solver.validate import FPS_RANGE, MAX_FRAME
    parser.add_argument("--fps", type=number(*FPS_RANGE), default=None,
                        help="frames per second of a trajectory file's frame indices (trajectory files only)")
    parser.add_argument("--window", metavar="START:STOP", default=None,
                        help="only frames START..STOP-1 (frame indices, or seconds as '12.5s'; "
                             "trajectory files only)")
    parser.add_argument("--sample-every", type=whole(1, MAX_FRAME), default=None, metavar="K",
                        help="frames between graph planes (default: one plane per second; "
                             "trajectory files only)")
    parser.add_argument("--edits", metavar="FILE", default=None,
                        help="an older stviz edits file (JSON) of a trajectory file, converted once")
    if drawing:
        parser.add_argument("--time-scale", type=number(positive=True, hi=MAX_TIME_SCALE), default=None,
                            metavar="S",
                            help="height of one second along the time axis (default: the stack is "
                                 "as tall as the ground is wide)")
        parser.add_argument("--colour", "--color", dest="colour", default="individual",
                            choices=("individual", "group", "clip"),
                            help="colour by individual, by group (connected piece) or by clip")
    parser.add_argument("-v", "--verbose", action="store_true", help="the solver's progress lines too")
    add_read_arguments(parser)


def add_read_arguments(parser) -> None:
    """--max-rows and --max-bytes: the bounds of every file read (solver.io.read_limits)."""
    from solver.io import MAX_BYTES, MAX_ROWS
    parser.add_argument("--max-rows", type=_count, default=MAX_ROWS, metavar="N",
                        help=f"refuse a trajectory file with more than N data rows (default {MAX_ROWS}; "
                             f"0: no limit)")
    parser.add_argument("--max-bytes", type=_count, default=MAX_BYTES, metavar="N",
                        help=f"refuse a gzip/xz file that inflates to more than N bytes (default "
                             f"{MAX_BYTES}; 0: no limit)")


def _count(text):
    import argparse
    n = whole(None, MAX_COUNT)(text)
    if n < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0 (0: no limit), got {n}")
    return n or None


#: Largest --time-scale (metres of stack height per second); the stack's whole
#: height (the scale times the clip's duration) must also stay within
#: validate.MAX_COORD (see check_time_scale).
MAX_TIME_SCALE = 1e6
#: Largest count option (--max-rows, --max-bytes, --repeats): 2^62.
MAX_COUNT = 1 << 62


def _shown(text) -> str:
    from solver.validate import escape
    text = str(text)
    return escape(repr(text if len(text) <= 40 else text[:37] + "..."))


def number(lo=None, hi=None, positive=False):
    """An argparse type: a finite number in [lo, hi] (> 0 with positive); the
    error (argparse prefixes the option's name) shows the text, shortened."""
    import argparse
    import math

    def parse(text):
        try:
            v = float(text) if len(str(text)) <= 400 else math.inf
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {_shown(text)}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {_shown(text)}")
        if positive and v <= 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {_shown(text)}")
        if lo is not None and hi is not None and not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"must be between {lo:g} and {hi:g}, got {_shown(text)}")
        if lo is not None and v < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo:g}, got {_shown(text)}")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi:g}, got {_shown(text)}")
        return v
    parse.__name__ = "number"
    return parse


def whole(lo=None, hi=None):
    """An argparse type: a whole number in [lo, hi], at most 30 digits read."""
    import argparse
    import re

    def parse(text):
        t = str(text).strip()
        if not re.fullmatch(r"[+-]?\d+", t):
            raise argparse.ArgumentTypeError(f"must be a whole number, got {_shown(text)}")
        digits = len(t.lstrip("+-"))
        if len(t.lstrip("+-").lstrip("0")) > 30:
            bound = f"<= {hi:g}" if hi is not None and not t.startswith("-") else f">= {lo:g}" \
                if lo is not None and t.startswith("-") else "within range"
            sign = "a negative" if t.startswith("-") else "a"
            raise argparse.ArgumentTypeError(f"must be {bound}, got {sign} number of {digits} digits")
        n = int(t)
        if lo is not None and n < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo:g}, got {n}")
        if hi is not None and n > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi:g}, got {n}")
        return n
    parse.__name__ = "whole number"
    return parse


class ReadProgress:
    """progress(name, done, total, unit) for solver.io: a rich progress bar on
    stderr while a large file is read (a line per quarter when stderr is not a
    terminal); small files say nothing."""

    MIN_BYTES = 32 << 20
    MIN_ROWS = 1_000_000

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.bar = None
        self.task = None
        self.name = None
        self.said = -1

    def __call__(self, name, done, total, unit):
        if name != self.name:
            if self.bar is not False:
                self.close()
            self.name, self.said = name, -1
        big = (total or 0) >= self.MIN_BYTES if unit == "bytes" else done >= self.MIN_ROWS
        if not big:
            return
        label = f"reading {Path(name).name}"
        if not self.stream.isatty() or self.bar is False:
            if total:
                q = int(4 * done / total)
                if q > self.said:
                    self.said = q
                    self.stream.write(f"stviz: {label}: {100 * done // total}% of {total >> 20} MB\n")
            elif done // self.MIN_ROWS > self.said:
                self.said = done // self.MIN_ROWS
                self.stream.write(f"stviz: {label}: {done} rows\n")
            self.stream.flush()
            return
        if self.bar is None:
            from rich.console import Console
            from rich.progress import BarColumn, DownloadColumn, Progress, TextColumn, TimeRemainingColumn
            cols = [TextColumn("{task.description}"), BarColumn()]
            cols += [DownloadColumn(), TimeRemainingColumn()] if unit == "bytes" else \
                [TextColumn("{task.completed:,.0f} rows")]
            from rich.errors import LiveError
            bar = Progress(*cols, console=Console(file=self.stream), transient=True)
            try:
                bar.start()
            except LiveError:            # another bar is live (the review's): say it in lines
                self.bar = False
                return self(name, done, total, unit)
            self.bar = bar
            self.task = self.bar.add_task(label, total=total)
        self.bar.update(self.task, completed=done)

    def close(self):
        if self.bar:
            self.bar.stop()
        self.bar = None


def open_from_args(args, save_as=None, outputs=()):
    """The Session of SCENE as the arguments say; `outputs` (files the command
    writes) are checked once the inputs are read, before anything is solved."""
    from stviz.session import Session
    ses = Session.open(args.scene, fps=args.fps, window=args.window, sample_every=args.sample_every,
                       edits=args.edits, save_as=save_as, outputs=outputs,
                       clamp=getattr(args, "clamp", False))
    say_messages(ses, args)
    check_time_scale(args, ses)
    return ses


def check_out(path, suffixes=None, what="output", args=None):
    """A command's output, checked before anything is read or solved
    (solver.io.files.check_target with probe: suffix, folder writable, never an
    input -- SCENE and --edits of `args` included -- or a non-regular file)."""
    from solver.io.files import check_target
    inputs = (getattr(args, "scene", None), getattr(args, "edits", None))
    return check_target(path, suffixes, probe=True, what=what, inputs=inputs)


def wrote(path) -> str:
    """A path as a line shows it: control characters (a newline) escaped."""
    from solver.errors import escape
    return escape(str(path))


def say_messages(ses, args) -> None:
    """What opening said (a continued scene, a converted older edits file) on stderr;
    that a scene's entries were replayed only with --verbose (a scene file always replays them)."""
    for m in ses.messages:
        if getattr(args, "verbose", False) or not m.startswith("replayed "):
            say(f"stviz: {m}")


def add_unresolved_argument(parser) -> None:
    parser.add_argument("--allow-unresolved", action="store_true",
                        help="write the result even when a collision pass left pairs closer than "
                             "the threshold or points inside an obstacle (said on stderr); without "
                             "it such a result is not written and the exit status is 2")


def post_problems(ses) -> list:
    """solver.post.postprocess.unresolved of the session's last postprocess run (none
    when it has not run on this state)."""
    from solver.post.postprocess import unresolved
    if not ses.post or ses.post_result is None or ses.stale:
        return []
    return unresolved(ses.post_result[1])


def judge_post(ses, scene, allow=None, out=None) -> None:
    """The one rule for a postprocess result a command reports: when a
    collision pass did not achieve its threshold (solver.post.postprocess.unresolved),
    apply and export (allow False) refuse with StvizError -- nothing written,
    exit 2 -- unless --allow-unresolved (allow True: written, a warning line
    says what remains); shot and movie (allow None) draw it and warn."""
    from solver.errors import StvizError
    from solver.post.postprocess import describe_unresolved
    problems = post_problems(ses)
    if not problems:
        return
    text = f"{scene}: " + "; ".join(describe_unresolved(p) for p in problems)
    if allow is False:
        raise StvizError(f"{text}; nothing written to {wrote(out)} (--allow-unresolved writes it anyway)")
    say(f"stviz: warning: {text}" + ("; written anyway (--allow-unresolved)" if allow else
                                     "; drawn as it is"))


def check_time_scale(args, ses) -> None:
    """--time-scale times the scene's duration within validate.MAX_COORD: the
    drawn stack's height stays a finite, representable length."""
    from solver.errors import StvizError
    from solver.validate import MAX_COORD
    scale = getattr(args, "time_scale", None)
    if scale is None:
        return
    g = ses.graph
    span = float(g.times[-1] - g.times[0])
    if scale * span > MAX_COORD:
        raise StvizError(f"--time-scale {scale:g}: the {span:g} s scene would stand "
                         f"{scale * span:.3g} m tall, beyond {MAX_COORD:g} m; give a smaller scale")


def say(line: str) -> None:
    from solver.errors import escape
    sys.stderr.write(escape(line) + "\n")
    sys.stderr.flush()


class progress_bar:
    """A rich progress bar on stderr, as a callable progress(k, n); quiet when
    stderr is not a terminal (a line at the end instead)."""

    def __init__(self, what: str):
        self.what = what
        self._bar = None
        self._task = None
        self.n = 0

    def __enter__(self):
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
        console = Console(stderr=True)
        if console.is_terminal:
            self._bar = Progress(TextColumn("{task.description}"), BarColumn(),
                                 TextColumn("{task.completed}/{task.total}"), TimeRemainingColumn(),
                                 console=console, transient=True)
            self._bar.__enter__()
        return self

    def __call__(self, k, n):
        self.n = n
        if self._bar is not None:
            if self._task is None:
                self._task = self._bar.add_task(self.what, total=n)
            self._bar.update(self._task, completed=k)
        return True

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.__exit__(*exc)
        return False


class status:
    """A rich spinner on stderr while long work runs (a terminal only); `update(msg)`
    changes its text.  With verbose the messages are printed as lines instead."""

    def __init__(self, what: str, verbose=False):
        self.what, self.verbose = what, verbose
        self._status = None

    def __enter__(self):
        from rich.console import Console
        console = Console(stderr=True)
        if console.is_terminal and not self.verbose:
            self._status = console.status(self.what)
            self._status.__enter__()
        return self

    def update(self, msg: str) -> None:
        if self.verbose:
            say(msg)
        elif self._status is not None:
            self._status.update(f"{self.what}: {msg}")

    def __exit__(self, *exc):
        if self._status is not None:
            self._status.__exit__(*exc)
        return False
