"""solver/errors.py: StvizError is a ValueError whose message cannot drive a
terminal (control characters escaped, idempotently); the other two are not
bad input."""
import pytest

from solver.errors import Cancelled, InternalError, StvizError, escape


@pytest.mark.parametrize("raw", ["\x1b[31mred\x1b[0m", "nul\x00byte", "cr\rlf\n", "tab\there", "\x7f", "\u202e"])
def test_control_characters_are_shown_as_escapes(raw):
    text = str(StvizError(f"file {raw}: bad"))
    assert text.isprintable()
    assert escape(text) == text                                # idempotent
    assert str(StvizError(text)) == text                       # re-raised with context: unchanged


def test_printable_text_is_kept_as_it_is():
    for s in ["plain", "ünïcödé 名前", "a b  c", ""]:
        assert escape(s) == s and str(StvizError(s)) == s


def test_escape_shows_what_it_escaped():
    assert escape("a\x1bb") == "a\\x1bb"
    assert escape("\x00") == "\\x00"


def test_the_kinds():
    assert issubclass(StvizError, ValueError)
    assert not issubclass(InternalError, ValueError) and issubclass(InternalError, RuntimeError)
    assert not issubclass(Cancelled, (ValueError, RuntimeError))
    e = StvizError(3, "x")                                     # non-string first argument: as given
    assert e.args == (3, "x")
