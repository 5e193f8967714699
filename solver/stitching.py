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


def _end_velocity(m: Motion, span: int, at_end: bool) -> np.ndarray:
    """Per-frame velocities over `span` frames at the end (or start) of motion m,
    complex, of the individuals present at both frames."""
    F = m.n_frames
    span = max(1, min(span, F - 1))
    n = np.arange(m.n_agents)
    z = lambda f: as_complex(m.at(f, n))
    d = z(F - 1) - z(F - 1 - span) if at_end else z(span) - z(0)
    return d[~np.isnan(d)] / span


def _at(orig, rows, cols) -> np.ndarray:
    """Complex positions of `orig` (a Motion, or (F, N) complex) at rows, cols."""
    if isinstance(orig, Motion):
        return as_complex(orig.at(rows, cols))
    return np.asarray(orig)[rows, cols]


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

    Acat, Bcat : the originals of each motion on g's frame axis, Motions (their
    runs) or (F, N) complex (NaN outside it); plane k of g is row
    g.sample_frames[k].
    """
    tf = temporal_features(g)
    Sb = joint_sample
    k, n = g.vsample[tf.v], g.vagent[tf.v]
    c = tf.c.copy()
    rows = g.sample_frames[g.vsample]
    for orig, sel in ((Acat, k < Sb), (Bcat, k > Sb)):
        if sel.any():
            pos = _at(orig, rows, g.vagent)                # (V,) that motion's originals
            c[sel] = local_coordinates(pos, tf.u[sel], tf.v[sel], tf.w[sel])[0]
    if not interpolate:
        return c
    feature = np.full(g.V, -1)                             # each vertex's temporal feature
    feature[tf.v] = np.arange(len(c))
    for f in np.nonzero(k == Sb)[0]:
        side = [g.vid_at(Sb + dk, n[f]) for dk in (-1, 1) if 0 <= Sb + dk < g.T]
        side = [feature[x] for x in side if x >= 0]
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
    samples      : (T, N, 2) solved plane positions (built on demand: planes x
                   individuals; the editor's positions are (V,)).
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
    joint_sample: int
    joint_frame: int

    @property
    def samples(self) -> np.ndarray:
        return self.graph.to_array(self.editor.positions)


def _blended_run(a, zbj, weights, velocity_blend):
    """Eq. 11 on one joined column: the first's run a = (start, za) ending at
    the joint row and the second's aligned samples zbj starting there."""
    fa, fb, ha, hb = weights
    sa, za = a
    w_t = (za[-1] + zbj[0]) / 2
    w = np.empty(len(za) - 1 + len(zbj), complex)
    w[:len(za)] = za + fa[sa:] * (w_t - za[-1])
    w[len(za) - 1:] = zbj + fb[:len(zbj)] * (w_t - zbj[0])
    if velocity_blend:
        va = np.nan_to_num(za[-1] - za[-2]) if len(za) > 1 else 0j   # per frame, 0 if unknown
        vb = np.nan_to_num(zbj[1] - zbj[0]) if len(zbj) > 1 else 0j
        vm = (va + vb) / 2
        w[:len(za)] -= ha[sa:] * (vm - va)
        w[len(za) - 1:] += hb[:len(zbj)] * (vm - vb)
    return sa, w


def _result_samples(g: MotionGraph, ed: Editor, Wm: Motion, r0: int) -> np.ndarray:
    """(S, 2) samples of every frame: W~ plus the solved displacement
    (graph.displaced_motion from row r0; the rows before keep each one's first
    plane's displacement)."""
    N = Wm.n_agents
    moved = g.displaced_motion(ed.positions)
    n_of, f_of = Wm.run_index()
    d = ed.positions - g.pos
    first = np.zeros(N, complex)
    has = np.diff(g.agent_ptr) > 0
    first[has] = d[g.agent_vertices[g.agent_ptr[:-1][has]]]
    xy = np.where((f_of >= r0)[:, None], moved.at(f_of - r0, n_of),
                  Wm.xy + np.c_[first.real, first.imag][n_of])
    if r0 > 0:
        # rows before the first plane are held (a held plane before it): then the
        # first interval leaves the first plane with slope 0, as
        # graph.displacement gives it for rows before the first plane
        on0 = np.zeros(N, bool)
        on0[g.vagent[g.plane(0)]] = True
        k = np.nonzero(on0[n_of] & (f_of > r0) & (f_of - r0 < g.sample_frames[min(1, g.T - 1)]))[0]
        if len(k):
            D = _held_first_interval(g, d, f_of[k] - r0, n_of[k])
            xy[k] = Wm.xy[k] + np.c_[D.real, D.imag]
    xy[np.isnan(Wm.xy[:, 0])] = np.nan
    return xy


def _held_first_interval(g: MotionGraph, d: np.ndarray, frames, individuals) -> np.ndarray:
    """graph.displacement (its values, not its (F, N) table) at `frames` of g
    between its first two planes, of `individuals` on its first plane, when
    frames before the first plane are asked for too (a held plane before the
    first: slope 0 there).  PCHIP is local: these values depend on planes 0..2
    only (and on a held plane after the last when the table ends there)."""
    from scipy.interpolate import PchipInterpolator
    cols, where = np.unique(individuals, return_inverse=True)
    K = min(3, g.T)
    D = np.empty((K, len(cols)), complex)
    for t in range(K):                                 # held forward where absent
        v = g.vid_at(t, cols)
        D[t] = np.where(v >= 0, d[np.maximum(v, 0)], D[t - 1] if t else 0)
    x = g.sample_frames[:K].astype(float)
    s = float(g.sample_every)
    x, D = np.r_[x[0] - s, x], np.vstack([D[:1], D])
    if K == g.T and g.motion.n_frames - 1 > x[-1]:
        x, D = np.r_[x, x[-1] + s], np.vstack([D, D[-1:]])
    at, row = np.unique(np.asarray(frames), return_inverse=True)     # fewer than sample_every
    out = PchipInterpolator(x, np.hstack([D.real, D.imag]), axis=0)(at.astype(float))
    return out[row, where] + 1j * out[row, len(cols) + where]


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
    # run by run (memory follows the samples, not frames x individuals)
    Fa, Fb = ma.n_frames, mb.n_frames
    fr = frames or (ma.frame0 + Fa - 1, mb.frame0)
    a_last = as_complex(ma.at(Fa - 1, np.arange(ma.n_agents)))
    b_first = as_complex(mb.at(0, np.arange(mb.n_agents)))
    pa = np.nonzero(~np.isnan(a_last))[0]
    pb = np.nonzero(~np.isnan(b_first))[0]
    if len(pa) != len(pb) or len(pa) == 0:
        raise StvizError(
            f"cannot stitch {names[0]} ({len(pa)} individuals at its last frame {fr[0]}) "
            f"to {names[1]} ({len(pb)} at its first frame {fr[1]}): "
            f"stitching needs the same number of individuals, at least one")
    # steps 1-2
    span = max(1, int(round(0.2 * ma.fps)))           # headings right at the boundary
    rot0 = heading_rotation(_end_velocity(ma, span, True), _end_velocity(mb, span, False))
    guesses = (rot0, 1.0) if align == "rigid" else (1.0,)
    perm, r, t = match_and_align(a_last[pa], b_first[pb], match, align, guesses)
    zb = r * as_complex(mb.xy) + t                    # the second's samples, aligned
    b_first = r * b_first + t
    partner = dict(zip(pa.tolist(), pb[perm].tolist()))
    taken = set(partner.values())
    b_only = [j for j in range(mb.n_agents) if j not in taken]
    ids = _stitched_ids(ma.ids, [mb.ids[j] for j in b_only], prefix)
    Na = ma.n_agents
    N, F, tb = len(ids), Fa + Fb - 1, Fa - 1
    # step 3, Eq. 11: the intermediate motion W~, column by column: the first's
    # run (rows 0..tb), the second's aligned (rows tb..), a joined one blended
    La = tb if blend_frames is None else min(tb, blend_frames)
    Lb = Fb - 1 if blend_frames is None else min(Fb - 1, blend_frames)
    da, db = tb - np.arange(tb + 1), np.arange(Fb)    # frames from the joint
    fa, fb = blend_weight(da, La), blend_weight(db, Lb)
    ha, hb = velocity_weight(da, La), velocity_weight(db, Lb)
    a_run = lambda n: (int(ma.starts[n]), as_complex(ma.xy[ma.offsets[n]:ma.offsets[n + 1]]))
    b_run = lambda j: (tb + int(mb.starts[j]), zb[mb.offsets[j]:mb.offsets[j + 1]])
    cols = [partner.get(n) for n in range(Na)] + b_only
    A_runs = [a_run(n) for n in range(Na)] + [(0, np.zeros(0, complex))] * len(b_only)
    B_runs = [(0, np.zeros(0, complex)) if j is None else b_run(j) for j in cols]
    W_runs = [A_runs[n] if j is None else B_runs[n] if n >= Na else
              _blended_run(A_runs[n], B_runs[n][1], (fa, fb, ha, hb), velocity_blend)
              for n, j in enumerate(cols)]      # the first's, the second's, or joined at row tb
    src = f"stitch of {names[0]} and {names[1]}"
    clip = None if ma.clip is None or mb.clip is None else \
        list(ma.clip) + [mb.clip[j] for j in b_only]          # per-individual names, as the ids

    def motion_of(runs, frame0=ma.frame0, meta=None, clip=None):
        return Motion.from_runs(ids, [a for a, _ in runs], [as_xy(z).reshape(-1, 2) for _, z in runs],
                                ma.fps, frame0, src, meta, clip, n_frames=F)
    Wm = motion_of(W_runs, meta=dict(ma.meta), clip=clip)
    # the graph, with a plane at the joint: rows r0, r0 + s, ...
    r0 = tb % s
    g = MotionGraph(Wm.window(r0, F, drop_absent=False).with_(meta={}, clip=None),
                    sample_every=s, prune_factor=prune_factor)
    Sb = (tb - r0) // s
    Am, Bm = (motion_of(x).window(r0, F, drop_absent=False) for x in (A_runs, B_runs))
    c = blended_temporal(g, Am, Bm, Sb, joint == "interpolate")
    ed = Editor(g, alpha=alpha, beta=beta, temporal_c=c)
    for k in sorted({0, g.T - 1}):
        for n in g.vagent[g.plane(k)]:
            ed.pin(ids[n], k)
    ed.solve_in_place()
    xy = _result_samples(g, ed, Wm, r0)
    motion = Wm.with_(xy=xy)
    rms = float(np.sqrt(np.mean(np.abs(a_last[pa] - b_first[pb[perm]]) ** 2)))
    matching = [(ma.ids[p], mb.ids[q]) for p, q in zip(pa, pb[perm])]
    return MotionStitch(motion, matching, r, t, rms, Wm, g, ed, Sb, tb)
