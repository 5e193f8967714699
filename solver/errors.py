"""Error types.

StvizError is bad input, and only that: its message names the cause (the
file, the individual, the frame, the parameter or the constraint), and the
CLI turns it into one line on stderr and exit status 2.  InternalError is a
bug of ours (an invariant that did not hold); Cancelled is a long run stopped
on request, with nothing changed.  Neither is bad input.
"""


class StvizError(ValueError):
    """Bad input or an unsatisfiable request, with a message naming the cause."""


class InternalError(RuntimeError):
    """An invariant of stviz itself did not hold (a bug, never bad input)."""


class Cancelled(Exception):
    """A long run (a postprocess, a movie) stopped by its caller; nothing changed."""
