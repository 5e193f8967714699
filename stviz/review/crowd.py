"""The review's crowd measures (issue 14): PedPy's density, speed and
speed-density relation of the source and the edit, from
solver.scene.crowd_measures, drawn here; stviz.review.run calls it per scene:

    crowd = measures(result, folder)     # None without PedPy
    crowd["summary"]   rows for the report (label, value, unit, meaning)
    crowd["images"]    [{"file": "crowd.png" (in folder), "caption"}]
    crowd["record"]    solver.scene.crowd_measures.summary(...) for metrics.json
"""
from __future__ import annotations

import io

import numpy as np

from solver.io import atomic_write_bytes


def _plot(m, width_px=1200) -> bytes:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from .render import tight
    o, e = m["original"], m["edited"]
    fig, ax = plt.subplots(1, 3, figsize=(width_px / 100, 3.4), dpi=100)
    for d, colour, label in ((o, "tab:blue", "source"), (e, "k", "edited")):
        ax[0].plot(d["time"], d["local_density"], color=colour, lw=1.1, label=label)
        ax[1].plot(d["time"], d["speed"], color=colour, lw=1.1, label=label)
        ax[2].scatter(d["individual_density"], d["individual_speed"], s=3, alpha=0.25, color=colour,
                      label=label, rasterized=True)
    ax[0].set(xlabel="time (s)", ylabel="density (1/m²)")
    ax[0].set_title("mean individual (Voronoi) density in the area", fontsize=9)
    ax[1].set(xlabel="time (s)", ylabel="speed (m/s)")
    ax[1].set_title("mean speed in the area", fontsize=9)
    ax[2].set(xlabel="individual density (1/m²)", ylabel="individual speed (m/s)")
    ax[2].set_title("speed against density (fundamental diagram)", fontsize=9)
    for a in ax:
        a.legend(fontsize=8)
    tight(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def compute(result):
    """PedPy's measures of a scene run (solver.scene.crowd_measures.scene_measures),
    None when PedPy cannot be imported: what :func:`measures` draws, for a
    caller that computes them beside other work (stviz.review.run)."""
    from solver.scene import crowd_measures as C
    if not C.available():
        return None
    return C.scene_measures(result)


def measures(result, folder, computed=None):
    """PedPy's measures of a scene run, a plot in `folder`, and the rows the
    report shows; None when PedPy cannot be imported.  computed: a callable
    giving :func:`compute`'s value (its result when it ran beside other work)."""
    from solver.scene import crowd_measures as C
    m = compute(result) if computed is None else computed()
    if m is None:
        return None
    rec = C.summary(m)
    seconds = rec.pop("seconds", None)
    atomic_write_bytes(folder / "crowd.png", _plot(m))
    so, se, sd = rec["original"], rec["edited"], rec["speed_density"]
    rel = sd["max_rel_shift"]
    kept = ("yes" if sd["kept"] else "no") + (
        f" (largest shift {100 * rel:.3g} % over {sd['bins']} density bins)"
        if rel is not None and np.isfinite(rel) else " (too few samples to compare)")
    rows = [
        {"label": "mean density, source", "value": so["mean_local_density"], "unit": "1/m²",
         "meaning": "mean individual Voronoi density of the people in the measurement area (PedPy)"},
        {"label": "mean density, edited", "value": se["mean_local_density"], "unit": "1/m²",
         "meaning": "the same in the edited motion"},
        {"label": "mean speed, source", "value": so["mean_speed"], "unit": "m/s",
         "meaning": "mean individual speed of the people in the measurement area (PedPy)"},
        {"label": "mean speed, edited", "value": se["mean_speed"], "unit": "m/s",
         "meaning": "the same in the edited motion"},
        {"label": "speed-density relation kept", "value": kept, "unit": "",
         "meaning": f"in every density bin the edited crowd walks within "
                    f"{100 * sd['tolerance']:.3g} % of the source's mean speed at that density"},
        {"label": "measurement area", "value": rec["area_m2"], "unit": "m²",
         "meaning": "the scene's [scene] measurement_area, else the hull of every position + 0.5 m"},
    ]
    return {"summary": rows, "record": rec, "seconds": seconds,
            "note": "Not a rule of this review: shown to compare the crowd's behaviour before and "
                    "after the edit.",
            "images": [{"file": "crowd.png",
                        "caption": "Source (blue) and edit (black): density and speed over time in "
                                   "the measurement area, and every individual's speed against "
                                   "its density."}]}
