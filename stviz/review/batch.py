"""`stviz apply` and `stviz export` of several scenes (or a review file's scenes)
into one folder: ``stviz apply a.toml b.toml -o DIR [-j N] [--scheduler ADDR]``.

* Each output is ``DIR/<name><suffix>`` (``--suffix``, default .csv): a scene's
  name is its file's stem, a review entry's its ``name`` (as a folder name,
  stviz.review.run.slug_of) when it gives one.  Two outputs with one name
  (case aside) are refused before anything runs.
* Before anything runs, every scene is read (a scene that cannot be read fails
  alone) and every output passes the check_target rules (solver/io/files.py:
  suffix, folder writable, never over an input of any scene, never a FIFO,
  device or read-only file); one that does not refuses the whole batch.
* The scenes run as the review's do (stviz.review.parallel: in this process,
  ``--jobs N`` worker processes, or a Dask cluster), each through the same
  ``run`` of its command as a single ``stviz apply SCENE -o OUT``, so an output
  is byte for byte the single command's.  A worker writes into a private
  folder in DIR (a cluster's worker hands the bytes back) and only this
  process moves a finished output into place: Ctrl-C stops the workers and
  leaves only whole outputs.  A scene that fails prints its one line; the
  others are written; the exit status is then 2.
"""
from __future__ import annotations

import argparse
import io
import os
import shutil
import sys
import tempfile
from contextlib import redirect_stdout
from pathlib import Path

from solver.errors import StvizError

#: formats whose output is a folder of blocks beside an index: not in a batch
FOLDER_SUFFIXES = (".vtm", ".pvd")
#: what a job's arguments keep of the command's (the rest is per scene)
PER_SCENE = ("scene", "output", "func", "entry", "jobs", "scheduler", "suffix")


def add_batch_arguments(parser, what="apply") -> None:
    parser.add_argument("-j", "--jobs", type=_jobs, default=None, metavar="N",
                        help="with several scenes: run N at a time, one worker process each "
                             "(default: the number of cores; 1: in this process)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="with several scenes: run them on a Dask cluster (tcp://host:8786, or "
                             "local:N), as `stviz review --scheduler`; the workers read the scenes "
                             "at the same paths")
    parser.add_argument("--suffix", default=None, metavar=".EXT",
                        help="with several scenes (-o a folder): the format of each output, "
                             "DIR/<scene><suffix> (default .csv)")


def _jobs(text):
    from stviz.commands.review import _jobs as review_jobs
    return review_jobs(text)


def is_review_file(path) -> bool:
    """A TOML file with a [review] table or [[scenes]] (not a scene file)."""
    from solver.scene.document import parse_toml, read_text
    p = Path(path)
    try:
        if p.suffix.lower() != ".toml" or not p.is_file():
            return False
    except (OSError, ValueError):          # a name too long, a NUL: the one-scene form says why
        return False
    try:
        doc = parse_toml(read_text(p, "review file"), p, "review file")
    except StvizError:
        return False
    return "scenes" in doc or "review" in doc


def is_batch(args) -> bool:
    """Several scenes, or one review file (SCENE may also be one path, as scripts give it)."""
    scenes = [args.scene] if isinstance(args.scene, (str, Path)) else list(args.scene)
    return len(scenes) > 1 or is_review_file(scenes[0])


def single(args):
    """The arguments of the one-scene form (SCENE a path); StvizError when a batch
    option is given to it."""
    for flag, v in (("--suffix", getattr(args, "suffix", None)),
                    ("--scheduler", getattr(args, "scheduler", None))):
        if v is not None:
            raise StvizError(f"{flag} is for several scenes (-o a folder); with one SCENE, -o names "
                             f"the file and its suffix the format")
    if not isinstance(args.scene, (str, Path)):
        args.scene = args.scene[0]
    return args


def open_session(args, outputs=()):
    """The Session a command runs: a review entry's scene (its overrides applied)
    when the job carries one, else SCENE as the arguments say."""
    entry = getattr(args, "entry", None)
    if entry is None:
        from stviz.commands.common import open_from_args
        return open_from_args(args, outputs=outputs)
    from solver.io.files import check_target
    from stviz.review.run import scene_with
    from stviz.session import Session
    ses = Session(scene_with(entry))
    for o in outputs:
        check_target(o)
    return ses


def _items(args):
    """[(label, entry or None, path)]: the scenes of the command line, a review
    file's entries in its order."""
    from stviz.review.run import load_review
    items = []
    for s in args.scene:
        if is_review_file(s):
            for e in load_review(s)["entries"]:
                items.append((e.get("name") or Path(e["file"]).stem, e, Path(e["file"])))
        else:
            items.append((Path(s).stem, None, Path(s)))
    return items


def _name(label, entry) -> str:
    from stviz.review.run import slug_of
    return slug_of(label) if entry is not None and entry.get("name") else label


def run(args, command) -> int:
    """The batch form of `command` ('apply' or 'export')."""
    from solver.errors import escape
    from solver.io.files import check_output_folder, check_target
    from stviz.review import cache, parallel
    from stviz.commands.common import wrote
    if args.edits is not None:
        raise StvizError("--edits names one trajectory file's older edits file: give it with one SCENE")
    suffix, known = _suffix(args, command)
    items = _items(args)
    names = [_name(label, e) + suffix for label, e, _ in items]
    seen = {}
    for k, n in enumerate(names):
        if n.lower() in seen:
            j = seen[n.lower()]
            raise StvizError(f"{items[j][2]} and {items[k][2]} would both be written to "
                             f"{Path(args.output) / n}: give them different names (a review "
                             f"entry's name), or run them apart")
        seen[n.lower()] = k
    out = Path(args.output)
    if os.path.isfile(out):
        raise StvizError(f"{wrote(out)}: with several scenes -o names a folder, and this is a file")
    # every scene read (its inputs remembered: no output may replace one), then every output checked
    errors, inputs = _read_scenes(args, items)
    check_output_folder(out, "output folder")
    targets = [check_target(out / n, known, probe=True) for n in names]
    todo = [k for k in range(len(items)) if k not in errors]
    ns = {k: v for k, v in vars(args).items() if k not in PER_SCENE}
    cluster = args.scheduler is not None
    private = Path(tempfile.mkdtemp(dir=out, prefix=".stviz-batch-"))
    wrote_lines = {}

    def done(k, result, error):
        if error is not None:
            errors[k] = error
            return
        line, data, tmp = result
        final = check_target(targets[k])
        if data is not None:
            from solver.io import atomic_write_bytes
            atomic_write_bytes(final, data)
        else:
            import os
            os.replace(tmp, final)
        wrote_lines[k] = line.replace(wrote(tmp), wrote(out / names[k])) or f"wrote {wrote(out / names[k])}"
        print(wrote_lines[k], flush=True)

    jobs = []
    for k in todo:
        label, e, path = items[k]
        item = {"scene": str(path.resolve() if cluster else path), "entry": e}
        if cluster and e is not None:
            item["entry"] = {**e, "file": Path(e["file"]).resolve()}
        where = None if cluster else str(private / str(k))
        jobs.append((k, (command, ns, item, names[k], where, inputs[k] if cluster else None)))
    n_jobs = args.jobs if args.jobs is not None else parallel.cores()
    try:
        if cluster:
            parallel.run_cluster(jobs, batch_job, done, args.scheduler, n_default=max(1, n_jobs))
        elif n_jobs > 1 and len(jobs) > 1:
            parallel.run_processes(jobs, batch_job, done, min(n_jobs, len(jobs)))
        else:
            parallel.run_serial(jobs, batch_job, done)
    except KeyboardInterrupt:
        print(escape(f"stviz: interrupted: {len(wrote_lines)} of {len(items)} scenes written to "
                     f"{out}; nothing partial left"), file=sys.stderr)
        return 130
    finally:
        shutil.rmtree(private, ignore_errors=True)
    for k in sorted(errors):
        print(escape(f"stviz: error: scene {items[k][2]}: {' '.join(str(errors[k]).split())}"),
              file=sys.stderr)
    if errors:
        print(escape(f"{len(errors)} of {len(items)} scenes could not be written; "
                     f"{len(wrote_lines)} written to {out}"), file=sys.stderr)
        return 2
    return 0


def _suffix(args, command):
    """(the outputs' suffix, every suffix the command writes); StvizError for one it
    cannot write in a batch."""
    from solver.io import WRITE_SUFFIXES
    suffix = (args.suffix or ".csv").lower()
    if not suffix.startswith("."):
        suffix = "." + suffix
    known = set(WRITE_SUFFIXES)
    if command == "export":
        from stviz.vtk_export import SUFFIXES
        known |= set(SUFFIXES)
        if suffix in FOLDER_SUFFIXES:
            raise StvizError(f"--suffix {suffix}: writes a folder of blocks beside each index; "
                             f"export those one scene at a time")
    if suffix not in known:
        raise StvizError(f"--suffix {suffix}: unknown output format (known: "
                         f"{', '.join(sorted(known - set(FOLDER_SUFFIXES)))})")
    return suffix, known


def _read_scenes(args, items):
    """({k: one-line error} of the scenes that cannot be read, {k: {path: sha256}}
    of the files each read): every input is remembered as read, so no output
    may replace it."""
    from stviz.app.opening import is_scene_file, open_scene
    from stviz.review import cache, describe
    from stviz.review.run import scene_with
    errors, inputs = {}, {}
    for k, (label, e, path) in enumerate(items):
        try:
            if e is not None or is_scene_file(path):
                sc = scene_with(e if e is not None else {"file": path})
                files = [path, *sorted({str(s["source"]) for s in describe.sources(sc)})]
            else:
                open_scene(path, fps=args.fps, window=args.window, sample_every=args.sample_every,
                           format=getattr(args, "format", None))
                files = [path]
            inputs[k] = {str(Path(f).resolve()): cache.file_sha(f) for f in files}
        except StvizError as exc:
            errors[k] = str(exc)
    return errors, inputs


def batch_job(command, ns, item, name, where, inputs=None):
    """One scene of a batch, through the command's own run: (its line, None, the
    file written in `where`), or with where None (a cluster's worker) (its
    line, the file's bytes, the path it had there).  StvizError as the single
    command raises it."""
    import importlib

    from solver.io import read_limits
    if inputs:
        from stviz.review.run import _check_inputs
        _check_inputs(inputs)
    mod = importlib.import_module(f"stviz.commands.{command}")
    args = argparse.Namespace(**ns, scene=item["scene"], entry=item["entry"], suffix=None,
                              scheduler=None, jobs=1)
    with tempfile.TemporaryDirectory(prefix="stviz-batch-") as own:
        folder = Path(where) if where is not None else Path(own)
        folder.mkdir(parents=True, exist_ok=True)
        args.output = str(folder / name)
        buf = io.StringIO()
        with read_limits(max_rows=ns.get("max_rows"), max_bytes=ns.get("max_bytes")), \
                redirect_stdout(buf):
            mod.run_one(args)
        line = buf.getvalue().strip()
        if where is None:
            return line, (folder / name).read_bytes(), str(folder / name)
        return line, None, str(folder / name)
