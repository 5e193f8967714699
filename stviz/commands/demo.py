"""`stviz demo`: edit a bundled real clip headless and write the result."""
from __future__ import annotations

import time


def register(sub):
    p = sub.add_parser("demo", help="edit the bundled UCY Zara clip and write CSV, scene and a screenshot",
                       description="Pin the first plane of a 40-second window of the bundled UCY "
                                   "Zara clip, drag one walker 3 m sideways at the end, and write "
                                   "the edited trajectories (CSV), the scene with its constraints "
                                   "(TOML, reopened by stviz view) and a space-time screenshot into DIR.")
    p.add_argument("-o", "--output", "--out", dest="output", default="stviz-demo", metavar="DIR",
                   help="output folder (default ./stviz-demo); --out is an alias")
    p.add_argument("--no-shot", action="store_true", help="skip the screenshot")
    p.set_defaults(func=run)


def run(args) -> int:
    import numpy as np

    from solver.io import write_csv
    from stviz.paths import bundled
    from stviz.session import Session

    from solver.io import check_output_folder

    from .common import check_out, wrote
    src = bundled("data/crowds_zara01.txt")
    out = check_output_folder(args.output)
    files = [out / "edited.csv", out / "zara.scene.toml"] + ([] if args.no_shot else [out / "demo.png"])
    for f in files:                       # every file it writes, before anything is read
        check_out(f)
    ses = Session.open(src, window="0:100", save_as=out / "zara.scene.toml", outputs=files)
    g = ses.graph
    first = [int(v) for v in g.plane(0)]
    ses.set_constraints([("pin", v, None) for v in first])
    count = np.diff(g.agent_ptr)                 # planes each individual is present at
    full = np.nonzero(count == g.T)[0]
    n = int(full[0]) if len(full) else int(np.argmax(count))
    v = int(g.vertices_of(n)[-1])
    t = time.perf_counter()
    ses.end_drag({v: g.pos[v] + 3j})
    dt = time.perf_counter() - t
    write_csv(ses.motion(), out / "edited.csv")
    scene = ses.save()
    m = g.motion
    print(f"{src.name}: {m.n_agents} people, {m.n_frames} frames at {m.fps} fps -> {g}")
    print(f"pinned {len(first)} people at t=0, dragged individual {g.ids[n]} at t={g.times[g.vsample[v]]:.1f}s by 3 m; "
          f"solved in {dt * 1e3:.1f} ms, constraints held to {ses.constraint_residual():.1e} m")
    print(f"wrote {wrote(out / 'edited.csv')} and {wrote(scene)} (stviz view {wrote(scene)} "
          f"reopens the edit)")
    if not args.no_shot:
        from stviz.shot import shoot_graph
        png = out / "demo.png"
        shoot_graph(g, ses.positions, png)
        print(f"wrote {wrote(png)}")
    return 0
