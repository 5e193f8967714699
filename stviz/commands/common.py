"""What several commands share: SCENE and how to read it, progress lines."""
from __future__ import annotations

import sys


def add_scene_arguments(parser, drawing=True) -> None:
    """SCENE and the options that say how to read and sample a trajectory file."""
    parser.add_argument("scene", metavar="SCENE",
                        help="scene file (.toml: clips, obstacles, options, composition, constraints, "
                             "postprocess), or a trajectory file: CSV frame,agent,x,y (needs --fps), "
                             "ETH/UCY .txt (2.5 fps unless --fps), JuPedSim .sqlite")
    parser.add_argument("--fps", type=float, default=None,
                        help="frames per second of a trajectory file's frame indices (trajectory files only)")
    parser.add_argument("--window", metavar="START:STOP", default=None,
                        help="only frames START..STOP-1 (frame indices, or seconds as '12.5s'; "
                             "trajectory files only)")
    parser.add_argument("--sample-every", type=int, default=None, metavar="K",
                        help="frames between graph planes (default: one plane per second; "
                             "trajectory files only)")
    parser.add_argument("--edits", metavar="FILE", default=None,
                        help="an older stviz edits file (JSON) of a trajectory file, converted once")
    if drawing:
        parser.add_argument("--time-scale", type=float, default=None, metavar="S",
                            help="height of one second along the time axis (default: the stack is "
                                 "as tall as the ground is wide)")
        parser.add_argument("--colour", "--color", dest="colour", default="individual",
                            choices=("individual", "group", "clip"),
                            help="colour by individual, by group (connected piece) or by clip")
    parser.add_argument("-v", "--verbose", action="store_true", help="the solver's progress lines too")


def open_from_args(args, save_as=None):
    """The Session of SCENE as the arguments say."""
    from stviz.session import Session
    ses = Session.open(args.scene, fps=args.fps, window=args.window, sample_every=args.sample_every,
                       edits=args.edits, save_as=save_as)
    for m in ses.messages:
        say(f"stviz: {m}")
    return ses


def say(line: str) -> None:
    sys.stderr.write(line + "\n")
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
