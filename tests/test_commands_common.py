"""stviz.commands.common: the argparse types accept what they say and refuse
the rest with the documented words; check_out refuses a wrong suffix and an
input before anything is read; judge_post applies the one rule (refuse,
write with a warning, or draw with a warning); ReadProgress says nothing of
small files and a line per quarter of a large one; check_time_scale bounds
the stack's height; wrote and say escape control characters."""
from __future__ import annotations

import argparse
import io
from types import SimpleNamespace

import pytest

from solver.dev.synth import two_rows
from solver.errors import StvizError
from solver.io import write_csv
from stviz.app.session import Session
from stviz.commands.common import (MAX_COUNT, ReadProgress, _count, check_out, check_time_scale,
                                   judge_post, number, say, whole, wrote)
from test_view_ops import two_groups


def test_number_accepts_finite_values_in_range_and_names_the_rest():
    p = number(0, 10)
    assert p("2.5") == 2.5 and p("10") == 10.0
    for text, words in [("abc", "must be a number, got 'abc'"), ("nan", "finite"), ("inf", "finite"),
                        ("11", "between 0 and 10"), ("1" * 500, "finite")]:
        with pytest.raises(argparse.ArgumentTypeError, match=words):
            p(text)
    with pytest.raises(argparse.ArgumentTypeError, match="must be > 0"):
        number(positive=True)("0")
    with pytest.raises(argparse.ArgumentTypeError, match="<= 3"):
        number(hi=3)("4")
    with pytest.raises(argparse.ArgumentTypeError, match=r"\.\.\."):
        number()("x" * 100)                                   # the text shown shortened


def test_whole_accepts_whole_numbers_and_refuses_huge_ones_without_parsing_them():
    w = whole(1, 100)
    assert w(" 7 ") == 7 and w("+3") == 3
    for text, words in [("2.5", "whole number"), ("0", ">= 1"), ("101", "<= 100"),
                        ("9" * 40, "<= 100, got a number of 40 digits"),
                        ("-" + "9" * 40, ">= 1, got a negative number of 40 digits")]:
        with pytest.raises(argparse.ArgumentTypeError, match=words):
            w(text)
    assert _count("0") is None and _count("12") == 12           # 0: no limit
    with pytest.raises(argparse.ArgumentTypeError, match="0: no limit"):
        _count("-1")
    with pytest.raises(argparse.ArgumentTypeError):
        _count(str(MAX_COUNT + 1))


def test_check_out_refuses_a_wrong_suffix_and_an_input(tmp_path):
    src = tmp_path / "rows.csv"
    write_csv(two_rows(), src)
    before = src.read_bytes()
    with pytest.raises(StvizError, match=r"\.obj"):
        check_out(tmp_path / "out.obj", (".csv", ".txt"))
    with pytest.raises(StvizError):
        check_out(src, (".csv",), args=SimpleNamespace(scene=str(src), edits=None))
    assert src.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["rows.csv"]
    check_out(tmp_path / "out.csv", (".csv",))                  # fine; nothing made
    assert not (tmp_path / "out.csv").exists()


def _unresolved():
    ses = Session.for_motion(two_groups(), threshold=0.5)
    ses.post = [{"op": "collisions", "max_iterations": 0}]
    ses.run_postprocess("collisions")
    return ses


def test_judge_post_refuses_writes_with_a_warning_or_draws(capsys):
    ses = _unresolved()
    with pytest.raises(StvizError, match="nothing written to out.csv .--allow-unresolved"):
        judge_post(ses, "s.toml", allow=False, out="out.csv")
    judge_post(ses, "s.toml", allow=True, out="out.csv")
    assert capsys.readouterr().err.strip().endswith("written anyway (--allow-unresolved)")
    judge_post(ses, "s.toml")
    err = capsys.readouterr().err
    assert err.startswith("stviz: warning: s.toml: ") and err.strip().endswith("drawn as it is")
    fine = Session.for_motion(two_groups(), threshold=0.5)
    judge_post(fine, "s.toml", allow=False, out="out.csv")      # no pass run: nothing to judge
    assert capsys.readouterr().err == ""


class _Stream(io.StringIO):
    def isatty(self):
        return False


def test_read_progress_says_nothing_of_small_files_and_quarters_of_large_ones():
    s = _Stream()
    rp = ReadProgress(s)
    rp("small.csv", 10, 1000, "bytes")
    assert s.getvalue() == ""
    total = ReadProgress.MIN_BYTES * 2
    for k in range(0, 101, 5):
        rp("/data/big.csv.gz", total * k // 100, total, "bytes")
    lines = s.getvalue().splitlines()
    assert [l.split(": ")[2].split("%")[0] for l in lines] == ["0", "25", "50", "75", "100"]
    assert all(l.startswith("stviz: reading big.csv.gz: ") for l in lines)
    s2 = _Stream()
    rows = ReadProgress(s2)
    for n in (10, ReadProgress.MIN_ROWS, ReadProgress.MIN_ROWS + 5, 2 * ReadProgress.MIN_ROWS):
        rows("t.txt", n, None, "rows")
    assert s2.getvalue().splitlines() == [f"stviz: reading t.txt: {ReadProgress.MIN_ROWS} rows",
                                          f"stviz: reading t.txt: {2 * ReadProgress.MIN_ROWS} rows"]


def test_check_time_scale_bounds_the_stacks_height():
    ses = Session.for_motion(two_rows())
    check_time_scale(SimpleNamespace(time_scale=None), ses)
    check_time_scale(SimpleNamespace(time_scale=10.0), ses)
    from solver.validate import MAX_COORD
    span = float(ses.graph.times[-1] - ses.graph.times[0])
    check_time_scale(SimpleNamespace(time_scale=MAX_COORD / span * 0.99), ses)
    with pytest.raises(StvizError, match=f"the {span:g} s scene would stand"):
        check_time_scale(SimpleNamespace(time_scale=MAX_COORD / span * 1.01), ses)


def test_wrote_and_say_escape_control_characters(capsys):
    assert "\n" not in wrote("a\nb.csv") and "\x1b" not in wrote("\x1b[31m.csv")
    say("line\x1b[2Jend")
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "\x1b" not in err and "end" in err
