"""`stviz bench`: timings as a table and JSON."""
from __future__ import annotations

import json
import sys

from .common import whole


def register(sub):
    p = sub.add_parser("bench", help="time the solver (and the view) on the paper's graph sizes",
                       description="Print a timing table and write it as JSON.")
    p.add_argument("-o", "--output", "--json", dest="output", default="bench.json", metavar="OUT",
                   help="JSON output file (default bench.json); --json is an alias")
    p.add_argument("--repeats", type=whole(1, 10_000), default=5, help="repeats per median (default 5)")
    p.add_argument("--quick", action="store_true",
                   help="skip the 348x30 graph, the 1000x100 edit and the whole path's memory")
    p.add_argument("--large", action="store_true",
                   help="add the 10000x100 (1M vertices) edit and measure the whole path's memory "
                        "on the 1M-vertex real-structured scene: several minutes, about 4 GB")
    p.add_argument("--no-view", action="store_true", help="skip the off-screen drag-step timing")
    p.add_argument("--no-postprocess", action="store_true", help="skip the collision benchmarks")
    p.set_defaults(func=run)


def _fmt(v, nd=1):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def table(rows, cols):
    head = [c for c, _ in cols]
    body = [[_fmt(r.get(k)) if not callable(k) else k(r) for _, k in cols] for r in rows]
    w = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(head)]
    line = lambda xs: "  ".join(x.rjust(w[i]) for i, x in enumerate(xs))
    return "\n".join([line(head), line(["-" * x for x in w])] + [line(b) for b in body])


def run(args) -> int:
    from solver.dev.bench import SIZES, bench_solver, machine
    from solver.io import atomic_write_text
    from solver.errors import StvizError
    if args.repeats < 1:
        raise StvizError(f"--repeats must be >= 1, got {args.repeats}")
    from .common import check_out, wrote
    check_out(args.output)                  # before minutes of timing
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}, "
          f"numpy {info['numpy']}, scipy {info['scipy']}")
    sizes = SIZES[:3] if args.quick else SIZES
    say = lambda r: print(f"  {r['graph']}: done", file=sys.stderr, flush=True)
    rows = bench_solver(sizes, args.repeats, progress=say)
    out = {"machine": info, "solver": rows}
    print("\nEditing solve (ms; medians):")
    print(table(rows, [("graph", "graph"), ("vertices", "vertices"), ("open (once)", "open_ms"),
                       ("new constraints", "new_constraints_ms"), ("target", "target_new_ms"),
                       ("drag update", "drag_ms"), ("target", "target_drag_ms"),
                       ("solver", "solver")]))
    from solver.dev.bench import bench_edits
    edits = bench_edits(large=args.large, repeats=args.repeats, progress=say, quick=args.quick)
    out["edits"] = edits
    tg = lambda key: (lambda r: _fmt(r["targets"].get(key)))
    print("\nRealistic constraint sets (ms; medians; deviation = RMS of preview - exact, % of the handle's displacement):")
    print(table(edits, [("graph", "size"), ("vertices", "vertices"), ("constraints", "constraints"),
                        ("open", "open_ms"), ("target", tg("open_ms")),
                        ("new set", "new_set_ms"), ("target", tg("new_set_ms")),
                        ("drag", "drag_ms"), ("target", tg("drag_ms")), ("1st move", "first_move_ms"),
                        ("exact", "exact_ms"), ("target", tg("exact_ms")),
                        ("deviation %", "deviation_pct"), ("target", tg("deviation_pct")),
                        ("PCG its", lambda r: "/".join(map(str, r["iterations"] or [])) or "-"),
                        ("max %", "deviation_max_pct"),
                        ("residual", lambda r: "-" if r.get("residual") is None else f"{r['residual']:.1e}"),
                        ("converged", lambda r: {True: "yes", False: "NO"}.get(r.get("converged"), "-")),
                        ("peak MB", "rss_mb"), ("solver", "solver")]))
    for r in edits:
        print(f"  {r['size']}: {r['graph']}")
    if not args.quick:
        from solver.dev.bench import bench_path_memory
        mem = bench_path_memory(large=args.large)
        out["path_memory"] = mem
        print(f"\nMemory of the whole path, a long real-structured scene (x{mem['copies']}: "
              f"{mem['frames']} frames x {mem['individuals']} individuals, {mem['samples']} samples, "
              f"{mem['vertices']} vertices; a dense (F, N, 2) copy would be {mem['dense_mb']:.0f} MB):")
        print(table(mem["steps"], [("step", "step"), ("s", "s"), ("peak MB", "peak_mb")]))
    if not args.no_view:
        try:
            from stviz.bench_view import drag_step_timing
        except ImportError:
            drag_step_timing = None
        if drag_step_timing:
            from solver.dev.synth import marching_group
            views = [dict(drag_step_timing(repeats=max(args.repeats, 5)), graph="50x132", target=33.0)]
            if not args.quick:
                big = marching_group(1000, 100 * 30, fps=30, path="s")
                views.append(dict(drag_step_timing(motion=big, sample_every=30,
                                                   repeats=max(args.repeats, 5)),
                                  graph="1000x100", target=50.0))
            out["view"] = views
            print("\nDrag step end to end, off-screen 800x600 (ms; median; solve = the preview on large graphs):")
            cols = ["graph", "V", "total", "target", "total_p90", "solve", "update", "render",
                    "first_move", "release", "exact_after_release", "still_render", "gl_renderer"]
            print(table(views, [(k, k) for k in cols]))
    if not args.no_postprocess:
        try:
            from solver.dev.figures import postprocess_benchmarks
        except ImportError:
            postprocess_benchmarks = None
        if postprocess_benchmarks:
            pr = postprocess_benchmarks()
            out["postprocess"] = pr
            print("\nPostprocess (§6):")
            print(table(pr, [(k, k) for k in pr[0]]))
    atomic_write_text(args.output, json.dumps(out, indent=2, default=float) + "\n")
    print(f"\nwrote {wrote(args.output)}")
    return 0
