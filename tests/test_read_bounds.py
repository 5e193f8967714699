"""The text readers' bounds and grammar (issue 21): every text format -- CSV,
ETH/UCY and the simulators' tables once read through PedPy (crowd:it,
Pathfinder CSV and JSON, Viswalk, PedPy text) -- goes through reading.TextBlocks
and stops at max_rows, the line bound and the byte bounds; numbers follow one
grammar on both reading paths; no row vanishes; every refusal is one line
naming the file and the line."""
import gzip
import json
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

import solver.io.csv as csvmod
import solver.io.ethucy as ethmod
import solver.io.reading as readmod
import solver.io.table as tablemod
from conftest import ROOT
from solver.errors import StvizError
from solver.io import read_motion
from solver.io.reading import MAX_LINE, MAX_OTHER_LINES

CROWDIT = "pedID,time,posX,posY\n"
PATHFINDER = "t,id,name,x,y,z\ns,,,m,m,m\n"
VISWALK = "$VISION\n* comment\n$PEDESTRIAN:NO;SIMSEC;COORDCENTX;COORDCENTY\n"
PEDPY = "# framerate: 10 fps\n# id frame x/m y/m\n"


def crowdit_rows(n_t=5, agents=(1, 2), time="{t!r}"):
    return "".join(f"{a},{time.format(t=k / 10)},{k * 0.1!r},{a}.0\n"
                   for k in range(n_t) for a in agents)


def put(tmp_path, name, data):
    p = tmp_path / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))
    return p


def outcome(path, **kw):
    """('motion', positions bytes, ids, frame0, fps) or ('error', message)."""
    try:
        m = read_motion(path, **kw)
    except StvizError as e:
        return ("error", str(e))
    return ("motion", m.positions.tobytes(), m.ids, m.frame0, m.fps)


def both_paths(monkeypatch, path, **kw):
    """The outcome line by line and with every block through pandas' C parser; they must agree."""
    slow = outcome(path, **kw)
    with monkeypatch.context() as mp:
        for mod in (csvmod, ethmod, tablemod):
            mp.setattr(mod, "FAST_BYTES", 1)
        fast = outcome(path, **kw)
    assert fast == slow
    return slow


def cli(*args):
    r = subprocess.run([sys.executable, "-m", "stviz", *map(str, args)], capture_output=True,
                       text=True, cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    lines = [ln for ln in r.stderr.strip().splitlines() if not ln.startswith("stviz: reading")]
    return r.returncode, lines


# -- the row limit reaches every reader --------------------------------------------------------

def limited_files():
    rows = 12                                               # data rows in each file below
    return {
        "crowdit.csv": (CROWDIT + crowdit_rows(6), 2),       # (text, line of the first data row)
        "pathfinder.csv": (PATHFINDER + "".join(f"{k / 10!r},{a},o,{k}.0,{a}.0,0\n"
                                                for k in range(6) for a in (1, 2)), 3),
        "viswalk.att": (VISWALK + "".join(f"{a};{k / 10!r};{k}.0;{a}.0\n"
                                          for k in range(6) for a in (1, 2)), 4),
        "pedpy.txt": (PEDPY + "".join(f"{a} {k} {k}.0 {a}.0\n" for k in range(6) for a in (1, 2)), 3),
        "plain.csv": ("frame,agent,x,y\n" + "".join(f"{k},{a},{k}.0,{a}.0\n"
                                                   for k in range(6) for a in (1, 2)), 2),
    }, rows


@pytest.mark.parametrize("name", sorted(limited_files()[0]))
def test_every_text_reader_stops_at_max_rows_naming_the_line(tmp_path, monkeypatch, name):
    files, rows = limited_files()
    text, first = files[name]
    p = put(tmp_path, name, text)
    fps = {"fps": 10} if name == "plain.csv" else {}
    assert both_paths(monkeypatch, p, max_rows=rows, **fps)[0] == "motion"
    kind, msg = both_paths(monkeypatch, p, max_rows=5, **fps)
    assert kind == "error"
    assert f"more than 5 data rows (at line {first + 5})" in msg and "--max-rows" in msg


def test_pathfinder_json_stops_at_max_rows(tmp_path):
    data = {str(a): {repr(k / 10): {"position": {"x": k, "y": a}} for k in range(6)} for a in (1, 2)}
    p = put(tmp_path, "p.json", json.dumps(data))
    assert read_motion(p, max_rows=12).positions.shape == (6, 2, 2)
    with pytest.raises(StvizError, match=r"p.json: more than 11 data rows"):
        read_motion(p, max_rows=11)


def test_a_crowdit_file_twice_the_limit_stops_after_reading_about_the_limit(tmp_path):
    """3M rows, --max-rows 1M: the refusal names the limit and the row, after
    reading a third of the file plus a block, in memory about the limit's rows."""
    p = tmp_path / "big.csv"
    block = "".join(f"{a},0.0,{a}.5,0.25\n" for a in range(1, 101)).encode()
    with open(p, "wb") as fh:
        fh.write(CROWDIT.encode())
        fh.write(block * 30_000)                            # 3 000 000 rows
    size = p.stat().st_size
    seen = []
    tracemalloc.start()
    try:
        with pytest.raises(StvizError) as e:
            read_motion(p, max_rows=1_000_000, progress=lambda name, done, total, unit: seen.append(done))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert "more than 1000000 data rows (at line 1000002)" in str(e.value)
    assert max(seen) <= size / 3 + 2 * readmod.BLOCK_BYTES < size
    assert peak < 200e6                                     # 3M rows read whole: ~6 x 40 B/row + text


def test_cli_max_rows_stops_a_crowdit_file(tmp_path):
    p = put(tmp_path, "run.csv", CROWDIT + crowdit_rows(50))
    rc, lines = cli("apply", p, "--max-rows", "20", "-o", tmp_path / "o.csv")
    assert rc == 2 and len(lines) == 1 and "more than 20 data rows (at line 22)" in lines[0]


# -- blank and comment lines, long lines -------------------------------------------------------

def test_a_gzip_bomb_of_blank_lines_stops_at_the_line_bound(tmp_path):
    p = put(tmp_path, "bomb.csv.gz", gzip.compress(b"frame,agent,x,y\n" + b"\n" * 3_000_000, 1))
    with pytest.raises(StvizError, match=rf"bomb.csv.gz: more than {1000 + MAX_OTHER_LINES} lines "
                                         rf"\(max_rows = 1000 data rows plus"):
        read_motion(p, fps=10, max_rows=1000)


def test_blank_lines_of_spaces_are_bounded_in_bytes(tmp_path, monkeypatch):
    monkeypatch.setattr(readmod, "MAX_BLANK_BYTES", 1 << 20)
    monkeypatch.setattr(readmod, "BLOCK_BYTES", 1 << 16)
    line = b" " * 999 + b"\n"
    p = put(tmp_path, "spaces.csv.gz", gzip.compress(b"frame,agent,x,y\n" + line * 20_000, 1))
    with pytest.raises(StvizError, match=r"spaces.csv.gz: more than 1048576 bytes of blank lines"):
        read_motion(p, fps=10)


@pytest.mark.parametrize("fmt, head, comment", [("pedpy", PEDPY, b"#\n"), ("viswalk", VISWALK, b"*\n")])
def test_comment_lines_count_against_the_line_bound(tmp_path, fmt, head, comment):
    p = put(tmp_path, "c.txt", head.encode() + comment * (MAX_OTHER_LINES + 20))
    with pytest.raises(StvizError, match=rf"more than {MAX_OTHER_LINES + 10} lines"):
        read_motion(p, format=fmt, max_rows=10)


def test_a_5_gb_line_is_refused_after_reading_a_block(tmp_path):
    p = tmp_path / "one_line.csv"
    with open(p, "wb") as fh:
        fh.write(b"pedID,time,posX,posY\n1,")
        fh.truncate(5 << 30)                                # sparse: 5 GB of NUL bytes, no newline
    seen = []
    with pytest.raises(StvizError, match=rf"line 2 is longer than {MAX_LINE} bytes"):
        read_motion(p, format="crowdit", progress=lambda n, done, total, u: seen.append(done))
    assert max(seen) <= 2 * readmod.BLOCK_BYTES


def test_a_pedpy_text_file_of_only_comments_is_named(tmp_path):
    p = put(tmp_path, "c.txt", PEDPY + "# nothing more\n\n")
    with pytest.raises(StvizError, match=r"c.txt: cannot read PedPy text file: no data rows"):
        read_motion(p)


# -- one number grammar, both paths ------------------------------------------------------------

REFUSED = ["1_000", "\u0661\u0662", "\uff11", "0x10", "1e5_0", "\u00a01", "1,5", "1d5", "--1", "",
           "\u0663.\u0665", "1 2"]
ACCEPTED = {"+1": 1.0, "1e5": 1e5, ".5": 0.5, "5.": 5.0, "-0": 0.0, " 2.5 ": 2.5, "1E-1": 0.1}


@pytest.mark.parametrize("token", REFUSED)
@pytest.mark.parametrize("fmt", ["csv", "ethucy", "crowdit", "pedpy"])
def test_numbers_python_takes_but_the_grammar_does_not_are_refused_naming_line_and_column(
        tmp_path, monkeypatch, token, fmt):
    if fmt == "ethucy" and (" " in token or token == "" or "\u00a0" in token):
        pytest.skip("whitespace separates ETH/UCY fields")
    if fmt == "pedpy" and (" " in token or token == "" or "\u00a0" in token):
        pytest.skip("whitespace separates PedPy text fields")
    if fmt in ("csv", "crowdit") and token == "1,5":
        pytest.skip("a comma separates CSV fields")
    good = [(k, a, f"{k * 0.1!r}", "0.0") for k in range(4) for a in (1, 2)]
    bad = (4, 1, token, "0.0")
    rows = good + [bad]
    if fmt == "csv":
        text = "frame,agent,x,y\n" + "".join(f"{k},{a},{x},{y}\n" for k, a, x, y in rows)
        line, column, kw = 10, "x", {"fps": 10}
    elif fmt == "ethucy":
        text = "".join(f"{k} {a} {x} {y}\n" for k, a, x, y in rows)
        line, column, kw = 9, "x", {}
    elif fmt == "crowdit":
        text = CROWDIT + "".join(f"{a},{k / 10!r},{x},{y}\n" for k, a, x, y in rows)
        line, column, kw = 10, "posX", {}
    else:
        text = PEDPY + "".join(f"{a} {k} {x} {y}\n" for k, a, x, y in rows)
        line, column, kw = 11, "x", {}
    p = put(tmp_path, "n.csv" if fmt in ("csv", "crowdit") else "n.txt", text)
    kind, msg = both_paths(monkeypatch, p, **kw)
    assert kind == "error"
    assert msg.startswith(f"{p}: line {line}: ") and f"unparsable {column} " in msg, msg


@pytest.mark.parametrize("token, value", sorted(ACCEPTED.items()))
def test_numbers_of_the_grammar_read_alike_on_both_paths(tmp_path, monkeypatch, token, value):
    text = "frame,agent,x,y\n" + "".join(f"{k},1,{token if k == 2 else k},0\n" for k in range(4))
    p = put(tmp_path, "ok.csv", text)
    kind, positions, *_ = both_paths(monkeypatch, p, fps=10)
    assert kind == "motion"
    assert np.frombuffer(positions)[4] == value               # row 2's x


@pytest.mark.parametrize("token", ["nan", "NaN", "-nan", "inf", "-Infinity", "+inf", "INF"])
def test_non_finite_spellings_are_refused_alike(tmp_path, monkeypatch, token):
    for fmt, text in (("csv", "frame,agent,x,y\n0,1,0,0\n1,1," + token + ",0\n"),
                      ("crowdit", CROWDIT + "1,0.0,0,0\n1,0.1," + token + ",0\n")):
        p = put(tmp_path, f"{fmt}.csv", text)
        kind, msg = both_paths(monkeypatch, p, **({"fps": 10} if fmt == "csv" else {}))
        assert kind == "error" and "line 3" in msg and ("NaN" in msg or "infinite" in msg), msg


# -- ids and frames ----------------------------------------------------------------------------

@pytest.mark.parametrize("ped", ["1.5", "1e0", "0x1", "one", "", "1.0"])
def test_a_crowdit_pedid_must_be_an_integer(tmp_path, monkeypatch, ped):
    p = put(tmp_path, "c.csv", CROWDIT + crowdit_rows(4) + f"{ped},0.4,1.0,1.0\n")
    kind, msg = both_paths(monkeypatch, p)
    assert kind == "error" and msg.startswith(f"{p}: line 10: pedID ") and "not an integer" in msg


def test_crowdit_ids_written_with_sign_or_spaces_are_the_integer(tmp_path, monkeypatch):
    p = put(tmp_path, "c.csv", CROWDIT + crowdit_rows(4).replace("\n2,", "\n +2 ,"))
    kind, _, ids, *_ = both_paths(monkeypatch, p)
    assert kind == "motion" and ids == [1, 2]


DIGITS = "7" * 5000


@pytest.mark.parametrize("fmt, text, line", [
    ("csv", f"frame,agent,x,y\n0,1,0,0\n0,{DIGITS},0,0\n", 3),
    ("csv", f"frame,agent,x,y\n0,1,0,0\n{DIGITS},1,0,0\n", 3),
    ("ethucy", f"0 1 0 0\n0 {DIGITS} 0 0\n", 2),
    ("crowdit", CROWDIT + f"1,0.0,0,0\n{DIGITS},0.0,0,0\n", 3),
    ("crowdit", CROWDIT + f"1,0.0,0,0\n1,{DIGITS},0,0\n", 3),
    ("pedpy", PEDPY + f"1 0 0 0\n1 {DIGITS} 0 0\n", 4),
    ("pedpy", PEDPY + f"1 0 0 0\n{DIGITS} 1 0 0\n", 4),
], ids=["csv-id", "csv-frame", "ethucy-id", "crowdit-id", "crowdit-time", "pedpy-frame", "pedpy-id"])
def test_integers_of_5000_digits_are_one_line_errors_naming_the_line(tmp_path, monkeypatch, fmt, text, line):
    p = put(tmp_path, "d.csv" if fmt in ("csv", "crowdit") else "d.txt", text)
    kind, msg = both_paths(monkeypatch, p, **({"fps": 10} if fmt == "csv" else {}))
    assert kind == "error" and msg.startswith(f"{p}: line {line}: ") and "\n" not in msg
    assert len(msg) < 400 and "5000 characters" in msg


def test_pathfinder_json_of_5000_digits_is_named(tmp_path):
    p = put(tmp_path, "d.json", '{"1": {"0.0": {"position": {"x": ' + DIGITS + ', "y": 0}}}}')
    with pytest.raises(StvizError, match=r"d.json: cannot read Pathfinder JSON file: a number of "
                                         r"more than 4300 digits"):
        read_motion(p)
    p = put(tmp_path, "k.json", '{"' + DIGITS + '": {"0.0": {"position": {"x": 1, "y": 0}}}}')
    with pytest.raises(StvizError, match=r"k.json: individual ids: individual id '7{24}\.\.\.' \(5000 characters\)"):
        read_motion(p)


# -- no row vanishes ---------------------------------------------------------------------------

@pytest.mark.parametrize("time", ["{t!r}", "{t:.1e}", "{t:.1E}", "+{t!r}", "{t:.3f}"])
def test_every_pathfinder_row_is_read_whatever_the_time_spelling(tmp_path, monkeypatch, time):
    rows = "".join(f"{time.format(t=k / 10)},{a},o,{k}.0,{a}.0,0\n" for k in range(1, 7) for a in (1, 2))
    p = put(tmp_path, "p.csv", PATHFINDER + rows)
    kind, positions, ids, frame0, fps = both_paths(monkeypatch, p)
    assert kind == "motion" and fps == 10 and ids == [1, 2] and frame0 == 1
    present = ~np.isnan(np.frombuffer(positions).reshape(-1, 2, 2)[..., 0])
    assert present.sum() == 12                               # every data row is in the motion


@pytest.mark.parametrize("late", ["1e17", "1e+17", "100000000000000000.0"])
def test_a_pathfinder_time_of_1e17_is_refused_naming_it(tmp_path, late):
    rows = "".join(f"{k / 10!r},1,o,{k}.0,0,0\n" for k in range(6)) + f"{late},1,o,9.0,0,0\n"
    p = put(tmp_path, "p.csv", PATHFINDER + rows)
    with pytest.raises(StvizError, match=r"p.csv: .*frame rate of 0 .*largest step: individual 1, time "
                                         r"0.5 \(line 8\) to 1e\+17 \(line 9\)"):
        read_motion(p)


def test_times_that_give_frames_beyond_the_bound_are_named(tmp_path):
    rows = "".join(f"{1e15 + k!r},1,o,{k}.0,0,0\n" for k in range(5))        # 1 fps, frame 1e15+
    p = put(tmp_path, "p.csv", PATHFINDER + rows)
    with pytest.raises(StvizError, match=r"p.csv: line 4: individual 1: time 1000000000000001 s is "
                                         r"frame 1000000000000001 at 1 fps, beyond"):
        read_motion(p)


@pytest.mark.parametrize("fmt, text, line", [
    ("crowdit", CROWDIT + "1,0.0,0,0\n1,0.1,,0\n", 3),                    # PedPy's dropna
    ("pathfinder", PATHFINDER + "0.0,1,o,0,0,0\n-1e-1,1,o,1,0,0\n", 4),    # PedPy: not digits
    ("pathfinder", PATHFINDER + "0.0,1,o,0,0,0\ns,,,m,m,m\n", 4),          # a second unit line
    ("viswalk", VISWALK + "1;0.0;0;0\n1;0.1;x;0\n", 5),
])
def test_rows_pedpy_would_drop_are_refused_naming_the_line(tmp_path, fmt, text, line):
    p = put(tmp_path, "r.csv", text)
    with pytest.raises(StvizError, match=rf"r.csv: line {line}: "):
        read_motion(p, format=fmt)


def test_pathfinder_json_duplicate_keys_and_odd_records_are_refused(tmp_path):
    pos = '{"position": {"x": 1, "y": 0}}'
    for text, match in ((f'{{"1": {{"0.0": {pos}, "0.1": {pos}, "0.1": {pos}}}}}', "key '0.1' appears twice"),
                        (f'{{"1": {{"0.0": {pos}, "0.1": 5}}}}', "individual 1 time '0.1': expected"),
                        (f'{{"1": {pos}}}', "individual 1: expected an object of times, got a position"),
                        ('{"1": {"0.0": {"position": {"x": true, "y": 0}}}}', "expected"),
                        (f'{{"1.5": {{"0.0": {pos}}}}}', "individual id '1.5' is not an integer"),
                        (f'{{"1": {{"1_0": {pos}}}}}', "time '1_0' is not a finite number"),
                        ('[1, 2]', "the top level must be an object")):
        p = put(tmp_path, "j.json", text)
        with pytest.raises(StvizError, match=match):
            read_motion(p)


# -- repeated and backward times, nesting: one line, exit 2 --------------------------------------

@pytest.mark.parametrize("name, text", [
    ("v.att", VISWALK + "1;0.0;0;0\n1;0.0;1;1\n2;0.0;0;0\n2;0.0;1;1\n"),
    ("p.csv", PATHFINDER + "0.0,1,o,0,0,0\n0.0,1,o,1,1,0\n"),
    ("c.csv", CROWDIT + "1,0.0,0,0\n1,0.0,1,1\n"),
    ("b.csv", CROWDIT + "1,0.2,0,0\n1,0.1,1,1\n"),
    ("deep.json", '{"a":' * 100_000 + "1" + "}" * 100_000),
    ("deeplist.json", "[" * 100_000 + "]" * 100_000),
], ids=["viswalk", "pathfinder", "crowdit", "backwards", "deep-object", "deep-list"])
def test_repeated_times_and_deep_json_are_one_line_errors(tmp_path, name, text):
    p = put(tmp_path, name, text)
    rc, lines = cli("apply", p, "-o", tmp_path / "o.csv")
    assert rc == 2 and len(lines) == 1 and lines[0].startswith(f"stviz: error: {p}: "), lines
    assert any(w in lines[0] for w in ("again (also line", "before 0.2 of line 2", "nested too deep"))


# -- line ends, BOM, headers -------------------------------------------------------------------

@pytest.mark.parametrize("end", ["\r\n", "\r", "\n\r\n"])
def test_crowdit_line_ends_and_bom_read_alike(tmp_path, monkeypatch, end):
    plain = outcome(put(tmp_path, "a.csv", CROWDIT + crowdit_rows()))
    odd = both_paths(monkeypatch, put(tmp_path, "b.csv", ("\ufeff" + CROWDIT + crowdit_rows()).replace("\n", end)))
    assert plain == odd and plain[0] == "motion"


def test_a_header_repeated_inside_the_data_is_named(tmp_path, monkeypatch):
    p = put(tmp_path, "twice.csv", CROWDIT + crowdit_rows(3) + CROWDIT + crowdit_rows(3))
    kind, msg = both_paths(monkeypatch, p)
    assert kind == "error" and msg.startswith(f"{p}: line 8: pedID 'pedID' is not an integer")


def test_a_huge_frame_rate_is_refused(tmp_path):
    p = put(tmp_path, "f.txt", "# framerate: 1e300\n# x/m\n1 0 0 0\n")
    with pytest.raises(StvizError, match=r"f.txt: the framerate line: fps must be between"):
        read_motion(p)
    p = put(tmp_path, "c.csv", CROWDIT + "1,0,0,0\n1,1e-9,0,0\n")
    with pytest.raises(StvizError, match=r"c.csv: a mean time step of 1e-09 s gives a frame rate "
                                         r"of 1000000000 .*smallest step: individual 1"):
        read_motion(p)


def test_pathfinder_json_on_one_long_line_reads_and_counts_rows_while_parsing(tmp_path):
    """JSON is parsed whole: no line limit (real files are one line of many MB),
    max_bytes whether compressed or not, max_rows counted as json builds the rows."""
    data = {str(a): {repr(k / 10): {"position": {"x": k * 0.01, "y": a}} for k in range(20_000)}
            for a in (1, 2)}
    text = json.dumps(data)
    assert len(text) > MAX_LINE and "\n" not in text
    p = put(tmp_path, "one_line.json", text)
    assert read_motion(p).positions.shape == (20_000, 2, 2)
    with pytest.raises(StvizError, match=r"one_line.json: more than 100 data rows \(at row 101\)"):
        read_motion(p, max_rows=100)
    with pytest.raises(StvizError, match=r"one_line.json: more than 1000 bytes"):
        read_motion(p, max_bytes=1000)


@pytest.mark.parametrize("fmt, text", [
    ("crowdit", 'pedID,"time,posX,posY\n1,0,0,0\n1,0.1,0,0\n'),
    ("crowdit", 'pedID,time,posX,posY\n1,0,0,0\n1,"0.1\n,0,0\n'),
    ("pathfinder", 't,id,x,y\n"s,,m,m\n0,1,0,0\n0.1,1,0,0\n'),
    ("viswalk", '$VISION\n$PEDESTRIAN:"NO;SIMSEC;COORDCENTX;COORDCENTY\n1;0;0;0\n'),
])
def test_unclosed_quotes_are_one_line_errors(tmp_path, monkeypatch, fmt, text):
    p = put(tmp_path, "q.csv", text)
    with monkeypatch.context() as mp:
        mp.setattr(tablemod, "FAST_BYTES", 1)
        with pytest.raises(StvizError, match=r"q.csv: .*line \d"):
            read_motion(p, format=fmt)
    with pytest.raises(StvizError, match=r"q.csv: .*line \d"):
        read_motion(p, format=fmt)


@pytest.mark.parametrize("name, text, fmt, rows", [
    ("c.csv.gz", CROWDIT + crowdit_rows(), "crowdit", 10),
    ("v.att.gz", VISWALK + "1;0.0;0;0\n1;0.1;1;0\n", "viswalk", 2),
    ("p.csv.gz", PATHFINDER + "0.0,1,o,0,0,0\n0.1,1,o,1,0,0\n", "pathfinder", 2),
])
def test_compressed_simulator_tables_are_detected_and_read(tmp_path, name, text, fmt, rows):
    p = put(tmp_path, name, gzip.compress(text.encode()))
    m = read_motion(p)
    assert m.meta["format"] == fmt and m.fps == 10 and m.present.sum() == rows


@pytest.mark.parametrize("fmt", ["crowdit", "pathfinder", "viswalk", "pedpy"])
def test_clean_files_read_as_pedpy_reads_them(tmp_path, fmt):
    """On what PedPy reads correctly, stviz's own reading gives PedPy's frames,
    rate and positions (the motion PedPy's TrajectoryData makes)."""
    import pedpy
    from solver.io.pedpy_data import motion_from_trajectory_data
    rng = np.random.default_rng(3)
    rows = [(a, k) for k in range(40) for a in (1, 2, 5) if not (a == 5 and k < 10) and not (a == 2 and k > 30)]
    xy = {r: (float(rng.uniform(-9, 9)), float(rng.uniform(-9, 9))) for r in rows}
    if fmt == "crowdit":
        text = CROWDIT + "".join(f"{a},{k * 0.04!r},{xy[a, k][0]!r},{xy[a, k][1]!r}\n" for a, k in rows)
        load = pedpy.load_trajectory_from_crowdit
    elif fmt == "pathfinder":
        text = PATHFINDER + "".join(f"{k * 0.04!r},{a},o,{xy[a, k][0]!r},{xy[a, k][1]!r},0\n" for a, k in rows)
        load = pedpy.load_trajectory_from_pathfinder_csv
    elif fmt == "viswalk":
        text = VISWALK + "".join(f"{a};{k * 0.04!r};{xy[a, k][0]!r};{xy[a, k][1]!r}\n" for a, k in rows)
        load = pedpy.load_trajectory_from_viswalk
    else:
        text = PEDPY.replace("x/m", "x/cm") + "".join(f"{a} {k} {xy[a, k][0]!r} {xy[a, k][1]!r}\n" for a, k in rows)
        load = pedpy.load_trajectory_from_txt
    p = put(tmp_path, "clean.txt", text)
    ours = read_motion(p, format=fmt)
    theirs = motion_from_trajectory_data(load(trajectory_file=p), str(p), fmt,
                                         time_based=fmt != "pedpy")
    assert ours.ids == theirs.ids and ours.fps == theirs.fps and ours.frame0 == theirs.frame0
    assert ours.meta["file_fps"] == theirs.meta["file_fps"]
    assert np.array_equal(ours.positions, theirs.positions, equal_nan=True)
