"""stviz/review/fmt.py: numbers to three significant figures, no exponent
noise, a unit; '-' for what was not measured."""
import math

import pytest

from stviz.review.fmt import num, pair, seconds, sig


@pytest.mark.parametrize("x,want", [(0.14142, "0.141"), (1.1567, "1.16"), (16.07, "16.1"), (132.4, "132"),
                                    (0.45, "0.45"), (9.996, "10"), (99960.0, "100000"), (-2.834, "-2.83"),
                                    (0.0, "0"), (7, "7"), (123456, "123456"), (1.234e-13, "1.23e-13"),
                                    (None, "-"), (float("nan"), "-"), (float("inf"), "inf"),
                                    (float("-inf"), "-inf"), (True, "True")])
def test_sig(x, want):
    assert sig(x) == want


@pytest.mark.parametrize("x", [0.000123456, 0.98765, 3.14159, 271.828, 12345.6, -0.0555])
def test_sig_keeps_the_value_to_its_figures(x):
    s = sig(x)
    assert "e" not in s and float(s) == pytest.approx(x, rel=5e-3)
    digits = s.lstrip("-").replace(".", "").strip("0")
    assert len(digits) <= 3                                  # three significant figures at most


def test_strip_false_keeps_trailing_zeros():
    assert sig(0.45, strip=False) == "0.450" and sig(1.0, strip=False) == "1.00"


def test_num_is_html_with_a_minus_sign_and_exponent():
    assert num(-1.5, "m") == "&minus;1.50&nbsp;m"
    assert "10<sup>-13</sup>" in num(1.234e-13) or "10<sup>&minus;13</sup>" in num(1.234e-13)
    assert num(None, "m") == "&ndash;"
    assert num(2.0, "<b>") .endswith("&lt;b&gt;")              # the unit is escaped


def test_pair_and_seconds():
    assert pair((0, 5)) == "(0, 5) m"
    assert pair((1.951, -2.834)) == "(1.95, −2.83) m"
    assert seconds(1.23456) == "1.23 s"
    assert math.isclose(float(seconds(0.5)[:-2]), 0.5)
