"""Issue 21, hostile command lines and files: every case runs `stviz` in a
subprocess and must end with exit status 2 and exactly one line on stderr,
with no traceback, naming the parameter (the option, the key, the file).

Files unreadable by the user are tested with the capabilities that let root
read anything dropped (util-linux setpriv), since the tests run as root."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIG = "9" * 5000

SCENE = """[scene]
sample_every = 10
threshold = 0.5
[[clips]]
source = "rows.csv"
fps = 10
"""


def _scene(body=""):
    return SCENE + body


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A small trajectory file and hostile scene, review and edits files."""
    from solver.io import write_csv
    from solver.dev.synth import two_rows
    d = tmp_path_factory.mktemp("hostile")
    write_csv(two_rows(51, fps=10, spacing=0.6), d / "rows.csv")
    (d / "ok.toml").write_text(_scene())
    deep = "a = " + "[" * 1200 + "]" * 1200 + "\n"
    (d / "deep.toml").write_text(deep + _scene())
    (d / "deep_table.toml").write_text("a = " + "{b = " * 1200 + "1" + "}" * 1200 + "\n")
    (d / "deep150.toml").write_text(_scene("[[post]]\nop = \"collisions\"\nobstacles = " + "[" * 150
                                           + "]" * 150 + "\n"))
    (d / "deep_review.toml").write_text("[review]\nname = " + "[" * 1200 + "]" * 1200 + "\n")
    (d / "big_int.toml").write_text(_scene().replace("sample_every = 10", f"sample_every = {BIG}"))
    (d / "big_int4000.toml").write_text(_scene().replace("sample_every = 10",
                                                         f"sample_every = {'9' * 4000}"))
    (d / "big_id.toml").write_text(_scene(f"[[constraints]]\nop = \"pin\"\nagent = {'9' * 4000}\n"
                                          f"sample = 0\n"))
    (d / "big_window.toml").write_text(_scene().replace('fps = 10', f'fps = 10\nwindow = [0, {"9" * 4000}]'))
    (d / "post_unknown.toml").write_text(_scene("[[post]]\nop = \"collisions\"\nthreshhold = 0.4\n"))
    (d / "post_nan.toml").write_text(_scene("[[post]]\nop = \"collisions\"\nthreshold = nan\n"))
    (d / "post_neg.toml").write_text(_scene("[[post]]\nop = \"collisions\"\nthreshold = -1.0\n"))
    (d / "post_iter.toml").write_text(_scene("[[post]]\nop = \"collisions\"\nmax_iterations = -1\n"))
    (d / "post_fps.toml").write_text(_scene("[[post]]\nop = \"postprocess\"\nfps = 1e6\n"))
    (d / "post_fps_low.toml").write_text(_scene("[[post]]\nop = \"postprocess\"\nfps = 0.1\n"))
    (d / "post_smooth.toml").write_text(_scene("[[post]]\nop = \"timewarp\"\nsmoothness = 1e308\n"))
    (d / "post_factor.toml").write_text(_scene("[[post]]\nop = \"postprocess\"\nmax_factor = 1e308\n"))
    (d / "scene_nan.toml").write_text(_scene().replace("threshold = 0.5", "threshold = nan"))
    (d / "scene_neg.toml").write_text(_scene().replace("threshold = 0.5", "threshold = -0.5"))
    (d / "solver_huge.toml").write_text(_scene("[solver]\nalpha = 1e308\n"))
    (d / "long_src.toml").write_text(_scene().replace('"rows.csv"', '"' + "a/" * 2500 + 'rows.csv"'))
    (d / "long_part.toml").write_text(_scene().replace('"rows.csv"', '"' + "b" * 300 + '/rows.csv"'))
    with open(d / "huge.toml", "wb") as f:       # 300 MB, sparse: nothing is read
        f.truncate(300 << 20)
    (d / "edits.json").write_text("[" * 100000 + "]" * 100000)
    (d / "loop.toml").symlink_to(d / "loop.toml")
    (d / "latin1.toml").write_bytes(_scene().replace("[scene]", "# caf\xe9\n[scene]").encode("latin-1"))
    (d / "src_folder.toml").write_text(_scene().replace('"rows.csv"', '"."'))
    (d / "edits_int.json").write_text('{"format": "stviz-edits", "version": 1, "window": [0, '
                                      + BIG + "]}")
    return d


# Runs each case in a process of its own, forked from one that imported stviz
# once (a fresh `python -m stviz` costs a second of imports per case): the
# child's stderr is a file, its exit status is the command's, an uncaught
# exception prints its traceback there as Python would.
FORK_SERVER = r"""
import json, os, sys, tempfile, traceback
import stviz.cli, stviz.session, solver.scene.document, solver.scene.replay, tomlkit, rich.console
from stviz.cli import main
out = []
for argv in json.load(sys.stdin):
    err = tempfile.TemporaryFile()
    pid = os.fork()
    if pid == 0:
        os.dup2(err.fileno(), 2)
        os.dup2(err.fileno(), 1)
        sys.stderr = open(2, "w", closefd=False)
        sys.stdout = open(os.devnull, "w")
        try:
            code = main(argv)
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 1
        except BaseException:
            traceback.print_exc()
            code = 1
        sys.stderr.flush()
        os._exit(code)
    _, status = os.waitpid(pid, 0)
    err.seek(0)
    out.append([os.waitstatus_to_exitcode(status), err.read().decode("utf-8", "replace")])
json.dump(out, sys.stdout)
"""


def _run_all(argvs, cwd, drop=False):
    import json
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"}
    cmd = [sys.executable, "-c", FORK_SERVER]
    if drop:
        cmd = ["setpriv", "--inh-caps=-all", "--bounding-set=-all", "--", *cmd]
    r = subprocess.run(cmd, input=json.dumps(argvs), cwd=cwd,
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return [subprocess.CompletedProcess(a, rc, "", err) for a, (rc, err) in zip(argvs, json.loads(r.stdout))]


def _run(argv, cwd, drop=False):
    cmd = [sys.executable, "-m", "stviz", *map(str, argv)]
    if drop:
        cmd = ["setpriv", "--inh-caps=-all", "--bounding-set=-all", "--", *cmd]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"}
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, env=env, timeout=120)


# (id, argv with {d} for the files folder, words the one line must hold)
CASES = [
    # --fps
    ("fps-nan", ["apply", "{d}/rows.csv", "--fps", "nan", "-o", "{d}/o.csv"], ["--fps"]),
    ("fps-inf", ["apply", "{d}/rows.csv", "--fps", "inf", "-o", "{d}/o.csv"], ["--fps"]),
    ("fps-denormal", ["apply", "{d}/rows.csv", "--fps", "1e-320", "-o", "{d}/o.csv"], ["--fps"]),
    ("fps-negative", ["apply", "{d}/rows.csv", "--fps", "-1", "-o", "{d}/o.csv"], ["--fps"]),
    ("fps-overflow", ["apply", "{d}/rows.csv", "--fps", "1e400", "-o", "{d}/o.csv"], ["--fps"]),
    ("fps-digits", ["apply", "{d}/rows.csv", "--fps", BIG, "-o", "{d}/o.csv"], ["--fps"]),
    ("fps-word", ["export", "{d}/rows.csv", "--fps", "ten", "-o", "{d}/o.csv"], ["--fps"]),
    # --sample-every
    ("sample-negative", ["apply", "{d}/rows.csv", "--fps", "10", "--sample-every", "-1", "-o", "{d}/o.csv"],
     ["--sample-every"]),
    ("sample-zero", ["apply", "{d}/rows.csv", "--fps", "10", "--sample-every", "0", "-o", "{d}/o.csv"],
     ["--sample-every"]),
    ("sample-digits", ["apply", "{d}/rows.csv", "--fps", "10", "--sample-every", BIG, "-o", "{d}/o.csv"],
     ["--sample-every"]),
    ("sample-fraction", ["shot", "{d}/rows.csv", "--fps", "10", "--sample-every", "1.5", "-o", "{d}/o.png"],
     ["--sample-every"]),
    ("sample-nan", ["movie", "{d}/rows.csv", "--fps", "10", "--sample-every", "nan", "-o", "{d}/o.gif"],
     ["--sample-every"]),
    # --window
    ("window-reversed", ["apply", "{d}/rows.csv", "--fps", "10", "--window", "5:3", "-o", "{d}/o.csv"],
     ["--window"]),
    ("window-unit-only", ["apply", "{d}/rows.csv", "--fps", "10", "--window", "s:", "-o", "{d}/o.csv"],
     ["--window"]),
    ("window-digits", ["apply", "{d}/rows.csv", "--fps", "10", "--window", "0:" + BIG, "-o", "{d}/o.csv"],
     ["--window"]),
    ("window-nines-seconds", ["apply", "{d}/rows.csv", "--fps", "10", "--window", "0:" + "9" * 400 + "s",
                              "-o", "{d}/o.csv"], ["--window"]),
    ("window-long-seconds", ["apply", "{d}/rows.csv", "--fps", "10", "--window", "0:" + "9" * 29 + "s",
                             "-o", "{d}/o.csv"], ["--window"]),
    ("window-nan", ["apply", "{d}/rows.csv", "--fps", "10", "--window", "nan:", "-o", "{d}/o.csv"],
     ["--window"]),
    ("window-three", ["apply", "{d}/rows.csv", "--fps", "10", "--window", "1:2:3", "-o", "{d}/o.csv"],
     ["--window"]),
    ("window-negative", ["apply", "{d}/rows.csv", "--fps", "10", "--window", "-1:5", "-o", "{d}/o.csv"],
     ["--window"]),
    ("window-empty", ["apply", "{d}/rows.csv", "--fps", "10", "--window", "3:3", "-o", "{d}/o.csv"],
     ["--window"]),
    # read limits
    ("max-rows-negative", ["apply", "{d}/rows.csv", "--fps", "10", "--max-rows", "-1", "-o", "{d}/o.csv"],
     ["--max-rows"]),
    ("max-rows-digits", ["apply", "{d}/rows.csv", "--fps", "10", "--max-rows", BIG, "-o", "{d}/o.csv"],
     ["--max-rows"]),
    ("max-bytes-nan", ["review", "{d}/deep_review.toml", "--max-bytes", "nan", "-o", "{d}/rv"],
     ["--max-bytes"]),
    ("max-bytes-inf", ["apply", "{d}/rows.csv", "--fps", "10", "--max-bytes", "inf", "-o", "{d}/o.csv"],
     ["--max-bytes"]),
    ("max-rows-float", ["apply", "{d}/rows.csv", "--fps", "10", "--max-rows", "1e3", "-o", "{d}/o.csv"],
     ["--max-rows"]),
    # --time-scale, --time, --size
    ("export-time-scale-huge", ["export", "{d}/ok.toml", "--time-scale", "1e308", "-o", "{d}/o.vtm"],
     ["--time-scale"]),
    ("export-time-scale-csv", ["export", "{d}/ok.toml", "--time-scale", "1e308", "-o", "{d}/o.csv"],
     ["--time-scale"]),
    ("export-time-scale-tall", ["export", "{d}/ok.toml", "--time-scale", "1e7", "-o", "{d}/o.vtm"],
     ["--time-scale"]),
    ("shot-time-scale-huge", ["shot", "{d}/ok.toml", "--time-scale", "1e308", "-o", "{d}/o.png"],
     ["--time-scale"]),
    ("shot-time-scale-nan", ["shot", "{d}/ok.toml", "--time-scale", "nan", "-o", "{d}/o.png"],
     ["--time-scale"]),
    ("shot-time-scale-zero", ["shot", "{d}/ok.toml", "--time-scale", "0", "-o", "{d}/o.png"],
     ["--time-scale"]),
    ("shot-time-scale-negative", ["shot", "{d}/ok.toml", "--time-scale", "-2", "-o", "{d}/o.png"],
     ["--time-scale"]),
    ("view-time-scale-inf", ["view", "{d}/ok.toml", "--time-scale", "inf"], ["--time-scale"]),
    ("shot-time-nan", ["shot", "{d}/ok.toml", "--time", "nan", "-o", "{d}/o.png"], ["--time"]),
    ("shot-time-huge", ["shot", "{d}/ok.toml", "--time", "1e308", "-o", "{d}/o.png"], ["--time"]),
    ("shot-size-digits", ["shot", "{d}/ok.toml", "--size", BIG + "x10", "-o", "{d}/o.png"], ["--size"]),
    ("shot-time-negative", ["shot", "{d}/ok.toml", "--time", "-5", "-o", "{d}/o.png"], ["--time"]),
    ("shot-time-overflow", ["shot", "{d}/ok.toml", "--time", "1e400", "-o", "{d}/o.png"], ["--time"]),
    ("movie-size-digits", ["movie", "{d}/ok.toml", "--size", "10x" + BIG, "-o", "{d}/o.gif"], ["--size"]),
    ("view-fps-nan", ["view", "{d}/rows.csv", "--fps", "nan"], ["--fps"]),
    ("edits-path-5000", ["apply", "{d}/rows.csv", "--fps", "10", "--edits", "{d}/" + "e" * 5000 + ".json",
                         "-o", "{d}/o.csv"], ["edits file"]),
    ("shot-size-zero", ["shot", "{d}/ok.toml", "--size", "0x0", "-o", "{d}/o.png"], ["--size"]),
    # movie
    ("movie-rate-nan", ["movie", "{d}/ok.toml", "--rate", "nan", "-o", "{d}/o.gif"], ["--rate"]),
    ("movie-rate-zero", ["movie", "{d}/ok.toml", "--rate", "0", "-o", "{d}/o.gif"], ["--rate"]),
    ("movie-rate-huge", ["movie", "{d}/ok.toml", "--rate", "1e308", "-o", "{d}/o.gif"], ["--rate"]),
    ("movie-speed-negative", ["movie", "{d}/ok.toml", "--speed", "-1", "-o", "{d}/o.gif"], ["--speed"]),
    ("movie-speed-inf", ["movie", "{d}/ok.toml", "--speed", "inf", "-o", "{d}/o.gif"], ["--speed"]),
    ("movie-duration-nan", ["movie", "{d}/ok.toml", "--duration", "nan", "-o", "{d}/o.gif"], ["--duration"]),
    ("movie-duration-huge", ["movie", "{d}/ok.toml", "--duration", "1e308", "-o", "{d}/o.gif"],
     ["--duration"]),
    # bench
    ("bench-repeats-zero", ["bench", "--repeats", "0", "-o", "{d}/b.json"], ["--repeats"]),
    ("bench-repeats-digits", ["bench", "--repeats", BIG, "-o", "{d}/b.json"], ["--repeats"]),
    ("bench-repeats-nan", ["bench", "--repeats", "nan", "--output", "{d}/b.json"], ["--repeats"]),
    # scene files
    ("toml-deep-array", ["apply", "{d}/deep.toml", "-o", "{d}/o.csv"], ["deep.toml", "nested"]),
    ("toml-deep-table", ["apply", "{d}/deep_table.toml", "-o", "{d}/o.csv"], ["deep_table.toml", "nested"]),
    ("toml-150-deep", ["apply", "{d}/deep150.toml", "-o", "{d}/o.csv"], ["deep150.toml", "nested"]),
    ("review-deep", ["review", "{d}/deep_review.toml", "-o", "{d}/rv"], ["deep_review.toml", "nested"]),
    ("toml-int-5000-digits", ["apply", "{d}/big_int.toml", "-o", "{d}/o.csv"],
     ["big_int.toml", "sample_every", "5000 digits"]),
    ("toml-int-4000-digits", ["apply", "{d}/big_int4000.toml", "-o", "{d}/o.csv"],
     ["big_int4000.toml", "sample_every"]),
    ("toml-id-4000-digits", ["apply", "{d}/big_id.toml", "-o", "{d}/o.csv"], ["big_id.toml", "constraints[0]", "no individual"]),
    ("toml-window-4000-digits", ["apply", "{d}/big_window.toml", "-o", "{d}/o.csv"],
     ["big_window.toml", "window"]),
    ("post-unknown-key", ["apply", "{d}/post_unknown.toml", "-o", "{d}/o.csv"], ["threshhold"]),
    ("post-threshold-nan", ["apply", "{d}/post_nan.toml", "-o", "{d}/o.csv"], ["threshold"]),
    ("post-threshold-negative", ["apply", "{d}/post_neg.toml", "-o", "{d}/o.csv"], ["threshold"]),
    ("post-max-iterations-negative", ["apply", "{d}/post_iter.toml", "-o", "{d}/o.csv"],
     ["max_iterations"]),
    ("post-resample-megahertz", ["apply", "{d}/post_fps.toml", "-o", "{d}/o.csv"],
     ["post[0] (postprocess)", "1e+06 fps", "MAX_FRAMES"]),
    ("post-resample-one-frame", ["apply", "{d}/post_fps_low.toml", "-o", "{d}/o.csv"],
     ["post[0] (postprocess)", "0.1 fps", "single frame"]),
    ("post-smoothness-huge", ["apply", "{d}/post_smooth.toml", "-o", "{d}/o.csv"], ["smoothness"]),
    ("post-max-factor-huge", ["export", "{d}/post_factor.toml", "-o", "{d}/o.csv"], ["max_factor"]),
    ("scene-threshold-nan", ["apply", "{d}/scene_nan.toml", "-o", "{d}/o.csv"], ["threshold"]),
    ("scene-threshold-negative", ["export", "{d}/scene_neg.toml", "-o", "{d}/o.csv"], ["threshold"]),
    ("solver-weight-huge", ["apply", "{d}/solver_huge.toml", "-o", "{d}/o.csv"], ["alpha"]),
    ("source-path-5000", ["apply", "{d}/long_src.toml", "-o", "{d}/o.csv"], ["long_src.toml", "source"]),
    ("source-component-300", ["apply", "{d}/long_part.toml", "-o", "{d}/o.csv"],
     ["long_part.toml", "source", "too long"]),
    ("scene-path-5000", ["apply", "{d}/" + "c/" * 2500 + "s.toml", "-o", "{d}/o.csv"], ["s.toml"]),
    ("scene-component-300", ["export", "{d}/" + "c" * 300 + ".toml", "-o", "{d}/o.csv"], ["too long"]),
    ("scene-300MB", ["apply", "{d}/huge.toml", "-o", "{d}/o.csv"], ["huge.toml", "MAX_SCENE_BYTES"]),
    ("scene-is-folder", ["apply", "{d}", "-o", "{d}/o.csv"], ["directory"]),
    ("scene-symlink-loop", ["apply", "{d}/loop.toml", "-o", "{d}/o.csv"], ["loop.toml", "symbolic links"]),
    ("scene-not-utf8", ["apply", "{d}/latin1.toml", "-o", "{d}/o.csv"], ["latin1.toml", "UTF-8"]),
    ("source-is-folder", ["apply", "{d}/src_folder.toml", "-o", "{d}/o.csv"], ["src_folder.toml"]),
    ("edits-deep", ["apply", "{d}/rows.csv", "--fps", "10", "--edits", "{d}/edits.json", "-o", "{d}/o.csv"],
     ["edits.json", "nested"]),
    ("edits-int-digits", ["apply", "{d}/rows.csv", "--fps", "10", "--edits", "{d}/edits_int.json",
                          "-o", "{d}/o.csv"], ["edits_int.json", "digits"]),
]


def _check(r, words, case):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (case, r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr, (case, r.stderr[-2000:])
    assert len(lines) == 1, (case, r.stderr[-2000:])
    assert "error" in lines[0], (case, lines[0])
    assert len(lines[0]) < 1200, (case, len(lines[0]))
    for w in words:
        assert w in lines[0], (case, w, lines[0])


@pytest.fixture(scope="module")
def results(files):
    """Every case, run in subprocesses a few at a time (each is a fresh stviz)."""
    d = str(files)
    jobs = {c: [a.replace("{d}", d) for a in argv] for c, argv, _ in CASES}
    return dict(zip(jobs, _run_all(list(jobs.values()), d)))


@pytest.mark.parametrize("case, argv, words", CASES, ids=[c[0] for c in CASES])
def test_hostile_command_line_gives_one_line_naming_the_parameter(results, case, argv, words):
    _check(results[case], words, case)


def test_output_is_the_long_name_of_o_everywhere():
    """`--output` on every command that writes; the older long names stay aliases."""
    from stviz.cli import build_parser
    p = build_parser()
    sub = next(a for a in p._actions if a.dest == "command").choices
    for name, parser in sub.items():
        opts = {s: a for a in parser._actions for s in a.option_strings}
        if "-o" not in opts:
            assert name in ("view", "serve"), name   # the editor saves the scene (--save-as), writes nothing else
            continue
        assert "--output" in opts and opts["-o"] is opts["--output"], name
    for name, alias in (("apply", "--out"), ("review", "--out"), ("demo", "--out"), ("bench", "--json")):
        opts = {s: a for a in sub[name]._actions for s in a.option_strings}
        assert opts[alias] is opts["--output"], (name, alias)


def test_output_alias_writes_the_same_file(files, tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    for flag, out in (("--output", a), ("--out", b)):
        r = _run(["apply", files / "rows.csv", "--fps", "10", flag, out], files)
        assert r.returncode == 0, r.stderr
    assert a.read_bytes() == b.read_bytes() and len(a.read_bytes()) > 100


def test_a_trajectory_file_of_a_250_character_name_is_applied(files, tmp_path):
    """Its ./NAME.scene.toml could not exist (the name too long): nothing needs it."""
    src = files / ("t" * 250)
    src.write_text("frame,agent,x,y\n0,1,0,0\n1,1,1,0\n2,1,2,0\n")
    r = _run(["apply", src, "--fps", "10", "-o", tmp_path / "o.csv"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "o.csv").read_text().count("\n") == 4


# -- files the user cannot read ----------------------------------------------------------
def _unprivileged():
    if os.geteuid() != 0:
        return False
    if not shutil.which("setpriv"):
        pytest.skip("running as root without setpriv: cannot drop the capability to read anything")
    return True


@pytest.fixture
def private(tmp_path):
    """A scene that cannot be read, and one whose source lies in a folder without
    search permission; restored afterwards so the folder can be removed."""
    d = tmp_path
    from solver.io import write_csv
    from solver.dev.synth import two_rows
    (d / "locked").mkdir()
    write_csv(two_rows(21, fps=10), d / "locked" / "rows.csv")
    (d / "unreadable.toml").write_text(_scene())
    (d / "hidden_src.toml").write_text(_scene().replace('"rows.csv"', '"locked/rows.csv"'))
    (d / "locked" / "inside.toml").write_text(_scene())
    write_csv(two_rows(21, fps=10), d / "rows.csv")
    (d / "edits.json").write_text('{"format": "stviz-edits", "version": 1}')
    (d / "review.toml").write_text('[[scenes]]\nfile = "unreadable.toml"\n')
    locked = [d / "unreadable.toml", d / "edits.json", d / "review.toml"]
    for f in locked:
        f.chmod(0)
    (d / "locked").chmod(0o600)
    yield d
    (d / "locked").chmod(0o755)
    for f in locked:
        f.chmod(0o644)


UNREADABLE = [
    (["apply", "unreadable.toml"], ["unreadable.toml", "ermission denied"]),
    (["apply", "hidden_src.toml"], ["hidden_src.toml", "source", "ermission denied"]),
    (["export", "locked/inside.toml"], ["inside.toml", "ermission denied"]),
    (["apply", "rows.csv", "--fps", "10", "--edits", "edits.json"], ["edits.json", "ermission denied"]),
    (["review", "review.toml"], ["review.toml", "ermission denied"]),
]


def test_unreadable_files_give_one_line(private):
    """The scene, a source in a folder without search permission, a scene in
    one, an edits file and a review file, each unreadable by the user."""
    drop = _unprivileged()
    outs = [private / f"o{k}{'' if argv[0] == 'review' else '.csv'}" for k, (argv, _) in enumerate(UNREADABLE)]
    done = _run_all([[*argv, "-o", str(out)] for (argv, _), out in zip(UNREADABLE, outs)], private, drop)
    for (argv, words), r, out in zip(UNREADABLE, done, outs):
        _check(r, words, argv)
        assert not out.exists()
