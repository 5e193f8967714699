"""solver/validate.py: each check accepts exactly its kind of value and
refuses the rest with a StvizError naming `what`; show() keeps messages
short and printable."""
import math

import numpy as np
import pytest

from solver.errors import StvizError
from solver.validate import (MAX_COORD, check_bool, check_fps, check_frame, check_id, check_int,
                             check_keys, check_list, check_number, check_pair, check_point,
                             check_positive, check_str, show)

BAD_NUMBERS = [True, False, "1", None, [1], float("nan"), float("inf"), -float("inf"), 10 ** 400, 1 + 2j]


@pytest.mark.parametrize("bad", BAD_NUMBERS)
def test_check_number_refuses_what_is_not_a_finite_real(bad):
    with pytest.raises(StvizError) as e:
        check_number(bad, "the speed")
    assert str(e.value).startswith("the speed") and len(str(e.value)) < 200


@pytest.mark.parametrize("good,want", [(1, 1.0), (2.5, 2.5), (np.float32(0.5), 0.5), (np.int64(3), 3.0)])
def test_check_number_returns_a_python_float(good, want):
    v = check_number(good, "x")
    assert v == want and type(v) is float


def test_bounds_positive_and_integer():
    assert check_number(5, "x", lo=5, hi=5) == 5.0
    for kw, v in [(dict(lo=0), -1e-9), (dict(hi=1), 1.0000001), (dict(positive=True), 0.0),
                  (dict(integer=True), 2.5)]:
        with pytest.raises(StvizError):
            check_number(v, "x", **kw)
    assert check_int(3.0, "n") == 3 and type(check_int(3.0, "n")) is int
    assert check_positive(1e-300, "r") == 1e-300
    with pytest.raises(StvizError):
        check_fps(0, "fps")
    assert check_fps(25, "fps") == 25.0
    with pytest.raises(StvizError):
        check_frame(1e16, "frame")


@pytest.mark.parametrize("bad", [[1], [1, 2, 3], "12", (1, "a"), [float("nan"), 0], [MAX_COORD * 2, 0], None])
def test_check_pair_refuses(bad):
    with pytest.raises(StvizError):
        check_pair(bad, "at")


def test_check_pair_and_point_accept_lists_tuples_arrays_and_complex():
    assert check_pair((1, 2), "at") == [1.0, 2.0] and check_pair(np.array([1, 2]), "at") == [1.0, 2.0]
    assert check_point([3, -4], "p") == 3 - 4j and check_point(np.complex128(1 + 1j), "p") == 1 + 1j
    for bad in (complex(math.inf, 0), complex(0, 2 * MAX_COORD)):
        with pytest.raises(StvizError):
            check_point(bad, "p")


def test_bool_str_id_list_keys():
    assert check_bool(np.bool_(True), "b") is True
    with pytest.raises(StvizError):
        check_bool("false", "b")
    assert check_str("a", "s", choices=("a", "b")) == "a"
    for bad in ("", 3, "c"):
        with pytest.raises(StvizError):
            check_str(bad, "s", choices=("a", "b"))
    assert check_id(np.int64(7), "id") == 7 and type(check_id(np.int64(7), "id")) is int
    assert check_id("p1", "id") == "p1"
    for bad in (True, "", 1.5, [1], {"a": 1}):
        with pytest.raises(StvizError):
            check_id(bad, "id")
    assert check_list((1, 2), "l") == [1, 2]
    with pytest.raises(StvizError):
        check_list([], "l", nonempty=True)
    with pytest.raises(StvizError) as e:
        check_keys({"a": 1, "zz": 2}, {"a", "b"}, "[graph]")
    assert "zz" in str(e.value) and "a, b" in str(e.value)
    with pytest.raises(StvizError) as e:
        check_keys({"a": 1}, {"a", "b"}, "[graph]", required=("b",))
    assert "'b'" in str(e.value)


def test_show_is_short_printable_and_plain():
    assert show(np.float64(0.5)) == "0.5" and show([np.int64(1), np.float32(2.0)]) == "[1, 2.0]"
    assert len(show("x" * 1000)) <= 80 and show("\x1b[2J").isprintable()
    assert "bits" in show(2 ** 1000)

    class Bad:
        def __repr__(self):
            raise RuntimeError("no")
    assert show(Bad()) == "<Bad>"
