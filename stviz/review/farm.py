"""The issue-22 farm benchmark: a synthetic review of N copies of the bundled
review's scenes, run serial and with ``--jobs J`` side by side in one run, then
run again with nothing changed.

    python -m stviz.review.farm [--copies 40] [--jobs 2] [--folder DIR] [--keep]

Each run is ``stviz review FARM -o DIR`` in a process of its own (imports
included, as a user runs it), timed by wall clock and by the CPU its process
tree used (getrusage of the children).  Printed: scenes, wall seconds, scenes
per minute, CPU seconds, the throughput of --jobs J over serial, the rerun's
wall seconds, and whether the serial and parallel metrics.json agree (timings
aside).  Run it on an idle machine: other jobs on the cores change every
figure.  Writes only inside --folder (default: a temporary folder, removed
unless --keep).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def write_farm(folder, copies: int = 40, review=None) -> Path:
    """A review file in `folder` listing every entry of `review` (default the
    bundled one) `copies` times, each copy named '<name> #k' (its own folder and
    record), its file an absolute path, its overrides kept."""
    import tomllib

    from stviz.paths import bundled
    from .run import load_review
    src = Path(review) if review is not None else bundled("review.toml")
    rv = load_review(src)
    head = tomllib.loads(src.read_text(encoding="utf-8")).get("review", {})
    lines = ["[review]", f"name = {json.dumps(f'{copies} copies of ' + rv['name'])}"]
    for k in ("size", "playback", "frames"):
        if k in head:
            lines.append(f"{k} = {json.dumps(head[k])}")
    from solver.scene.document import load_scene
    for c in range(1, copies + 1):
        for e in rv["entries"]:
            name = e.get("name") or load_scene(e["file"]).name
            lines += ["", "[[scenes]]", f"file = {json.dumps(str(Path(e['file']).resolve()))}",
                      f"name = {json.dumps(f'{name} #{c}')}"]
            for k, v in e.items():
                if k in ("file", "name"):
                    continue
                lines.append(f"{k} = {_toml(v)}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "farm.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _toml(v) -> str:
    """A TOML value of a review entry's override (strings, numbers, booleans,
    lists and inline tables)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {_toml(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML for {v!r}")


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed_review(farm, out, jobs: int, env=None) -> dict:
    """One `stviz review` of `farm` into `out` in its own process: wall and CPU
    seconds, exit status."""
    cmd = [sys.executable, "-m", "stviz", "review", str(farm), "-o", str(out), "-j", str(jobs),
           "--no-fail"]
    c0, t0 = _children_cpu(), time.perf_counter()
    r = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    return {"jobs": jobs, "wall_s": time.perf_counter() - t0, "cpu_s": _children_cpu() - c0,
            "status": r.returncode, "stderr": r.stderr[-2000:]}


def same_metrics(a, b) -> bool:
    """The two metrics.json files agree, timings (keys ending _s, 'timings') aside."""
    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if not k.endswith("_s") and k != "timings"}
        if isinstance(x, list):
            return [strip(v) for v in x]
        return x
    return strip(json.loads(Path(a).read_text())) == strip(json.loads(Path(b).read_text()))


def bench(folder, copies: int = 40, jobs: int = 2, say=print) -> dict:
    farm = write_farm(folder, copies)
    n = sum(1 for ln in farm.read_text().splitlines() if ln == "[[scenes]]")
    serial = timed_review(farm, Path(folder) / "serial", 1)
    say(f"serial:   {n} scenes in {serial['wall_s']:.1f} s wall, {serial['cpu_s']:.1f} s CPU "
        f"({60 * n / serial['wall_s']:.1f} scenes/min), status {serial['status']}")
    par = timed_review(farm, Path(folder) / f"jobs{jobs}", jobs)
    say(f"--jobs {jobs}: {n} scenes in {par['wall_s']:.1f} s wall, {par['cpu_s']:.1f} s CPU "
        f"({60 * n / par['wall_s']:.1f} scenes/min), status {par['status']}")
    again = timed_review(farm, Path(folder) / "serial", 1)
    speedup = serial["wall_s"] / par["wall_s"]
    same = same_metrics(Path(folder) / "serial" / "metrics.json", Path(folder) / f"jobs{jobs}" / "metrics.json")
    say(f"--jobs {jobs} throughput: {speedup:.2f}x serial; rerun with nothing changed: "
        f"{again['wall_s']:.2f} s wall ({again['cpu_s']:.2f} s CPU); metrics.json serial == "
        f"--jobs {jobs}: {same}")
    return {"scenes": n, "serial": serial, "parallel": par, "rerun": again, "speedup": speedup,
            "same_metrics": same}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m stviz.review.farm", description=__doc__.split("\n\n")[0])
    p.add_argument("--copies", type=int, default=40)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--folder", default=None)
    p.add_argument("--keep", action="store_true")
    a = p.parse_args(argv)
    if a.folder:
        return _report(bench(a.folder, a.copies, a.jobs))
    tmp = tempfile.mkdtemp(prefix="stviz-farm-")
    try:
        return _report(bench(tmp, a.copies, a.jobs))
    finally:
        if not a.keep:
            import shutil
            shutil.rmtree(tmp, ignore_errors=True)


def _report(result) -> int:
    ok = all(result[k]["status"] in (0, 1) for k in ("serial", "parallel", "rerun"))
    if not ok:
        for k in ("serial", "parallel", "rerun"):
            if result[k]["status"] not in (0, 1):
                print(f"{k}: exit {result[k]['status']}: {result[k]['stderr']}", file=sys.stderr)
    return 0 if ok and result["same_metrics"] else 1


if __name__ == "__main__":              # pragma: no cover
    sys.exit(main())
