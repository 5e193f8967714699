"""What a person's editing runs on, with no drawing: the session (stviz.app.session)
with its undo history (undo), opening (opening), constraints carried through
composition (carry), and the one owner of threads (jobs)."""
from .session import Session, open_session  # noqa: F401

__all__ = ["Session", "open_session"]
