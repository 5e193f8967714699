"""The page's plan-view playback: the crowd seen from above, one disc per
individual (radius threshold / 2, so two touch at the scene's threshold),
coloured as the view colours individuals, over the obstacles, played through
the graph's planes in the browser (a canvas the page's script draws), so
playing costs the server nothing.  `plan_data` is what the page is sent
after each change (not per drag move).

The canvas follows the crowd: each plane is framed on where its individuals
are (`focus_boxes`: a robust extent, leaving out the farthest 5 % on each
side, at one zoom throughout, the centre smoothed over nearby planes), so a
crowd walking a long way is not a small cluster in a corner; the page's
"all" button frames the whole motion and the obstacles instead (`box`)."""
from __future__ import annotations

import numpy as np

MAX_POINTS = 40_000        # more graph vertices than this: every k-th plane is sent
TRIM = 0.05                # the focus leaves out up to this share of individuals on each side
ZOOM_QUANTILE = 0.9        # one zoom: the crowd's extent at this quantile over the planes
SMOOTH_PLANES = 5          # the focus centre: a moving average over this many planes
MIN_SIDE_DISCS = 12        # the focus is at least this many disc diameters across


def _hex(rgb) -> str:
    return "#%02x%02x%02x" % tuple(int(c) for c in rgb)


def obstacle_shapes(obstacles) -> list[dict]:
    """The obstacles as the canvas draws them: {'polygon': [[x, y], ...]},
    {'circle': [x, y, r]}, or for another kind its bounds as a 'box'."""
    out = []
    for o in obstacles:
        if hasattr(o, "points") and hasattr(o, "corners"):
            out.append({"polygon": [[round(float(x), 3), round(float(y), 3)] for x, y in o.points]})
        elif hasattr(o, "center") and hasattr(o, "radius"):
            out.append({"circle": [round(o.center.real, 3), round(o.center.imag, 3), round(o.radius, 3)]})
        else:
            try:
                x0, y0, x1, y1 = (float(b) for b in o.bounds())
            except (NotImplementedError, TypeError, ValueError):
                continue
            out.append({"box": [x0, y0, x1, y1]})
    return out


def focus_boxes(planes, radius: float) -> list[list[float]]:
    """Per plane (a list of (n, 2) arrays of positions present) its focus box
    [x0, y0, x1, y1]: centred on the crowd's robust extent (its TRIM and 1 - TRIM
    quantiles, the nearest individuals', so a small crowd keeps everyone),
    smoothed over SMOOTH_PLANES planes (a local line fit), and all of one size: the extent's
    ZOOM_QUANTILE over the planes, padded by a disc, at least
    MIN_SIDE_DISCS diameters."""
    from scipy.signal import savgol_filter
    k = len(planes)
    if k == 0:
        return []
    lo, hi = np.full((k, 2), np.nan), np.full((k, 2), np.nan)
    for i, p in enumerate(planes):
        if len(p):
            lo[i] = np.quantile(p, TRIM, axis=0, method="lower")
            hi[i] = np.quantile(p, 1 - TRIM, axis=0, method="higher")
    seen = ~np.isnan(lo[:, 0])
    if not seen.any():
        return [[0.0, 0.0, 1.0, 1.0]] * k
    idx = np.arange(k)
    for a in (lo, hi):                        # an empty plane: its neighbours' extent
        for c in range(2):
            a[:, c] = np.interp(idx, idx[seen], a[seen, c])
    centre = (lo + hi) / 2
    win = min(SMOOTH_PLANES, k if k % 2 else k - 1)
    if win >= 3:                              # a local line fit: a steady walk is followed exactly
        centre = savgol_filter(centre, win, 1, axis=0, mode="interp")
    side = np.quantile(hi - lo, ZOOM_QUANTILE, axis=0) + 4 * radius
    side = np.maximum(side, MIN_SIDE_DISCS * 2 * radius)
    half = side / 2
    return [[round(float(c[0] - half[0]), 3), round(float(c[1] - half[1]), 3),
             round(float(c[0] + half[0]), 3), round(float(c[1] + half[1]), 3)] for c in centre]


def plan_data(session, positions=None) -> dict:
    """What the plan playback draws: per plane its time and [x, y, individual]
    of each present individual (positions to the centimetre), the individuals'
    colours, the disc radius, the obstacles and the extent of all of it."""
    from stviz.spacetime import PALETTE

    g = session.graph
    z = session.positions if positions is None else positions
    step = max(1, int(np.ceil(g.V / MAX_POINTS)))
    planes = list(range(0, g.T, step))
    if planes and planes[-1] != g.T - 1:
        planes.append(g.T - 1)
    frames, present = [], []
    for s in planes:
        vs = g.plane(s)
        p = np.round(z[vs], 2)
        frames.append([[float(a), float(b), int(n)] for a, b, n in zip(p.real, p.imag, g.vagent[vs])])
        present.append(np.column_stack([p.real, p.imag]))
    pts = np.asarray(z)
    x0, x1 = float(pts.real.min()), float(pts.real.max())
    y0, y1 = float(pts.imag.min()), float(pts.imag.max())
    shapes = obstacle_shapes(session.obstacles)
    for sh in shapes:
        xs = [c[0] for c in sh.get("polygon", [])] or ([sh["circle"][0] - sh["circle"][2], sh["circle"][0] + sh["circle"][2]]
                                                        if "circle" in sh else [sh["box"][0], sh["box"][2]])
        ys = [c[1] for c in sh.get("polygon", [])] or ([sh["circle"][1] - sh["circle"][2], sh["circle"][1] + sh["circle"][2]]
                                                        if "circle" in sh else [sh["box"][1], sh["box"][3]])
        x0, x1, y0, y1 = min(x0, *xs), max(x1, *xs), min(y0, *ys), max(y1, *ys)
    r = float(session.scene.threshold) / 2
    return {"times": [round(float(g.times[s]), 3) for s in planes], "planes": frames,
            "colours": [_hex(PALETTE[n % len(PALETTE)]) for n in range(g.N)],
            "radius": r, "obstacles": shapes, "box": [x0 - r, y0 - r, x1 + r, y1 + r],
            "focus": focus_boxes(present, r)}
