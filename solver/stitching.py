"""Paper §5: stitching two group motions into one longer one.

Both motions are given in one coordinate frame; clips and their placement
live in compose.py, whose `stitch(a, b)` calls `stitch_motions` here.

1. correspondence: minimum-cost bipartite matching of the boundary frames
   (scipy's linear_sum_assignment), after centring (and turning the second
   to the first's heading), refined with the alignment;
2. rigid alignment of the second motion (Kabsch in complex form);
3. feature blending: the intermediate motion W~ of Eq. 11 gives the spatial
   and spatiotemporal features, the temporal features are copied from each
   motion (interpolated at the joint), and §4's two-step solve (Editor with
   `temporal_c`) with the first and last planes pinned gives the result.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .editor import Editor
from .errors import StvizError
from .validate import check_int
from .features import local_coordinates, temporal_features
from .graph import MotionGraph
from .motion import Motion, as_complex, as_xy


NAN = complex(np.nan, np.nan)    # an absent position (both parts NaN)


def check_count(value, what) -> int:
    return check_int(value, what, lo=1)


# -- steps 1 and 2: correspondence and alignment ----------------------------------
def fit_rigid(p: np.ndarray, q: np.ndarray, rotate: bool = True) -> tuple[complex, complex]:
    """Kabsch/Procrustes in complex form: unit r and t minimizing sum |p - (r q + t)|^2.

    p, q : (n,) complex corresponding points.  r = sum conj(q~) p~ / |.| with
    p~, q~ centred; r = 1 when rotate is False or the points give no direction
    (one point, or all coincident).  t = mean(p) - r mean(q).
    """
    pc, qc = p.mean(), q.mean()
    x = np.sum(np.conj(q - qc) * (p - pc))
    size = np.sum(np.abs(q - qc) * np.abs(p - pc))
    r = x / abs(x) if rotate and size > 0 and abs(x) > 1e-12 * size else 1.0 + 0j
    return complex(r), complex(pc - r * qc)


def match_and_align(p: np.ndarray, q: np.ndarray, match: bool = True, align: str = "rigid",
                    rotations=(1.0,), max_iter: int = 20):
    """Steps 1-2 on the boundary frames: p (n,) last frame of the first motion,
    q (n,) first frame of the second (complex).

    Matching: linear_sum_assignment on squared distances after centring both
    frames and turning q by a guessed rotation (unit complex): translation-
    invariant, and rotation-invariant as far as a guess is right.  Then
    alternate a rigid fit for the matching and a re-matching of the aligned
    frames until the matching stops changing; both steps lower the same sum of
    squared distances, so this ends.  (Squared distances, where the paper says
    distances, make the two steps minimize one objective.)  Each guess in
    `rotations` is tried; the lowest final cost wins (the first on ties).
    match=False keeps the given order.

    Returns (perm, r, t): p[k] pairs with q[perm[k]]; r q + t is q aligned
    (align='rigid'; 'translate' keeps r = 1; 'none' gives r = 1, t = 0).
    """
    if align not in ("rigid", "translate", "none"):
        raise StvizError(f"align must be 'rigid', 'translate' or 'none', got {align!r}")
    from scipy.optimize import linear_sum_assignment     # here: scipy.optimize takes a second to import
    best = None
    for rot in (rotations if match else (1.0,)):
        if match:
            pc, qc = p - p.mean(), rot * (q - q.mean())
            perm = linear_sum_assignment(np.abs(pc[:, None] - qc[None, :]) ** 2)[1]
        else:
            perm = np.arange(len(p))
        r, t = 1.0 + 0j, 0j
        for _ in range(max_iter):
            if align == "none":
                break
            r, t = fit_rigid(p, q[perm], rotate=(align == "rigid"))
            if not match:
                break
            new = linear_sum_assignment(np.abs(p[:, None] - (r * q + t)[None, :]) ** 2)[1]
            if np.array_equal(new, perm):
                break
            perm = new
        cost = float(np.sum(np.abs(p - (r * q[perm] + t)) ** 2))
        if best is None or cost < best[0] * (1 - 1e-9) - 1e-300:
            best = (cost, perm, r, t)
    return best[1], best[2], best[3]


def heading_rotation(va: np.ndarray, vb: np.ndarray, coherence: float = 0.5) -> complex:
    """The turn bringing b's mean heading onto a's: va, vb (n,) complex velocities of
    any individuals (no correspondence needed).  1 (no turn) unless both groups move
    coherently, |sum v| >= coherence * sum |v| (not for people standing about, nor
    for two crowds crossing in opposite directions)."""
    sa, sb = va.sum(), vb.sum()
    ok = (len(va) > 0 and len(vb) > 0 and abs(sa) >= coherence * np.abs(va).sum() > 0
          and abs(sb) >= coherence * np.abs(vb).sum() > 0)
    return complex(sa / abs(sa) * np.conj(sb) / abs(sb)) if ok else 1.0 + 0j


def _end_velocity(Z: np.ndarray, span: int, at_end: bool) -> np.ndarray:
    """Per-frame velocities over `span` frames at the end (or start) of Z (F, N)
    complex, of the individuals present at both frames."""
    span = max(1, min(span, len(Z) - 1))
    d = Z[-1] - Z[-1 - span] if at_end else Z[span] - Z[0]
    return d[~np.isnan(d)] / span


# -- step 3: the intermediate motion and the blended features -------------------------
def blend_weight(delta: np.ndarray, length: float) -> np.ndarray:
    """Eq. 11: f_a(dt) = 1 - 3 (dt/L)^2 + 2 (dt/L)^3, dt/L clipped to [0, 1]."""
    if length <= 0:
        return (np.asarray(delta) == 0).astype(float)
    x = np.clip(np.asarray(delta, float) / length, 0.0, 1.0)
    return 1 - 3 * x ** 2 + 2 * x ** 3


def velocity_weight(delta: np.ndarray, length: float) -> np.ndarray:
    """The Hermite partner of Eq. 11: h(dt) = dt (1 - dt/L)^2 (h(0) = 0, h'(0) = 1,
    h = h' = 0 at L), for an optional velocity offset at the joint."""
    if length <= 0:
        return np.zeros(np.shape(delta))
    d = np.clip(np.asarray(delta, float), 0.0, length)
    return d * (1 - d / length) ** 2


def blended_temporal(g: MotionGraph, Acat: np.ndarray, Bcat: np.ndarray, joint_sample: int,
                     interpolate: bool = True) -> np.ndarray:
    """§5 'Blending temporal features': local coordinates (order of
    temporal_features(g)) copied from the first motion before the joint plane
    and from the second after it.  At the joint: the average of the first's at
    the plane before and the second's at the plane after (one of them when an
    individual lacks the other), or, when not `interpolate`, g's own (W~'s).

    Acat, Bcat : (F, N) complex originals of each motion on g's frame axis
    (NaN outside it); plane k of g is row g.sample_frames[k].
    """
    tf = temporal_features(g)
    Sb = joint_sample
    k, n = g.vsample[tf.v], g.vagent[tf.v]
    c = tf.c.copy()
    rows = g.sample_frames[g.vsample]
    for orig, sel in ((Acat, k < Sb), (Bcat, k > Sb)):
        if sel.any():
            pos = orig[rows, g.vagent]                     # (V,) that motion's originals
            c[sel] = local_coordinates(pos, tf.u[sel], tf.v[sel], tf.w[sel])[0]
    if not interpolate:
        return c
    at = np.full((g.T, g.N), -1)
    at[k, n] = np.arange(len(c))
    for f in np.nonzero(k == Sb)[0]:
        side = [at[Sb + dk, n[f]] for dk in (-1, 1) if 0 <= Sb + dk < g.T]
        side = [x for x in side if x >= 0]
        if side:
            c[f] = np.mean(c[side])
    return c


@dataclass
class MotionStitch:
    """What stitch_motions made (all positions in the input frame).

    motion       : the stitched Motion, Fa + Fb - 1 frames.
    matching     : [(id in the first, id in the second)] of the individuals joined.
    rotation, translation : the alignment  z -> rotation z + translation  applied to the second.
    boundary_rms : RMS distance (m) between joined individuals at the boundary, after alignment.
    intermediate : W~ (Eq. 11), every frame.
    graph        : MotionGraph of W~ (a plane at the joint frame).
    editor       : the Editor that solved it (blended temporal_c, end planes pinned).
    samples      : (T, N, 2) solved plane positions.
    joint_sample : plane of `graph` at the joint; joint_frame: its row in `motion`.
    """
    motion: Motion
    matching: list
    rotation: complex
    translation: complex
    boundary_rms: float
    intermediate: Motion
    graph: MotionGraph
    editor: Editor
    samples: np.ndarray
    joint_sample: int
    joint_frame: int


def _stitched_ids(a_ids, b_ids, prefix: str) -> list:
    """a's ids, then b's unjoined ones: '<prefix>:<id>' where one clashes with
    a's (as text), primed until unique."""
    ids = list(a_ids)
    a_text = {str(x) for x in a_ids}
    for b in b_ids:
        new = f"{prefix}:{b}" if str(b) in a_text else b
        while str(new) in map(str, ids):
            new = f"{new}'"
        ids.append(new)
    return ids


def stitch_motions(ma: Motion, mb: Motion, *, alpha: float = 1.0, beta: float = 1.0,
                   sample_every: int | None = None, prune_factor: float | None = None,
                   blend_frames: int | None = None, match: bool = True, align: str = "rigid",
                   joint: str = "interpolate", velocity_blend: bool = False,
                   names=("first motion", "second motion"), frames=None, prefix: str = "b"):
    """§5: `mb` after `ma` (both in one coordinate frame), Fa + Fb - 1 frames.

    The individuals present at ma's last frame are joined to those present at
    mb's first frame; their numbers must be equal.  Individuals of ma who left
    before its end and of mb who arrive after its start are carried along
    unjoined (mb's ids are prefixed '<prefix>:' where they clash with ma's).
    Columns: ma's individuals in order (joined ones continue as their partner),
    then mb's unjoined ones.

    W~ (Eq. 11) with t the joint frame: w_t = (a_last + b_first) / 2; a's frame
    i is displaced by f_a(t - i)(w_t - a_last), b's frame j by
    f_a(j - t)(w_t - b_first).  Blending length: each motion's own length in
    frames (Fa - 1 for a as in Eq. 11, Fb - 1 for b), so the displacement
    vanishes exactly at both far ends; capped at `blend_frames` if given.
    velocity_blend=True also adds h(dt) (v_mean - v) (velocity_weight) so both
    sides leave the joint at the mean of the two boundary velocities (an
    extension: Eq. 11 alone keeps positions, not velocities, continuous).

    The graph of W~ has its sample lattice (step `sample_every`, default
    round(fps)) laid through the joint frame; rows before the first plane and
    after the last keep their plane's displacement.  Its spatial and
    spatiotemporal features are W~'s; temporal features are blended
    (blended_temporal; joint='interpolate' is the paper's, 'intermediate'
    takes W~'s own at the joint plane, which reproduces a split motion
    exactly).  The first and last planes are pinned at W~ and §4's two-step
    solve (alpha, beta) gives the planes; every frame is W~ plus the solved
    displacement interpolated linearly in time.

    names, frames : how errors name the two motions and their boundary frames.
    """
    if joint not in ("interpolate", "intermediate"):
        raise StvizError(f"joint must be 'interpolate' or 'intermediate', got {joint!r}")
    if ma.fps != mb.fps:
        raise StvizError(f"cannot stitch {names[0]} at {ma.fps:g} fps to {names[1]} at {mb.fps:g} fps")
    for nm, m in zip(names, (ma, mb)):
        if m.n_frames < 2:
            raise StvizError(f"{nm}: stitching needs at least 2 frames, got {m.n_frames}")
    if blend_frames is not None:
        blend_frames = check_count(blend_frames, "blend_frames")
    s = max(1, int(round(ma.fps))) if sample_every is None else check_count(sample_every, "sample_every")
    A, B = as_complex(ma.positions), as_complex(mb.positions)
    Fa, Fb = len(A), len(B)
    fr = frames or (ma.frame0 + Fa - 1, mb.frame0)
    pa = np.nonzero(~np.isnan(A[-1]))[0]
    pb = np.nonzero(~np.isnan(B[0]))[0]
    if len(pa) != len(pb) or len(pa) == 0:
        raise StvizError(
            f"cannot stitch {names[0]} ({len(pa)} individuals at its last frame {fr[0]}) "
            f"to {names[1]} ({len(pb)} at its first frame {fr[1]}): "
            f"stitching needs the same number of individuals, at least one")
    # steps 1-2
    span = max(1, int(round(0.2 * ma.fps)))           # headings right at the boundary
    rot0 = heading_rotation(_end_velocity(A, span, True), _end_velocity(B, span, False))
    guesses = (rot0, 1.0) if align == "rigid" else (1.0,)
    perm, r, t = match_and_align(A[-1, pa], B[0, pb], match, align, guesses)
    B = r * B + t
    partner = dict(zip(pa.tolist(), pb[perm].tolist()))
    taken = set(partner.values())
    b_only = [j for j in range(B.shape[1]) if j not in taken]
    ids = _stitched_ids(ma.ids, [mb.ids[j] for j in b_only], prefix)
    N, F, tb = len(ids), Fa + Fb - 1, Fa - 1
    Acat = np.full((F, N), NAN)               # the first's original, rows 0..tb
    Bcat = np.full((F, N), NAN)               # the second's, aligned, rows tb..
    Acat[:Fa, :A.shape[1]] = A
    for n, j in enumerate([partner.get(n) for n in range(A.shape[1])] + b_only):
        if j is not None:
            Bcat[tb:, n] = B[:, j]
    J = np.array(sorted(partner), int)                # joined columns
    # step 3, Eq. 11: the intermediate motion W~
    La = tb if blend_frames is None else min(tb, blend_frames)
    Lb = Fb - 1 if blend_frames is None else min(Fb - 1, blend_frames)
    w_t = (Acat[tb, J] + Bcat[tb, J]) / 2
    da, db = tb - np.arange(tb + 1), np.arange(Fb)    # frames from the joint
    W = np.where(np.isnan(Acat), Bcat, Acat)
    W[:tb + 1, J] = Acat[:tb + 1, J] + blend_weight(da, La)[:, None] * (w_t - Acat[tb, J])
    W[tb:, J] = Bcat[tb:, J] + blend_weight(db, Lb)[:, None] * (w_t - Bcat[tb, J])
    if velocity_blend:
        va = np.nan_to_num(Acat[tb, J] - Acat[tb - 1, J])           # per frame, 0 if unknown
        vb = np.nan_to_num(Bcat[tb + 1, J] - Bcat[tb, J])
        vm = (va + vb) / 2
        W[:tb + 1, J] -= velocity_weight(da, La)[:, None] * (vm - va)
        W[tb:, J] += velocity_weight(db, Lb)[:, None] * (vm - vb)
    src = f"stitch of {names[0]} and {names[1]}"
    # the graph, with a plane at the joint: rows r0, r0 + s, ...
    r0 = tb % s
    g = MotionGraph(Motion(as_xy(W[r0:]), ids, ma.fps, ma.frame0 + r0, src), sample_every=s,
                    prune_factor=prune_factor)
    Sb = (tb - r0) // s
    c = blended_temporal(g, Acat[r0:], Bcat[r0:], Sb, joint == "interpolate")
    ed = Editor(g, alpha=alpha, beta=beta, temporal_c=c)
    for k in sorted({0, g.T - 1}):
        for n in g.vagent[g.plane(k)]:
            ed.pin(ids[n], k)
    samples = ed.solve()
    D = g.displacement(ed.positions, frames=np.arange(len(W)) - r0)
    out = W + D
    rms = float(np.sqrt(np.mean(np.abs(A[-1, pa] - B[0, pb[perm]]) ** 2)))
    matching = [(ma.ids[p], mb.ids[q]) for p, q in zip(pa, pb[perm])]
    clip = None if ma.clip is None or mb.clip is None else \
        list(ma.clip) + [mb.clip[j] for j in b_only]          # per-individual names, as the ids
    motion = Motion(as_xy(out), ids, ma.fps, ma.frame0, src, dict(ma.meta), clip)
    inter = Motion(as_xy(W), ids, ma.fps, ma.frame0, src, dict(ma.meta), clip)
    return MotionStitch(motion, matching, r, t, rms, inter, g, ed, samples, Sb, tb)
