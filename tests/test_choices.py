"""stviz/choices.py: the names offered are the ones the scene and the camera take."""
import pytest

from solver.errors import StvizError
from stviz.choices import COLOUR_BY, PRESETS, SHOW
from stviz.spacetime.options import DrawOptions


def test_names_are_distinct_and_plain():
    for names in (SHOW, COLOUR_BY, PRESETS):
        assert len(set(names)) == len(names) and all(n.isidentifier() for n in names)


def test_every_offered_name_is_accepted_and_nothing_else():
    for s in SHOW:
        assert DrawOptions(show=s).show == s
    for c in COLOUR_BY:
        assert DrawOptions(colour=c).colour == c
    with pytest.raises(StvizError):
        DrawOptions(show=SHOW[0].upper())
    with pytest.raises(StvizError):
        DrawOptions(colour="agent")


def test_the_module_imports_nothing():
    import ast
    import stviz.choices as m
    tree = ast.parse(open(m.__file__, encoding="utf-8").read())
    assert not any(isinstance(n, (ast.Import, ast.ImportFrom)) for n in ast.walk(tree))
