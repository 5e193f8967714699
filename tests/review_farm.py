"""Small reviews for the farm-scale tests (issue 22): tiny pictures, three
playback frames, synthetic sources, so a scene costs about a second."""
import json
import os
import subprocess
import sys
from pathlib import Path

from solver.dev.synth import marching_group
from solver.io import write_csv

ROOT = Path(__file__).resolve().parents[1]

SCENE = """
[scene]
name = "{name}"
sample_every = 10
threshold = 0.5

[[clips]]
name = "walkers"
source = "{src}"
fps = 10

[[constraints]]
op = "pin"
agent = "all"
sample = 0
{more}
"""

DRAG = """
[[constraints]]
op = "drag"
agent = 0
sample = 4
by = [0.0, 0.6]
"""

# validates (the file is fine) but cannot run: there is no individual 99
NO_SUCH_INDIVIDUAL = """
[[constraints]]
op = "pin"
agent = 99
sample = 0
"""

HEAD = """
[review]
name = "farm"
size = [96, 72]
playback = [64, 48]
frames = 3
"""


def make_review(folder: Path, scenes) -> Path:
    """scenes: [(name, source name, extra constraints text)]; sources a.csv and
    b.csv (two different crowds) are made in `folder`.  Returns the review file."""
    folder.mkdir(parents=True, exist_ok=True)
    for name, seed in (("a.csv", 2), ("b.csv", 5)):
        if not (folder / name).exists():
            write_csv(marching_group(5, 41, fps=10, spacing=1.2, columns=5, jitter=0.05, seed=seed),
                      folder / name)
    text = HEAD
    for i, (name, src, more) in enumerate(scenes):
        f = folder / f"s{i}.toml"
        f.write_text(SCENE.format(name=name, src=src, more=more))
        text += f'\n[[scenes]]\nfile = "{f.name}"\nviews = ["top"]\n'
    (folder / "review.toml").write_text(text)
    return folder / "review.toml"


def cli(*args, cwd, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "stviz", *args], capture_output=True, text=True,
                          cwd=cwd, env=env, **kw)


def popen(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "stviz", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=cwd, env=env,
                            start_new_session=True)


def without_timings(doc: dict) -> dict:
    doc = dict(doc)
    doc.pop("timings", None)
    doc.pop("total_s", None)
    return doc


def metrics(out: Path) -> dict:
    return json.loads((out / "metrics.json").read_text())


def pictures(out: Path) -> dict:
    """{relative path: bytes} of every picture of a review's output."""
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.suffix in (".png", ".webp")}


def stamps(out: Path) -> dict:
    """{relative path: (inode, mtime_ns)} of every file: a rewritten file changes."""
    return {p.relative_to(out).as_posix(): (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in sorted(out.rglob("*")) if p.is_file()}


def dying_scene_job(marker, *args):
    """scene_job, but the first call (no `marker` file yet) kills its own worker
    process mid-scene with SIGKILL; returns (result, pid of the worker)."""
    import signal
    from stviz.review.run import scene_job
    if not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return scene_job(*args), os.getpid()
