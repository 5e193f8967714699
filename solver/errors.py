"""Error types.

StvizError is bad input, and only that: its message names the cause (the
file, the individual, the frame, the parameter or the constraint), and the
CLI turns it into one line on stderr and exit status 2.  InternalError is a
bug of ours (an invariant that did not hold); Cancelled is a long run stopped
on request, with nothing changed.  Neither is bad input.
"""


class StvizError(ValueError):
    """Bad input or an unsatisfiable request, with a message naming the cause.

    The message is made safe to print: control characters that came from file
    content (ANSI escapes, NUL bytes, carriage returns) are shown as escapes
    (``\\x1b``), so no message can drive a terminal.  Escaping is idempotent,
    so a message re-raised with more context stays as it was."""

    def __init__(self, *args):
        if args and isinstance(args[0], str):
            args = (escape(args[0]), *args[1:])
        super().__init__(*args)


class InternalError(RuntimeError):
    """An invariant of stviz itself did not hold (a bug, never bad input)."""


class Cancelled(Exception):
    """A long run (a postprocess, a movie) stopped by its caller; nothing changed."""


def escape(text: str) -> str:
    """Control characters of `text` as visible escapes (\\x1b, \\x00 ...), so file
    content cannot drive the terminal; printable text (and a space) as it is."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(ch if ch.isprintable() or ch == " " else ch.encode("unicode_escape").decode("ascii")
                   for ch in text)
