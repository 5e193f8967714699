"""The `stviz` command line.

Each subcommand lives in a module stviz/cmd_<name>.py that defines
`register(subparsers)`; the parser it adds sets `func` (args -> exit code).
Our input errors (StvizError) and usage errors print one line on stderr and
exit with status 2, never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from solver.errors import StvizError


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="stviz", description="Edit group motions (Kwon et al. 2008) and view them in 3D space-time.")
    p.add_argument("--version", action="version", version="stviz 0.1.0")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    import stviz
    for mod in sorted(m.name for m in pkgutil.iter_modules(stviz.__path__) if m.name.startswith("cmd_")):
        importlib.import_module(f"stviz.{mod}").register(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except StvizError as e:
        sys.stderr.write(f"stviz: error: {e}\n".replace("\n", " ").rstrip() + "\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("stviz: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
