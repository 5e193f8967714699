"""The one error type stviz raises for bad input.

Every message names its cause: the file, the individual (agent), the frame,
the parameter or the constraint.  The CLI turns it into one line on stderr
and exit status 2.
"""


class StvizError(ValueError):
    """Bad input or an unsatisfiable request, with a message naming the cause."""
