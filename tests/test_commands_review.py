"""stviz.commands.review (`stviz review`): bad arguments are one line and exit
2 with nothing written; a run prints one summary line on stdout and one
progress line per scene on stderr (a line per stage with --verbose), control
characters in names shown escaped; a scene that cannot run exits 2 after the
others are written, and a second run says what it reused."""
import pytest

from review_farm import NO_SUCH_INDIVIDUAL, make_review, metrics
from stviz.cli import main
from stviz.commands.review import _jobs


def _one_line(err):
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_jobs_holds_its_bounds():
    import argparse
    assert _jobs("1") == 1 and _jobs("256") == 256
    for bad in ("257", "1.5", ""):
        with pytest.raises(argparse.ArgumentTypeError):
            _jobs(bad)


@pytest.mark.parametrize("jobs", ["257", "1.5"])
def test_jobs_past_the_bound_is_one_line_and_writes_nothing(tmp_path, capsys, jobs):
    rv = make_review(tmp_path / "in", [("held", "a.csv", "")])
    assert main(["review", str(rv), "-o", str(tmp_path / "out"), "--jobs", jobs]) == 2
    assert "--jobs" in _one_line(capsys.readouterr().err)
    assert not (tmp_path / "out").exists()


def test_an_output_under_a_file_is_one_line_and_the_file_is_kept(tmp_path, capsys):
    rv = make_review(tmp_path / "in", [("held", "a.csv", "")])
    taken = tmp_path / "taken"
    taken.write_text("keep")
    assert main(["review", str(rv), "-o", str(taken / "out")]) == 2
    assert "taken" in _one_line(capsys.readouterr().err)
    assert taken.read_text() == "keep"
    # the review file itself as the output: refused, unchanged
    before = rv.read_bytes()
    assert main(["review", str(rv), "-o", str(rv)]) == 2
    _one_line(capsys.readouterr().err)
    assert rv.read_bytes() == before


def test_a_missing_review_file_is_one_line_naming_it(tmp_path, capsys):
    assert main(["review", str(tmp_path / "nowhere.toml"), "-o", str(tmp_path / "out")]) == 2
    assert "nowhere.toml" in _one_line(capsys.readouterr().err)
    assert not (tmp_path / "out").exists()


@pytest.mark.usefixtures("rendering")
def test_a_run_prints_a_line_per_scene_escapes_names_and_exits_2_for_a_scene_that_cannot_run(
        tmp_path, capsys):
    rv = make_review(tmp_path / "in", [("held", "a.csv", ""),
                                       ("bro\\u001b[31mken", "a.csv", NO_SUCH_INDIVIDUAL)])
    out = tmp_path / "out"
    assert main(["review", str(rv), "-o", str(out), "-j", "1"]) == 2
    cap = capsys.readouterr()
    assert "\x1b" not in cap.err and "\x1b" not in cap.out
    lines = cap.err.splitlines()
    assert lines[0].startswith("[1/2] held: done in ")
    assert lines[1].startswith("[2/2] bro\\x1b[31mken: error:") and "no individual 99" in lines[1]
    assert lines[2].startswith("stviz: error: scene bro\\x1b[31mken: ")
    assert lines[3] == f"1 of 2 scenes could not run (see {out / 'report.html'})" and len(lines) == 4
    (summary,) = cap.out.splitlines()
    assert summary.startswith("2 scenes in ") and summary.endswith(
        f" -> {out / 'report.html'}, {out / 'metrics.json'}")
    doc = metrics(out)
    assert list(doc["scenes"]) == ["held"] and list(doc["errors"]) == ["bro\x1b[31mken"]
    # again: the finished scene is reused and said so; the broken one still exits 2
    assert main(["review", str(rv), "-o", str(out), "-j", "1"]) == 2
    cap = capsys.readouterr()
    assert cap.err.splitlines()[0] == "[1/2] held: reused (inputs unchanged)"
    assert cap.out.startswith("2 scenes (1 reused) in ")


@pytest.mark.usefixtures("rendering")
def test_verbose_tells_every_stage_and_a_clean_review_exits_0(tmp_path, capsys):
    rv = make_review(tmp_path / "in", [("held", "a.csv", "")])
    assert main(["review", str(rv), "-o", str(tmp_path / "out"), "-v"]) == 0
    err = capsys.readouterr().err.splitlines()
    for stage in ("held: running 1 entries (compose, constraints, post)", "held: top view",
                  "held: plan playback (3 frames)"):
        assert stage in err, err
    assert err[-1].startswith("[1/1] held: done in ")
    assert metrics(tmp_path / "out")["failed"] == []
