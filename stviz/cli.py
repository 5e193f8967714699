"""The `stviz` command line.

Each subcommand lives in a module stviz/commands/<name>.py that defines
`register(subparsers)`; the parser it adds sets `func` (args -> exit code).
Our input errors (StvizError) and usage errors print one line on stderr and
exit with status 2, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from solver.errors import Cancelled, StvizError
from solver.validate import escape


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, as a StvizError's
        import re
        m = re.fullmatch(r"argument (\S+?): ((?:must|expected) .*)", message, re.S)
        if m:                  # an option's value checked by its type: '--fps must be ...'
            message = f"{m[1].split('/')[-1]} {m[2]}"
        text = _shorten(escape(" ".join(message.split("\n")))).strip()
        sys.stderr.write(f"stviz: error: {text}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="stviz", description="Edit group motions (Kwon et al. 2008) and view them in 3D space-time.")
    p.add_argument("--version", action="version", version="stviz 0.1.0")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    from stviz import commands
    for mod in sorted(m.name for m in pkgutil.iter_modules(commands.__path__) if m.name != "common"):
        importlib.import_module(f"stviz.commands.{mod}").register(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:          # a usage error (said on stderr), --help, --version
        return e.code if isinstance(e.code, int) else 2
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return _run(args)
    except StvizError as e:
        text = _shorten(escape(" ".join(str(e).split("\n"))).strip())
        sys.stderr.write(f"stviz: error: {text}\n")
        return 2
    except Cancelled as e:
        sys.stderr.write(f"stviz: {escape(str(e))}\n")
        return 130
    except KeyboardInterrupt:
        sys.stderr.write("stviz: interrupted\n")
        return 130


def _shorten(text: str, most: int = 200) -> str:
    """A word longer than `most` characters (a 5000-character path) shown by its
    two ends, so the one line stays readable."""
    import re
    return re.sub(r"\S{%d,}" % (most + 1), lambda m: f"{m[0][:80]}...{m[0][-80:]}", text)


def _run(args) -> int:
    """The command, with its read limits (--max-rows, --max-bytes) and a progress
    bar on stderr for large files."""
    if not hasattr(args, "max_rows"):
        return int(args.func(args) or 0)
    from solver.io import read_limits
    from stviz.commands.common import ReadProgress
    progress = ReadProgress()
    try:
        with read_limits(max_rows=args.max_rows, max_bytes=args.max_bytes, progress=progress):
            return int(args.func(args) or 0)
    finally:
        progress.close()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
