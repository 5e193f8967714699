"""stviz.cli: the parser holds one subcommand per module of stviz/commands
(but common); for each, a bad argument, a missing required one and a value
its type refuses give one line on stderr and exit 2; our errors are one line
with long words shortened and control characters escaped; Cancelled and ^C
exit 130; no command prints the help and exits 2."""
from __future__ import annotations

import pkgutil
import subprocess
import sys

import pytest

from solver.errors import Cancelled, StvizError
from stviz import cli, commands
from stviz.cli import _shorten, build_parser, main

NAMES = sorted(m.name for m in pkgutil.iter_modules(commands.__path__) if m.name != "common")


def _one_line(capsys):
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("stviz: "), err
    assert "Traceback" not in err
    return lines[0]


def test_the_parser_has_one_subcommand_per_command_module():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert sorted(sub.choices) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_each_subcommand_refuses_an_unknown_option_in_one_line(name, capsys, tmp_path):
    needs = ["scene.toml", "-o", str(tmp_path / "out")] if name in ("apply", "export", "movie", "shot") else []
    assert main([name, *needs, "--no-such-option", "x"]) == 2
    line = _one_line(capsys)
    assert line.startswith("stviz: error:") and "--no-such-option" in line


@pytest.mark.parametrize("argv, words", [
    (["apply", "scene.toml"], "-o"),                              # required output missing
    (["export", "scene.toml", "-o", "a.csv", "--fps", "abc"], "--fps must be a number"),
    (["shot", "scene.toml", "-o", "a.png", "--time-scale", "-1"], "--time-scale must be"),
    (["view", "scene.toml", "--max-rows", "-5"], "--max-rows must be"),
    (["movie", "scene.toml", "-o", "a.gif", "--colour", "pink"], "invalid choice"),
    (["bench", "--repeats", "lots"], "--repeats"),
    (["nonsense"], "invalid choice"),
])
def test_a_value_the_parser_refuses_is_one_line_naming_it(argv, words, capsys):
    assert main(argv) == 2
    assert words in _one_line(capsys)


def test_our_errors_are_one_line_shortened_and_escaped(capsys, monkeypatch):
    def boom(args):
        raise StvizError("bad file " + "a" * 5000 + "\nsecond line \x1b[31m")
    monkeypatch.setattr(cli, "_run", boom)
    assert main(["bench"]) == 2
    line = _one_line(capsys)
    assert len(line) < 300 and "..." in line and "second line" in line
    assert "\x1b" not in line


@pytest.mark.parametrize("exc, said", [(Cancelled("collisions: cancelled"), "stviz: collisions: cancelled"),
                                       (KeyboardInterrupt(), "stviz: interrupted")])
def test_cancel_and_interrupt_exit_130(exc, said, capsys, monkeypatch):
    def stop(args):
        raise exc
    monkeypatch.setattr(cli, "_run", stop)
    assert main(["bench"]) == 130
    assert _one_line(capsys) == said


def test_no_command_prints_the_help_and_exits_2_and_version_exits_0(capsys):
    assert main([]) == 2
    out, _ = capsys.readouterr()
    assert out.startswith("usage: stviz") and all(n in out for n in NAMES)
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == "stviz 0.1.0"


def test_shorten_keeps_both_ends_of_a_long_word():
    word = "b" * 90 + "c" * 300 + "d" * 90
    text = _shorten(f"x {word} y")
    assert text.startswith("x " + "b" * 80 + "...") and text.endswith("d" * 80 + " y")
    assert _shorten("short words stay") == "short words stay"


def test_python_m_stviz_gives_the_same_line_and_status(tmp_path):
    r = subprocess.run([sys.executable, "-m", "stviz", "apply", str(tmp_path / "missing.toml"),
                        "-o", str(tmp_path / "out.csv")], capture_output=True, text=True, timeout=120,
                       cwd=tmp_path, env={**__import__("os").environ,
                                          "PYTHONPATH": str(__import__("pathlib").Path(cli.__file__).parents[1])})
    assert r.returncode == 2 and r.stdout == ""
    (line,) = r.stderr.splitlines()
    assert line.startswith("stviz: error:") and "missing.toml" in line
    assert not (tmp_path / "out.csv").exists()
