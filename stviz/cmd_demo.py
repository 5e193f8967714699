"""`stviz demo`: edit a bundled real clip headless and write the result."""
from __future__ import annotations

import time
from pathlib import Path


def register(sub):
    p = sub.add_parser("demo", help="edit the bundled UCY Zara clip and write CSV, edits and a screenshot",
                       description="Pin the first plane of a 40-second window of the bundled UCY "
                                   "Zara clip, drag one walker 3 m sideways at the end, and write "
                                   "the edited trajectories (CSV), the edit list (JSON) and a "
                                   "space-time screenshot into DIR.")
    p.add_argument("-o", "--out", default="stviz-demo", help="output folder (default ./stviz-demo)")
    p.add_argument("--no-shot", action="store_true", help="skip the screenshot")
    p.set_defaults(func=run)


def run(args) -> int:
    import numpy as np

    from solver import Editor, MotionGraph, read_motion
    from solver.io import write_csv
    from stviz.edits import edits_document, save_edits
    from stviz.paths import bundled

    src = bundled("data/crowds_zara01.txt")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    m = read_motion(src).window(0, 100)
    g = MotionGraph(m)
    ed = Editor(g)
    full = np.nonzero((g.vid >= 0).all(axis=0))[0]
    for n in np.nonzero(g.vid[0] >= 0)[0]:
        ed.pin(g.ids[n], 0)
    who = g.ids[full[0]] if len(full) else g.ids[int(np.argmax((g.vid >= 0).sum(axis=0)))]
    last = int(np.nonzero(g.vid[:, g.motion.index_of(who)] >= 0)[0][-1])
    v = g.vertex(who, last)
    ed.drag(who, last, (g.pos[v].real, g.pos[v].imag + 3.0))
    t = time.perf_counter()
    ed.solve()
    dt = time.perf_counter() - t
    edited = g.displaced_motion(ed.positions)
    write_csv(edited, out / "edited.csv")
    save_edits(out / "edits.json", edits_document(ed, src, (0, 100)), source=src)
    print(f"{src.name}: {m.n_agents} people, {m.n_frames} frames at {m.fps} fps -> {g}")
    print(f"pinned {len(ed.fixed) - 1} people at t=0, dragged agent {who} at t={g.times[last]:.1f}s by 3 m; "
          f"solved in {dt * 1e3:.1f} ms, constraints held to {ed.constraint_residual():.1e} m")
    print(f"wrote {out / 'edited.csv'} and {out / 'edits.json'} "
          f"(stviz view {src} --window 0:100 --edits {out / 'edits.json'} reopens the edit)")
    if not args.no_shot:
        from stviz.shot import shoot_graph
        png = out / "demo.png"
        shoot_graph(g, ed.positions, png)
        print(f"wrote {png}")
    return 0
